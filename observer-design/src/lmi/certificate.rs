//! The optimal Lyapunov certificate of bound (9): `min r_P` over `P` with `Q` normalized.
//!
//! Bound (9) holds for any `P > 0` with `A^T P + P A = -Q`, `Q > 0`:
//! `r_P = 2 lambda_max(P) |B_xi| kappa / lambda_min(Q)`. Scaling `P` scales `Q`, so
//! normalize `Q >= I` and minimize `lambda_max(P)`:
//!
//! ```text
//! min t   subject to   t I - P >= 0,   -(A^T P + P A) - I >= 0
//! ```
//!
//! `P` is monotone in `Q` (`Q >= I` gives `P >= P_I`), so this optimum is `Q = I` itself:
//! the SDP confirms it (`tests/lmi.rs`). What `Q = I` does not optimize is the *proven*
//! radius `r_P sqrt(lambda_max(P) / lambda_min(P))`, the one that actually bounds the error.
//! For a lower bound `mu` on `lambda_min(P)` the best `lambda_max(P)` is again an SDP
//! (`P >= mu I` added), and the proven radius `2 t(mu)^(3/2) / sqrt(mu)` is minimized by a
//! golden-section search over `log mu`: [`axis_certificates`] returns that certificate too.
//!
//! The natural coordinates of a high-bandwidth observer make this SDP hopeless in double
//! precision (`Q = I` already gives `lambda_max(P) = 1.8e25` at `w_o = 300`, `m = 5`), so the
//! certificate is computed for one axis in the time- and state-scaled coordinates of
//! [`crate::model::scaled_axis_error_matrix`] (`e_j = kappa w^(j-n) e_bar_j`, `w = max |s_i|`, unit input), where the
//! radii are dimensionless and bound every `|e_bar_j|`. The certificate is re-evaluated
//! from the returned `P` (faer eigenvalues of `P` and of `Q = -(A^T P + P A)`), so what is
//! reported holds for that `P` whatever the solver's tolerance; beside it the same numbers for
//! `Q = I` (the Lyapunov solver).

use super::sdp::{sym_basis, sym_from, Sdp, SdpError, SymAffine};
use crate::dense::sym_eigenvalues;
use crate::lyapunov::solve_continuous;
use crate::model::scaled_axis_error_matrix;
use crate::poles::PoleSet;
use faer::{Mat, MatRef};

/// A certificate of bound (9) in scaled coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Certificate {
    /// `lambda_max(P)`
    pub lambda_max_p: f64,
    /// `lambda_min(P)`
    pub lambda_min_p: f64,
    /// `lambda_min(Q)`, `Q = -(A^T P + P A)`
    pub lambda_min_q: f64,
    /// `r_P = 2 lambda_max(P) / lambda_min(Q)` (unit input)
    pub r_p: f64,
    /// `r_P sqrt(lambda_max(P) / lambda_min(P))`, the proven ultimate radius
    pub proven_radius: f64,
}

fn certificate_of(a: MatRef<'_, f64>, p: &Mat<f64>) -> Option<Certificate> {
    let q = -(a.transpose() * p + p * a);
    let ep = sym_eigenvalues(p.as_ref())?;
    let eq = sym_eigenvalues(q.as_ref())?;
    let (pmin, pmax) = ep.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
        (lo.min(*v), hi.max(*v))
    });
    let qmin = eq.iter().copied().fold(f64::INFINITY, f64::min);
    if !(pmin > 0.0 && qmin > 0.0) {
        return None;
    }
    let r_p = 2.0 * pmax / qmin;
    Some(Certificate {
        lambda_max_p: pmax,
        lambda_min_p: pmin,
        lambda_min_q: qmin,
        r_p,
        proven_radius: r_p * (pmax / pmin).sqrt(),
    })
}

/// The certificates of one axis (see module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct AxisCertificates {
    /// `Q = I` (Lyapunov solver)
    pub identity: Certificate,
    /// the SDP's `min r_P` (equal to `identity` up to the solver's tolerance)
    pub min_r_p: Certificate,
    /// the smallest proven radius found by the search over `lambda_min(P)`
    pub min_proven: Certificate,
    /// SDPs solved
    pub sdp_solves: usize,
}

/// `min lambda_max(P)` subject to `P >= mu I`, `-(A^T P + P A) >= I`; the certificate of the
/// returned `P` (re-evaluated with faer).
fn min_lambda_max(a: &Mat<f64>, mu: f64) -> Result<Certificate, SdpError> {
    let n = a.nrows();
    let basis = sym_basis(n);
    let nvars = basis.len() + 1;
    let mut bound_p = SymAffine {
        constant: Mat::zeros(n, n),
        terms: basis.iter().map(|e| -e.clone()).collect(),
    };
    bound_p.terms.push(Mat::identity(n, n));
    let mut lyap = SymAffine {
        constant: -Mat::<f64>::identity(n, n),
        terms: basis.iter().map(|e| -(a.transpose() * e + e * a)).collect(),
    };
    lyap.terms.push(Mat::zeros(n, n));
    let mut lmis = vec![bound_p, lyap];
    if mu > 0.0 {
        let mut lower = SymAffine {
            constant: -Mat::<f64>::identity(n, n) * faer::Scale(mu),
            terms: basis.clone(),
        };
        lower.terms.push(Mat::zeros(n, n));
        lmis.push(lower);
    }
    let mut cost = vec![0.0; nvars];
    cost[nvars - 1] = 1.0;
    let sol = Sdp { cost, lmis }.solve()?;
    let p = sym_from(&sol.x[..nvars - 1], n);
    certificate_of(a.as_ref(), &p).ok_or(SdpError::NotSolved {
        status: "the returned P or Q is not positive definite".into(),
        iterations: sol.iterations,
    })
}

/// The `Q = I`, `min r_P` and `min proven radius` certificates of one axis (module docs).
pub fn axis_certificates(poles: &PoleSet, gains: &[f64]) -> Result<AxisCertificates, SdpError> {
    let n = gains.len();
    let (a, _) = scaled_axis_error_matrix(poles, gains);
    let min_r_p = min_lambda_max(&a, 0.0)?;
    let mut solves = 1;
    let p_i = solve_continuous(a.as_ref(), Mat::<f64>::identity(n, n).as_ref())
        .map_err(|e| SdpError::Setup(e.to_string()))?
        .p;
    let identity = certificate_of(a.as_ref(), &p_i).ok_or(SdpError::NotSolved {
        status: "the Lyapunov solution for Q = I is not positive definite".into(),
        iterations: 0,
    })?;
    // golden-section search of the proven radius over log mu in
    // [log lambda_min(P_I), log lambda_max(P_I)]
    let (lo, hi) = (identity.lambda_min_p.ln(), identity.lambda_max_p.ln());
    let mut best = identity.clone();
    let mut eval = |log_mu: f64| -> f64 {
        solves += 1;
        match min_lambda_max(&a, log_mu.exp()) {
            Ok(c) => {
                let r = c.proven_radius;
                if r < best.proven_radius {
                    best = c;
                }
                r
            }
            Err(_) => f64::INFINITY,
        }
    };
    let _ = crate::search::golden_min(|log_mu| Ok::<_, ()>(eval(log_mu)), lo, hi, 1e-3);
    Ok(AxisCertificates {
        identity,
        min_r_p,
        min_proven: best,
        sdp_solves: solves,
    })
}
