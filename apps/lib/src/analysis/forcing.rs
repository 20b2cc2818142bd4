//! The sinusoidal input forces the linear analysis prices: a force ripple of the plant as
//! the steady error amplitude it causes.
//!
//! A term `A sin(w t + phi)` of a plant file's `disturbance.sinusoid` lies at one frequency.
//! A position-periodic term `A sin(2 pi q / p + phi)` (`disturbance.ripple`, cogging or
//! force ripple) is a sinusoid in time only while the axis moves at a constant speed `v`:
//! at `w = 2 pi v / p`. The analysis takes it either at a stated speed ([`Band::At`]) or,
//! over a trajectory whose speed stays within `(0, v_max]`, at the frequency in
//! `(0, 2 pi v_max / p]` where the loop's error response is largest ([`Band::WorstUpTo`]):
//! an upper bound of the steady amplitude at any constant speed of the move.
//!
//! Sinusoids at distinct frequencies add in power: the RMS of their sum is
//! `sqrt(sum A_k^2 / 2)` ([`rms_of`]).
//!
//! ```
//! use geso::analysis::forcing::{price, Band, Forcing};
//! use geso::analysis::loop_model::AxisLoop;
//! let axis = AxisLoop::paper(1.0, Some(50e-6)).unwrap();
//! let cl = axis.sampled().unwrap();
//! let at = Forcing { label: "ripple".into(), force: 0.05, band: Band::At(78.5) };
//! let worst = Forcing { band: Band::WorstUpTo(78.5), ..at.clone() };
//! let (a, b) = (price(&axis, &cl, &at).unwrap(), price(&axis, &cl, &worst).unwrap());
//! assert!(b.error_amplitude >= a.error_amplitude);
//! ```

use super::loop_model::{AxisLoop, ClosedLoop, LoopError};
use serde::Serialize;

/// Where a forcing's frequency lies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Band {
    /// at this frequency (rad/s)
    At(f64),
    /// the worst frequency in `(0, w]` (rad/s)
    WorstUpTo(f64),
}

/// A sinusoidal input force.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Forcing {
    /// where it comes from (`disturbance.ripple[0] at 0.1 m/s`)
    pub label: String,
    /// amplitude (N)
    pub force: f64,
    /// its frequency
    pub band: Band,
}

/// A forcing with the error it causes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Priced {
    /// where it comes from
    pub label: String,
    /// amplitude (N)
    pub force: f64,
    /// the frequency taken (rad/s): the stated one, or the worst of the band
    pub omega: f64,
    /// the steady error amplitude at the samples (m)
    pub error_amplitude: f64,
}

/// The lowest frequency of a [`Band::WorstUpTo`] scanned, relative to its top: below it the
/// response of a loop with integral action falls off and that of PD+FF is flat.
const BAND_DEPTH: f64 = 1e-4;

/// Grid points of the scan of a band (logarithmic), before the golden-section refinement.
const BAND_POINTS: usize = 64;

/// The error amplitude per newton at `omega`.
fn gain(axis: &AxisLoop, cl: &ClosedLoop, omega: f64) -> Result<f64, LoopError> {
    Ok(axis.sinusoidal_disturbance_in(cl, omega)?.norm())
}

/// The steady error amplitude `f` causes in `cl` (this loop's [`AxisLoop::sampled`]).
pub fn price(axis: &AxisLoop, cl: &ClosedLoop, f: &Forcing) -> Result<Priced, LoopError> {
    let (omega, per_newton) = match f.band {
        Band::At(w) => (w, gain(axis, cl, w)?),
        Band::WorstUpTo(top) => worst_in(axis, cl, top)?,
    };
    Ok(Priced {
        label: f.label.clone(),
        force: f.force,
        omega,
        error_amplitude: per_newton * f.force.abs(),
    })
}

/// The frequency in `(0, top]` of the largest error response and that response: a
/// logarithmic grid from `BAND_DEPTH top`, then a golden-section search between the best
/// point's neighbours (the response is smooth; a resonance narrower than the grid's step of
/// 16 % is found when it rises above its neighbours at the grid).
fn worst_in(axis: &AxisLoop, cl: &ClosedLoop, top: f64) -> Result<(f64, f64), LoopError> {
    let lo = top * BAND_DEPTH;
    let at = |k: usize| lo * (top / lo).powf(k as f64 / (BAND_POINTS - 1) as f64);
    let mut values = Vec::with_capacity(BAND_POINTS);
    for k in 0..BAND_POINTS {
        values.push(gain(axis, cl, at(k))?);
    }
    let best = (0..BAND_POINTS)
        .max_by(|&a, &b| values[a].total_cmp(&values[b]))
        .unwrap_or(0);
    let (mut a, mut b) = (
        at(best.saturating_sub(1)).ln(),
        at((best + 1).min(BAND_POINTS - 1)).ln(),
    );
    let mut found = (at(best), values[best]);
    let r = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..40 {
        let (x1, x2) = (b - r * (b - a), a + r * (b - a));
        let (g1, g2) = (gain(axis, cl, x1.exp())?, gain(axis, cl, x2.exp())?);
        for (x, g) in [(x1, g1), (x2, g2)] {
            if g > found.1 {
                found = (x.exp(), g);
            }
        }
        if g1 > g2 {
            b = x2;
        } else {
            a = x1;
        }
    }
    Ok(found)
}

/// The RMS of a sum of sinusoids of these amplitudes at distinct frequencies,
/// `sqrt(sum A_k^2 / 2)`.
pub fn rms_of(amplitudes: impl IntoIterator<Item = f64>) -> f64 {
    amplitudes
        .into_iter()
        .map(|a| 0.5 * a * a)
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_of_a_band_is_the_maximum_of_a_fine_scan() {
        // second method: 4000 log-spaced points over the same band
        for (m, top) in [(1, 2000.0), (3, 400.0), (5, 78.5), (5, 5000.0)] {
            let axis = AxisLoop {
                order: m,
                ..AxisLoop::paper(1.0, Some(50e-6)).unwrap()
            };
            let cl = axis.sampled().unwrap();
            let f = Forcing {
                label: "r".into(),
                force: 1.0,
                band: Band::WorstUpTo(top),
            };
            let p = price(&axis, &cl, &f).unwrap();
            let lo = top * BAND_DEPTH;
            let fine = (0..4000)
                .map(|k| gain(&axis, &cl, lo * (top / lo).powf(k as f64 / 3999.0)).unwrap())
                .fold(0.0, f64::max);
            assert!(
                p.error_amplitude >= fine * (1.0 - 1e-9),
                "{m} {top}: {p:?} {fine}"
            );
            assert!(
                p.error_amplitude <= fine * (1.0 + 1e-3),
                "{m} {top}: {p:?} {fine}"
            );
            assert!(p.omega <= top && p.omega >= lo);
        }
    }

    #[test]
    fn sinusoids_add_in_power() {
        assert!((rms_of([3.0, 4.0]) - 5.0 / 2f64.sqrt()).abs() < 1e-15);
    }
}
