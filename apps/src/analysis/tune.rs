//! The observer order and bandwidth that minimize the predicted tracking error of an axis
//! under stated noise and disturbance, subject to robustness requirements.
//!
//! For every order `m` in `orders` and bandwidth `w_o` on a logarithmic grid, the sampled
//! loop ([`AxisLoop::sampled`]) is kept when it is stable over the whole required range of
//! `eps` (the exact stable range, [`super::eps_range`], contains it) and its modulus margin
//! `1 / max |S|` is at least the required one. Its predicted RMS tracking error is
//!
//! ```text
//! e_rms = sqrt(e_move^2 + e_noise^2 + sum_k e_k^2 / 2)
//! ```
//!
//! with `e_move` the RMS error of a stated move in the linear loop ([`super::tracking`],
//! 0 without one),
//! `e_noise` the RMS position error from white sensor noise ([`super::noise`]) and
//! `e_k` the steady error amplitude for each stated sinusoidal input force
//! ([`super::forcing`]: at a frequency, or the worst of a band, per design). With
//! [`TuneSpec::law_ratio`] the tracking law follows each design's bandwidth,
//! `w_c = ratio w_o`, `k_p = w_c^2`, `k_d = 2 w_c`. Every design the crossing conditions accept is
//! checked by the second method as well: the poles scanned across the required range
//! ([`super::eps_scan::unstable_in`]). The candidates are returned best first, the
//! rejected ones after them with the reason.
//!
//! ```
//! use geso::analysis::{loop_model::AxisLoop, tune::{tune, TuneSpec}};
//! let spec = TuneSpec {
//!     orders: vec![2, 3],
//!     bandwidths: vec![100.0, 300.0],
//!     ..TuneSpec::new(AxisLoop::paper(1.0, Some(50e-6)).unwrap())
//! };
//! let c = tune(&spec);
//! assert_eq!(c.len(), 4);
//! assert!(c[0].accepted);
//! ```

use super::eps_range::{stable_range, EpsRange};
use super::forcing::{price, rms_of, Band, Forcing};
use super::loop_model::AxisLoop;
use super::noise::noise_rms;
use rayon::prelude::*;
use serde::Serialize;

/// What `tune` optimizes for and what it requires.
#[derive(Clone, Debug)]
pub struct TuneSpec {
    /// plant, law and sample time (its order and bandwidth are replaced)
    pub base: AxisLoop,
    /// the orders tried
    pub orders: Vec<usize>,
    /// the bandwidths tried (rad/s)
    pub bandwidths: Vec<f64>,
    /// white sensor noise, standard deviation (m)
    pub noise: f64,
    /// the sinusoidal input forces
    pub forcings: Vec<Forcing>,
    /// `Some(r)`: each design's law at `w_c = r w_o` (`k_p = w_c^2`, `k_d = 2 w_c`); `None`:
    /// the law of `base`
    pub law_ratio: Option<f64>,
    /// the smallest modulus margin accepted
    pub min_modulus: f64,
    /// the range of eps that must stay stable
    pub eps: (f64, f64),
    /// a move whose linear tracking error ([`super::tracking`], on axis 0) adds to the
    /// objective
    pub trajectory: Option<Move>,
}

/// A reference trajectory shared by the designs tried.
#[derive(Clone)]
pub struct Move(pub std::sync::Arc<dyn stage_model::trajectory::Trajectory>);

impl std::fmt::Debug for Move {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Move(ends at {} s)", self.0.end())
    }
}

impl TuneSpec {
    /// Defaults around `base`: orders 1..=8; 25 bandwidths from 10 rad/s to `0.3 / T`; 1 nm
    /// of noise; 0.05 N at 78.5 rad/s (the 4th harmonic of 32 mm magnets at 0.1 m/s); a
    /// modulus margin of at least 0.3; eps in [0.8, 1.25] stable.
    pub fn new(base: AxisLoop) -> Self {
        let top = 0.3 / base.sample_time;
        let points = 25;
        let bandwidths = (0..points)
            .map(|k| 10.0 * (top / 10.0).powf(k as f64 / (points - 1) as f64))
            .collect();
        Self {
            base,
            orders: (1..=8).collect(),
            bandwidths,
            noise: 1e-9,
            forcings: vec![Forcing {
                label: "the stage's 4th ripple harmonic at 0.1 m/s".into(),
                force: 0.05,
                band: Band::At(std::f64::consts::TAU * 4.0 * 0.1 / 0.032),
            }],
            law_ratio: None,
            min_modulus: 0.3,
            eps: (0.8, 1.25),
            trajectory: None,
        }
    }
}

/// One design tried.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    /// m
    pub order: usize,
    /// w_o (rad/s)
    pub bandwidth: f64,
    /// whether it meets the requirements
    pub accepted: bool,
    /// why not, if not
    pub reason: Option<String>,
    /// the stable eps range around 1 (absent when the analysis did not get that far)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eps_range: Option<EpsRange>,
    /// `1 / max |S|`
    pub modulus: Option<f64>,
    /// RMS position error from the noise (m)
    pub noise_rms: Option<f64>,
    /// steady error amplitude from the sinusoidal forces together, `sqrt(sum e_k^2)` (m)
    pub ripple_amplitude: Option<f64>,
    /// the law's `k_p` and `k_d`
    pub law: [f64; 2],
    /// RMS error of the move of [`TuneSpec::trajectory`] in the linear loop (m)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub move_rms: Option<f64>,
    /// the predicted RMS tracking error (m), the objective
    pub total_rms: Option<f64>,
}

fn evaluate(spec: &TuneSpec, order: usize, bandwidth: f64) -> Candidate {
    let mut c = Candidate {
        order,
        bandwidth,
        accepted: false,
        reason: None,
        eps_range: None,
        modulus: None,
        noise_rms: None,
        ripple_amplitude: None,
        law: [spec.base.kp, spec.base.kd],
        move_rms: None,
        total_rms: None,
    };
    let mut axis = AxisLoop {
        order,
        bandwidth,
        poles: None,
        ..spec.base.clone()
    };
    if let Some(r) = spec.law_ratio {
        let wc = r * bandwidth;
        (axis.kp, axis.kd) = (wc * wc, 2.0 * wc);
        c.law = [axis.kp, axis.kd];
    }
    let result = (|| -> Result<(), String> {
        let cl = axis.sampled().map_err(|e| e.to_string())?;
        let range = stable_range(&cl).map_err(|e| e.to_string())?;
        if !range.nominal_stable {
            return Err(format!(
                "unstable at eps = {}",
                super::eps_range::sig7(axis.eps)
            ));
        }
        c.eps_range = Some(range.clone());
        let modulus = cl.modulus_margin(axis.eps, 1000).value;
        c.modulus = Some(modulus);
        let noise = noise_rms(&cl, spec.noise)
            .map_err(|e| e.to_string())?
            .position;
        let mut amplitudes = Vec::with_capacity(spec.forcings.len());
        for f in &spec.forcings {
            amplitudes.push(
                price(&axis, &cl, f)
                    .map_err(|e| e.to_string())?
                    .error_amplitude,
            );
        }
        let ripple = amplitudes.iter().map(|a| a * a).sum::<f64>().sqrt();
        c.noise_rms = Some(noise);
        c.ripple_amplitude = Some(ripple);
        let moved = match &spec.trajectory {
            Some(m) => {
                super::tracking::move_error(&cl, m.0.as_ref(), 0)
                    .map_err(|e| e.to_string())?
                    .rms
            }
            None => 0.0,
        };
        c.move_rms = spec.trajectory.as_ref().map(|_| moved);
        c.total_rms = Some(noise.hypot(rms_of(amplitudes)).hypot(moved));
        if range.low >= spec.eps.0 || range.high <= spec.eps.1 {
            return Err(format!("stable for eps in {} only", range.describe()));
        }
        // the second method: the scan's own verdicts across the required range
        if let Some(bad) = super::eps_scan::unstable_in(&cl, spec.eps.0, spec.eps.1) {
            return Err(format!(
                "the second method (a scan of the poles) does not confirm stability at eps = {}",
                super::eps_range::sig7(bad)
            ));
        }
        if modulus < spec.min_modulus {
            return Err(format!(
                "modulus margin {modulus:.3} < {}",
                spec.min_modulus
            ));
        }
        Ok(())
    })();
    match result {
        Ok(()) => c.accepted = true,
        Err(reason) => c.reason = Some(reason),
    }
    c
}

/// Every design of `spec`, accepted ones first by predicted RMS error, then the rejected
/// ones by predicted error.
pub fn tune(spec: &TuneSpec) -> Vec<Candidate> {
    let grid: Vec<(usize, f64)> = spec
        .orders
        .iter()
        .flat_map(|&m| spec.bandwidths.iter().map(move |&w| (m, w)))
        .collect();
    let mut out: Vec<Candidate> = grid
        .par_iter()
        .map(|&(m, w)| evaluate(spec, m, w))
        .collect();
    out.sort_by(|a, b| {
        b.accepted.cmp(&a.accepted).then(
            a.total_rms
                .unwrap_or(f64::INFINITY)
                .total_cmp(&b.total_rms.unwrap_or(f64::INFINITY)),
        )
    });
    out
}
