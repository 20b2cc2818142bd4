//! `geso.identify`: `geso identify` on arrays (`geso::identify`), the columns found by the
//! command line's rule, the result as JSON with the plant file's text.

use crate::{design_error, interruptible, value_error};
use geso::identify::record::{Columns, Record};
use geso::identify::{identify, Identification, IdentifyError, Options};
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;

/// The options of `geso.identify`, as JSON (the command line's flags).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PyOptions {
    confidence: f64,
    max_delay: usize,
    coulomb_velocity: Option<f64>,
    ripple_period: Option<f64>,
    harmonics: usize,
    #[serde(default)]
    gain_harmonics: usize,
    /// the axis's name; `None`: the trace's axis, else `x`
    name: Option<String>,
    force_limit: Option<f64>,
    source: String,
}

/// `--data`'s errors: a record that cannot be identified is a `DesignError` (the command
/// line's exit 1), the rest `ValueError` (exit 2); an option's error names its flag.
fn identify_error(e: IdentifyError, what: &str) -> PyErr {
    match &e {
        IdentifyError::NotIdentifiable(_) => design_error(format!("{what}: {e}")),
        IdentifyError::Option { name, .. } => {
            value_error(format!("--{}: {e}", name.replace('_', "-")))
        }
        _ => value_error(format!("{what}: {e}")),
    }
}

/// The names of `t, u, y, r, saturated`.
type ColumnNames = (String, String, String, Option<String>, Option<String>);

/// The columns `t, u, y, r, saturated` of a table with these names: `columns` (`"t,u,y"` or
/// `"t,u,y,r"`) or the command line's detection (a `geso simulate` trace, else `t,u,y[,r]`).
/// `r` and `saturated` are `None` when absent.
#[pyfunction]
#[pyo3(signature = (names, columns = None))]
pub fn identify_columns(names: Vec<String>, columns: Option<&str>) -> PyResult<ColumnNames> {
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let cols = match columns {
        Some(list) => Columns::parse(list).map_err(|e| value_error(format!("--columns: {e}")))?,
        None => Columns::detect(&refs).map_err(|e| value_error(format!("--data: {e}")))?,
    };
    for name in [Some(&cols.t), Some(&cols.u), Some(&cols.y), cols.r.as_ref()]
        .into_iter()
        .flatten()
    {
        if !refs.contains(&name.as_str()) {
            let near = geso::trajectory_file::suggest(name, refs.iter().copied());
            return Err(value_error(format!(
                "--data: no column {name:?}{} among {:?}",
                near.map(|s| format!(" (did you mean {s:?}?)"))
                    .unwrap_or_default(),
                names.join(",")
            )));
        }
    }
    Ok((cols.t, cols.u, cols.y, cols.r, cols.saturated))
}

/// `geso identify` of the columns (float64 vectors of one length; `saturated` a 0/1 column),
/// without the interpreter lock. Returns JSON: `report` (the command line's table),
/// `method`, `estimates` (name -> value, low, high), `ripple`, `delay`, `delay_j`,
/// `resolution`, `fit`, and `plant_toml` (the plant file) or `plant_error` (why there is
/// none: an estimate outside the plant file's ranges).
#[pyfunction]
#[pyo3(signature = (t, u, y, r, saturated_name, saturated, options_json))]
#[allow(clippy::too_many_arguments)]
pub fn identify_arrays(
    py: Python<'_>,
    t: PyReadonlyArray1<'_, f64>,
    u: PyReadonlyArray1<'_, f64>,
    y: PyReadonlyArray1<'_, f64>,
    r: Option<PyReadonlyArray1<'_, f64>>,
    saturated_name: Option<String>,
    saturated: Option<PyReadonlyArray1<'_, f64>>,
    options_json: &str,
) -> PyResult<String> {
    let o: PyOptions = serde_json::from_str(options_json).map_err(value_error)?;
    let column = |a: &PyReadonlyArray1<'_, f64>| a.as_array().to_vec();
    let (t, u, y) = (column(&t), column(&u), column(&y));
    let r = r.as_ref().map(column);
    let flags = saturated.as_ref().map(column);
    run(py, o, move || {
        let record = Record::new(&t, u, y, r)?;
        match (saturated_name, flags) {
            (Some(name), Some(flags)) => record.with_saturated(&flags, &name),
            _ => Ok(record),
        }
    })
}

/// `geso identify --data` of a CSV's text, with `--columns` when given (the record read and
/// checked by the command line's reader); returns what [`identify_arrays`] does.
#[pyfunction]
#[pyo3(signature = (text, columns, options_json))]
pub fn identify_csv(
    py: Python<'_>,
    text: String,
    columns: Option<&str>,
    options_json: &str,
) -> PyResult<String> {
    let o: PyOptions = serde_json::from_str(options_json).map_err(value_error)?;
    let cols = columns
        .map(Columns::parse)
        .transpose()
        .map_err(|e| value_error(format!("--columns: {e}")))?;
    run(py, o, move || Record::from_csv(&text, cols.as_ref()))
}

/// The record made by `record`, identified with the options, without the interpreter lock;
/// the result as JSON.
fn run(
    py: Python<'_>,
    o: PyOptions,
    record: impl FnOnce() -> Result<Record, IdentifyError> + Send + 'static,
) -> PyResult<String> {
    let what = o.source.clone();
    geso::identify::plant_file::check_force_limit(o.force_limit)
        .map_err(|e| identify_error(e, &what))?;
    let options = Options {
        confidence: o.confidence,
        max_delay: o.max_delay,
        coulomb_velocity: o.coulomb_velocity,
        ripple: o.ripple_period.map(|p| (p, o.harmonics)),
        gain_harmonics: o.gain_harmonics,
    };
    options.check().map_err(|e| identify_error(e, &what))?;
    let work = move || -> Result<(Record, Identification), IdentifyError> {
        let record = record()?;
        let id = identify(&record, &options)?;
        Ok((record, id))
    };
    let (record, id) = interruptible(py, None, work)?.map_err(|e| identify_error(e, &what))?;
    let e = |e: &geso::identify::fit::Estimate| serde_json::json!([e.value, e.low, e.high]);
    let mut estimates = serde_json::Map::new();
    for (name, est) in &id.fit.parameters {
        if !name.starts_with("ripple_") && !name.starts_with("gain_") {
            estimates.insert(name.clone(), e(est));
        }
    }
    estimates.insert("lag".into(), e(&id.fit.lag));
    estimates.insert("sensor.noise".into(), e(&id.sensor.noise));
    let harmonics = |list: &[geso::identify::Harmonic]| -> Vec<serde_json::Value> {
        list.iter()
            .map(|h| {
                serde_json::json!({
                    "period": h.period,
                    "amplitude": e(&h.amplitude),
                    "phase": h.phase,
                })
            })
            .collect()
    };
    let (ripple, gain_ripple) = (harmonics(&id.ripple), harmonics(&id.gain_ripple));
    // a missing force limit is the caller's to give (ValueError), an estimate outside the
    // plant file's ranges the data's (DesignError)
    let (plant_toml, plant_error, plant_error_usage) = match id.plant_file_text(
        o.name.as_deref().or(record.axis.as_deref()).unwrap_or("x"),
        o.force_limit,
        &o.source,
    ) {
        Ok(text) => (Some(text), None, false),
        Err(err @ IdentifyError::NoForceLimit { .. }) => {
            (None, Some(format!("--force-limit: {err}")), true)
        }
        Err(err) => (None, Some(err.to_string()), false),
    };
    let (j, dof, p) = id.fit.j;
    let report = format!(
        "{} from {} samples at {} s: {}\n{}",
        o.source,
        record.len(),
        observer_design::limits::num(record.sample_time),
        id.method(),
        id.table()
    );
    Ok(serde_json::json!({
        "report": report,
        "method": id.method(),
        "estimates": estimates,
        "ripple": ripple,
        "gain_ripple": gain_ripple,
        "delay": id.fit.delay,
        "delay_j": id.fit.delay_j,
        "consistent_delays": id.fit.consistent_delays,
        "delay_note": id.delay_note(),
        "saturated": id.saturated,
        "resolution": id.sensor.resolution,
        "fit": {
            "rows": id.fit.rows,
            "residual_rms": id.fit.residual_rms,
            "explained": id.fit.explained,
            "j": j,
            "dof": dof,
            "p": p,
            "bandwidth": id.fit.bandwidth,
            "model_rejected": !id.misfit().is_empty(),
            "misfit": id.misfit(),
            "tests": id.fit.diagnosis.tests.iter().map(|t| serde_json::json!({"name": t.name, "statistic": t.statistic, "dof": [t.dof.0, t.dof.1], "p": t.p, "period": t.period, "scanned": t.scanned})).collect::<Vec<_>>(),
            "level": id.fit.diagnosis.level,
        },
        "picture": id.picture(&record),
        "holdout": id.fit.holdout.map(|(held, seen)| serde_json::json!({"held_out": held, "fitted": seen})),
        "sample_time": id.sample_time,
        "samples": id.samples,
        "confidence": id.options.confidence,
        "plant_toml": plant_toml,
        "plant_error": plant_error,
        "plant_error_usage": plant_error_usage,
    })
    .to_string())
}

/// `geso identify --trace` of a trace's CSV text: eps of every axis (or `axis`), the model's
/// gain `input_gain` (one axis) or the built-in stage's (axes x, y, phi). Returns JSON: a
/// list of `{axis, eps: [value, low, high], input_gain, method, rows, residual_rms,
/// explained}` or `{axis, error}`.
#[pyfunction]
#[pyo3(signature = (text, columns, axis, input_gain, confidence, source, delay = None, lag = None, window = geso::identify::trace::INSTRUMENT_WINDOW))]
#[allow(clippy::too_many_arguments)]
pub fn identify_trace(
    py: Python<'_>,
    text: String,
    columns: Option<&str>,
    axis: Option<String>,
    input_gain: Option<f64>,
    confidence: f64,
    source: String,
    delay: Option<usize>,
    lag: Option<f64>,
    window: f64,
) -> PyResult<String> {
    use geso::identify::record::csv_header;
    use geso::identify::trace::{
        estimate_eps, only_axis, read_trace, stage_mass, Dynamics, TraceColumns,
    };
    let what = format!("--trace {source}");
    // the axis's delay and lag: given, else the built-in stage's when its gain is used
    let stage = stage_model::params::StageParams::default();
    let (stage_delay, stage_lag) = if input_gain.is_none() {
        let l = &stage.disturbances.current_lag;
        (
            usize::from(stage.sensor.delay),
            if l.enabled { l.time_constant } else { 0.0 },
        )
    } else {
        (0, 0.0)
    };
    let dynamics = Dynamics {
        delay: delay.unwrap_or(stage_delay),
        lag: lag.unwrap_or(stage_lag),
        window,
    };
    if !(0.5..=0.999).contains(&confidence) {
        return Err(value_error(format!(
            "--confidence: confidence = {}: must be in [0.5, 0.999]",
            observer_design::limits::num(confidence)
        )));
    }
    let mut axes = match columns {
        Some(list) => vec![TraceColumns::parse(list, axis.as_deref().unwrap_or("x"))
            .map_err(|e| value_error(format!("--columns: {e}")))?],
        None => {
            let header = csv_header(&text).map_err(|e| identify_error(e, &what))?;
            let refs: Vec<&str> = header.iter().map(String::as_str).collect();
            TraceColumns::detect(&refs).map_err(|e| identify_error(e, &what))?
        }
    };
    if let (Some(a), None) = (&axis, columns) {
        axes = only_axis(axes, a).map_err(|e| value_error(format!("--axis {a:?}: {e}")))?;
    }
    let gains: Vec<f64> = match input_gain {
        Some(b) => {
            if axes.len() != 1 {
                return Err(value_error(format!(
                    "--input-gain gives one axis's model gain and the trace has {} axes: choose one with --axis",
                    axes.len()
                )));
            }
            if !(b.is_finite() && b > 0.0 && b <= 1e6) {
                return Err(value_error(format!(
                    "--input-gain {}: must be in (0, 1e6]",
                    observer_design::limits::num(b)
                )));
            }
            vec![b]
        }
        None => {
            let params = stage_model::params::StageParams::default();
            axes.iter()
                .map(|c| {
                    stage_mass(&params, &c.axis)
                        .map(|(m, _)| 1.0 / m)
                        .map_err(value_error)
                })
                .collect::<PyResult<_>>()?
        }
    };
    let work = move || -> Result<Vec<serde_json::Value>, IdentifyError> {
        let traces = read_trace(&text, &axes)?;
        Ok(axes
            .iter()
            .zip(&traces)
            .zip(&gains)
            .map(
                |((c, tr), &beta)| match estimate_eps(tr, beta, dynamics, confidence) {
                    Ok(e) => serde_json::json!({
                        "axis": c.axis,
                        "eps": [e.eps.value, e.eps.low, e.eps.high],
                        "input_gain": beta,
                        "delay": dynamics.delay,
                        "lag": dynamics.lag,
                        "window": dynamics.window,
                        "method": e.method(),
                        "rows": e.rows,
                        "residual_rms": e.residual_rms,
                        "explained": e.explained,
                    }),
                    Err(err) => serde_json::json!({ "axis": c.axis, "error": err.to_string() }),
                },
            )
            .collect())
    };
    let out = interruptible(py, None, work)?.map_err(|e| identify_error(e, &what))?;
    Ok(serde_json::Value::Array(out).to_string())
}
