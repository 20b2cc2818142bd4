//! Continuous Lyapunov and discrete Stein equations by Bartels-Stewart on the real Schur
//! form.
//!
//! * continuous: `A^T P + P A = -Q`,
//! * discrete (Stein): `Phi^T P Phi - P = -Q`.
//!
//! Method. `A` is first balanced by an exact power-of-two similarity `B = D^-1 A D`
//! (the observer matrices of a high-bandwidth GESO span 30 orders of magnitude; see
//! [`crate::model::scaled_axis_error_matrix`]), then `B = U T U^T` (real Schur). With `X = D P D` and
//! `C = U^T D Q D U` the equation becomes `T^T Y + Y T = -C` (resp. `T^T Y T - Y = -C`) for
//! `Y = U^T X U`, solved block by block (1x1 and 2x2 blocks, each a Kronecker system of size
//! at most 4 solved with complete pivoting). No eigenvectors are used, so defective `A`
//! (repeated observer poles) is handled like any other. The cost is `O(n^3)`.
//!
//! Reported quality numbers:
//! * `residual`: the normwise relative residual
//!   `||A^T P + P A + Q||_F / (2 ||A||_F ||P||_F + ||Q||_F)`
//!   (Stein: `||Phi^T P Phi - P + Q||_F / (||Phi||_F^2 ||P||_F + ||P||_F + ||Q||_F)`);
//! * `balanced_residual`: the same normwise measure for the balanced equation the solver
//!   works on (`B = D^-1 A D`, `X = D P D`, `C = D Q D`). The plain residual falls with the
//!   dynamic range of a high-bandwidth observer's `P` (7e-68 at `w_o = 1e5`, where only the
//!   largest entries count); the balanced one weighs the entries as the balanced problem does,
//!   so it says something at any bandwidth;
//! * `sep_estimate`: an estimate of the separation `sep = 1 / ||L^-1||` (Frobenius norm) of
//!   the balanced operator `L(Y) = T^T Y + Y T` (resp. `T^T Y T - Y`), from the power method
//!   on `L^-* L^-1` started from the right-hand side: the adjoint `L*(Z) = T Z + Z T^T` is
//!   solved by the same quasi-triangular solver in the reversed basis. Three steps for the
//!   refined solvers, one per block pair for the block solvers, none for the plain dense
//!   solvers (there `||C||_F / ||Y||_F`, one step of inverse iteration, which on a
//!   non-normal operator can overestimate `sep` by orders of magnitude). Every estimate is an
//!   upper bound on the true separation; the power method converges to it (to three digits
//!   of the SVD of the Kronecker matrix on the CTLEX/DTLEX cases where that SVD resolves it;
//!   1.9x-5.7x SB03MD's 1-norm estimate on all of them). A small value warns that `P` is sensitive to perturbations of `A` and `Q`.
//! * `forward_error_estimate`: for [`solve_continuous_refined`], [`solve_stein_refined`] and
//!   the block solvers, `||dX|| / ||X||` of one step of iterative refinement whose residual
//!   is evaluated in twice the working precision (Dekker products, compensated sums; the step
//!   is applied, so the returned `X` is better than the estimate says); it follows the true
//!   error within two orders of magnitude on the CTLEX/DTLEX cases
//!   (tests/tests/lyapunov_benchmarks.rs) and on bandwidth designs to `w_o = 1e5`
//!   (tests/tests/certified_bounds.rs), where SB03MD's bound is up to 1e8 times the error.
//!   The plain dense solvers report the first-order
//!   `condition_estimate * max(balanced_residual, n eps)`, an overestimate on
//!   ill-conditioned equations;
//! * `condition_estimate = ||L||_F / sep_estimate` with `||L||_F <= 2 ||T||_F`
//!   (Stein: `||T||_F^2 + 1`).
//!
//! ```
//! use observer_design::lyapunov::solve_continuous;
//! // A = -1 (scalar): -2 P = -Q, so P = Q / 2.
//! let a = faer::mat![[-1.0]];
//! let q = faer::mat![[3.0]];
//! let sol = solve_continuous(a.as_ref(), q.as_ref()).unwrap();
//! assert!((sol.p[(0, 0)] - 1.5).abs() < 1e-15);
//! assert!(sol.residual < 1e-15);
//! ```

use crate::dense::{all_finite, balance, congruence_diag, frob, solve_small, symmetrize};
use crate::schur::{RealSchur, SchurError};
use faer::{Mat, MatMut, MatRef};

/// Errors of the Lyapunov and Stein solvers.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LyapunovError {
    /// `A` (or `Phi`) is not square.
    #[error("the system matrix must be square, got {rows}x{cols}")]
    NotSquare {
        /// rows
        rows: usize,
        /// columns
        cols: usize,
    },
    /// `Q` does not have the dimension of `A`.
    #[error("Q must be {n}x{n} like the system matrix, got {rows}x{cols}")]
    DimensionMismatch {
        /// dimension of `A`
        n: usize,
        /// rows of `Q`
        rows: usize,
        /// columns of `Q`
        cols: usize,
    },
    /// An input holds NaN or an infinity.
    #[error("the {which} matrix holds NaN or infinite entries")]
    NonFinite {
        /// `"system"` or `"Q"`
        which: &'static str,
    },
    /// `Q` is not symmetric.
    #[error("Q must be symmetric (relative asymmetry {asymmetry:e})")]
    NotSymmetric {
        /// relative asymmetry found
        asymmetry: f64,
    },
    /// Schur decomposition failed.
    #[error(transparent)]
    Schur(#[from] SchurError),
    /// The equation has no unique solution: two eigenvalues sum to zero (continuous) or have
    /// product one (Stein), so the matrix is not stable.
    #[error(
        "the equation is singular: the system matrix has eigenvalues {kind} (it is not {stable})"
    )]
    Singular {
        /// which condition failed
        kind: &'static str,
        /// `"Hurwitz"` or `"Schur stable"`
        stable: &'static str,
    },
}

/// Solution of a Lyapunov or Stein equation with its quality figures.
#[derive(Clone, Debug)]
pub struct LyapunovSolution {
    /// The symmetric solution `P`.
    pub p: Mat<f64>,
    /// Normwise relative residual (see module docs).
    pub residual: f64,
    /// Normwise relative residual of the balanced equation (see module docs): meaningful at
    /// any bandwidth.
    pub balanced_residual: f64,
    /// Estimated separation of the balanced operator (see module docs).
    pub sep_estimate: f64,
    /// `||L|| / sep_estimate`.
    pub condition_estimate: f64,
    /// Estimated relative error of the balanced solution `X = D P D` (see module docs): the
    /// size of the refinement step (refined and block solvers), or `condition_estimate *
    /// max(balanced_residual, n eps)` (the plain dense solvers).
    pub forward_error_estimate: f64,
}

/// Steps of the power method on `L^-* L^-1` behind the refined solvers' `sep_estimate`
/// (each two triangular solves).
const POWER_STEPS: usize = 3;

/// First-order forward error (block and unrefined solvers): condition times backward error, the
/// backward error no smaller than the rounding of one evaluation of the residual.
fn forward_error(condition: f64, balanced_residual: f64, n: usize) -> f64 {
    condition * balanced_residual.max(n as f64 * f64::EPSILON)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Continuous,
    Stein,
    /// Stein in delta form: `D^T P + P D + D^T P D = -Q` with `Phi = I + D`.
    Delta,
}

fn check(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<(), LyapunovError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(LyapunovError::NotSquare {
            rows: n,
            cols: a.ncols(),
        });
    }
    if q.nrows() != n || q.ncols() != n {
        return Err(LyapunovError::DimensionMismatch {
            n,
            rows: q.nrows(),
            cols: q.ncols(),
        });
    }
    if !all_finite(a) {
        return Err(LyapunovError::NonFinite { which: "system" });
    }
    if !all_finite(q) {
        return Err(LyapunovError::NonFinite { which: "Q" });
    }
    let asym = crate::dense::asymmetry(q);
    if asym > 1e-12 {
        return Err(LyapunovError::NotSymmetric { asymmetry: asym });
    }
    Ok(())
}

/// Solves `A^T P + P A = -Q` for a Hurwitz `A` and symmetric `Q`.
///
/// ```
/// use faer::mat;
/// use observer_design::lyapunov::solve_continuous;
/// // A = diag(-1, -2), Q = I: P = diag(1/2, 1/4)
/// let a = mat![[-1.0, 0.0], [0.0, -2.0]];
/// let q = mat![[1.0, 0.0], [0.0, 1.0]];
/// let s = solve_continuous(a.as_ref(), q.as_ref()).unwrap();
/// assert!((s.p[(0, 0)] - 0.5).abs() < 1e-15 && (s.p[(1, 1)] - 0.25).abs() < 1e-15);
/// assert!(s.residual < 1e-15);
/// ```
pub fn solve_continuous(
    a: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
) -> Result<LyapunovSolution, LyapunovError> {
    solve(a, q, Kind::Continuous, false)
}

/// Solves the Stein equation `Phi^T P Phi - P = -Q` for a Schur-stable `Phi`, symmetric `Q`.
///
/// ```
/// use faer::mat;
/// use observer_design::lyapunov::solve_stein;
/// // Phi = 0.5: P = Q / (1 - 0.25)
/// let s = solve_stein(mat![[0.5]].as_ref(), mat![[3.0]].as_ref()).unwrap();
/// assert!((s.p[(0, 0)] - 4.0).abs() < 1e-14);
/// // eigenvalues with lambda_i lambda_j = 1 make it singular: an error, not a wrong answer
/// assert!(solve_stein(mat![[1.0]].as_ref(), mat![[1.0]].as_ref()).is_err());
/// // (an unstable Phi without such a pair is solvable: the P is then not positive)
/// let p = solve_stein(mat![[2.0]].as_ref(), mat![[3.0]].as_ref()).unwrap().p;
/// assert!((p[(0, 0)] + 1.0).abs() < 1e-14);
/// ```
pub fn solve_stein(
    phi: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
) -> Result<LyapunovSolution, LyapunovError> {
    solve(phi, q, Kind::Stein, false)
}

/// [`solve_continuous`] plus one step of iterative refinement with the residual in twice
/// the working precision, three steps of the power method for `sep_estimate`, and the
/// refinement step's size as `forward_error_estimate` (see module docs). About 3x the cost
/// of [`solve_continuous`] at `n = 100` (the compensated residual is scalar code); for
/// ill-conditioned equations (CTLEX 4.1 with `r = s = 3`: 2.2e-6 -> 1.6e-7, SB03MD 1.8e-7).
pub fn solve_continuous_refined(
    a: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
) -> Result<LyapunovSolution, LyapunovError> {
    solve(a, q, Kind::Continuous, true)
}

/// [`solve_stein`] with the refinement and estimates of [`solve_continuous_refined`].
pub fn solve_stein_refined(
    phi: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
) -> Result<LyapunovSolution, LyapunovError> {
    solve(phi, q, Kind::Stein, true)
}

fn solve(
    a: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    kind: Kind,
    refine: bool,
) -> Result<LyapunovSolution, LyapunovError> {
    check(a, q)?;
    let n = a.nrows();
    if n == 0 {
        return Ok(LyapunovSolution {
            p: Mat::zeros(0, 0),
            residual: 0.0,
            balanced_residual: 0.0,
            sep_estimate: f64::INFINITY,
            condition_estimate: 1.0,
            forward_error_estimate: 0.0,
        });
    }
    let bal = balance(a);
    let schur = RealSchur::new(bal.matrix.as_ref())?;
    let c = congruence_diag(symmetrize(q).as_ref(), &bal.scale);
    let c_t = schur.u.transpose() * &c * &schur.u;
    let y = solve_quasi_triangular(&schur, c_t.as_ref(), kind)?;
    let x = symmetrize((&schur.u * &y * schur.u.transpose()).as_ref());
    // one step of iterative refinement with the residual in twice the working precision:
    // the correction both improves X and measures its error
    let (x, correction) = if refine {
        let b = bal.matrix.as_ref();
        let r = compensated_residual(b, b, x.as_ref(), c.as_ref(), kind);
        let r_t = schur.u.transpose() * &r * &schur.u;
        let dy = solve_quasi_triangular(&schur, r_t.as_ref(), kind)?;
        let dx = &schur.u * &dy * schur.u.transpose();
        let x = symmetrize((&x + &dx).as_ref());
        let correction = frob(dx.as_ref()) / frob(x.as_ref()).max(f64::MIN_POSITIVE);
        (x, Some(correction))
    } else {
        (x, None)
    };
    let dinv: Vec<f64> = bal.scale.iter().map(|d| 1.0 / d).collect();
    let p = symmetrize(congruence_diag(x.as_ref(), &dinv).as_ref());

    // the balanced residual, and from it the plain one: D is a power-of-two diagonal, so
    // D^-1 (B^T X + X B + C) D^-1 evaluates A^T P + P A + Q with the same roundings
    let rb = residual_matrix(bal.matrix.as_ref(), x.as_ref(), c.as_ref(), kind);
    let balanced_residual = ratio_or_zero(
        frob(rb.as_ref()),
        residual_scale(bal.matrix.as_ref(), x.as_ref(), c.as_ref(), kind),
    );
    let residual = ratio_or_zero(
        frob(congruence_diag(rb.as_ref(), &dinv).as_ref()),
        residual_scale(a, p.as_ref(), q, kind),
    );

    // Separation estimate: the solve gives ||Y|| / ||C||, a lower bound on ||L^-1||; the
    // refined solvers improve it by the power method on L^-* L^-1 from C
    let nc = frob(c_t.as_ref());
    let ratio = if refine {
        inverse_norm_lower_bound(&schur, &schur, kind, c_t.as_ref(), y.as_ref(), POWER_STEPS)?
    } else if nc > 0.0 {
        frob(y.as_ref()) / nc
    } else {
        0.0
    };
    let sep_estimate = if ratio > 0.0 {
        1.0 / ratio
    } else {
        f64::INFINITY
    };
    let tn = frob(schur.t.as_ref());
    let op_norm = match kind {
        Kind::Continuous => 2.0 * tn,
        Kind::Stein => tn * tn + 1.0,
        Kind::Delta => 2.0 * tn + tn * tn,
    };
    Ok(LyapunovSolution {
        p,
        residual,
        balanced_residual,
        sep_estimate,
        condition_estimate: op_norm / sep_estimate,
        forward_error_estimate: correction
            .unwrap_or_else(|| forward_error(op_norm / sep_estimate, balanced_residual, n)),
    })
}

/// Veltkamp's split `a = hi + lo` into two halves of 26 bits.
#[inline]
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a; // 2^27 + 1
    let hi = c - (c - a);
    (hi, a - hi)
}

/// `f64` pair `(p, e)` with `p + e = a * b` exactly (Dekker's TwoProduct; no FMA, which
/// the baseline x86-64 target only has as a slow library call). Valid away from overflow.
#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, al * bl - (((p - ah * bh) - al * bh) - ah * bl))
}

/// `(s, e)` with `s + e = a + b` exactly (Knuth's TwoSum).
#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `M^T N` (`m^T n` with `N = n_hi + n_lo`) in twice the working precision (Ogita-Rump-Oishi
/// Dot2 per entry), returned as `(hi, lo)`.
fn product_t_compensated(
    m: MatRef<'_, f64>,
    n_hi: MatRef<'_, f64>,
    n_lo: MatRef<'_, f64>,
) -> (Mat<f64>, Mat<f64>) {
    let k = m.nrows();
    let (mut hi, mut lo) = (
        Mat::<f64>::zeros(m.ncols(), n_hi.ncols()),
        Mat::<f64>::zeros(m.ncols(), n_hi.ncols()),
    );
    for j in 0..n_hi.ncols() {
        for i in 0..m.ncols() {
            let (mut s, mut c) = (0.0, 0.0);
            for l in 0..k {
                let (p, e) = two_prod(m[(l, i)], n_hi[(l, j)]);
                let (t, f) = two_sum(s, p);
                s = t;
                c += e + f + m[(l, i)] * n_lo[(l, j)];
            }
            let (h, l) = two_sum(s, c);
            hi[(i, j)] = h;
            lo[(i, j)] = l;
        }
    }
    (hi, lo)
}

/// The residual `Ba^T X + X Bb + C` (continuous), `Ba^T X Bb - X + C` (Stein) or
/// `Ba^T X + X Bb + Ba^T X Bb + C` (delta form) evaluated in twice the working precision,
/// rounded once (the right-hand side of the refinement step).
fn compensated_residual(
    ba: MatRef<'_, f64>,
    bb: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    kind: Kind,
) -> Mat<f64> {
    let (na, nb) = (x.nrows(), x.ncols());
    let zero_x = Mat::<f64>::zeros(na, nb);
    let zero_xt = Mat::<f64>::zeros(nb, na);
    let xt = x.transpose().to_owned();
    // X Bb = (Bb^T X^T)^T, needed by every form
    let (h, l) = product_t_compensated(bb, xt.as_ref(), zero_xt.as_ref());
    let (xb_hi, xb_lo) = (h.transpose().to_owned(), l.transpose().to_owned());
    let mut terms: Vec<(Mat<f64>, Mat<f64>)> = Vec::with_capacity(3);
    if kind != Kind::Stein {
        terms.push(product_t_compensated(ba, x, zero_x.as_ref()));
        terms.push((xb_hi.clone(), xb_lo.clone()));
    }
    if kind != Kind::Continuous {
        terms.push(product_t_compensated(ba, xb_hi.as_ref(), xb_lo.as_ref()));
    }
    Mat::from_fn(na, nb, |i, j| {
        let (mut s, mut e) = two_sum(
            c[(i, j)],
            if kind == Kind::Stein { -x[(i, j)] } else { 0.0 },
        );
        for (hi, lo) in &terms {
            let (t, f) = two_sum(s, hi[(i, j)]);
            s = t;
            e += f + lo[(i, j)];
        }
        s + e
    })
}

/// Solves `A^T P + P A = -Q` for a block-diagonal `A = diag(A_1, ..., A_k)` given by its
/// diagonal blocks (`Q` and `P` in the same block ordering). Every pair of blocks is a
/// Sylvester equation `A_a^T P_ab + P_ab A_b = -Q_ab`, solved on the separate Schur forms of
/// the balanced blocks. This keeps identical defective blocks (the axes of a stage observer
/// with the same poles) from being mixed by one big Schur decomposition, where their
/// clustered eigenvalues cost accuracy. Each pair gets one step of compensated iterative
/// refinement, whose size is the reported `forward_error_estimate` (see module docs).
pub fn solve_continuous_blocks(
    blocks: &[MatRef<'_, f64>],
    q: MatRef<'_, f64>,
) -> Result<LyapunovSolution, LyapunovError> {
    solve_blocks(blocks, q, Kind::Continuous)
}

/// Stein equation `Phi^T P Phi - P = -Q` for `Phi = I + diag(D_1, ..., D_k)`, given the
/// blocks `D_a = Phi_a - I`, solved in the delta form `D^T P + P D + D^T P D = -Q`. For fast
/// sampling (`Phi -> I`, poles `z -> 1`) this is the well-conditioned formulation: the
/// plain Stein form must resolve `1 - z_i z_j` against 1 and loses about
/// `(2n-1) log10(1/(1-z^2))` digits on defective blocks. The residual reported is that of
/// the plain Stein equation.
pub fn solve_stein_delta_blocks(
    deltas: &[MatRef<'_, f64>],
    q: MatRef<'_, f64>,
) -> Result<LyapunovSolution, LyapunovError> {
    solve_blocks(deltas, q, Kind::Delta)
}

/// Block-diagonal counterpart of [`solve_stein`] (see [`solve_continuous_blocks`]).
pub fn solve_stein_blocks(
    blocks: &[MatRef<'_, f64>],
    q: MatRef<'_, f64>,
) -> Result<LyapunovSolution, LyapunovError> {
    solve_blocks(blocks, q, Kind::Stein)
}

fn solve_blocks(
    blocks: &[MatRef<'_, f64>],
    q: MatRef<'_, f64>,
    kind: Kind,
) -> Result<LyapunovSolution, LyapunovError> {
    let offs: Vec<usize> = blocks
        .iter()
        .scan(0, |o, b| {
            let s = *o;
            *o += b.nrows();
            Some(s)
        })
        .collect();
    let dim: usize = blocks.iter().map(|b| b.nrows()).sum();
    let full = Mat::from_fn(dim, dim, |i, j| {
        let a = offs.iter().rposition(|&o| o <= i).unwrap_or(0);
        let b = offs.iter().rposition(|&o| o <= j).unwrap_or(0);
        if a == b {
            blocks[a][(i - offs[a], j - offs[a])]
        } else {
            0.0
        }
    });
    check(full.as_ref(), q)?;
    let bals: Vec<_> = blocks.iter().map(|b| balance(*b)).collect();
    let schurs = bals
        .iter()
        .map(|b| RealSchur::new(b.matrix.as_ref()))
        .collect::<Result<Vec<_>, _>>()?;
    let q = symmetrize(q);
    let mut p = Mat::<f64>::zeros(dim, dim);
    let mut ratio = 0.0_f64;
    let mut op_norm = 0.0_f64;
    // solved pairs with the squared Frobenius norms of their refinement step and solution
    let mut solved: Vec<(usize, usize, f64, f64)> = Vec::new();
    let (mut step2, mut x2) = (0.0_f64, 0.0_f64);
    let q_block = |a: usize, b: usize| {
        Mat::from_fn(blocks[a].nrows(), blocks[b].nrows(), |i, j| {
            q[(offs[a] + i, offs[b] + j)]
        })
    };
    for a in 0..blocks.len() {
        for b in a..blocks.len() {
            let (na, nb) = (blocks[a].nrows(), blocks[b].nrows());
            let (da, db) = (&bals[a].scale, &bals[b].scale);
            let cab = Mat::from_fn(na, nb, |i, j| da[i] * q[(offs[a] + i, offs[b] + j)] * db[j]);
            if a != b && cab.norm_max() == 0.0 {
                continue; // Q_ab = 0 gives P_ab = 0 (the Sylvester operator is regular)
            }
            // identical block pairs (axes with the same poles and weights) share one solve
            let weight = if a == b { 1.0 } else { 2.0 }; // P_ab and P_ba
            if let Some(&(a0, b0, dx0, x0)) = solved.iter().find(|&&(a0, b0, _, _)| {
                blocks[a0] == blocks[a]
                    && blocks[b0] == blocks[b]
                    && q_block(a0, b0) == q_block(a, b)
            }) {
                step2 += weight * dx0;
                x2 += weight * x0;
                for i in 0..na {
                    for j in 0..nb {
                        let v = p[(offs[a0] + i, offs[b0] + j)];
                        p[(offs[a] + i, offs[b] + j)] = v;
                        p[(offs[b] + j, offs[a] + i)] = v;
                    }
                }
                continue;
            }
            let ct = schurs[a].u.transpose() * &cab * &schurs[b].u;
            let y = solve_quasi_triangular_pair(&schurs[a], &schurs[b], ct.as_ref(), kind)?;
            let x = &schurs[a].u * &y * schurs[b].u.transpose();
            // one step of iterative refinement with the residual in twice the working
            // precision: the step both improves X_ab and measures its error
            let (ba, bb) = (bals[a].matrix.as_ref(), bals[b].matrix.as_ref());
            let r = compensated_residual(ba, bb, x.as_ref(), cab.as_ref(), kind);
            let r_t = schurs[a].u.transpose() * &r * &schurs[b].u;
            let dy = solve_quasi_triangular_pair(&schurs[a], &schurs[b], r_t.as_ref(), kind)?;
            let dx = &schurs[a].u * &dy * schurs[b].u.transpose();
            let x = &x + &dx;
            let (dx_sq, x_sq) = (frob(dx.as_ref()).powi(2), frob(x.as_ref()).powi(2));
            step2 += weight * dx_sq;
            x2 += weight * x_sq;
            solved.push((a, b, dx_sq, x_sq));
            for i in 0..na {
                for j in 0..nb {
                    let v = x[(i, j)] / (da[i] * db[j]);
                    p[(offs[a] + i, offs[b] + j)] = v;
                    p[(offs[b] + j, offs[a] + i)] = v;
                }
            }
            // separation of this pair's operator: the power method on L^-* L^-1 from the
            // right-hand side (one step: two more triangular solves)
            ratio = ratio.max(inverse_norm_lower_bound(
                &schurs[a],
                &schurs[b],
                kind,
                ct.as_ref(),
                y.as_ref(),
                1,
            )?);
            let (ta, tb) = (frob(schurs[a].t.as_ref()), frob(schurs[b].t.as_ref()));
            op_norm = op_norm.max(match kind {
                Kind::Continuous => ta + tb,
                Kind::Stein => ta * tb + 1.0,
                Kind::Delta => ta + tb + ta * tb,
            });
        }
    }
    let scale: Vec<f64> = bals.iter().flat_map(|b| b.scale.iter().copied()).collect();
    let (residual, balanced_residual) = if kind == Kind::Delta {
        let phi = Mat::from_fn(dim, dim, |i, j| {
            full[(i, j)] + if i == j { 1.0 } else { 0.0 }
        });
        (
            relative_residual(phi.as_ref(), p.as_ref(), q.as_ref(), Kind::Stein),
            balanced_residual(phi.as_ref(), p.as_ref(), q.as_ref(), Kind::Stein, &scale),
        )
    } else {
        (
            relative_residual(full.as_ref(), p.as_ref(), q.as_ref(), kind),
            balanced_residual(full.as_ref(), p.as_ref(), q.as_ref(), kind, &scale),
        )
    };
    let sep_estimate = if ratio > 0.0 {
        1.0 / ratio
    } else {
        f64::INFINITY
    };
    Ok(LyapunovSolution {
        p,
        residual,
        balanced_residual,
        sep_estimate,
        condition_estimate: op_norm / sep_estimate,
        forward_error_estimate: if x2 > 0.0 { (step2 / x2).sqrt() } else { 0.0 },
    })
}

/// The normwise relative residual of a continuous Lyapunov (`stein = false`) or Stein
/// (`stein = true`) solution, as defined in the module docs.
pub fn residual_of(a: MatRef<'_, f64>, p: MatRef<'_, f64>, q: MatRef<'_, f64>, stein: bool) -> f64 {
    relative_residual(a, p, q, if stein { Kind::Stein } else { Kind::Continuous })
}

fn relative_residual(
    a: MatRef<'_, f64>,
    p: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    kind: Kind,
) -> f64 {
    ratio_or_zero(
        frob(residual_matrix(a, p, q, kind).as_ref()),
        residual_scale(a, p, q, kind),
    )
}

/// `A^T P + P A + Q` (continuous) or `A^T P A - P + Q` (Stein and delta: the plain Stein
/// form of `Phi = A`).
fn residual_matrix(
    a: MatRef<'_, f64>,
    p: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    kind: Kind,
) -> Mat<f64> {
    match kind {
        Kind::Continuous => {
            let ap = a.transpose() * p;
            &ap + ap.transpose() + q
        }
        Kind::Stein | Kind::Delta => a.transpose() * p * a - p + q,
    }
}

/// The denominator of the normwise relative residual (see module docs).
fn residual_scale(a: MatRef<'_, f64>, p: MatRef<'_, f64>, q: MatRef<'_, f64>, kind: Kind) -> f64 {
    let na = frob(a);
    match kind {
        Kind::Continuous => 2.0 * na * frob(p) + frob(q),
        Kind::Stein | Kind::Delta => na * na * frob(p) + frob(p) + frob(q),
    }
}

fn ratio_or_zero(num: f64, den: f64) -> f64 {
    if den == 0.0 {
        0.0
    } else {
        num / den
    }
}

/// The normwise relative residual of the balanced equation, the one the solver works on:
/// `B = D^-1 A D`, `X = D P D`, `C = D Q D` (`d` the balancing scale), so that entries of a
/// `P` spanning many decades all count, not only the largest.
fn balanced_residual(
    a: MatRef<'_, f64>,
    p: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    kind: Kind,
    d: &[f64],
) -> f64 {
    let n = a.nrows();
    let b = Mat::from_fn(n, n, |i, j| a[(i, j)] * d[j] / d[i]);
    let x = Mat::from_fn(n, n, |i, j| d[i] * p[(i, j)] * d[j]);
    let c = Mat::from_fn(n, n, |i, j| d[i] * q[(i, j)] * d[j]);
    relative_residual(b.as_ref(), x.as_ref(), c.as_ref(), kind)
}

/// The factor of the adjoint solve: `S = J T^T J` with `J` the reversal permutation, again
/// upper quasi-triangular, its diagonal blocks those of `T` in reverse order. Only `t` and
/// `blocks` are set (the quasi-triangular solvers use nothing else).
///
/// Why: the adjoint of `L(Y) = Ta^T Y + Y Tb` in the Frobenius inner product is
/// `L*(Z) = Ta Z + Z Tb^T` (Stein: `Ta^T Y Tb - Y` and `Ta Z Tb^T - Z`), and with
/// `Z = Ja V Jb` it becomes `Ja (Sa^T V + V Sb) Ja` (resp. `Ja (Sa^T V Sb - V) Jb`): the
/// forward solver on `(Sa, Sb)` solves the adjoint equation.
fn reversed(s: &RealSchur) -> RealSchur {
    let n = s.t.nrows();
    RealSchur {
        u: Mat::zeros(0, 0),
        t: Mat::from_fn(n, n, |i, j| s.t[(n - 1 - j, n - 1 - i)]),
        blocks: s
            .blocks
            .iter()
            .rev()
            .map(|&(k, size)| (n - k - size, size))
            .collect(),
    }
}

/// `Ja W Jb`: rows and columns in reverse order.
fn flip(w: MatRef<'_, f64>) -> Mat<f64> {
    let (r, c) = (w.nrows(), w.ncols());
    Mat::from_fn(r, c, |i, j| w[(r - 1 - i, c - 1 - j)])
}

/// A lower bound on `||L^-1||` (the operator norm induced by the Frobenius norm, so
/// `1 / sep(Ta, Tb)`) by `steps` steps of the power method on `L^-* L^-1` (Frobenius-norm
/// Higham-style estimation with the adjoint solve of [`reversed`]), started from `x` with
/// `y = -L^-1(x)` already solved (a zero `x` is replaced by a fixed start). Unlike inverse iteration on `L` alone, which finds the
/// smallest eigenvalue of a non-normal operator, this converges to its smallest singular
/// value, the separation SB03MD estimates. Every iterate is a lower bound.
fn inverse_norm_lower_bound(
    sa: &RealSchur,
    sb: &RealSchur,
    kind: Kind,
    x: MatRef<'_, f64>,
    y: MatRef<'_, f64>,
    steps: usize,
) -> Result<f64, LyapunovError> {
    let nx = frob(x);
    let (mut y, mut best) = if nx > 0.0 {
        (y.to_owned(), frob(y) / nx)
    } else {
        // a zero right-hand side: a fixed start that no structure is aligned against
        let (na, nb) = (x.nrows(), x.ncols());
        let x = Mat::from_fn(na, nb, |i, j| 1.0 + ((i * 7 + j * 3) % 5) as f64);
        let x = Mat::from_fn(na, nb, |i, j| x[(i, j)] / frob(x.as_ref()));
        let y = solve_quasi_triangular_pair(sa, sb, x.as_ref(), kind)?;
        let best = frob(y.as_ref());
        (y, best)
    };
    let (ra, rb) = (reversed(sa), reversed(sb));
    for _ in 0..steps {
        let ny = frob(y.as_ref());
        if ny == 0.0 || !ny.is_finite() {
            break;
        }
        // x = L^-* y / ||L^-* y|| (the signs of the two solves cancel)
        let v = solve_quasi_triangular_pair(&ra, &rb, flip(y.as_ref()).as_ref(), kind)?;
        let z = flip(v.as_ref());
        let nz = frob(z.as_ref());
        if nz == 0.0 || !nz.is_finite() {
            break;
        }
        let x = Mat::from_fn(z.nrows(), z.ncols(), |i, j| z[(i, j)] / nz);
        y = solve_quasi_triangular_pair(sa, sb, x.as_ref(), kind)?;
        best = best.max(frob(y.as_ref()));
    }
    Ok(best)
}

/// Solves `T^T Y + Y T = -C` or `T^T Y T - Y = -C` for quasi-triangular `T`.
fn solve_quasi_triangular(
    s: &RealSchur,
    c: MatRef<'_, f64>,
    kind: Kind,
) -> Result<Mat<f64>, LyapunovError> {
    solve_quasi_triangular_pair(s, s, c, kind)
}

/// Inner product with eight independent accumulators (vectorizes; the order of the
/// additions differs from a plain loop only by rounding).
#[inline]
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0_f64; 8];
    let mut xc = x.chunks_exact(8);
    let mut yc = y.chunks_exact(8);
    for (a, b) in (&mut xc).zip(&mut yc) {
        for k in 0..8 {
            acc[k] += a[k] * b[k];
        }
    }
    let mut tail = 0.0;
    for (a, b) in xc.remainder().iter().zip(yc.remainder()) {
        tail += a * b;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Below this many rows and columns a block pair goes to the entry-wise kernel.
const RECURSION_BASE: usize = 32;

/// Solves `Ta^T Y + Y Tb = -C` or `Ta^T Y Tb - Y = -C` (`Y` is `na x nb`).
///
/// Recursive blocking (Jonsson and Kagstrom): the larger dimension is split at a diagonal
/// block boundary near its middle, the first half solved, its contribution moved into the
/// right-hand side of the second half by matrix products (faer's matmul), and the second
/// half solved. With `Tb = [[T11, T12], [0, T22]]` and `Y = [Y1, Y2]`:
/// * continuous: `Ta^T Y2 + Y2 T22 = -(C2 + Y1 T12)`;
/// * Stein: `Ta^T Y2 T22 - Y2 = -(C2 + Ta^T Y1 T12)`;
/// * delta: both terms, `W = Y1 T12`, `-(C2 + W + Ta^T W)`;
///
/// and likewise for a split of the rows of `Ta`. Small pairs go to [`solve_kernel`]. The
/// work is `O(na nb (na + nb))` as in the entry-wise recursion, but mostly in matrix
/// products.
fn solve_quasi_triangular_pair(
    sa: &RealSchur,
    sb: &RealSchur,
    c: MatRef<'_, f64>,
    kind: Kind,
) -> Result<Mat<f64>, LyapunovError> {
    let mut y = c.to_owned();
    solve_recursive(
        (sa.t.as_ref(), &sa.blocks),
        (sb.t.as_ref(), &sb.blocks),
        y.as_mut(),
        kind,
    )?;
    Ok(y)
}

/// Diagonal blocks `(start, size)` of a quasi-triangular factor.
type Blocks = [(usize, usize)];

/// A quasi-triangular factor with its diagonal blocks.
type Factor<'a> = (MatRef<'a, f64>, &'a Blocks);

/// The diagonal blocks of a factor split at the block boundary nearest its middle:
/// `(cut, first blocks, second blocks shifted to start at 0)`.
fn split_blocks(blocks: &Blocks, n: usize) -> (usize, &Blocks, Vec<(usize, usize)>) {
    let k = blocks
        .iter()
        .position(|&(start, _)| 2 * start >= n)
        .unwrap_or(blocks.len() - 1)
        .max(1);
    let cut = blocks[k].0;
    let second = blocks[k..]
        .iter()
        .map(|&(start, size)| (start - cut, size))
        .collect();
    (cut, &blocks[..k], second)
}

fn solve_recursive(
    a: Factor<'_>,
    b: Factor<'_>,
    mut c: MatMut<'_, f64>,
    kind: Kind,
) -> Result<(), LyapunovError> {
    use faer::linalg::matmul::matmul;
    use faer::reborrow::{Reborrow, ReborrowMut};
    use faer::{Accum, Par};
    let ((ta, ba), (tb, bb)) = (a, b);
    let (na, nb) = (ta.nrows(), tb.nrows());
    if (na <= RECURSION_BASE && nb <= RECURSION_BASE) || (ba.len() <= 1 && bb.len() <= 1) {
        let y = solve_kernel(a, b, c.as_ref(), kind)?;
        c.copy_from(&y);
        return Ok(());
    }
    if bb.len() > 1 && (nb >= na || ba.len() <= 1) {
        // split the columns: Y = [Y1, Y2]
        let (s, first, second) = split_blocks(bb, nb);
        let (mut c1, mut c2) = c.split_at_col_mut(s);
        solve_recursive(a, (tb.submatrix(0, 0, s, s), first), c1.rb_mut(), kind)?;
        let t12 = tb.submatrix(0, s, s, nb - s);
        let w = c1.rb() * t12;
        if kind != Kind::Stein {
            c2 += &w;
        }
        if kind != Kind::Continuous {
            matmul(c2.rb_mut(), Accum::Add, ta.transpose(), &w, 1.0, Par::Seq);
        }
        solve_recursive(a, (tb.submatrix(s, s, nb - s, nb - s), &second), c2, kind)
    } else {
        // split the rows: Y = [Y1; Y2]
        let (s, first, second) = split_blocks(ba, na);
        let (mut c1, mut c2) = c.split_at_row_mut(s);
        solve_recursive((ta.submatrix(0, 0, s, s), first), b, c1.rb_mut(), kind)?;
        let a12 = ta.submatrix(0, s, s, na - s);
        let w = a12.transpose() * c1.rb();
        if kind != Kind::Stein {
            c2 += &w;
        }
        if kind != Kind::Continuous {
            matmul(c2.rb_mut(), Accum::Add, &w, tb, 1.0, Par::Seq);
        }
        solve_recursive((ta.submatrix(s, s, na - s, na - s), &second), b, c2, kind)
    }
}

/// The entry-wise kernel of [`solve_quasi_triangular_pair`]: column-block recursion over the
/// quasi-triangular factors; all inner products run over contiguous memory (`Ta`, `Tb` and
/// `Y` column-major, plus `Y^T` for the row sums).
fn solve_kernel(
    a: Factor<'_>,
    b: Factor<'_>,
    c: MatRef<'_, f64>,
    kind: Kind,
) -> Result<Mat<f64>, LyapunovError> {
    let ((ta_m, a_blocks), (tb_m, b_blocks)) = (a, b);
    let (na, nb) = (ta_m.nrows(), tb_m.nrows());
    let col_major = |t: MatRef<'_, f64>| -> Vec<f64> {
        let n = t.nrows();
        (0..n * n).map(|k| t[(k % n, k / n)]).collect()
    };
    let ta = col_major(ta_m);
    let tb = col_major(tb_m);
    let mut y = vec![0.0; na * nb]; // y[col * na + row]
    let mut yt = vec![0.0; na * nb]; // yt[row * nb + col] = Y(row, col)
    let mut w_known = vec![0.0; 2 * na];
    let mut v = vec![0.0; 2 * na];
    // No pivot tolerance: a block system is singular only when an eigenvalue sum (or
    // product) is exactly 0 (1), so every Hurwitz (Schur-stable) matrix is accepted. A
    // nearly singular block (`-1e-15 +- i`: P = 5e14 I) is solved to full relative accuracy
    // by the pivoted elimination; its conditioning shows in the reported sep estimate.
    let tol = 0.0;
    let stein_terms = kind != Kind::Continuous;
    let sum_terms = kind != Kind::Stein;
    for &(cj, qj) in b_blocks {
        if stein_terms {
            for cc in 0..qj {
                let col = cj + cc;
                let tcol = &tb[col * nb..col * nb + cj];
                for r in 0..na {
                    w_known[cc * na + r] = dot(&yt[r * nb..r * nb + cj], tcol);
                    v[cc * na + r] = 0.0;
                }
            }
        }
        for &(ri, pi) in a_blocks {
            let mut rhs = [0.0_f64; 4];
            for cc in 0..qj {
                let col = cj + cc;
                for rr in 0..pi {
                    let r = ri + rr;
                    let mut acc = c[(r, col)];
                    let tar = &ta[r * na..r * na + na];
                    if sum_terms {
                        acc += dot(&tar[..ri], &y[col * na..col * na + ri]);
                        acc += dot(&yt[r * nb..r * nb + cj], &tb[col * nb..col * nb + cj]);
                    }
                    if stein_terms {
                        acc += dot(&tar[..ri + pi], &w_known[cc * na..cc * na + ri + pi]);
                        acc += dot(&tar[..ri], &v[cc * na..cc * na + ri]);
                    }
                    rhs[cc * pi + rr] = -acc;
                }
            }
            // Kronecker system on vec(Y_ij) (column-major, size pi*qj).
            let m = pi * qj;
            let mut k = [0.0_f64; 16];
            for cc in 0..qj {
                for rr in 0..pi {
                    let row = cc * pi + rr;
                    for c2 in 0..qj {
                        for r2 in 0..pi {
                            let colk = c2 * pi + r2;
                            let tii_t = ta[(ri + rr) * na + ri + r2]; // (T_ii^T)_{rr, r2}
                            let tjj = tb[(cj + cc) * nb + cj + c2]; // (T_jj)_{c2, cc}
                            let sum = (if c2 == cc { tii_t } else { 0.0 })
                                + (if r2 == rr { tjj } else { 0.0 });
                            k[row * m + colk] = match kind {
                                Kind::Continuous => sum,
                                Kind::Stein => tii_t * tjj - if row == colk { 1.0 } else { 0.0 },
                                Kind::Delta => sum + tii_t * tjj,
                            };
                        }
                    }
                }
            }
            if solve_small(&mut k, &mut rhs, m, tol).is_none() {
                return Err(match kind {
                    Kind::Continuous => LyapunovError::Singular {
                        kind: "whose sum is zero",
                        stable: "Hurwitz",
                    },
                    Kind::Stein | Kind::Delta => LyapunovError::Singular {
                        kind: "whose product is one",
                        stable: "Schur stable",
                    },
                });
            }
            for cc in 0..qj {
                for rr in 0..pi {
                    let val = rhs[cc * pi + rr];
                    y[(cj + cc) * na + ri + rr] = val;
                    yt[(ri + rr) * nb + cj + cc] = val;
                }
            }
            if stein_terms {
                for rr in 0..pi {
                    let r = ri + rr;
                    for cc in 0..qj {
                        let col = cj + cc;
                        v[cc * na + r] = (0..qj)
                            .map(|c2| yt[r * nb + cj + c2] * tb[col * nb + cj + c2])
                            .sum();
                    }
                }
            }
        }
    }
    Ok(Mat::from_fn(na, nb, |i, j| y[j * na + i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuous_closed_form_2x2() {
        // A = [[0,1],[-k,-c]]: P for Q = I has a closed form.
        let (k, c) = (2.0, 3.0);
        let a = faer::mat![[0.0, 1.0], [-k, -c]];
        let q = Mat::<f64>::identity(2, 2);
        let s = solve_continuous(a.as_ref(), q.as_ref()).unwrap();
        // Solve by hand: equations from A^T P + P A = -I.
        let p12 = 1.0 / (2.0 * k);
        let p22 = (1.0 + 2.0 * p12) / (2.0 * c);
        let p11 = c * p12 + k * p22;
        assert!((s.p[(0, 0)] - p11).abs() < 1e-14 * p11);
        assert!((s.p[(0, 1)] - p12).abs() < 1e-14);
        assert!((s.p[(1, 1)] - p22).abs() < 1e-14);
        assert!(s.residual < 1e-15);
    }

    #[test]
    fn stein_scalar_and_defective() {
        let phi = faer::mat![[0.5, 1.0], [0.0, 0.5]];
        let q = Mat::<f64>::identity(2, 2);
        let s = solve_stein(phi.as_ref(), q.as_ref()).unwrap();
        assert!(s.residual < 1e-15, "{}", s.residual);
        assert!((s.p[(0, 0)] - 4.0 / 3.0).abs() < 1e-14);
    }

    #[test]
    fn a_barely_hurwitz_matrix_is_solved_to_full_accuracy() {
        // eigenvalues -1e-15 +- i: the exact solution of A^T P + P A = -I is P = 5e14 I
        let a = faer::mat![[-1e-15, 1.0], [-1.0, -1e-15]];
        let s = solve_continuous(a.as_ref(), Mat::<f64>::identity(2, 2).as_ref()).unwrap();
        for (i, j, want) in [(0, 0, 5e14), (1, 1, 5e14), (0, 1, 0.0), (1, 0, 0.0)] {
            assert!(
                (s.p[(i, j)] - want).abs() <= 1e-14 * 5e14,
                "{i} {j}: {}",
                s.p[(i, j)]
            );
        }
    }

    #[test]
    fn singular_cases_are_errors() {
        let a = faer::mat![[0.0, 1.0], [-1.0, 0.0]];
        let q = Mat::<f64>::identity(2, 2);
        assert!(matches!(
            solve_continuous(a.as_ref(), q.as_ref()),
            Err(LyapunovError::Singular { .. })
        ));
        let nan = faer::mat![[f64::NAN]];
        assert!(matches!(
            solve_continuous(nan.as_ref(), faer::mat![[1.0]].as_ref()),
            Err(LyapunovError::NonFinite { .. })
        ));
    }

    #[test]
    fn the_balanced_residual_sees_small_entries() {
        // m = 5 at w_o = 1e5: P spans 60 decades
        let w: f64 = 1e5;
        let binom = [7.0, 21.0, 35.0, 35.0, 21.0, 7.0, 1.0];
        let gains: Vec<f64> = (0..7).map(|k| binom[k] * w.powi(k as i32 + 1)).collect();
        let a = crate::model::axis_error_matrix(&gains);
        let q = Mat::<f64>::identity(7, 7);
        let s = solve_continuous(a.as_ref(), q.as_ref()).unwrap();
        assert!(s.balanced_residual < 1e-14, "{:e}", s.balanced_residual);
        // P_56 = -1/2 exactly (row 6 of A^T P + P A = -I); spoil it by 1e-6
        let mut bad = s.p.clone();
        bad[(5, 6)] *= 1.0 + 1e-6;
        bad[(6, 5)] = bad[(5, 6)];
        let d = balance(a.as_ref()).scale;
        let plain = relative_residual(a.as_ref(), bad.as_ref(), q.as_ref(), Kind::Continuous);
        let balanced =
            balanced_residual(a.as_ref(), bad.as_ref(), q.as_ref(), Kind::Continuous, &d);
        assert!(plain < 1e-40, "the plain residual cannot see it: {plain:e}");
        assert!(balanced > 1e-9, "the balanced residual does: {balanced:e}");
    }
}
