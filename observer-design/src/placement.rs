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
//! 3. [`place_observer`]: several outputs. Heymann's lemma: for an observable `(A, C)` and a
//!    generic `L_0`, `A - L_0 C` is cyclic and `(A - L_0 C, w^T C)` is observable for a generic
//!    `w`; then `L = L_0 + l w^T` with `l` from route 2. Draws are deterministic (seeded), and
//!    the result is checked: the characteristic polynomial of `A - L C`, computed
//!    independently by [`char_poly`], must match the requested one.
//!
//! ```
//! use observer_design::{placement::chain_gains, poles::PoleSet};
//! // m = 1 (classical ESO), w_o = 10: gains 3 w, 3 w^2, w^3
//! let l = chain_gains(&PoleSet::bandwidth(3, 10.0).unwrap());
//! assert_eq!(l, vec![30.0, 300.0, 1000.0]);
//! ```

use crate::dense::{all_finite, balance};
use crate::householder::Reflector;
use crate::poles::PoleSet;
use faer::{Mat, MatRef};

/// Errors of the pole-placement algorithms.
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
    /// The computed gain does not reproduce the requested polynomial.
    #[error("pole placement is numerically unreliable for this pair: relative coefficient error {error:e} of the closed-loop polynomial")]
    Inaccurate {
        /// largest relative coefficient error
        error: f64,
    },
}

/// Gains of one axis of the stage observer: the coefficients `c_1..c_n` of the
/// characteristic polynomial of `poles` (exact structure, see module docs).
pub fn chain_gains(poles: &PoleSet) -> Vec<f64> {
    poles.char_poly()[1..].to_vec()
}

fn check_pair(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    poles: &PoleSet,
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
    if poles.len() != n {
        return Err(PlacementError::PoleCount {
            expected: n,
            got: poles.len(),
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
    let n = a.nrows();
    let c_mat = Mat::from_fn(1, c.len(), |_, j| c[j]);
    check_pair(a, c_mat.as_ref(), poles)?;
    let bal = balance(a);
    let d = &bal.scale;
    // Dual pair (F, g) = (A_b^T, (c D)^T).
    let mut f = bal.matrix.transpose().to_owned();
    let mut g: Vec<f64> = (0..n).map(|i| c[i] * d[i]).collect();
    let mut u = Mat::<f64>::identity(n, n);
    let h0 = Reflector::new(&g);
    h0.apply_vec(&mut g);
    h0.apply_left(&mut f, 0);
    h0.apply_right(&mut f, 0);
    h0.apply_right(&mut u, 0);
    let gamma = g[0];
    for k in 0..n.saturating_sub(2) {
        let x: Vec<f64> = (k + 1..n).map(|i| f[(i, k)]).collect();
        let h = Reflector::new(&x);
        h.apply_left(&mut f, k + 1);
        h.apply_right(&mut f, k + 1);
        h.apply_right(&mut u, k + 1);
        for i in k + 2..n {
            f[(i, k)] = 0.0;
        }
    }
    let scale = f.norm_l2().max(gamma.abs());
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
    let divisor = |step: usize, f: &Mat<f64>| -> f64 {
        // after `step` factors, the leading nonzero of r moves to n-1-step
        if step < n {
            f[(n - step, n - step - 1)]
        } else {
            1.0
        }
    };
    // (r^T H)_j = sum_{i <= j+1} r_i h_ij  (H upper Hessenberg)
    let row_times_h = |r: &[f64], f: &Mat<f64>| -> Vec<f64> {
        (0..n)
            .map(|j| (0..n.min(j + 2)).map(|i| r[i] * f[(i, j)]).sum::<f64>())
            .collect()
    };
    for fac in poles.real_factors() {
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

/// Multi-output observer gain `L` (`n x p`) with `eig(A - L C) = poles`; see module docs.
pub fn place_observer(
    a: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    poles: &PoleSet,
) -> Result<Mat<f64>, PlacementError> {
    check_pair(a, c, poles)?;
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
        let l = place_single_output(a, &row, poles)?;
        return Ok(Mat::from_fn(n, 1, |i, _| l[i]));
    }
    let target = poles.char_poly();
    let scale = a.norm_l2().max(f64::MIN_POSITIVE) / c.norm_l2().max(f64::MIN_POSITIVE);
    let mut best: Option<(f64, Mat<f64>)> = None;
    let mut rng = SplitMix(0x5eed_0b5e);
    for _ in 0..12 {
        let w: Vec<f64> = (0..p).map(|_| rng.normal()).collect();
        let l0 = Mat::from_fn(n, p, |_, _| 0.5 * scale * rng.normal());
        let a0 = a.to_owned() - &l0 * c;
        let c0: Vec<f64> = (0..n)
            .map(|j| (0..p).map(|i| w[i] * c[(i, j)]).sum())
            .collect();
        let Ok(l) = place_single_output(a0.as_ref(), &c0, poles) else {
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
        r.apply_left(&mut h, k + 1);
        r.apply_right(&mut h, k + 1);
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

/// A tiny deterministic generator (SplitMix64) for the reproducible random draws of
/// [`place_observer`].
#[derive(Clone, Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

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
