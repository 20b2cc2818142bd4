//! The real Schur form `A = U T U^T` (`U` orthogonal, `T` upper quasi-triangular with 1x1
//! and 2x2 diagonal blocks), the basis of the Bartels-Stewart solvers.
//!
//! faer 0.24 does not export its real Schur routine, so the decomposition comes from
//! nalgebra's Francis double-shift QR; the result is converted back to `faer::Mat` and its
//! block structure is made explicit. Defective matrices (repeated poles, Jordan blocks) are
//! fine here: nothing goes through eigenvectors.
//!
//! ```
//! use observer_design::schur::RealSchur;
//! let a = faer::mat![[0.0, 1.0], [-2.0, -3.0]];
//! let s = RealSchur::new(a.as_ref()).unwrap();
//! let back = &s.u * &s.t * s.u.transpose();
//! assert!((&back - &a).norm_max() < 1e-14);
//! ```

use faer::{Mat, MatRef};

/// A real Schur decomposition with its diagonal block partition.
#[derive(Clone, Debug)]
pub struct RealSchur {
    /// Orthogonal factor `U`.
    pub u: Mat<f64>,
    /// Quasi-triangular factor `T`.
    pub t: Mat<f64>,
    /// Diagonal blocks as `(start, size)`, `size` 1 or 2.
    pub blocks: Vec<(usize, usize)>,
}

/// The Schur iteration did not converge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the real Schur (Francis QR) iteration did not converge for a {n}x{n} matrix")]
pub struct SchurError {
    /// Matrix dimension.
    pub n: usize,
}

impl RealSchur {
    /// Computes the real Schur form of the square matrix `a`.
    pub fn new(a: MatRef<'_, f64>) -> Result<Self, SchurError> {
        let n = a.nrows();
        let m = nalgebra::DMatrix::from_fn(n, n, |i, j| a[(i, j)]);
        let schur = nalgebra::linalg::Schur::try_new(m, f64::EPSILON, 100 * n.max(10))
            .ok_or(SchurError { n })?;
        let (q, tn) = schur.unpack();
        let u = Mat::from_fn(n, n, |i, j| q[(i, j)]);
        let mut t = Mat::from_fn(n, n, |i, j| if i > j + 1 { 0.0 } else { tn[(i, j)] });
        // Make the block structure explicit: a subdiagonal entry is either kept (2x2 block)
        // or zeroed when negligible against its diagonal neighbours.
        for i in 0..n.saturating_sub(1) {
            let s = t[(i + 1, i)];
            let local = t[(i, i)].abs() + t[(i + 1, i + 1)].abs();
            if s.abs() <= f64::EPSILON * local || s == 0.0 {
                t[(i + 1, i)] = 0.0;
            }
        }
        let mut blocks = Vec::with_capacity(n);
        let mut i = 0;
        while i < n {
            if i + 1 < n && t[(i + 1, i)] != 0.0 {
                if i + 2 < n && t[(i + 2, i + 1)] != 0.0 {
                    // Two consecutive subdiagonal entries: not a proper quasi-triangular form.
                    return Err(SchurError { n });
                }
                blocks.push((i, 2));
                i += 2;
            } else {
                blocks.push((i, 1));
                i += 1;
            }
        }
        Ok(Self { u, t, blocks })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schur_of_a_jordan_block_and_a_rotation() {
        // Defective (Jordan) block plus a complex pair.
        let a = faer::mat![
            [-1.0, 1.0, 0.0, 0.0],
            [0.0, -1.0, 1.0, 0.0],
            [0.0, 0.0, -1.0, 0.0],
            [0.5, 0.0, 0.0, -2.0]
        ];
        let s = RealSchur::new(a.as_ref()).unwrap();
        let back = &s.u * &s.t * s.u.transpose();
        assert!((&back - &a).norm_max() < 1e-13);
        let ortho = s.u.transpose() * &s.u - Mat::<f64>::identity(4, 4);
        assert!(ortho.norm_max() < 1e-14);
        assert_eq!(s.blocks.iter().map(|b| b.1).sum::<usize>(), 4);
    }
}
