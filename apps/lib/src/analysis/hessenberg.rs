//! Fast evaluation of a single-input single-output transfer function `c^T (z I - A)^-1 b`
//! at many points: `A = Q H Q^T` reduced once to upper Hessenberg form by Householder
//! reflections, then each point a Hessenberg solve of `O(n^2)` instead of an `O(n^3)`
//! factorization (the margins evaluate the loop gain at thousands of frequencies).

use faer::Mat;
use num_complex::Complex64;

/// `c^T (z I - A)^-1 b` with `A` in Hessenberg form.
#[derive(Clone, Debug)]
pub struct HessenbergTransfer {
    /// `H = Q^T A Q`, upper Hessenberg, row-major
    h: Vec<f64>,
    /// `Q^T b`
    b: Vec<f64>,
    /// `Q^T c`
    c: Vec<f64>,
    n: usize,
}

impl HessenbergTransfer {
    /// Reduces `a` (square) with input column `b` and output row `c`.
    pub fn new(a: &Mat<f64>, b: &[f64], c: &[f64]) -> Self {
        let n = a.nrows();
        let mut h: Vec<f64> = (0..n * n).map(|k| a[(k / n, k % n)]).collect();
        let (mut b, mut c) = (b.to_vec(), c.to_vec());
        for col in 0..n.saturating_sub(2) {
            // the reflector P = I - 2 v v^T / (v^T v) zeroing h[col + 2.., col]
            let norm = (col + 1..n)
                .map(|r| h[r * n + col].powi(2))
                .sum::<f64>()
                .sqrt();
            if norm == 0.0 {
                continue;
            }
            let x0 = h[(col + 1) * n + col];
            let alpha = if x0 > 0.0 { -norm } else { norm };
            let mut v = vec![0.0; n];
            v[col + 1] = x0 - alpha;
            for r in col + 2..n {
                v[r] = h[r * n + col];
            }
            let vv: f64 = v.iter().map(|x| x * x).sum();
            if vv == 0.0 {
                continue;
            }
            // H <- P H P
            for j in 0..n {
                let s: f64 = (col + 1..n).map(|r| v[r] * h[r * n + j]).sum::<f64>() * 2.0 / vv;
                for r in col + 1..n {
                    h[r * n + j] -= s * v[r];
                }
            }
            for i in 0..n {
                let s: f64 = (col + 1..n).map(|r| h[i * n + r] * v[r]).sum::<f64>() * 2.0 / vv;
                for r in col + 1..n {
                    h[i * n + r] -= s * v[r];
                }
            }
            for x in [&mut b, &mut c] {
                let s: f64 = (col + 1..n).map(|r| v[r] * x[r]).sum::<f64>() * 2.0 / vv;
                for r in col + 1..n {
                    x[r] -= s * v[r];
                }
            }
            for r in col + 2..n {
                h[r * n + col] = 0.0;
            }
        }
        Self { h, b, c, n }
    }

    /// `c^T (z I - A)^-1 b` at `z`: Gaussian elimination of the Hessenberg system with
    /// partial pivoting between neighbouring rows (one subdiagonal to eliminate per column).
    pub fn at(&self, z: Complex64) -> Complex64 {
        let n = self.n;
        let mut m: Vec<Complex64> = self
            .h
            .iter()
            .enumerate()
            .map(|(k, &v)| {
                let d = if k / n == k % n {
                    z
                } else {
                    Complex64::new(0.0, 0.0)
                };
                d - v
            })
            .collect();
        let mut y: Vec<Complex64> = self.b.iter().map(|&v| Complex64::new(v, 0.0)).collect();
        for col in 0..n {
            if col + 1 < n && m[(col + 1) * n + col].norm() > m[col * n + col].norm() {
                for j in col..n {
                    m.swap(col * n + j, (col + 1) * n + j);
                }
                y.swap(col, col + 1);
            }
            if col + 1 < n {
                let pivot = m[col * n + col];
                let f = m[(col + 1) * n + col] / pivot;
                if f.norm() != 0.0 {
                    for j in col..n {
                        let u = m[col * n + j];
                        m[(col + 1) * n + j] -= f * u;
                    }
                    let yc = y[col];
                    y[col + 1] -= f * yc;
                }
            }
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for j in i + 1..n {
                s -= m[i * n + j] * y[j];
            }
            y[i] = s / m[i * n + i];
        }
        (0..n).map(|i| y[i] * self.c[i]).sum()
    }
}
