//! `geso simulate --plant FILE` and `--trajectory FILE`: the sampled loop around a user's
//! axis or the stage, along a trajectory file or a scenario, GESO beside PD+FF.

use crate::loop_args::Setup;
use crate::output::{reserve_in, Batch};
use crate::report::{comparison_line, figure, window_text};
use crate::report::{fig4, fig5, TraceWriter};
use crate::runs::collect_plant;
use crate::Failure;
use geso::closed_loop::{RunStatus, Sample};
use geso::control::ControllerKind;
use std::path::Path;

/// The files written into `--out`.
const FILES: [&str; 4] = [
    "trace.csv",
    "summary.json",
    "fig5_signals.png",
    "fig4_geso_vs_pdff.png",
];

/// The axis the figures show: the one whose reference moves the most (the first on a tie).
fn moving_axis(samples: &[Sample], axes: usize) -> usize {
    let range = |a: usize| {
        let (lo, hi) = samples.iter().fold((f64::MAX, f64::MIN), |(lo, hi), s| {
            (lo.min(s.q_ref[a]), hi.max(s.q_ref[a]))
        });
        hi - lo
    };
    (0..axes).fold(0, |best, a| if range(a) > range(best) { a } else { best })
}

/// Runs the setup (`setup.is_custom()`), writes the trace, the summary and two figures.
pub fn run(
    setup: &Setup,
    out: &Path,
    plant_file: Option<&Path>,
    trajectory: Option<&Path>,
    trace_every: usize,
) -> Result<(), Failure> {
    let names: Vec<String> = FILES.iter().map(|f| f.to_string()).collect();
    let mut files = reserve_in(out, &names, "--out")?.into_iter();
    let mut next = || files.next().expect("one reservation per file");
    let (trace, summary_file, f5, f4) = (next(), next(), next(), next());
    let io = |m: String| Failure {
        code: 1,
        message: m,
    };
    let cfg = &setup.cfg;
    let axis_names: Vec<String> = {
        let plant = setup.new_plant()?;
        (0..plant.axes()).map(|a| plant.axis_name(a)).collect()
    };
    let name_refs: Vec<&str> = axis_names.iter().map(String::as_str).collect();
    let mut writer =
        TraceWriter::create(trace.tmp_path(), &name_refs, trace_every, cfg.sample_time)
            .map_err(io)?;
    let (summary, kept) = collect_plant(setup, cfg.controller, Some(&mut writer))?;
    writer.finish().map_err(io)?;
    let mut batch = Batch::new();
    batch.add(trace);
    let samples = kept.samples();
    let other = match cfg.controller {
        ControllerKind::Geso => ControllerKind::Pdff,
        ControllerKind::Pdff => ControllerKind::Geso,
    };
    let (other_summary, other_kept) = collect_plant(setup, other, None)?;
    let other_samples = other_kept.samples();
    let (geso, pdff, gs, ps) = match cfg.controller {
        ControllerKind::Geso => (samples, other_samples, &summary, &other_summary),
        ControllerKind::Pdff => (other_samples, samples, &other_summary, &summary),
    };
    let axis = moving_axis(samples, axis_names.len());
    let name = axis_names[axis].as_str();
    let plant_text = match plant_file {
        Some(p) => format!("plant {}", p.display()),
        None => "the stage".to_string(),
    };
    let reference_text = match trajectory {
        Some(t) => format!("trajectory {}", t.display()),
        None => format!("{:?} scenario", cfg.scenario).to_lowercase(),
    };
    let drawn = [
        figure(f4, &mut batch, |p| fig4(p, geso, pdff, axis, name))?,
        figure(f5, &mut batch, |p| {
            fig5(
                p,
                samples,
                axis,
                name,
                &format!(
                    "{plant_text}, {reference_text}, {:?}: axis {name}",
                    cfg.controller
                ),
            )
        })?,
    ];
    let compared = gs.status() == RunStatus::Ok && ps.status() == RunStatus::Ok;
    let (g_rms, p_rms) = (
        gs.axes[axis].summary.rms_error,
        ps.axes[axis].summary.rms_error,
    );
    let ratio = p_rms / g_rms;
    let json = serde_json::json!({
        "plant": plant_file.map(|p| p.display().to_string()).unwrap_or_else(|| "stage".into()),
        "reference": trajectory.map(|p| p.display().to_string()).unwrap_or_else(|| format!("{:?}", cfg.scenario).to_lowercase()),
        "controller": summary.controller,
        "status": summary.status(),
        "axes": summary.axes,
        "window": { "from": cfg.settle, "rule": "rms_error, max_error and the estimation errors over t >= from; max_error_whole_run and peak_force over the whole run" },
        "message": summary.message,
        "samples": summary.samples,
        "saturated_samples": summary.saturated_samples,
        "law": { "kp": &cfg.law.kp[..axis_names.len()], "kd": &cfg.law.kd[..axis_names.len()], "source": &setup.law_source },
        "observer": {
            "order": cfg.order,
            "sample_time": cfg.sample_time,
            "gains": if cfg.observer_gains.is_some() { "design file" } else { "bandwidth" },
            "bandwidth": cfg.observer_gains.is_none().then_some(cfg.bandwidth),
        },
        "substeps": cfg.substeps,
        "stability": {
            "rule": "stable: every pole of the sampled linear loop inside the unit circle (geso analyze's verdict); for a run the analysis does not model, the growth test of the error",
            "linear_stable": summary.linear_stable,
            "error_rising_at_end": summary.growing,
            "pdff_linear_stable": if cfg.controller == ControllerKind::Pdff { summary.linear_stable } else { other_summary.linear_stable },
            "geso_linear_stable": if cfg.controller == ControllerKind::Geso { summary.linear_stable } else { other_summary.linear_stable },
        },
        "comparison": {
            "axis": name,
            "geso_status": gs.status(),
            "pdff_status": ps.status(),
            "geso_rms_error": g_rms,
            "pdff_rms_error": p_rms,
            "pdff_over_geso": if compared && ratio.is_finite() { Some(ratio) } else { None },
        },
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| io(e.to_string()))?;
    crate::honest::check_json(
        &json,
        "summary.json",
        &[
            "message",
            "pdff_over_geso",
            "bandwidth",
            "linear_stable",
            "pdff_linear_stable",
            "geso_linear_stable",
        ],
    )?;
    batch.fill(summary_file, text.as_bytes())?;
    batch.commit()?;
    let s = &summary.axes[axis].summary;
    let status = match summary.status() {
        RunStatus::Ok => String::new(),
        st => format!(" [{st:?}: not a tracking result]").to_lowercase(),
    };
    crate::print_out(&format!(
        "{plant_text}, {reference_text}, {:?} controller, axis {name}: RMS error {:.3e}, max {:.3e} ({}), peak force {:.3}, max velocity error {:.3e}, max disturbance error {:.3e}{status}\n",
        cfg.controller, s.rms_error, s.max_error, window_text(cfg.settle, s.max_error_whole_run), s.peak_force, s.max_velocity_error, s.max_disturbance_error
    ))?;
    crate::print_out(&comparison_line(
        name,
        [g_rms, p_rms],
        [gs.status(), ps.status()],
    ))?;
    crate::print_out(&format!(
        "wrote {}/summary.json, trace.csv{}\n",
        out.display(),
        crate::report::drawn_list(&drawn)
    ))?;
    if summary.diverged {
        return Err(Failure {
            code: 1,
            message: summary
                .message
                .clone()
                .unwrap_or_else(|| "the run diverged".into()),
        });
    }
    Ok(())
}
