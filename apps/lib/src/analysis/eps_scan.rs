//! The second method for the stable range of `eps`: a scan of the poles on a dense
//! logarithmic grid of `eps` with bisection at every change, independent of the crossing
//! conditions of [`super::eps_range`] and of faer's eigenvalue solver.
//!
//! The poles are nalgebra's (the real Schur form by Francis double-shift QR) of the
//! time-scaled, shifted closed loop: `(A(eps) - I) / T` for the sampled loop (eigenvalues
//! `s~` with `z = 1 + T s~`, stable iff `Re s~ + T |s~|^2 / 2 < 0`), `A(eps) t_0` for the
//! continuous one (`t_0` the inverse of the largest entry of `A(nominal)`, stable iff the
//! real parts are negative), both in the balanced coordinates of
//! [`super::loop_model::ClosedLoop`]. From the loop's own `eps` the scan steps by
//! `10^(1 / per_decade)` down to [`EPS_FLOOR`] and up until stability changes; each change
//! is bisected to `1e-12` relative. A scan can miss an island narrower than its step; it
//! assumes nothing else.
//!
//! `geso tune` scans every design it ranks; the tests compare the two methods on random
//! loops over every documented range.

use super::eps_range::EPS_FLOOR;
use super::loop_model::{ClosedLoop, LoopError};
use nalgebra::DMatrix;

/// The segment of `eps` around the loop's own on which the scan sees stability constant.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanRange {
    /// lower end: a change, or with `low_is_bound` as far as the scan resolved
    pub low: f64,
    /// the scan stopped at `low` without a change: [`EPS_FLOOR`], or a margin inside its
    /// resolution
    pub low_is_bound: bool,
    /// upper end: a change, or with `high_is_bound` as far as the scan resolved
    pub high: f64,
    /// the scan stopped at `high` without a change: the ceiling, the solver's range, or a
    /// margin inside its resolution
    pub high_is_bound: bool,
    /// stability at the loop's own `eps`
    pub nominal_stable: bool,
}

/// The poles' margin at `eps` in the scaled model (negative iff stable) and its
/// resolution, `1e-11 ||M||_F`.
fn margin(cl: &ClosedLoop, eps: f64, t0: f64) -> Result<(f64, f64), LoopError> {
    let n = cl.a0.nrows();
    let sampled = cl.sample_time;
    let m = DMatrix::from_fn(n, n, |i, j| {
        (cl.a0_shift[(i, j)] + eps * cl.b_eps[(i, 0)] * cl.k_row[(0, j)]) / t0
    });
    if m.iter().any(|v| !v.is_finite()) {
        return Err(LoopError::Eigen);
    }
    let resolution = 1e-11 * m.norm();
    let schur = nalgebra::linalg::Schur::try_new(m, 1e-15, 100_000).ok_or(LoopError::Eigen)?;
    let margin = schur
        .complex_eigenvalues()
        .iter()
        .map(|s| match sampled {
            Some(t) => s.re + 0.5 * t * s.norm_sqr(),
            None => s.re,
        })
        .fold(f64::NEG_INFINITY, f64::max);
    Ok((margin, resolution))
}

/// Bisection of a stability change between `lo` and `hi` in `log eps`.
fn bisect(
    f: &impl Fn(f64) -> Result<(f64, f64), LoopError>,
    mut lo: f64,
    mut hi: f64,
) -> Result<f64, LoopError> {
    let at_lo = f(lo)?.0 < 0.0;
    while hi / lo - 1.0 > 1e-12 {
        let mid = (lo * hi).sqrt();
        if mid <= lo || mid >= hi {
            break;
        }
        if (f(mid)?.0 < 0.0) == at_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok((lo * hi).sqrt())
}

/// One end: steps from `from` by `factor` until the verdict changes (bisected), the margin
/// falls inside its resolution, or `limit` is passed (a bound).
fn end(
    f: &impl Fn(f64) -> Result<(f64, f64), LoopError>,
    from: f64,
    stable: bool,
    factor: f64,
    limit: f64,
) -> Result<(f64, bool), LoopError> {
    let mut last = from;
    loop {
        let p = if factor > 1.0 {
            (last * factor).min(limit)
        } else {
            (last * factor).max(limit)
        };
        if p == last {
            return Ok((last, true));
        }
        match f(p) {
            Ok((m, r)) if m.abs() > r => {
                if (m < 0.0) != stable {
                    let (lo, hi) = if p < last { (p, last) } else { (last, p) };
                    return Ok((bisect(f, lo, hi)?, false));
                }
                last = p;
            }
            _ => return Ok((last, true)),
        }
    }
}

/// The scale `t_0` of the model (see the module docs).
fn time_scale(cl: &ClosedLoop) -> f64 {
    match cl.sample_time {
        Some(t) => t,
        None => {
            let largest = (0..cl.a.nrows())
                .flat_map(|i| (0..cl.a.ncols()).map(move |j| (i, j)))
                .map(|(i, j)| cl.a[(i, j)].abs())
                .fold(0.0, f64::max);
            1.0 / largest.max(f64::MIN_POSITIVE)
        }
    }
}

/// The scan's verdict at one `eps`: `Some(stable)`, or `None` inside its resolution. A
/// change the scan's grid stepped over (an island narrower than its step) is confirmed by
/// the verdicts on either side of it.
pub fn verdict_at(cl: &ClosedLoop, eps: f64) -> Option<bool> {
    match margin(cl, eps, time_scale(cl)) {
        Ok((m, r)) if m.abs() > r => Some(m < 0.0),
        _ => None,
    }
}

/// The first `eps` in `[lo, hi]` (its ends, and 40 points per decade between) where the
/// scan does not find the loop stable (unstable, or no verdict), if any: the check `geso
/// tune` makes of every design it accepts.
pub fn unstable_in(cl: &ClosedLoop, lo: f64, hi: f64) -> Option<f64> {
    let steps = ((hi / lo).log10() * 40.0).ceil().max(1.0) as usize;
    (0..=steps)
        .map(|k| lo * (hi / lo).powf(k as f64 / steps as f64))
        .find(|&e| verdict_at(cl, e) != Some(true))
}

/// The scan (see the module docs) with `per_decade` points per decade, upward to
/// `ceiling`.
pub fn scan_range(cl: &ClosedLoop, per_decade: f64, ceiling: f64) -> Result<ScanRange, LoopError> {
    let nominal = cl.eps;
    let t0 = time_scale(cl);
    let f = |eps: f64| margin(cl, eps, t0);
    let (m, r) = f(nominal)?;
    if m.abs() <= r {
        return Err(LoopError::Unresolved(format!(
            "scan: the margin {m:e} at the loop's eps lies inside its resolution {r:e}"
        )));
    }
    let nominal_stable = m < 0.0;
    let step = 10f64.powf(1.0 / per_decade);
    let (low, low_is_bound) = end(&f, nominal, nominal_stable, 1.0 / step, EPS_FLOOR)?;
    let (high, high_is_bound) = end(&f, nominal, nominal_stable, step, ceiling)?;
    Ok(ScanRange {
        low,
        low_is_bound,
        high,
        high_is_bound,
        nominal_stable,
    })
}
