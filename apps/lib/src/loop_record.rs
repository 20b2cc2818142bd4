//! What a closed-loop run records: every [`Sample`], the per-axis [`AxisSummary`], the
//! run's [`Summary`] and its [`RunStatus`].

use crate::control::ControllerKind;
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};

/// One logged sample (Fig. 5's signals, per axis x, y, phi).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// time (s)
    pub t: f64,
    /// true position
    pub q: [f64; 3],
    /// reference position
    pub q_ref: [f64; 3],
    /// true velocity
    pub qd: [f64; 3],
    /// reference velocity
    pub qd_ref: [f64; 3],
    /// true acceleration
    pub qdd: [f64; 3],
    /// reference acceleration
    pub qdd_ref: [f64; 3],
    /// commanded (saturated) generalized force
    pub tau_r: [f64; 3],
    /// applied generalized force (after the commutation law)
    pub tau_applied: [f64; 3],
    /// true lumped disturbance averaged over the hold interval `[t, t + T]`:
    /// `(q'(t + T) - q'(t)) / T - M^-1 tau_applied` (the continuous-time law: the applied
    /// force averaged over the interval's RK4 stages)
    pub f: [f64; 3],
    /// the disturbance estimate law (10) used for that interval (see [`crate::control::Compensation`])
    pub f_hat: [f64; 3],
    /// velocity estimate
    pub qd_hat: [f64; 3],
    /// measured position
    pub y: [f64; 3],
    /// a current limit was active
    pub saturated: bool,
}

/// Metrics of one axis over the evaluation window.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AxisSummary {
    /// RMS tracking error `q - q^r` over the evaluation window (from the configuration's
    /// `settle` time to the end)
    pub rms_error: f64,
    /// largest `|q - q^r|` over the evaluation window
    pub max_error: f64,
    /// largest `|q - q^r|` over the whole run, the start included (the initial peaking)
    #[serde(default)]
    pub max_error_whole_run: f64,
    /// largest `|tau^r|` over the whole run
    pub peak_force: f64,
    /// largest velocity estimation error
    pub max_velocity_error: f64,
    /// largest disturbance estimation error `|f - f_hat|` of the interval averages (see
    /// [`Sample`])
    pub max_disturbance_error: f64,
}

/// Result of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// scenario
    pub scenario: Scenario,
    /// controller
    pub controller: ControllerKind,
    /// per axis: x, y, phi
    pub x: AxisSummary,
    /// y axis
    pub y: AxisSummary,
    /// yaw axis
    pub phi: AxisSummary,
    /// whether the run diverged
    pub diverged: bool,
    /// why it stopped early, if it did
    pub message: Option<String>,
    /// samples simulated
    pub samples: usize,
    /// samples with an active current limit
    pub saturated_samples: usize,
    /// the discrete GESO ran as compile-time generated code (`observers::PaperGeso`)
    #[serde(default)]
    pub generated_observer: bool,
    /// the tracking error of some axis grew over the last 30 % of the run (see
    /// [`RunStatus::Unstable`])
    #[serde(default)]
    pub growing: bool,
}

/// How a run ended, as reported in summaries and sweep tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// finished, the current limit active in at most [`SATURATION_LIMIT`] of the samples
    Ok,
    /// finished, but the current limit was active in more than [`SATURATION_LIMIT`] of the
    /// samples: a force-limited run or a saturated limit cycle, not a tracking result
    Saturated,
    /// finished unsaturated, but the tracking error of an axis grows: its peak rises from
    /// each of the last three tenths of the run to the next, by [`GROWTH_FACTOR`] or more in
    /// all, to above its peak over the first seven tenths and above [`GROWTH_FLOOR`] sensor
    /// steps. An unstable loop that has not reached the current limit or 1 m yet; its errors
    /// are not a tracking result. (An error that returns to a steady offset after a
    /// motion, as PD+FF's does after the circle, rises at the end but sets no new peak.)
    Unstable,
    /// stopped early (see `message`): its errors are not a tracking result
    Diverged,
}

/// Growth of the error peak over the last three tenths of a run that marks it
/// [`RunStatus::Unstable`]: an exponentially growing mode, not the decay of a transient.
pub const GROWTH_FACTOR: f64 = 1.5;

/// The error peak, in sensor steps, below which growth is not reported: at the encoder's
/// resolution the error is quantization noise.
pub const GROWTH_FLOOR: f64 = 4.0;

/// The largest share of saturated samples of a run reported as [`RunStatus::Ok`].
pub const SATURATION_LIMIT: f64 = 0.01;

impl Summary {
    /// How the run ended (see [`RunStatus`]).
    pub fn status(&self) -> RunStatus {
        status_of(
            self.diverged,
            self.saturated_samples,
            self.samples,
            self.growing,
        )
    }
}

/// The [`RunStatus`] of a run that stopped early or not, with so many saturated samples of
/// all its samples, and whose error grows or not.
pub fn status_of(
    diverged: bool,
    saturated_samples: usize,
    samples: usize,
    growing: bool,
) -> RunStatus {
    if diverged {
        RunStatus::Diverged
    } else if saturated_samples as f64 > SATURATION_LIMIT * samples.max(1) as f64 {
        RunStatus::Saturated
    } else if growing {
        RunStatus::Unstable
    } else {
        RunStatus::Ok
    }
}
