//! The observer order and bandwidth that minimize the predicted tracking error of an axis
//! under stated noise and disturbance, subject to robustness requirements.
//!
//! For every order `m` in `orders` and bandwidth `w_o` on a logarithmic grid, the sampled
//! loop ([`AxisLoop::sampled`]) is kept when it is stable over the whole required range of
//! `eps` (the exact stable range, [`super::eps_range`], contains it) and its modulus margin
//! `1 / max |S|` is at least the required one. Its predicted RMS tracking error is
//!
//! ```text
//! e_rms = sqrt(e_noise^2 + e_ripple^2 / 2)
//! ```
//!
//! with `e_noise` the RMS position error from white sensor noise ([`super::noise`]) and
//! `e_ripple` the steady error amplitude for the stated sinusoidal input force
//! ([`AxisLoop::sinusoidal_disturbance`]). Every design the crossing conditions accept is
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
    /// the sinusoidal input force: frequency (rad/s) and amplitude (N)
    pub ripple: (f64, f64),
    /// the smallest modulus margin accepted
    pub min_modulus: f64,
    /// the range of eps that must stay stable
    pub eps: (f64, f64),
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
            ripple: (std::f64::consts::TAU * 4.0 * 0.1 / 0.032, 0.05),
            min_modulus: 0.3,
            eps: (0.8, 1.25),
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
    /// steady error amplitude from the sinusoidal force (m)
    pub ripple_amplitude: Option<f64>,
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
        total_rms: None,
    };
    let axis = AxisLoop {
        order,
        bandwidth,
        poles: None,
        ..spec.base.clone()
    };
    let result = (|| -> Result<(), String> {
        let cl = axis.sampled().map_err(|e| e.to_string())?;
        let range = stable_range(&cl).map_err(|e| e.to_string())?;
        if !range.nominal_stable {
            return Err("unstable at eps = 1".into());
        }
        c.eps_range = Some(range.clone());
        let modulus = cl.modulus_margin(1.0, 1000).value;
        c.modulus = Some(modulus);
        let noise = noise_rms(&cl, spec.noise)
            .map_err(|e| e.to_string())?
            .position;
        let ripple = axis
            .sinusoidal_disturbance_in(&cl, spec.ripple.0)
            .map_err(|e| e.to_string())?
            .norm()
            * spec.ripple.1;
        c.noise_rms = Some(noise);
        c.ripple_amplitude = Some(ripple);
        c.total_rms = Some((noise * noise + 0.5 * ripple * ripple).sqrt());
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
