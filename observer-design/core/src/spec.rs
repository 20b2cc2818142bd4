//! What to design ([`DesignSpec`]), and every input against its documented range
//! ([`check_ranges`], the ranges of [`crate::limits`]) before any computation.

use crate::limits::{self, RangeError};
use crate::poles::{PoleError, PoleSet};
use serde::{Deserialize, Serialize};

/// Errors of a spec, found before any computation.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// An input outside its documented range ([`crate::limits`]).
    #[error(transparent)]
    Range(#[from] RangeError),
    /// Poles.
    #[error(transparent)]
    Poles(#[from] PoleError),
    /// Neither or both of bandwidth and poles.
    #[error("give exactly one of bandwidth or poles")]
    PoleSpec,
    /// Per-axis pole lists do not match the axes.
    #[error("{got} pole lists given for {axes} axes: give one list, or one per axis")]
    PoleListCount {
        /// axes
        axes: usize,
        /// lists
        got: usize,
    },
    /// Wrong number of input gains.
    #[error("{got} input gains given for {axes} axes: give one per axis")]
    InputGainCount {
        /// axes
        axes: usize,
        /// gains given
        got: usize,
    },
}

/// What to design. `input_gain` has one entry per axis, or a single entry for all axes.
///
/// ```
/// use observer_core::{poles::PoleSet, spec::{check_ranges, DesignSpec}};
/// // one axis of a 2 kg carriage: m = 3, explicit poles, sampled at 5 kHz
/// let spec = DesignSpec {
///     order: 3,
///     axes: 1,
///     poles: Some(vec![PoleSet::parse_list("-200,-250,-300+40i,-300-40i,-350").unwrap()]),
///     input_gain: vec![0.5],
///     sample_time: Some(2e-4),
///     ..DesignSpec::default()
/// };
/// assert!(check_ranges(&spec).is_ok());
/// // a spec out of range is an error naming the rule, not a panic
/// let bad = DesignSpec { order: 0, ..spec };
/// assert!(check_ranges(&bad).unwrap_err().to_string().contains("order"));
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    /// Disturbance model order `m >= 1`.
    pub order: usize,
    /// Number of axes `n >= 1`.
    pub axes: usize,
    /// Bandwidth `w_o` in rad/s: all `m + 2` poles of every axis at `-w_o`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bandwidth: Option<f64>,
    /// Explicit poles (rad/s): one list for all axes, or one list per axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poles: Option<Vec<PoleSet>>,
    /// Input gains `beta` (1/kg for a stage axis).
    pub input_gain: Vec<f64>,
    /// Bound on `|xi^(m)|` (units of xi per s^m).
    #[serde(default = "one")]
    pub kappa: f64,
    /// Weight `Q` of the Lyapunov equation (default: identity), row-major rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q: Option<Vec<Vec<f64>>>,
    /// Sample time in seconds for the discrete design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_time: Option<f64>,
}

fn one() -> f64 {
    1.0
}

impl Default for DesignSpec {
    fn default() -> Self {
        Self {
            order: 5,
            axes: 3,
            bandwidth: None,
            poles: None,
            input_gain: vec![1.0],
            kappa: 1.0,
            q: None,
            sample_time: None,
        }
    }
}

impl DesignSpec {
    /// The paper's stage observer (Section V): `m = 5` for the axes x, y and phi, every pole
    /// at `-w_o = -300` rad/s, sampled at 10 kHz, input gains `beta = 1/M` of the 8 kg mover
    /// and its 0.1 kg m^2 inertia.
    ///
    /// ```
    /// let spec = observer_core::spec::DesignSpec::paper();
    /// assert_eq!((spec.order, spec.axes, spec.sample_time), (5, 3, Some(1e-4)));
    /// ```
    pub fn paper() -> Self {
        Self {
            order: 5,
            axes: 3,
            bandwidth: Some(300.0),
            input_gain: vec![0.125, 0.125, 10.0],
            sample_time: Some(1e-4),
            ..Self::default()
        }
    }
}

/// Every input against its documented range ([`crate::limits`]), before any computation.
pub fn check_ranges(spec: &DesignSpec) -> Result<(), SpecError> {
    limits::check_order(spec.order)?;
    limits::check_axes(spec.axes)?;
    for &b in &spec.input_gain {
        limits::check_input_gain(b)?;
    }
    limits::check_kappa(spec.kappa)?;
    let n = spec.order + 2;
    let sets: Vec<PoleSet> = match (&spec.bandwidth, &spec.poles) {
        (Some(w), None) => {
            limits::check_bandwidth(*w)?;
            vec![PoleSet::bandwidth(n, *w)?]
        }
        (None, Some(lists)) => {
            for p in lists {
                limits::check_poles(p)?;
            }
            lists.clone()
        }
        _ => return Err(SpecError::PoleSpec),
    };
    if let Some(t) = spec.sample_time {
        for p in &sets {
            limits::check_sampled_cost(p, t)?;
        }
    }
    Ok(())
}

impl DesignSpec {
    /// The input gain of every axis (one given for all, or one per axis).
    pub fn axis_input_gains(&self) -> Result<Vec<f64>, SpecError> {
        match self.input_gain.len() {
            1 => Ok(vec![self.input_gain[0]; self.axes]),
            k if k == self.axes => Ok(self.input_gain.clone()),
            got => Err(SpecError::InputGainCount {
                axes: self.axes,
                got,
            }),
        }
    }

    /// The pole set of every axis, each of `m + 2` poles.
    pub fn axis_poles(&self) -> Result<Vec<PoleSet>, SpecError> {
        let n = self.order + 2;
        let poles: Vec<PoleSet> = match (&self.bandwidth, &self.poles) {
            (Some(w), None) => vec![PoleSet::bandwidth(n, *w)?; self.axes],
            (None, Some(lists)) if lists.len() == 1 => vec![lists[0].clone(); self.axes],
            (None, Some(lists)) if lists.len() == self.axes => lists.clone(),
            (None, Some(lists)) => {
                return Err(SpecError::PoleListCount {
                    axes: self.axes,
                    got: lists.len(),
                })
            }
            _ => return Err(SpecError::PoleSpec),
        };
        for p in &poles {
            if p.len() != n {
                return Err(PoleError::Count {
                    expected: n,
                    got: p.len(),
                }
                .into());
            }
        }
        Ok(poles)
    }
}
