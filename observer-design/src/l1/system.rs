//! `int_0^inf |c_j^T e^(M t) z| dt` for every row `c_j` of `C`: exact steps, the tail bound,
//! and the split into time scales (see the parent module).

use super::poly::abs_poly_integral;
use super::split::{choose_cut, norm1, split};
use super::{flush_negligible, L1Error};
use crate::dense::balance;
use faer::{Mat, MatRef};

/// Terms of the Taylor series of one step (`||M dt||_1 <= 1`: the remainder is below
/// `e / 19!`, 8e-18 of the state).
const TERMS: usize = 18;
/// The rest of the integral (the tail bound, a cut-off fast part) may reach this fraction of
/// the accumulated value.
const TAIL: f64 = 1e-13;

/// The integrals of one system: upper bounds and how much they may exceed the truth.
pub(super) struct Part {
    /// Upper bound of every integral.
    pub values: Vec<f64>,
    /// The most each value exceeds the integral by (tail and cut-off bounds).
    pub slack: Vec<f64>,
    /// A relative allowance for rounding and for the splits' residuals.
    pub relative: f64,
    /// Steps taken, this level and below.
    pub steps: usize,
}

/// `K = 2^p` with `||E^K||_1 <= q <= 1/2`, and `G = prod_(b < p) max(1, ||E^(2^b)||_1)`,
/// which bounds `||E^r||_1` for every `r < K`; `None` if no power up to `2^40` contracts.
fn contraction_1(e: &Mat<f64>) -> Option<(f64, f64, f64)> {
    let mut p = e.clone();
    let (mut k, mut growth) = (1.0, 1.0_f64);
    for _ in 0..=40 {
        let nrm = norm1(p.as_ref());
        if !nrm.is_finite() {
            return None;
        }
        if nrm <= 0.5 {
            return Some((k, nrm, growth));
        }
        growth *= nrm.max(1.0);
        p = &p * &p;
        k *= 2.0;
    }
    None
}

/// One exact step of length `dt`: the Taylor coefficients of `z(t + s dt)` in `s`, each
/// output's `|c_j^T z|` integrated as a polynomial (an upper bound), and `z` moved on.
struct ExactStep {
    nonzeros: Vec<(usize, usize, f64)>,
    taylor: Vec<f64>,
    coef: Vec<f64>,
}

impl ExactStep {
    fn new(m: &Mat<f64>, dt: f64) -> Self {
        let n = m.nrows();
        let nonzeros = (0..n)
            .flat_map(|r| (0..n).map(move |c| (r, c)))
            .filter_map(|(r, c)| {
                let v = m[(r, c)] * dt;
                (v != 0.0).then_some((r, c, v))
            })
            .collect();
        Self {
            nonzeros,
            taylor: vec![0.0; (TERMS + 1) * n],
            coef: vec![0.0; TERMS + 1],
        }
    }

    /// Adds `dt int_0^1 |c_j^T z(t + s dt)| ds` (upper bound) to `acc[j]` and moves `z`;
    /// `c[j]` holds the nonzeros `(column, value)` of output `j`.
    fn take(&mut self, z: &mut [f64], c: &[Vec<(usize, f64)>], dt: f64, acc: &mut [f64]) {
        let n = z.len();
        let taylor = &mut self.taylor;
        taylor[..n].copy_from_slice(z);
        for i in 0..TERMS {
            let (done, rest) = taylor.split_at_mut((i + 1) * n);
            let cur = &done[i * n..];
            let next = &mut rest[..n];
            next.fill(0.0);
            for &(r, col, v) in &self.nonzeros {
                next[r] += v * cur[col];
            }
            let inv = 1.0 / (i + 1) as f64;
            next.iter_mut().for_each(|v| *v *= inv);
        }
        for (a, row) in acc.iter_mut().zip(c) {
            for (i, cf) in self.coef.iter_mut().enumerate() {
                let t = &taylor[i * n..(i + 1) * n];
                *cf = row.iter().map(|&(col, v)| v * t[col]).sum();
            }
            *a += dt * abs_poly_integral(&self.coef);
        }
        for (r, zr) in z.iter_mut().enumerate() {
            *zr = (0..=TERMS).map(|i| taylor[i * n + r]).sum();
        }
    }
}

/// `e^(M dt)` by the truncated series.
fn step_matrix(m: &Mat<f64>, dt: f64) -> Mat<f64> {
    let n = m.nrows();
    let mut e = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    for k in 1..=TERMS {
        term = (m * &term) * faer::Scale(dt / k as f64);
        e += &term;
    }
    e
}

/// The integrals `int_0^inf |c_j^T e^(M t) z| dt`, `budget` the steps still allowed.
pub(super) fn integrate(
    m: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    z: &[f64],
    budget: usize,
) -> Result<Part, L1Error> {
    let (k, outputs) = (m.nrows(), c.nrows());
    let bal = balance(m);
    let d = &bal.scale;
    let mb = bal.matrix;
    // M = D B D^-1: z = D z_b, C z = (C D) z_b
    let mut x: Vec<f64> = (0..k).map(|i| z[i] / d[i]).collect();
    let cb = Mat::from_fn(outputs, k, |j, i| c[(j, i)] * d[i]);
    let rows: Vec<Vec<(usize, f64)>> = (0..outputs)
        .map(|j| {
            (0..k)
                .filter(|&i| cb[(j, i)] != 0.0)
                .map(|i| (i, cb[(j, i)]))
                .collect()
        })
        .collect();
    let cnorm: Vec<f64> = (0..outputs)
        .map(|j| (0..k).map(|i| cb[(j, i)].abs()).fold(0.0, f64::max))
        .collect();
    let norm = norm1(mb.as_ref());
    if norm == 0.0 || !norm.is_finite() {
        return Err(L1Error::NotStable);
    }
    let dt = 1.0 / norm;
    let e = step_matrix(&mb, dt);
    let (window, q, growth) = contraction_1(&e).ok_or(L1Error::NotStable)?;
    let eig = mb.eigenvalues().map_err(|_| L1Error::NotStable)?;
    if !eig.iter().all(|z| z.re < 0.0) {
        return Err(L1Error::NotStable);
    }
    let slowest = eig.iter().map(|z| -z.re).fold(f64::INFINITY, f64::min);
    // the rounding of M itself (a backward error of a few eps ||M||) moves the slowest
    // decay rate, which the integral is inversely proportional to, by up to eps ||M||
    let conditioning = 8.0 * f64::EPSILON * norm / slowest;
    let cut = choose_cut(&eig, norm).and_then(|cut| split(mb.as_ref(), &eig, cut));
    let mut exact = ExactStep::new(&mb, dt);
    let mut acc = vec![0.0; outputs];
    let mut steps = 0usize;
    let rounding = |steps: usize| 64.0 * f64::EPSILON * (steps as f64).sqrt() + conditioning;
    loop {
        if steps >= budget {
            return Err(L1Error::TooSlow { steps });
        }
        exact.take(&mut x, &rows, dt, &mut acc);
        steps += 1;
        let xn: f64 = x.iter().map(|v| v.abs()).sum();
        flush_negligible(&mut x, xn);
        // rigorous tail: ||e^(M s)||_1 <= e for s <= dt, ||E^r||_1 <= G for r < K and
        // ||E^K||_1 <= q, so int_t^inf ||z|| <= e dt K G ||z(t)|| / (1 - q)
        let tail: Vec<f64> = (0..outputs)
            .map(|j| cnorm[j] * std::f64::consts::E * dt * window * growth * xn / (1.0 - q))
            .collect();
        if (0..outputs).all(|j| tail[j] <= TAIL * acc[j] || tail[j] <= f64::MIN_POSITIVE) {
            let values = (0..outputs).map(|j| acc[j] + tail[j]).collect();
            return Ok(Part {
                values,
                slack: tail,
                relative: rounding(steps),
                steps,
            });
        }
        let Some(s) = &cut else { continue };
        // the fast part (I - P) z: once it is negligible beside the value (estimated at
        // its decay rate), or once its group has decayed by e^-100, the slow part goes on
        // alone and the fast part's own integral is added (rigorously, by the same method)
        let pz: Vec<f64> = (0..k)
            .map(|r| (0..k).map(|col| s.projector[(r, col)] * x[col]).sum())
            .collect();
        let fast_norm: f64 = (0..k).map(|r| (x[r] - pz[r]).abs()).sum();
        let negligible = (0..outputs)
            .all(|j| cnorm[j] * fast_norm / s.fast_rate <= 1e-14 * acc[j] || cnorm[j] == 0.0);
        if !negligible && steps as f64 * dt * s.fast_rate < 100.0 {
            continue;
        }
        let project = |basis: &Mat<f64>, v: &[f64]| -> Vec<f64> {
            (0..basis.ncols())
                .map(|a| (0..k).map(|r| basis[(r, a)] * v[r]).sum())
                .collect()
        };
        let fz: Vec<f64> = (0..k).map(|r| x[r] - pz[r]).collect();
        let slow = integrate(
            s.slow.as_ref(),
            (&cb * &s.slow_basis).as_ref(),
            &project(&s.slow_basis, &pz),
            budget - steps,
        )?;
        let fast = integrate(
            s.fast.as_ref(),
            (&cb * &s.fast_basis).as_ref(),
            &project(&s.fast_basis, &fz),
            budget - steps - slow.steps,
        )?;
        // |h| <= |h_slow| + |h_fast| and |h| >= |h_slow| - |h_fast|
        let values = (0..outputs)
            .map(|j| acc[j] + slow.values[j] + fast.values[j])
            .collect();
        let slack = (0..outputs)
            .map(|j| slow.slack[j] + 2.0 * fast.values[j])
            .collect();
        return Ok(Part {
            values,
            slack,
            relative: rounding(steps).max(slow.relative) + s.residual,
            steps: steps + slow.steps + fast.steps,
        });
    }
}
