//! `geso analyze`'s report of one axis, for the command line and the Python package: the
//! axis resolved from a request ([`crate::request`]) and an observer (a bandwidth, poles or
//! a design file), the sampled and the continuous-time loop analysed.
//!
//! ```
//! use geso::analysis::report::{analyze, resolve_observer, Observer};
//! use geso::request::AxisRequest;
//! let observer = Observer::Bandwidth { order: 5, bandwidth: 300.0 };
//! let r = resolve_observer(&AxisRequest::default(), &observer, None).unwrap();
//! let rep = analyze(&r).unwrap();
//! assert!(rep.sampled.stable);
//! ```

use super::eps_range::EpsRange;
use super::forcing::{price, Priced};
use super::loop_model::{ClosedLoop, LoopError};
use super::noise::{noise_rms, NoiseRms};
use super::response::{Margins, Responses, RESPONSES};
use crate::request::{range_check, AxisRequest, FromDesign, RequestError, Resolved, Sourced};
use observer_design::design_file::DesignFile;
use observer_design::limits::num;
use observer_design::PoleSet;
use serde::Serialize;

/// Everything `geso analyze` reports for one loop.
#[derive(Debug, Serialize)]
pub struct LoopReport {
    /// whether the loop is stable at `--eps`
    pub stable: bool,
    /// the segment of eps containing `--eps` on which stability is constant: `low` and
    /// `high`, each a crossing or, with `low_is_bound` / `high_is_bound`, as far as the
    /// analysis resolved it (down to 1e-6; a stable segment always has a located `high`),
    /// and `nominal_stable`
    pub eps_range: EpsRange,
    /// every stability crossing in eps, ascending
    pub eps_crossings: Vec<f64>,
    /// margins at the plant input
    pub margins: Margins,
    /// closed-loop poles `[re, im]` (z for the sampled loop, s in rad/s for the continuous
    /// one)
    pub closed_loop_poles: Vec<[f64; 2]>,
    /// frequency responses (names in `responses`)
    pub frequency_response: Responses,
    /// the names of `frequency_response.values`
    pub responses: Vec<String>,
    /// RMS response to white sensor noise (sampled loop only)
    pub noise: Option<NoiseRms>,
    /// the steady error of each sinusoidal input force (sampled loop only)
    pub ripple: Vec<Priced>,
    /// the move of `--trajectory` in the linear loop (sampled loop only)
    pub move_error: Option<super::tracking::MoveError>,
    /// the RMS tracking error predicted from the move, the noise and the forces together,
    /// `sqrt(move^2 + noise^2 + sum e_k^2 / 2)` (sampled loop only)
    pub predicted_rms_error: Option<f64>,
}

/// The report of `geso analyze`.
#[derive(Debug, Serialize)]
pub struct AnalyzeReport {
    /// the loop analysed
    pub axis: AxisSpec,
    /// the sampled loop
    pub sampled: LoopReport,
    /// the continuous-time loop of the paper (observer (7), law (10) without the hold)
    pub continuous: LoopReport,
}

/// The inputs, as analysed.
#[derive(Debug, Serialize)]
pub struct AxisSpec {
    /// m
    pub order: usize,
    /// rad/s (when `poles` is null)
    pub bandwidth: f64,
    /// the explicit observer poles `[re, im]` (rad/s), if any
    pub poles: Option<Vec<[f64; 2]>>,
    /// s
    pub sample_time: f64,
    /// kg
    pub mass: f64,
    /// N s/m
    pub damping: f64,
    /// plant gain over model gain
    pub eps: f64,
    /// s, 0 = none
    pub lag: f64,
    /// the sensor delay (samples; sampled loop)
    pub measurement_delay: usize,
    /// 1/s^2
    pub kp: f64,
    /// 1/s
    pub kd: f64,
    /// `interval` or `hold`
    pub compensation: String,
    /// `geso` or `pdff`
    pub controller: String,
    /// the plant file's axis name, if one was read
    pub plant: Option<String>,
    /// where every value came from (flag, design file, plant file, a named rule or the
    /// paper's stage)
    pub sources: std::collections::BTreeMap<String, Sourced>,
    /// what the plant file holds that the linear analysis leaves out
    pub left_out: Vec<String>,
}

/// One failure of the analysis as a one-line failure of the request (code 1: the request
/// was valid).
pub fn failed(e: LoopError) -> RequestError {
    match e {
        LoopError::Parameter { .. } => RequestError::usage(e.to_string()),
        _ => RequestError {
            code: 1,
            message: format!("the analysis failed: {e}"),
        },
    }
}

fn report(
    cl: &ClosedLoop,
    eps: f64,
    noise: f64,
    ripple: Vec<Priced>,
    trajectory: Option<&stage_model::tabulated::Tabulated>,
) -> Result<LoopReport, RequestError> {
    let move_error = match (trajectory, cl.sample_time) {
        (Some(t), Some(_)) if cl.is_stable() => {
            Some(super::tracking::move_error(cl, t, 0).map_err(failed)?)
        }
        _ => None,
    };
    let (margins, range) = cl.margins(eps).map_err(failed)?;
    let top = cl.top_frequency() * 0.9999;
    let frequency_response = cl.responses(eps, (1e-5 * top).min(0.1), top, 400);
    let mut poles = cl.poles().map_err(failed)?;
    poles.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    let noise = match cl.sample_time {
        Some(_) if cl.is_stable() => Some(noise_rms(cl, noise).map_err(failed)?),
        _ => None,
    };
    Ok(LoopReport {
        stable: cl.is_stable(),
        eps_crossings: range.crossings.clone(),
        eps_range: range,
        margins,
        closed_loop_poles: poles.iter().map(|z| [z.re, z.im]).collect(),
        frequency_response,
        responses: RESPONSES.iter().map(|s| s.to_string()).collect(),
        predicted_rms_error: noise.as_ref().map(|n| {
            n.position
                .hypot(super::forcing::rms_of(
                    ripple.iter().map(|r| r.error_amplitude),
                ))
                .hypot(move_error.map_or(0.0, |m| m.rms))
        }),
        move_error,
        noise,
        ripple: if cl.is_stable() { ripple } else { Vec::new() },
    })
}

/// The observer of an analysis.
#[derive(Clone, Debug)]
pub enum Observer {
    /// all `order + 2` poles at `-bandwidth`
    Bandwidth {
        /// m
        order: usize,
        /// w_o (rad/s)
        bandwidth: f64,
    },
    /// explicit poles (`order + 2` of them)
    Poles {
        /// m
        order: usize,
        /// the poles (rad/s)
        poles: PoleSet,
    },
    /// axis `axis` of a design file (default 1, y, for a 3-axis design, else 0): its order,
    /// poles, input gain, sample time and the law it carries
    Design {
        /// the file, read
        file: Box<DesignFile>,
        /// the axis
        axis: Option<usize>,
        /// how to name it in messages (`--design d.json`)
        label: String,
    },
}

/// The axis loop of `observer` around the axis of `req` at `eps` (default: the plant's).
pub fn resolve_observer(
    req: &AxisRequest,
    observer: &Observer,
    eps: Option<f64>,
) -> Result<Resolved, RequestError> {
    let (file, index, label) = match observer {
        Observer::Bandwidth { order, bandwidth } => {
            return req.resolve(*order, *bandwidth, eps, FromDesign::default())
        }
        Observer::Poles { order, poles } => {
            // the sample time first (the poles' check needs it), then the axis whose rule
            // law follows w_o = max|s|
            let t = req.resolve(*order, 1e-3, eps, FromDesign::default())?;
            check_poles(poles, *order, t.axis.sample_time, "--poles")?;
            let mut r = req.resolve(*order, poles.max_modulus(), eps, FromDesign::default())?;
            r.axis.poles = Some(poles.clone());
            return Ok(r);
        }
        Observer::Design { file, axis, label } => (file, axis, label),
    };
    let design = &file.design;
    let bad = |rule: String| RequestError::usage(format!("{label}: {rule}"));
    let index = index.unwrap_or(if design.axes == 3 { 1 } else { 0 });
    if index >= design.axes || index >= design.poles.len() || index >= design.input_gain.len() {
        return Err(RequestError::usage(format!(
            "--axis {index}: the design has {} (0..={})",
            observer_design::limits::count(design.axes, "axis", "axes"),
            design.axes.saturating_sub(1)
        )));
    }
    let Some(discrete) = &design.discrete else {
        return Err(bad(
            "the design has no sample time; design it with --sample-time".into(),
        ));
    };
    range_check(
        "--design sample time",
        discrete.sample_time,
        1e-7,
        1e-2,
        false,
        "[1e-7, 1e-2] s",
    )?;
    let beta = design.input_gain[index];
    if !(beta.is_finite() && (1e-6..=1e6).contains(&beta)) {
        return Err(bad(format!(
            "input gain {} of axis {index}: must be in [1e-6, 1e6] (a positive beta = 1 / mass)",
            num(beta)
        )));
    }
    let poles = design.poles[index].clone();
    check_poles(&poles, design.order, discrete.sample_time, "--design")?;
    let mut r = req.resolve(
        design.order,
        poles.max_modulus(),
        eps,
        FromDesign {
            input_gain: Some(beta),
            sample_time: Some(discrete.sample_time),
            law: file.law.as_ref().and_then(|l| l.axis(index)),
        },
    )?;
    r.axis.poles = Some(poles);
    Ok(r)
}

/// The linear analysis of one axis (what `geso analyze` reports): the sampled and the
/// continuous-time loop's stable eps range, margins, poles, frequency responses, and for the
/// sampled loop the noise, the forces and the move.
pub fn analyze(resolved: &Resolved) -> Result<AnalyzeReport, RequestError> {
    let axis = &resolved.axis;
    let sampled = axis.sampled().map_err(failed)?;
    let continuous = axis.continuous().map_err(failed)?;
    let mut priced = Vec::new();
    if sampled.is_stable() {
        for f in &resolved.forcings {
            priced.push(price(axis, &sampled, f).map_err(failed)?);
        }
    }
    Ok(AnalyzeReport {
        axis: AxisSpec {
            order: axis.order,
            bandwidth: axis.bandwidth,
            poles: axis
                .poles
                .as_ref()
                .map(|p| p.as_slice().iter().map(|z| [z.re, z.im]).collect()),
            sample_time: axis.sample_time,
            mass: axis.mass,
            damping: axis.damping,
            eps: axis.eps,
            lag: axis.lag.unwrap_or(0.0),
            measurement_delay: axis.measurement_delay,
            kp: axis.kp,
            kd: axis.kd,
            compensation: format!("{:?}", axis.compensation).to_lowercase(),
            controller: format!("{:?}", axis.controller).to_lowercase(),
            plant: resolved.plant_name.clone(),
            sources: resolved.sources.clone(),
            left_out: resolved.left_out.clone(),
        },
        sampled: report(
            &sampled,
            axis.eps,
            resolved.noise,
            priced,
            resolved.trajectory.as_ref(),
        )?,
        continuous: report(&continuous, axis.eps, resolved.noise, Vec::new(), None)?,
    })
}

/// The keys of an [`AnalyzeReport`] that may be `null` (a margin that does not exist, the
/// noise and forces of the continuous or an unstable loop, an axis without a plant file).
pub const NULLABLE: [&str; 10] = [
    "gain_db",
    "gain_low_db",
    "phase_deg",
    "delay_s",
    "noise",
    "ripple",
    "predicted_rms_error",
    "move_error",
    "plant",
    "poles",
];

/// `m + 2` poles of modulus in [1e-3, 1e6] with `max|s| T <= 10`.
pub fn check_poles(poles: &PoleSet, order: usize, t: f64, flag: &str) -> Result<(), RequestError> {
    if poles.len() != order + 2 {
        return Err(RequestError::usage(format!(
            "{flag}: {} poles for order {order}; give m + 2 = {}",
            poles.len(),
            order + 2
        )));
    }
    for s in poles.as_slice() {
        let r = s.norm();
        if !(1e-3..=1e6).contains(&r) {
            return Err(RequestError::usage(format!(
                "{flag}: the pole {} has modulus {}; every |s| must be in [1e-3, 1e6] rad/s",
                observer_design::poles::format_pole(*s),
                num(r)
            )));
        }
    }
    if poles.max_modulus() * t > 10.0 {
        return Err(RequestError::usage(format!(
            "{flag}: max|s| T = {} must be <= 10",
            num(poles.max_modulus() * t)
        )));
    }
    Ok(())
}
