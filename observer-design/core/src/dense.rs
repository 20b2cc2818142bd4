//! The small dense matrices of the core: a row-major square [`Square`] and the balancing
//! (LAPACK `dgebal`'s scaling, powers of two) that the placement runs on, written for any
//! matrix indexed by `(row, column)` so that `observer-design` balances its `faer` matrices
//! with the same code, bit for bit.
//!
//! ```
//! use observer_core::dense::{balance_in_place, Square};
//! let mut a = Square::from_fn(3, |i, j| [[1.0, 1e6, 0.0], [1e-6, 2.0, 1e6], [0.0, 1e-6, 3.0]][i][j]);
//! let before = a.clone();
//! let d = balance_in_place(&mut a, 3);
//! for i in 0..3 {
//!     for j in 0..3 {
//!         // D^-1 A D with D a diagonal of powers of two: exact
//!         assert_eq!(d[i] * a[(i, j)] / d[j], before[(i, j)]);
//!     }
//! }
//! ```

use std::ops::{Index, IndexMut};

/// A row-major `n x n` matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Square {
    n: usize,
    data: Vec<f64>,
}

impl Square {
    /// The matrix with entries `f(i, j)`.
    pub fn from_fn(n: usize, f: impl Fn(usize, usize) -> f64) -> Self {
        let mut data = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                data.push(f(i, j));
            }
        }
        Self { n, data }
    }

    /// The identity.
    pub fn identity(n: usize) -> Self {
        Self::from_fn(n, |i, j| if i == j { 1.0 } else { 0.0 })
    }

    /// `n`.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// The transpose.
    pub fn transpose(&self) -> Self {
        Self::from_fn(self.n, |i, j| self[(j, i)])
    }

    /// The Frobenius norm.
    pub fn norm_frobenius(&self) -> f64 {
        self.data.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    /// Whether every entry is finite.
    pub fn all_finite(&self) -> bool {
        self.data.iter().all(|v| v.is_finite())
    }
}

impl Index<(usize, usize)> for Square {
    type Output = f64;
    fn index(&self, (i, j): (usize, usize)) -> &f64 {
        &self.data[i * self.n + j]
    }
}

impl IndexMut<(usize, usize)> for Square {
    fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut f64 {
        &mut self.data[i * self.n + j]
    }
}

/// Balances the `n x n` matrix `b` in place by a diagonal similarity `D^-1 B D` with powers
/// of two (exact), sweeping until no row/column pair shrinks by 5 % (at most 200 sweeps);
/// returns `D`'s diagonal.
pub fn balance_in_place<M>(b: &mut M, n: usize) -> Vec<f64>
where
    M: IndexMut<(usize, usize), Output = f64> + ?Sized,
{
    let mut d = vec![1.0_f64; n];
    let radix = 2.0_f64;
    let mut converged = false;
    let mut sweeps = 0;
    while !converged && sweeps < 200 {
        converged = true;
        sweeps += 1;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += b[(j, i)].abs();
                    r += b[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut cc = c;
            let mut rr = r;
            while cc < rr / radix {
                cc *= radix;
                rr /= radix;
                f *= radix;
            }
            while cc >= rr * radix {
                cc /= radix;
                rr *= radix;
                f /= radix;
            }
            if (cc + rr) < 0.95 * s {
                converged = false;
                d[i] *= f;
                // column i scaled by f, row i scaled by 1/f
                for j in 0..n {
                    b[(j, i)] *= f;
                    b[(i, j)] /= f;
                }
            }
        }
    }
    d
}
