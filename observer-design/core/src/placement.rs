//! Single-output pole placement, and the chain's gains in closed form.
//!
//! * [`chain_gains`]: the per-axis stage observer. `A~ = N - l e_1^T` is a companion matrix
//!   whose characteristic polynomial is `s^n + l_1 s^(n-1) + ... + l_n`, so the gains *are*
//!   the coefficients of `prod (s - s_i)`; for a bandwidth design `l_k = C(m+2, k) w_o^k`.
//!   The expansion is cancellation-free for stable poles (see [`crate::poles`]).
//! * [`single_output`]: any observable `(A, c)` with one output. The pair is balanced, then
//!   reduced by orthogonal (Householder) similarities to observer-Hessenberg form
//!   (`U^T A^T U = H` upper Hessenberg, `U^T c^T = gamma e_1`). In that form the
//!   controllability matrix of `(H, e_1)` is triangular, and the gain is
//!   `k^T = e_n^T p(H) / (gamma prod h_{i+1,i})`, evaluated as a row recursion over the real
//!   factors of `p` with one normalization by a subdiagonal entry per step so that nothing
//!   over- or underflows. No observability matrix is formed or inverted. For an integrator
//!   chain the reduction is exact and so is the result.
//!
//! ```
//! use observer_core::dense::Square;
//! use observer_core::placement::{chain_gains, single_output};
//! use observer_core::poles::PoleSet;
//! // m = 1 (classical ESO), w_o = 10: gains 3 w, 3 w^2, w^3
//! let poles = PoleSet::bandwidth(3, 10.0).unwrap();
//! assert_eq!(chain_gains(&poles), vec![30.0, 300.0, 1000.0]);
//! // the general route on the chain itself reproduces them
//! let chain = Square::from_fn(3, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
//! let l = single_output(&chain, &[1.0, 0.0, 0.0], poles.as_slice()).unwrap();
//! assert_eq!(l, vec![30.0, 300.0, 1000.0]);
//! ```

use crate::dense::{balance_in_place, Square};
use crate::householder::Reflector;
use crate::poles::PoleSet;
use num_complex::Complex64;

/// Errors of the pole-placement algorithms (the single-output route here never returns
/// `Poles` or `Inaccurate`: `observer-design`'s multi-output placement does).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlacementError {
    /// Matrix shapes do not fit.
    #[error("matrix shapes do not fit: {detail}")]
    Shape {
        /// what is wrong
        detail: String,
    },
    /// NaN or infinite entries.
    #[error("the matrix {which} holds NaN or infinite entries")]
    NonFinite {
        /// matrix name
        which: &'static str,
    },
    /// Wrong number of poles.
    #[error("{got} poles given for a state of dimension {expected}")]
    PoleCount {
        /// needed
        expected: usize,
        /// given
        got: usize,
    },
    /// The pair is not observable.
    #[error("the pair (A, C) is not observable: {unobservable} of {n} directions are invisible, so their poles cannot be moved")]
    Unobservable {
        /// state dimension
        n: usize,
        /// unobservable dimension found
        unobservable: usize,
    },
    /// The poles are not a self-conjugate set.
    #[error("{detail}")]
    Poles {
        /// what is wrong
        detail: String,
    },
    /// The computed gain does not reproduce the requested polynomial.
    #[error("pole placement is numerically unreliable for this pair: the best gain found reaches a relative pole error of {error:.1e}, above 1e-8 (a Jordan block: of its characteristic polynomial, above 1e-10)")]
    Inaccurate {
        /// largest relative coefficient error
        error: f64,
    },
}

/// Gains of one axis of the stage observer: the coefficients `c_1..c_n` of the
/// characteristic polynomial of `poles` (exact structure, see module docs).
///
/// ```
/// use observer_core::{placement::chain_gains, poles::PoleSet};
/// // (s + 1)(s + 2)(s + 3) = s^3 + 6 s^2 + 11 s + 6
/// let l = chain_gains(&PoleSet::parse_list("-1,-2,-3").unwrap());
/// assert_eq!(l, vec![6.0, 11.0, 6.0]);
/// ```
pub fn chain_gains(poles: &PoleSet) -> Vec<f64> {
    poles.char_poly()[1..].to_vec()
}

/// Single-output observer gain `l` (length `n`) with `eig(A - l c) = poles` for poles
/// ordered by [`crate::poles::conjugate_ordered`] (every [`PoleSet`] is); see module docs.
pub fn single_output(
    a: &Square,
    c: &[f64],
    poles: &[Complex64],
) -> Result<Vec<f64>, PlacementError> {
    let n = a.dim();
    if c.len() != n {
        return Err(PlacementError::Shape {
            detail: format!("C is 1x{}, it must have {n} columns", c.len()),
        });
    }
    if !a.all_finite() {
        return Err(PlacementError::NonFinite { which: "A" });
    }
    if !c.iter().all(|v| v.is_finite()) {
        return Err(PlacementError::NonFinite { which: "C" });
    }
    if poles.len() != n {
        return Err(PlacementError::PoleCount {
            expected: n,
            got: poles.len(),
        });
    }
    let mut balanced = a.clone();
    let d = balance_in_place(&mut balanced, n);
    // Dual pair (F, g) = (A_b^T, (c D)^T).
    let mut f = balanced.transpose();
    let mut g: Vec<f64> = (0..n).map(|i| c[i] * d[i]).collect();
    let mut u = Square::identity(n);
    let h0 = Reflector::new(&g);
    h0.apply_vec(&mut g);
    h0.apply_left(&mut f, 0, n);
    h0.apply_right(&mut f, 0, n);
    h0.apply_right(&mut u, 0, n);
    let gamma = g[0];
    for k in 0..n.saturating_sub(2) {
        let x: Vec<f64> = (k + 1..n).map(|i| f[(i, k)]).collect();
        let h = Reflector::new(&x);
        h.apply_left(&mut f, k + 1, n);
        h.apply_right(&mut f, k + 1, n);
        h.apply_right(&mut u, k + 1, n);
        for i in k + 2..n {
            f[(i, k)] = 0.0;
        }
    }
    let scale = f.norm_frobenius().max(gamma.abs());
    let tol = 16.0 * (n as f64) * f64::EPSILON * scale;
    if !(gamma.abs() > tol) {
        return Err(PlacementError::Unobservable { n, unobservable: n });
    }
    for i in 0..n.saturating_sub(1) {
        if !(f[(i + 1, i)].abs() > tol) {
            return Err(PlacementError::Unobservable {
                n,
                unobservable: n - 1 - i,
            });
        }
    }
    // Row recursion r^T <- r^T (H - s I) / h, leading entry kept at 1.
    let mut r = vec![0.0; n];
    r[n - 1] = 1.0;
    let mut step = 0usize; // number of linear factors applied
    let divisor = |step: usize, f: &Square| -> f64 {
        // after `step` factors, the leading nonzero of r moves to n-1-step
        if step < n {
            f[(n - step, n - step - 1)]
        } else {
            1.0
        }
    };
    // (r^T H)_j = sum_{i <= j+1} r_i h_ij  (H upper Hessenberg)
    let row_times_h = |r: &[f64], f: &Square| -> Vec<f64> {
        (0..n)
            .map(|j| (0..n.min(j + 2)).map(|i| r[i] * f[(i, j)]).sum::<f64>())
            .collect()
    };
    for fac in crate::poles::real_factors(poles) {
        if fac.len() == 2 {
            // r (H + a I) / h
            let rh = row_times_h(&r, &f);
            step += 1;
            let dv = divisor(step, &f);
            for j in 0..n {
                r[j] = (rh[j] + fac[1] * r[j]) / dv;
            }
        } else {
            // r (H^2 + b1 H + b2 I) / (h_a h_b) = (s H + b1 s + (b2/h_a) r) / h_b, s = r H / h_a
            let rh = row_times_h(&r, &f);
            step += 1;
            let ha = divisor(step, &f);
            let s: Vec<f64> = rh.iter().map(|v| v / ha).collect();
            let sh = row_times_h(&s, &f);
            step += 1;
            let hb = divisor(step, &f);
            for j in 0..n {
                r[j] = (sh[j] + fac[1] * s[j] + fac[2] / ha * r[j]) / hb;
            }
        }
    }
    // k = U k~, k~ = r / gamma; then undo the balancing: l = D k.
    let kt: Vec<f64> = r.iter().map(|v| v / gamma).collect();
    let l: Vec<f64> = (0..n)
        .map(|i| d[i] * (0..n).map(|j| u[(i, j)] * kt[j]).sum::<f64>())
        .collect();
    Ok(l)
}
