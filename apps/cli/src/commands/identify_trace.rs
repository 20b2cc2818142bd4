//! `geso identify --trace`: eps, the plant's input gain over the model's, from a running
//! GESO's disturbance estimate (`geso::identify::trace`), for every axis of a trace.

use super::identify::{usage, IdentifyArgs};
use crate::Failure;
use geso::identify::record::csv_header;
use geso::identify::trace::{
    estimate_eps, only_axis, read_trace, stage_mass, Dynamics, TraceColumns,
};
use observer_design::limits::num;
use stage_model::params::StageParams;
use std::path::Path;

/// The largest trace file (bytes), as `--data`'s.
const MAX_TRACE_BYTES: u64 = 256 << 20;

/// The axis's delay and lag (each flag, else the file's) and where they came from.
fn dynamics_of(
    args: &IdentifyArgs,
    file: Option<(usize, f64, String)>,
) -> Result<(Dynamics, String), Failure> {
    if let Some(d) = args.delay.filter(|&d| d > 8) {
        return Err(Failure::usage(format!(
            "--delay {d}: must be in 0..=8 samples"
        )));
    }
    if let Some(l) = args.lag.filter(|l| !(0.0..=1.0).contains(l)) {
        return Err(Failure::usage(format!(
            "--lag {}: must be in [0, 1] s",
            num(l)
        )));
    }
    if !(0.0..=1.0).contains(&args.trace_window) {
        return Err(Failure::usage(format!(
            "--trace-window {}: must be in [0, 1] s",
            num(args.trace_window)
        )));
    }
    let (file_delay, file_lag, label) = file.unwrap_or((0, 0.0, "default: none".into()));
    let dynamics = Dynamics {
        delay: args.delay.unwrap_or(file_delay),
        lag: args.lag.unwrap_or(file_lag),
        window: args.trace_window,
    };
    let from = |flag: bool, name: &str| {
        if flag {
            format!("flag --{name}")
        } else {
            label.clone()
        }
    };
    Ok((
        dynamics,
        format!(
            "delay {} samples ({}), lag {} s ({})",
            dynamics.delay,
            from(args.delay.is_some(), "delay"),
            num(dynamics.lag),
            from(args.lag.is_some(), "lag")
        ),
    ))
}

/// The model's gain `beta` of each axis, the axis's delay and lag, and where they came from.
#[allow(clippy::type_complexity)]
fn model_gains(
    args: &IdentifyArgs,
    axes: &[TraceColumns],
) -> Result<Vec<(f64, String, Dynamics, String)>, Failure> {
    let one = |what: &str| -> Result<(), Failure> {
        if axes.len() == 1 {
            Ok(())
        } else {
            Err(Failure::usage(format!(
                "{what} gives one axis's model gain and the trace has {} axes ({}): choose one with --axis",
                axes.len(),
                axes.iter().map(|a| a.axis.as_str()).collect::<Vec<_>>().join(", ")
            )))
        }
    };
    let all = |beta: f64, source: String, file: Option<(usize, f64, String)>| {
        let (dynamics, dsource) = dynamics_of(args, file)?;
        Ok(vec![(beta, source, dynamics, dsource); axes.len()])
    };
    if let Some(b) = args.input_gain {
        one("--input-gain")?;
        // 1 / M over the masses' range [1e-6, 1e6] kg (5e-324 gave eps NaN, 1e-300 an eps
        // of 299 digits)
        if !(b.is_finite() && (1e-6..=1e6).contains(&b)) {
            return Err(Failure::usage(format!(
                "--input-gain {}: must be in [1e-6, 1e6] (1 / M over the masses' range)",
                num(b)
            )));
        }
        return all(b, "flag --input-gain".into(), None);
    }
    if let Some(m) = args.mass {
        one("--mass")?;
        if !(1e-6..=1e6).contains(&m) {
            return Err(Failure::usage(format!(
                "--mass {}: must be in [1e-6, 1e6] kg",
                num(m)
            )));
        }
        return all(1.0 / m, format!("flag --mass: 1 / {} kg", num(m)), None);
    }
    if let Some(p) = &args.plant {
        one("--plant")?;
        let plant = crate::inputs::read_plant(p, "--plant")?;
        let params = plant.params();
        let (m, key) = match params.nominal_mass {
            Some(m) => (m, "nominal_mass"),
            None => (params.mass, "mass"),
        };
        return all(
            1.0 / m,
            format!("--plant {}: 1 / {key} = 1 / {} kg", p.display(), num(m)),
            Some((
                params.sensor.delay as usize,
                params.lag,
                format!("--plant {}", p.display()),
            )),
        );
    }
    let (params, label) = match &args.config {
        Some(p) => {
            crate::output::check_input(p, "--config")?;
            let params = StageParams::from_file(p)
                .map_err(|e| Failure::usage(format!("--config {}: {e}", p.display())))?;
            (params, format!("--config {}", p.display()))
        }
        None => (
            StageParams::default(),
            "the built-in stage (geso simulate without --config; give --config, --mass or --input-gain if the run had another)".to_string(),
        ),
    };
    let lag = &params.disturbances.current_lag;
    let (dynamics, dsource) = dynamics_of(
        args,
        Some((
            usize::from(params.sensor.delay),
            if lag.enabled { lag.time_constant } else { 0.0 },
            label.split(" (").next().unwrap_or(&label).to_string(),
        )),
    )?;
    axes.iter()
        .map(|a| {
            let (m, key) = stage_mass(&params, &a.axis).map_err(Failure::usage)?;
            Ok((
                1.0 / m,
                format!("{label}: 1 / {key} = 1 / {}", num(m)),
                dynamics,
                dsource.clone(),
            ))
        })
        .collect()
}

/// Runs `geso identify --trace`.
pub fn run(args: &IdentifyArgs, trace: &Path) -> Result<(), Failure> {
    if !(0.5..=0.999).contains(&args.confidence) {
        return Err(Failure::usage(format!(
            "--confidence: confidence = {}: must be in [0.5, 0.999]",
            num(args.confidence)
        )));
    }
    crate::output::check_input_sized(trace, "--trace", MAX_TRACE_BYTES)?;
    let label = format!("--trace {}", trace.display());
    let text =
        std::fs::read_to_string(trace).map_err(|e| Failure::usage(format!("{label}: {e}")))?;
    let mut axes = match &args.columns {
        Some(list) => vec![
            TraceColumns::parse(list, args.axis.as_deref().unwrap_or("x"))
                .map_err(|e| Failure::usage(format!("--columns: {e}")))?,
        ],
        None => {
            let header = csv_header(&text).map_err(|e| usage(e, &label))?;
            let refs: Vec<&str> = header.iter().map(String::as_str).collect();
            TraceColumns::detect(&refs).map_err(|e| usage(e, &label))?
        }
    };
    if let (Some(axis), None) = (&args.axis, &args.columns) {
        axes =
            only_axis(axes, axis).map_err(|e| Failure::usage(format!("--axis {axis:?}: {e}")))?;
    }
    let gains = model_gains(args, &axes)?;
    let traces = read_trace(&text, &axes).map_err(|e| usage(e, &label))?;
    let level = format!("{} % interval", num(100.0 * args.confidence));
    let mut report = format!(
        "{}: eps (the plant's input gain over the model's) from the observer's disturbance estimate, f_hat + beta u = eps beta F_seen + c_0 + c_1 v + c_2 y (F_seen: the command through the axis's lag and delay)\n  {:<6} {:>12}   {:<28} {:>14}   {:>16}   fit\n",
        trace.display(),
        "axis",
        "eps",
        level,
        "model beta",
        "M / eps"
    );
    let mut found = 0;
    let mut notes = Vec::new();
    for ((cols, tr), (beta, source, dynamics, dsource)) in axes.iter().zip(&traces).zip(&gains) {
        match estimate_eps(tr, *beta, *dynamics, args.confidence) {
            Ok(e) => {
                found += 1;
                report.push_str(&format!(
                    "  {:<6} {:>12.6}   [{:.6}, {:.6}]{:<8} {:>14}   {:>16}   {} rows, residual RMS {:.3e}, {:.2} % explained; {}\n",
                    cols.axis,
                    e.eps.value,
                    e.eps.low,
                    e.eps.high,
                    "",
                    format!("{:.6e}", beta),
                    format!("{:.6e}", 1.0 / (beta * e.eps.value)),
                    e.rows,
                    e.residual_rms,
                    100.0 * e.explained,
                    e.method()
                ));
                notes.push(format!(
                    "  {}: the model's gain beta from {source}; the axis's {dsource}; the instruments averaged over +- {} s",
                    cols.axis,
                    num(dynamics.window)
                ));
            }
            Err(err) => {
                report.push_str(&format!("  {:<6} not estimated: {err}\n", cols.axis));
            }
        }
    }
    for n in &notes {
        report.push_str(n);
        report.push('\n');
    }
    if found == 0 {
        crate::print_out(&report)?;
        return Err(Failure {
            code: 1,
            message: format!("{label}: no axis's eps could be estimated (the reasons are above)"),
        });
    }
    report.push_str("the design's stable range of eps (`geso analyze`) must hold these; `geso tune --eps-range LOW,HIGH` designs for them\n");
    crate::print_out(&report)
}
