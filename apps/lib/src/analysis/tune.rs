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
use crate::request::{range_check, AxisRequest, FromDesign, RequestError, Resolved};
use observer_design::limits::num;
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
        let modulus = cl
            .modulus_margin(axis.eps)
            .map_err(|e| e.to_string())?
            .value;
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

/// The most multiply-adds the moves of one [`tune_axis`] may take together (samples times
/// states squared, summed over the designs): about 3 s of CPU on a 2-core machine.
pub const MAX_MOVE_WORK: f64 = 4e9;

/// The eps range required without `--eps-range` and without an identified plant file.
pub const DEFAULT_EPS_RANGE: [f64; 2] = [0.8, 1.25];

/// How much wider than the identification's interval the mass range tuned for is: each
/// side of the interval `[M_lo, M_hi]` around the estimate `M` is multiplied by this, so
/// that a 95 % interval becomes about a 5.9-sigma range (the payload's own changes are the
/// engineer's to add with `--eps-range`).
pub const IDENTIFIED_SAFETY: f64 = 3.0;

/// The eps range of an identified plant file: with the model's mass `model` (kg), the
/// identified estimate `mass` and its interval `[lo, hi]`, the true mass is taken in
/// `[mass - s (mass - lo), mass + s (hi - mass)]` (`s` = [`IDENTIFIED_SAFETY`]) and eps =
/// model / true mass; a gain ripple of `sum |g_k| = spread` (the plant file's
/// `disturbance.gain_ripple`) moves the gain along the travel by up to `1 +- spread`, which
/// widens the range by that factor on each side. The range is widened to hold 1 (the model's
/// own gain), rounded outward to 4 significant digits and clipped to `--eps-range`'s limits,
/// `[1e-3, 1e3]`.
///
/// ```
/// use geso::analysis::tune::identified_eps_range;
/// // 2.5 kg within [2.49, 2.51]: the true mass in [2.47, 2.53], eps in
/// // [2.5 / 2.53, 2.5 / 2.47] = [0.98814.., 1.01214..]
/// assert_eq!(identified_eps_range(2.5, 2.5, [2.49, 2.51], 0.0), [0.9881, 1.013]);
/// // with a gain ripple of +-0.5 %: [0.98814.. x 0.995, 1.01214.. x 1.005]
/// assert_eq!(identified_eps_range(2.5, 2.5, [2.49, 2.51], 0.005), [0.9832, 1.018]);
/// ```
pub fn identified_eps_range(model: f64, mass: f64, [lo, hi]: [f64; 2], spread: f64) -> [f64; 2] {
    let light = mass - IDENTIFIED_SAFETY * (mass - lo).max(0.0);
    let heavy = mass + IDENTIFIED_SAFETY * (hi - mass).max(0.0);
    let spread = spread.clamp(0.0, 1.0);
    let high = if light > 0.0 {
        model / light * (1.0 + spread)
    } else {
        1e3
    };
    // 4 significant digits, rounded away from 1 (the range only grows)
    let round = |x: f64, up: bool| {
        let scale = 10f64.powi(3 - x.log10().floor() as i32);
        let y = x * scale;
        (if up { y.ceil() } else { y.floor() }) / scale
    };
    [
        round((model / heavy * (1.0 - spread)).clamp(1e-3, 1.0), false).clamp(1e-3, 1.0),
        round(high.clamp(1.0, 1e3), true).clamp(1.0, 1e3),
    ]
}

/// What [`tune_axis`] searches and requires (the command line's `geso tune` flags).
#[derive(Clone, Debug)]
pub struct TuneOptions {
    /// the smallest modulus margin accepted, in (0, 1]
    pub min_modulus: f64,
    /// the eps range that must stay stable, `[LOW, HIGH]`, LOW in [1e-3, 1], HIGH in [1, 1e3];
    /// `None`: from the plant file's identified mass interval ([`identified_eps_range`]),
    /// else [`DEFAULT_EPS_RANGE`]
    pub eps_range: Option<Vec<f64>>,
    /// the highest order tried, 1..=12
    pub max_order: usize,
    /// bandwidths tried, 2..=50, logarithmically spaced
    pub points: usize,
    /// the lowest bandwidth (rad/s), default 10
    pub min_bandwidth: Option<f64>,
    /// the highest bandwidth (rad/s), default `0.3 / T` (at most 1e6)
    pub max_bandwidth: Option<f64>,
}

impl Default for TuneOptions {
    fn default() -> Self {
        Self {
            min_modulus: 0.3,
            eps_range: None,
            max_order: 8,
            points: 25,
            min_bandwidth: None,
            max_bandwidth: None,
        }
    }
}

/// The outcome of [`tune_axis`].
#[derive(Debug)]
pub struct TuneOutcome {
    /// the axis (its order and bandwidth are the grid's; the law as resolved)
    pub resolved: Resolved,
    /// the eps range required (given, identified or the default)
    pub eps_range: [f64; 2],
    /// the bandwidth grid's ends (rad/s)
    pub bandwidth_grid: [f64; 2],
    /// `"min-bandwidth"` or `"max-bandwidth"` when the best design lies on that end of the
    /// grid (the optimum may lie beyond it), else `"inside"`
    pub best_on_grid_edge: &'static str,
    /// every design, accepted ones first by predicted RMS error; the first is accepted
    pub candidates: Vec<Candidate>,
}

/// `geso tune` on the axis of a request: every option checked against its range (errors
/// name the command line's flag), the grid searched, the best design accepted or the
/// request refused (code 1, naming the requirements).
///
/// ```
/// use geso::analysis::tune::{tune_axis, TuneOptions};
/// use geso::request::AxisRequest;
/// let opts = TuneOptions { max_order: 3, points: 5, ..TuneOptions::default() };
/// let out = tune_axis(&AxisRequest::default(), &opts).unwrap();
/// assert!(out.candidates[0].accepted);
/// assert_eq!(out.candidates.len(), 15);
/// ```
pub fn tune_axis(req: &AxisRequest, opts: &TuneOptions) -> Result<TuneOutcome, RequestError> {
    let Resolved {
        axis: base,
        noise,
        forcings,
        law_ratio,
        mut sources,
        plant_name,
        left_out,
        trajectory,
    } = req.resolve(5, 1e-3, None, FromDesign::default())?;
    if law_ratio.is_some() {
        if let Some(law) = sources.get_mut("law") {
            law.value = "w_c = w_o / 4 for each design".into();
        }
    }
    // along a move its own error ranks the designs; without one, noise or a force must
    if noise == 0.0 && forcings.iter().all(|f| f.force == 0.0) && trajectory.is_none() {
        return Err(RequestError::usage(
            "--plant: no sensor noise, no disturbance force and no move to trade the bandwidth against (every design predicts 0); give sensor.noise, a disturbance term, --noise or --trajectory",
        ));
    }
    let t = base.sample_time;
    range_check("--min-modulus", opts.min_modulus, 0.0, 1.0, true, "(0, 1]")?;
    let identified = req
        .plant
        .as_ref()
        .and_then(|p| p.params.identified.as_ref().map(|i| (p, i)));
    let ([lo, hi], eps_source) = match (&opts.eps_range, identified) {
        (Some(given), _) => match given[..] {
            [lo, hi] => ([lo, hi], "flag --eps-range".to_string()),
            _ => {
                return Err(RequestError::usage(format!(
                    "--eps-range: give two numbers LOW,HIGH ({} given)",
                    given.len()
                )))
            }
        },
        (None, Some((plant, id))) => {
            let spread = plant.params.gain_spread();
            let ripple = if spread > 0.0 {
                format!(
                    ", times 1 +- {} for the gain ripple along the travel (disturbance.gain_ripple)",
                    num(spread)
                )
            } else {
                String::new()
            };
            (
                identified_eps_range(base.mass, plant.params.mass, id.mass, spread),
                format!(
                    "{}: the model's mass {} kg over identified.mass [{}, {}] kg ({} % interval) widened {}x about the estimate {} kg{ripple}",
                    plant.label,
                    super::eps_range::sig7(base.mass),
                    super::eps_range::sig7(id.mass[0]),
                    super::eps_range::sig7(id.mass[1]),
                    num(100.0 * id.confidence),
                    num(IDENTIFIED_SAFETY),
                    super::eps_range::sig7(plant.params.mass)
                ),
            )
        }
        (None, None) => (DEFAULT_EPS_RANGE, "default".to_string()),
    };
    sources.insert(
        "eps_range".into(),
        crate::request::Sourced {
            value: format!("[{}, {}]", num(lo), num(hi)),
            source: eps_source,
        },
    );
    range_check("--eps-range LOW", lo, 1e-3, 1.0, false, "[1e-3, 1]")?;
    range_check("--eps-range HIGH", hi, 1.0, 1e3, false, "[1, 1e3]")?;
    if !(1..=12).contains(&opts.max_order) {
        return Err(RequestError::usage(format!(
            "--max-order {}: must be an integer in 1..=12",
            opts.max_order
        )));
    }
    if !(2..=50).contains(&opts.points) {
        return Err(RequestError::usage(format!(
            "--points {}: must be an integer in 2..=50",
            opts.points
        )));
    }
    let bottom = opts.min_bandwidth.unwrap_or(10.0);
    // 0.3 / T to 12 digits (3000, not 2999.9999999999995)
    let top = opts.max_bandwidth.unwrap_or_else(|| {
        format!("{:.11e}", (0.3 / t).min(1e6))
            .parse()
            .unwrap_or(1e6)
    });
    range_check("--min-bandwidth", bottom, 1e-3, 1e6, false, "[1e-3, 1e6]")?;
    range_check("--max-bandwidth", top, 1e-3, 1e6, false, "[1e-3, 1e6]")?;
    if top * t > 10.0 {
        return Err(RequestError::usage(format!(
            "--max-bandwidth {}: w_o T = {} must be <= 10",
            num(top),
            num(top * t)
        )));
    }
    if bottom >= top {
        return Err(RequestError::usage(format!(
            "--min-bandwidth {} must lie below the highest bandwidth tried, {} rad/s{}",
            num(bottom),
            num(top),
            if opts.max_bandwidth.is_none() {
                " (0.3 / T; set --max-bandwidth)"
            } else {
                ""
            }
        )));
    }
    let spec = TuneSpec {
        orders: (1..=opts.max_order).collect(),
        bandwidths: (0..opts.points)
            .map(|k| bottom * (top / bottom).powf(k as f64 / (opts.points - 1) as f64))
            .collect(),
        noise,
        forcings: forcings.clone(),
        law_ratio,
        min_modulus: opts.min_modulus,
        eps: (lo, hi),
        trajectory: trajectory.clone().map(|t| Move(std::sync::Arc::new(t))),
        ..TuneSpec::new(base.clone())
    };
    if let Some(m) = &spec.trajectory {
        // every design runs the move through its loop: about samples x n^2 multiply-adds
        // each, n <= m + 7 states; bounded so that a command stays within seconds
        let samples = (m.0.end() / spec.base.sample_time).floor() + 1.0;
        let n = (opts.max_order + 7) as f64;
        let work = samples * n * n * spec.orders.len() as f64 * spec.bandwidths.len() as f64;
        if work > MAX_MOVE_WORK {
            return Err(RequestError::usage(format!(
                "--trajectory: {} samples per design x {} designs is beyond the prediction budget ({} multiply-adds, about {} here); shorten the move, lengthen --sample-time, or lower --points or --max-order",
                num(samples),
                spec.orders.len() * spec.bandwidths.len(),
                num(MAX_MOVE_WORK),
                num((work / 1e9).ceil() * 1e9)
            )));
        }
    }
    let candidates = tune(&spec);
    if !candidates.first().is_some_and(|c| c.accepted) {
        return Err(RequestError {
            code: 1,
            message: format!(
                "no design of order 1..={} and bandwidth {}..{} rad/s is stable for eps in [{}, {}] with a modulus margin of at least {}",
                opts.max_order,
                num(bottom),
                num(top),
                num(lo),
                num(hi),
                num(opts.min_modulus)
            ),
        });
    }
    let w = candidates[0].bandwidth;
    let best_on_grid_edge = if w == spec.bandwidths[0] {
        "min-bandwidth"
    } else if w == spec.bandwidths[spec.bandwidths.len() - 1] {
        "max-bandwidth"
    } else {
        "inside"
    };
    Ok(TuneOutcome {
        resolved: Resolved {
            axis: base,
            noise,
            forcings,
            law_ratio,
            sources,
            plant_name,
            left_out,
            trajectory,
        },
        eps_range: [lo, hi],
        bandwidth_grid: [bottom, top],
        best_on_grid_edge,
        candidates,
    })
}

/// The design file of a tuned design: one axis of model mass `base.mass`, the design's
/// order, bandwidth and the sample time of `base`, the law it was tuned with (and the rule,
/// when it follows the bandwidth), the plant's name (what `geso tune -o FILE` writes).
pub fn design_file(
    base: &AxisLoop,
    best: &Candidate,
    law_ratio: Option<f64>,
    plant: Option<&str>,
) -> Result<observer_design::design_file::DesignFile, observer_design::DesignError> {
    use observer_design::design_file::{DesignFile, Law};
    let spec = observer_design::DesignSpec {
        order: best.order,
        axes: 1,
        bandwidth: Some(best.bandwidth),
        poles: None,
        input_gain: vec![1.0 / base.mass],
        kappa: 1.0,
        q: None,
        sample_time: Some(base.sample_time),
    };
    let mut file = DesignFile::new(&spec)?;
    file.law = Some(Law {
        kp: vec![best.law[0]],
        kd: vec![best.law[1]],
        rule: law_ratio.map(|_| "geso tune: w_c = w_o / 4, k_p = w_c^2, k_d = 2 w_c".to_string()),
    });
    file.plant = plant.map(str::to_string);
    Ok(file)
}
