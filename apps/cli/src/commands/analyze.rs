//! `geso analyze`: the linear analysis of one axis of the loop (`geso::analysis`): the
//! stable range of the input-gain error, margins at the plant input, closed-loop poles,
//! frequency responses, the RMS response to sensor noise, and a Bode figure.

use crate::output::{reserve_in, Batch};
use crate::plant_args::{failure, PlantArgs};
use crate::report::figure;
use crate::Failure;
use clap::{Args, ValueEnum};
use geso::analysis::report::{
    analyze, resolve_observer, AnalyzeReport, LoopReport, Observer, NULLABLE,
};
use geso::plots::{draw, Panel, Series};
use observer_design::limits::num;
use observer_design::PoleSet;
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

/// `geso analyze`.
/// The observer of the flags: `--design`, `--poles` or `--order` with `--bandwidth`.
fn observer_of(args: &AnalyzeArgs) -> Result<Observer, Failure> {
    if let Some(path) = &args.design {
        let file = crate::commands::design::read_design_file(path, "--design")?;
        return Ok(Observer::Design {
            file: Box::new(file),
            axis: args.axis,
            label: format!("--design {}", path.display()),
        });
    }
    if args.axis.is_some() {
        return Err(Failure::usage("--axis: needs --design"));
    }
    let Some(text) = &args.poles else {
        return Ok(Observer::Bandwidth {
            order: args.order,
            bandwidth: args.bandwidth,
        });
    };
    if text.len() > 4096 {
        return Err(Failure::usage(format!(
            "--poles: the list is {} characters long; at most 4096",
            text.len()
        )));
    }
    if !(1..=12).contains(&args.order) {
        return Err(Failure::usage(format!(
            "--order {}: must be an integer in 1..=12",
            args.order
        )));
    }
    let poles =
        PoleSet::parse_list(text).map_err(|e| Failure::usage(format!("--poles {text:?}: {e}")))?;
    Ok(Observer::Poles {
        order: args.order,
        poles,
    })
}

/// `geso analyze`.
pub fn run(args: &AnalyzeArgs) -> Result<(), Failure> {
    let observer = observer_of(args)?;
    let resolved =
        resolve_observer(&args.plant.request()?, &observer, args.eps).map_err(failure)?;
    let mut outputs = match &args.out {
        Some(dir) => reserve_in(dir, &["bode.png".to_string()], "--out")?,
        None => Vec::new(),
    };
    let rep = analyze(&resolved).map_err(failure)?;
    let value = serde_json::to_value(&rep).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    crate::honest::check_json(&value, "the analysis", &NULLABLE)?;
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
    if a.measurement_delay > 0 {
        s.push_str(
            "\nnote: the continuous-time loop has no --delay (a delay of whole samples is a sampled-data notion): its column is the loop without it\n",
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
