//! The same observer as a generic fixed-size implementation: nalgebra `SMatrix` per axis, a
//! dense 7x7 `Phi` times the state, the matrices read from memory at run time (what a
//! generic implementation loaded with a design does). It is the comparison of the cost
//! table, written like `tests::observer_step::GenericFixed` on the host.

use nalgebra::{SMatrix, SVector};

/// The numbers of one observer in the coordinates of its float type (the generator's
/// `codegen::coefficients`): the first row of the upper-triangular Toeplitz `Phi`, and per
/// axis the current gains `L_c` and the input column `Gamma`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients<T> {
    /// `phi[k]` multiplies `x_(i+k)` in row `i`
    pub phi: [T; 7],
    /// current gains per axis
    pub gains: [[T; 7]; 3],
    /// input column per axis
    pub gamma: [[T; 7]; 3],
}

macro_rules! smatrix_observer {
    ($name:ident, $t:ty) => {
        #[doc = concat!("The `SMatrix` observer in `", stringify!($t), "`.")]
        #[derive(Clone, Debug)]
        pub struct $name {
            phi: SMatrix<$t, 7, 7>,
            gains: [SVector<$t, 7>; 3],
            gamma: [SVector<$t, 7>; 3],
            x: [SVector<$t, 7>; 3],
        }

        impl $name {
            /// An observer at zero with the coefficients `c`.
            pub fn new(c: &Coefficients<$t>) -> Self {
                Self {
                    phi: SMatrix::from_fn(|i, j| if j >= i { c.phi[j - i] } else { 0.0 }),
                    gains: core::array::from_fn(|a| SVector::from_fn(|i, _| c.gains[a][i])),
                    gamma: core::array::from_fn(|a| SVector::from_fn(|i, _| c.gamma[a][i])),
                    x: [SVector::zeros(); 3],
                }
            }

            /// Measurement update: `x += L_c (y - x_0)` per axis.
            #[inline]
            pub fn correct(&mut self, y: &[$t; 3]) {
                for a in 0..3 {
                    let e = y[a] - self.x[a][0];
                    self.x[a] += self.gains[a] * e;
                }
            }

            /// Time update: `x = Phi x + Gamma u` per axis.
            #[inline]
            pub fn predict(&mut self, u: &[$t; 3]) {
                for a in 0..3 {
                    self.x[a] = self.phi * self.x[a] + self.gamma[a] * u[a];
                }
            }

            /// The state per axis.
            pub fn state(&self) -> [[$t; 7]; 3] {
                core::array::from_fn(|a| core::array::from_fn(|i| self.x[a][i]))
            }
        }
    };
}

smatrix_observer!(SMatrixF64, f64);
smatrix_observer!(SMatrixF32, f32);
// the same types again for the one-function step (see `crate::PaperF64Step`)
smatrix_observer!(SMatrixF64Step, f64);
smatrix_observer!(SMatrixF32Step, f32);
