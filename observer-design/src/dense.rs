//! Small dense helpers shared by the solvers: balancing, norms, symmetric eigenvalues and a
//! tiny pivoted linear solver.
//!
//! Everything here works on `faer::Mat<f64>`. None of it is a hot path: the solvers call these
//! once per design.
//!
//! ```
//! use faer::mat;
//! use observer_design::dense::balance;
//! // A badly scaled matrix: balancing finds a power-of-two diagonal D with D^-1 A D balanced.
//! let a = mat![[0.0, 1.0e8], [1.0e-8, 0.0]];
//! let b = balance(a.as_ref());
//! assert!(b.matrix[(0, 1)] >= 0.5 && b.matrix[(0, 1)] <= 2.0);
//! ```

use faer::{Mat, MatRef, Side};

/// A diagonal similarity `B = D^-1 A D` with `D = diag(d)`, every `d_i` a power of two, so
/// that the transformation is exact in floating point (Parlett and Reinsch).
#[derive(Clone, Debug)]
pub struct Balanced {
    /// The balanced matrix `B = D^-1 A D`.
    pub matrix: Mat<f64>,
    /// The diagonal of `D`.
    pub scale: Vec<f64>,
}

/// Balances `a` by powers of two so that the 1-norms of row `i` and column `i` of
/// `D^-1 A D` are comparable (the LAPACK `dgebal` iteration without permutations).
pub fn balance(a: MatRef<'_, f64>) -> Balanced {
    let mut matrix = a.to_owned();
    let scale = observer_core::dense::balance_in_place(&mut matrix, a.nrows());
    Balanced { matrix, scale }
}

/// `D M D` for a diagonal `D = diag(d)`.
pub fn congruence_diag(m: MatRef<'_, f64>, d: &[f64]) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| d[i] * m[(i, j)] * d[j])
}

/// Frobenius norm.
pub fn frob(m: MatRef<'_, f64>) -> f64 {
    m.norm_l2()
}

/// `(M + M^T) / 2`.
pub fn symmetrize(m: MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]))
}

/// Largest relative asymmetry `max |m_ij - m_ji| / max |m|`.
pub fn asymmetry(m: MatRef<'_, f64>) -> f64 {
    let scale = m.norm_max();
    if scale == 0.0 {
        return 0.0;
    }
    let mut worst = 0.0_f64;
    for i in 0..m.nrows() {
        for j in 0..i {
            worst = worst.max((m[(i, j)] - m[(j, i)]).abs());
        }
    }
    worst / scale
}

/// Whether every entry is finite.
pub fn all_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)].is_finite()))
}

/// Eigenvalues of a symmetric matrix, ascending (`None` if the iteration failed).
pub fn sym_eigenvalues(m: MatRef<'_, f64>) -> Option<Vec<f64>> {
    let mut v = m.self_adjoint_eigenvalues(Side::Lower).ok()?;
    v.sort_by(f64::total_cmp);
    Some(v)
}

/// Solves the small dense system `K x = r` (`n <= 4` in practice) by Gaussian elimination
/// with complete pivoting. Returns `None` when the largest remaining pivot is below
/// `tol * max|K|` (the system is numerically singular).
pub fn solve_small(k: &mut [f64], r: &mut [f64], n: usize, tol: f64) -> Option<()> {
    let scale = k[..n * n].iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return None;
    }
    let mut colperm = [0usize; 8];
    for (i, c) in colperm.iter_mut().enumerate().take(n) {
        *c = i;
    }
    // row-major k[i*n + j]
    for p in 0..n {
        let (mut bi, mut bj, mut best) = (p, p, 0.0);
        for i in p..n {
            for j in p..n {
                let v = k[i * n + j].abs();
                if v > best {
                    best = v;
                    bi = i;
                    bj = j;
                }
            }
        }
        if best <= tol * scale {
            return None;
        }
        if bi != p {
            for j in 0..n {
                k.swap(p * n + j, bi * n + j);
            }
            r.swap(p, bi);
        }
        if bj != p {
            for i in 0..n {
                k.swap(i * n + p, i * n + bj);
            }
            colperm.swap(p, bj);
        }
        let piv = k[p * n + p];
        for i in p + 1..n {
            let f = k[i * n + p] / piv;
            if f != 0.0 {
                for j in p..n {
                    k[i * n + j] -= f * k[p * n + j];
                }
                r[i] -= f * r[p];
            }
        }
    }
    let mut x = [0.0_f64; 8];
    for i in (0..n).rev() {
        let mut s = r[i];
        for j in i + 1..n {
            s -= k[i * n + j] * x[j];
        }
        x[i] = s / k[i * n + i];
    }
    for i in 0..n {
        r[colperm[i]] = x[i];
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balance_is_an_exact_similarity() {
        let a = faer::mat![[1.0, 1e6, 0.0], [1e-6, 2.0, 1e6], [0.0, 1e-6, 3.0]];
        let b = balance(a.as_ref());
        for i in 0..3 {
            for j in 0..3 {
                let back = b.scale[i] * b.matrix[(i, j)] / b.scale[j];
                assert_eq!(back, a[(i, j)]);
            }
        }
        assert!(b.matrix.norm_max() < 10.0);
    }

    #[test]
    fn solve_small_matches_closed_form() {
        let mut k = [2.0, 1.0, 1.0, 3.0];
        let mut r = [3.0, 5.0];
        solve_small(&mut k, &mut r, 2, 1e-14).unwrap();
        assert!((r[0] - 0.8).abs() < 1e-15 && (r[1] - 1.4).abs() < 1e-15);
        let mut s = [1.0, 2.0, 2.0, 4.0];
        let mut r2 = [1.0, 1.0];
        assert!(solve_small(&mut s, &mut r2, 2, 1e-14).is_none());
    }
}
