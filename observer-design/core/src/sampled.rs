//! The sampled design of the chain observer: exactly the numbers generated code is built
//! from (per axis the poles, the continuous gains, `Phi`, `Gamma`, the current and predictor
//! gains and the `z` poles), without the bounds. `observer-design`'s `Design::new` computes
//! the same numbers with the same functions ([`crate::discrete`]), so the two agree bit for
//! bit; the bounds (Lyapunov, worst cases) need its linear-algebra stack and are not here.
//!
//! ```
//! use observer_core::{sampled::SampledDesign, spec::DesignSpec};
//! let d = SampledDesign::new(&DesignSpec::paper()).unwrap();
//! assert_eq!(d.gains[0][0], 7.0 * 300.0); // C(7,1) w_o
//! assert_eq!(d.phi[0][1], 1e-4);          // T
//! assert!((d.poles_z[0][0][0] - (-0.03f64).exp()).abs() < 1e-15);
//! ```

use crate::discrete::{axes_discrete, chain_phi_rows, zoh_gamma, DiscretizeError};
use crate::placement::chain_gains;
use crate::poles::PoleSet;
use crate::spec::{check_ranges, DesignSpec, SpecError};

/// Errors of a sampled design.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampledError {
    /// The spec is out of range or inconsistent.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// No sample time: generated code is discrete-time.
    #[error("the design has no sample time; the generated observer is discrete-time")]
    NoSampleTime,
    /// Discretization.
    #[error(transparent)]
    Discretize(#[from] DiscretizeError),
}

/// A sampled chain observer (see module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SampledDesign {
    /// `m`
    pub order: usize,
    /// number of axes
    pub axes: usize,
    /// `beta` per axis
    pub input_gain: Vec<f64>,
    /// poles per axis (rad/s)
    pub poles: Vec<PoleSet>,
    /// continuous gains per axis (`m + 2` numbers in extended-state order)
    pub gains: Vec<Vec<f64>>,
    /// sample time `T` (s)
    pub sample_time: f64,
    /// `Phi = e^(N T)` of one axis, rows
    pub phi: Vec<Vec<f64>>,
    /// `Gamma` per axis
    pub gamma: Vec<Vec<f64>>,
    /// current-observer gains `L_c` per axis
    pub discrete_gains: Vec<Vec<f64>>,
    /// predictor gains `L_p = Phi L_c` per axis
    pub predictor_gains: Vec<Vec<f64>>,
    /// `z = e^(sT)` per axis, `[re, im]`
    pub poles_z: Vec<Vec<[f64; 2]>>,
}

impl SampledDesign {
    /// Checks `spec` against its ranges and computes the sampled design.
    pub fn new(spec: &DesignSpec) -> Result<Self, SampledError> {
        check_ranges(spec)?;
        let input_gain = spec.axis_input_gains()?;
        let poles = spec.axis_poles()?;
        let t = spec.sample_time.ok_or(SampledError::NoSampleTime)?;
        let n = spec.order + 2;
        let axes_d = axes_discrete(&poles, t)?;
        Ok(Self {
            order: spec.order,
            axes: spec.axes,
            gains: poles.iter().map(chain_gains).collect(),
            sample_time: t,
            phi: chain_phi_rows(n, t),
            gamma: input_gain.iter().map(|b| zoh_gamma(*b, n, t)).collect(),
            discrete_gains: axes_d.iter().map(|d| d.gains.clone()).collect(),
            predictor_gains: axes_d.iter().map(|d| d.predictor_gains.clone()).collect(),
            poles_z: axes_d
                .iter()
                .map(|d| d.poles_z.iter().map(|z| [z.re, z.im]).collect())
                .collect(),
            input_gain,
            poles,
        })
    }

    /// The largest pole modulus over the axes (rad/s).
    pub fn max_modulus(&self) -> f64 {
        self.poles
            .iter()
            .map(PoleSet::max_modulus)
            .fold(0.0_f64, f64::max)
    }
}
