//! The estimation-error bound (9) of the paper, what it proves, and the exact per-component
//! worst case.
//!
//! With `A~^T P + P A~ = -Q` and `|xi^(m)| <= kappa_m`, the paper shows `V' < 0` for
//! `V = e^T P e / 2` whenever
//!
//! ```text
//! ||e|| >= r_P = 2 lambda_max(P) ||B_xi|| kappa_m / lambda_min(Q)  >=  r_alpha = ||B_xi|| kappa_m / alpha
//! ```
//!
//! with `alpha = min_i |Re lambda_i(A~)|`. The second inequality always holds
//! (`lambda_max(P) >= lambda_min(Q) / (2 alpha)`; take the Rayleigh quotient of `P` at an
//! eigenvector of the slowest pole). `V' < 0` outside the ball of radius `r_P` does not keep
//! the error *in* that ball: it keeps it in the smallest level set of `V` that contains the
//! ball, whose radius is `r_P sqrt(lambda_max(P) / lambda_min(P))`. That is the radius this
//! crate reports as proven (`radius_ultimate`); `r_alpha` is only a lower estimate of `r_P`.
//!
//! The norms: `||.||` is the Euclidean norm of the whole extended error and of the vector
//! `xi^(m)` (all axes); `||B_xi||` is a spectral norm.
//!
//! ```
//! use observer_design::{bound::bound9, model::axis_error_matrix};
//! // One axis, m = 1, poles at -1: A~ is the companion of (s + 1)^3.
//! let a = axis_error_matrix(&[3.0, 3.0, 1.0]);
//! let b_xi = faer::mat![[0.0], [0.0], [1.0]];
//! let q = faer::Mat::<f64>::identity(3, 3);
//! let b = bound9(a.as_ref(), b_xi.as_ref(), q.as_ref(), 1.0, 1.0).unwrap();
//! assert!(b.holds && b.radius_ultimate >= b.radius_lyapunov);
//! ```

use crate::dense::{all_finite, sym_eigenvalues};
use crate::lyapunov::{solve_continuous, LyapunovError, LyapunovSolution};
use faer::MatRef;
use serde::{Deserialize, Serialize};

/// Errors of the bound computation.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BoundError {
    /// `kappa_m` is negative, NaN or infinite.
    #[error("kappa = {value} must be a finite number >= 0 (the bound on |xi^(m)|)")]
    Kappa {
        /// bad value
        value: f64,
    },
    /// `alpha` is not positive.
    #[error("alpha = {value} must be > 0 (A~ must be Hurwitz)")]
    Alpha {
        /// bad value
        value: f64,
    },
    /// `Q` is not positive definite.
    #[error("Q must be symmetric positive definite: its smallest eigenvalue is {lambda_min}")]
    QNotPositive {
        /// smallest eigenvalue found
        lambda_min: f64,
    },
    /// `P` came out not positive definite (A~ not Hurwitz, or numerically too ill-conditioned).
    #[error("the Lyapunov solution P is not positive definite (smallest eigenvalue {lambda_min:e}); A~ is not stable or too ill-conditioned")]
    PNotPositive {
        /// smallest eigenvalue found
        lambda_min: f64,
    },
    /// Lyapunov solver failure.
    #[error(transparent)]
    Lyapunov(#[from] LyapunovError),
    /// Shapes.
    #[error("B_xi must have as many rows as A~ ({n}), got {rows}")]
    Shape {
        /// dimension of A~
        n: usize,
        /// rows of B_xi
        rows: usize,
    },
    /// An eigenvalue iteration failed.
    #[error("the symmetric eigenvalue iteration did not converge")]
    Eigen,
}

/// Quality figures of a Lyapunov or Stein solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverReport {
    /// normwise relative residual
    pub residual: f64,
    /// normwise relative residual of the balanced equation (meaningful at any bandwidth;
    /// 0 in files written before it existed)
    #[serde(default)]
    pub balanced_residual: f64,
    /// estimated separation of the balanced operator
    pub sep_estimate: f64,
    /// estimated condition number
    pub condition_estimate: f64,
    /// estimated relative forward error of the balanced solution (0 in files written before
    /// it existed)
    #[serde(default)]
    pub forward_error_estimate: f64,
}

impl From<&LyapunovSolution> for SolverReport {
    fn from(s: &LyapunovSolution) -> Self {
        Self {
            residual: s.residual,
            balanced_residual: s.balanced_residual,
            sep_estimate: s.sep_estimate,
            condition_estimate: s.condition_estimate,
            forward_error_estimate: s.forward_error_estimate,
        }
    }
}

/// Every quantity of bound (9) for one `A~`, `Q` and `kappa_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bound9 {
    /// `kappa_m`, the bound on `|xi^(m)|`.
    pub kappa: f64,
    /// `lambda_max(P)`.
    pub lambda_max_p: f64,
    /// `lambda_min(P)`.
    pub lambda_min_p: f64,
    /// `lambda_min(Q)`.
    pub lambda_min_q: f64,
    /// `||B_xi||` (spectral norm).
    pub b_xi_norm: f64,
    /// `alpha = min |Re lambda(A~)|`.
    pub alpha: f64,
    /// `r_P = 2 lambda_max(P) ||B_xi|| kappa / lambda_min(Q)`.
    pub radius_lyapunov: f64,
    /// `r_alpha = ||B_xi|| kappa / alpha`.
    pub radius_alpha: f64,
    /// The radius the proof establishes: `r_P sqrt(lambda_max(P) / lambda_min(P))`
    /// (`f64::INFINITY` when it exceeds `f64`, see [`crate::overflow`]).
    pub radius_ultimate: f64,
    /// `log10` of `radius_ultimate`, finite even when the radius is not.
    pub radius_ultimate_log10: f64,
    /// Whether `r_P >= r_alpha` holds (it must, up to rounding).
    pub holds: bool,
    /// Quality of the Lyapunov solve.
    pub lyapunov: SolverReport,
}

/// Computes bound (9) for `A~`, `B_xi`, `Q` and `kappa`; `alpha` is the decay rate of `A~`
/// (taken from the design poles, which are exact, rather than from computed eigenvalues,
/// which move by `eps^(1/k)` for a `k`-fold pole).
pub fn bound9(
    a_tilde: MatRef<'_, f64>,
    b_xi: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    kappa: f64,
    alpha: f64,
) -> Result<Bound9, BoundError> {
    if !(kappa.is_finite() && kappa >= 0.0) {
        return Err(BoundError::Kappa { value: kappa });
    }
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(BoundError::Alpha { value: alpha });
    }
    if b_xi.nrows() != a_tilde.nrows() {
        return Err(BoundError::Shape {
            n: a_tilde.nrows(),
            rows: b_xi.nrows(),
        });
    }
    let sol = solve_continuous(a_tilde, q)?;
    bound9_from_solution(&sol, q, spectral_norm(b_xi), kappa, alpha)
}

/// Bound (9) from an already computed Lyapunov solution `sol` of `A~^T P + P A~ = -Q`
/// (for instance from the block-diagonal solver of a stage observer).
pub fn bound9_from_solution(
    sol: &LyapunovSolution,
    q: MatRef<'_, f64>,
    b_xi_norm: f64,
    kappa: f64,
    alpha: f64,
) -> Result<Bound9, BoundError> {
    if !(kappa.is_finite() && kappa >= 0.0) {
        return Err(BoundError::Kappa { value: kappa });
    }
    if !(alpha.is_finite() && alpha > 0.0) {
        return Err(BoundError::Alpha { value: alpha });
    }
    let q_eig = sym_eigenvalues(q).ok_or(BoundError::Eigen)?;
    let lambda_min_q = q_eig[0];
    if !(lambda_min_q > 0.0) {
        return Err(BoundError::QNotPositive {
            lambda_min: lambda_min_q,
        });
    }
    let (lambda_min_p, lambda_max_p) = extreme_eigenvalues(sol.p.as_ref())?;
    if !(lambda_min_p > 0.0) || !all_finite(sol.p.as_ref()) {
        return Err(BoundError::PNotPositive {
            lambda_min: lambda_min_p,
        });
    }
    let radius_lyapunov = 2.0 * lambda_max_p * b_xi_norm * kappa / lambda_min_q;
    let radius_alpha = b_xi_norm * kappa / alpha;
    Ok(Bound9 {
        kappa,
        lambda_max_p,
        lambda_min_p,
        lambda_min_q,
        b_xi_norm,
        alpha,
        radius_lyapunov,
        radius_alpha,
        radius_ultimate: radius_lyapunov * (lambda_max_p / lambda_min_p).sqrt(),
        radius_ultimate_log10: (2.0 * b_xi_norm * kappa / lambda_min_q).log10()
            + 1.5 * lambda_max_p.log10()
            - 0.5 * lambda_min_p.log10(),
        holds: radius_lyapunov >= radius_alpha * (1.0 - 1e-12),
        lyapunov: SolverReport::from(sol),
    })
}

/// `(lambda_min, lambda_max)` of a symmetric positive definite matrix.
///
/// `lambda_max` comes from the symmetric eigensolver (accurate relative to `||P||`).
/// `lambda_min` is computed as `1 / lambda_max(P^-1)` by inverse power iteration with a
/// Cholesky factorization of the Jacobi-scaled `M = D P D`, `D = diag(P_ii^-1/2)`: observer
/// Lyapunov matrices are strongly graded (condition numbers up to 1e60 at `w_o = 1e5`), and a
/// direct eigensolver would return `lambda_min` with an absolute error of
/// `eps lambda_max`, while the scaled Cholesky keeps the relative accuracy of a graded matrix.
/// Returns `lambda_min <= 0` when `P` is not positive definite.
pub fn extreme_eigenvalues(p: MatRef<'_, f64>) -> Result<(f64, f64), BoundError> {
    let n = p.nrows();
    let eig = sym_eigenvalues(p).ok_or(BoundError::Eigen)?;
    let (direct_min, lmax) = (eig[0], eig[eig.len() - 1]);
    if (0..n).any(|i| !(p[(i, i)] > 0.0)) {
        return Ok((direct_min.min(0.0), lmax));
    }
    let d: Vec<f64> = (0..n).map(|i| 1.0 / p[(i, i)].sqrt()).collect();
    let m = faer::Mat::from_fn(n, n, |i, j| d[i] * p[(i, j)] * d[j]);
    let Ok(llt) = m.llt(faer::Side::Lower) else {
        return Ok((direct_min.min(0.0), lmax));
    };
    use faer::linalg::solvers::Solve;
    // inverse power iteration: v <- D M^-1 D v
    let mut v = faer::Mat::<f64>::from_fn(n, 1, |i, _| 1.0 + 0.1 * (i % 3) as f64);
    let mut lam_inv = 0.0;
    for _ in 0..100 {
        let nv = v.norm_l2();
        let u = faer::Mat::from_fn(n, 1, |i, _| v[(i, 0)] / nv * d[i]);
        let s = llt.solve(&u);
        let w = faer::Mat::from_fn(n, 1, |i, _| s[(i, 0)] * d[i]);
        let new = (0..n).map(|i| w[(i, 0)] * v[(i, 0)] / nv).sum::<f64>();
        v = w;
        if (new - lam_inv).abs() <= 1e-15 * new.abs() {
            lam_inv = new;
            break;
        }
        lam_inv = new;
    }
    if lam_inv > 0.0 && lam_inv.is_finite() {
        Ok((1.0 / lam_inv, lmax))
    } else {
        Ok((direct_min.min(0.0), lmax))
    }
}

/// Spectral norm (largest singular value).
pub fn spectral_norm(m: MatRef<'_, f64>) -> f64 {
    m.singular_values()
        .ok()
        .and_then(|s| s.into_iter().reduce(f64::max))
        .unwrap_or(f64::NAN)
}
