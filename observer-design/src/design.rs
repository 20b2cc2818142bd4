//! The complete observer design: specification in, gains, poles and certified bounds out.
//!
//! A [`DesignSpec`] names the order `m`, the axes, the input gains `beta`, the poles (a
//! bandwidth `w_o` or an explicit list, the same for every axis or one list per axis),
//! `kappa_m`, an optional `Q` and an optional sample time. [`Design::new`] computes
//!
//! * per-axis continuous gains (exact, [`crate::placement::chain_gains`]),
//! * bound (9) with its corrected radius ([`crate::bound`]),
//! * the exact worst case of every error component ([`crate::l1`]),
//! * with a sample time: `Phi`, `Gamma`, current-observer gains, `z` poles and the discrete
//!   bounds ([`crate::discrete`]).
//!
//! A [`Design`] serializes to JSON and TOML and reads back to the same value.
//!
//! ```
//! use observer_design::{Design, DesignSpec};
//! let spec = DesignSpec { order: 5, axes: 3, bandwidth: Some(300.0),
//!                         input_gain: vec![1.0 / 8.0; 3], ..DesignSpec::default() };
//! let d = Design::new(&spec).unwrap();
//! assert_eq!(d.gains[0][0], 7.0 * 300.0);          // C(7,1) w_o
//! assert!(d.bound.holds);
//! let json = serde_json::to_string(&d).unwrap();
//! assert_eq!(serde_json::from_str::<Design>(&json).unwrap(), d);
//! ```

use crate::bound::{bound9_from_solution, spectral_norm, BoundError, SolverReport};
use crate::discrete::{discrete_bound, AxisInput, DiscreteBound, DiscretizeError};
use crate::l1::{impulse_l1, L1Error};
use crate::limits::RangeError;
use crate::lyapunov::solve_continuous_blocks;
use crate::model::{axis_error_matrix, paper_to_axis_blocks, ExtendedModel, ModelError};
use crate::observer::DiscreteObserver;
use crate::placement::chain_gains;
use crate::poles::{PoleError, PoleSet};
use faer::Mat;
pub use observer_core::spec::SpecError;
use serde::{Deserialize, Serialize};

/// Errors of a complete design.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// Model description.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The spec: an input outside its documented range, the poles, the pole lists
    /// ([`observer_core::spec::SpecError`]).
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// `Q` has the wrong size or is not symmetric positive definite.
    #[error("Q must be a symmetric positive definite {n}x{n} matrix: {detail}")]
    Q {
        /// state dimension
        n: usize,
        /// what is wrong
        detail: String,
    },
    /// Bound (9).
    #[error(transparent)]
    Bound(#[from] BoundError),
    /// Worst-case computation.
    #[error(transparent)]
    L1(#[from] L1Error),
    /// Discretization.
    #[error(transparent)]
    Discretize(#[from] DiscretizeError),
}

pub use observer_core::spec::DesignSpec;

impl From<PoleError> for DesignError {
    fn from(e: PoleError) -> Self {
        Self::Spec(e.into())
    }
}

impl From<RangeError> for DesignError {
    fn from(e: RangeError) -> Self {
        Self::Spec(e.into())
    }
}

/// Bound (9) of a design plus the exact per-component worst case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContinuousBound {
    /// `kappa_m`.
    pub kappa: f64,
    /// `lambda_max(P)`.
    pub lambda_max_p: f64,
    /// `lambda_min(P)`.
    pub lambda_min_p: f64,
    /// `lambda_min(Q)`.
    pub lambda_min_q: f64,
    /// `||B_xi||`.
    pub b_xi_norm: f64,
    /// `alpha`.
    pub alpha: f64,
    /// `r_P` (`null` in files when beyond `f64`, see [`crate::overflow`]).
    #[serde(with = "crate::overflow", default = "crate::overflow::beyond")]
    pub radius_lyapunov: f64,
    /// `r_alpha`.
    pub radius_alpha: f64,
    /// The proven radius `r_P sqrt(lambda_max(P)/lambda_min(P))` (`null` in files when
    /// beyond `f64`, see [`crate::overflow`]).
    #[serde(with = "crate::overflow", default = "crate::overflow::beyond")]
    pub radius_ultimate: f64,
    /// `log10` of the proven radius, finite even when the radius is beyond `f64`.
    #[serde(default)]
    pub radius_ultimate_log10: f64,
    /// `r_P >= r_alpha`.
    pub holds: bool,
    /// `kappa ||h_j||_1` per axis and extended-state component.
    pub component_worst_case: Vec<Vec<f64>>,
    /// Relative accuracy of `component_worst_case`.
    pub component_worst_case_accuracy: f64,
    /// Lyapunov solve quality.
    pub lyapunov: SolverReport,
}

/// The discrete part of a design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscreteDesign {
    /// Sample time (s).
    pub sample_time: f64,
    /// `Phi = e^(N T)` of one axis (the same for all), rows.
    pub phi: Vec<Vec<f64>>,
    /// `Gamma` per axis (input column of the ZOH model).
    pub gamma: Vec<Vec<f64>>,
    /// Current-observer gains `L_c` per axis.
    pub gains: Vec<Vec<f64>>,
    /// Predictor gains `L_p = Phi L_c` per axis.
    pub predictor_gains: Vec<Vec<f64>>,
    /// `z = e^(sT)` per axis, `[re, im]`.
    pub poles_z: Vec<Vec<[f64; 2]>>,
    /// Discrete bounds.
    pub bound: DiscreteBound,
}

/// A complete observer design.
///
/// ```
/// use observer_design::{Design, DesignSpec};
/// let d = Design::new(&DesignSpec::paper()).unwrap();
/// // all poles at -300: the gains are the binomial coefficients times powers of w_o
/// assert_eq!(d.gains[1][0], 7.0 * 300.0);
/// assert_eq!(d.gains[1][1], 21.0 * 300.0 * 300.0);
/// // the exact worst case of the disturbance estimate error is far inside bound (9)
/// let xi_worst = d.bound.component_worst_case[1][2];
/// assert!(xi_worst < d.bound.radius_ultimate);
/// // the discrete design runs as the runtime observer
/// let mut obs = d.observer().unwrap();
/// obs.correct(&[0.0, 1e-6, 0.0]).unwrap();
/// assert!(obs.position(1).unwrap() > 0.0);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// `m`.
    pub order: usize,
    /// Number of axes.
    pub axes: usize,
    /// `beta` per axis.
    pub input_gain: Vec<f64>,
    /// Poles per axis (rad/s), `[re, im]`.
    pub poles: Vec<PoleSet>,
    /// Continuous gains per axis (`m + 2` numbers in extended-state order).
    pub gains: Vec<Vec<f64>>,
    /// Bound (9) and worst cases.
    pub bound: ContinuousBound,
    /// Discrete design, when a sample time was given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub discrete: Option<DiscreteDesign>,
}

impl Design {
    /// Computes the design (see module docs).
    pub fn new(spec: &DesignSpec) -> Result<Self, DesignError> {
        check_ranges(spec)?;
        let input_gain = if spec.input_gain.len() == 1 && spec.axes > 1 {
            vec![spec.input_gain[0]; spec.axes]
        } else {
            spec.input_gain.clone()
        };
        let model = ExtendedModel::new(spec.axes, spec.order, input_gain)?;
        let n = model.axis_dim();
        let poles = spec.axis_poles()?;
        if !(spec.kappa.is_finite() && spec.kappa >= 0.0) {
            return Err(BoundError::Kappa { value: spec.kappa }.into());
        }
        let dim = model.state_dim();
        let q = match &spec.q {
            None => Mat::<f64>::identity(dim, dim),
            Some(rows) => q_matrix(rows, dim)?,
        };
        let gains: Vec<Vec<f64>> = poles.iter().map(chain_gains).collect();
        let alpha = poles
            .iter()
            .map(PoleSet::alpha)
            .fold(f64::INFINITY, f64::min);
        let blocks: Vec<Mat<f64>> = gains.iter().map(|l| axis_error_matrix(l)).collect();
        let block_refs: Vec<_> = blocks.iter().map(|b| b.as_ref()).collect();
        let q_blocks = paper_to_axis_blocks(q.as_ref(), spec.axes, n);
        let sol =
            solve_continuous_blocks(&block_refs, q_blocks.as_ref()).map_err(BoundError::from)?;
        let b_xi_norm = spectral_norm(model.b_xi().as_ref());
        let b9 = bound9_from_solution(&sol, q_blocks.as_ref(), b_xi_norm, spec.kappa, alpha)?;

        let mut worst: Vec<Vec<f64>> = Vec::with_capacity(spec.axes);
        let mut accuracy = 0.0_f64;
        for (a, (p, l)) in poles.iter().zip(&gains).enumerate() {
            // axes with the same poles share the computation
            if let Some(prev) = (0..a).find(|&b| poles[b] == *p) {
                let w = worst[prev].clone();
                worst.push(w);
                continue;
            }
            let (w, acc) = axis_worst_case(p, l, spec.kappa)?;
            worst.push(w);
            accuracy = accuracy.max(acc);
        }
        let bound = ContinuousBound {
            kappa: spec.kappa,
            lambda_max_p: b9.lambda_max_p,
            lambda_min_p: b9.lambda_min_p,
            lambda_min_q: b9.lambda_min_q,
            b_xi_norm: b9.b_xi_norm,
            alpha: b9.alpha,
            radius_lyapunov: b9.radius_lyapunov,
            radius_alpha: b9.radius_alpha,
            radius_ultimate: b9.radius_ultimate,
            radius_ultimate_log10: b9.radius_ultimate_log10,
            holds: b9.holds,
            component_worst_case: worst,
            component_worst_case_accuracy: accuracy,
            lyapunov: b9.lyapunov,
        };

        let discrete = match spec.sample_time {
            None => None,
            Some(t) => {
                let axes_d = observer_core::discrete::axes_discrete(&poles, t)
                    .map_err(crate::discrete::DiscretizeError::from)?;
                let inputs: Vec<AxisInput<'_>> = poles
                    .iter()
                    .zip(&axes_d)
                    .map(|(p, d)| AxisInput {
                        poles: p,
                        discrete: d,
                    })
                    .collect();
                let dbound = discrete_bound(&inputs, t, q.as_ref(), spec.kappa)?;
                Some(DiscreteDesign {
                    sample_time: t,
                    phi: observer_core::discrete::chain_phi_rows(n, t),
                    gamma: model
                        .input_gain()
                        .iter()
                        .map(|b| observer_core::discrete::zoh_gamma(*b, n, t))
                        .collect(),
                    gains: axes_d.iter().map(|d| d.gains.clone()).collect(),
                    predictor_gains: axes_d.iter().map(|d| d.predictor_gains.clone()).collect(),
                    poles_z: axes_d
                        .iter()
                        .map(|d| d.poles_z.iter().map(|z| [z.re, z.im]).collect())
                        .collect(),
                    bound: dbound,
                })
            }
        };
        Ok(Self {
            order: spec.order,
            axes: spec.axes,
            input_gain: model.input_gain().to_vec(),
            poles,
            gains,
            bound,
            discrete,
        })
    }

    /// The extended model this design is for (an error only for a hand-edited design).
    pub fn model(&self) -> Result<ExtendedModel, ModelError> {
        ExtendedModel::new(self.axes, self.order, self.input_gain.clone())
    }

    /// The numbers generated code is built from (`None` without a sample time): the same
    /// as [`observer_core::sampled::SampledDesign::new`] of the spec, bit for bit.
    pub fn sampled_design(&self) -> Option<observer_core::sampled::SampledDesign> {
        let d = self.discrete.as_ref()?;
        Some(observer_core::sampled::SampledDesign {
            order: self.order,
            axes: self.axes,
            input_gain: self.input_gain.clone(),
            poles: self.poles.clone(),
            gains: self.gains.clone(),
            sample_time: d.sample_time,
            phi: d.phi.clone(),
            gamma: d.gamma.clone(),
            discrete_gains: d.gains.clone(),
            predictor_gains: d.predictor_gains.clone(),
            poles_z: d.poles_z.clone(),
        })
    }

    /// The runtime discrete observer (requires a sample time in the spec).
    pub fn observer(&self) -> Result<DiscreteObserver, crate::observer::ObserverError> {
        let d = self
            .discrete
            .as_ref()
            .ok_or(crate::observer::ObserverError::NoSampleTime)?;
        DiscreteObserver::new(&d.gains, &self.input_gain, d.sample_time)
    }
}

/// Every input against its documented range ([`crate::limits`]), before any computation
/// ([`observer_core::spec::check_ranges`]).
fn check_ranges(spec: &DesignSpec) -> Result<(), DesignError> {
    Ok(observer_core::spec::check_ranges(spec)?)
}

fn q_matrix(rows: &[Vec<f64>], dim: usize) -> Result<Mat<f64>, DesignError> {
    let bad = |detail: String| DesignError::Q { n: dim, detail };
    if rows.len() != dim || rows.iter().any(|r| r.len() != dim) {
        return Err(bad(format!(
            "got {} rows of lengths {:?}",
            rows.len(),
            rows.iter().map(Vec::len).collect::<Vec<_>>()
        )));
    }
    let q = Mat::from_fn(dim, dim, |i, j| rows[i][j]);
    if !crate::dense::all_finite(q.as_ref()) {
        return Err(bad("it holds NaN or infinite entries".into()));
    }
    if crate::dense::asymmetry(q.as_ref()) > 1e-12 {
        return Err(bad("it is not symmetric".into()));
    }
    let eig = crate::dense::sym_eigenvalues(q.as_ref())
        .ok_or_else(|| bad("eigenvalues failed".into()))?;
    if !(eig[0] > 0.0) {
        return Err(bad(format!("its smallest eigenvalue is {}", eig[0])));
    }
    Ok(q)
}

/// Exact worst case `kappa ||h_j||_1` of every component of one axis, computed in the
/// time- and state-scaled coordinates of [`crate::model::scaled_axis_error_matrix`] and mapped back:
/// with `w = max |s_i|`, `A~ = w S A_bar S^-1`, `S = diag(w^(k-1))`, so
/// `||h_j||_1 = w^(j-n-1) ||h_bar_j||_1` (1-based `j`). Returns the values and their
/// relative accuracy.
pub fn axis_worst_case(
    poles: &PoleSet,
    gains: &[f64],
    kappa: f64,
) -> Result<(Vec<f64>, f64), L1Error> {
    let n = gains.len();
    let (a_bar, w) = crate::model::scaled_axis_error_matrix(poles, gains);
    let mut b = vec![0.0; n];
    b[n - 1] = 1.0;
    let r = impulse_l1(a_bar.as_ref(), &b)?;
    let vals = (0..n)
        .map(|j| kappa * r.values[j] * w.powi(j as i32 - n as i32))
        .collect();
    Ok((vals, r.relative_accuracy))
}
