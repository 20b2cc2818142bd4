//! Golden-section minimization of a unimodal function of one variable (the decay-rate and
//! eigenvalue-bound line searches of the bounds).
//!
//! ```
//! use observer_design::search::golden_min;
//! let (x, fx) = golden_min(|x| Ok::<_, ()>((x - 0.3) * (x - 0.3)), 0.0, 1.0, 1e-9).unwrap();
//! assert!((x - 0.3).abs() < 1e-8 && fx < 1e-16);
//! ```

/// Minimizes `f` on `[lo, hi]` until the bracket is shorter than `tol`; returns the best
/// point evaluated and its value. An error of `f` stops the search.
pub fn golden_min<E>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    mut lo: f64,
    mut hi: f64,
    tol: f64,
) -> Result<(f64, f64), E> {
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - golden * (hi - lo);
    let mut x2 = lo + golden * (hi - lo);
    let (mut f1, mut f2) = (f(x1)?, f(x2)?);
    while hi - lo > tol {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - golden * (hi - lo);
            f1 = f(x1)?;
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + golden * (hi - lo);
            f2 = f(x2)?;
        }
    }
    Ok(if f1 <= f2 { (x1, f1) } else { (x2, f2) })
}
