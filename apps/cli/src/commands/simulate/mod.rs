//! `geso simulate`: the paper's closed loop with its figures and summary.

pub mod plant;

use crate::loop_args::{main_axis, range_flag, LoopArgs, SetupArg};
use crate::output::{reserve_in, Batch};
use crate::report::{comparison_line, drawn_list, figure, window_text};
use crate::report::{fig4, fig5, fig_runs, TraceWriter, AXES};
use crate::runs::{collect, collect_error};
use crate::Failure;
use clap::Args;
use geso::closed_loop::{ClosedLoopConfig, RunStatus, Summary};
use geso::control::ControllerKind;
use observer_design::limits::num;

/// Arguments of `geso simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub common: LoopArgs,
    /// Write every N-th sample to trace.csv (the first one always), N in 1..=1000000; the
    /// summary and the figures still come from every sample.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub trace_every: usize,
}

/// The files `geso simulate` writes into `--out`.
const FILES: [&str; 5] = [
    "trace.csv",
    "summary.json",
    "fig5_signals.png",
    "fig4_geso_vs_pdff.png",
    "fig3_eps.png",
];

/// The extra figure of `--setup paper`: Fig. 5's run with the smooth clutch.
const CLUTCH_FIGURE: &str = "fig5_clutch.png";

/// The clutch time of that run when `--clutch` is not given (s).
pub const PAPER_SETUP_CLUTCH: f64 = 0.05;

/// The input-gain errors of Fig. 3.
const FIG3_EPS: [f64; 5] = [0.7, 0.85, 1.0, 1.15, 1.3];

/// Whether Fig. 3's run `c` is the run of the loop's own configuration `cfg`, made already.
fn same_run(c: &ClosedLoopConfig, cfg: &ClosedLoopConfig) -> bool {
    c.controller == cfg.controller
        && c.params.mover.input_gain_error == cfg.params.mover.input_gain_error
}

/// `geso simulate`.
pub fn run_simulate(args: &SimulateArgs) -> Result<(), Failure> {
    if !(1..=1_000_000).contains(&args.trace_every) {
        return Err(Failure::usage(format!(
            "--trace-every {}: must be a whole number in 1..=1000000",
            args.trace_every
        )));
    }
    let setup = args.common.setup()?;
    if setup.is_custom() {
        return crate::commands::simulate::plant::run(
            &setup,
            &args.common.out,
            args.common.plant.as_deref(),
            args.common.trajectory.as_deref(),
            args.trace_every,
        );
    }
    let cfg = setup.cfg;
    let out = &args.common.out;
    let paper_setup = args.common.setup == SetupArg::Paper;
    let eps_runs: Vec<ClosedLoopConfig> = FIG3_EPS
        .iter()
        .map(|&eps| {
            let mut c = cfg.clone();
            c.controller = ControllerKind::Geso;
            c.params.mover.input_gain_error = [eps; 3];
            c
        })
        .filter(|c| !same_run(c, &cfg))
        .collect();
    let runs = 2 + eps_runs.len() + usize::from(paper_setup);
    geso::closed_loop::check_command_budget(std::iter::repeat_n(&cfg, runs)).map_err(|v| {
        let (flag, rule) = range_flag(v);
        Failure::usage(format!("{flag} {}: {rule}", num(cfg.sample_time)))
    })?;
    let mut names: Vec<String> = FILES.iter().map(|f| f.to_string()).collect();
    if paper_setup {
        names.push(CLUTCH_FIGURE.into());
    }
    let mut files = reserve_in(out, &names, "--out")?.into_iter();
    let mut next = || files.next().expect("one reservation per file");
    let (trace, summary_file, f5, f4, f3) = (next(), next(), next(), next(), next());
    let f5_clutch = paper_setup.then(&mut next);
    let io = |m: String| Failure {
        code: 1,
        message: m,
    };
    let every = args.trace_every;
    let mut writer =
        TraceWriter::create(trace.tmp_path(), &AXES, every, cfg.sample_time).map_err(io)?;
    let (summary, kept) = collect(&cfg, Some(&mut writer))?;
    writer.finish().map_err(io)?;
    let samples = kept.samples();
    let axis = main_axis(cfg.scenario);
    let mut batch = Batch::new();
    batch.add(trace);
    // the other controller for Fig. 4, the same gains
    let other = ClosedLoopConfig {
        controller: match cfg.controller {
            ControllerKind::Geso => ControllerKind::Pdff,
            ControllerKind::Pdff => ControllerKind::Geso,
        },
        ..cfg.clone()
    };
    let (other_summary, other_kept) = collect(&other, None)?;
    let other_samples = other_kept.samples();
    let (geso, pdff, gs, ps) = match cfg.controller {
        ControllerKind::Geso => (samples, other_samples, &summary, &other_summary),
        ControllerKind::Pdff => (other_samples, samples, &other_summary, &summary),
    };
    let name = AXES[axis];
    let axis_of = |s: &Summary| match axis {
        0 => s.x.clone(),
        1 => s.y.clone(),
        _ => s.phi.clone(),
    };
    let compared = gs.status() == RunStatus::Ok && ps.status() == RunStatus::Ok;
    let ratio = axis_of(ps).rms_error / axis_of(gs).rms_error;
    let mut drawn = Vec::new();
    drawn.push(figure(f5, &mut batch, |p| {
        fig5(
            p,
            samples,
            axis,
            name,
            &format!(
                "{:?} scenario, {:?} controller: axis {name}",
                cfg.scenario, cfg.controller
            ),
        )
    })?);
    drawn.push(figure(f4, &mut batch, |p| fig4(p, geso, pdff, axis, name))?);
    // the paper set-up's peaking run again with the smooth clutch, beside Fig. 5
    let clutch_time = if cfg.clutch_time > 0.0 {
        cfg.clutch_time
    } else {
        PAPER_SETUP_CLUTCH
    };
    let clutch_summary = match f5_clutch {
        Some(file) => {
            let clutched = ClosedLoopConfig {
                clutch_time,
                ..cfg.clone()
            };
            let (cs, c_kept) = collect(&clutched, None)?;
            let c_samples = c_kept.samples();
            drawn.push(figure(file, &mut batch, |p| {
                fig5(
                    p,
                    c_samples,
                    axis,
                    name,
                    &format!(
                        "{:?} scenario, {:?} controller, clutch {clutch_time} s: axis {name}",
                        cfg.scenario, cfg.controller
                    ),
                )
            })?);
            Some(cs)
        }
        None => None,
    };
    // Fig. 3: input-gain error eps on every axis
    let mut runs = Vec::new();
    let mut eps_table = Vec::new();
    for eps in FIG3_EPS {
        let mut c = cfg.clone();
        c.controller = ControllerKind::Geso;
        c.params.mover.input_gain_error = [eps; 3];
        // the run with the loop's own configuration is the one already made
        let (s, tr) = if same_run(&c, &cfg) {
            let points = samples
                .iter()
                .map(|s| (s.t, s.q[axis] - s.q_ref[axis]))
                .collect();
            (summary.clone(), points)
        } else {
            collect_error(&c, axis)?
        };
        let st = s.status();
        let metric = |v: f64| (st != RunStatus::Diverged).then_some(v);
        eps_table.push(serde_json::json!({ "eps": eps, "status": st, "rms_error": metric(axis_of(&s).rms_error), "max_error": metric(axis_of(&s).max_error) }));
        runs.push((format!("eps = {eps}"), tr));
    }
    drawn.push(figure(f3, &mut batch, |p| {
        fig_runs(
            p,
            &format!("Tracking error e_{name} for input-gain errors eps (GESO)"),
            &runs,
            name,
        )
    })?);
    let json = serde_json::json!({
        "scenario": summary.scenario,
        "controller": summary.controller,
        "status": summary.status(),
        "x": summary.x, "y": summary.y, "phi": summary.phi,
        "window": { "from": cfg.settle, "rule": "rms_error, max_error and the estimation errors over t >= from; max_error_whole_run and peak_force over the whole run" },
        "message": summary.message,
        "samples": summary.samples,
        "saturated_samples": summary.saturated_samples,
        "comparison": {
            "axis": name,
            "geso_status": gs.status(),
            "pdff_status": ps.status(),
            "geso_rms_error": axis_of(gs).rms_error,
            "pdff_rms_error": axis_of(ps).rms_error,
            "pdff_over_geso": if compared && ratio.is_finite() { Some(ratio) } else { None },
        },
        "eps_sweep": eps_table,
        "setup": if paper_setup { "paper" } else { "realistic" },
        "clutched": clutch_summary.as_ref().map(|c| serde_json::json!({
            "clutch_time": clutch_time,
            "status": c.status(),
            "peak_force": axis_of(c).peak_force,
            "rms_error": axis_of(c).rms_error,
        })),
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| io(e.to_string()))?;
    crate::honest::check_json(
        &json,
        "summary.json",
        &[
            "message",
            "pdff_over_geso",
            "rms_error",
            "max_error",
            "clutched",
        ],
    )?;
    batch.fill(summary_file, text.as_bytes())?;
    batch.commit()?;
    let s = axis_of(&summary);
    let status = match summary.status() {
        RunStatus::Ok => String::new(),
        st => format!(" [{st:?}: not a tracking result]").to_lowercase(),
    };
    crate::print_out(&format!("{:?} scenario, {:?} controller, axis {name}: RMS error {:.3e}, max {:.3e} ({}), peak force {:.3}, max velocity error {:.3e}, max disturbance error {:.3e}{status}\n", cfg.scenario, cfg.controller, s.rms_error, s.max_error, window_text(cfg.settle, s.max_error_whole_run), s.peak_force, s.max_velocity_error, s.max_disturbance_error))?;
    crate::print_out(&format!(
        "observer: {}\n",
        if summary.generated_observer {
            "generated at compile time (geso::observers::PaperGeso)"
        } else {
            "runtime"
        }
    ))?;
    crate::print_out(&comparison_line(
        name,
        [axis_of(gs).rms_error, axis_of(ps).rms_error],
        [gs.status(), ps.status()],
    ))?;
    if let Some(c) = &clutch_summary {
        crate::print_out(&format!(
            "with the clutch ({clutch_time} s): peak force {:.3} (without: {:.3}), RMS error {:.3e}\n",
            axis_of(c).peak_force,
            s.peak_force,
            axis_of(c).rms_error
        ))?;
    }
    drawn.sort();
    crate::print_out(&format!(
        "wrote {}/summary.json, trace.csv{}\n",
        out.display(),
        drawn_list(&drawn)
    ))?;
    if summary.diverged {
        return Err(Failure {
            code: 1,
            message: summary.message.unwrap_or_else(|| "the run diverged".into()),
        });
    }
    Ok(())
}
