//! `geso sweep`: one parameter over a list of values, runs in parallel with a progress bar;
//! writes a CSV table, a markdown table and a plot of the tracking errors.

use crate::loop_args::{check_loop, main_axis, LoopArgs};
use crate::output::{reserve_in, Batch};
use crate::report::figure;
use crate::report::{fig_runs, AXES};
use crate::runs::collect_error;
use crate::Failure;
use clap::{Args, ValueEnum};
use geso::closed_loop::ClosedLoopConfig;
use geso::closed_loop::RunStatus;
use indicatif::{ProgressBar, ProgressStyle};
use observer_design::limits::num;
use rayon::prelude::*;
use std::fmt::Write as _;

/// The parameter to sweep.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Parameter {
    /// input-gain error eps on every axis (-)
    Eps,
    /// observer bandwidth w_o (rad/s)
    Bandwidth,
    /// observer order m (-)
    Order,
    /// controller sample time (s)
    SampleTime,
    /// sensor noise standard deviation (m)
    Noise,
}

/// Arguments of `geso sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Parameter to sweep.
    #[arg(value_enum)]
    pub parameter: Parameter,
    /// Values, comma separated, 1 to 16 of them (units as listed for the parameter), each
    /// in its range: eps [0.1, 10], bandwidth [1e-3, 1e6] rad/s, order 1..=12, sample time
    /// [1e-7, 1e-2] s, noise [0, 1e-3] m; each run obeys the limits of `geso simulate`.
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    pub values: Vec<f64>,
    #[command(flatten)]
    pub common: LoopArgs,
}

fn apply(base: &ClosedLoopConfig, p: Parameter, v: f64) -> Result<ClosedLoopConfig, Failure> {
    let mut c = base.clone();
    let bad = |rule: &str| Failure::usage(format!("--values {}: {rule}", num(v)));
    match p {
        Parameter::Eps => {
            if !(0.1..=10.0).contains(&v) {
                return Err(bad("is not a valid eps: must be in [0.1, 10]"));
            }
            c.params.mover.input_gain_error = [v; 3];
        }
        Parameter::Bandwidth => {
            c.bandwidth = v;
        }
        Parameter::Order => {
            if !((1.0..=12.0).contains(&v) && v.fract() == 0.0) {
                return Err(bad("is not a valid order: must be an integer in 1..=12"));
            }
            c.order = v as usize;
        }
        Parameter::SampleTime => {
            if !(1e-7..=1e-2).contains(&v) {
                return Err(bad("is not a valid sample time: must be in [1e-7, 1e-2] s"));
            }
            c.sample_time = v;
            c.feedforward_lead = 0.5 * v;
            // keep the RK4 step at most that of the base configuration (100 us by default), so
            // that the sweep changes the controller's sample time and not the plant's accuracy
            // (and the continuous observer's joint RK4 of the 50 us current loop stays stable)
            let h = base.sample_time / base.substeps as f64;
            c.substeps = base.substeps.max(substeps_for(v, h));
        }
        Parameter::Noise => {
            if !(0.0..=1e-3).contains(&v) {
                return Err(bad("is not a valid noise level: must be in [0, 1e-3] m"));
            }
            c.params.sensor.noise = v;
        }
    }
    // the loop's own ranges and cost, for the value and the options together
    check_loop(&c).map_err(|(flag, rule)| {
        if flag == p.flag() {
            bad(&rule)
        } else {
            Failure::usage(format!("{flag} (with --values {}): {rule}", num(v)))
        }
    })?;
    Ok(c)
}

/// Whether a sweep of `p` leaves a design file's observer as it is.
fn p_keeps_design(p: Parameter) -> bool {
    matches!(p, Parameter::Eps | Parameter::Noise)
}

impl Parameter {
    /// The parameter's name on the command line (`sample-time`), also in the file names
    /// `sweep_<name>.*`.
    pub fn cli_name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_string())
            .unwrap_or_default()
    }

    /// The option of `geso simulate` the parameter stands for.
    fn flag(self) -> &'static str {
        match self {
            Parameter::Bandwidth => "--bandwidth",
            Parameter::Order => "--order",
            Parameter::SampleTime => "--sample-time",
            _ => "",
        }
    }
}

/// The most values one sweep takes.
pub const MAX_VALUES: usize = 16;

/// `geso sweep`.
pub fn run_sweep(args: &SweepArgs) -> Result<(), Failure> {
    if let Some(flag) = [
        (args.common.plant.is_some(), "--plant"),
        (args.common.trajectory.is_some(), "--trajectory"),
    ]
    .iter()
    .find_map(|(on, flag)| on.then_some(flag))
    {
        return Err(Failure::usage(format!(
            "{flag}: geso sweep runs the built-in stage and its scenarios; run a user's plant or trajectory with geso simulate"
        )));
    }
    if args.common.design.is_some() && !p_keeps_design(args.parameter) {
        return Err(Failure::usage(format!(
            "--design: the design file fixes the observer's order, gains and sample time; sweep eps or noise with it, not {}",
            args.parameter.cli_name()
        )));
    }
    let base = args.common.config()?;
    if args.values.len() > MAX_VALUES {
        return Err(Failure::usage(format!(
            "--values: {} values given; a sweep takes at most {MAX_VALUES}",
            args.values.len()
        )));
    }
    let configs = args
        .values
        .iter()
        .map(|&v| apply(&base, args.parameter, v).map(|c| (v, c)))
        .collect::<Result<Vec<_>, _>>()?;
    geso::closed_loop::check_command_budget(configs.iter().map(|(_, c)| c)).map_err(|v| {
        Failure::usage(format!(
            "--values {}: {}",
            args.values
                .iter()
                .map(|&v| num(v))
                .collect::<Vec<_>>()
                .join(","),
            v.rule
        ))
    })?;
    let out = &args.common.out;
    let name = args.parameter.cli_name();
    let names: Vec<String> = ["csv", "md", "png"]
        .iter()
        .map(|e| format!("sweep_{name}.{e}"))
        .collect();
    let mut files = reserve_in(out, &names, "--out")?.into_iter();
    let mut next = || files.next().expect("one reservation per file");
    let (csv_file, md_file, png_file) = (next(), next(), next());
    let bar = ProgressBar::new(configs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} sweep {msg} [{bar:30}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_message(name.clone());
    let axis = main_axis(base.scenario);
    let results: Vec<_> = configs
        .par_iter()
        .map(|(v, c)| {
            let r = collect_error(c, axis);
            bar.inc(1);
            (*v, r)
        })
        .collect();
    bar.finish_and_clear();
    let an = AXES[axis];
    let io = |e: csv::Error| Failure {
        code: 1,
        message: format!("sweep_{name}.csv: {e}"),
    };
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record([
        name.clone(),
        "substeps".into(),
        "status".into(),
        format!("rms_error_{an}"),
        format!("max_error_{an}"),
        format!("peak_force_{an}"),
        format!("max_velocity_error_{an}"),
        format!("max_disturbance_error_{an}"),
        // every axis' RMS error, named apart from the swept axis' columns before them
        "rms_x".into(),
        "rms_y".into(),
        "rms_phi".into(),
        "saturated_samples".into(),
        "samples".into(),
    ])
    .map_err(io)?;
    let mut md = format!("| {name} | RK4 substeps | status | RMS e_{an} | max e_{an} | peak force | max velocity error | max disturbance error |\n|---|---|---|---|---|---|---|---|\n");
    let mut runs = Vec::new();
    for ((v, r), (_, cfg)) in results.into_iter().zip(&configs) {
        let (s, samples) = r?;
        let n = cfg.substeps;
        let a = [&s.x, &s.y, &s.phi][axis];
        let status = s.status();
        let st = format!("{status:?}").to_lowercase();
        // a diverged run has no tracking errors to report: empty cells, never a small number
        let cell = |x: f64, csv: bool| match (status, csv) {
            (RunStatus::Diverged, true) => String::new(),
            (RunStatus::Diverged, false) => "-".into(),
            _ => format!("{x:.6e}"),
        };
        csv.write_record([
            num(v),
            n.to_string(),
            st.clone(),
            cell(a.rms_error, true),
            cell(a.max_error, true),
            cell(a.peak_force, true),
            cell(a.max_velocity_error, true),
            cell(a.max_disturbance_error, true),
            cell(s.x.rms_error, true),
            cell(s.y.rms_error, true),
            cell(s.phi.rms_error, true),
            s.saturated_samples.to_string(),
            s.samples.to_string(),
        ])
        .map_err(io)?;
        let short = |x: f64| match status {
            RunStatus::Diverged => "-".to_string(),
            _ => format!("{x:.3e}"),
        };
        let _ = writeln!(
            md,
            "| {} | {n} | {st} | {} | {} | {} | {} | {} |",
            num(v),
            short(a.rms_error),
            short(a.max_error),
            short(a.peak_force),
            short(a.max_velocity_error),
            short(a.max_disturbance_error),
        );
        runs.push((format!("{name} = {}", num(v)), samples));
    }
    let csv = csv.into_inner().map_err(|e| Failure {
        code: 1,
        message: format!("sweep_{name}.csv: {e}"),
    })?;
    let mut batch = Batch::new();
    batch.fill(csv_file, &csv)?;
    batch.fill(md_file, md.as_bytes())?;
    let png = figure(png_file, &mut batch, |p| {
        fig_runs(p, &format!("Tracking error e_{an} over {name}"), &runs, an)
    })?;
    batch.commit()?;
    crate::print_out(&format!(
        "{md}wrote {}/sweep_{name}.csv, .md{}\n",
        out.display(),
        if png.is_some() { ", .png" } else { "" }
    ))?;
    Ok(())
}

/// The fewest RK4 substeps of `span` with a step of at most `h`. A ratio within rounding of
/// an integer counts as that integer (a plain `ceil` of `7e-4 / 2.5e-5 = 28.000000000000004`
/// would take a 29th substep, a known pitfall of fixed-step integrators that compute their step count from a float ratio).
fn substeps_for(span: f64, h: f64) -> u32 {
    let r = span / h;
    let nearest = r.round();
    let n = if (r - nearest).abs() <= 1e-9 * nearest.max(1.0) {
        nearest
    } else {
        r.ceil()
    };
    n.max(1.0) as u32
}

#[cfg(test)]
mod substep_tests {
    use super::substeps_for;

    #[test]
    fn substeps_round_ratios_within_rounding_of_an_integer() {
        assert_eq!(substeps_for(0.0007000000000000001, 2.5e-5), 28);
        assert_eq!(substeps_for(3e-4, 2.5e-5), 12);
        assert_eq!(substeps_for(7e-5, 2.5e-5), 3);
        assert_eq!(substeps_for(1e-5, 2.5e-5), 1);
    }
}
