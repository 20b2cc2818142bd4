//! Robust eigenstructure assignment for several outputs (Kautsky, Nichols and Van Dooren 1985;
//! Tits and Yang 1996).
//!
//! The observer problem `eig(A - L C) = poles` is solved as its dual, the state-feedback
//! problem `eig(F - G K) = poles` with `F = A^T`, `G = C^T`, `L = K^T`. The closed-loop left
//! eigenvectors of the observer are the right eigenvectors `x_j` of `F - G K`, and their
//! conditioning is what decides how far the poles move under a perturbation of the model
//! (Bauer-Fike: by at most `kappa(X) ||dA||`).
//!
//! **The freedom.** With the SVD `G = [U_0 U_1] [S_r V_r^T; 0]` (`r = rank G`), `x_j` is an
//! eigenvector of `F - G K` for `lambda_j` exactly when it lies in
//! `S_j = ker U_1^T (F - lambda_j I)`, an `r`-dimensional space (PBH: `(F, G)` controllable).
//! Any nonsingular `X = [x_1 ... x_n]` with `x_j in S_j` gives the gain
//! `K = V_r S_r^-1 U_0^T (F - X Lambda X^-1)`.
//!
//! **The choice.** Among these, maximize `|det X|` over unit columns (Tits-Yang's measure of
//! robustness, the volume spanned by the eigenvectors; `kappa` follows it closely). The
//! iteration sweeps over
//! - every pair `(i, j)` of real poles: with `u, v` an orthonormal basis of the complement of
//!   the other columns, `|det X|` is proportional to `|x_i^T (u v^T - v u^T) x_j|`, maximized
//!   over `x_i = S_i mu`, `x_j = S_j nu` by the leading singular pair of
//!   `S_i^T (u v^T - v u^T) S_j` (a global maximum for the pair, so `|det X|` never decreases);
//! - every complex pair `lambda, conj(lambda)` with eigenvectors `z, conj(z)` stored as
//!   `Re z, Im z`: with `w = u + i v`, `|det X|` is proportional to
//!   `|z^H (w w^H - conj(w) w^T) z|`, maximized over unit `z = S mu` by the eigenvector of the
//!   Hermitian `S^H (w w^H - conj(w) w^T) S` of largest modulus;
//! - a lone real pole (no partner): `x_i` = the projection onto `S_i` of the normal to the
//!   other columns (Kautsky-Nichols-Van Dooren method 0).
//!
//! The sweeps stop when `log |det X|` changes by less than [`TOLERANCE`] (Tits-Yang's own test
//! uses `1e-3` relative; this one is tighter), or after [`MAX_SWEEPS`], or when the sweep
//! budget of a large problem is spent (`SWEEP_WORK`: `n = 64` takes 3 sweeps per start).
//!
//! **Repeated poles.** A pole of multiplicity `k <= r` gets `k` linearly independent vectors of
//! its `S_j` (the start takes orthogonal ones, and the pair updates keep them apart), so the
//! closed loop is diagonalizable: no Jordan block. A multiplicity above `r` forces a Jordan
//! block; that case is left to the cyclic route of [`super::place_observer`].

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};
use num_complex::Complex64;

/// Stop when `log |det X|` changes by less than this in one sweep.
pub const TOLERANCE: f64 = 1e-12;
/// Most sweeps of the iteration.
pub const MAX_SWEEPS: usize = 60;
/// Starting points tried (the first deterministic, the others seeded random) up to `n = 32`
/// (twice as many up to `n = 16`); the result with the best-conditioned eigenvectors is
/// kept, because `|det X|` has local maxima. A sweep costs `O(n^4)`, so larger problems try
/// 2.
pub const STARTS: usize = 6;

/// The work of all sweeps of one placement, in units of `n^4` (one sweep of a problem of
/// `n` states costs about `n^4` such units, 3 ns each on a 2-core AMD EPYC): every start
/// and both coordinate systems of [`super::place`] share it, so that `n = 64` stays within
/// about 1 s. Large problems thus take fewer sweeps; the condition number settles within
/// 0.5 % after five (measured at `n = 64`, `p = 32`).
const SWEEP_WORK: f64 = 2e8;

/// The most sweeps per start: [`SWEEP_WORK`] shared by `starts` starts in two coordinate
/// systems, at least 3 and at most [`MAX_SWEEPS`].
fn sweep_cap(n: usize, starts: usize) -> usize {
    let per = SWEEP_WORK / ((n as f64).powi(4) * starts as f64 * 2.0);
    (per as usize).clamp(3, MAX_SWEEPS)
}

fn starts_for(n: usize) -> usize {
    match n {
        0..=16 => 2 * STARTS,
        17..=32 => STARTS,
        _ => 2,
    }
}

/// What the iteration produced, in the state-feedback form `F - G K`.
#[derive(Clone, Debug)]
pub struct Assignment {
    /// `K` (`p x n`).
    pub k: Mat<f64>,
    /// The eigenvector matrix, unit columns (`z`, `conj z` for a complex pair).
    pub x: Mat<Complex64>,
    /// Sweeps taken (0 when the eigenvectors are free, `rank G = n`).
    pub sweeps: usize,
}

/// One real pole or one complex pair, with the basis of its admissible eigenvectors.
enum Block {
    Real {
        pole: f64,
        col: usize,
        s: Mat<f64>,
    },
    Pair {
        pole: Complex64,
        col: usize,
        s: Mat<Complex64>,
    },
}

/// Robust assignment of `poles` (closed under conjugation, real poles first, each pair as
/// `a + bi, a - bi`, as [`crate::poles::PoleSet`] orders them) to `F - G K`. `None` when a pole
/// is repeated more than `rank G` times or `(F, G)` is not controllable at a pole. The start
/// with the best-conditioned eigenvectors ([`eigenspace_condition`]); [`assign_all`] gives
/// every start's result.
pub fn assign(f: MatRef<'_, f64>, g: MatRef<'_, f64>, poles: &[Complex64]) -> Option<Assignment> {
    assign_all(f, g, poles, None).into_iter().next()
}

/// [`assign`]'s result from every start, the best-conditioned first, so that a caller whose
/// accuracy check refuses one can take the next. With `unscale = Some(d)` the problem is a
/// balanced one (`F = D A^T D^-1`) and the condition that ranks the iterates is the one of
/// the user's eigenvectors `D^-1 x`.
pub fn assign_all(
    f: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    poles: &[Complex64],
    unscale: Option<&[f64]>,
) -> Vec<Assignment> {
    assign_starts(f, g, poles, unscale).unwrap_or_default()
}

fn assign_starts(
    f: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    poles: &[Complex64],
    unscale: Option<&[f64]>,
) -> Option<Vec<Assignment>> {
    let n = f.nrows();
    let p = g.ncols();
    let svd = g.svd().ok()?;
    let sv: Vec<f64> = (0..p.min(n)).map(|k| svd.S()[k]).collect();
    let s_max = sv.first().copied().unwrap_or(0.0);
    let r = sv
        .iter()
        .filter(|&&s| s > (n.max(p) as f64) * f64::EPSILON * s_max)
        .count();
    if r == 0 {
        return None;
    }
    for q in poles {
        if poles.iter().filter(|o| *o == q).count() > r {
            return None;
        }
    }
    let u = svd.U();
    let u1 = u.subcols(r, n - r);
    let blocks = admissible_bases(f, u1, poles, r)?;
    let mut results: Vec<(f64, Assignment)> = Vec::new();
    let starts = if r == n { 1 } else { starts_for(n) };
    for attempt in 0..starts {
        let mut x = start(&blocks, n, r, attempt);
        let mut sweeps = 0;
        // the iterate with the best-conditioned eigenvectors seen: the sweeps maximize the
        // volume, which the condition follows closely but not exactly
        let condition_of = |x: &Mat<f64>| {
            let xc = complex_eigenvectors(&blocks, x);
            let kappa = match unscale {
                None => eigenspace_condition(xc.as_ref(), poles),
                Some(d) => {
                    let user = Mat::from_fn(n, n, |i, j| xc[(i, j)] / d[i]);
                    eigenspace_condition(unit_columns(user.as_ref()).as_ref(), poles)
                }
            };
            (kappa, xc)
        };
        let (mut best_kappa, mut best_xc) = condition_of(&x);
        let (mut best_x, mut best_sweeps) = (x.clone(), 0);
        if r < n {
            let mut log_det = log_abs_det(&x);
            let cap = sweep_cap(n, starts);
            while sweeps < cap {
                let mut it = Iterate::new(x);
                sweep(&blocks, &mut it);
                x = it.x;
                sweeps += 1;
                let (kappa, xc) = condition_of(&x);
                if kappa < best_kappa {
                    (best_kappa, best_xc, best_x, best_sweeps) = (kappa, xc, x.clone(), sweeps);
                }
                let next = log_abs_det(&x);
                let change = (next - log_det).abs();
                log_det = next;
                if next.is_finite() && change < TOLERANCE {
                    break;
                }
            }
        }
        let Some(k) = gain(f, &svd, &sv, r, &blocks, &best_x) else {
            continue;
        };
        results.push((
            best_kappa,
            Assignment {
                k,
                x: best_xc,
                sweeps: best_sweeps.max(usize::from(r < n)),
            },
        ));
    }
    results.sort_by(|a, b| a.0.total_cmp(&b.0));
    Some(results.into_iter().map(|(_, a)| a).collect())
}

/// `K = V_r S_r^-1 U_0^T (F - X Lambda X^-1)` for the eigenvectors `x` in real storage.
fn gain(
    f: MatRef<'_, f64>,
    svd: &faer::linalg::solvers::Svd<f64>,
    sv: &[f64],
    r: usize,
    blocks: &[Block],
    x: &Mat<f64>,
) -> Option<Mat<f64>> {
    let n = f.nrows();
    let p = svd.V().nrows();
    let mut xl = x.clone();
    for b in blocks {
        match b {
            Block::Real { pole, col, .. } => {
                for i in 0..n {
                    xl[(i, *col)] *= pole;
                }
            }
            Block::Pair { pole, col, .. } => {
                let (a, bb) = (pole.re, pole.im);
                for i in 0..n {
                    let (pr, qi) = (x[(i, *col)], x[(i, *col + 1)]);
                    xl[(i, *col)] = a * pr - bb * qi;
                    xl[(i, *col + 1)] = bb * pr + a * qi;
                }
            }
        }
    }
    let m_t = x.transpose().partial_piv_lu().solve(xl.transpose());
    let diff = f.to_owned() - m_t.transpose();
    let rhs = svd.U().subcols(0, r).transpose() * &diff;
    let v = svd.V();
    let k = Mat::from_fn(p, n, |i, j| {
        (0..r).map(|l| v[(i, l)] / sv[l] * rhs[(l, j)]).sum::<f64>()
    });
    crate::dense::all_finite(k.as_ref()).then_some(k)
}

/// The 2-norm condition of the unit-column eigenvector matrix `x` (column `j` for
/// `poles[j]`) with the columns of each repeated pole orthonormalized first: a measure that
/// does not depend on the basis chosen inside a repeated pole's eigenspace (a change of
/// basis there is a unitary block, which leaves the singular values alone).
pub fn eigenspace_condition(x: MatRef<'_, Complex64>, poles: &[Complex64]) -> f64 {
    let n = x.nrows();
    let mut q = x.to_owned();
    let mut done = vec![false; poles.len()];
    for j in 0..poles.len() {
        if done[j] {
            continue;
        }
        let group: Vec<usize> = (j..poles.len()).filter(|&k| poles[k] == poles[j]).collect();
        for &k in &group {
            done[k] = true;
        }
        if group.len() < 2 {
            continue;
        }
        // modified Gram-Schmidt, twice
        for (gi, &k) in group.iter().enumerate() {
            for _ in 0..2 {
                for &prev in &group[..gi] {
                    let dot: Complex64 = (0..n).map(|i| q[(i, prev)].conj() * q[(i, k)]).sum();
                    for i in 0..n {
                        let v = q[(i, prev)];
                        q[(i, k)] -= dot * v;
                    }
                }
            }
            let norm = (0..n).map(|i| q[(i, k)].norm_sqr()).sum::<f64>().sqrt();
            if !(norm > 0.0) {
                return f64::INFINITY;
            }
            for i in 0..n {
                q[(i, k)] /= norm;
            }
        }
    }
    condition(q.as_ref())
}

/// Orthonormal bases `S_j = ker U_1^T (F - lambda_j I)` (`n x r`), or `None` when one has
/// the wrong dimension (the pair is not controllable at that pole).
fn admissible_bases(
    f: MatRef<'_, f64>,
    u1: MatRef<'_, f64>,
    poles: &[Complex64],
    r: usize,
) -> Option<Vec<Block>> {
    let n = f.nrows();
    let mut blocks = Vec::new();
    let mut col = 0;
    while col < poles.len() {
        let q = poles[col];
        if q.im == 0.0 {
            let s = if r == n {
                Mat::identity(n, n)
            } else {
                let mut shifted = f.to_owned();
                for i in 0..n {
                    shifted[(i, i)] -= q.re;
                }
                let nmat = u1.transpose() * &shifted;
                null_space_real(nmat.as_ref(), r)?
            };
            blocks.push(Block::Real { pole: q.re, col, s });
            col += 1;
        } else {
            let s = if r == n {
                Mat::from_fn(n, n, |i, j| {
                    Complex64::new(if i == j { 1.0 } else { 0.0 }, 0.0)
                })
            } else {
                let nmat = Mat::from_fn(n - r, n, |i, j| {
                    let mut acc = Complex64::new(0.0, 0.0);
                    for l in 0..n {
                        let fl = if l == j {
                            Complex64::new(f[(l, j)], 0.0) - q
                        } else {
                            Complex64::new(f[(l, j)], 0.0)
                        };
                        acc += u1[(l, i)] * fl;
                    }
                    acc
                });
                null_space_complex(nmat.as_ref(), r)?
            };
            blocks.push(Block::Pair { pole: q, col, s });
            col += 2;
        }
    }
    Some(blocks)
}

fn null_space_real(m: MatRef<'_, f64>, dim: usize) -> Option<Mat<f64>> {
    let n = m.ncols();
    let svd = m.svd().ok()?;
    let sv: Vec<f64> = (0..m.nrows().min(n)).map(|k| svd.S()[k]).collect();
    let tol = (n as f64) * f64::EPSILON * sv.first().copied().unwrap_or(0.0);
    let rank = sv.iter().filter(|&&s| s > tol).count();
    if n - rank != dim {
        return None;
    }
    Some(svd.V().subcols(rank, dim).to_owned())
}

fn null_space_complex(m: MatRef<'_, Complex64>, dim: usize) -> Option<Mat<Complex64>> {
    let n = m.ncols();
    let svd = m.svd().ok()?;
    let sv: Vec<f64> = (0..m.nrows().min(n)).map(|k| svd.S()[k].re).collect();
    let tol = (n as f64) * f64::EPSILON * sv.first().copied().unwrap_or(0.0);
    let rank = sv.iter().filter(|&&s| s > tol).count();
    if n - rank != dim {
        return None;
    }
    Some(svd.V().subcols(rank, dim).to_owned())
}

/// Coefficients of the `k`-th start vector in a basis of `r` vectors: the columns of the
/// reflector that maps `e_1` to `(1, ..., 1) / sqrt(r)`. Distinct poles start from the sum of
/// their basis (no component is zero by accident); the `k`-th copy of a repeated pole takes
/// column `k`, orthogonal to the other copies.
fn start_coefficients(r: usize, k: usize) -> Vec<f64> {
    let inv = 1.0 / (r as f64).sqrt();
    if r == 1 {
        return vec![1.0];
    }
    // H = I - 2 w w^T / (w^T w), w = e_1 - ones / sqrt(r)
    let w: Vec<f64> = (0..r)
        .map(|i| if i == 0 { 1.0 - inv } else { -inv })
        .collect();
    let ww: f64 = w.iter().map(|v| v * v).sum();
    (0..r)
        .map(|i| f64::from(u8::from(i == k)) - 2.0 * w[i] * w[k] / ww)
        .collect()
}

/// Start `attempt`: 0 takes [`start_coefficients`], the others seeded normal coefficients,
/// orthogonalized against the earlier copies of a repeated pole.
fn start(blocks: &[Block], n: usize, r: usize, attempt: usize) -> Mat<f64> {
    let mut x = Mat::<f64>::zeros(n, n);
    let mut rng = super::Random::seeded(0x7175_7961_6e67 ^ attempt as u64);
    if r == n {
        // the eigenvectors are free: X = I (for a pair, z = (e_c + i e_{c+1}) / sqrt 2)
        return Mat::identity(n, n);
    }
    let mut seen: Vec<(Complex64, Vec<Complex64>)> = Vec::new();
    for b in blocks {
        let (pole, complex) = match b {
            Block::Real { pole, .. } => (Complex64::new(*pole, 0.0), false),
            Block::Pair { pole, .. } => (*pole, true),
        };
        let mut coef: Vec<Complex64> = if attempt == 0 {
            let copy = seen.iter().filter(|(q, _)| *q == pole).count();
            start_coefficients(r, copy)
                .into_iter()
                .map(|c| Complex64::new(c, 0.0))
                .collect()
        } else {
            (0..r)
                .map(|_| {
                    let im = if complex { rng.normal() } else { 0.0 };
                    Complex64::new(rng.normal(), im)
                })
                .collect()
        };
        if attempt > 0 {
            // Gram-Schmidt against the earlier copies (twice, for orthogonality to rounding)
            for _ in 0..2 {
                for (_, prev) in seen.iter().filter(|(q, _)| *q == pole) {
                    let dot: Complex64 = prev.iter().zip(&coef).map(|(p, c)| p.conj() * c).sum();
                    for (c, p) in coef.iter_mut().zip(prev) {
                        *c -= dot * p;
                    }
                }
            }
            let norm = coef.iter().map(|c| c.norm_sqr()).sum::<f64>().sqrt();
            for c in &mut coef {
                *c /= norm;
            }
        }
        seen.push((pole, coef.clone()));
        match b {
            Block::Real { col, s, .. } => {
                let v: Vec<f64> = (0..n)
                    .map(|i| (0..r).map(|l| s[(i, l)] * coef[l].re).sum())
                    .collect();
                set_real(&mut x, *col, &v);
            }
            Block::Pair { col, s, .. } => {
                let z: Vec<Complex64> = (0..n)
                    .map(|i| (0..r).map(|l| s[(i, l)] * coef[l]).sum())
                    .collect();
                set_pair(&mut x, *col, &z);
            }
        }
    }
    x
}

fn set_real(x: &mut Mat<f64>, col: usize, v: &[f64]) {
    let norm = v.iter().map(|t| t * t).sum::<f64>().sqrt();
    for (i, t) in v.iter().enumerate() {
        x[(i, col)] = t / norm;
    }
}

fn set_pair(x: &mut Mat<f64>, col: usize, z: &[Complex64]) {
    let norm = z.iter().map(|t| t.norm_sqr()).sum::<f64>().sqrt();
    for (i, t) in z.iter().enumerate() {
        x[(i, col)] = t.re / norm;
        x[(i, col + 1)] = t.im / norm;
    }
}

/// `log |det X|` from the diagonal of `R` in `X = Q R`.
fn log_abs_det(x: &Mat<f64>) -> f64 {
    let qr = x.qr();
    let r = qr.R();
    (0..x.nrows()).map(|i| r[(i, i)].abs().ln()).sum()
}

/// The eigenvector matrix during a sweep, with its inverse when that is accurate: rows
/// `i, j` of `X^-1` span the complement of the other columns, and a rank-two
/// Sherman-Morrison-Woodbury update keeps the inverse in `O(n^2)` per change, so a sweep costs
/// `O(n^4)` rather than the `O(n^5)` of a QR per update.
struct Iterate {
    x: Mat<f64>,
    inv: Option<Mat<f64>>,
}

impl Iterate {
    fn new(x: Mat<f64>) -> Self {
        let n = x.nrows();
        // An inaccurate inverse (X ill-conditioned) still points the updates the right way
        // to first order, and the result is checked at the end, so it is kept while finite.
        let inv = x.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
        let inv = crate::dense::all_finite(inv.as_ref()).then_some(inv);
        Self { x, inv }
    }

    /// An orthonormal basis of the complement of the columns not in `skip`.
    fn complement(&self, skip: &[usize]) -> Vec<Vec<f64>> {
        if let Some(y) = &self.inv {
            let n = self.x.nrows();
            let mut basis: Vec<Vec<f64>> = Vec::new();
            for &k in skip {
                let mut v: Vec<f64> = (0..n).map(|j| y[(k, j)]).collect();
                let first = norm(&v);
                for _ in 0..2 {
                    for b in &basis {
                        let d: f64 = b.iter().zip(&v).map(|(p, q)| p * q).sum();
                        for (q, p) in v.iter_mut().zip(b) {
                            *q -= d * p;
                        }
                    }
                }
                let len = norm(&v);
                if !(len > 1e-8 * first) {
                    return complement_qr(&self.x, skip);
                }
                basis.push(v.iter().map(|q| q / len).collect());
            }
            return basis;
        }
        complement_qr(&self.x, skip)
    }

    /// Sets the columns `cols` to `new` and updates the inverse.
    fn replace(&mut self, cols: &[usize], new: &[Vec<f64>]) {
        let n = self.x.nrows();
        if let Some(y) = &mut self.inv {
            // X' = X + D E^T, D = new - old, E = [e_c]: Y' = Y - Y D (I + E^T Y D)^-1 E^T Y
            let k = cols.len();
            let d = Mat::from_fn(n, k, |i, c| new[c][i] - self.x[(i, cols[c])]);
            let yd = &*y * &d;
            let cap = Mat::from_fn(k, k, |a, b| f64::from(u8::from(a == b)) + yd[(cols[a], b)]);
            let det = if k == 1 {
                cap[(0, 0)]
            } else {
                cap[(0, 0)] * cap[(1, 1)] - cap[(0, 1)] * cap[(1, 0)]
            };
            if det.abs() > 1e-6 {
                let cap_inv = if k == 1 {
                    Mat::from_fn(1, 1, |_, _| 1.0 / det)
                } else {
                    faer::mat![
                        [cap[(1, 1)] / det, -cap[(0, 1)] / det],
                        [-cap[(1, 0)] / det, cap[(0, 0)] / det]
                    ]
                };
                let rows = Mat::from_fn(k, n, |a, j| y[(cols[a], j)]);
                let left = &yd * &cap_inv;
                faer::linalg::matmul::matmul(
                    y.as_mut(),
                    faer::Accum::Add,
                    left.as_ref(),
                    rows.as_ref(),
                    -1.0,
                    faer::Par::Seq,
                );
            } else {
                self.inv = None;
            }
        }
        for (c, v) in cols.iter().zip(new) {
            for i in 0..n {
                self.x[(i, *c)] = v[i];
            }
        }
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|t| t * t).sum::<f64>().sqrt()
}

fn unit(v: &[f64]) -> Vec<f64> {
    let len = norm(v);
    v.iter().map(|t| t / len).collect()
}

/// The last `k` columns of `Q` in `X_other = Q R`, where `X_other` is `X` without the columns
/// in `skip`: an orthonormal basis of the complement of the other eigenvectors (the slow,
/// always-valid path of [`Iterate::complement`]).
fn complement_qr(x: &Mat<f64>, skip: &[usize]) -> Vec<Vec<f64>> {
    let n = x.nrows();
    let keep: Vec<usize> = (0..n).filter(|j| !skip.contains(j)).collect();
    let k = skip.len();
    if keep.is_empty() {
        return (0..k)
            .map(|c| (0..n).map(|i| f64::from(u8::from(i == c))).collect())
            .collect();
    }
    let other = Mat::from_fn(n, keep.len(), |i, j| x[(i, keep[j])]);
    let q = other.qr().compute_Q();
    (n - k..n)
        .map(|c| (0..n).map(|i| q[(i, c)]).collect())
        .collect()
}

fn sweep(blocks: &[Block], it: &mut Iterate) {
    let reals: Vec<usize> = (0..blocks.len())
        .filter(|&b| matches!(blocks[b], Block::Real { .. }))
        .collect();
    for (a, &bi) in reals.iter().enumerate() {
        for &bj in &reals[a + 1..] {
            update_real_pair(&blocks[bi], &blocks[bj], it);
        }
    }
    if reals.len() == 1 {
        update_lone_real(&blocks[reals[0]], it);
    }
    for b in blocks {
        if matches!(b, Block::Pair { .. }) {
            update_complex(b, it);
        }
    }
}

fn project_t(s: &Mat<f64>, v: &[f64]) -> Vec<f64> {
    (0..s.ncols())
        .map(|l| (0..s.nrows()).map(|i| s[(i, l)] * v[i]).sum())
        .collect()
}

fn combine(s: &Mat<f64>, coef: impl Fn(usize) -> f64) -> Vec<f64> {
    (0..s.nrows())
        .map(|i| (0..s.ncols()).map(|l| s[(i, l)] * coef(l)).sum())
        .collect()
}

fn update_real_pair(bi: &Block, bj: &Block, it: &mut Iterate) {
    let (Block::Real { col: ci, s: si, .. }, Block::Real { col: cj, s: sj, .. }) = (bi, bj) else {
        return;
    };
    let basis = it.complement(&[*ci, *cj]);
    let (u, v) = (&basis[0], &basis[1]);
    // M = S_i^T (u v^T - v u^T) S_j = a d^T - b c^T = P Q^T, P = [a b], Q = [d -c]
    let (a, b) = (project_t(si, u), project_t(si, v));
    let (c, d) = (project_t(sj, u), project_t(sj, v));
    let minus_c: Vec<f64> = c.iter().map(|t| -t).collect();
    let Some((mu, nu)) = leading_singular_pair(&a, &b, &d, &minus_c) else {
        return;
    };
    let xi = unit(&combine(si, |l| mu[l]));
    let xj = unit(&combine(sj, |l| nu[l]));
    it.replace(&[*ci, *cj], &[xi, xj]);
}

/// `(q1, q2, R)` of a two-column QR factorization.
type TwoColumnQr = (Vec<f64>, Vec<f64>, [[f64; 2]; 2]);

/// Orthonormal basis of `span{p, q}` as `(q1, q2, R)` with `[p q] = [q1 q2] R`, `R` upper
/// triangular; `q2` is zero (and `R[1][1] = 0`) when `q` is parallel to `p`.
fn gram_schmidt2(p: &[f64], q: &[f64]) -> Option<TwoColumnQr> {
    let r11 = norm(p);
    if !(r11 > 0.0) {
        return None;
    }
    let q1: Vec<f64> = p.iter().map(|t| t / r11).collect();
    let mut w = q.to_vec();
    let mut r12 = 0.0;
    for _ in 0..2 {
        let dot: f64 = q1.iter().zip(&w).map(|(x, y)| x * y).sum();
        r12 += dot;
        for (t, x) in w.iter_mut().zip(&q1) {
            *t -= dot * x;
        }
    }
    let r22 = norm(&w);
    let q2 = if r22 > 1e-14 * norm(q) {
        w.iter().map(|t| t / r22).collect()
    } else {
        vec![0.0; w.len()]
    };
    let r22 = if r22 > 1e-14 * norm(q) { r22 } else { 0.0 };
    Some((q1, q2, [[r11, r12], [0.0, r22]]))
}

/// Leading singular vectors `(mu, nu)` of the rank-two `M = [a b] [d e]^T` in closed form:
/// `[a b] = Q_1 R_1`, `[d e] = Q_2 R_2`, `M = Q_1 (R_1 R_2^T) Q_2^T`, and the 2x2 core is
/// diagonalized by one Jacobi rotation of its Gram matrix.
fn leading_singular_pair(
    a: &[f64],
    b: &[f64],
    d: &[f64],
    e: &[f64],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let (p1, p2, r1) = gram_schmidt2(a, b)?;
    let (q1, q2, r2) = gram_schmidt2(d, e)?;
    // core = R1 R2^T
    let core = [
        [
            r1[0][0] * r2[0][0] + r1[0][1] * r2[0][1],
            r1[0][1] * r2[1][1],
        ],
        [r1[1][1] * r2[0][1], r1[1][1] * r2[1][1]],
    ];
    // Gram matrix core^T core and its leading eigenvector (cos t, sin t)
    let g11 = core[0][0].powi(2) + core[1][0].powi(2);
    let g22 = core[0][1].powi(2) + core[1][1].powi(2);
    let g12 = core[0][0] * core[0][1] + core[1][0] * core[1][1];
    let t = 0.5 * (2.0 * g12).atan2(g11 - g22);
    let v = [t.cos(), t.sin()];
    let uv = [
        core[0][0] * v[0] + core[0][1] * v[1],
        core[1][0] * v[0] + core[1][1] * v[1],
    ];
    let sigma = (uv[0] * uv[0] + uv[1] * uv[1]).sqrt();
    if !(sigma > 0.0) {
        return None;
    }
    let mu = (0..a.len())
        .map(|l| (p1[l] * uv[0] + p2[l] * uv[1]) / sigma)
        .collect();
    let nu = (0..d.len()).map(|l| q1[l] * v[0] + q2[l] * v[1]).collect();
    Some((mu, nu))
}

fn update_lone_real(b: &Block, it: &mut Iterate) {
    let Block::Real { col, s, .. } = b else {
        return;
    };
    let y = &it.complement(&[*col])[0];
    let coef = project_t(s, y);
    let v = combine(s, |l| coef[l]);
    if v.iter().map(|t| t * t).sum::<f64>() > f64::EPSILON {
        it.replace(&[*col], &[unit(&v)]);
    }
}

fn update_complex(b: &Block, it: &mut Iterate) {
    let Block::Pair { col, s, .. } = b else {
        return;
    };
    let n = it.x.nrows();
    let basis = it.complement(&[*col, *col + 1]);
    let w: Vec<Complex64> = (0..n)
        .map(|i| Complex64::new(basis[0][i], basis[1][i]))
        .collect();
    let r = s.ncols();
    // g = S^H w, h = S^H conj(w); H = g g^H - h h^H
    let g: Vec<Complex64> = (0..r)
        .map(|l| (0..n).map(|i| s[(i, l)].conj() * w[i]).sum())
        .collect();
    let h: Vec<Complex64> = (0..r)
        .map(|l| (0..n).map(|i| s[(i, l)].conj() * w[i].conj()).sum())
        .collect();
    let Some(mu) = leading_eigenvector(&g, &h) else {
        return;
    };
    let z: Vec<Complex64> = (0..n)
        .map(|i| (0..r).map(|l| s[(i, l)] * mu[l]).sum())
        .collect();
    let len = z.iter().map(|t| t.norm_sqr()).sum::<f64>().sqrt();
    let re: Vec<f64> = z.iter().map(|t| t.re / len).collect();
    let im: Vec<f64> = z.iter().map(|t| t.im / len).collect();
    it.replace(&[*col, *col + 1], &[re, im]);
}

/// The unit eigenvector, for the eigenvalue of largest modulus, of the Hermitian rank-two
/// `H = g g^H - h h^H`, in closed form: `H` lives on `span{g, h} = span{q_1, q_2}`
/// (Gram-Schmidt), where it is the 2x2 Hermitian `[[alpha, beta], [conj beta, gamma]]`.
fn leading_eigenvector(g: &[Complex64], h: &[Complex64]) -> Option<Vec<Complex64>> {
    let cnorm = |v: &[Complex64]| v.iter().map(|t| t.norm_sqr()).sum::<f64>().sqrt();
    let dot = |x: &[Complex64], y: &[Complex64]| -> Complex64 {
        x.iter().zip(y).map(|(p, q)| p.conj() * q).sum()
    };
    let (first, second) = if cnorm(g) >= cnorm(h) { (g, h) } else { (h, g) };
    let n1 = cnorm(first);
    if !(n1 > 0.0) {
        return None;
    }
    let q1: Vec<Complex64> = first.iter().map(|t| t / n1).collect();
    let mut w = second.to_vec();
    for _ in 0..2 {
        let d = dot(&q1, &w);
        for (t, x) in w.iter_mut().zip(&q1) {
            *t -= d * x;
        }
    }
    let n2 = cnorm(&w);
    if !(n2 > 1e-14 * cnorm(second)) {
        return Some(q1);
    }
    let q2: Vec<Complex64> = w.iter().map(|t| t / n2).collect();
    // coordinates of g and h in (q1, q2)
    let (g1, g2, h1, h2) = (dot(&q1, g), dot(&q2, g), dot(&q1, h), dot(&q2, h));
    let alpha = g1.norm_sqr() - h1.norm_sqr();
    let gamma = g2.norm_sqr() - h2.norm_sqr();
    let beta = g1 * g2.conj() - h1 * h2.conj();
    let mean = 0.5 * (alpha + gamma);
    let radius = (0.25 * (alpha - gamma).powi(2) + beta.norm_sqr()).sqrt();
    let lambda = if (mean + radius).abs() >= (mean - radius).abs() {
        mean + radius
    } else {
        mean - radius
    };
    // (H - lambda) y = 0: y = (beta, lambda - alpha) or (lambda - gamma, conj beta)
    let y1 = [beta, Complex64::new(lambda - alpha, 0.0)];
    let y2 = [Complex64::new(lambda - gamma, 0.0), beta.conj()];
    let n_y1 = (y1[0].norm_sqr() + y1[1].norm_sqr()).sqrt();
    let n_y2 = (y2[0].norm_sqr() + y2[1].norm_sqr()).sqrt();
    let (y, ny) = if n_y1 >= n_y2 { (y1, n_y1) } else { (y2, n_y2) };
    if !(ny > 0.0) {
        // H is a multiple of the identity on the span: any unit vector of it
        return Some(q1);
    }
    Some(
        q1.iter()
            .zip(&q2)
            .map(|(a, b)| (a * y[0] + b * y[1]) / ny)
            .collect(),
    )
}

/// The complex eigenvector matrix with unit columns from the real storage.
fn complex_eigenvectors(blocks: &[Block], x: &Mat<f64>) -> Mat<Complex64> {
    let n = x.nrows();
    let mut out = Mat::<Complex64>::zeros(n, n);
    for b in blocks {
        match b {
            Block::Real { col, .. } => {
                let norm = (0..n).map(|i| x[(i, *col)].powi(2)).sum::<f64>().sqrt();
                for i in 0..n {
                    out[(i, *col)] = Complex64::new(x[(i, *col)] / norm, 0.0);
                }
            }
            Block::Pair { col, .. } => {
                let norm = (0..n)
                    .map(|i| x[(i, *col)].powi(2) + x[(i, *col + 1)].powi(2))
                    .sum::<f64>()
                    .sqrt();
                for i in 0..n {
                    let z = Complex64::new(x[(i, *col)], x[(i, *col + 1)]) / norm;
                    out[(i, *col)] = z;
                    out[(i, *col + 1)] = z.conj();
                }
            }
        }
    }
    out
}

/// 2-norm condition number of a complex matrix (`inf` when it is singular).
pub fn condition(x: MatRef<'_, Complex64>) -> f64 {
    match x.singular_values() {
        Ok(s) if !s.is_empty() => {
            let (hi, lo) = (s[0], s[s.len() - 1]);
            if lo > 0.0 {
                hi / lo
            } else {
                f64::INFINITY
            }
        }
        _ => f64::INFINITY,
    }
}

/// `x` with every column scaled to unit 2-norm (a zero column stays zero).
pub fn unit_columns(x: MatRef<'_, Complex64>) -> Mat<Complex64> {
    let n = x.nrows();
    let mut out = x.to_owned();
    for j in 0..x.ncols() {
        let norm = (0..n).map(|i| x[(i, j)].norm_sqr()).sum::<f64>().sqrt();
        if norm > 0.0 {
            for i in 0..n {
                out[(i, j)] = x[(i, j)] / norm;
            }
        }
    }
    out
}
