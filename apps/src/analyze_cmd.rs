//! `geso analyze`: the linear analysis of one axis of the loop (`geso::analysis`): the
//! stable range of the input-gain error, margins at the plant input, closed-loop poles,
//! frequency responses, the RMS response to sensor noise, and a Bode figure.

use crate::output::{reserve_in, Batch};
use crate::plant_args::{range_check, FromDesign, PlantArgs, Resolved, Sourced};
use crate::simulate_cmd::figure;
use crate::Failure;
use clap::{Args, ValueEnum};
use geso::analysis::eps_range::EpsRange;
use geso::analysis::forcing::{price, Priced};
use geso::analysis::loop_model::{ClosedLoop, LoopError};
use geso::analysis::noise::{noise_rms, NoiseRms};
use geso::analysis::response::{Margins, Responses, RESPONSES};
use geso::plots::{draw, Panel, Series};
use observer_design::limits::num;
use observer_design::PoleSet;
use serde::Serialize;
use std::path::PathBuf;

/// Output formats.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum AnalyzeFormat {
    /// A table for people.
    Table,
    /// JSON (everything, with the frequency responses).
    Json,
    /// TOML (the same as JSON; what JSON writes as null is left out, or "none" inside an
    /// array).
    Toml,
}

/// `geso analyze` arguments.
#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Disturbance model order m, in 1..=12.
    #[arg(long, short = 'm', default_value_t = 5, allow_hyphen_values = true)]
    pub order: usize,
    /// Observer bandwidth w_o in rad/s, in [1e-3, 1e6] with w_o T <= 10: all m + 2 poles
    /// at -w_o.
    #[arg(long, short = 'w', default_value_t = 300.0, allow_hyphen_values = true)]
    pub bandwidth: f64,
    /// Explicit observer poles in rad/s instead of --bandwidth: m + 2 of them, comma
    /// separated, complex ones as conjugate pairs ("-300,-400+100i,-400-100i,..."), every
    /// |s| in [1e-3, 1e6] with max|s| T <= 10.
    #[arg(
        long,
        short = 'p',
        conflicts_with = "bandwidth",
        allow_hyphen_values = true
    )]
    pub poles: Option<String>,
    /// A design file written by `geso design --sample-time T -o FILE` (JSON, or TOML when
    /// FILE ends in `.toml`): the order, poles, input gain (the model mass is 1 / beta) and
    /// sample time of axis --axis.
    #[arg(long, conflicts_with_all = ["order", "bandwidth", "poles", "sample_time", "mass", "input_gain"])]
    pub design: Option<PathBuf>,
    /// The axis of --design, from 0; default 1 (y) for a 3-axis design, else 0.
    #[arg(long)]
    pub axis: Option<usize>,
    /// The plant's input gain over the model's, eps, in [1e-3, 1e3], at which the margins,
    /// poles and responses are taken; default M / mass of --plant, else 1.
    #[arg(long, allow_hyphen_values = true)]
    pub eps: Option<f64>,
    #[command(flatten)]
    pub plant: PlantArgs,
    /// Output format.
    #[arg(long, short = 'f', value_enum, default_value_t = AnalyzeFormat::Table)]
    pub format: AnalyzeFormat,
    /// Folder for bode.png (magnitude and phase of every response, margins marked); no
    /// figure without it.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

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
    pub move_error: Option<geso::analysis::tracking::MoveError>,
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
    /// one-sample measurement delay (sampled loop)
    pub measurement_delay: bool,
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

/// JSON's `null` has no TOML form: keys with it are left out, array entries become `"none"`.
fn without_nulls(v: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    match v {
        Value::Object(map) => Value::Object(
            map.into_iter()
                .filter(|(_, x)| !x.is_null())
                .map(|(k, x)| (k, without_nulls(x)))
                .collect(),
        ),
        Value::Array(items) => Value::Array(
            items
                .into_iter()
                .map(|x| {
                    if x.is_null() {
                        Value::from("none")
                    } else {
                        without_nulls(x)
                    }
                })
                .collect(),
        ),
        x => x,
    }
}

/// One failure of the analysis as a one-line failure of the command (exit 1: the request
/// was valid).
pub fn failed(e: LoopError) -> Failure {
    match e {
        LoopError::Parameter { .. } => Failure::usage(e.to_string()),
        _ => Failure {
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
) -> Result<LoopReport, Failure> {
    let move_error = match (trajectory, cl.sample_time) {
        (Some(t), Some(_)) if cl.is_stable() => {
            Some(geso::analysis::tracking::move_error(cl, t, 0).map_err(failed)?)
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
                .hypot(geso::analysis::forcing::rms_of(
                    ripple.iter().map(|r| r.error_amplitude),
                ))
                .hypot(move_error.map_or(0.0, |m| m.rms))
        }),
        move_error,
        noise,
        ripple: if cl.is_stable() { ripple } else { Vec::new() },
    })
}

/// The axis loop of the flags: `--design` (its order, poles, mass, sample time and law), or
/// `--order` with `--bandwidth` or `--poles`; the plant from `--plant` or the flags.
fn loop_of(args: &AnalyzeArgs) -> Result<Resolved, Failure> {
    let plant = &args.plant;
    let Some(path) = &args.design else {
        let mut r = plant.resolve(args.order, args.bandwidth, args.eps, FromDesign::default())?;
        if let Some(text) = &args.poles {
            if text.len() > 4096 {
                return Err(Failure::usage(format!(
                    "--poles: the list is {} characters long; at most 4096",
                    text.len()
                )));
            }
            let poles = PoleSet::parse_list(text)
                .map_err(|e| Failure::usage(format!("--poles {text:?}: {e}")))?;
            check_poles(&poles, args.order, r.axis.sample_time, "--poles")?;
            r.axis.poles = Some(poles);
        }
        if args.axis.is_some() {
            return Err(Failure::usage("--axis: needs --design"));
        }
        return Ok(r);
    };
    let file = crate::design_cmd::read_design_file(path, "--design")?;
    let design = &file.design;
    let bad = |rule: String| Failure::usage(format!("--design {}: {rule}", path.display()));
    let index = args.axis.unwrap_or(if design.axes == 3 { 1 } else { 0 });
    if index >= design.axes || index >= design.poles.len() || index >= design.input_gain.len() {
        return Err(Failure::usage(format!(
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
    let mut r = plant.resolve(
        design.order,
        poles.max_modulus(),
        args.eps,
        FromDesign {
            input_gain: Some(beta),
            sample_time: Some(discrete.sample_time),
            law: file.law.as_ref().and_then(|l| l.axis(index)),
        },
    )?;
    r.axis.poles = Some(poles);
    Ok(r)
}

/// `m + 2` poles of modulus in [1e-3, 1e6] with `max|s| T <= 10`.
fn check_poles(poles: &PoleSet, order: usize, t: f64, flag: &str) -> Result<(), Failure> {
    if poles.len() != order + 2 {
        return Err(Failure::usage(format!(
            "{flag}: {} poles for order {order}; give m + 2 = {}",
            poles.len(),
            order + 2
        )));
    }
    for s in poles.as_slice() {
        let r = s.norm();
        if !(1e-3..=1e6).contains(&r) {
            return Err(Failure::usage(format!(
                "{flag}: the pole {} has modulus {}; every |s| must be in [1e-3, 1e6] rad/s",
                observer_design::poles::format_pole(*s),
                num(r)
            )));
        }
    }
    if poles.max_modulus() * t > 10.0 {
        return Err(Failure::usage(format!(
            "{flag}: max|s| T = {} must be <= 10",
            num(poles.max_modulus() * t)
        )));
    }
    Ok(())
}

/// `geso analyze`.
pub fn run(args: &AnalyzeArgs) -> Result<(), Failure> {
    let resolved = loop_of(args)?;
    let axis = &resolved.axis;
    let plant = &args.plant;
    let mut outputs = match &args.out {
        Some(dir) => reserve_in(dir, &["bode.png".to_string()], "--out")?,
        None => Vec::new(),
    };
    let sampled = axis.sampled().map_err(failed)?;
    let continuous = axis.continuous().map_err(failed)?;
    let rep = AnalyzeReport {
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
            compensation: format!("{:?}", plant.compensation).to_lowercase(),
            controller: format!("{:?}", plant.controller).to_lowercase(),
            plant: resolved.plant_name.clone(),
            sources: resolved.sources.clone(),
            left_out: resolved.left_out.clone(),
        },
        sampled: report(
            &sampled,
            axis.eps,
            resolved.noise,
            {
                let mut priced = Vec::new();
                if sampled.is_stable() {
                    for f in &resolved.forcings {
                        priced.push(price(axis, &sampled, f).map_err(failed)?);
                    }
                }
                priced
            },
            resolved.trajectory.as_ref(),
        )?,
        continuous: report(&continuous, axis.eps, resolved.noise, Vec::new(), None)?,
    };
    let value = serde_json::to_value(&rep).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    crate::honest::check_json(
        &value,
        "the analysis",
        &[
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
        ],
    )?;
    let text = match args.format {
        AnalyzeFormat::Table => table(&rep),
        AnalyzeFormat::Json => format!(
            "{}\n",
            serde_json::to_string_pretty(&value).map_err(|e| Failure {
                code: 1,
                message: e.to_string(),
            })?
        ),
        AnalyzeFormat::Toml => toml::to_string(&without_nulls(value))
            .map(|t| observer_design::limits::toml_exponent_form(&t))
            .map_err(|e| Failure {
                code: 1,
                message: format!("TOML output: {e}"),
            })?,
    };
    if let Some(out) = outputs.pop() {
        let mut batch = Batch::new();
        let _ = figure(out, &mut batch, |path| bode(path, &rep))?;
        batch.commit()?;
    }
    crate::print_out(&text)
}

fn margin_text(m: &Option<geso::analysis::response::Margin>, unit: &str) -> String {
    match m {
        Some(m) if unit == "s" => format!("{:.4e} {unit} at {:.1} rad/s", m.value, m.omega),
        Some(m) => format!("{:.4} {unit} at {:.1} rad/s", m.value, m.omega),
        None => "none".into(),
    }
}

/// The pole with the largest `key` (modulus for `z`, real part for `s`) as `re+imi`.
fn nearest(poles: &[[f64; 2]], key: impl Fn(&[f64; 2]) -> f64) -> String {
    poles
        .iter()
        .max_by(|a, b| key(a).total_cmp(&key(b)))
        .map_or("none".into(), |z| format!("{:.6}{:+.6}i", z[0], z[1]))
}

fn table(rep: &AnalyzeReport) -> String {
    let a = &rep.axis;
    let observer = match &a.poles {
        Some(p) => format!(
            "poles {}",
            p.iter()
                .map(
                    |z| observer_design::poles::format_pole(num_complex::Complex64::new(
                        z[0], z[1]
                    ))
                )
                .collect::<Vec<_>>()
                .join(",")
        ),
        None => format!("w_o = {} rad/s", num(a.bandwidth)),
    };
    let mut s = format!(
        "loop: m = {}, {observer}, T = {} s, M = {} kg, D = {} N s/m, eps = {}, lag = {} s, kp = {}, kd = {}, {} compensation, {}\n\n",
        a.order,
        num(a.sample_time),
        num(a.mass),
        num(a.damping),
        num(a.eps),
        num(a.lag),
        geso::analysis::eps_range::sig7(a.kp),
        geso::analysis::eps_range::sig7(a.kd),
        a.compensation,
        a.controller
    );
    s.push_str("| | sampled loop | continuous-time loop |\n|---|---|---|\n");
    let both = |f: &dyn Fn(&LoopReport) -> String| (f(&rep.sampled), f(&rep.continuous));
    let rows: Vec<(&str, (String, String))> = vec![
        ("stable eps range", both(&|r| r.eps_range.describe())),
        (
            "stable at this eps",
            both(&|r| {
                if r.stable {
                    "yes"
                } else {
                    "NO: the margins below describe an unstable loop"
                }
                .into()
            }),
        ),
        (
            "gain margin (up)",
            both(&|r| margin_text(&r.margins.gain_db, "dB")),
        ),
        (
            "gain margin (down)",
            both(&|r| margin_text(&r.margins.gain_low_db, "dB")),
        ),
        (
            "phase margin",
            both(&|r| margin_text(&r.margins.phase_deg, "deg")),
        ),
        (
            "delay margin",
            both(&|r| margin_text(&r.margins.delay_s, "s")),
        ),
        (
            "modulus margin (1 / max of the sensitivity)",
            both(&|r| {
                format!(
                    "{:.4} at {:.1} rad/s",
                    r.margins.modulus.value, r.margins.modulus.omega
                )
            }),
        ),
        (
            "pole nearest the stability boundary",
            (
                nearest(&rep.sampled.closed_loop_poles, |z| z[0].hypot(z[1])),
                nearest(&rep.continuous.closed_loop_poles, |z| z[0]),
            ),
        ),
    ];
    for (name, (x, y)) in rows {
        s.push_str(&format!("| {name} | {x} | {y} |\n"));
    }
    if a.measurement_delay {
        s.push_str(
            "\nnote: the continuous-time loop has no --delay (a one-sample delay is a sampled-data notion): its column is the loop without it\n",
        );
    }
    if let Some(n) = &rep.sampled.noise {
        s.push_str(&format!(
            "\nwhite sensor noise of {} m: RMS position error {:.4e} m, RMS force {:.4e} N (sampled loop)\n",
            num(n.sigma),
            n.position,
            n.force
        ));
    }
    for r in &rep.sampled.ripple {
        s.push_str(&format!(
            "{} of {} N at {:.4} rad/s: steady error amplitude {:.4e} m (sampled loop)\n",
            r.label,
            num(r.force),
            r.omega,
            r.error_amplitude
        ));
    }
    if let Some(m) = &rep.sampled.move_error {
        s.push_str(&format!(
            "the move of --trajectory: RMS error {:.4e} m, max {:.4e} m over {} samples (sampled loop, linear)\n",
            m.rms, m.max, m.samples
        ));
    }
    if let Some(e) = rep.sampled.predicted_rms_error {
        s.push_str(&format!(
            "predicted RMS tracking error from these together: {e:.4e} m (sampled loop)\n"
        ));
    }
    s.push_str("\nvalues and their sources:\n");
    for (name, v) in &a.sources {
        s.push_str(&format!("  {name} = {} ({})\n", v.value, v.source));
    }
    for l in &a.left_out {
        s.push_str(&format!("  left out of the linear analysis: {l}\n"));
    }
    s
}

/// The Bode figure: magnitude (dB) and phase (deg) of every response of the sampled loop
/// over log10 of the frequency, with the gain crossover, the phase crossovers and the
/// modulus margin's frequency marked as vertical lines.
fn bode(path: &std::path::Path, rep: &AnalyzeReport) -> Result<Option<String>, String> {
    let r = &rep.sampled;
    let fr = &r.frequency_response;
    let x: Vec<f64> = fr.omega.iter().map(|w| w.log10()).collect();
    let mut mag = Vec::new();
    let mut phase = Vec::new();
    let units = ["m/N", "m/m", "N/m", "m/m", "1"];
    for ((name, values), unit) in r.responses.iter().zip(&fr.values).zip(units) {
        let pts = |f: &dyn Fn(&[f64; 2]) -> f64| -> Vec<(f64, f64)> {
            x.iter().zip(values).map(|(x, v)| (*x, f(v))).collect()
        };
        mag.push(Series {
            label: format!("{name} ({unit})"),
            points: pts(&|v| 20.0 * v[0].hypot(v[1]).max(1e-300).log10()),
        });
        phase.push(Series {
            label: name.clone(),
            points: pts(&|v| v[1].atan2(v[0]).to_degrees()),
        });
    }
    let (lo, hi) = mag
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let m = &r.margins;
    for (label, w) in [
        (
            "gain crossover (phase margin)",
            m.phase_deg.map(|p| p.omega),
        ),
        (
            "phase crossover (gain margin up)",
            m.gain_db.map(|p| p.omega),
        ),
        (
            "phase crossover (gain margin down)",
            m.gain_low_db.map(|p| p.omega),
        ),
        ("max |S| (modulus margin)", Some(m.modulus.omega)),
    ] {
        if let Some(w) = w {
            mag.push(Series {
                label: format!("{label}, {w:.0} rad/s"),
                points: vec![(w.log10(), lo), (w.log10(), hi)],
            });
        }
    }
    draw(
        path,
        &format!(
            "Sampled loop: m = {}, w_o = {} rad/s, T = {} s, eps = {}",
            rep.axis.order, rep.axis.bandwidth, rep.axis.sample_time, rep.axis.eps
        ),
        "log10 frequency (rad/s)",
        &[
            Panel {
                ylabel: "magnitude (dB)".into(),
                series: mag,
            },
            Panel {
                ylabel: "phase (deg)".into(),
                series: phase,
            },
        ],
    )
}
