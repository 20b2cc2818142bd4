//! Householder reflections `H = I - tau v v^T` (with `v_0 = 1`) used by the orthogonal
//! reductions of the pole-placement and observability algorithms.
//!
//! ```
//! use observer_core::householder::Reflector;
//! let x = [3.0, 4.0];
//! let h = Reflector::new(&x);
//! let mut y = x;
//! h.apply_vec(&mut y);
//! assert!((y[0].abs() - 5.0).abs() < 1e-15 && y[1].abs() < 1e-15);
//! ```

use std::ops::IndexMut;

/// A Householder reflector that maps a vector `x` to `beta e_1`.
#[derive(Clone, Debug)]
pub struct Reflector {
    /// Reflection vector, `v[0] = 1`.
    pub v: Vec<f64>,
    /// Coefficient `tau` (0 means the identity).
    pub tau: f64,
    /// Image `beta` of `x`: `H x = beta e_1`.
    pub beta: f64,
}

impl Reflector {
    /// Builds the reflector of `x` (LAPACK `dlarfg` convention). When `x` is already a
    /// multiple of `e_1` the reflector is the identity (`tau = 0`), so structured inputs stay
    /// exact.
    pub fn new(x: &[f64]) -> Self {
        let n = x.len();
        let mut v = vec![0.0; n];
        if n == 0 {
            return Self {
                v,
                tau: 0.0,
                beta: 0.0,
            };
        }
        v[0] = 1.0;
        let tail: f64 = x[1..].iter().map(|t| t * t).sum::<f64>().sqrt();
        if tail == 0.0 {
            return Self {
                v,
                tau: 0.0,
                beta: x[0],
            };
        }
        let alpha = x[0];
        let norm = alpha.hypot(tail);
        let beta = if alpha >= 0.0 { -norm } else { norm };
        let tau = (beta - alpha) / beta;
        let scale = 1.0 / (alpha - beta);
        for k in 1..n {
            v[k] = x[k] * scale;
        }
        Self { v, tau, beta }
    }

    /// `y <- H y`.
    pub fn apply_vec(&self, y: &mut [f64]) {
        if self.tau == 0.0 {
            return;
        }
        let s: f64 = self.v.iter().zip(y.iter()).map(|(a, b)| a * b).sum();
        let f = self.tau * s;
        for (yk, vk) in y.iter_mut().zip(self.v.iter()) {
            *yk -= f * vk;
        }
    }

    /// `M[off.., :] <- H M[off.., :]` (reflect rows `off..off+len`) of a matrix with `ncols`
    /// columns (any matrix indexed by `(row, column)`).
    pub fn apply_left<M>(&self, m: &mut M, off: usize, ncols: usize)
    where
        M: IndexMut<(usize, usize), Output = f64> + ?Sized,
    {
        if self.tau == 0.0 {
            return;
        }
        for j in 0..ncols {
            let mut s = 0.0;
            for (k, vk) in self.v.iter().enumerate() {
                s += vk * m[(off + k, j)];
            }
            let f = self.tau * s;
            for (k, vk) in self.v.iter().enumerate() {
                m[(off + k, j)] -= f * vk;
            }
        }
    }

    /// `M[:, off..] <- M[:, off..] H` (reflect columns `off..off+len`) of a matrix with
    /// `nrows` rows.
    pub fn apply_right<M>(&self, m: &mut M, off: usize, nrows: usize)
    where
        M: IndexMut<(usize, usize), Output = f64> + ?Sized,
    {
        if self.tau == 0.0 {
            return;
        }
        for i in 0..nrows {
            let mut s = 0.0;
            for (k, vk) in self.v.iter().enumerate() {
                s += m[(i, off + k)] * vk;
            }
            let f = self.tau * s;
            for (k, vk) in self.v.iter().enumerate() {
                m[(i, off + k)] -= f * vk;
            }
        }
    }
}
