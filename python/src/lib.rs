//! The Python extension `geso._geso`: a thin shell over the library crates, like
//! `gpio-macros` over `codegen`. It converts arguments (JSON specs, numpy arrays) and maps
//! errors; every number is computed by `observer-design` or `codegen`.
//!
//! Errors: input that breaks a documented rule (a range, a parse, a shape) raises
//! `ValueError` with the library's one-line message; a valid request the numerics cannot
//! carry out (a singular Lyapunov equation, an inaccurate placement) raises
//! `geso.DesignError`. No panic reaches Python: pyo3 turns one into `PanicException`, and
//! the inputs are checked before the numerics run.

use faer::Mat;
use num_complex::Complex64;
use numpy::{PyArray2, PyReadonlyArray2};
use observer_design::design_file::{DesignFile, FileFormat};
use observer_design::lyapunov::{solve_continuous, solve_stein, LyapunovError};
use observer_design::placement::{place, PlacementError};
use observer_design::{DesignError, DesignSpec, PoleSet};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(_geso, DesignErrorPy, PyException, "A valid request the numerics cannot carry out (a singular equation, an inaccurate placement, a bound beyond reach).");

fn value_error(message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(message.to_string())
}

fn design_error(message: impl std::fmt::Display) -> PyErr {
    DesignErrorPy::new_err(message.to_string())
}

/// A design error as Python sees it: input rules are `ValueError`, the rest `DesignError`.
fn from_design(e: DesignError) -> PyErr {
    match e {
        DesignError::Range(_)
        | DesignError::Poles(_)
        | DesignError::PoleSpec
        | DesignError::PoleListCount { .. }
        | DesignError::Q { .. }
        | DesignError::Model(_) => value_error(e),
        other => design_error(other),
    }
}

/// Designs the spec given as JSON (the `spec` of a design file) and returns the whole
/// design file as JSON.
#[pyfunction]
fn design(spec_json: &str) -> PyResult<String> {
    let spec: DesignSpec = serde_json::from_str(spec_json).map_err(value_error)?;
    let file = DesignFile::new(&spec).map_err(from_design)?;
    file.to_text(FileFormat::Json).map_err(design_error)
}

/// Reads a design file (JSON or TOML text): designs its spec again and refuses numbers that
/// are not the spec's design. Returns the file as JSON.
#[pyfunction]
#[pyo3(signature = (text, toml = false))]
fn read_design(text: &str, toml: bool) -> PyResult<String> {
    let format = if toml {
        FileFormat::Toml
    } else {
        FileFormat::Json
    };
    let file = DesignFile::parse(text, format).map_err(value_error)?;
    file.to_text(FileFormat::Json).map_err(design_error)
}

/// The matrix of a numpy array, checked finite.
fn matrix(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Mat<f64>> {
    let v = a.as_array();
    if v.iter().any(|x| !x.is_finite()) {
        return Err(value_error(format!("{name}: every entry must be finite")));
    }
    Ok(Mat::from_fn(v.nrows(), v.ncols(), |i, j| v[(i, j)]))
}

fn square(m: &Mat<f64>, name: &str) -> PyResult<()> {
    if m.nrows() == 0 || m.nrows() != m.ncols() {
        return Err(value_error(format!(
            "{name}: must be a non-empty square matrix, got {}x{}",
            m.nrows(),
            m.ncols()
        )));
    }
    Ok(())
}

fn to_numpy<'py>(py: Python<'py>, m: &Mat<f64>) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect();
    PyArray2::from_vec2(py, &rows).expect("rows of equal length")
}

fn lyapunov_error(e: LyapunovError) -> PyErr {
    match e {
        LyapunovError::NotSquare { .. }
        | LyapunovError::DimensionMismatch { .. }
        | LyapunovError::NonFinite { .. }
        | LyapunovError::NotSymmetric { .. } => value_error(e),
        other => design_error(other),
    }
}

/// `solve(a, q, stein)` in python-control's convention: `A X + X A^T + Q = 0` (`lyap`), or
/// `A X A^T - X + Q = 0` (`dlyap`). The library solves the transposed forms
/// `A^T P + P A = -Q` and `Phi^T P Phi - P = -Q`, so it is given `A^T`.
fn solve<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    stein: bool,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (a, q) = (matrix(&a, "a")?, matrix(&q, "q")?);
    square(&a, "a")?;
    square(&q, "q")?;
    if a.nrows() != q.nrows() {
        return Err(value_error(format!(
            "q: must be {n}x{n} like a, got {m}x{m}",
            n = a.nrows(),
            m = q.nrows()
        )));
    }
    if a.nrows() > 2000 {
        return Err(value_error(format!(
            "a: {}x{} is beyond the 2000x2000 the solvers take",
            a.nrows(),
            a.nrows()
        )));
    }
    let at = a.transpose().to_owned();
    let s = if stein {
        solve_stein(at.as_ref(), q.as_ref())
    } else {
        solve_continuous(at.as_ref(), q.as_ref())
    }
    .map_err(lyapunov_error)?;
    Ok(to_numpy(py, &s.p))
}

/// `X` with `A X + X A^T + Q = 0` (python-control's `lyap(A, Q)`).
#[pyfunction]
fn lyap<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    solve(py, a, q, false)
}

/// `X` with `A X A^T - X + Q = 0` (python-control's `dlyap(A, Q)`).
#[pyfunction]
fn dlyap<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    solve(py, a, q, true)
}

/// The observer gain `L` (`n x p`) with `eig(A - L C) = poles`, and how it was found:
/// `(L, method, pole_error, eigenvector_condition)`; the poles as `(re, im)` pairs.
#[pyfunction]
fn place_observer<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    c: PyReadonlyArray2<'py, f64>,
    poles: Vec<(f64, f64)>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, String, f64, f64)> {
    let poles: Vec<Complex64> = poles
        .into_iter()
        .map(|(re, im)| Complex64::new(re, im))
        .collect();
    let (a, c) = (matrix(&a, "a")?, matrix(&c, "c")?);
    square(&a, "a")?;
    let n = a.nrows();
    if n > 64 || c.ncols() != n || c.nrows() == 0 || c.nrows() > n {
        return Err(value_error(format!(
            "a {n}x{n} and c {}x{}: need n in 1..=64 and c p x n with p in 1..=n",
            c.nrows(),
            c.ncols()
        )));
    }
    if poles.len() != n {
        return Err(value_error(format!("{} poles for n = {n}", poles.len())));
    }
    // the same validation as the CLI: stable, finite, conjugate pairs
    let set = PoleSet::new(poles).map_err(value_error)?;
    let p = place(a.as_ref(), c.as_ref(), set.as_slice()).map_err(|e| match e {
        PlacementError::Inaccurate { .. } => design_error(e),
        other => value_error(other),
    })?;
    let method = serde_json::to_value(p.method)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    Ok((
        to_numpy(py, &p.gain),
        method,
        p.pole_error,
        p.eigenvector_condition,
    ))
}

/// The generated observer of a design file (JSON): Rust source, or C as `(header, source)`
/// joined by a form feed.
#[pyfunction]
#[pyo3(signature = (design_json, lang = "rust", float = "f64", name = "Observer"))]
fn codegen_source(design_json: &str, lang: &str, float: &str, name: &str) -> PyResult<String> {
    let file = DesignFile::parse(design_json, FileFormat::Json).map_err(value_error)?;
    let f = match float {
        "f64" => codegen::Float::F64,
        "f32" => codegen::Float::F32,
        other => {
            return Err(value_error(format!(
                "float {other:?}: must be \"f64\" or \"f32\""
            )))
        }
    };
    match lang {
        "rust" => {
            let g = codegen::rust::generate_float(&file.design, name, f).map_err(value_error)?;
            codegen::to_source(&g).map_err(value_error)
        }
        "c" => {
            let c = codegen::c::generate_c_float(&file.design, name, f).map_err(value_error)?;
            Ok(format!("{}\u{c}{}", c.header, c.source))
        }
        other => Err(value_error(format!(
            "lang {other:?}: must be \"rust\" or \"c\""
        ))),
    }
}

/// Reads a comma-separated pole list with the command line's parser and validation
/// (stable, finite, conjugate pairs): `[[re, im], ...]`.
#[pyfunction]
fn parse_poles(text: &str) -> PyResult<Vec<[f64; 2]>> {
    let set = PoleSet::parse_list(text).map_err(value_error)?;
    Ok(set.as_slice().iter().map(|z| [z.re, z.im]).collect())
}

/// One closed-loop run of the built-in stage (`geso simulate` without figures): the summary
/// as JSON and the trace as columns `t`, `q_x`, ... `y_phi`, `saturated` (the names of
/// `trace.csv`).
#[pyfunction]
#[pyo3(signature = (scenario = "paper", controller = "geso", observer = "discrete", order = 5,
    bandwidth = 300.0, sample_time = 1e-4, duration = None, kp = None, kd = None,
    initial_pose = None, observer_start = "reference"))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    scenario: &str,
    controller: &str,
    observer: &str,
    order: usize,
    bandwidth: f64,
    sample_time: f64,
    duration: Option<f64>,
    kp: Option<f64>,
    kd: Option<f64>,
    initial_pose: Option<[f64; 3]>,
    observer_start: &str,
) -> PyResult<(String, Bound<'py, pyo3::types::PyDict>)> {
    use geso::closed_loop::{run, ClosedLoopConfig, ObserverStart, SimError};
    use geso::control::{ControllerKind, LawGains};
    use geso::observers::ObserverKind;
    use geso::scenario::Scenario;
    let pick = |what: &str, value: &str, options: &[&str]| -> PyResult<usize> {
        options.iter().position(|o| *o == value).ok_or_else(|| {
            value_error(format!(
                "{what} {value:?}: must be one of {}",
                options.join(", ")
            ))
        })
    };
    let scenario = [Scenario::Paper, Scenario::Scan, Scenario::Circle]
        [pick("scenario", scenario, &["paper", "scan", "circle"])?];
    let controller = [ControllerKind::Geso, ControllerKind::Pdff]
        [pick("controller", controller, &["geso", "pdff"])?];
    let observer = [
        ObserverKind::Discrete,
        ObserverKind::GpiPlus,
        ObserverKind::Continuous,
    ][pick(
        "observer",
        observer,
        &["discrete", "gpi-plus", "continuous"],
    )?];
    let observer_start = [ObserverStart::Reference, ObserverStart::Measurement][pick(
        "observer_start",
        observer_start,
        &["reference", "measurement"],
    )?];
    let law = match (kp, kd) {
        (None, None) => LawGains::paper(),
        (Some(kp), Some(kd)) => LawGains {
            kp: [kp; 3],
            kd: [kd; 3],
        },
        _ => return Err(value_error("give kp and kd together")),
    };
    let params = ClosedLoopConfig::default().params;
    let cfg = ClosedLoopConfig {
        scenario,
        controller,
        observer,
        order,
        bandwidth,
        sample_time,
        feedforward_lead: 0.5 * sample_time,
        substeps: geso::closed_loop::default_substeps(
            observer,
            params.disturbances.current_lag.enabled,
        ),
        duration,
        law,
        initial_pose,
        observer_start,
        ..ClosedLoopConfig::default()
    };
    let mut samples = Vec::new();
    let summary = py
        .detach(|| run(&cfg, |s| samples.push(s.clone())))
        .map_err(|e| match e {
            SimError::Range(r) => value_error(r),
            SimError::Params(p) => value_error(p),
            other => design_error(other),
        })?;
    let mut value = serde_json::to_value(&summary).map_err(design_error)?;
    value["status"] = serde_json::to_value(summary.status()).map_err(design_error)?;
    let columns = pyo3::types::PyDict::new(py);
    columns.set_item(
        "t",
        numpy::PyArray1::from_vec(py, samples.iter().map(|s| s.t).collect()),
    )?;
    type Field = fn(&geso::closed_loop::Sample) -> [f64; 3];
    let fields: [(&str, Field); 12] = [
        ("q", |s| s.q),
        ("q_ref", |s| s.q_ref),
        ("qd", |s| s.qd),
        ("qd_ref", |s| s.qd_ref),
        ("qdd", |s| s.qdd),
        ("qdd_ref", |s| s.qdd_ref),
        ("tau_r", |s| s.tau_r),
        ("tau_applied", |s| s.tau_applied),
        ("f", |s| s.f),
        ("f_hat", |s| s.f_hat),
        ("qd_hat", |s| s.qd_hat),
        ("y", |s| s.y),
    ];
    for (name, get) in fields {
        for (a, axis) in ["x", "y", "phi"].iter().enumerate() {
            let column: Vec<f64> = samples.iter().map(|s| get(s)[a]).collect();
            columns.set_item(
                format!("{name}_{axis}"),
                numpy::PyArray1::from_vec(py, column),
            )?;
        }
    }
    columns.set_item(
        "saturated",
        numpy::PyArray1::from_vec(py, samples.iter().map(|s| s.saturated).collect()),
    )?;
    Ok((value.to_string(), columns))
}

/// Ones the Python side needs from the library: `(max order, max axes)`.
#[pyfunction]
fn limits() -> (usize, usize) {
    (
        *observer_design::limits::ORDER.end(),
        *observer_design::limits::AXES.end(),
    )
}

/// The module.
#[pymodule]
fn _geso(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DesignError", m.py().get_type::<DesignErrorPy>())?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(read_design, m)?)?;
    m.add_function(wrap_pyfunction!(lyap, m)?)?;
    m.add_function(wrap_pyfunction!(dlyap, m)?)?;
    m.add_function(wrap_pyfunction!(place_observer, m)?)?;
    m.add_function(wrap_pyfunction!(codegen_source, m)?)?;
    m.add_function(wrap_pyfunction!(limits, m)?)?;
    m.add_function(wrap_pyfunction!(parse_poles, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
