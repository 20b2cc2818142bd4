//! `min c^T x` subject to `F_j(x) = F_j0 + sum_k x_k F_jk >= 0` for symmetric dense `F`, by
//! clarabel. In clarabel's form `A x + s = b`, `s` in the PSD cone in scaled triangular
//! form (upper triangle column by column, off-diagonal entries times `sqrt 2`):
//! `b = svec(F_j0)`, column `k` of `A` is `-svec(F_jk)`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use faer::Mat;

/// Errors of an SDP solve.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SdpError {
    /// Matrix shapes do not match the variables.
    #[error("LMI {index}: {detail}")]
    Shape {
        /// which LMI
        index: usize,
        /// what is wrong
        detail: String,
    },
    /// clarabel rejected the problem data.
    #[error("clarabel rejected the problem: {0}")]
    Setup(String),
    /// clarabel did not reach an optimal solution.
    #[error("the SDP was not solved: clarabel status {status} after {iterations} iterations")]
    NotSolved {
        /// clarabel's status
        status: String,
        /// iterations
        iterations: u32,
    },
}

/// `F(x) = constant + sum_k x_k terms[k]`, all symmetric `n x n`.
#[derive(Clone, Debug)]
pub struct SymAffine {
    /// `F_0`
    pub constant: Mat<f64>,
    /// `F_k`, one per variable
    pub terms: Vec<Mat<f64>>,
}

impl SymAffine {
    /// The size of the terms that make up `F(x)`: `||F_0|| + sum_k |x_k| ||F_k||` (max
    /// norms), the scale against which a solver's feasibility error is judged.
    pub fn magnitude(&self, x: &[f64]) -> f64 {
        self.constant.norm_max()
            + self
                .terms
                .iter()
                .zip(x)
                .map(|(t, v)| v.abs() * t.norm_max())
                .sum::<f64>()
    }

    /// The smallest eigenvalue of `F(x)` relative to [`SymAffine::magnitude`] (faer's
    /// symmetric eigenvalues, independent of the solver): `>= -1e-7` or so for a solution
    /// of clarabel's default tolerances.
    pub fn relative_min_eigenvalue(&self, x: &[f64]) -> Option<f64> {
        let low = crate::dense::sym_eigenvalues(self.eval(x).as_ref())?
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        Some(low / self.magnitude(x).max(f64::MIN_POSITIVE))
    }

    /// `F(x)`.
    pub fn eval(&self, x: &[f64]) -> Mat<f64> {
        let mut f = self.constant.clone();
        for (t, v) in self.terms.iter().zip(x) {
            f += t * faer::Scale(*v);
        }
        f
    }
}

/// An SDP in LMI form.
#[derive(Clone, Debug)]
pub struct Sdp {
    /// `c`
    pub cost: Vec<f64>,
    /// the LMIs `F_j(x) >= 0`
    pub lmis: Vec<SymAffine>,
}

/// A solution.
#[derive(Clone, Debug, PartialEq)]
pub struct SdpSolution {
    /// clarabel's status (`Solved`, `AlmostSolved`, or with [`Sdp::solve_inexact`] also
    /// `NumericalError`, `InsufficientProgress`, `MaxIterations`)
    pub status: String,
    /// `x`
    pub x: Vec<f64>,
    /// `c^T x`
    pub objective: f64,
    /// interior-point iterations
    pub iterations: u32,
}

fn svec(m: &Mat<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut out = Vec::with_capacity(n * (n + 1) / 2);
    for col in 0..n {
        for row in 0..=col {
            let v = 0.5 * (m[(row, col)] + m[(col, row)]);
            out.push(if row == col {
                v
            } else {
                v * std::f64::consts::SQRT_2
            });
        }
    }
    out
}

/// The basis of symmetric `n x n` matrices, one per upper-triangle entry (column by
/// column): `E_ii`, or `E_ij + E_ji`.
pub fn sym_basis(n: usize) -> Vec<Mat<f64>> {
    let mut out = Vec::with_capacity(n * (n + 1) / 2);
    for col in 0..n {
        for row in 0..=col {
            let mut e = Mat::<f64>::zeros(n, n);
            e[(row, col)] = 1.0;
            e[(col, row)] = 1.0;
            out.push(e);
        }
    }
    out
}

/// The symmetric matrix with coordinates `x` in [`sym_basis`].
pub fn sym_from(x: &[f64], n: usize) -> Mat<f64> {
    let mut m = Mat::<f64>::zeros(n, n);
    let mut k = 0;
    for col in 0..n {
        for row in 0..=col {
            m[(row, col)] = x[k];
            m[(col, row)] = x[k];
            k += 1;
        }
    }
    m
}

impl Sdp {
    /// Solves the SDP with clarabel's default settings (chordal decomposition off); an
    /// error unless clarabel reports `Solved` or `AlmostSolved`.
    pub fn solve(&self) -> Result<SdpSolution, SdpError> {
        let sol = self.solve_inexact()?;
        if matches!(sol.status.as_str(), "Solved" | "AlmostSolved") {
            Ok(sol)
        } else {
            Err(SdpError::NotSolved {
                status: sol.status,
                iterations: sol.iterations,
            })
        }
    }

    /// Like [`Sdp::solve`], but also returns the last iterate when clarabel stops on a
    /// numerical error, insufficient progress or the iteration limit: for callers that
    /// verify what they use (the synthesis checks the poles and certifies the bound with
    /// the Lyapunov solver). Infeasibility is still an error.
    pub fn solve_inexact(&self) -> Result<SdpSolution, SdpError> {
        let nvars = self.cost.len();
        let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nvars]; // per column
        let mut b = Vec::new();
        let mut cones = Vec::new();
        for (j, lmi) in self.lmis.iter().enumerate() {
            let n = lmi.constant.nrows();
            if lmi.terms.len() != nvars
                || lmi.terms.iter().any(|t| t.nrows() != n || t.ncols() != n)
            {
                return Err(SdpError::Shape {
                    index: j,
                    detail: format!(
                        "needs {nvars} symmetric {n}x{n} terms, got {}",
                        lmi.terms.len()
                    ),
                });
            }
            let offset = b.len();
            b.extend(svec(&lmi.constant));
            for (k, t) in lmi.terms.iter().enumerate() {
                for (r, v) in svec(t).into_iter().enumerate() {
                    if v != 0.0 {
                        rows[k].push((offset + r, -v));
                    }
                }
            }
            cones.push(SupportedConeT::PSDTriangleConeT(n));
        }
        let m = b.len();
        let mut colptr = vec![0usize];
        let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
        for col in &rows {
            for (r, v) in col {
                rowval.push(*r);
                nzval.push(*v);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(m, nvars, colptr, rowval, nzval);
        let p = CscMatrix::<f64>::zeros((nvars, nvars));
        let settings = DefaultSettings {
            verbose: false,
            // the LMIs here are dense: chordal decomposition only adds numerical trouble
            // (clarabel stopped with NumericalError on the order-5 synthesis with it on)
            chordal_decomposition_enable: false,
            // tighter than the defaults (1e-8): the LMIs are re-checked with faer afterwards
            tol_feas: 1e-10,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &self.cost, &a, &b, &cones, settings)
            .map_err(|e| SdpError::Setup(format!("{e:?}")))?;
        solver.solve();
        let status = solver.solution.status;
        let iterations = solver.solution.iterations;
        if !matches!(
            status,
            SolverStatus::Solved
                | SolverStatus::AlmostSolved
                | SolverStatus::NumericalError
                | SolverStatus::InsufficientProgress
                | SolverStatus::MaxIterations
        ) {
            return Err(SdpError::NotSolved {
                status: format!("{status:?}"),
                iterations,
            });
        }
        let x = solver.solution.x.clone();
        if x.iter().any(|v| !v.is_finite()) {
            return Err(SdpError::NotSolved {
                status: format!("{status:?} (non-finite iterate)"),
                iterations,
            });
        }
        Ok(SdpSolution {
            status: format!("{status:?}"),
            objective: self.cost.iter().zip(&x).map(|(c, v)| c * v).sum(),
            x,
            iterations,
        })
    }
}
