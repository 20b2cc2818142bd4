//! The split of a response into its fast and slow parts, by the spectral projector.
//!
//! A stable `M` whose decay rates `r = -Re lambda` fall into two groups far apart (a slow
//! pole beside a fast observer, a lightly damped pair beside a slow real pole) makes one
//! step size serve two time scales: the steps must resolve the fast group (`||M dt|| <= 1`)
//! while the slow group sets how long the response lasts. Past the time where the fast
//! part has decayed, the response continues on the slow invariant subspace alone, with
//! steps of the slow group's own size.
//!
//! The projector onto the slow subspace is `P = (I + sign(M + c I)) / 2` with the cut `c`
//! between the groups (the eigenvalues `lambda + c` of the slow group have positive real
//! parts, the fast group's negative ones), the matrix sign function by Newton's iteration
//! `X <- (mu X + (mu X)^-1) / 2` with Higham's norm scaling `mu`. An orthonormal basis `V`
//! of its range (the leading left singular vectors of `P`) gives the slow system
//! `S = V^T M V`; [`Split::residual`] is how far `M V = V S` and `P^2 = P` are from holding,
//! which the accuracy adds.

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};

/// The cut between the groups: its projector and the two invariant subspaces' systems.
pub(super) struct Split {
    /// `P`, the projector onto the slow invariant subspace.
    pub projector: Mat<f64>,
    /// `V` (`k x k_s`): orthonormal columns spanning the range of `P`.
    pub slow_basis: Mat<f64>,
    /// `S = V^T M V`.
    pub slow: Mat<f64>,
    /// `W` (`k x (k - k_s)`): orthonormal columns spanning the range of `I - P`.
    pub fast_basis: Mat<f64>,
    /// `F = W^T M W`.
    pub fast: Mat<f64>,
    /// The slowest decay rate of the fast group.
    pub fast_rate: f64,
    /// `||M V - V S||_1 / ||M||_1 + ||M W - W F||_1 / ||M||_1 + ||P^2 - P||_1`.
    pub residual: f64,
}

/// The least ratio of decay rates across the cut.
const GAP: f64 = 4.0;
/// Steps a split must save: it is taken when the two levels need at most a quarter of the
/// steps of one.
const SAVING: f64 = 4.0;

/// 1-norm (largest column sum).
pub(super) fn norm1(m: MatRef<'_, f64>) -> f64 {
    (0..m.ncols())
        .map(|j| (0..m.nrows()).map(|i| m[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The cut worth taking for the eigenvalues `eig` of `M` (`norm` its 1-norm), or `None`:
/// steps of `1 / ||M||` last until the slowest rate `r_0` has decayed, about
/// `norm / r_0` of them; with the fast group `r >= r_(i+1)` cut off after `1 / r_(i+1)`, the
/// slow group then takes about `2 max_slow |lambda| / r_0` more. Returns the cut `c`.
pub(super) fn choose_cut(eig: &[num_complex::Complex64], norm: f64) -> Option<f64> {
    let mut rates: Vec<(f64, f64)> = eig.iter().map(|z| (-z.re, z.norm())).collect();
    rates.sort_by(|a, b| a.0.total_cmp(&b.0));
    let r0 = rates.first()?.0;
    if !(r0 > 0.0) {
        return None;
    }
    let whole = norm / r0;
    let mut best: Option<(f64, f64)> = None;
    for i in 0..rates.len() - 1 {
        let (lo, hi) = (rates[i].0, rates[i + 1].0);
        if hi < GAP * lo {
            continue;
        }
        let slow_size = rates[..=i].iter().map(|r| r.1).fold(0.0, f64::max);
        let cost = norm / hi + 2.0 * slow_size / r0;
        if cost * SAVING <= whole && best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, (lo * hi).sqrt()));
        }
    }
    best.map(|(_, cut)| cut)
}

/// The split at the cut `c` of `M` with eigenvalues `eig`, or `None` if the iteration does
/// not converge or the projector is not one (a group straddling the cut).
pub(super) fn split(m: MatRef<'_, f64>, eig: &[num_complex::Complex64], cut: f64) -> Option<Split> {
    let k = m.nrows();
    let slow_count = eig.iter().filter(|z| -z.re < cut).count();
    let fast_rate = eig
        .iter()
        .map(|z| -z.re)
        .filter(|r| *r >= cut)
        .fold(f64::INFINITY, f64::min);
    let eye = Mat::<f64>::identity(k, k);
    let mut x = Mat::from_fn(k, k, |i, j| m[(i, j)] + if i == j { cut } else { 0.0 });
    let mut converged = false;
    let mut last_change = f64::INFINITY;
    for iteration in 0..100 {
        let inv = x.partial_piv_lu().solve(&eye);
        if !crate::dense::all_finite(inv.as_ref()) {
            return None;
        }
        // Higham's scaling while far from convergence
        let mu = if iteration < 20 {
            (inv.norm_l2() / x.norm_l2()).sqrt()
        } else {
            1.0
        };
        let next = Mat::from_fn(k, k, |i, j| 0.5 * (mu * x[(i, j)] + inv[(i, j)] / mu));
        let change = norm1((&next - &x).as_ref());
        let size = norm1(next.as_ref());
        x = next;
        // converged, or stalled at the rounding floor of a non-normal matrix
        if change <= 1e-14 * size
            || (iteration >= 20 && change >= 0.5 * last_change && change <= 1e-8 * size)
        {
            converged = true;
            break;
        }
        last_change = change;
    }
    if !converged {
        return None;
    }
    let projector = Mat::from_fn(k, k, |i, j| 0.5 * (eye[(i, j)] + x[(i, j)]));
    let trace: f64 = (0..k).map(|i| projector[(i, i)]).sum();
    let idempotence = norm1((&projector * &projector - &projector).as_ref());
    if (trace - slow_count as f64).abs() > 0.1 || slow_count == 0 || slow_count == k {
        return None;
    }
    if !(idempotence <= 1e-6) {
        return None;
    }
    let range = |p: &Mat<f64>, rank: usize| -> Option<(Mat<f64>, Mat<f64>, f64)> {
        let svd = p.svd().ok()?;
        let basis = svd.U().subcols(0, rank).to_owned();
        let system = basis.transpose() * m * &basis;
        let invariance = norm1((m * &basis - &basis * &system).as_ref()) / norm1(m);
        Some((basis, system, invariance))
    };
    let (slow_basis, slow, slow_residual) = range(&projector, slow_count)?;
    let (fast_basis, fast, fast_residual) = range(&(&eye - &projector), k - slow_count)?;
    Some(Split {
        projector,
        slow_basis,
        slow,
        fast_basis,
        fast,
        fast_rate,
        residual: slow_residual + fast_residual + idempotence,
    })
}
