//! `geso analyze`: the linear analysis of one axis of the loop (`geso::analysis`): the
//! stable range of the input-gain error, margins at the plant input, closed-loop poles,
//! frequency responses, the RMS response to sensor noise, and a Bode figure.

use crate::output::{reserve_in, Batch};
use crate::simulate_cmd::figure;
use crate::Failure;
use clap::{Args, ValueEnum};
use geso::analysis::eps_range::EpsRange;
use geso::analysis::loop_model::{AxisLoop, ClosedLoop, LoopError};
use geso::analysis::noise::{noise_rms, NoiseRms};
use geso::analysis::response::{Margins, Responses, RESPONSES};
use geso::control::{Compensation, ControllerKind};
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

/// Compensation of the sampled law.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum CompensationArg {
    /// the interval average of the disturbance estimate (the default of `geso simulate`)
    Interval,
    /// the estimate held over the interval
    Hold,
}

/// Control law.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ControllerArg {
    /// law (10) with the GESO
    Geso,
    /// PD with acceleration feed-forward
    Pdff,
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
    /// poles and responses are taken.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub eps: f64,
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

/// The plant, the law, the sample time and the stated noise and ripple: shared by `geso
/// analyze` and `geso tune`.
#[derive(Args, Debug)]
pub struct PlantArgs {
    /// Sample time T in seconds, in [1e-7, 1e-2].
    #[arg(long, short = 't', default_value_t = 1e-4, allow_hyphen_values = true)]
    pub sample_time: f64,
    /// Nominal mass M of the model and the law (kg, or kg m^2 for a yaw axis), in
    /// [1e-6, 1e6]; default the stage's 8 kg mover.
    #[arg(long, default_value_t = 8.0, allow_hyphen_values = true)]
    pub mass: f64,
    /// The model's input gain beta = 1 / M instead of --mass (as `geso design -b`, one
    /// axis), in [1e-6, 1e6].
    #[arg(long, short = 'b', conflicts_with = "mass", allow_hyphen_values = true)]
    pub input_gain: Option<f64>,
    /// Plant viscous damping D in N s/m, in [0, 1e6]; default 2.5, the stage's lumped
    /// damping plus its eddy currents.
    #[arg(long, default_value_t = 2.5, allow_hyphen_values = true)]
    pub damping: f64,
    /// Current-loop time constant in seconds, in [0, 1] (0 = no lag); default the stage's
    /// 50 us.
    #[arg(long, default_value_t = 50e-6, allow_hyphen_values = true)]
    pub lag: f64,
    /// The sensor delivers the position one sample late (the stage file's `sensor.delay`).
    #[arg(long)]
    pub delay: bool,
    /// Position gain kp of law (10) in 1/s^2, in (0, 1e12]; default the paper's (4 pi)^2.
    #[arg(long, allow_hyphen_values = true)]
    pub kp: Option<f64>,
    /// Velocity gain kd of law (10) in 1/s, in (0, 1e6]; default the paper's 2 (0.7) (4 pi).
    #[arg(long, allow_hyphen_values = true)]
    pub kd: Option<f64>,
    /// Disturbance estimate the sampled law subtracts over each hold interval.
    #[arg(long, value_enum, default_value_t = CompensationArg::Interval)]
    pub compensation: CompensationArg,
    /// Control law.
    #[arg(long, value_enum, default_value_t = ControllerArg::Geso)]
    pub controller: ControllerArg,
    /// Standard deviation of white sensor noise in m, in [0, 1e-3]: the predicted RMS
    /// position error and force it causes.
    #[arg(long, default_value_t = 1e-9, allow_hyphen_values = true)]
    pub noise: f64,
    /// Frequency of a sinusoidal input force in rad/s, in [1e-3, 1e6]: the steady error
    /// amplitude it causes. A force-ripple harmonic k of magnet period p at speed v lies at
    /// 2 pi k v / p; default 78.5 rad/s, the 4th harmonic of the stage's 32 mm magnets at
    /// 0.1 m/s.
    #[arg(
        long,
        default_value_t = 78.539_816_339_744_83,
        allow_hyphen_values = true
    )]
    pub ripple_frequency: f64,
    /// Amplitude of that force in N, in [0, 1e6].
    #[arg(long, default_value_t = 0.05, allow_hyphen_values = true)]
    pub ripple_force: f64,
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
    /// steady error for a sinusoidal input force (sampled loop only)
    pub ripple: Option<Ripple>,
}

/// The steady response to a sinusoidal input force `F sin(w t)`.
#[derive(Debug, Serialize)]
pub struct Ripple {
    /// rad/s
    pub omega: f64,
    /// N
    pub force: f64,
    /// amplitude of the tracking error at the samples (m)
    pub error_amplitude: f64,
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
}

/// `lo <= v <= hi` (or `lo < v` when `open_lo`), else the flag, the value and `range`.
pub fn range_check(
    name: &str,
    v: f64,
    lo: f64,
    hi: f64,
    open_lo: bool,
    range: &str,
) -> Result<(), Failure> {
    let inside = if open_lo { v > lo } else { v >= lo } && v <= hi;
    if inside {
        return Ok(());
    }
    Err(Failure::usage(format!(
        "{name} {}: must be in {range}",
        num(v)
    )))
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

impl PlantArgs {
    /// The loop of one axis with order `order`, bandwidth `bandwidth` and input-gain error
    /// `eps`, every flag checked against its range.
    pub fn axis(&self, order: usize, bandwidth: f64, eps: f64) -> Result<AxisLoop, Failure> {
        if !(1..=12).contains(&order) {
            return Err(Failure::usage(format!(
                "--order {order}: must be an integer in 1..=12"
            )));
        }
        range_check("--bandwidth", bandwidth, 1e-3, 1e6, false, "[1e-3, 1e6]")?;
        let t = self.sample_time;
        range_check("--sample-time", t, 1e-7, 1e-2, false, "[1e-7, 1e-2]")?;
        if bandwidth * t > 10.0 {
            return Err(Failure::usage(format!(
                "--bandwidth {}: w_o T = {} must be <= 10",
                num(bandwidth),
                num(bandwidth * t)
            )));
        }
        range_check("--mass", self.mass, 1e-6, 1e6, false, "[1e-6, 1e6]")?;
        if let Some(beta) = self.input_gain {
            range_check("--input-gain", beta, 1e-6, 1e6, false, "[1e-6, 1e6]")?;
        }
        range_check("--damping", self.damping, 0.0, 1e6, false, "[0, 1e6]")?;
        range_check("--eps", eps, 1e-3, 1e3, false, "[1e-3, 1e3]")?;
        range_check("--lag", self.lag, 0.0, 1.0, false, "[0, 1] s")?;
        range_check("--noise", self.noise, 0.0, 1e-3, false, "[0, 1e-3] m")?;
        range_check(
            "--ripple-frequency",
            self.ripple_frequency,
            1e-3,
            1e6,
            false,
            "[1e-3, 1e6] rad/s",
        )?;
        range_check(
            "--ripple-force",
            self.ripple_force,
            0.0,
            1e6,
            false,
            "[0, 1e6] N",
        )?;
        let w0 = 4.0 * std::f64::consts::PI;
        let kp = self.kp.unwrap_or(w0 * w0);
        let kd = self.kd.unwrap_or(1.4 * w0);
        range_check("--kp", kp, 0.0, 1e12, true, "(0, 1e12]")?;
        range_check("--kd", kd, 0.0, 1e6, true, "(0, 1e6]")?;
        Ok(AxisLoop {
            order,
            bandwidth,
            poles: None,
            mass: self.input_gain.map_or(self.mass, |beta| 1.0 / beta),
            damping: self.damping,
            eps,
            lag: (self.lag > 0.0).then_some(self.lag),
            measurement_delay: self.delay,
            kp,
            kd,
            controller: match self.controller {
                ControllerArg::Geso => ControllerKind::Geso,
                ControllerArg::Pdff => ControllerKind::Pdff,
            },
            compensation: match self.compensation {
                CompensationArg::Interval => Compensation::Interval,
                CompensationArg::Hold => Compensation::Hold,
            },
            sample_time: self.sample_time,
        })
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
    ripple: Option<Ripple>,
) -> Result<LoopReport, Failure> {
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
        noise,
        ripple: ripple.filter(|_| cl.is_stable()),
    })
}

/// The axis loop of the flags: `--design` (its order, poles, mass and sample time), or
/// `--order` with `--bandwidth` or `--poles`.
fn loop_of(args: &AnalyzeArgs) -> Result<AxisLoop, Failure> {
    let plant = &args.plant;
    let Some(path) = &args.design else {
        let mut axis = plant.axis(args.order, args.bandwidth, args.eps)?;
        if let Some(text) = &args.poles {
            if text.len() > 4096 {
                return Err(Failure::usage(format!(
                    "--poles: the list is {} characters long; at most 4096",
                    text.len()
                )));
            }
            let poles = PoleSet::parse_list(text)
                .map_err(|e| Failure::usage(format!("--poles {text:?}: {e}")))?;
            check_poles(&poles, args.order, axis.sample_time, "--poles")?;
            axis.poles = Some(poles);
        }
        if args.axis.is_some() {
            return Err(Failure::usage("--axis: needs --design"));
        }
        return Ok(axis);
    };
    let design = crate::design_cmd::read_design_file(path, "--design")?.design;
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
    let mut axis = AxisLoop {
        sample_time: discrete.sample_time,
        ..plant.axis(
            design.order,
            300.0f64.min(1.0 / discrete.sample_time),
            args.eps,
        )?
    };
    axis.mass = 1.0 / beta;
    let poles = design.poles[index].clone();
    check_poles(&poles, design.order, discrete.sample_time, "--design")?;
    axis.poles = Some(poles);
    Ok(axis)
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
    let axis = loop_of(args)?;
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
        },
        sampled: report(
            &sampled,
            axis.eps,
            plant.noise,
            Some(Ripple {
                omega: plant.ripple_frequency,
                force: plant.ripple_force,
                error_amplitude: axis
                    .sinusoidal_disturbance_in(&sampled, plant.ripple_frequency)
                    .map_err(failed)?
                    .norm()
                    * plant.ripple_force,
            }),
        )?,
        continuous: report(&continuous, axis.eps, plant.noise, None)?,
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
    if let Some(r) = &rep.sampled.ripple {
        s.push_str(&format!(
            "input force of {} N at {:.4} rad/s: steady error amplitude {:.4e} m (sampled loop)\n",
            num(r.force),
            r.omega,
            r.error_amplitude
        ));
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
