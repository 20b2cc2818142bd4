//! `geso identify`: an axis's plant file, with intervals, from a recorded experiment
//! (`geso::identify`); `--design-experiment` writes the reference to record it with.

use crate::output::Output;
use crate::Failure;
use clap::Args;
use geso::identify::experiment::{self, Limits};
use geso::identify::record::{Columns, Record};
use geso::identify::{identify, IdentifyError, Options};
use std::path::PathBuf;

/// The largest data file (bytes): about a million rows of a `geso simulate` trace.
const MAX_DATA_BYTES: u64 = 256 << 20;

/// `geso identify` arguments.
#[derive(Args, Debug)]
pub struct IdentifyArgs {
    /// The recorded experiment, a CSV with a header: time (s), the commanded force (N, held
    /// over each sample), the measured position (m) and, in closed loop, the reference (m).
    /// A `geso simulate` trace of one axis is recognised; other files name their columns
    /// with --columns.
    #[arg(long, required_unless_present_any = ["design_experiment", "trace"])]
    pub data: Option<PathBuf>,
    /// Estimate eps, the plant's input gain over the model's, from a running GESO's
    /// disturbance estimate instead: a `geso simulate` trace (every axis it holds, or
    /// --axis), or a firmware log whose columns --columns names (t,u,f_hat[,y[,r]]). The
    /// model's gain comes from --mass, --input-gain, --plant or --config, else the built-in
    /// stage's (for the axes x, y, phi).
    #[arg(long, conflicts_with_all = ["data", "design_experiment"])]
    pub trace: Option<PathBuf>,
    /// The axis of a `geso simulate` trace to identify (a stage's trace holds x, y and phi);
    /// with --trace the one axis to estimate (or the log's name with --columns; default x
    /// there).
    #[arg(long, conflicts_with = "design_experiment")]
    pub axis: Option<String>,
    /// With --trace: the model's input gain beta = 1 / M the observer assumed, [1e-6, 1e6].
    #[arg(
        long,
        requires = "trace",
        conflicts_with = "mass",
        allow_hyphen_values = true
    )]
    pub input_gain: Option<f64>,
    /// With --trace: the axis's sensor delay (samples), 0..=8; default --plant's
    /// sensor.delay, with --mass or --input-gain none, else --config's (or the built-in
    /// stage's) sensor.delay.
    #[arg(long, requires = "trace")]
    pub delay: Option<usize>,
    /// With --trace: the axis's current-loop lag (s), [0, 1]; default --plant's lag, with
    /// --mass or --input-gain none, else --config's (or the built-in stage's)
    /// disturbances.current_lag.
    #[arg(long, requires = "trace", allow_hyphen_values = true)]
    pub lag: Option<f64>,
    /// With --trace: the instruments are the reference's signals averaged over +- this
    /// (s), [0, 1]: what the observer's estimate follows (its bandwidth should lie above
    /// 1 / (4 window) rad/s; 0 averages nothing).
    #[arg(long, requires = "trace", default_value_t = geso::identify::trace::INSTRUMENT_WINDOW, allow_hyphen_values = true)]
    pub trace_window: f64,
    /// With --trace: the stage file (`geso simulate --config`) whose masses the observers
    /// assumed (mass for x and y, inertia for phi).
    #[arg(long, requires = "trace", conflicts_with_all = ["mass", "input_gain", "plant"])]
    pub config: Option<PathBuf>,
    /// The columns of --data for time, force, position and (optional) reference: t,u,y or
    /// t,u,y,r; default: a trace's t,tau_applied_A,y_A,q_ref_A, else t,u,y (and r if
    /// present). With --trace: t,u,f_hat[,y[,r]] (time, the command, the disturbance
    /// estimate, the position, the reference).
    #[arg(long)]
    pub columns: Option<String>,
    /// Write the plant file (TOML) here, or with --design-experiment the trajectory CSV.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// With --data: write the pictures of the fit into this folder: fit.png (the
    /// equation's force against the model's, and the residual, over time),
    /// residual_position.png and residual_velocity.png (the residual's mean over position
    /// and over velocity: cogging and friction show there), spectrum.png (the residual's
    /// and the force's spectra: a resonance shows as a peak), response.png (the plant's
    /// frequency response from the record by the indirect method through the reference,
    /// beside the model's and its band over the mass and damping intervals), and fit.json
    /// (their data).
    #[arg(long, conflicts_with_all = ["design_experiment", "trace"])]
    pub figures: Option<PathBuf>,
    /// The axis's name in the plant file (or the trajectory's column), 1..=16 letters,
    /// digits or _; default --axis, else the axis of a `geso simulate` trace (with
    /// --design-experiment: --plant's axis), else x.
    #[arg(long)]
    pub name: Option<String>,
    /// The drive's force limit written into the plant file (N), (0, 1e9]; with --data and
    /// --out it is required (or --plant's): the record's largest force is only a lower
    /// bound of it.
    #[arg(long, allow_hyphen_values = true)]
    pub force_limit: Option<f64>,
    /// The force ripple's spatial period (m), [1e-6, 10], the magnet pitch: its harmonics
    /// are estimated. Without it no ripple is.
    #[arg(long, allow_hyphen_values = true)]
    pub ripple_period: Option<f64>,
    /// The ripple harmonics estimated, 1..=8.
    #[arg(long, default_value_t = 2, requires = "ripple_period")]
    pub harmonics: usize,
    /// Harmonics of --ripple-period in the motor's gain, 0..=8: a force ripple proportional
    /// to the command (a Lorentz motor's), estimated relative to the mean gain. The mass is
    /// then the mean gain's; the plant file notes them in a comment.
    #[arg(long, default_value_t = 0, requires = "ripple_period")]
    pub gain_harmonics: usize,
    /// The velocity over which Coulomb friction is regularized (m/s), [1e-9, 1].
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub coulomb_velocity: f64,
    /// Leave Coulomb friction out of the model.
    #[arg(long, conflicts_with = "coulomb_velocity")]
    pub no_friction: bool,
    /// The largest sensor delay tried (samples), 0..=8.
    #[arg(long, default_value_t = 3)]
    pub max_delay: usize,
    /// The intervals' confidence level, [0.5, 0.999].
    #[arg(long, default_value_t = 0.95, allow_hyphen_values = true)]
    pub confidence: f64,
    /// Write the identification experiment's reference (a trajectory CSV for `geso simulate
    /// --trajectory` or your own controller) to --out instead of identifying.
    #[arg(long, requires = "out", conflicts_with_all = ["data", "columns"])]
    pub design_experiment: bool,
    /// With --design-experiment: the plant file whose mass (nominal_mass if given), force
    /// limit and sensor the experiment is sized for. With --trace: the plant file whose
    /// nominal_mass (else mass) the observer assumed. With --data: the plant file whose
    /// force_limit the identified file keeps (unless --force-limit).
    #[arg(long)]
    pub plant: Option<PathBuf>,
    /// With --design-experiment: the mass assumed (kg), [1e-6, 1e6], instead of --plant's.
    /// With --trace: the model's mass the observer assumed (beta = 1 / M).
    #[arg(long, allow_hyphen_values = true)]
    pub mass: Option<f64>,
    /// With --design-experiment: the whole travel (m), (0, 2]; the reference stays within
    /// +- half of it around 0.
    #[arg(long, default_value_t = 0.1, allow_hyphen_values = true)]
    pub travel: f64,
    /// With --design-experiment: the top speed (m/s), (0, 100].
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub speed: f64,
    /// With --design-experiment: the controller's sample time (s), [1e-6, 1e-2].
    #[arg(long, default_value_t = 1e-4, allow_hyphen_values = true)]
    pub sample_time: f64,
    /// With --design-experiment: the duration (s), at least 1 and at most 6e5 samples (what
    /// geso simulate runs with one substep: 60 s at 1e-4 s); default the shortest (at least
    /// 4 s) in which the sensor noise leaves the mass within 1 %.
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
}

pub(crate) fn usage(e: IdentifyError, what: &str) -> Failure {
    let code = match e {
        IdentifyError::NotIdentifiable(_) => 1,
        _ => 2,
    };
    Failure {
        code,
        message: format!("{what}: {e}"),
    }
}

/// Runs `geso identify`.
pub fn run(args: &IdentifyArgs) -> Result<(), Failure> {
    if let Some(name) = &args.name {
        check_name(name)?;
    }
    check_mode(args)?;
    if args.design_experiment {
        return design_experiment(args);
    }
    if args.trace.is_none() && args.mass.is_some() {
        return Err(Failure::usage(
            "--mass: goes with --design-experiment or --trace (an identification from --data estimates the mass)",
        ));
    }
    if let Some(trace) = &args.trace {
        return super::identify_trace::run(args, trace);
    }
    if let (Some(axis), Some(_)) = (&args.axis, &args.columns) {
        return Err(Failure::usage(format!(
            "--axis {axis:?} picks a geso trace's columns and --columns names them: give one"
        )));
    }
    let data = args.data.as_ref().expect("clap requires --data");
    let options = Options {
        confidence: args.confidence,
        max_delay: args.max_delay,
        coulomb_velocity: (!args.no_friction).then_some(args.coulomb_velocity),
        ripple: args.ripple_period.map(|p| (p, args.harmonics)),
        gain_harmonics: args.gain_harmonics,
    };
    options
        .check()
        .and_then(|()| geso::identify::plant_file::check_force_limit(args.force_limit))
        .map_err(|e| {
            let flag = match &e {
                IdentifyError::Option { name, .. } => format!("--{}", name.replace('_', "-")),
                _ => "geso identify".into(),
            };
            Failure::usage(format!("{flag}: {e}"))
        })?;
    let columns = args
        .columns
        .as_deref()
        .map(Columns::parse)
        .transpose()
        .map_err(|e| Failure::usage(format!("--columns: {e}")))?;
    let force_limit = match (args.force_limit, &args.plant) {
        (Some(f), _) => Some(f),
        (None, Some(p)) => Some(crate::inputs::read_plant(p, "--plant")?.params().force_limit),
        (None, None) if args.out.is_some() => {
            return Err(Failure::usage(
                "--force-limit: the plant file (--out) needs the drive's force limit (N): give --force-limit F, or --plant FILE to keep its force_limit (the record's largest force is only a lower bound of it)",
            ))
        }
        (None, None) => None,
    };
    let out = args
        .out
        .as_ref()
        .map(|p| Output::reserve(p, "--out"))
        .transpose()?;
    let figures = args
        .figures
        .as_ref()
        .map(|dir| {
            let names: Vec<String> = FIGURES.iter().map(|n| n.to_string()).collect();
            crate::output::reserve_in(dir, &names, "--figures")
        })
        .transpose()?;
    crate::output::check_input_sized(data, "--data", MAX_DATA_BYTES)?;
    let label = format!("--data {}", data.display());
    let text =
        std::fs::read_to_string(data).map_err(|e| Failure::usage(format!("{label}: {e}")))?;
    let record = Record::from_csv_axis(&text, columns.as_ref(), args.axis.as_deref())
        .map_err(|e| usage(e, &label))?;
    // a trace's axis names the plant file's axis (unless --name)
    let name = axis_name(args, record.axis.as_deref());
    check_name(&name)?;
    let id = identify(&record, &options).map_err(|e| usage(e, &label))?;
    let mut report = format!(
        "{} from {} samples at {} s: {}\n",
        data.display(),
        record.len(),
        observer_design::limits::num(record.sample_time),
        id.method()
    );
    report.push_str(&id.table());
    if let (Some(files), Some(dir)) = (figures, &args.figures) {
        let drawn = draw_figures(&id, &record, files)?;
        report.push_str(&format!(
            "wrote {} in {}\n",
            drawn.join(", "),
            dir.display()
        ));
    }
    if let Some(out) = out {
        let text = id
            .plant_file_text(&name, force_limit, &data.display().to_string())
            .map_err(|e| usage(e, &label))?;
        let target = out.target().display().to_string();
        out.write(text.as_bytes())?;
        report.push_str(&format!("wrote {target}\n"));
    }
    crate::print_out(&report)
}

/// The files `--figures` writes.
const FIGURES: [&str; 6] = [
    "fit.png",
    "residual_position.png",
    "residual_velocity.png",
    "spectrum.png",
    "response.png",
    "fit.json",
];

/// Draws the fit's pictures into the reserved files; the names of those written.
fn draw_figures(
    id: &geso::identify::Identification,
    record: &Record,
    files: Vec<Output>,
) -> Result<Vec<String>, Failure> {
    use geso::plots::{draw, draw_scaled, Panel, Scale, Series};
    let pic = id.picture(record);
    let mut batch = crate::output::Batch::new();
    let mut files = files.into_iter();
    let mut next = || files.next().expect("one reservation per file");
    let mut written = Vec::new();
    let series = |label: &str, points: Vec<(f64, f64)>| Series {
        label: label.into(),
        points,
    };
    let time: Vec<(f64, [f64; 3])> = pic.time.iter().map(|p| (p[0], *p)).collect();
    let fit_panels = [
        Panel {
            ylabel: "force (N)".into(),
            series: vec![
                series(
                    "the equation's force",
                    time.iter().map(|(t, p)| (*t, p[1])).collect(),
                ),
                series(
                    "the model's",
                    time.iter().map(|(t, p)| (*t, p[2])).collect(),
                ),
            ],
        },
        Panel {
            ylabel: "residual (N)".into(),
            series: vec![series(
                "residual",
                time.iter().map(|(t, p)| (*t, p[1] - p[2])).collect(),
            )],
        },
    ];
    let pairs = |v: &[[f64; 2]]| v.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
    let response = |i: usize| pic.response.iter().map(|p| (p[0], p[i])).collect();
    let figures: [(&str, &str, Vec<Panel>, Scale); 5] = [
        (
            "the fit over time",
            "t (s)",
            fit_panels.into(),
            Scale::Linear,
        ),
        (
            "the residual over position (binned means)",
            "position (m)",
            vec![Panel {
                ylabel: "residual (N)".into(),
                series: vec![series("mean residual", pairs(&pic.by_position))],
            }],
            Scale::Linear,
        ),
        (
            "the residual over velocity (binned means)",
            "velocity (m/s)",
            vec![Panel {
                ylabel: "residual (N)".into(),
                series: vec![series("mean residual", pairs(&pic.by_velocity))],
            }],
            Scale::Linear,
        ),
        (
            "spectra (Welch, Hann)",
            "frequency (Hz)",
            vec![Panel {
                ylabel: "PSD (N^2/Hz)".into(),
                series: vec![
                    series(
                        "residual",
                        pic.spectrum.iter().map(|p| (p[0], p[1])).collect(),
                    ),
                    series("force", pic.spectrum.iter().map(|p| (p[0], p[2])).collect()),
                ],
            }],
            Scale::LogMagnitude,
        ),
        (
            "the plant's response, command to position (the record by the indirect method)",
            "frequency (Hz)",
            vec![Panel {
                ylabel: "|G| (m/N)".into(),
                series: vec![
                    series("the record's", response(1)),
                    series("the model's", response(3)),
                    series("over the intervals: lowest", response(5)),
                    series("highest", response(6)),
                ],
            }],
            Scale::LogMagnitude,
        ),
    ];
    for (title, xlabel, panels, scale) in figures {
        let drawn = crate::report::figure(next(), &mut batch, |p| match scale {
            Scale::Linear => draw(p, title, xlabel, &panels),
            Scale::LogMagnitude => draw_scaled(p, title, xlabel, &panels, scale),
        })?;
        written.extend(drawn);
    }
    let json = serde_json::to_string_pretty(&pic).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    batch.fill(next(), json.as_bytes())?;
    written.push("fit.json".into());
    batch.commit()?;
    Ok(written)
}

/// Refuses an option of another mode (it would be ignored, even out of its range): each
/// mode's own options, by what differs from its default.
fn check_mode(args: &IdentifyArgs) -> Result<(), Failure> {
    let mode = if args.trace.is_some() {
        "--trace"
    } else if args.design_experiment {
        "--design-experiment"
    } else {
        "--data"
    };
    let window = geso::identify::trace::INSTRUMENT_WINDOW;
    let options: [(&str, bool, &[&str]); 18] = [
        ("--input-gain", args.input_gain.is_some(), &["--trace"]),
        ("--delay", args.delay.is_some(), &["--trace"]),
        ("--lag", args.lag.is_some(), &["--trace"]),
        ("--trace-window", args.trace_window != window, &["--trace"]),
        ("--config", args.config.is_some(), &["--trace"]),
        ("--travel", args.travel != 0.1, &["--design-experiment"]),
        ("--speed", args.speed != 0.5, &["--design-experiment"]),
        (
            "--sample-time",
            args.sample_time != 1e-4,
            &["--design-experiment"],
        ),
        (
            "--duration",
            args.duration.is_some(),
            &["--design-experiment"],
        ),
        ("--figures", args.figures.is_some(), &["--data"]),
        ("--ripple-period", args.ripple_period.is_some(), &["--data"]),
        ("--harmonics", args.harmonics != 2, &["--data"]),
        ("--gain-harmonics", args.gain_harmonics != 0, &["--data"]),
        ("--no-friction", args.no_friction, &["--data"]),
        ("--max-delay", args.max_delay != 3, &["--data"]),
        (
            "--confidence",
            args.confidence != 0.95,
            &["--data", "--trace"],
        ),
        (
            "--out",
            args.out.is_some(),
            &["--data", "--design-experiment"],
        ),
        (
            "--force-limit",
            args.force_limit.is_some(),
            &["--data", "--design-experiment"],
        ),
    ];
    for (flag, given, modes) in options {
        if given && !modes.contains(&mode) {
            return Err(Failure::usage(format!(
                "{flag}: goes with {} (this is {mode}, which would ignore it)",
                modes.join(" or ")
            )));
        }
    }
    Ok(())
}

/// The axis's name: `--name`, else what the input names (the plant file's axis, the
/// trace's), else `x`.
fn axis_name(args: &IdentifyArgs, named: Option<&str>) -> String {
    args.name
        .clone()
        .or_else(|| args.axis.clone())
        .or_else(|| named.map(str::to_string))
        .unwrap_or_else(|| "x".into())
}

fn check_name(name: &str) -> Result<(), Failure> {
    let name_ok = (1..=16).contains(&name.len())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && name != "t";
    if name_ok {
        Ok(())
    } else {
        Err(Failure::usage(format!(
            "--name {name:?}: 1..=16 ASCII letters, digits or _, not t (the time column: the header would read t,t)"
        )))
    }
}

fn design_experiment(args: &IdentifyArgs) -> Result<(), Failure> {
    let plant = args
        .plant
        .as_ref()
        .map(|p| crate::inputs::read_plant(p, "--plant"))
        .transpose()?;
    let p = plant.as_ref().map(|a| a.params());
    // the trajectory's column is the plant's axis, so that `geso simulate --plant` reads it
    let name = axis_name(args, p.map(|p| p.name.as_str()));
    let name = name.as_str();
    let mass =
        match (args.mass, p) {
            (Some(m), _) => m,
            (None, Some(p)) => p.nominal_mass.unwrap_or(p.mass),
            (None, None) => return Err(Failure::usage(
                "--design-experiment: give --mass M (kg) and --force-limit F (N), or --plant FILE",
            )),
        };
    let force_limit = match (args.force_limit, p) {
        (Some(f), _) => f,
        (None, Some(p)) => p.force_limit,
        (None, None) => {
            return Err(Failure::usage(
                "--design-experiment: give --force-limit F (N) or --plant FILE",
            ))
        }
    };
    let limits = Limits {
        mass,
        force_limit,
        travel: args.travel,
        speed: args.speed,
        sample_time: args.sample_time,
        noise: p.map_or(10e-9, |p| p.sensor.noise),
        resolution: p.map_or(1e-9, |p| p.sensor.resolution),
        duration: args.duration,
    };
    let flag = |e: IdentifyError| match &e {
        IdentifyError::Option { name, .. } => {
            Failure::usage(format!("--{}: {e}", name.replace('_', "-")))
        }
        _ => usage(e, "--design-experiment"),
    };
    let exp = experiment::design(&limits).map_err(flag)?;
    let out_path = args.out.as_ref().expect("clap requires --out");
    let out = Output::reserve(out_path, "--out")?;
    out.write(exp.to_csv(name).as_bytes())?;
    let num = observer_design::limits::num;
    crate::print_out(&format!(
        "wrote {}: {} samples ({} s at {} s), multisine {:.1}..{:.1} Hz and a slow back-and-forth, RMS acceleration {:.3} m/s^2; the sensor noise alone leaves the mass a standard deviation of {:.2e} kg ({:.3} %)\nrun it: geso simulate --plant PLANT --trajectory {} --sample-time {}, then geso identify --data OUT/trace.csv\n",
        out_path.display(),
        exp.t.len(),
        num(exp.t[exp.t.len() - 1]),
        num(limits.sample_time),
        exp.frequencies[0],
        exp.frequencies[exp.frequencies.len() - 1],
        exp.rms_acceleration,
        exp.mass_sd,
        100.0 * exp.mass_sd / mass,
        out_path.display(),
        num(limits.sample_time),
    ))
}
