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

use crate::control::Compensation;
use crate::control::TrackingLaw;
use crate::observers::{ContinuousObserver, ObserverKind};
use crate::plant::Plant;
use crate::sampled_loop::{drive, leaves_range, Metrics, Outcome, SampledObserver};
use observer_design::model::ExtendedModel;
use observer_design::DesignError;
use stage_model::stage::{Stage, State};
use stage_model::trajectory::Trajectory;

pub use crate::loop_config::*;
pub use crate::loop_record::*;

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
