//! Observer pole placement.
//!
//! Three routes, from the most structured to the most general:
//!
//! 1. [`chain_gains`]: the per-axis stage observer. `A~ = N - l e_1^T` is a companion matrix
//!    whose characteristic polynomial is `s^n + l_1 s^(n-1) + ... + l_n`, so the gains *are*
//!    the coefficients of `prod (s - s_i)`; for a bandwidth design `l_k = C(m+2, k) w_o^k`.
//!    The expansion is cancellation-free for stable poles (see [`crate::poles`]).
//! 2. [`place_single_output`]: any observable `(A, c)` with one output. The pair is balanced,
//!    then reduced by orthogonal (Householder) similarities to observer-Hessenberg form
//!    (`U^T A^T U = H` upper Hessenberg, `U^T c^T = gamma e_1`). In that form the
//!    controllability matrix of `(H, e_1)` is triangular, and the gain is
//!    `k^T = e_n^T p(H) / (gamma prod h_{i+1,i})`, evaluated as a row recursion over the real
//!    factors of `p` with one normalization by a subdiagonal entry per step so that nothing
//!    over- or underflows. No observability matrix is formed or inverted. For an integrator
//!    chain the reduction is exact and so is the result (the order-15 chain with poles
//!    `-1..-15` is reproduced to the last bit).
//! 3. [`place`]: several outputs. Robust eigenstructure assignment ([`robust`],
//!    Kautsky-Nichols-Van Dooren / Tits-Yang): among all gains that place the poles, one whose
//!    closed-loop eigenvectors are as well conditioned as the iteration finds, so the poles
//!    stay put under model error; repeated poles (up to `rank C` copies) get independent
//!    eigenvectors, not Jordan blocks. When a pole is repeated more often, or the input
//!    structure forces a Jordan block anyway, Heymann's lemma: for an observable `(A, C)` and
//!    a generic `L_0`, `A - L_0 C` is cyclic and `(A - L_0 C, w^T C)` is observable for a
//!    generic `w`; then `L = L_0 + l w^T` with `l` from route 2. Draws are deterministic
//!    (seeded). Every result is checked with faer's eigensolver (or, for a Jordan block, the
//!    characteristic polynomial computed independently by [`char_poly`]).
//!
//! ```
//! use observer_design::{placement::chain_gains, poles::PoleSet};
//! // m = 1 (classical ESO), w_o = 10: gains 3 w, 3 w^2, w^3
//! let l = chain_gains(&PoleSet::bandwidth(3, 10.0).unwrap());
//! assert_eq!(l, vec![30.0, 300.0, 1000.0]);
//! ```

pub mod robust;

use crate::dense::{all_finite, balance};
use crate::householder::Reflector;
use crate::poles::PoleSet;
use faer::{Mat, MatRef};
use num_complex::Complex64;

pub use observer_core::placement::{chain_gains, PlacementError};

fn check_pair(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    pole_count: usize,
) -> Result<(), PlacementError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(PlacementError::Shape {
            detail: format!("A is {}x{}, it must be square", n, a.ncols()),
        });
    }
    if c.ncols() != n || c.nrows() == 0 {
        return Err(PlacementError::Shape {
            detail: format!(
                "C is {}x{}, it must have {} columns and >= 1 row",
                c.nrows(),
                c.ncols(),
                n
            ),
        });
    }
    if !all_finite(a) {
        return Err(PlacementError::NonFinite { which: "A" });
    }
    if !all_finite(c) {
        return Err(PlacementError::NonFinite { which: "C" });
    }
    if pole_count != n {
        return Err(PlacementError::PoleCount {
            expected: n,
            got: pole_count,
        });
    }
    Ok(())
}

/// Single-output observer gain `l` (length `n`) with `eig(A - l c) = poles`; see module docs.
pub fn place_single_output(
    a: MatRef<'_, f64>,
    c: &[f64],
    poles: &PoleSet,
) -> Result<Vec<f64>, PlacementError> {
    single_output(a, c, poles.as_slice())
}

/// [`place_single_output`] for poles ordered by [`crate::poles::conjugate_ordered`]: the
/// algorithm of [`observer_core::placement::single_output`] (shared with the derive).
fn single_output(
    a: MatRef<'_, f64>,
    c: &[f64],
    poles: &[Complex64],
) -> Result<Vec<f64>, PlacementError> {
    let c_mat = Mat::from_fn(1, c.len(), |_, j| c[j]);
    check_pair(a, c_mat.as_ref(), poles.len())?;
    let square = observer_core::dense::Square::from_fn(a.nrows(), |i, j| a[(i, j)]);
    observer_core::placement::single_output(&square, c, poles)
}

/// Multi-output observer gain `L` (`n x p`) with `eig(A - L C) = poles`: the gain of
/// [`place`].
pub fn place_observer(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    poles: &PoleSet,
) -> Result<Mat<f64>, PlacementError> {
    place(a, c, poles.as_slice()).map(|p| p.gain)
}

/// How [`place`] found its gain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// One output: the gain is unique, route 2 of the module docs.
    SingleOutput,
    /// `rank C = n`: every eigenvector is free, `X = I` (condition 1).
    FreeEigenvectors,
    /// Several outputs: robust eigenstructure assignment ([`robust`]).
    TitsYang,
    /// A pole repeated more than `rank C` times, which forces a Jordan block: Heymann's
    /// cyclic route 3 of the module docs.
    Cyclic,
}

impl Method {
    /// The name printed by the CLI.
    pub fn name(self) -> &'static str {
        match self {
            Method::SingleOutput => "single-output",
            Method::FreeEigenvectors => "free-eigenvectors",
            Method::TitsYang => "tits-yang",
            Method::Cyclic => "cyclic",
        }
    }
}

/// A placed observer gain and how good it is.
#[derive(Clone, Debug)]
pub struct Placement {
    /// `L` (`n x p`), `eig(A - L C) = poles`.
    pub gain: Mat<f64>,
    /// The eigenvalues of `A - L C`, computed by faer's eigensolver (independent of the
    /// placement), in the order of the requested poles they match.
    pub achieved_poles: Vec<Complex64>,
    /// `max_k |achieved_k - requested_k| / max_k |requested_k|`.
    pub pole_error: f64,
    /// 2-norm condition number of the closed-loop eigenvector matrix (unit columns); `inf`
    /// for a Jordan block. A model error `dA` moves the poles by at most this times `||dA||`
    /// (Bauer-Fike).
    pub eigenvector_condition: f64,
    /// The route taken.
    pub method: Method,
    /// Tits-Yang sweeps (0 for the other routes).
    pub sweeps: usize,
}

/// Largest relative pole error [`place`] accepts on a diagonalizable closed loop.
pub const POLE_TOLERANCE: f64 = 1e-8;

/// Observer gain for any observable `(A, C)` and any self-conjugate `poles` (either half
/// plane), with the achieved poles and the eigenvector condition.
///
/// One output: route 2 (exact). Several outputs: robust eigenstructure assignment
/// ([`robust`]) whenever every pole is repeated at most `rank C` times, so the closed loop is
/// diagonalizable with well-conditioned eigenvectors; otherwise the cyclic route 3. The
/// result is checked with an independent eigensolver: a diagonalizable result must reproduce
/// the poles to [`POLE_TOLERANCE`] (relative to the largest pole), a cyclic one its
/// characteristic polynomial to 1e-10; if not, [`PlacementError::Inaccurate`].
///
/// ```
/// use faer::mat;
/// use num_complex::Complex64;
/// use observer_design::placement::{place, Method};
/// // two outputs of a double integrator pair: every eigenvector is free
/// let a = mat![[0.0, 1.0], [0.0, 0.0]];
/// let c = mat![[1.0, 0.0], [0.0, 1.0]];
/// let poles = [Complex64::new(-2.0, 1.0), Complex64::new(-2.0, -1.0)];
/// let p = place(a.as_ref(), c.as_ref(), &poles).unwrap();
/// assert_eq!(p.method, Method::FreeEigenvectors);
/// assert!(p.pole_error < 1e-14 && (p.eigenvector_condition - 1.0).abs() < 1e-12);
/// ```
pub fn place(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    poles: &[Complex64],
) -> Result<Placement, PlacementError> {
    check_pair(a, c, poles.len())?;
    let ordered = crate::poles::conjugate_ordered(poles).map_err(|e| PlacementError::Poles {
        detail: e.to_string(),
    })?;
    let (n, p) = (a.nrows(), c.nrows());
    let seen = crate::model::observable_dim(a, c);
    if seen < n {
        return Err(PlacementError::Unobservable {
            n,
            unobservable: n - seen,
        });
    }
    if p == 1 {
        let row: Vec<f64> = (0..n).map(|j| c[(0, j)]).collect();
        let l = single_output(a, &row, &ordered)?;
        let gain = Mat::from_fn(n, 1, |i, _| l[i]);
        return finish(a, c, &ordered, gain, None, Method::SingleOutput, 0);
    }
    // The robust iteration in the user's coordinates (it maximizes the volume of the
    // eigenvectors there, the measure that counts), and again on the balanced pair
    // `(D^-1 A D, C D)`, whose null-space bases are accurate on the poles' own scale where
    // A's entries spread over decades; each result is checked, and the accurate one with
    // the better-conditioned eigenvectors in the user's coordinates is kept.
    let mut robust_error: Option<f64> = None;
    let mut best: Option<Placement> = None;
    let bal = balance(a);
    let d = bal.scale;
    let scaled = d.iter().any(|&x| x != 1.0);
    let c_bal = Mat::from_fn(p, n, |i, j| c[(i, j)] * d[j]);
    let attempts: &[bool] = if scaled { &[false, true] } else { &[false] };
    for &balanced in attempts {
        let starts = if balanced {
            robust::assign_all(
                bal.matrix.transpose(),
                c_bal.transpose(),
                &ordered,
                Some(&d),
            )
        } else {
            robust::assign_all(a.transpose(), c.transpose(), &ordered, None)
        };
        // the best-conditioned start that passes the accuracy check
        for asg in starts {
            // L = D L_b, and the dual's eigenvectors X = D^-1 X_b
            let gain = Mat::from_fn(n, p, |i, j| {
                asg.k[(j, i)] * if balanced { d[i] } else { 1.0 }
            });
            let x = if balanced {
                robust::unit_columns(Mat::from_fn(n, n, |i, j| asg.x[(i, j)] / d[i]).as_ref())
            } else {
                asg.x.clone()
            };
            let method = if asg.sweeps == 0 {
                Method::FreeEigenvectors
            } else {
                Method::TitsYang
            };
            let kappa = robust::eigenspace_condition(x.as_ref(), &ordered);
            match finish(a, c, &ordered, gain, Some(kappa), method, asg.sweeps) {
                Ok(done) => {
                    if best
                        .as_ref()
                        .is_none_or(|b| done.eigenvector_condition < b.eigenvector_condition)
                    {
                        best = Some(done);
                    }
                    break;
                }
                Err(PlacementError::Inaccurate { error }) => {
                    robust_error = Some(robust_error.map_or(error, |e| e.min(error)));
                }
                Err(e) => return Err(e),
            }
        }
    }
    if let Some(done) = best {
        return Ok(done);
    }
    let cyclic_result =
        cyclic(a, c, &ordered).and_then(|g| finish(a, c, &ordered, g, None, Method::Cyclic, 0));
    match (cyclic_result, robust_error) {
        // both failed: report the smaller error
        (Err(PlacementError::Inaccurate { error }), Some(first)) => {
            Err(PlacementError::Inaccurate {
                error: error.min(first),
            })
        }
        (other, _) => other,
    }
}

/// Checks a gain with faer's eigensolver and packs the result.
fn finish(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    poles: &[Complex64],
    gain: Mat<f64>,
    kappa: Option<f64>,
    method: Method,
    sweeps: usize,
) -> Result<Placement, PlacementError> {
    let closed = a.to_owned() - &gain * c;
    // on the balanced closed loop (an exact similarity): an eigensolver's error follows the
    // norm of the matrix it is given, and a badly scaled pair gives a closed loop whose
    // entries spread over decades
    let eig = balance(closed.as_ref())
        .matrix
        .eigenvalues()
        .map_err(|_| PlacementError::Inaccurate { error: f64::NAN })?;
    let achieved = match_poles(poles, &eig);
    let scale = poles.iter().map(|q| q.norm()).fold(0.0, f64::max);
    let pole_error = poles
        .iter()
        .zip(&achieved)
        .map(|(q, z)| (q - z).norm())
        .fold(0.0, f64::max)
        / scale.max(f64::MIN_POSITIVE);
    let defective =
        method == Method::Cyclic || has_repeats(poles) && method == Method::SingleOutput;
    if defective {
        let target = crate::poles::char_poly_of(poles);
        let error = poly_rel_error(&char_poly(closed.as_ref()), &target);
        if !(error < 1e-10) {
            return Err(PlacementError::Inaccurate { error });
        }
    } else if !(pole_error <= POLE_TOLERANCE) {
        // one output: the gain is unique, and when the closed loop's eigenvalues are
        // ill-conditioned (the chain with poles -1..-10 and beyond, Wilkinson's polynomial)
        // the eigensolver cannot confirm it; its characteristic polynomial, computed
        // independently, can
        let target = crate::poles::char_poly_of(poles);
        let error = poly_rel_error(&char_poly(closed.as_ref()), &target);
        if !(method == Method::SingleOutput && error < 1e-10) {
            return Err(PlacementError::Inaccurate { error: pole_error });
        }
    }
    let eigenvector_condition = match kappa {
        Some(k) => k,
        None if defective => f64::INFINITY,
        None => eigenvector_condition(closed.transpose()),
    };
    Ok(Placement {
        gain,
        achieved_poles: achieved,
        pole_error,
        eigenvector_condition,
        method,
        sweeps,
    })
}

fn has_repeats(poles: &[Complex64]) -> bool {
    poles
        .iter()
        .enumerate()
        .any(|(i, q)| poles[i + 1..].contains(q))
}

/// For each requested pole in turn, the nearest computed eigenvalue not yet taken.
pub fn match_poles(requested: &[Complex64], computed: &[Complex64]) -> Vec<Complex64> {
    let mut used = vec![false; computed.len()];
    requested
        .iter()
        .map(|q| {
            let best = (0..computed.len()).filter(|&k| !used[k]).min_by(|&x, &y| {
                (computed[x] - q)
                    .norm()
                    .total_cmp(&(computed[y] - q).norm())
            });
            match best {
                Some(k) => {
                    used[k] = true;
                    computed[k]
                }
                None => Complex64::new(f64::NAN, f64::NAN),
            }
        })
        .collect()
}

/// Condition number of the eigenvector matrix of `m` from faer's eigendecomposition, columns
/// normalized to unit length.
pub fn eigenvector_condition(m: MatRef<'_, f64>) -> f64 {
    let Ok(evd) = m.eigen() else {
        return f64::INFINITY;
    };
    let u = evd.U();
    let n = u.nrows();
    let mut x = Mat::<Complex64>::zeros(n, u.ncols());
    for j in 0..u.ncols() {
        let norm = (0..n).map(|i| u[(i, j)].norm_sqr()).sum::<f64>().sqrt();
        for i in 0..n {
            x[(i, j)] = u[(i, j)] / norm;
        }
    }
    robust::condition(x.as_ref())
}

/// Route 3 of the module docs (Heymann's lemma with seeded random draws).
fn cyclic(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    poles: &[Complex64],
) -> Result<Mat<f64>, PlacementError> {
    let (n, p) = (a.nrows(), c.nrows());
    let target = crate::poles::char_poly_of(poles);
    let scale = a.norm_l2().max(f64::MIN_POSITIVE) / c.norm_l2().max(f64::MIN_POSITIVE);
    let mut best: Option<(f64, Mat<f64>)> = None;
    let mut rng = Random::seeded(0x5eed_0b5e);
    for _ in 0..12 {
        let w: Vec<f64> = (0..p).map(|_| rng.normal()).collect();
        let l0 = Mat::from_fn(n, p, |_, _| 0.5 * scale * rng.normal());
        let a0 = a.to_owned() - &l0 * c;
        let c0: Vec<f64> = (0..n)
            .map(|j| (0..p).map(|i| w[i] * c[(i, j)]).sum())
            .collect();
        let Ok(l) = single_output(a0.as_ref(), &c0, poles) else {
            continue;
        };
        let big_l = Mat::from_fn(n, p, |i, j| l0[(i, j)] + l[i] * w[j]);
        let closed = a.to_owned() - &big_l * c;
        let err = poly_rel_error(&char_poly(closed.as_ref()), &target);
        if err < 1e-10 {
            return Ok(big_l);
        }
        if best.as_ref().is_none_or(|(e, _)| err < *e) {
            best = Some((err, big_l));
        }
    }
    match best {
        Some((error, _)) => Err(PlacementError::Inaccurate { error }),
        None => Err(PlacementError::Unobservable { n, unobservable: 0 }),
    }
}

/// Largest relative coefficient error `max_k |a_k - b_k| / max(|b_k|, tiny)`.
pub fn poly_rel_error(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / y.abs().max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max)
}

/// Characteristic polynomial `det(sI - A)` (`[1, c_1, ..., c_n]`), computed independently of
/// the placement: balancing, orthogonal Hessenberg reduction, then the Hessenberg recursion
/// `p_j = (s - h_jj) p_{j-1} - sum_{i<j} h_ij (prod_{k=i+1}^{j} h_{k,k-1}) p_{i-1}`.
pub fn char_poly(a: MatRef<'_, f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut h = balance(a).matrix;
    for k in 0..n.saturating_sub(2) {
        let x: Vec<f64> = (k + 1..n).map(|i| h[(i, k)]).collect();
        let r = Reflector::new(&x);
        r.apply_left(&mut h, k + 1, n);
        r.apply_right(&mut h, k + 1, n);
        for i in k + 2..n {
            h[(i, k)] = 0.0;
        }
    }
    // polys[j] = char poly of leading j x j block, highest power first, length j+1
    let mut polys: Vec<Vec<f64>> = vec![vec![1.0]];
    for j in 0..n {
        let prev = &polys[j];
        let mut pj = vec![0.0; j + 2];
        for (k, v) in prev.iter().enumerate() {
            pj[k] += v;
            pj[k + 1] -= h[(j, j)] * v;
        }
        let mut prod = 1.0;
        for i in (0..j).rev() {
            prod *= h[(i + 1, i)];
            let coef = h[(i, j)] * prod;
            if coef != 0.0 {
                let pim1 = &polys[i];
                let off = (j + 2) - pim1.len();
                for (k, v) in pim1.iter().enumerate() {
                    pj[off + k] -= coef * v;
                }
            }
        }
        polys.push(pj);
    }
    polys.pop().unwrap_or_else(|| vec![1.0])
}

/// The seeded generator of the reproducible random draws of [`place_observer`] and the
/// robust placement (rand's Xoshiro256++, a named algorithm, so the draws do not change with
/// the version of rand).
#[derive(Clone, Debug)]
pub struct Random(rand::rngs::Xoshiro256PlusPlus);

impl Random {
    /// The generator of `seed`.
    pub fn seeded(seed: u64) -> Self {
        Self(rand::SeedableRng::seed_from_u64(seed))
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        rand::RngExt::random(&mut self.0)
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        rand::RngExt::sample(&mut self.0, rand_distr::StandardNormal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_fifteen_chain_general_route() {
        let n = 15;
        let a = Mat::from_fn(n, n, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
        let mut c = vec![0.0; n];
        c[0] = 1.0;
        let poles =
            PoleSet::new((1..=n).map(|k| Complex64::new(-(k as f64), 0.0)).collect()).unwrap();
        let l = place_single_output(a.as_ref(), &c, &poles).unwrap();
        let exact = chain_gains(&poles);
        assert!(
            poly_rel_error(&l, &exact) <= 1e-12,
            "{:?}",
            poly_rel_error(&l, &exact)
        );
    }

    #[test]
    fn char_poly_of_companion() {
        let l = vec![6.0, 11.0, 6.0];
        let a = crate::model::axis_error_matrix(&l);
        let p = char_poly(a.as_ref());
        assert!(poly_rel_error(&p, &[1.0, 6.0, 11.0, 6.0]) < 1e-14, "{p:?}");
    }
}
