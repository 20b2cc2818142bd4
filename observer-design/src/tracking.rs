//! The closed-loop tracking-error bound of law (10) with the observer's errors.
//!
//! With `tau = M (q''^r + kd (q'^r - q'^) + kp (q^r - q^) - xi^)` and the plant
//! `q'' = M^-1 tau + xi` (exact input gain), the tracking error `eps = q - q^r` obeys
//!
//! ```text
//! eps'' + kd eps' + kp eps = kp e_1 + kd e_2 + e_3        (e = eta - eta^, the observer error)
//! ```
//!
//! (the paper's (11) writes the right-hand side `kd q~' + xi~`; the `kp e_1` term is there
//! when the law uses the estimated position, as this crate's controller does). The observer
//! error is driven by `xi^(m)`, so `|eps| <= kappa ||h_eps||_1`, the L1 norm of the impulse
//! response of the cascade from `xi^(m)` to `eps`: the exact worst case, computed by
//! [`crate::l1::impulse_l1`] on the cascade with the observer block in the state-scaled
//! coordinates `e = S e_bar`, `S = diag(w^k)`, `w = max |s_i|` (well conditioned at any
//! bandwidth).
//!
//! ```
//! use observer_design::{placement::chain_gains, tracking::tracking_worst_case, PoleSet};
//! let poles = PoleSet::bandwidth(7, 300.0).unwrap();
//! let w0 = 4.0 * std::f64::consts::PI;
//! let b = tracking_worst_case(&poles, &chain_gains(&poles), w0 * w0, 1.4 * w0, 1.0).unwrap();
//! assert!(b > 0.0 && b.is_finite());
//! ```

use crate::l1::{impulse_l1, L1Error};
use crate::model::scaled_axis_error_matrix;
use crate::poles::PoleSet;
use faer::Mat;

/// The cascade `(A, b)` of the module docs; the tracking error is state `m + 2`.
pub fn cascade(poles: &PoleSet, gains: &[f64], kp: f64, kd: f64) -> (Mat<f64>, Vec<f64>) {
    let n = gains.len();
    let (a_bar, w) = scaled_axis_error_matrix(poles, gains);
    // states: e_bar (n), eps, eps'; e_k = w^k e_bar_k, e_bar' = w A_bar e_bar + w^-(n-1) b xi
    let dim = n + 2;
    let mut a = Mat::<f64>::zeros(dim, dim);
    for i in 0..n {
        for j in 0..n {
            a[(i, j)] = w * a_bar[(i, j)];
        }
    }
    a[(n, n + 1)] = 1.0;
    a[(n + 1, n)] = -kp;
    a[(n + 1, n + 1)] = -kd;
    a[(n + 1, 0)] = kp;
    if n > 1 {
        a[(n + 1, 1)] = kd * w;
    }
    if n > 2 {
        a[(n + 1, 2)] = w * w;
    }
    let mut b = vec![0.0; dim];
    b[n - 1] = w.powi(-(n as i32 - 1));
    (a, b)
}

/// `kappa ||h_eps||_1` for the chain observer (`gains` placing `poles`) and the gains
/// `kp`, `kd` of law (10).
pub fn tracking_worst_case(
    poles: &PoleSet,
    gains: &[f64],
    kp: f64,
    kd: f64,
    kappa: f64,
) -> Result<f64, L1Error> {
    let n = gains.len();
    let (a, b) = cascade(poles, gains, kp, kd);
    let r = impulse_l1(a.as_ref(), &b)?;
    Ok(kappa * r.values[n])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bang_bang::aligned_bang_bang;
    use crate::placement::chain_gains;

    #[test]
    fn the_aligned_bang_bang_input_reaches_the_tracking_worst_case() {
        for (m, w) in [(1usize, 50.0), (3, 100.0)] {
            let poles = PoleSet::bandwidth(m + 2, w).unwrap();
            let gains = chain_gains(&poles);
            let w0 = 4.0 * std::f64::consts::PI;
            let (kp, kd) = (w0 * w0, 1.4 * w0);
            let exact = tracking_worst_case(&poles, &gains, kp, kd, 1.0).unwrap();
            let (a, b) = cascade(&poles, &gains, kp, kd);
            let sim = aligned_bang_bang(a.as_ref(), &b, m + 2, 1.0, 4.0);
            assert!(sim <= exact * (1.0 + 1e-9), "m = {m}: {sim:e} > {exact:e}");
            assert!(sim >= exact * 0.995, "m = {m}: {sim:e} far below {exact:e}");
        }
    }
}
