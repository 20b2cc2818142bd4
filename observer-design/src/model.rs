//! The extended model (6) of the paper and its generalization to any LTI plant.
//!
//! Stage form (paper, eq. 6). Per axis `a` the plant is `q_a'' = xi_a + beta_a u_a` with the
//! lumped disturbance `xi_a` modelled by an `m`-th order Taylor polynomial; the extended state
//! is `eta = (q, q', xi, xi', ..., xi^(m-1))`, `m + 2` blocks of `n` (axes) entries each,
//! ordered as in the paper (block `k` holds `eta_{k+1}` of all axes):
//!
//! ```text
//! eta' = A_e eta + B_e u + B_xi xi^(m),   y = C_e eta,
//! A_e = N (x) I_n,  B_e = e_2 (x) diag(beta),  B_xi = e_{m+2} (x) I_n,  C_e = e_1^T (x) I_n
//! ```
//! with `N` the `(m+2)`-dimensional upper shift matrix.
//!
//! General form. Any plant `x' = A x + B (u + xi)`, `y = C x` with a matched disturbance is
//! extended by `(xi, ..., xi^(m-1))` in the same way; [`GeneralPlant::extend`] checks that the
//! extended pair is observable and reports the unobservable dimension otherwise.
//!
//! ```
//! use observer_design::model::ExtendedModel;
//! let model = ExtendedModel::new(3, 5, vec![1.0 / 8.0; 3]).unwrap();
//! assert_eq!(model.state_dim(), 21);
//! let a = model.a_e();
//! assert_eq!(a[(0, 3)], 1.0); // q_x' = q'_x
//! ```

use crate::dense::all_finite;
use faer::{Mat, MatRef};

/// Errors in a model description.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// `m = 0`.
    #[error("order m = {order} is not allowed: the disturbance model needs m >= 1")]
    Order {
        /// the bad order
        order: usize,
    },
    /// No axes.
    #[error("axes = {axes} is not allowed: a model needs at least one axis")]
    Axes {
        /// the bad count
        axes: usize,
    },
    /// Wrong number of input gains.
    #[error("{got} input gains given for {axes} axes: give one per axis")]
    InputGainCount {
        /// axes
        axes: usize,
        /// gains given
        got: usize,
    },
    /// An input gain is zero, NaN or infinite.
    #[error("input gain {value} (axis {axis}) must be finite and non-zero")]
    InputGain {
        /// axis index
        axis: usize,
        /// the bad value
        value: f64,
    },
    /// Matrix shapes do not fit together.
    #[error("matrix shapes do not fit: {detail}")]
    Shape {
        /// what is wrong
        detail: String,
    },
    /// A matrix holds NaN or infinities.
    #[error("the matrix {which} holds NaN or infinite entries")]
    NonFinite {
        /// matrix name
        which: &'static str,
    },
    /// The pair (A, C) is not observable.
    #[error("the pair (A, C) is not observable: {unobservable} of {n} state directions cannot be seen from the output")]
    Unobservable {
        /// state dimension
        n: usize,
        /// dimension of the unobservable subspace
        unobservable: usize,
    },
}

/// The stage's extended model (6): `axes` decoupled double integrators with input gains
/// `beta`, each extended by an order-`m` disturbance model.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtendedModel {
    axes: usize,
    order: usize,
    input_gain: Vec<f64>,
}

impl ExtendedModel {
    /// Builds the model; `input_gain` has one entry per axis (`beta_a = eps_a / m_a`).
    pub fn new(axes: usize, order: usize, input_gain: Vec<f64>) -> Result<Self, ModelError> {
        if order == 0 {
            return Err(ModelError::Order { order });
        }
        if axes == 0 {
            return Err(ModelError::Axes { axes });
        }
        if input_gain.len() != axes {
            return Err(ModelError::InputGainCount {
                axes,
                got: input_gain.len(),
            });
        }
        if let Some((axis, &value)) = input_gain
            .iter()
            .enumerate()
            .find(|(_, b)| !b.is_finite() || **b == 0.0)
        {
            return Err(ModelError::InputGain { axis, value });
        }
        Ok(Self {
            axes,
            order,
            input_gain,
        })
    }

    /// Number of axes `n`.
    pub fn axes(&self) -> usize {
        self.axes
    }
    /// Disturbance model order `m`.
    pub fn order(&self) -> usize {
        self.order
    }
    /// Input gains `beta` per axis.
    pub fn input_gain(&self) -> &[f64] {
        &self.input_gain
    }
    /// Per-axis extended dimension `m + 2`.
    pub fn axis_dim(&self) -> usize {
        self.order + 2
    }
    /// Full extended dimension `n (m + 2)`.
    pub fn state_dim(&self) -> usize {
        self.axes * self.axis_dim()
    }
    /// Index of `eta_{k+1}` of axis `a` in the paper's ordering.
    pub fn index(&self, k: usize, axis: usize) -> usize {
        k * self.axes + axis
    }

    /// `A_e = N (x) I`.
    pub fn a_e(&self) -> Mat<f64> {
        let n = self.state_dim();
        Mat::from_fn(n, n, |i, j| if j == i + self.axes { 1.0 } else { 0.0 })
    }
    /// `B_e`: `beta_a` in the velocity row of axis `a`.
    pub fn b_e(&self) -> Mat<f64> {
        Mat::from_fn(self.state_dim(), self.axes, |i, j| {
            if i == self.index(1, j) {
                self.input_gain[j]
            } else {
                0.0
            }
        })
    }
    /// `B_xi`: identity in the last block.
    pub fn b_xi(&self) -> Mat<f64> {
        let last = self.axis_dim() - 1;
        Mat::from_fn(self.state_dim(), self.axes, |i, j| {
            if i == self.index(last, j) {
                1.0
            } else {
                0.0
            }
        })
    }
    /// `C_e`: identity in the first block.
    pub fn c_e(&self) -> Mat<f64> {
        Mat::from_fn(
            self.axes,
            self.state_dim(),
            |i, j| if j == i { 1.0 } else { 0.0 },
        )
    }
    /// The observer gain matrix `L` (`n (m+2) x n`) from per-axis gain vectors.
    pub fn gain_matrix(&self, gains: &[Vec<f64>]) -> Mat<f64> {
        Mat::from_fn(self.state_dim(), self.axes, |i, j| {
            let (k, a) = (i / self.axes, i % self.axes);
            if a == j {
                gains[a][k]
            } else {
                0.0
            }
        })
    }
    /// The error dynamics matrix `A~ = A_e - L C_e` from per-axis gains.
    pub fn error_matrix(&self, gains: &[Vec<f64>]) -> Mat<f64> {
        let l = self.gain_matrix(gains);
        self.a_e() - &l * self.c_e()
    }
}

/// The per-axis error matrix `A~_a = N - l e_1^T` (a companion matrix) of one axis.
pub fn axis_error_matrix(gains: &[f64]) -> Mat<f64> {
    let n = gains.len();
    Mat::from_fn(n, n, |i, j| {
        (if j == i + 1 { 1.0 } else { 0.0 }) - if j == 0 { gains[i] } else { 0.0 }
    })
}

/// The time- and state-scaled error matrix (the bandwidth-normalized coordinates in which
/// high-gain observers stay well conditioned): with `w = max |s_i|` of
/// `poles`, `A~ = w S A_bar S^-1`, `S = diag(w^k)`, `A_bar` the error matrix of the gains
/// `l_k / w^(k+1)` (poles `s_i / w`, all within the unit disk). Returns `(A_bar, w)`; a
/// quantity of component `j` (0-based) driven by `xi^(m)` maps back with `w^(j - n)`.
pub fn scaled_axis_error_matrix(poles: &crate::poles::PoleSet, gains: &[f64]) -> (Mat<f64>, f64) {
    let w = poles.max_modulus();
    let mut wp = 1.0;
    let scaled: Vec<f64> = gains
        .iter()
        .map(|g| {
            wp *= w;
            g / wp
        })
        .collect();
    (axis_error_matrix(&scaled), w)
}

/// Permutes a matrix from the paper's state ordering (block `k` holds `eta_{k+1}` of all
/// `axes` axes) to axis blocks (block `a` holds `eta_1..eta_n` of axis `a`).
pub fn paper_to_axis_blocks(m: MatRef<'_, f64>, axes: usize, n: usize) -> Mat<f64> {
    let perm = |i: usize| (i % n) * axes + i / n; // axis-block index -> paper index
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(perm(i), perm(j))])
}

/// The block-diagonal matrix `diag(blocks)`.
pub fn block_diag(blocks: &[MatRef<'_, f64>]) -> Mat<f64> {
    let dim: usize = blocks.iter().map(|b| b.nrows()).sum();
    let mut out = Mat::<f64>::zeros(dim, dim);
    let mut off = 0;
    for b in blocks {
        for i in 0..b.nrows() {
            for j in 0..b.ncols() {
                out[(off + i, off + j)] = b[(i, j)];
            }
        }
        off += b.nrows();
    }
    out
}

/// A general LTI plant `x' = A x + B (u + xi)`, `y = C x`, with a matched disturbance `xi`.
#[derive(Clone, Debug)]
pub struct GeneralPlant {
    /// State matrix.
    pub a: Mat<f64>,
    /// Input matrix (also the disturbance input: the disturbance is matched).
    pub b: Mat<f64>,
    /// Output matrix.
    pub c: Mat<f64>,
}

/// A plant extended by an order-`m` Taylor disturbance model.
#[derive(Clone, Debug)]
pub struct ExtendedPlant {
    /// Extended state matrix.
    pub a: Mat<f64>,
    /// Extended input matrix.
    pub b: Mat<f64>,
    /// Extended disturbance input (acts on `xi^(m-1)'`).
    pub b_xi: Mat<f64>,
    /// Extended output matrix.
    pub c: Mat<f64>,
}

impl GeneralPlant {
    /// Checks shapes and values.
    pub fn new(a: Mat<f64>, b: Mat<f64>, c: Mat<f64>) -> Result<Self, ModelError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(ModelError::Shape {
                detail: format!("A is {}x{}, it must be square", n, a.ncols()),
            });
        }
        if b.nrows() != n || b.ncols() == 0 {
            return Err(ModelError::Shape {
                detail: format!(
                    "B is {}x{}, it must have {} rows and >= 1 column",
                    b.nrows(),
                    b.ncols(),
                    n
                ),
            });
        }
        if c.ncols() != n || c.nrows() == 0 {
            return Err(ModelError::Shape {
                detail: format!(
                    "C is {}x{}, it must have {} columns and >= 1 row",
                    c.nrows(),
                    c.ncols(),
                    n
                ),
            });
        }
        for (m, name) in [(&a, "A"), (&b, "B"), (&c, "C")] {
            if !all_finite(m.as_ref()) {
                return Err(ModelError::NonFinite { which: name });
            }
        }
        Ok(Self { a, b, c })
    }

    /// Extends the plant by an order-`m` disturbance model and checks observability.
    pub fn extend(&self, order: usize) -> Result<ExtendedPlant, ModelError> {
        if order == 0 {
            return Err(ModelError::Order { order });
        }
        let (n, p) = (self.a.nrows(), self.b.ncols());
        let ne = n + order * p;
        let a = Mat::from_fn(ne, ne, |i, j| {
            if i < n && j < n {
                self.a[(i, j)]
            } else if i < n && j >= n && j < n + p {
                self.b[(i, j - n)]
            } else if i >= n && j >= n && j == i + p {
                1.0
            } else {
                0.0
            }
        });
        let b = Mat::from_fn(ne, p, |i, j| if i < n { self.b[(i, j)] } else { 0.0 });
        let b_xi = Mat::from_fn(ne, p, |i, j| if i == ne - p + j { 1.0 } else { 0.0 });
        let c = Mat::from_fn(
            self.c.nrows(),
            ne,
            |i, j| if j < n { self.c[(i, j)] } else { 0.0 },
        );
        let seen = observable_dim(a.as_ref(), c.as_ref());
        if seen < ne {
            return Err(ModelError::Unobservable {
                n: ne,
                unobservable: ne - seen,
            });
        }
        Ok(ExtendedPlant { a, b, b_xi, c })
    }
}

/// Dimension of the observable subspace of `(A, C)`, by the orthogonal observability
/// staircase (the dual of the controllability staircase of `(A^T, C^T)`) with SVD rank
/// decisions at tolerance `n * eps * max(||A||, ||C||)` on the balanced pair. Unlike a rank
/// test of the observability matrix it never forms powers of `A`.
pub fn observable_dim(a: MatRef<'_, f64>, c: MatRef<'_, f64>) -> usize {
    let n = a.nrows();
    if n == 0 {
        return 0;
    }
    let bal = crate::dense::balance(a);
    let d = &bal.scale;
    let mut f = bal.matrix.transpose().to_owned();
    let g = Mat::from_fn(n, c.nrows(), |i, j| c[(j, i)] * d[i]);
    let scale = f.norm_l2().max(g.norm_l2());
    if scale == 0.0 {
        return 0;
    }
    let tol = (n as f64) * 16.0 * f64::EPSILON * scale;
    let mut k = 0;
    let mut block = g;
    while k < n {
        let rows = n - k;
        let svd = match block.svd() {
            Ok(s) => s,
            Err(_) => return k,
        };
        let s = svd.S().column_vector();
        let r = (0..s.nrows()).filter(|&i| s[i] > tol).count();
        if r == 0 {
            break;
        }
        let u = svd.U().to_owned(); // rows x rows
                                    // similarity on the trailing block: F <- diag(I, U)^T F diag(I, U)
        let mut rows_part = Mat::from_fn(rows, n, |i, j| f[(k + i, j)]);
        rows_part = u.transpose() * &rows_part;
        for i in 0..rows {
            for j in 0..n {
                f[(k + i, j)] = rows_part[(i, j)];
            }
        }
        let mut cols_part = Mat::from_fn(n, rows, |i, j| f[(i, k + j)]);
        cols_part = &cols_part * &u;
        for i in 0..n {
            for j in 0..rows {
                f[(i, k + j)] = cols_part[(i, j)];
            }
        }
        let next_rows = rows - r;
        k += r;
        if next_rows == 0 {
            break;
        }
        block = Mat::from_fn(next_rows, r, |i, j| f[(k + i, k - r + j)]);
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_model_is_observable() {
        let m = ExtendedModel::new(3, 5, vec![0.125; 3]).unwrap();
        assert_eq!(observable_dim(m.a_e().as_ref(), m.c_e().as_ref()), 21);
    }

    #[test]
    fn unobservable_general_plant() {
        // Two decoupled integrators, only the first measured.
        let a = faer::mat![[0.0, 0.0], [0.0, -1.0]];
        let b = faer::mat![[1.0], [1.0]];
        let c = faer::mat![[1.0, 0.0]];
        let p = GeneralPlant::new(a, b, c).unwrap();
        let e = p.extend(1);
        assert!(
            matches!(
                e,
                Err(ModelError::Unobservable {
                    unobservable: 1,
                    ..
                })
            ),
            "{e:?}"
        );
    }

    #[test]
    fn bad_inputs() {
        assert!(matches!(
            ExtendedModel::new(3, 0, vec![1.0; 3]),
            Err(ModelError::Order { .. })
        ));
        assert!(matches!(
            ExtendedModel::new(0, 2, vec![]),
            Err(ModelError::Axes { .. })
        ));
        assert!(matches!(
            ExtendedModel::new(2, 2, vec![1.0]),
            Err(ModelError::InputGainCount { .. })
        ));
        assert!(matches!(
            ExtendedModel::new(1, 2, vec![f64::NAN]),
            Err(ModelError::InputGain { .. })
        ));
    }
}
