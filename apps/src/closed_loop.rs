//! The sampled-data closed loop: the controller and a discrete GESO at `T_s`, the stage by
//! RK4 substeps with the input held, the sensor, and a log of every signal of Fig. 5.
//!
//! Per sample `k` (the current-observer order of `observer_design::discrete`):
//!
//! 1. `y[k]` from the sensor (quantization, noise, delay as configured);
//! 2. `observer.correct(y[k])`;
//! 3. `tau^r[k]` from law (10) (or PD+FF) with the estimates, saturated;
//! 4. the commutation law allocates it; the generalized force it achieves is the *applied*
//!    input, and `observer.predict(applied)` uses it;
//! 5. the stage advances `T_s` in `substeps` RK4 steps.
//!
//! Law (10) subtracts the disturbance estimate of [`Compensation`]: by default the average
//! over the coming hold interval from the GESO's derivative estimates, or `xi^[k]` held
//! (`Compensation::Hold`). The true lumped disturbance of the paper, `f = q'' - M^-1 tau`
//! (what `xi` stands for), is logged as the interval average the held force meets,
//! `f[k] = (q'(t_k + T) - q'(t_k)) / T - M^-1 tau_applied[k]` (for the continuous-time law,
//! the applied force averaged over the RK4 stages), beside the estimate the law used for
//! that interval. A run whose state leaves 1 m (or 1 rad) or turns non-finite
//! stops at that sample with `diverged = true`; everything logged so far stays valid.
//!
//! ```
//! use geso::closed_loop::{run, ClosedLoopConfig};
//! use geso::control::ControllerKind;
//! let mut cfg = ClosedLoopConfig::default();
//! cfg.duration = Some(0.05);
//! let summary = run(&cfg, |_| {}).unwrap();
//! assert!(!summary.diverged);
//! ```

use crate::control::TrackingLaw;
use crate::control::{Compensation, ControllerKind, LawGains};
use crate::observers::{ContinuousObserver, ObserverKind};
use crate::plant::Plant;
use crate::sampled_loop::{drive, leaves_range, Metrics, Outcome, SampledObserver};
use crate::scenario::Scenario;
use observer_design::model::ExtendedModel;
use observer_design::{DesignError, PoleSet};
use serde::{Deserialize, Serialize};
use stage_model::params::StageParams;
use stage_model::stage::{Stage, State};
use stage_model::trajectory::Trajectory;

/// Errors that stop a run before it starts or inside the actuator chain.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The observer design failed.
    #[error("observer design: {0}")]
    Design(#[from] observer_design::DesignError),
    /// The runtime observer could not be built.
    #[error("observer: {0}")]
    Observer(#[from] observer_design::observer::ObserverError),
    /// The GPI+ or continuous observer could not be built.
    #[error("observer: {0}")]
    ObserverDesign(String),
    /// The stage parameters are invalid.
    #[error(transparent)]
    Params(#[from] stage_model::params::ParamError),
    /// A configuration value is outside its documented range ([`check`]).
    #[error(transparent)]
    Range(#[from] RangeViolation),
}

/// Everything a closed-loop run needs.
#[derive(Clone, Debug)]
pub struct ClosedLoopConfig {
    /// reference scenario
    pub scenario: Scenario,
    /// control law
    pub controller: ControllerKind,
    /// observer implementation
    pub observer: ObserverKind,
    /// controller sample time (s)
    pub sample_time: f64,
    /// RK4 substeps per sample; [`default_substeps`] gives the converged default of an
    /// observer (1 for the default discrete one)
    pub substeps: u32,
    /// observer order m
    pub order: usize,
    /// observer bandwidth (rad/s)
    pub bandwidth: f64,
    /// smooth clutch time of the disturbance compensation (s), 0 = off
    pub clutch_time: f64,
    /// start of the evaluation window (s): the initial transient is excluded (default 0.1;
    /// a window that starts at or after the run's end holds no sample, its errors are 0)
    pub settle: f64,
    /// time lead of the acceleration feed-forward (s); default `T_s / 2`, where the held
    /// force acts on average
    pub feedforward_lead: f64,
    /// which disturbance estimate the sampled law subtracts over the hold interval
    pub compensation: Compensation,
    /// the law sampled at `sample_time` with the force held (the default), or evaluated
    /// continuously inside the RK4 stages (needs `ObserverKind::Continuous`)
    pub timing: ControlTiming,
    /// simulated time (s); `None` = the scenario's
    pub duration: Option<f64>,
    /// true initial pose of the mover; `None` (the default) starts it at rest at the
    /// reference's start pose `q^r(0)`. The observer starts as [`ObserverStart`] says, so a
    /// pose away from the reference's start produces the initial peaking of Fig. 5
    pub initial_pose: Option<[f64; 3]>,
    /// where the observer's position estimates start (velocity and disturbance estimates
    /// start at zero)
    pub observer_start: ObserverStart,
    /// the tracking law's gains (default: the paper's, `w0 = 4 pi`, `zeta = 0.7`)
    pub law: LawGains,
    /// explicit current-observer gains `L_c` per axis (`m + 2` each, from a design file,
    /// `observer_design::Design::discrete`); `None` = the bandwidth design of `order` and
    /// `bandwidth`. Only for the discrete observer
    pub observer_gains: Option<Vec<Vec<f64>>>,
    /// run the compile-time generated observer (`observers::PaperGeso`) when the design
    /// equals its design (the default); `false` forces the runtime observer
    pub generated_observer: bool,
    /// the plant
    pub params: StageParams,
    /// set by another thread to stop the run at the next sample (it ends `diverged` with
    /// the message [`INTERRUPTED`] and the samples so far): Python's Ctrl-C
    pub interrupt: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// The fewest RK4 substeps per 100 us sample that are converged over the paper run (the
/// positions within 1 % of the 2.44 nm encoder step of a 16-substep run; a test pins it):
/// 1 where the stage integrates itself ([`stage_model::stage::Stage::advance`] weighs the
/// current loops' decay exactly), 2 for the plain joint RK4 of plant and continuous observer
/// ([`ObserverKind::Continuous`]) when the current lag is on, whose transients plain RK4
/// samples at the stage times.
pub fn default_substeps(observer: ObserverKind, current_lag: bool) -> u32 {
    if observer == ObserverKind::Continuous && current_lag {
        2
    } else {
        1
    }
}

impl Default for ClosedLoopConfig {
    fn default() -> Self {
        Self {
            scenario: Scenario::Paper,
            controller: ControllerKind::Geso,
            observer: ObserverKind::Discrete,
            sample_time: 1e-4,
            substeps: 1,
            order: 5,
            bandwidth: 300.0,
            clutch_time: 0.0,
            settle: 0.1,
            feedforward_lead: 0.5e-4,
            compensation: Compensation::Interval,
            timing: ControlTiming::Sampled,
            duration: None,
            initial_pose: None,
            observer_start: ObserverStart::Reference,
            law: LawGains::paper(),
            observer_gains: None,
            generated_observer: true,
            params: StageParams::default(),
            interrupt: None,
        }
    }
}

impl ClosedLoopConfig {
    /// Whether the caller asked the run to stop ([`ClosedLoopConfig::interrupt`]).
    pub fn interrupted(&self) -> bool {
        self.interrupt
            .as_ref()
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// The message of a run stopped by [`ClosedLoopConfig::interrupt`].
pub const INTERRUPTED: &str = "interrupted";

/// Where the observer's position estimates start; its velocity and disturbance estimates
/// start at zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObserverStart {
    /// at the reference's start pose `q^r(0)` (the default): where the mover starts unless
    /// [`ClosedLoopConfig::initial_pose`] puts it elsewhere, which then shows the
    /// observer's initial peaking (Fig. 5)
    #[default]
    Reference,
    /// at the first measurement `y[0]`: the estimate is within a sensor step of the mover
    /// wherever it starts, and there is no initial peaking
    Measurement,
}

/// When the control law is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlTiming {
    /// at every sample, the force held over the sample (a digital controller)
    #[default]
    Sampled,
    /// at every RK4 stage, from the continuous observer's state: the continuous-time loop
    /// of the paper (the samples only log it)
    Continuous,
}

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
    /// the disturbance estimate law (10) used for that interval (see [`Compensation`])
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

/// The most RK4 steps (samples times substeps) one run may take.
pub const MAX_RK4_STEPS: f64 = 6e5;

/// The most RK4 steps all the runs of one command may take together (`geso simulate`: the
/// run, PD+FF beside it, the eps runs of Fig. 3 and the clutched run; `geso sweep`: one run
/// per value): at about 1.6 us per step in the costliest runs (order 12, saturated in every
/// sample, the trace written) a command stays within 5 s of CPU on a 2-core machine
/// (`scripts/cost-table.sh`).
pub const MAX_COMMAND_RK4_STEPS: f64 = 2.52e6;

/// The RK4 steps of one run: its samples (`duration / T`, rounded up) times its substeps.
pub fn rk4_steps(cfg: &ClosedLoopConfig) -> f64 {
    let duration = cfg.duration.unwrap_or_else(|| cfg.scenario.trajectory().1);
    (duration / cfg.sample_time).ceil() * f64::from(cfg.substeps)
}

/// Checks that the runs `configs` of one command take at most [`MAX_COMMAND_RK4_STEPS`]
/// RK4 steps together (each run's own limit is [`check`]'s).
pub fn check_command_budget<'a>(
    configs: impl IntoIterator<Item = &'a ClosedLoopConfig>,
) -> Result<(), RangeViolation> {
    let (mut steps, mut runs) = (0.0, 0usize);
    for c in configs {
        steps += rk4_steps(c);
        runs += 1;
    }
    if steps <= MAX_COMMAND_RK4_STEPS {
        return Ok(());
    }
    Err(RangeViolation {
        key: "sample_time",
        rule: format!(
            "the command's {runs} runs would take {steps:.0} RK4 steps in all, more than the limit {MAX_COMMAND_RK4_STEPS:e} (5 s of CPU): sample slower, take fewer substeps or fewer values"
        ),
    })
}

/// A configuration value outside its documented range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{key}: {rule}")]
pub struct RangeViolation {
    /// the [`ClosedLoopConfig`] field
    pub key: &'static str,
    /// the rule it breaks, with the range
    pub rule: String,
}

/// Checks a configuration against its documented ranges before anything runs: the
/// observer's order, bandwidth and sample time (`observer_design::limits`, with
/// `max|s| T <= 10`), 1..=256 substeps, at most [`MAX_RK4_STEPS`] RK4 steps in the run, a
/// duration in (0, 100] s, a clutch time in [0, 10] s, an initial pose within 0.05 (m, m,
/// rad), a settle time in [0, 100] s (a window that starts at or after the run's end holds
/// no sample: its errors are 0; the command line refuses it) and a feed-forward lead in [0, T]. [`run`] calls
/// it; the stage parameters check themselves ([`StageParams::validate`]). Law gains
/// `k_p` in (0, 1e12] 1/s^2 and `k_d` in [0, 1e6] 1/s; explicit observer gains: `m + 2`
/// finite numbers per axis, three axes, the discrete observer only.
pub fn check(cfg: &ClosedLoopConfig) -> Result<(), RangeViolation> {
    let duration = cfg.duration.unwrap_or_else(|| cfg.scenario.trajectory().1);
    check_with(cfg, duration, 0.05, 3)
}

/// [`check`] for a run of `duration` seconds (before the default is taken) around a plant of
/// `axes` axes whose initial position may reach `pose_limit` (m or rad).
pub fn check_with(
    cfg: &ClosedLoopConfig,
    duration: f64,
    pose_limit: f64,
    axes: usize,
) -> Result<(), RangeViolation> {
    use observer_design::limits;
    let bad = |key: &'static str, rule: String| Err(RangeViolation { key, rule });
    let range =
        |key: &'static str| move |e: limits::RangeError| RangeViolation { key, rule: e.rule };
    limits::check_order(cfg.order).map_err(range("order"))?;
    limits::check_bandwidth(cfg.bandwidth).map_err(range("bandwidth"))?;
    let n = cfg.order + 2 + usize::from(cfg.observer == ObserverKind::GpiPlus);
    let poles = PoleSet::bandwidth(n, cfg.bandwidth).map_err(|e| RangeViolation {
        key: "bandwidth",
        rule: e.to_string(),
    })?;
    limits::check_sampled(&poles, cfg.sample_time).map_err(range("sample_time"))?;
    if !(1..=256).contains(&cfg.substeps) {
        return bad("substeps", "must be an integer in 1..=256".into());
    }
    if !(duration > 0.0 && duration <= 100.0) {
        return bad(
            "duration",
            format!("{}: must be in (0, 100] s", limits::num(duration)),
        );
    }
    let steps = (duration / cfg.sample_time).ceil() * f64::from(cfg.substeps);
    if !(steps <= MAX_RK4_STEPS) {
        return bad(
            if cfg.substeps > 4 { "substeps" } else { "sample_time" },
            format!(
                "the run would take {steps:.3e} RK4 steps ({duration} s / T times the substeps), more than the limit {MAX_RK4_STEPS:e}: sample slower or take fewer substeps"
            ),
        );
    }
    if !(cfg.clutch_time >= 0.0 && cfg.clutch_time <= 10.0) {
        return bad("clutch_time", "must be in [0, 10] s".into());
    }
    if !cfg
        .initial_pose
        .is_none_or(|p| p.iter().all(|x| x.abs() <= pose_limit))
    {
        return bad(
            "initial_pose",
            format!("each entry must be in [-{pose_limit}, {pose_limit}] (m or rad)"),
        );
    }
    let gains_ok = cfg.law.kp.iter().all(|k| *k > 0.0 && *k <= 1e12)
        && cfg.law.kd.iter().all(|k| *k >= 0.0 && *k <= 1e6);
    if !gains_ok {
        return bad(
            "law",
            format!(
                "kp {:?}, kd {:?}: each kp must be in (0, 1e12] 1/s^2 and each kd in [0, 1e6] 1/s",
                cfg.law.kp, cfg.law.kd
            ),
        );
    }
    if let Some(g) = &cfg.observer_gains {
        if cfg.observer != ObserverKind::Discrete {
            return bad(
                "observer_gains",
                "explicit observer gains are for the discrete observer (observer = discrete)"
                    .into(),
            );
        }
        let shape = g.len() == axes
            && g.iter()
                .all(|l| l.len() == cfg.order + 2 && l.iter().all(|v| v.is_finite()));
        if !shape {
            return bad(
                "observer_gains",
                format!(
                    "need {axes} axes of m + 2 = {} finite gains each, got {:?} gains per axis",
                    cfg.order + 2,
                    g.iter().map(Vec::len).collect::<Vec<_>>()
                ),
            );
        }
    }
    if !(cfg.settle >= 0.0 && cfg.settle <= 100.0) {
        return bad("settle", "must be in [0, 100] s".into());
    }
    if cfg.timing == ControlTiming::Continuous && cfg.observer != ObserverKind::Continuous {
        return bad(
            "timing",
            "a continuous-time law needs the continuous-time observer (observer = continuous)"
                .into(),
        );
    }
    if !(cfg.feedforward_lead >= 0.0 && cfg.feedforward_lead <= cfg.sample_time) {
        return bad("feedforward_lead", "must be in [0, sample_time] s".into());
    }
    Ok(())
}

/// RK4 over the joint state of plant and continuous observer, buffers allocated once.
struct Joint {
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
}

impl Joint {
    fn new(n: usize) -> Self {
        Self {
            k: std::array::from_fn(|_| vec![0.0; n]),
            tmp: vec![0.0; n],
        }
    }

    /// Advances plant and observer over `span` in `substeps` RK4 steps; the observer sees
    /// the quantized position `y(t)` at every stage. The input is the held `u`, or, with a
    /// continuous-time `law`, the force it commands at every RK stage (from the stage's time,
    /// plant state and observer state; it also sets the plant's current references).
    #[allow(clippy::too_many_arguments)]
    fn advance(
        &mut self,
        stage: &mut Stage,
        obs: &mut ContinuousObserver,
        u: [f64; 3],
        span: f64,
        substeps: u32,
        res: [f64; 3],
        mut law: Option<&mut ContinuousLaw<'_>>,
    ) -> Result<[f64; 3], String> {
        stage.refresh_angle_base();
        let quant = |x: &stage_model::stage::State| -> [f64; 3] {
            std::array::from_fn(|a| (x[a] / res[a]).round() * res[a])
        };
        let h = span / substeps as f64;
        let mut xp = *stage.state();
        let mut t = stage.time();
        let mut input = |stage: &mut Stage, t: f64, x: &mut State, o: &[f64]| match &mut law {
            Some(f) => f(stage, t, x, o),
            None => Ok(u),
        };
        // the RK4-weighted average of the input over the span (the held u when there is no
        // law): what the plant's velocity change over the span integrates
        let mut mean = [0.0; 3];
        for _ in 0..substeps {
            let u1 = input(stage, t, &mut xp, &obs.x)?;
            let k1p = stage.rhs_fast(t, &xp);
            obs.derivative(&obs.x, quant(&xp), u1, &mut self.k[0]);
            let mut x2 = xp + k1p * (0.5 * h);
            for (o, (x, k)) in self.tmp.iter_mut().zip(obs.x.iter().zip(&self.k[0])) {
                *o = x + 0.5 * h * k;
            }
            let u2 = input(stage, t + 0.5 * h, &mut x2, &self.tmp)?;
            let k2p = stage.rhs_fast(t + 0.5 * h, &x2);
            obs.derivative(&self.tmp, quant(&x2), u2, &mut self.k[1]);
            let mut x3 = xp + k2p * (0.5 * h);
            for (o, (x, k)) in self.tmp.iter_mut().zip(obs.x.iter().zip(&self.k[1])) {
                *o = x + 0.5 * h * k;
            }
            let u3 = input(stage, t + 0.5 * h, &mut x3, &self.tmp)?;
            let k3p = stage.rhs_fast(t + 0.5 * h, &x3);
            obs.derivative(&self.tmp, quant(&x3), u3, &mut self.k[2]);
            let mut x4 = xp + k3p * h;
            for (o, (x, k)) in self.tmp.iter_mut().zip(obs.x.iter().zip(&self.k[2])) {
                *o = x + h * k;
            }
            let u4 = input(stage, t + h, &mut x4, &self.tmp)?;
            let k4p = stage.rhs_fast(t + h, &x4);
            obs.derivative(&self.tmp, quant(&x4), u4, &mut self.k[3]);
            for a in 0..3 {
                mean[a] += (u1[a] + 2.0 * (u2[a] + u3[a]) + u4[a]) / (6.0 * substeps as f64);
            }
            xp += (k1p + (k2p + k3p) * 2.0 + k4p) * (h / 6.0);
            for i in 0..obs.x.len() {
                obs.x[i] +=
                    h / 6.0 * (self.k[0][i] + 2.0 * (self.k[1][i] + self.k[2][i]) + self.k[3][i]);
            }
            t += h;
        }
        stage.set_state(xp, t);
        Ok(mean)
    }
}

/// A continuous-time control law inside the RK4 stages: `(stage, t, plant state, observer
/// state) -> applied generalized force`. It commands the stage (current references) and,
/// with the current lag off, writes the new currents into the plant state it is given.
type ContinuousLaw<'a> =
    dyn FnMut(&mut Stage, f64, &mut State, &[f64]) -> Result<[f64; 3], String> + 'a;

/// Runs the closed loop around the built-in stage, handing every sample to `on_sample`: the
/// sampled observers through [`crate::sampled_loop`] (the stage is a
/// [`crate::plant::Plant`]), the continuous-time observer integrated jointly with the stage.
pub fn run(cfg: &ClosedLoopConfig, on_sample: impl FnMut(&Sample)) -> Result<Summary, SimError> {
    check(cfg)?;
    let mut stage = Stage::new(cfg.params.clone())?;
    let mass = Plant::nominal_mass(&stage);
    let beta = mass.map(|m| 1.0 / m);
    ExtendedModel::new(3, cfg.order, beta.to_vec()).map_err(DesignError::from)?;
    let (traj, scenario_duration) = cfg.scenario.trajectory();
    let duration = cfg.duration.unwrap_or(scenario_duration);
    let steps = (duration / cfg.sample_time).round() as usize;
    let start = traj.motion(0.0)[0];
    stage.set_motion(cfg.initial_pose.unwrap_or(start), [0.0; 3]);
    let law = cfg.law.tracking_law(
        cfg.controller,
        mass,
        crate::plant::stage::force_limit(&stage),
        cfg.clutch_time,
    );
    let (outcome, generated) = if cfg.observer == ObserverKind::Continuous {
        let outcome = run_continuous(
            &mut stage,
            traj.as_ref(),
            cfg,
            steps,
            start,
            &law,
            beta,
            on_sample,
        )?;
        (outcome, false)
    } else {
        let mut observer = SampledObserver::for_config(cfg, 3, &beta)?;
        if cfg.observer_start == ObserverStart::Reference {
            observer.start_at(start);
        }
        let outcome = drive(
            &mut stage,
            traj.as_ref(),
            cfg,
            steps,
            &mut observer,
            &law,
            on_sample,
        );
        (outcome, observer.is_generated())
    };
    let [x, y, phi] = outcome.axes;
    Ok(Summary {
        scenario: cfg.scenario,
        controller: cfg.controller,
        x,
        y,
        phi,
        diverged: outcome.diverged,
        message: outcome.message,
        samples: outcome.samples,
        saturated_samples: outcome.saturated_samples,
        generated_observer: generated,
        growing: outcome.growing,
    })
}

/// The loop with the continuous-time observer (7), integrated with the stage by the joint
/// RK4 of [`Joint`]; the law sampled (force held) or continuous (inside the RK4 stages).
#[allow(clippy::too_many_arguments)]
fn run_continuous(
    stage: &mut Stage,
    traj: &dyn Trajectory,
    cfg: &ClosedLoopConfig,
    steps: usize,
    start: [f64; 3],
    law: &TrackingLaw,
    beta: [f64; 3],
    mut on_sample: impl FnMut(&Sample),
) -> Result<Outcome, SimError> {
    let mut c = ContinuousObserver::new(cfg.order, cfg.bandwidth, &beta)
        .map_err(|e| SimError::ObserverDesign(e.to_string()))?;
    if cfg.observer_start == ObserverStart::Reference {
        c.start_at(start);
    }
    let mut joint = Joint::new(c.x.len());
    let res = Plant::resolution(stage);
    let mass = Plant::nominal_mass(stage);
    let mut metrics = Metrics::new(3, steps, cfg.settle);
    let mut diverged = false;
    let mut message = None;
    let (m, ts, comp) = (cfg.order, cfg.sample_time, cfg.compensation);
    let continuous_law = cfg.timing == ControlTiming::Continuous;
    for k in 0..steps {
        let t = k as f64 * ts;
        if cfg.interrupted() {
            diverged = true;
            message = Some(format!("{INTERRUPTED} at t = {t:.4} s"));
            break;
        }
        let y = stage.measure();
        if k == 0 && cfg.observer_start == ObserverStart::Measurement {
            c.start_at(y);
        }
        let estimates: [(f64, f64, f64); 3] = std::array::from_fn(|a| {
            let (q, qd, xi) = c.estimate(a);
            if continuous_law {
                (q, qd, xi)
            } else {
                (q, qd, comp.estimate(m, ts, |j| c.disturbance(a, j)))
            }
        });
        let r = traj.motion(t);
        // the held force acts over [t, t + T]: its acceleration feed-forward is taken at the
        // middle of the interval (the ZOH-consistent sample of q''^r)
        let r_ff = traj.motion(t + cfg.feedforward_lead)[2];
        let pos = estimates.map(|e| e.0);
        let vel = estimates.map(|e| e.1);
        let xi = estimates.map(|e| e.2);
        let tau_r = law.force(
            t,
            &[r[0], r[1], if continuous_law { r[2] } else { r_ff }],
            pos,
            vel,
            xi,
        );
        // the estimate compared with the interval-average disturbance: the one the law used
        // over the interval (sampled), or the interval average of the estimate (continuous)
        let xi_logged: [f64; 3] = if continuous_law {
            std::array::from_fn(|a| Compensation::Interval.estimate(m, ts, |j| c.disturbance(a, j)))
        } else {
            xi
        };
        let alloc = match stage.command(tau_r, y) {
            Ok(a) => a,
            Err(e) => {
                diverged = true;
                message = Some(format!("stopped at t = {t:.4} s: {e}"));
                break;
            }
        };
        let applied = alloc.achieved;
        // q'' now: the stage is integrated jointly with the observer, which the first RK4
        // stage of its own advance does not report
        let qdd_now = stage.acceleration();
        let q = stage.pose();
        let qd = stage.velocity();
        let mut sample = Sample {
            t,
            q,
            q_ref: r[0],
            qd,
            qd_ref: r[1],
            qdd: qdd_now,
            qdd_ref: r[2],
            tau_r,
            tau_applied: applied,
            // the interval average, set once the stage has advanced
            f: [0.0; 3],
            f_hat: xi_logged,
            qd_hat: vel,
            y,
            saturated: alloc.saturated,
        };
        if let Some(why) = leaves_range(&sample) {
            diverged = true;
            message = Some(format!("diverged at t = {t:.4} s: {why}"));
            break;
        }
        let n = cfg.order + 2;
        let lag = cfg.params.disturbances.current_lag.enabled;
        let mut law_at =
            |st: &mut Stage, ts: f64, x: &mut State, o: &[f64]| -> Result<[f64; 3], String> {
                let r = traj.motion(ts);
                let tau = law.force(
                    ts,
                    &[r[0], r[1], r[2]],
                    std::array::from_fn(|a| o[a * n]),
                    std::array::from_fn(|a| o[a * n + 1]),
                    std::array::from_fn(|a| o[a * n + 2]),
                );
                let alloc = st
                    .command(tau, [x[0], x[1], x[2]])
                    .map_err(|e| e.to_string())?;
                if !lag {
                    for k in 6..14 {
                        x[k] = st.state()[k];
                    }
                }
                Ok(alloc.achieved)
            };
        let law_ref: Option<&mut ContinuousLaw<'_>> = if continuous_law {
            Some(&mut law_at)
        } else {
            None
        };
        // the input the plant met over the interval: the held force, or the continuous law's
        // average over the RK4 stages
        let met = match joint.advance(stage, &mut c, applied, ts, cfg.substeps, res, law_ref) {
            Ok(mean) => mean,
            Err(e) => {
                diverged = true;
                message = Some(format!("stopped at t = {t:.4} s: {e}"));
                break;
            }
        };
        let qd_next = stage.velocity();
        sample.f = std::array::from_fn(|a| (qd_next[a] - qd[a]) / ts - met[a] / mass[a]);
        if !sample.f.iter().all(|v| v.is_finite()) {
            diverged = true;
            message = Some(format!(
                "diverged at t = {t:.4} s: the acceleration over the interval is not finite"
            ));
            break;
        }
        on_sample(&sample);
        metrics.add(k, &sample, xi_logged);
    }
    let (samples, saturated_samples) = (metrics.samples, metrics.saturated_samples);
    let (axes, growing) = metrics.finish(res);
    Ok(Outcome {
        axes,
        diverged,
        message,
        samples,
        saturated_samples,
        growing,
    })
}
