//! The sampled closed loop around any [`Plant`]: a digital controller at `T_s` (law (10) or
//! PD+FF, the force held over each sample) with a sampled observer (the discrete GESO or
//! GPI+), following any reference [`Trajectory`].
//!
//! [`crate::closed_loop::run`] drives the planar stage through this loop for its sampled
//! observers; [`run_plant`] drives a plant the caller gives (a user's own axis,
//! [`crate::plant::single_axis::SingleAxis`], or any other implementation). Per sample
//! `k`, in this order: `y[k]` from the plant's sensor; `correct(y[k])`; `tau^r[k]` from the
//! law with the estimates (saturated at the plant's force limit); the plant applies it;
//! `predict(applied)`; the plant advances `T_s`. The log and the metrics are those of
//! [`crate::closed_loop`] ([`Sample`], [`AxisSummary`], [`RunStatus`]).
//!
//! ```
//! use geso::closed_loop::ClosedLoopConfig;
//! use geso::plant::single_axis::SingleAxis;
//! use geso::sampled_loop::run_plant;
//! use stage_model::trajectory::PointToPoint;
//! // a 2 kg axis with 5 N s/m of damping, 1 N of Coulomb friction and a 0.5 N offset
//! let mut axis = SingleAxis::from_toml(
//!     "mass = 2.0\ndamping = 5.0\nforce_limit = 50.0\n[disturbance]\ncoulomb = 1.0\nconstant = 0.5",
//! )
//! .unwrap();
//! let mv = PointToPoint { from: [0.0; 3], to: [0.01, 0.0, 0.0], start: 0.05, duration: 0.2 };
//! let cfg = ClosedLoopConfig { duration: Some(0.4), ..ClosedLoopConfig::default() };
//! let s = run_plant(&mut axis, &mv, &cfg, |_| {}).unwrap();
//! assert_eq!(s.axes[0].name, "q");
//! // PD+FF alone would leave about (1 N + 0.5 N) / (2 kg k_p) = 4.7 mm; the GESO's peak error
//! // is 5 um, at the friction's reversal
//! assert!(s.axes[0].summary.max_error < 1e-5, "{s:?}");
//! ```

use crate::control::{ControllerKind, TrackingLaw};
use crate::loop_config::{check_with, ClosedLoopConfig, ObserverStart, SimError};
use crate::loop_record::{status_of, AxisSummary, RunStatus, Sample, GROWTH_FACTOR, GROWTH_FLOOR};
use crate::observers::{GpiPlus, ObserverKind, SampledGeso};
use crate::plant::Plant;
use observer_design::discrete::axis_discrete;
use observer_design::{DesignError, PoleSet};
use serde::{Deserialize, Serialize};
use stage_model::trajectory::Trajectory;

/// The largest initial position (m or rad) of a plant run: the loop stops beyond 1.
pub const MAX_INITIAL_POSITION: f64 = 1.0;

/// A sampled observer of the loop.
#[derive(Clone, Debug)]
pub enum SampledObserver {
    /// the discrete GESO (generated or runtime)
    Geso(SampledGeso),
    /// GPI with integral injection
    GpiPlus(GpiPlus),
}

impl SampledObserver {
    /// The observer `cfg` asks for, for `axes` axes of input gains `beta`: its explicit
    /// gains ([`ClosedLoopConfig::observer_gains`]) or its bandwidth design.
    pub fn for_config(cfg: &ClosedLoopConfig, axes: usize, beta: &[f64]) -> Result<Self, SimError> {
        let beta = &beta[..axes];
        match cfg.observer {
            ObserverKind::GpiPlus => Ok(Self::GpiPlus(
                GpiPlus::new(cfg.order, cfg.bandwidth, beta, cfg.sample_time)
                    .map_err(SimError::ObserverDesign)?,
            )),
            _ => {
                let gains = match &cfg.observer_gains {
                    Some(g) => g.clone(),
                    None => {
                        let poles = PoleSet::bandwidth(cfg.order + 2, cfg.bandwidth)
                            .map_err(DesignError::from)?;
                        // the bandwidth design's discrete gains, without the bounds of
                        // `Design::new` (the same gains, plus 3-4 ms of bounds per run)
                        let l_c = axis_discrete(&poles, cfg.sample_time)
                            .map_err(DesignError::from)?
                            .gains;
                        vec![l_c; axes]
                    }
                };
                Ok(Self::Geso(SampledGeso::for_gains(
                    cfg.order,
                    &gains,
                    beta,
                    cfg.sample_time,
                    cfg.generated_observer,
                )?))
            }
        }
    }

    pub(crate) fn start_at(&mut self, pose: [f64; 3]) {
        match self {
            Self::Geso(g) => g.start_at(pose),
            Self::GpiPlus(g) => g.start_at(pose),
        }
    }

    fn correct(&mut self, y: [f64; 3]) {
        match self {
            Self::Geso(g) => g.correct(y),
            Self::GpiPlus(g) => g.correct(y),
        }
    }

    fn predict(&mut self, u: [f64; 3]) {
        match self {
            Self::Geso(g) => g.predict(u),
            Self::GpiPlus(g) => g.predict(u),
        }
    }

    /// Position, velocity and the law's disturbance estimate per axis.
    fn estimates(&self, cfg: &ClosedLoopConfig, axes: usize) -> [(f64, f64, f64); 3] {
        let (m, ts, comp) = (cfg.order, cfg.sample_time, cfg.compensation);
        std::array::from_fn(|a| {
            if a >= axes {
                return (0.0, 0.0, 0.0);
            }
            match self {
                Self::Geso(d) => {
                    let xi = comp.estimate(m, ts, |j| d.disturbance(a, j));
                    (d.position(a), d.velocity(a), xi)
                }
                Self::GpiPlus(g) => {
                    let o = &g.observer;
                    // a < axes and j < m: every accessor answers
                    let xi = comp.estimate(m, ts, |j| o.disturbance(a, j).unwrap_or(0.0));
                    (
                        o.position(a).unwrap_or(0.0),
                        o.velocity(a).unwrap_or(0.0),
                        xi,
                    )
                }
            }
        })
    }

    /// Whether this is the compile-time generated GESO.
    pub fn is_generated(&self) -> bool {
        matches!(self, Self::Geso(g) if g.is_generated())
    }
}

/// The metrics of a run as it goes: RMS and peak errors over the evaluation window, peak
/// forces, and the peak error per tenth of the run for the growth test.
#[derive(Debug)]
pub(crate) struct Metrics {
    axes: usize,
    steps: usize,
    settle: f64,
    sq: [f64; 3],
    n: [usize; 3],
    s: [AxisSummary; 3],
    tenths: [[f64; 10]; 3],
    /// samples logged
    pub samples: usize,
    /// samples with an active force or current limit
    pub saturated_samples: usize,
}

impl Metrics {
    pub(crate) fn new(axes: usize, steps: usize, settle: f64) -> Self {
        Self {
            axes,
            steps,
            settle,
            sq: [0.0; 3],
            n: [0; 3],
            s: Default::default(),
            tenths: [[0.0; 10]; 3],
            samples: 0,
            saturated_samples: 0,
        }
    }

    /// Takes sample `k` (its `f` set) and the estimate the law used.
    pub(crate) fn add(&mut self, k: usize, sample: &Sample, xi_logged: [f64; 3]) {
        self.samples += 1;
        self.saturated_samples += usize::from(sample.saturated);
        let tenth = (10 * k / self.steps.max(1)).min(9);
        for a in 0..self.axes {
            let e = sample.q[a] - sample.q_ref[a];
            self.tenths[a][tenth] = self.tenths[a][tenth].max(e.abs());
            let s = &mut self.s[a];
            s.peak_force = s.peak_force.max(sample.tau_r[a].abs());
            s.max_error_whole_run = s.max_error_whole_run.max(e.abs());
            if sample.t >= self.settle {
                self.sq[a] += e * e;
                self.n[a] += 1;
                s.max_error = s.max_error.max(e.abs());
                s.max_velocity_error = s
                    .max_velocity_error
                    .max((sample.qd[a] - sample.qd_hat[a]).abs());
                s.max_disturbance_error = s
                    .max_disturbance_error
                    .max((sample.f[a] - xi_logged[a]).abs());
            }
        }
    }

    /// The per-axis summaries and whether an axis' error grows (see
    /// [`RunStatus::Unstable`]), for sensor steps `res`.
    pub(crate) fn finish(self, res: [f64; 3]) -> ([AxisSummary; 3], bool) {
        // only a run that reached its end can show growth over its last tenths
        let growing = self.samples == self.steps
            && (0..self.axes).any(|a| {
                let t = &self.tenths[a];
                let [p7, p8, p9] = [t[7], t[8], t[9]];
                let earlier = t[..7].iter().fold(0.0_f64, |m, p| m.max(*p));
                p7 < p8
                    && p8 < p9
                    && p9 >= GROWTH_FACTOR * p7
                    && p9 > earlier
                    && p9 > GROWTH_FLOOR * res[a]
            });
        let mut s = self.s;
        for a in 0..3 {
            s[a].rms_error = if self.n[a] > 0 {
                (self.sq[a] / self.n[a] as f64).sqrt()
            } else {
                0.0
            };
        }
        (s, growing)
    }
}

/// How a sampled run ended, per axis (entries past the plant's axes are zero).
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// metrics per axis
    pub axes: [AxisSummary; 3],
    /// whether the run stopped early
    pub diverged: bool,
    /// why, if it did
    pub message: Option<String>,
    /// samples simulated
    pub samples: usize,
    /// samples with an active limit
    pub saturated_samples: usize,
    /// an axis' error grows over the last tenths
    pub growing: bool,
}

/// Runs the sampled loop for `steps` samples: the plant, the reference, the observer and the
/// law are set up by the caller (the plant at its start, the observer started as
/// `cfg.observer_start` says at `start`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn drive(
    plant: &mut dyn Plant,
    traj: &dyn Trajectory,
    cfg: &ClosedLoopConfig,
    steps: usize,
    observer: &mut SampledObserver,
    law: &TrackingLaw,
    mut on_sample: impl FnMut(&Sample),
) -> Outcome {
    let axes = plant.axes().min(3);
    let mass = plant.nominal_mass();
    let mut metrics = Metrics::new(axes, steps, cfg.settle);
    let mut diverged = false;
    let mut message = None;
    for k in 0..steps {
        let t = k as f64 * cfg.sample_time;
        if cfg.interrupted() {
            diverged = true;
            message = Some(format!(
                "{} at t = {t:.4} s",
                crate::loop_config::INTERRUPTED
            ));
            break;
        }
        let y = plant.measure();
        if k == 0 && cfg.observer_start == ObserverStart::Measurement {
            observer.start_at(y);
        }
        observer.correct(y);
        let estimates = observer.estimates(cfg, axes);
        let r = traj.motion(t);
        // the held force acts over [t, t + T]: its acceleration feed-forward is taken at the
        // middle of the interval (the ZOH-consistent sample of q''^r)
        let r_ff = traj.motion(t + cfg.feedforward_lead)[2];
        let pos = estimates.map(|e| e.0);
        let vel = estimates.map(|e| e.1);
        let xi = estimates.map(|e| e.2);
        let tau_r = law.force(t, &[r[0], r[1], r_ff], pos, vel, xi);
        let actuation = match plant.command(tau_r, y) {
            Ok(a) => a,
            Err(e) => {
                diverged = true;
                message = Some(format!("stopped at t = {t:.4} s: {e}"));
                break;
            }
        };
        let applied = actuation.force;
        observer.predict(applied);
        let q = plant.position();
        let qd = plant.velocity();
        let mut sample = Sample {
            t,
            q,
            q_ref: r[0],
            qd,
            qd_ref: r[1],
            // set once the plant has advanced
            qdd: [0.0; 3],
            qdd_ref: r[2],
            tau_r,
            tau_applied: applied,
            // the interval average, set once the plant has advanced
            f: [0.0; 3],
            f_hat: xi,
            qd_hat: vel,
            y,
            saturated: actuation.saturated,
        };
        if let Some(why) = leaves_range(&sample) {
            diverged = true;
            message = Some(format!("diverged at t = {t:.4} s: {why}"));
            break;
        }
        plant.advance(cfg.sample_time, cfg.substeps);
        let qd_next = plant.velocity();
        sample.f = std::array::from_fn(|a| {
            if a < axes {
                (qd_next[a] - qd[a]) / cfg.sample_time - applied[a] / mass[a]
            } else {
                0.0
            }
        });
        sample.qdd = plant.start_acceleration().unwrap_or([f64::NAN; 3]);
        if !sample.f.iter().chain(&sample.qdd).all(|v| v.is_finite()) {
            diverged = true;
            message = Some(format!(
                "diverged at t = {t:.4} s: the acceleration over the interval is not finite"
            ));
            break;
        }
        on_sample(&sample);
        metrics.add(k, &sample, xi);
    }
    let (samples, saturated_samples) = (metrics.samples, metrics.saturated_samples);
    let (axes, growing) = metrics.finish(plant.resolution());
    Outcome {
        axes,
        diverged,
        message,
        samples,
        saturated_samples,
        growing,
    }
}

/// Why a sample ends the run: a non-finite force or estimate, or a state beyond 1 m (rad).
pub(crate) fn leaves_range(sample: &Sample) -> Option<&'static str> {
    let finite = [
        &sample.tau_r,
        &sample.tau_applied,
        &sample.f,
        &sample.f_hat,
        &sample.qd_hat,
        &sample.y,
    ]
    .iter()
    .all(|v| v.iter().all(|x| x.is_finite()));
    if !finite {
        return Some("a force, acceleration or estimate is not finite");
    }
    if sample
        .q
        .iter()
        .chain(&sample.qd)
        .any(|v| !v.is_finite() || v.abs() > 1.0)
    {
        return Some("|q| or |q'| left 1 m (rad)");
    }
    None
}

/// One axis of a [`PlantSummary`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NamedAxis {
    /// the plant's name of the axis
    pub name: String,
    /// its metrics
    #[serde(flatten)]
    pub summary: AxisSummary,
}

/// The result of [`run_plant`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantSummary {
    /// the law
    pub controller: ControllerKind,
    /// metrics per axis of the plant
    pub axes: Vec<NamedAxis>,
    /// whether the run stopped early
    pub diverged: bool,
    /// why, if it did
    pub message: Option<String>,
    /// samples simulated
    pub samples: usize,
    /// samples with an active limit
    pub saturated_samples: usize,
    /// an axis' error grows over the last tenths of the run
    pub growing: bool,
    /// the verdict of the linear analysis of the same loop (`geso analyze`'s: every pole
    /// of the sampled loop inside the unit circle), when the caller could form it
    /// ([`PlantSummary::with_linear_verdict`]); `None`: the growth test decides
    pub linear_stable: Option<bool>,
}

impl PlantSummary {
    /// How the run ended (see [`RunStatus`]). With a linear verdict, stability is the linear
    /// loop's: `unstable` when its poles say so, and an error that rises at the end of a
    /// run of a stable loop (a move that ends late, friction) is not instability.
    pub fn status(&self) -> RunStatus {
        let growing = self.linear_stable.map_or(self.growing, |stable| !stable);
        status_of(self.diverged, self.saturated_samples, self.samples, growing)
    }

    /// This summary with the verdict of the linear analysis of its loop.
    pub fn with_linear_verdict(self, stable: Option<bool>) -> Self {
        Self {
            linear_stable: stable,
            ..self
        }
    }
}

/// Runs the sampled loop around `plant` following `traj`, handing every sample to
/// `on_sample`. From `cfg` it takes the controller, its gains ([`ClosedLoopConfig::law`]),
/// the observer (`discrete` or `gpi-plus`; its order and bandwidth, or explicit
/// [`ClosedLoopConfig::observer_gains`]), the sample time, substeps, settle time,
/// feed-forward lead, compensation, clutch, the initial position (default: at rest at the
/// reference's start; each entry in [-1, 1]) and where the observer starts; the duration is
/// `cfg.duration` or the reference's end. `cfg.scenario` and `cfg.params` (the built-in
/// stage) are not used. The observer assumes `beta = 1 / plant.nominal_mass()`.
pub fn run_plant(
    plant: &mut dyn Plant,
    traj: &dyn Trajectory,
    cfg: &ClosedLoopConfig,
    on_sample: impl FnMut(&Sample),
) -> Result<PlantSummary, SimError> {
    let axes = plant.axes();
    if !(1..=3).contains(&axes) {
        return Err(SimError::ObserverDesign(format!(
            "a plant has 1..=3 axes, this one {axes}"
        )));
    }
    let duration = cfg.duration.unwrap_or_else(|| traj.end());
    check_with(cfg, duration, MAX_INITIAL_POSITION, axes)?;
    let steps = (duration / cfg.sample_time).round() as usize;
    let mass = plant.nominal_mass();
    let beta = mass.map(|m| if m > 0.0 { 1.0 / m } else { 0.0 });
    let mut observer = SampledObserver::for_config(cfg, axes, &beta)?;
    let start = traj.motion(0.0)[0];
    plant.set_motion(cfg.initial_pose.unwrap_or(start), [0.0; 3]);
    if cfg.observer_start == ObserverStart::Reference {
        observer.start_at(start);
    }
    let law = cfg
        .law
        .tracking_law(cfg.controller, mass, plant.force_limit(), cfg.clutch_time);
    let outcome = drive(plant, traj, cfg, steps, &mut observer, &law, on_sample);
    Ok(PlantSummary {
        controller: cfg.controller,
        axes: (0..axes)
            .map(|a| NamedAxis {
                name: plant.axis_name(a),
                summary: outcome.axes[a].clone(),
            })
            .collect(),
        diverged: outcome.diverged,
        message: outcome.message,
        samples: outcome.samples,
        saturated_samples: outcome.saturated_samples,
        growing: outcome.growing,
        linear_stable: None,
    })
}

/// The verdict of `geso analyze` on the loop of a run of `cfg` around the plant file's axis
/// `plant` with `controller` (the one definition of stable: every pole of the sampled
/// linear loop inside the unit circle); `poles` the observer's when they come from a design
/// file. `None` where the analysis does not model the run (the GPI-plus or the continuous
/// observer) or cannot decide.
pub fn linear_verdict(
    plant: &crate::plant::single_axis::AxisParams,
    cfg: &ClosedLoopConfig,
    poles: Option<&observer_design::PoleSet>,
    controller: ControllerKind,
) -> Option<bool> {
    if cfg.observer != crate::observers::ObserverKind::Discrete {
        return None;
    }
    let cl = linear_loop(plant, cfg, poles, controller).sampled().ok()?;
    crate::analysis::eps_range::stable_range(&cl)
        .ok()
        .map(|r| r.nominal_stable)
}

/// The linear loop model of a run of `cfg` around the plant file's axis `plant` with
/// `controller` and the discrete observer (`poles` from a design file, else `cfg`'s order
/// and bandwidth): the plant's nominal mass, eps, damping, lag and sensor delay.
pub fn linear_loop(
    plant: &crate::plant::single_axis::AxisParams,
    cfg: &ClosedLoopConfig,
    poles: Option<&observer_design::PoleSet>,
    controller: ControllerKind,
) -> crate::analysis::loop_model::AxisLoop {
    let nominal = plant.nominal_mass.unwrap_or(plant.mass);
    crate::analysis::loop_model::AxisLoop {
        order: cfg.order,
        bandwidth: poles.map_or(cfg.bandwidth, |p| p.max_modulus()),
        poles: poles.cloned(),
        mass: nominal,
        // the loop model's plant is `M q'' = eps u - D q'` with the nominal `M`: the file's
        // damping (of the true mass) times `eps = M / mass`
        damping: plant.damping * nominal / plant.mass,
        eps: nominal / plant.mass,
        lag: (plant.lag > 0.0).then_some(plant.lag),
        measurement_delay: plant.sensor.delay as usize,
        kp: cfg.law.kp[0],
        kd: cfg.law.kd[0],
        controller,
        compensation: cfg.compensation,
        sample_time: cfg.sample_time,
    }
}
