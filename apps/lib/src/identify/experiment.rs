//! The identification experiment: a reference that excites what the fit estimates, within
//! the axis's travel, speed and force.
//!
//! `r(t) = w(t) (x_s(t) + x_m(t))`: a slow back-and-forth `x_s` over 70 % of the travel at
//! half the top speed (the damper and the friction need speed, and its reversals the
//! friction's sign), plus a multisine `x_m` of equal acceleration amplitudes at 24
//! frequencies spaced geometrically from 5 Hz to a third of the sample rate (the inertia,
//! and near the sample rate the lag and the delay), Schroeder's phases, scaled so that its
//! peaks stay within 10 % of the travel, 30 % of the speed and 40 % of the force; `w` fades
//! both in and out over 0.2 s so that the reference starts and ends at rest at 0. Position,
//! velocity and acceleration are exact derivatives of that sum, written at every sample.

use super::IdentifyError;
use std::f64::consts::{PI, TAU};

/// What the experiment must respect.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// the mass assumed (kg), [1e-6, 1e6]
    pub mass: f64,
    /// the largest force (N), (0, 1e9]
    pub force_limit: f64,
    /// the whole travel (m), the reference stays in +- half of it, (0, 2]
    pub travel: f64,
    /// the top speed (m/s), (0, 100]
    pub speed: f64,
    /// the sample time (s), [1e-6, 1e-2]
    pub sample_time: f64,
    /// the sensor noise assumed (m), [0, 1e-3], and its resolution (m), [1e-12, 1e-3]
    pub noise: f64,
    /// the sensor's resolution (m)
    pub resolution: f64,
    /// the duration (s); `None`: sized so that the mass comes out within 1 % (three standard
    /// deviations of the noise's share), at least 4 s
    pub duration: Option<f64>,
}

/// The experiment's reference and what it predicts.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// the sample times (s)
    pub t: Vec<f64>,
    /// position (m), velocity (m/s), acceleration (m/s^2) per sample
    pub motion: Vec<[f64; 3]>,
    /// the predicted standard deviation of the mass from the sensor noise alone (kg)
    pub mass_sd: f64,
    /// the RMS acceleration (m/s^2)
    pub rms_acceleration: f64,
    /// the multisine's frequencies (Hz)
    pub frequencies: Vec<f64>,
}

/// The frequencies of the multisine.
const COMPONENTS: usize = 24;
/// The fade in and out (s).
const FADE: f64 = 0.2;
/// The most rows of the trajectory file.
/// The most samples of an experiment: what `geso simulate` runs with one RK4 substep per
/// sample ([`crate::loop_config::MAX_RK4_STEPS`]), so that the printed command runs it.
const MAX_ROWS: usize = crate::loop_config::MAX_RK4_STEPS as usize;

impl Limits {
    fn check(&self) -> Result<(), IdentifyError> {
        let num = observer_design::limits::num;
        let checks: [(&'static str, f64, f64, f64, bool, &'static str); 7] = [
            (
                "mass",
                self.mass,
                1e-6,
                1e6,
                true,
                "must be in [1e-6, 1e6] kg",
            ),
            (
                "force_limit",
                self.force_limit,
                0.0,
                1e9,
                false,
                "must be in (0, 1e9] N",
            ),
            (
                "travel",
                self.travel,
                0.0,
                2.0,
                false,
                "must be in (0, 2] m",
            ),
            (
                "speed",
                self.speed,
                0.0,
                100.0,
                false,
                "must be in (0, 100] m/s",
            ),
            (
                "sample_time",
                self.sample_time,
                1e-6,
                1e-2,
                true,
                "must be in [1e-6, 1e-2] s",
            ),
            (
                "noise",
                self.noise,
                0.0,
                1e-3,
                true,
                "must be in [0, 1e-3] m",
            ),
            (
                "resolution",
                self.resolution,
                1e-12,
                1e-3,
                true,
                "must be in [1e-12, 1e-3] m",
            ),
        ];
        for (name, v, lo, hi, closed, rule) in checks {
            let ok = v.is_finite() && v <= hi && if closed { v >= lo } else { v > lo };
            if !ok {
                return Err(IdentifyError::Option {
                    name,
                    value: num(v),
                    rule,
                });
            }
        }
        if let Some(d) = self.duration {
            if !(d.is_finite() && d >= 1.0 && d / self.sample_time <= MAX_ROWS as f64) {
                return Err(IdentifyError::Option {
                    name: "duration",
                    value: num(d),
                    rule: "must be at least 1 s and at most 6e5 samples (what geso simulate runs: at 1e-4 s, 60 s)",
                });
            }
        }
        Ok(())
    }
}

/// `sin` terms `(amplitude, angular frequency, phase)` and their value, rate and acceleration.
fn sines(terms: &[(f64, f64, f64)], t: f64) -> [f64; 3] {
    terms.iter().fold([0.0; 3], |[x, v, a], &(amp, w, ph)| {
        let (s, c) = (w * t + ph).sin_cos();
        [x + amp * s, v + amp * w * c, a - amp * w * w * s]
    })
}

/// The fade `w` and its two derivatives at `t` in a run of `duration`.
fn fade(t: f64, duration: f64) -> [f64; 3] {
    let edge = |s: f64| {
        // 0.5 (1 - cos(pi s / FADE)) over [0, FADE]
        let k = PI / FADE;
        [
            0.5 * (1.0 - (k * s).cos()),
            0.5 * k * (k * s).sin(),
            0.5 * k * k * (k * s).cos(),
        ]
    };
    if t < FADE {
        edge(t)
    } else if t > duration - FADE {
        let [w, dw, ddw] = edge(duration - t);
        [w, -dw, ddw]
    } else {
        [1.0, 0.0, 0.0]
    }
}

/// Peaks of position, velocity and acceleration of `terms` over a dense grid of `[0, span]`.
fn peaks(terms: &[(f64, f64, f64)], span: f64, dt: f64) -> [f64; 3] {
    let n = (span / dt).ceil() as usize;
    (0..=n).fold([0.0f64; 3], |p, k| {
        let m = sines(terms, k as f64 * dt);
        [
            p[0].max(m[0].abs()),
            p[1].max(m[1].abs()),
            p[2].max(m[2].abs()),
        ]
    })
}

/// Designs the experiment.
pub fn design(limits: &Limits) -> Result<Experiment, IdentifyError> {
    limits.check()?;
    let t = limits.sample_time;
    let a_max = limits.force_limit / limits.mass;
    // the slow back-and-forth: amplitude 35 % of the travel at half the speed, its
    // acceleration within 20 % of the force
    let amp_s = 0.35 * limits.travel;
    let mut w_s = 0.5 * limits.speed / amp_s;
    w_s = w_s.min((0.2 * a_max / amp_s).sqrt());
    let slow = [(amp_s, w_s, 0.0)];
    // the multisine: equal accelerations, Schroeder's phases
    let (f_lo, f_hi) = (5.0f64.min(0.05 / t), 1.0 / (3.0 * t));
    let frequencies: Vec<f64> = (0..COMPONENTS)
        .map(|i| f_lo * (f_hi / f_lo).powf(i as f64 / (COMPONENTS - 1) as f64))
        .collect();
    let unit: Vec<(f64, f64, f64)> = frequencies
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let w = TAU * f;
            let ph = -PI * (i * (i + 1)) as f64 / COMPONENTS as f64;
            (1.0 / (w * w), w, ph)
        })
        .collect();
    let span = 2.0 / f_lo;
    let p = peaks(&unit, span, t.min(0.05 / f_hi));
    let scale = (0.1 * limits.travel / p[0])
        .min(0.3 * limits.speed / p[1])
        .min(0.4 * a_max / p[2]);
    let multi: Vec<(f64, f64, f64)> = unit.iter().map(|&(a, w, ph)| (a * scale, w, ph)).collect();
    // the RMS acceleration: each sine's amplitude^2 / 2
    let rms_a = (multi
        .iter()
        .chain(&slow)
        .map(|(a, w, _)| (a * w * w).powi(2) / 2.0)
        .sum::<f64>())
    .sqrt();
    // the noise's share of the mass: the equation's noise M sqrt(6) sigma / T^2 over
    // sqrt(samples) rms(a)
    let sigma = (limits.noise.powi(2) + limits.resolution.powi(2) / 12.0).sqrt();
    let per_sample = limits.mass * 6f64.sqrt() * sigma / (t * t) / rms_a;
    let needed = (3.0 * per_sample / (0.01 * limits.mass)).powi(2);
    let duration = match limits.duration {
        Some(d) => d,
        None => {
            let d = (needed * t).max(4.0);
            if d / t > MAX_ROWS as f64 {
                return Err(IdentifyError::NotIdentifiable(format!(
                    "the mass within 1 % needs {:.3e} samples, more than {MAX_ROWS} (what geso simulate runs): the sensor noise is too large for the force available at this sample time (the two-sample equation divides the noise by T^2: raise --sample-time or --force-limit)",
                    needed
                )));
            }
            d
        }
    };
    // whole periods of the slow motion, so that it is back at 0 where the fade ends
    let period = TAU / w_s;
    let duration = (duration / period).ceil() * period;
    if duration / t > MAX_ROWS as f64 {
        return Err(IdentifyError::Option {
            name: "duration",
            value: observer_design::limits::num(duration),
            rule: "whole periods of the slow motion must stay within 6e5 samples (what geso simulate runs): shorten --duration or raise --sample-time",
        });
    }
    let n = (duration / t).round() as usize;
    let mass_sd = per_sample / (n as f64).sqrt();
    let mut times = Vec::with_capacity(n + 1);
    let mut motion = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let tk = k as f64 * t;
        let s = sines(&slow, tk);
        let m = sines(&multi, tk);
        let x = [s[0] + m[0], s[1] + m[1], s[2] + m[2]];
        let [w, dw, ddw] = fade(tk, duration);
        times.push(tk);
        motion.push([
            w * x[0],
            dw * x[0] + w * x[1],
            ddw * x[0] + 2.0 * dw * x[1] + w * x[2],
        ]);
    }
    Ok(Experiment {
        t: times,
        motion,
        mass_sd,
        rms_acceleration: rms_a,
        frequencies,
    })
}

impl Experiment {
    /// The trajectory CSV of an axis (`t,<axis>,<axis>_vel,<axis>_acc`), with a comment line.
    pub fn to_csv(&self, axis: &str) -> String {
        let mut s = format!(
            "# geso identify --design-experiment: {} samples, multisine {:.1}..{:.1} Hz plus a slow back-and-forth\nt,{axis},{axis}_vel,{axis}_acc\n",
            self.t.len(),
            self.frequencies[0],
            self.frequencies[self.frequencies.len() - 1]
        );
        for (t, m) in self.t.iter().zip(&self.motion) {
            s.push_str(&format!(
                "{t:.9},{:.12e},{:.12e},{:.12e}\n",
                m[0], m[1], m[2]
            ));
        }
        s
    }
}
