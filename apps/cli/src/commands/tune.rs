//! `geso tune`: the order and bandwidth that minimize the predicted RMS tracking error
//! under the stated noise and ripple, subject to a minimum modulus margin and a range of
//! eps that must stay stable (`geso::analysis::tune`).

use crate::plant_args::{failure, PlantArgs, Resolved, Sourced};
use crate::Failure;
use clap::{Args, ValueEnum};
use geso::analysis::forcing::Band;
use geso::analysis::tune::{tune_axis, Candidate, TuneOptions, TuneOutcome};
use observer_design::limits::num;
use serde::Serialize;

/// Output formats.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum TuneFormat {
    /// A table of the best designs.
    Table,
    /// JSON: the requirements and every design tried, best first.
    Json,
}

/// `geso tune` arguments.
#[derive(Args, Debug)]
pub struct TuneArgs {
    #[command(flatten)]
    pub plant: PlantArgs,
    /// The smallest modulus margin 1 / max|S| accepted, in (0, 1].
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    pub min_modulus: f64,
    /// The range of eps (plant gain over model gain) that must stay stable, LOW,HIGH with
    /// LOW in [1e-3, 1] and HIGH in [1, 1e3]. Default: from the plant file's identified
    /// mass interval (`geso identify`), its sides widened 3x about the estimate; without
    /// one, 0.8,1.25.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub eps_range: Option<Vec<f64>>,
    /// The highest order tried, in 1..=12 (every order from 1).
    #[arg(long, default_value_t = 8, allow_hyphen_values = true)]
    pub max_order: usize,
    /// The bandwidths tried: this many, in 2..=50, logarithmically spaced from
    /// --min-bandwidth to --max-bandwidth.
    #[arg(long, default_value_t = 25, allow_hyphen_values = true)]
    pub points: usize,
    /// The lowest bandwidth tried (rad/s), in [1e-3, 1e6]; default 10.
    #[arg(long, allow_hyphen_values = true)]
    pub min_bandwidth: Option<f64>,
    /// The highest bandwidth tried (rad/s), in [1e-3, 1e6] with w_o T <= 10 and above
    /// --min-bandwidth; default 0.3 / T (at most 1e6).
    #[arg(long, allow_hyphen_values = true)]
    pub max_bandwidth: Option<f64>,
    /// Rows of the table, in 1..=1000.
    #[arg(long, default_value_t = 10, allow_hyphen_values = true)]
    pub top: usize,
    /// Output format.
    #[arg(long, short = 'f', value_enum, default_value_t = TuneFormat::Table)]
    pub format: TuneFormat,
    /// Write the best design as a design file (JSON, or TOML when FILE ends in `.toml`):
    /// its spec, gains, sample time, the law's gains and the plant's name, which
    /// `simulate`, `analyze`, `codegen` and the derive read with `--design FILE`.
    #[arg(long, short = 'o')]
    pub out: Option<std::path::PathBuf>,
}

/// The report of `geso tune`.
#[derive(Debug, Serialize)]
struct TuneReport {
    noise: f64,
    /// the sinusoidal input forces priced
    forcings: Vec<geso::analysis::forcing::Forcing>,
    /// every value's source
    sources: std::collections::BTreeMap<String, Sourced>,
    /// what the plant file holds that the linear analysis leaves out
    left_out: Vec<String>,
    /// the command that simulates the best design (with --plant)
    simulate_command: Option<String>,
    /// the best design's RMS error along --trajectory predicted by the linear loop: the
    /// move's own error and the noise and forces, added in power (m)
    predicted_move_rms_error: Option<f64>,
    /// the best design's simulated RMS error along --trajectory (m), beside its prediction
    simulated_rms_error: Option<f64>,
    /// what the report warns of (the simulation more than 2x the prediction), also on stderr
    warnings: Vec<String>,
    min_modulus: f64,
    eps_range: [f64; 2],
    /// the bandwidth grid's ends (rad/s)
    bandwidth_grid: [f64; 2],
    /// where the best design lies on an end of the grid: `"min-bandwidth"` or
    /// `"max-bandwidth"` (the optimum may lie beyond it: move that end), else `"inside"`
    best_on_grid_edge: &'static str,
    /// every design, accepted ones first by predicted RMS error
    candidates: Vec<Candidate>,
}

/// `geso tune`.
pub fn run(args: &TuneArgs) -> Result<(), Failure> {
    let p = &args.plant;
    if let Some(out) = &args.out {
        crate::output::check_file(out, "--out")?;
    }
    if !(1..=1000).contains(&args.top) {
        return Err(Failure::usage(format!(
            "--top {}: must be an integer in 1..=1000",
            args.top
        )));
    }
    let TuneOutcome {
        resolved:
            Resolved {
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
        bandwidth_grid,
        best_on_grid_edge,
        candidates,
    } = tune_axis(
        &p.request()?,
        &TuneOptions {
            min_modulus: args.min_modulus,
            eps_range: args.eps_range.clone(),
            max_order: args.max_order,
            points: args.points,
            min_bandwidth: args.min_bandwidth,
            max_bandwidth: args.max_bandwidth,
        },
    )
    .map_err(failure)?;
    let best = &candidates[0];
    if let Some(out) = &args.out {
        write_design(out, &base, best, law_ratio, plant_name.as_deref())?;
    }
    let simulate_command = p.plant.as_ref().map(|plant| {
        simulate_argv(
            plant,
            p.trajectory.as_deref(),
            args.out.as_deref(),
            &base,
            best,
        )
        .join(" ")
    });
    let predicted_move_rms_error = trajectory.as_ref().and(best.total_rms);
    let simulated = match (&p.plant, &p.trajectory) {
        (Some(plant), Some(traj)) => Some(simulate_pick(&simulate_argv(
            plant,
            Some(traj),
            None,
            &base,
            best,
        ))?),
        _ => None,
    };
    let simulated_rms_error = simulated.as_ref().map(|s| s.rms_error);
    let warnings: Vec<String> = match (predicted_move_rms_error, &simulated) {
        (Some(p), Some(s)) => ratio_warning(p, s, &left_out).into_iter().collect(),
        _ => Vec::new(),
    };
    if args.format == TuneFormat::Json {
        // the table prints them itself
        for w in &warnings {
            eprintln!("warning: {w}");
        }
    }
    let report = TuneReport {
        noise,
        forcings,
        sources,
        left_out,
        simulate_command,
        predicted_move_rms_error,
        simulated_rms_error,
        warnings,
        min_modulus: args.min_modulus,
        eps_range: [lo, hi],
        bandwidth_grid,
        best_on_grid_edge,
        candidates,
    };
    let text = match args.format {
        TuneFormat::Json => {
            let value = serde_json::to_value(&report).map_err(|e| Failure {
                code: 1,
                message: e.to_string(),
            })?;
            format!(
                "{}\n",
                serde_json::to_string_pretty(&value).map_err(|e| Failure {
                    code: 1,
                    message: e.to_string(),
                })?
            )
        }
        TuneFormat::Table => table(&report, args.top),
    };
    crate::print_out(&text)?;
    if let Some(out) = &args.out {
        if args.format == TuneFormat::Table {
            crate::print_out(&format!("wrote {}\n", out.display()))?;
        }
    }
    Ok(())
}

/// The design file of the best design: one axis of model mass `base.mass`, the design's
/// order, bandwidth and sample time, the law it was tuned with, the plant's name.
fn write_design(
    out: &std::path::Path,
    base: &geso::analysis::loop_model::AxisLoop,
    best: &Candidate,
    law_ratio: Option<f64>,
    plant: Option<&str>,
) -> Result<(), Failure> {
    use observer_design::design_file::FileFormat;
    let failed = |m: String| Failure {
        code: 1,
        message: format!("--out {}: {m}", out.display()),
    };
    let file = geso::analysis::tune::design_file(base, best, law_ratio, plant)
        .map_err(|e| failed(e.to_string()))?;
    crate::commands::design::check_design(&file.design)?;
    let text = file
        .to_text(FileFormat::of_path(out))
        .map_err(|e| failed(e.to_string()))?;
    crate::output::Output::reserve(out, "--out")?.write(format!("{text}\n").as_bytes())
}

/// `geso simulate`'s arguments for the best design: the plant, the trajectory, and the
/// design file or the design's order, bandwidth, sample time and law.
fn simulate_argv(
    plant: &std::path::Path,
    trajectory: Option<&std::path::Path>,
    design: Option<&std::path::Path>,
    base: &geso::analysis::loop_model::AxisLoop,
    best: &Candidate,
) -> Vec<String> {
    let mut v: Vec<String> = vec!["geso".into(), "simulate".into(), "--plant".into()];
    v.push(plant.display().to_string());
    if let Some(t) = trajectory {
        v.extend(["--trajectory".into(), t.display().to_string()]);
    }
    match design {
        Some(d) => v.extend(["--design".into(), d.display().to_string()]),
        None => v.extend([
            "--order".into(),
            best.order.to_string(),
            "--bandwidth".into(),
            format!("{:e}", best.bandwidth),
            "--sample-time".into(),
            format!("{:e}", base.sample_time),
            "--kp".into(),
            format!("{:e}", best.law[0]),
            "--kd".into(),
            format!("{:e}", best.law[1]),
        ]),
    }
    if base.controller == geso::control::ControllerKind::Pdff {
        v.extend(["--controller".into(), "pdff".into()]);
    }
    v
}

/// The RMS error of `geso simulate` with these arguments (the run of its controller only,
/// nothing written).
fn simulate_pick(argv: &[String]) -> Result<SimulatedPick, Failure> {
    use clap::Parser;
    #[derive(Parser)]
    struct Simulate {
        #[command(flatten)]
        common: crate::loop_args::LoopArgs,
    }
    let parsed = Simulate::try_parse_from(&argv[1..]).map_err(|e| Failure {
        code: 1,
        message: format!("the simulation of the pick: {}", e.to_string().trim()),
    })?;
    let setup = parsed.common.setup()?;
    let (summary, _) = crate::runs::collect_plant(&setup, setup.cfg.controller, None)?;
    Ok(SimulatedPick {
        rms_error: summary.axes[0].summary.rms_error,
        saturated_samples: summary.saturated_samples,
        samples: summary.samples,
    })
}

/// What the simulation of the pick found.
struct SimulatedPick {
    rms_error: f64,
    saturated_samples: usize,
    samples: usize,
}

/// Simulated over predicted RMS error above which `geso tune` warns: the linear loop then
/// misses what dominates the run.
const WARN_RATIO: f64 = 2.0;

/// The warning when the pick's simulation is more than [`WARN_RATIO`] times its prediction,
/// naming what the linear loop leaves out that the run had.
fn ratio_warning(predicted: f64, sim: &SimulatedPick, left_out: &[String]) -> Option<String> {
    let ratio = sim.rms_error / predicted;
    if !(ratio > WARN_RATIO) {
        return None;
    }
    let cause = if sim.saturated_samples > 0 {
        format!(
            "the run saturated in {} of {} samples (the force limit), which the linear loop does not hold",
            sim.saturated_samples, sim.samples
        )
    } else if left_out.is_empty() {
        "the linear loop misses what dominates the run".to_string()
    } else {
        format!(
            "the linear loop leaves out what may dominate the run: {}",
            left_out.join("; ")
        )
    };
    Some(format!(
        "the pick's simulated RMS error is {ratio:.3} times its prediction (more than {WARN_RATIO}): {cause}; the ranking by prediction may not hold for this move"
    ))
}

fn table(r: &TuneReport, top: usize) -> String {
    let forces = r
        .forcings
        .iter()
        .map(|f| match f.band {
            Band::At(w) => format!("{} N at {:.4} rad/s ({})", num(f.force), w, f.label),
            Band::WorstUpTo(w) => format!(
                "{} N at its worst frequency up to {:.4} rad/s ({})",
                num(f.force),
                w,
                f.label
            ),
        })
        .collect::<Vec<_>>();
    let mut s = format!(
        "requirements: eps in [{}, {}] stable, modulus margin >= {}; predicted RMS error from {} m of white sensor noise{}{}\n\n",
        num(r.eps_range[0]),
        num(r.eps_range[1]),
        num(r.min_modulus),
        num(r.noise),
        if forces.is_empty() { "" } else { " and " },
        forces.join(", ")
    );
    let moving = r.predicted_move_rms_error.is_some();
    let (head, rule) = if moving {
        ("move's error | ", "---|")
    } else {
        ("", "")
    };
    s.push_str(&format!("| rank | m | w_o (rad/s) | predicted RMS error | from noise | ripple amplitude | {head}modulus margin | stable eps |\n|---|---|---|---|---|---|---|---|{rule}\n"));
    for (k, c) in r
        .candidates
        .iter()
        .filter(|c| c.accepted)
        .take(top)
        .enumerate()
    {
        let range = c.eps_range.as_ref().map_or("-".into(), |r| r.describe());
        let moved = match c.move_rms {
            Some(m) if moving => format!("{m:.4e} m | "),
            _ => String::new(),
        };
        s.push_str(&format!(
            "| {} | {} | {:.1} | {:.4e} m | {:.4e} m | {:.4e} m | {moved}{:.3} | {range} |\n",
            k + 1,
            c.order,
            c.bandwidth,
            c.total_rms.unwrap_or(f64::NAN),
            c.noise_rms.unwrap_or(f64::NAN),
            c.ripple_amplitude.unwrap_or(f64::NAN),
            c.modulus.unwrap_or(f64::NAN),
        ));
    }
    match r.best_on_grid_edge {
        "inside" => {}
        edge => s.push_str(&format!(
            "\nnote: the best design lies on the grid's {} end ({} rad/s): the optimum may lie beyond it; move it with --{edge}\n",
            if edge == "min-bandwidth" { "lower" } else { "upper" },
            num(if edge == "min-bandwidth" { r.bandwidth_grid[0] } else { r.bandwidth_grid[1] }),
        )),
    }
    let rejected = r.candidates.iter().filter(|c| !c.accepted).count();
    s.push_str(&format!(
        "\n{} designs tried, {rejected} rejected (`--format json` lists them with the reason)\n",
        r.candidates.len()
    ));
    s.push_str("\nvalues and their sources:\n");
    for (name, v) in &r.sources {
        s.push_str(&format!("  {name} = {} ({})\n", v.value, v.source));
    }
    for l in &r.left_out {
        s.push_str(&format!("  left out of the prediction: {l}\n"));
    }
    if let Some(best) = r.candidates.first() {
        if let (Some(p), Some(e)) = (r.predicted_move_rms_error, r.simulated_rms_error) {
            s.push_str(&format!(
                "\nthe best design along the trajectory: RMS error predicted {p:.4e} m (the linear loop: the move's own error {:.4e} m, noise and forces), simulated {e:.4e} m (`geso simulate`: everything in the plant file), simulated / predicted = {:.3}\n",
                best.move_rms.unwrap_or(f64::NAN),
                e / p
            ));
        }
    }
    for w in &r.warnings {
        s.push_str(&format!("\nwarning: {w}\n"));
    }
    if let Some(cmd) = &r.simulate_command {
        s.push_str(&format!("\nsimulate it:\n  {cmd}\n"));
    }
    s
}
