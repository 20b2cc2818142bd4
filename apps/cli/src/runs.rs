//! One closed-loop run of a command, its samples kept for the figures and its trace
//! streamed: on the stage ([`collect`], [`collect_error`]) or on a `Setup`'s plant
//! ([`collect_plant`]).

use crate::loop_args::Setup;
use crate::report::{PlotSamples, TraceWriter, PLOT_POINTS};
use crate::Failure;
use geso::closed_loop::SimError;
use geso::closed_loop::{run, ClosedLoopConfig, Summary};
use geso::control::ControllerKind;
use geso::sampled_loop::{run_plant, PlantSummary};

/// Runs one configuration: its trace streamed to `trace` (when given), and the samples a
/// figure draws kept ([`PlotSamples`]), so that memory does not grow with the run's length.
pub fn collect(
    cfg: &ClosedLoopConfig,
    mut trace: Option<&mut TraceWriter>,
) -> Result<(Summary, PlotSamples), Failure> {
    let mut kept = PlotSamples::new();
    let summary = run(cfg, |s| {
        kept.push(s);
        if let Some(t) = trace.as_deref_mut() {
            t.push(s);
        }
    })
    .map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    Ok((summary, kept))
}

/// Runs one configuration and keeps only the tracking error of `axis`, at most about
/// [`PLOT_POINTS`] points of it (what a figure of several runs draws): a sweep's memory does
/// not grow with its sample count.
pub fn collect_error(
    cfg: &ClosedLoopConfig,
    axis: usize,
) -> Result<(Summary, Vec<(f64, f64)>), Failure> {
    let duration = cfg.duration.unwrap_or_else(|| cfg.scenario.trajectory().1);
    let expected = (duration / cfg.sample_time).ceil() as usize + 1;
    let every = expected.div_ceil(PLOT_POINTS).max(1);
    let mut points = Vec::with_capacity(PLOT_POINTS + 1);
    let mut k = 0usize;
    let summary = run(cfg, |s| {
        if k % every == 0 {
            points.push((s.t, s.q[axis] - s.q_ref[axis]));
        }
        k += 1;
    })
    .map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    Ok((summary, points))
}

/// One run of the setup with `controller`: its trace streamed to `trace` (when given), the
/// samples a figure draws kept.
pub fn collect_plant(
    setup: &Setup,
    controller: ControllerKind,
    mut trace: Option<&mut TraceWriter>,
) -> Result<(PlantSummary, PlotSamples), Failure> {
    let cfg = ClosedLoopConfig {
        controller,
        ..setup.cfg.clone()
    };
    let mut plant = setup.new_plant()?;
    let reference = setup.reference();
    let mut kept = PlotSamples::new();
    let summary = run_plant(plant.as_mut(), reference.as_ref(), &cfg, |s| {
        kept.push(s);
        if let Some(t) = trace.as_deref_mut() {
            t.push(s);
        }
    })
    .map_err(|e| match e {
        // the ranges were checked with the flags' names before; what is left is a valid
        // request that cannot be carried out
        SimError::Range(r) => Failure::usage(r.to_string()),
        other => Failure {
            code: 1,
            message: other.to_string(),
        },
    })?;
    let verdict = linear_verdict(setup, controller);
    Ok((summary.with_linear_verdict(verdict), kept))
}

/// The verdict of `geso analyze` on the loop of a plant-file run
/// ([`geso::sampled_loop::linear_verdict`]); `None` for the stage.
pub fn linear_verdict(setup: &Setup, controller: ControllerKind) -> Option<bool> {
    let plant = setup.plant.as_ref()?.params();
    geso::sampled_loop::linear_verdict(plant, &setup.cfg, setup.observer_poles.as_ref(), controller)
}
