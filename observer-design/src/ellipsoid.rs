//! Invariant-ellipsoid ultimate bounds per error component for `|xi^(m)| <= kappa_m`.
//!
//! For `e' = A e + b xi` with `|xi| <= kappa` and a decay rate `alpha` with `A + alpha/2 I`
//! Hurwitz, every `X > 0` with
//!
//! ```text
//! A X + X A^T + alpha X + b b^T / alpha <= 0
//! ```
//!
//! makes `E = { e : e^T X^-1 e <= kappa^2 }` invariant and attractive (with `P = X^-1`,
//! `V = e^T P e` obeys `V' <= -alpha (V - kappa^2)`, S-procedure), so ultimately
//! `|e_i| <= kappa sqrt(X_ii)`. The Loewner-smallest such `X` is the solution of the
//! Lyapunov equation `(A + alpha/2) X + X (A + alpha/2)^T = -b b^T / alpha` (any feasible
//! `X` exceeds it), so for a single disturbance input the best ellipsoid at a given `alpha`
//! needs no SDP; the line search over `alpha` in `(0, 2 min |Re s_i|)` is a golden-section
//! search per component. (`crate::lmi` solves the same LMI by SDP as a check.)
//!
//! Like the exact worst case of [`crate::design::axis_worst_case`], the computation runs in
//! the time- and state-scaled coordinates of [`crate::model::scaled_axis_error_matrix`] (`w = max |s_i|`,
//! `A~ = w S A_bar S^-1`, `S = diag(w^k)`), where it is well conditioned at any bandwidth,
//! and maps back exactly: the bound of component `j` (0-based) is `w^(j - n)` times the
//! scaled one.
//!
//! ```
//! use observer_design::{ellipsoid::axis_ellipsoid, placement::chain_gains, PoleSet};
//! let poles = PoleSet::bandwidth(7, 300.0).unwrap();      // m = 5
//! let b = axis_ellipsoid(&poles, &chain_gains(&poles), 1.0).unwrap();
//! assert_eq!(b.component.len(), 7);
//! assert!(b.component.iter().all(|v| v.is_finite() && *v > 0.0));
//! ```

use crate::lyapunov::{solve_continuous, LyapunovError};
use crate::model::scaled_axis_error_matrix;
use crate::poles::PoleSet;
use faer::Mat;
use serde::{Deserialize, Serialize};

/// Errors of the ellipsoid bound.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EllipsoidError {
    /// `kappa_m` is negative or not finite.
    #[error("kappa = {value} must be a finite number >= 0")]
    Kappa {
        /// the bad value
        value: f64,
    },
    /// Gains and poles do not match.
    #[error("{gains} gains for {poles} poles")]
    Shape {
        /// gains
        gains: usize,
        /// poles
        poles: usize,
    },
    /// The component does not exist.
    #[error("component {component} does not exist: the axis has {n} error components")]
    Component {
        /// requested component
        component: usize,
        /// components of the axis
        n: usize,
    },
    /// A Lyapunov solve failed.
    #[error(transparent)]
    Lyapunov(#[from] LyapunovError),
}

/// Ellipsoid bounds of one axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EllipsoidBound {
    /// ultimate bound of each error component (natural units)
    pub component: Vec<f64>,
    /// the decay rate `alpha` (rad/s) that gives each component's bound
    pub decay: Vec<f64>,
    /// Lyapunov solves of the line search
    pub solves: usize,
}

/// The scaled problem: `A_bar`, `w`, `alpha_max` (scaled).
fn scaled(poles: &PoleSet, gains: &[f64]) -> (Mat<f64>, f64, f64) {
    let (a_bar, w) = scaled_axis_error_matrix(poles, gains);
    (a_bar, w, 2.0 * poles.alpha() / w)
}

/// `X(alpha)` of the scaled problem: `(A + alpha/2) X + X (A + alpha/2)^T = -b b^T / alpha`.
pub fn ellipsoid_x(a_bar: &Mat<f64>, alpha: f64) -> Result<Mat<f64>, LyapunovError> {
    let n = a_bar.nrows();
    let shifted = Mat::from_fn(n, n, |i, j| {
        a_bar[(j, i)] + if i == j { 0.5 * alpha } else { 0.0 }
    });
    let mut q = Mat::<f64>::zeros(n, n);
    q[(n - 1, n - 1)] = 1.0 / alpha;
    Ok(solve_continuous(shifted.as_ref(), q.as_ref())?.p)
}

/// `min over alpha of X(alpha)_jj` for the scaled problem by golden-section search over
/// `u = alpha / alpha_max` in `(0, 1)`: `(X_jj, u, Lyapunov solves)`.
fn scaled_component(
    a_bar: &Mat<f64>,
    alpha_max: f64,
    j: usize,
) -> Result<(f64, f64, usize), EllipsoidError> {
    let mut solves = 0;
    let (u, x) = crate::search::golden_min(
        |u| {
            solves += 1;
            Ok::<_, EllipsoidError>(ellipsoid_x(a_bar, u * alpha_max)?[(j, j)])
        },
        1e-6,
        1.0 - 1e-6,
        1e-7,
    )?;
    Ok((x, u, solves))
}

/// The ellipsoid bound of the single component `j` (see [`axis_ellipsoid`]).
pub fn component_ellipsoid(
    poles: &PoleSet,
    gains: &[f64],
    kappa: f64,
    j: usize,
) -> Result<f64, EllipsoidError> {
    let n = gains.len();
    if poles.len() != n {
        return Err(EllipsoidError::Shape {
            gains: n,
            poles: poles.len(),
        });
    }
    if j >= n {
        return Err(EllipsoidError::Component { component: j, n });
    }
    let (a_bar, w, alpha_max) = scaled(poles, gains);
    let (x, _, _) = scaled_component(&a_bar, alpha_max, j)?;
    Ok(kappa * x.sqrt() * w.powi(j as i32 - n as i32))
}

/// Ellipsoid bounds of one axis with chain `gains` placing `poles` (see module docs).
pub fn axis_ellipsoid(
    poles: &PoleSet,
    gains: &[f64],
    kappa: f64,
) -> Result<EllipsoidBound, EllipsoidError> {
    if !(kappa.is_finite() && kappa >= 0.0) {
        return Err(EllipsoidError::Kappa { value: kappa });
    }
    let n = gains.len();
    if poles.len() != n {
        return Err(EllipsoidError::Shape {
            gains: n,
            poles: poles.len(),
        });
    }
    let (a_bar, w, alpha_max) = scaled(poles, gains);
    let mut solves = 0;
    let mut component = Vec::with_capacity(n);
    let mut decay = Vec::with_capacity(n);
    for j in 0..n {
        let (x, u, s) = scaled_component(&a_bar, alpha_max, j)?;
        solves += s;
        component.push(kappa * x.sqrt() * w.powi(j as i32 - n as i32));
        decay.push(u * alpha_max * w);
    }
    Ok(EllipsoidBound {
        component,
        decay,
        solves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::axis_worst_case;
    use crate::placement::chain_gains;

    #[test]
    fn ellipsoid_bounds_dominate_the_exact_worst_case_within_two() {
        for m in 1..=6 {
            for w in [1.0, 300.0] {
                let poles = PoleSet::bandwidth(m + 2, w).unwrap();
                let gains = chain_gains(&poles);
                let e = axis_ellipsoid(&poles, &gains, 2.0).unwrap();
                let (exact, _) = axis_worst_case(&poles, &gains, 2.0).unwrap();
                for j in 0..m + 2 {
                    let ratio = e.component[j] / exact[j];
                    assert!(
                        ratio >= 1.0 - 1e-9,
                        "m = {m}, w = {w}, component {j}: {ratio}"
                    );
                    if m == 5 {
                        assert!(ratio <= 2.0, "m = 5 component {j}: ratio {ratio}");
                    }
                }
            }
        }
    }
}
