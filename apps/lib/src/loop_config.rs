//! What a closed-loop run is asked: [`ClosedLoopConfig`] with its defaults, the errors that
//! stop a run ([`SimError`]), and its range check ([`check`], the RK4 step budgets).

use crate::control::{Compensation, ControllerKind, LawGains};
use crate::observers::ObserverKind;
use crate::scenario::Scenario;
use observer_design::PoleSet;
use serde::{Deserialize, Serialize};
use stage_model::params::StageParams;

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

/// The default substeps of a run of the stage `params` at `sample_time`:
/// [`default_substeps`], and with the PWM ripple on at least 4 RK4 steps per PWM period,
/// `ceil(4 f_pwm T)` (8 at 20 kHz and 100 us). RK4 is Simpson's rule for the ripple's
/// explicit time dependence: with its nodes a whole number of PWM periods apart (one step of
/// 100 us samples a 20 kHz ripple at the same phase three times) it integrates the
/// zero-mean ripple as a constant force, which raised the loop's apparent gain by 1.8 % and
/// the identified damping by 1.6 %; from 4 steps a period its weights sum to zero over each
/// period.
pub fn stage_substeps(
    observer: ObserverKind,
    params: &stage_model::params::StageParams,
    sample_time: f64,
) -> u32 {
    let d = &params.disturbances;
    let base = default_substeps(observer, d.current_lag.enabled);
    if d.pwm_ripple.enabled {
        let n = (4.0 * d.pwm_ripple.frequency * sample_time - 1e-9).ceil();
        base.max(n.clamp(1.0, 256.0) as u32)
    } else {
        base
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
/// no sample: its errors are 0; the command line refuses it) and a feed-forward lead in [0, T]. [`crate::closed_loop::run`] calls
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
        let pwm = &cfg.params.disturbances.pwm_ripple;
        let why = if pwm.enabled && cfg.substeps > 1 {
            format!(
                "; with the PWM ripple on the default is 4 substeps per PWM period of disturbances.pwm_ripple.frequency = {} Hz, whatever T: give --substeps N to choose (fewer than 4 a period integrate the ripple as a constant force)",
                limits::num(pwm.frequency)
            )
        } else {
            String::new()
        };
        return bad(
            if cfg.substeps > 4 { "substeps" } else { "sample_time" },
            format!(
                "the run would take {steps:.3e} RK4 steps ({duration} s / T times the substeps), more than the limit {MAX_RK4_STEPS:e}: sample slower or take fewer substeps{why}"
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
