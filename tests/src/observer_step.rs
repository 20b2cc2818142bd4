//! One step (`correct(y)` then `predict(u)`) of the paper's observer (m = 5, 3 axes,
//! 10 kHz) in three implementations, for the benchmark `tests/benches/observer_step.rs` and
//! the instruction counts of `scripts/callgrind-observer.sh`:
//!
//! * [`Generated`]: the unrolled code of `#[derive(Geso)]`;
//! * [`GeneratedFma`]: the same with `fma = true` (`mul_add`; built with
//!   `-C target-feature=+fma` it is one FMA instruction each, otherwise a call of libm's
//!   `fma`);
//! * [`DenseDynamic`]: nalgebra `DMatrix`/`DVector`, the 21-state model as one dense system,
//!   allocation-free (`gemv` into buffers allocated once), the fastest dense form;
//! * [`DenseFaer`]: the same dense system with faer `Mat`s and `matmul` into buffers
//!   allocated once;
//! * [`DenseAllocating`]: the same matrices written as `x = &phi * (x + &l * e) + ...`, the
//!   idiomatic dense form, which allocates its temporaries;
//! * [`GenericFixed`]: nalgebra `SMatrix` per axis, generic over `N` and the axes: a dense
//!   7x7 `Phi` times the state, what a generic fixed-size implementation does.

use gpio_macros::Geso;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use observer_design::{Design, DesignSpec};

/// The design of all implementations: the paper's snapshot design of
/// [`crate::snapshot_designs`].
pub fn paper_spec() -> DesignSpec {
    crate::snapshot_designs().remove(0).2
}

/// A step of an observer and its state (per axis, natural coordinates).
pub trait Step {
    /// `correct(y)`, then `predict(u)`.
    fn step(&mut self, y: [f64; 3], u: [f64; 3]);
    /// The estimate.
    fn state(&self) -> [[f64; 7]; 3];
}

/// The generated code.
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct Generated {
    x: [[f64; 7]; 3],
}

impl Step for Generated {
    #[inline]
    fn step(&mut self, y: [f64; 3], u: [f64; 3]) {
        self.correct(y);
        self.predict(u);
    }
    fn state(&self) -> [[f64; 7]; 3] {
        self.x
    }
}

/// The generated code with fused multiply-adds.
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0], fma = true)]
pub struct GeneratedFma {
    x: [[f64; 7]; 3],
}

impl Step for GeneratedFma {
    #[inline]
    fn step(&mut self, y: [f64; 3], u: [f64; 3]) {
        self.correct(y);
        self.predict(u);
    }
    fn state(&self) -> [[f64; 7]; 3] {
        self.x
    }
}

/// Dense dynamic matrices (21 states).
pub struct DenseDynamic {
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
    l: DMatrix<f64>,
    c: DMatrix<f64>,
    x: DVector<f64>,
    tmp: DVector<f64>,
    e: DVector<f64>,
    u: DVector<f64>,
}

impl DenseDynamic {
    /// From a design with a sample time.
    pub fn new(design: &Design) -> Self {
        let d = design.discrete.as_ref().expect("a discrete design");
        let (axes, n) = (design.axes, design.order + 2);
        let dim = axes * n;
        let mut phi = DMatrix::zeros(dim, dim);
        let mut gamma = DMatrix::zeros(dim, axes);
        let mut l = DMatrix::zeros(dim, axes);
        let mut c = DMatrix::zeros(axes, dim);
        for a in 0..axes {
            c[(a, a * n)] = 1.0;
            for i in 0..n {
                gamma[(a * n + i, a)] = d.gamma[a][i];
                l[(a * n + i, a)] = d.gains[a][i];
                for j in 0..n {
                    phi[(a * n + i, a * n + j)] = d.phi[i][j];
                }
            }
        }
        Self {
            phi,
            gamma,
            l,
            c,
            x: DVector::zeros(dim),
            tmp: DVector::zeros(dim),
            e: DVector::zeros(axes),
            u: DVector::zeros(axes),
        }
    }
}

impl Step for DenseDynamic {
    #[inline]
    fn step(&mut self, y: [f64; 3], u: [f64; 3]) {
        self.e.copy_from_slice(&y);
        self.e.gemv(-1.0, &self.c, &self.x, 1.0);
        self.x.gemv(1.0, &self.l, &self.e, 1.0);
        self.u.copy_from_slice(&u);
        self.tmp.gemv(1.0, &self.phi, &self.x, 0.0);
        self.tmp.gemv(1.0, &self.gamma, &self.u, 1.0);
        std::mem::swap(&mut self.x, &mut self.tmp);
    }
    fn state(&self) -> [[f64; 7]; 3] {
        std::array::from_fn(|a| std::array::from_fn(|i| self.x[a * 7 + i]))
    }
}

/// Dense dynamic matrices in faer, allocation-free (`matmul` into buffers).
pub struct DenseFaer {
    phi: faer::Mat<f64>,
    gamma: faer::Mat<f64>,
    l: faer::Mat<f64>,
    c: faer::Mat<f64>,
    x: faer::Mat<f64>,
    tmp: faer::Mat<f64>,
    e: faer::Mat<f64>,
    u: faer::Mat<f64>,
}

impl DenseFaer {
    /// From a design with a sample time.
    pub fn new(design: &Design) -> Self {
        let d = DenseDynamic::new(design);
        let conv = |m: &DMatrix<f64>| faer::Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)]);
        let dim = d.phi.nrows();
        let axes = d.gamma.ncols();
        Self {
            phi: conv(&d.phi),
            gamma: conv(&d.gamma),
            l: conv(&d.l),
            c: conv(&d.c),
            x: faer::Mat::zeros(dim, 1),
            tmp: faer::Mat::zeros(dim, 1),
            e: faer::Mat::zeros(axes, 1),
            u: faer::Mat::zeros(axes, 1),
        }
    }
}

impl Step for DenseFaer {
    #[inline]
    fn step(&mut self, y: [f64; 3], u: [f64; 3]) {
        use faer::linalg::matmul::matmul;
        use faer::{Accum, Par};
        for a in 0..3 {
            self.e[(a, 0)] = y[a];
            self.u[(a, 0)] = u[a];
        }
        matmul(&mut self.e, Accum::Add, &self.c, &self.x, -1.0, Par::Seq);
        matmul(&mut self.x, Accum::Add, &self.l, &self.e, 1.0, Par::Seq);
        matmul(
            &mut self.tmp,
            Accum::Replace,
            &self.phi,
            &self.x,
            1.0,
            Par::Seq,
        );
        matmul(
            &mut self.tmp,
            Accum::Add,
            &self.gamma,
            &self.u,
            1.0,
            Par::Seq,
        );
        std::mem::swap(&mut self.x, &mut self.tmp);
    }
    fn state(&self) -> [[f64; 7]; 3] {
        std::array::from_fn(|a| std::array::from_fn(|i| self.x[(a * 7 + i, 0)]))
    }
}

/// Dense dynamic matrices with operator expressions (temporaries allocated per step).
pub struct DenseAllocating(DenseDynamic);

impl DenseAllocating {
    /// From a design with a sample time.
    pub fn new(design: &Design) -> Self {
        Self(DenseDynamic::new(design))
    }
}

impl Step for DenseAllocating {
    #[inline]
    fn step(&mut self, y: [f64; 3], u: [f64; 3]) {
        let d = &mut self.0;
        let e = DVector::from_column_slice(&y) - &d.c * &d.x;
        let corrected = &d.x + &d.l * e;
        d.x = &d.phi * corrected + &d.gamma * DVector::from_column_slice(&u);
    }
    fn state(&self) -> [[f64; 7]; 3] {
        self.0.state()
    }
}

/// Generic fixed-size matrices per axis.
pub struct GenericFixed<const N: usize, const A: usize> {
    phi: SMatrix<f64, N, N>,
    gamma: [SVector<f64, N>; A],
    l: [SVector<f64, N>; A],
    x: [SVector<f64, N>; A],
}

impl<const N: usize, const A: usize> GenericFixed<N, A> {
    /// From a design with `N = m + 2` and `A` axes.
    pub fn new(design: &Design) -> Self {
        let d = design.discrete.as_ref().expect("a discrete design");
        assert_eq!((design.order + 2, design.axes), (N, A), "dimensions");
        Self {
            phi: SMatrix::from_fn(|i, j| d.phi[i][j]),
            gamma: std::array::from_fn(|a| SVector::from_fn(|i, _| d.gamma[a][i])),
            l: std::array::from_fn(|a| SVector::from_fn(|i, _| d.gains[a][i])),
            x: [SVector::zeros(); A],
        }
    }

    /// `correct(y)`, then `predict(u)`.
    #[inline]
    pub fn step_arrays(&mut self, y: [f64; A], u: [f64; A]) {
        for a in 0..A {
            let e = y[a] - self.x[a][0];
            let corrected = self.x[a] + self.l[a] * e;
            self.x[a] = self.phi * corrected + self.gamma[a] * u[a];
        }
    }
}

impl Step for GenericFixed<7, 3> {
    #[inline]
    fn step(&mut self, y: [f64; 3], u: [f64; 3]) {
        self.step_arrays(y, u);
    }
    fn state(&self) -> [[f64; 7]; 3] {
        std::array::from_fn(|a| std::array::from_fn(|i| self.x[a][i]))
    }
}

/// The inputs of step `k` of the benchmark runs (deterministic, cheap).
#[inline]
pub fn inputs(k: usize) -> ([f64; 3], [f64; 3]) {
    let s = (k % 1024) as f64 * 1e-6;
    ([s, -s, 0.5 * s], [1.0 - s, s, -s])
}
