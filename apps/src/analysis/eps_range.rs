//! The range of input-gain errors `eps` (plant gain over model gain) for which a loop is
//! stable, by the eigenvalue crossing conditions of the parametrized closed loop, which
//! cannot miss a crossing.
//!
//! The closed loop is `A(eps) = A_0 + eps b k^T` ([`ClosedLoop`]). Stability can only change
//! where an eigenvalue crosses the boundary:
//!
//! * sampled: `|lambda| = 1`. Then `lambda_i lambda_j = 1` for a pair (the eigenvalue and its
//!   conjugate, or a real `+-1` with itself), so the Stein operator `X -> A X A^T - X` on
//!   symmetric matrices is singular (its eigenvalues are `lambda_i lambda_j - 1`, `i <= j`,
//!   with the eigenvectors `v_i v_j^T + v_j v_i^T`; the symmetric half of the Kronecker
//!   product `A (x) A - I`, `n (n + 1) / 2` instead of `n^2` unknowns);
//! * continuous: `Re lambda = 0`. Then `lambda_i + lambda_j = 0`, so the Lyapunov operator
//!   `X -> A X + X A^T` on symmetric matrices (the Kronecker sum's symmetric half) is
//!   singular.
//!
//! With `eps = e_0 + delta` around a point `e_0` where that matrix is regular, the singular
//! points are a quadratic (sampled) or linear (continuous) eigenvalue problem in `delta`,
//! solved as a standard eigenvalue problem in `mu = 1 / delta` (companion form of size
//! `n (n + 1)`, or `n (n + 1) / 2`). Every real root is a candidate; the ones across which the spectral
//! radius (or the largest real part) really passes the boundary are the crossings (the
//! others come from pairs like `lambda`, `1 / lambda`, both real), each refined by 30
//! bisections of a bracket of `1e-7` relative. Stability is constant between crossings.
//!
//! ```
//! use geso::analysis::{eps_range::stable_range, loop_model::AxisLoop};
//! let axis = AxisLoop::paper(1.0, Some(50e-6)).unwrap();
//! let r = stable_range(&axis.sampled().unwrap()).unwrap();
//! assert!(r.low > 0.5 && r.low < 0.7 && r.high > 2.0 && r.high < 3.0);
//! ```

use super::loop_model::{ClosedLoop, LoopError};
use faer::linalg::solvers::Solve;
use faer::Mat;
use serde::Serialize;

/// The stable range of `eps` containing the model's own (`eps = 1`, or the loop's `eps`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpsRange {
    /// lower end (`0` when the loop is stable for every small `eps > 0`)
    pub low: f64,
    /// upper end (`f64::INFINITY` when there is none)
    pub high: f64,
    /// every crossing found, ascending
    pub crossings: Vec<f64>,
    /// whether the loop is stable at `eps = 1` (else `low` and `high` bound the unstable
    /// segment containing it)
    pub nominal_stable: bool,
}

/// The matrix of a linear map `T` of symmetric `n x n` matrices to symmetric ones, in the
/// coordinates of their upper triangles (`n (n + 1) / 2` of them, basis `E_ij + E_ji`).
fn symmetric_operator(n: usize, t: impl Fn(&Mat<f64>) -> Mat<f64>) -> Mat<f64> {
    let pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (i..n).map(move |j| (i, j))).collect();
    let mut m = Mat::<f64>::zeros(pairs.len(), pairs.len());
    for (col, &(i, j)) in pairs.iter().enumerate() {
        let mut basis = Mat::<f64>::zeros(n, n);
        basis[(i, j)] = 1.0;
        basis[(j, i)] = 1.0;
        let image = t(&basis);
        for (row, &(p, q)) in pairs.iter().enumerate() {
            m[(row, col)] = image[(p, q)];
        }
    }
    m
}

/// The stable range of `eps` around `eps = 1` (see the module docs).
pub fn stable_range(cl: &ClosedLoop) -> Result<EpsRange, LoopError> {
    let n = cl.a0.nrows();
    let b1 = &cl.b_eps * &cl.k_row;
    let sampled = cl.sample_time.is_some();
    let mut candidates = Vec::new();
    // a regular expansion point: the nominal eps, nudged if the Kronecker matrix is singular
    for e0 in [1.0, 1.0 + 1e-3, 1.0 - 7e-4] {
        let a = cl.with_eps(e0);
        // on symmetric X: A X A^T - X (eigenvalues lambda_i lambda_j - 1, i <= j) or
        // A X + X A^T (lambda_i + lambda_j), with A = A(e0) + delta B
        let (k0, k1, k2) = if sampled {
            (
                symmetric_operator(n, |x| &a * x * a.transpose() - x),
                symmetric_operator(n, |x| &a * x * b1.transpose() + &b1 * x * a.transpose()),
                Some(symmetric_operator(n, |x| &b1 * x * b1.transpose())),
            )
        } else {
            (
                symmetric_operator(n, |x| &a * x + x * a.transpose()),
                symmetric_operator(n, |x| &b1 * x + x * b1.transpose()),
                None,
            )
        };
        let lu = k0.partial_piv_lu();
        let x1 = lu.solve(&k1);
        if !x1.col_iter().all(|c| c.iter().all(|v| v.is_finite())) {
            continue;
        }
        let nn = k0.nrows();
        // mu = 1 / delta: mu^2 K0 + mu K1 + K2 = 0 (sampled), mu K0 + K1 = 0 (continuous)
        let companion = match &k2 {
            Some(k2) => {
                let x2 = lu.solve(k2);
                Mat::from_fn(2 * nn, 2 * nn, |i, j| match (i < nn, j < nn) {
                    (true, true) => -x1[(i, j)],
                    (true, false) => -x2[(i, j - nn)],
                    (false, true) => f64::from(i - nn == j),
                    (false, false) => 0.0,
                })
            }
            None => Mat::from_fn(nn, nn, |i, j| -x1[(i, j)]),
        };
        let mus = companion.eigenvalues().map_err(|_| LoopError::Eigen)?;
        let scale = mus.iter().map(|m| m.norm()).fold(0.0, f64::max);
        for mu in mus {
            if mu.norm() <= 1e-12 * scale || mu.im.abs() > 1e-6 * mu.norm() {
                continue;
            }
            let eps = e0 + 1.0 / mu.re;
            if eps.is_finite() && eps > 0.0 {
                candidates.push(eps);
            }
        }
        break;
    }
    let margin = |eps: f64| -> f64 {
        let poles = cl.with_eps(eps).eigenvalues().unwrap_or_default();
        poles
            .iter()
            .map(|z| if sampled { z.norm() - 1.0 } else { z.re })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    candidates.sort_by(f64::total_cmp);
    let mut crossings: Vec<f64> = Vec::new();
    for c in candidates {
        // a crossing changes the sign of the margin across it; a candidate where it does
        // not is a reciprocal pair off the boundary (or a touch that changes nothing)
        let Some((mut lo, mut hi)) = [1e-7, 1e-5]
            .iter()
            .map(|w| (c * (1.0 - w), c * (1.0 + w)))
            .find(|&(lo, hi)| (margin(lo) < 0.0) != (margin(hi) < 0.0))
        else {
            continue;
        };
        let stable_lo = margin(lo) < 0.0;
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if (margin(mid) < 0.0) == stable_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let refined = 0.5 * (lo + hi);
        if crossings
            .last()
            .is_none_or(|&p| (refined - p).abs() > 1e-9 * refined.abs())
        {
            crossings.push(refined);
        }
    }
    let nominal_stable = margin(1.0) < 0.0;
    let low = crossings
        .iter()
        .copied()
        .filter(|&c| c < 1.0)
        .fold(0.0, f64::max);
    let high = crossings
        .iter()
        .copied()
        .filter(|&c| c > 1.0)
        .fold(f64::INFINITY, f64::min);
    Ok(EpsRange {
        low,
        high,
        crossings,
        nominal_stable,
    })
}
