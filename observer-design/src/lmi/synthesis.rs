//! Observer gain synthesis by LMIs in `(P, Y = P L)`.
//!
//! For one axis (the chain `e' = (A - L C) e + b xi^(m)`, `C = e_0^T`, `b = e_(n-1)`) find
//! `L` that minimizes the invariant-ellipsoid bound of one error component `j`, subject to a
//! pole region `{ Re s <= -alpha_min, |s| <= r_max }` (the disk limits bandwidth, hence
//! noise gain and peaking). With `A_cl = A - L C` and `Y = P L` every condition is an LMI:
//!
//! ```text
//! ellipsoid, decay beta:  [ P A + A^T P - Y C - C^T Y^T + beta P   P b ]
//!                         [ b^T P                                 -beta ]  <= 0
//! bound on component j:   [ gamma  e_j^T ]
//!                         [ e_j    P     ]  >= 0      (gamma >= (P^-1)_jj)
//! alpha region:           P A_cl + A_cl^T P + 2 alpha_min P <= 0
//! disk |s| <= r_max:      [ -r P        P A_cl ]
//!                         [ A_cl^T P   -r P    ]  <= 0
//! ```
//!
//! (one `P` for all: the usual conservative D-stability formulation). Then
//! `|e_j| <= kappa sqrt(gamma)` ultimately, and `L = P^-1 Y`. `beta` is line-searched
//! (golden section over `(0, 2 alpha_min)`, one SDP per point).
//!
//! Conditioning: in the chain's own coordinates the optimal `P` spans many decades from
//! `m = 3` on and clarabel stops with numerical errors. The SDPs are therefore solved in
//! coordinates where a known feasible `P` is `I` (the Jordan basis of a bandwidth design
//! inside the region, see `Problem::jordan`), and each further round re-centres on the best
//! solution so far. With that, `m = 1..5` solve (test `synthesized_gains_meet_the_region_and_
//! their_certificate`). What remains is the conservatism of the common `P`: from `m = 3` on,
//! the certified bound of the synthesized gains can exceed that of the bandwidth design at
//! the disk's edge (m = 5, region `[-100, 300]` rad/s: 1.5e-11 vs 1.2e-11), which
//! `geso design --synthesize lmi` prints beside it.
//!
//! Everything is solved for the normalized problem `r_max = 1` (the time- and state-scaled
//! coordinates of [`crate::model::scaled_axis_error_matrix`], where the data are O(1) at any bandwidth) and mapped
//! back: `l_i = r_max^(i+1) l_bar_i`, bound of component `j` times `r_max^(j-n)`. The result
//! is checked independently: the poles of the synthesized `A - L C` (eigenvalues of its
//! companion matrix) must lie in the region, every LMI is re-checked with faer's
//! eigenvalues, and the ellipsoid bound of `crate::ellipsoid` for the synthesized gains must
//! not exceed the SDP's certificate.

use super::sdp::{sym_basis, sym_from, Sdp, SdpError, SymAffine};
use crate::ellipsoid::component_ellipsoid;
use crate::poles::{PoleError, PoleSet};
use faer::linalg::solvers::Solve;
use faer::{Mat, Scale};
use num_complex::Complex64;

/// Errors of the synthesis.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SynthesisError {
    /// The pole region is empty or not a region.
    #[error("pole region: alpha_min = {alpha_min} and r_max = {r_max} need 0 < alpha_min < r_max (rad/s)")]
    Region {
        /// `alpha_min`
        alpha_min: f64,
        /// `r_max`
        r_max: f64,
    },
    /// Order or component out of range.
    #[error("component {component} does not exist for order m = {order} (0..{})", order + 2)]
    Component {
        /// requested component
        component: usize,
        /// order m
        order: usize,
    },
    /// `kappa` is not a finite number >= 0.
    #[error("kappa = {value} must be a finite number >= 0")]
    Kappa {
        /// the bad value
        value: f64,
    },
    /// An SDP failed.
    #[error(transparent)]
    Sdp(#[from] SdpError),
    /// The synthesized gains failed the independent check.
    #[error("the synthesized gains fail the check: {0}")]
    Check(String),
    /// The synthesized poles are not a valid pole set.
    #[error(transparent)]
    Poles(#[from] PoleError),
}

/// A synthesized axis design.
#[derive(Clone, Debug, PartialEq)]
pub struct Synthesis {
    /// gains `l` (natural units, `m + 2` entries)
    pub gains: Vec<f64>,
    /// the poles of `A - L C` (rad/s)
    pub poles: PoleSet,
    /// the certified ultimate bound of the chosen component: the best invariant ellipsoid
    /// of the synthesized gains (Lyapunov solver, [`crate::ellipsoid`])
    pub bound: f64,
    /// the SDP's own `kappa sqrt(gamma)` (>= `bound` when the SDP solved to tolerance)
    pub sdp_bound: f64,
    /// clarabel's status for the chosen SDP
    pub sdp_status: String,
    /// the smallest eigenvalue of the chosen SDP's LMIs relative to their magnitude
    /// (faer; about `-1e-8` or above for a solved SDP)
    pub lmi_min_relative_eigenvalue: f64,
    /// the decay rate `beta` of the certificate (rad/s)
    pub decay: f64,
    /// SDPs solved in the line search
    pub sdp_solves: usize,
}

/// The symmetric matrix `[tl, tr; tr^T, br]`.
fn blocks2(tl: &Mat<f64>, tr: &Mat<f64>, br: &Mat<f64>) -> Mat<f64> {
    let (p, q) = (tl.nrows(), br.nrows());
    Mat::from_fn(p + q, p + q, |i, j| match (i < p, j < p) {
        (true, true) => tl[(i, j)],
        (true, false) => tr[(i, j - p)],
        (false, true) => tr[(j, i - p)],
        (false, false) => br[(i - p, j - p)],
    })
}

/// `(gamma, x, lmis, status)` of one SDP.
type Candidate = (f64, Vec<f64>, Vec<SymAffine>, String);

/// The normalized problem in coordinates `e = T e~`: `A~ = T^-1 A T`, `C~ = C T`,
/// `b~ = T^-1 b`, gains `L = T L~`, and component `j` of `e` is `t_j^T e~` (row `j` of `T`),
/// so the Schur block `[gamma, t_j^T; t_j, P~] >= 0` bounds `e_j` itself. The LMIs are
/// invariant under the change of coordinates; the numerics are not: the SDP is well posed
/// only where its optimal `P~` is not far from a multiple of `I`. The first coordinates
/// balance the closed loop of a bandwidth design inside the region; each later round
/// re-centres on the best round so far (`T <- T R^-1` with `P~ = s R^T R`), which keeps the
/// interior-point iterates well conditioned from `m = 3` on, where the chain's own
/// coordinates make `P` span many decades.
struct Problem {
    n: usize,
    alpha: f64,
    component: usize,
    a: Mat<f64>,
    c: Mat<f64>,
    b: Mat<f64>,
    t: Mat<f64>,
}

impl Problem {
    /// Coordinates `T = diag(d)` that balance `closed`, the closed loop `A - L C` of the
    /// bandwidth design.
    fn balanced(closed: &Mat<f64>, alpha: f64, component: usize, _w: f64) -> Option<Self> {
        let n = closed.nrows();
        let d = crate::dense::balance(closed.as_ref()).scale;
        Some(Self::with_coordinates(
            n,
            alpha,
            component,
            Mat::from_fn(n, n, |i, j| if i == j { d[i] } else { 0.0 }),
        ))
    }

    /// Jordan coordinates of the bandwidth design at `w` (normalized, `alpha < w < 1`): the
    /// Krylov basis `u_k = (A0 + w)^k b / eps^k` of its closed loop `A0`, in which
    /// `A0 = -w I + eps S` (`S` the lower shift). With `eps = min(1 - w, w - alpha) / 2`,
    /// `P~ = I` satisfies both region LMIs strictly, so the SDP starts next to a well
    /// conditioned feasible point even for a 7-fold pole, where the chain's coordinates
    /// need a `P` spanning many decades.
    fn jordan(closed: &Mat<f64>, alpha: f64, component: usize, w: f64) -> Option<Self> {
        let n = closed.nrows();
        let eps = 0.5 * (1.0 - w).min(w - alpha);
        let mut t = Mat::<f64>::zeros(n, n);
        let mut v = vec![0.0; n];
        v[n - 1] = 1.0;
        for k in 0..n {
            let scale = eps.powi(-(k as i32));
            for i in 0..n {
                t[(i, k)] = v[i] * scale;
            }
            v = (0..n)
                .map(|i| (0..n).map(|j| closed[(i, j)] * v[j]).sum::<f64>() + w * v[i])
                .collect();
        }
        Some(Self::with_coordinates(n, alpha, component, t))
    }

    /// Coordinates centred on the bandwidth design at `w` (normalized): `T` with
    /// `T T^T = X0`, the best ellipsoid of that design at decay `w` (`crate::ellipsoid`),
    /// so that its `P0 = X0^-1` becomes `I`. `None` if that Lyapunov solve or factorization
    /// fails.
    fn centred(closed: &Mat<f64>, alpha: f64, component: usize, w: f64) -> Option<Self> {
        let n = closed.nrows();
        let x0 = crate::ellipsoid::ellipsoid_x(closed, w).ok()?;
        let t = x0.llt(faer::Side::Lower).ok()?.L().to_owned();
        t.norm_max()
            .is_finite()
            .then(|| Self::with_coordinates(n, alpha, component, t))
    }

    /// The problem in coordinates `e = t e~` (`t` invertible).
    fn with_coordinates(n: usize, alpha: f64, component: usize, t: Mat<f64>) -> Self {
        let t_inv = t.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
        let chain = Mat::from_fn(n, n, |i, j| f64::from(u8::from(j == i + 1)));
        let a = &t_inv * &chain * &t;
        let c = Mat::from_fn(1, n, |_, j| t[(0, j)]);
        let b = Mat::from_fn(n, 1, |i, _| t_inv[(i, n - 1)]);
        Self {
            n,
            alpha,
            component,
            a,
            c,
            b,
            t,
        }
    }

    /// The problem re-centred on the SDP solution `x` of this one: coordinates in which its
    /// `P~` is a multiple of `I`. `None` if that `P~` is not positive definite.
    fn recentred(&self, x: &[f64]) -> Option<Self> {
        let n = self.n;
        let p = sym_from(&x[..n * (n + 1) / 2], n);
        let s = (0..n).map(|i| p[(i, i)]).sum::<f64>() / n as f64;
        if !(s.is_finite() && s > 0.0) {
            return None;
        }
        let llt = (&p * Scale(1.0 / s)).llt(faer::Side::Lower).ok()?;
        // P~ / s = R^T R with R = L^T: new coordinates e~_new = R e~, so T_new = T R^-1
        let r = llt.L().transpose().to_owned();
        let r_inv = r.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
        let t = &self.t * r_inv;
        if t.norm_max().is_finite() {
            Some(Self::with_coordinates(n, self.alpha, self.component, t))
        } else {
            None
        }
    }

    /// Variables: P (sym basis), then Y (n), then gamma.
    fn lmis(&self, beta: f64) -> (Vec<SymAffine>, usize) {
        let n = self.n;
        let a = &self.a;
        let b = &self.b;
        let basis = sym_basis(n);
        let np = basis.len();
        let nvars = np + n + 1;
        let zero_n = Mat::<f64>::zeros(n, n);
        let zero_col = Mat::<f64>::zeros(n, 1);
        let zero_1 = Mat::<f64>::zeros(1, 1);
        // Y C~ (n x n): the term of y_k is e_k C~
        let yc = |k: usize| Mat::from_fn(n, n, |i, j| if i == k { self.c[(0, j)] } else { 0.0 });
        let mut ellipsoid = SymAffine {
            constant: blocks2(&zero_n, &zero_col, &Mat::from_fn(1, 1, |_, _| beta)),
            terms: Vec::with_capacity(nvars),
        };
        let mut region = SymAffine {
            constant: Mat::zeros(n, n),
            terms: Vec::with_capacity(nvars),
        };
        let mut disk = SymAffine {
            constant: Mat::zeros(2 * n, 2 * n),
            terms: Vec::with_capacity(nvars),
        };
        let t_j = Mat::from_fn(1, n, |_, k| self.t[(self.component, k)]);
        let mut schur = SymAffine {
            constant: blocks2(&zero_1, &t_j, &zero_n),
            terms: Vec::with_capacity(nvars),
        };
        for e in &basis {
            let lyap = e * a + a.transpose() * e;
            ellipsoid
                .terms
                .push(-blocks2(&(&lyap + e * Scale(beta)), &(e * b), &zero_1));
            region.terms.push(-(&lyap + e * Scale(2.0 * self.alpha)));
            disk.terms.push(blocks2(e, &-(e * a), e));
            schur.terms.push(blocks2(&zero_1, &Mat::zeros(1, n), e));
        }
        for k in 0..n {
            let m = yc(k);
            let sym = &m + m.transpose();
            ellipsoid.terms.push(blocks2(&sym, &zero_col, &zero_1));
            region.terms.push(sym.clone());
            disk.terms.push(blocks2(&zero_n, &m, &zero_n));
            schur.terms.push(Mat::zeros(n + 1, n + 1));
        }
        // gamma
        ellipsoid.terms.push(Mat::zeros(n + 1, n + 1));
        region.terms.push(Mat::zeros(n, n));
        disk.terms.push(Mat::zeros(2 * n, 2 * n));
        schur.terms.push(Mat::from_fn(n + 1, n + 1, |i, j| {
            f64::from(u8::from(i == 0 && j == 0))
        }));
        (vec![ellipsoid, region, disk, schur], nvars)
    }

    /// `(gamma, x)` at decay `beta`.
    fn solve(&self, beta: f64) -> Result<Candidate, SdpError> {
        let (lmis, nvars) = self.lmis(beta);
        let mut cost = vec![0.0; nvars];
        cost[nvars - 1] = 1.0;
        let sol = Sdp {
            cost,
            lmis: lmis.clone(),
        }
        .solve_inexact()?;
        Ok((sol.x[nvars - 1], sol.x, lmis, sol.status))
    }

    /// The normalized gains `L = T L~` of an SDP solution.
    fn gains(&self, x: &[f64]) -> Vec<f64> {
        let l = gains_of(x, self.n);
        (0..self.n)
            .map(|i| (0..self.n).map(|k| self.t[(i, k)] * l[k]).sum())
            .collect()
    }
}

fn companion_roots(l: &[f64]) -> Vec<Complex64> {
    // s^n + l_0 s^(n-1) + ... + l_(n-1): the char. polynomial of the chain's A - L C
    let n = l.len();
    let c = nalgebra::DMatrix::from_fn(n, n, |i, j| {
        if i == 0 {
            -l[j]
        } else if j + 1 == i {
            1.0
        } else {
            0.0
        }
    });
    c.complex_eigenvalues()
        .iter()
        .map(|z| Complex64::new(z.re, z.im))
        .collect()
}

/// Re-centring rounds of the synthesis (each a golden-section search over the decay rate).
const ROUNDS: usize = 6;

/// The best certified proposal so far.
struct Best {
    bound: f64,
    beta: f64,
    l_bar: Vec<f64>,
    poles: PoleSet,
    candidate: Candidate,
}

/// Synthesizes the gains of one axis of order `m` (see module docs) minimizing the ellipsoid
/// bound of error component `component` for `|xi^(m)| <= kappa`.
pub fn synthesize(
    order: usize,
    alpha_min: f64,
    r_max: f64,
    component: usize,
    kappa: f64,
) -> Result<Synthesis, SynthesisError> {
    if !(alpha_min > 0.0 && r_max.is_finite() && alpha_min < r_max) {
        return Err(SynthesisError::Region { alpha_min, r_max });
    }
    let n = order + 2;
    if order == 0 || component >= n {
        return Err(SynthesisError::Component { component, order });
    }
    if !(kappa.is_finite() && kappa >= 0.0) {
        return Err(SynthesisError::Kappa { value: kappa });
    }
    let alpha = alpha_min / r_max;
    // Golden-section search over beta in (0, 2 alpha), one SDP per point, in rounds: each
    // round re-centres the coordinates on the previous round's best SDP solution (see
    // `Problem`). Each SDP only proposes gains; they are kept only if their poles lie in
    // the region, and scored by their certified ellipsoid bound (Lyapunov solver,
    // crate::ellipsoid), not by the SDP's own gamma. So an SDP that stops on a numerical
    // error can still contribute, and nothing uncertified is reported.
    // the starting coordinates, tried in order until one yields a certified proposal; all
    // come from the bandwidth design at w0 inside the region
    let w0 = 0.5 * (1.0 + alpha);
    let nominal = PoleSet::bandwidth(n, w0).expect("n >= 1");
    let closed = crate::model::axis_error_matrix(&crate::placement::chain_gains(&nominal));
    type Start = fn(&Mat<f64>, f64, usize, f64) -> Option<Problem>;
    let starts: [Start; 3] = [Problem::jordan, Problem::centred, Problem::balanced];
    let hi_beta = 2.0 * alpha;
    let mut solves = 0;
    let mut best: Option<Best> = None;
    let mut last_error: Option<SynthesisError> = None;
    for start in starts {
        if best.is_some() {
            break;
        }
        let Some(mut problem) = start(&closed, alpha, component, w0) else {
            continue;
        };
        for _round in 0..ROUNDS {
            let before = best.as_ref().map_or(f64::INFINITY, |b| b.bound);
            // the SDP solution with the smallest gamma, valid or not: the centre of the next
            // round when no proposal of this one passed the checks
            let mut fallback: Option<(f64, Vec<f64>)> = None;
            let mut round_best: Option<Vec<f64>> = None;
            let mut eval = |u: f64| -> f64 {
                solves += 1;
                let beta = u * hi_beta;
                let scored = problem
                    .solve(beta)
                    .map_err(SynthesisError::from)
                    .and_then(|cand| {
                        if fallback.as_ref().is_none_or(|f| cand.0 < f.0) {
                            fallback = Some((cand.0, cand.1.clone()));
                        }
                        let l_bar = problem.gains(&cand.1);
                        let poles = region_poles(&l_bar, alpha)?;
                        let bound = component_ellipsoid(&poles, &l_bar, 1.0, component)
                            .map_err(|e| SynthesisError::Check(e.to_string()))?;
                        Ok((bound, l_bar, poles, cand))
                    });
                match scored {
                    Ok((bound, l_bar, poles, cand)) => {
                        if best.as_ref().is_none_or(|b| bound < b.bound) {
                            round_best = Some(cand.1.clone());
                            best = Some(Best {
                                bound,
                                beta,
                                l_bar,
                                poles,
                                candidate: cand,
                            });
                        }
                        bound
                    }
                    Err(e) => {
                        last_error = Some(e);
                        f64::INFINITY
                    }
                }
            };
            let _ = crate::search::golden_min(|u| Ok::<_, ()>(eval(u)), 0.02, 0.98, 2e-3);
            let after = best.as_ref().map_or(f64::INFINITY, |b| b.bound);
            if after.is_finite() && after > before * (1.0 - 1e-3) {
                break; // converged: the last round gained less than 0.1 %
            }
            let Some(next) = round_best
                .or(fallback.map(|f| f.1))
                .and_then(|x| problem.recentred(&x))
            else {
                break;
            };
            problem = next;
        }
    }
    let Some(Best {
        bound,
        beta,
        l_bar,
        poles: poles_bar,
        candidate: (gamma, x, lmis, status),
    }) = best
    else {
        return Err(last_error.unwrap_or_else(|| SynthesisError::Check("no SDP was solved".into())));
    };
    let lmi_min_relative_eigenvalue = lmis
        .iter()
        .map(|l| l.relative_min_eigenvalue(&x).unwrap_or(f64::NEG_INFINITY))
        .fold(f64::INFINITY, f64::min);
    let poles = PoleSet::new(poles_bar.as_slice().iter().map(|r| r * r_max).collect())?;
    let mut wp = 1.0;
    let gains = l_bar
        .iter()
        .map(|l| {
            wp *= r_max;
            l * wp
        })
        .collect();
    let scale = r_max.powi(component as i32 - n as i32);
    let sdp_scale = scale;
    Ok(Synthesis {
        gains,
        poles,
        bound: kappa * bound * scale,
        sdp_bound: kappa * gamma.max(0.0).sqrt() * sdp_scale,
        sdp_status: status,
        lmi_min_relative_eigenvalue,
        decay: beta * r_max,
        sdp_solves: solves,
    })
}

/// `L_bar = P^-1 Y` from the SDP variables.
fn gains_of(x: &[f64], n: usize) -> Vec<f64> {
    let np = n * (n + 1) / 2;
    let p = sym_from(&x[..np], n);
    let y = Mat::from_fn(n, 1, |i, _| x[np + i]);
    let l = p.partial_piv_lu().solve(&y);
    (0..n).map(|i| l[(i, 0)]).collect()
}

/// The poles of the normalized chain with gains `l_bar`, if they lie in the region
/// `Re s <= -alpha`, `|s| <= 1`.
fn region_poles(l_bar: &[f64], alpha: f64) -> Result<PoleSet, SynthesisError> {
    if l_bar.iter().any(|v| !v.is_finite()) {
        return Err(SynthesisError::Check("non-finite gains".into()));
    }
    let roots = companion_roots(l_bar);
    for r in &roots {
        if !(r.re <= -alpha * (1.0 - 1e-6) && r.norm() <= 1.0 + 1e-6) {
            return Err(SynthesisError::Check(format!(
                "pole {r} (normalized) is outside the region Re s <= -{alpha} and |s| <= 1"
            )));
        }
    }
    Ok(PoleSet::new(roots)?)
}
