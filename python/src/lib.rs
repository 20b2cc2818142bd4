//! The Python extension `geso._geso`: a thin shell over the library crates, like
//! `gpio-macros` over `codegen`. It converts arguments (JSON specs, numpy arrays) and maps
//! errors; every number is computed by `observer-design` or `codegen`.
//!
//! Errors: input that breaks a documented rule (a range, a parse, a shape) raises
//! `ValueError` with the library's one-line message; a valid request the numerics cannot
//! carry out (a singular Lyapunov equation, an inaccurate placement) raises
//! `geso.DesignError`. No panic reaches Python: pyo3 turns one into `PanicException`, and
//! the inputs are checked before the numerics run.

mod identify;

use faer::Mat;
use num_complex::Complex64;
use numpy::{PyArray2, PyReadonlyArray2};
use observer_design::design_file::{DesignFile, FileFormat};
use observer_design::lyapunov::{solve_continuous, solve_stein, LyapunovError};
use observer_design::placement::{place, PlacementError};
use observer_design::{DesignSpec, PoleSet};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(geso, DesignError, PyException, "A valid request the numerics cannot carry out (a singular equation, an inaccurate placement, a bound beyond reach).");

fn value_error(message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(message.to_string())
}

fn design_error(message: impl std::fmt::Display) -> PyErr {
    DesignError::new_err(message.to_string())
}

/// A design error as Python sees it: input rules are `ValueError`, the rest `DesignError`.
fn from_design(e: observer_design::DesignError) -> PyErr {
    use observer_design::DesignError as E;
    match e {
        E::Spec(_) | E::Q { .. } | E::Model(_) => value_error(e),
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

/// Runs `work` on a worker thread while this thread waits without the interpreter lock,
/// taking it back every 20 ms to check for signals: Ctrl-C raises `KeyboardInterrupt` at once.
/// The worker is told through `stop` when it listens (the simulations stop at the next
/// sample); work that does not (a Lyapunov solve) finishes in the background and its result
/// is dropped. A panic of the worker is a `DesignError`, not a crash.
fn interruptible<T: Send + 'static>(
    py: Python<'_>,
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    work: impl FnOnce() -> T + Send + 'static,
) -> PyResult<T> {
    use std::sync::mpsc::RecvTimeoutError;
    let (tx, mut rx) = std::sync::mpsc::channel();
    std::thread::Builder::new()
        .name("geso-worker".into())
        .spawn(move || {
            let _ = tx.send(work());
        })
        .map_err(|e| design_error(format!("cannot start a worker thread: {e}")))?;
    loop {
        let (got, back) = py.detach(move || {
            let got = rx.recv_timeout(std::time::Duration::from_millis(20));
            (got, rx)
        });
        rx = back;
        match got {
            Ok(v) => return Ok(v),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                return Err(design_error(
                    "the computation stopped without a result (a panic in the library: please report it)",
                ))
            }
        }
        if let Err(e) = py.check_signals() {
            if let Some(s) = &stop {
                s.store(true, std::sync::atomic::Ordering::Relaxed);
            }
            return Err(e);
        }
    }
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
    let shape = a.as_array().dim();
    if shape.0.max(shape.1) > MAX_LYAPUNOV {
        return Err(value_error(format!(
            "a: {}x{} is beyond the {MAX_LYAPUNOV}x{MAX_LYAPUNOV} the solvers take",
            shape.0, shape.1
        )));
    }
    let (a, q) = (matrix(&a, "a")?, matrix(&q, "q")?);
    square(&a, "a")?;
    square(&q, "q")?;
    if a.nrows() != q.nrows() || q.ncols() != a.nrows() {
        return Err(value_error(format!(
            "q: must be {n}x{n} like a, got {}x{}",
            q.nrows(),
            q.ncols(),
            n = a.nrows(),
        )));
    }
    let at = a.transpose().to_owned();
    let s = interruptible(py, None, move || {
        if stein {
            solve_stein(at.as_ref(), q.as_ref())
        } else {
            solve_continuous(at.as_ref(), q.as_ref())
        }
    })?
    .map_err(lyapunov_error)?;
    finite_result(&s.p, if stein { "dlyap" } else { "lyap" })?;
    Ok(to_numpy(py, &s.p))
}

/// The largest `n` of `lyap` and `dlyap`.
const MAX_LYAPUNOV: usize = 2000;

/// A solution with an entry beyond `f64` is refused, not returned as `inf`/`nan`.
fn finite_result(m: &Mat<f64>, what: &str) -> PyResult<()> {
    let bad = (0..m.nrows()).any(|i| (0..m.ncols()).any(|j| !m[(i, j)].is_finite()));
    if bad {
        return Err(value_error(format!(
            "{what}: the solution has entries beyond f64 (about 1.8e308): the equation is too badly conditioned at this scale; scale A and Q"
        )));
    }
    Ok(())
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
    let p = interruptible(py, None, move || {
        place(a.as_ref(), c.as_ref(), set.as_slice())
    })?
    .map_err(|e| match e {
        PlacementError::Inaccurate { .. } => design_error(e),
        other => value_error(other),
    })?;
    finite_result(&p.gain, "place")?;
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
        substeps: geso::closed_loop::stage_substeps(observer, &params, sample_time),
        duration,
        law,
        initial_pose,
        observer_start,
        ..ClosedLoopConfig::default()
    };
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let cfg = ClosedLoopConfig {
        interrupt: Some(stop.clone()),
        ..cfg
    };
    let (summary, samples) = interruptible(py, Some(stop), move || {
        let mut samples = Vec::new();
        (run(&cfg, |s| samples.push(s.clone())), samples)
    })?;
    let summary = summary.map_err(|e| match e {
        SimError::Range(r) => value_error(r),
        SimError::Params(p) => value_error(p),
        other => design_error(other),
    })?;
    let mut value = serde_json::to_value(&summary).map_err(design_error)?;
    value["status"] = serde_json::to_value(summary.status()).map_err(design_error)?;
    let columns = trace_columns(py, &samples, &["x", "y", "phi"])?;
    Ok((value.to_string(), columns))
}

/// The request of the Python arguments (built by `geso.analyze` and `geso.tune`).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PyRequest {
    plant_toml: Option<String>,
    plant_label: Option<String>,
    trajectory_csv: Option<String>,
    trajectory_label: Option<String>,
    speed: Option<f64>,
    sample_time: Option<f64>,
    mass: Option<f64>,
    input_gain: Option<f64>,
    damping: Option<f64>,
    lag: Option<f64>,
    #[serde(default)]
    delay: Option<u32>,
    kp: Option<f64>,
    kd: Option<f64>,
    wc: Option<f64>,
    compensation: String,
    controller: String,
    noise: Option<f64>,
    ripple_frequency: Option<f64>,
    ripple_force: Option<f64>,
    #[serde(default)]
    accept_rejected: bool,
}

/// The observer of `geso.analyze`: a bandwidth, poles, or a design file.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PyObserver {
    order: Option<usize>,
    bandwidth: Option<f64>,
    poles: Option<Vec<[f64; 2]>>,
    design_json: Option<String>,
    axis: Option<usize>,
}

fn request_error(e: geso::request::RequestError) -> PyErr {
    if e.code == 2 {
        value_error(e)
    } else {
        design_error(e)
    }
}

fn axis_request(json: &str) -> PyResult<geso::request::AxisRequest> {
    use geso::control::{Compensation, ControllerKind};
    use geso::request::{AxisRequest, PlantInput, TrajectoryInput};
    let r: PyRequest = serde_json::from_str(json).map_err(value_error)?;
    let plant = match &r.plant_toml {
        Some(text) => Some(PlantInput {
            params: geso::plant::single_axis::SingleAxis::from_toml(text)
                .map_err(|e| value_error(format!("--plant: {e}")))?
                .params()
                .clone(),
            label: r.plant_label.clone().unwrap_or_else(|| "plant".into()),
        }),
        None => None,
    };
    let trajectory = match (&r.trajectory_csv, &plant) {
        (Some(csv), Some(p)) => Some(TrajectoryInput {
            table: geso::trajectory_file::parse(
                csv.as_bytes(),
                std::slice::from_ref(&p.params.name),
            )
            .map_err(|e| value_error(format!("--trajectory: {e}")))?,
            label: r
                .trajectory_label
                .clone()
                .unwrap_or_else(|| "trajectory".into()),
        }),
        (Some(_), None) => return Err(value_error("--trajectory: needs --plant")),
        (None, _) => None,
    };
    let compensation = match r.compensation.as_str() {
        "interval" => Compensation::Interval,
        "hold" => Compensation::Hold,
        other => {
            return Err(value_error(format!(
                "--compensation {other:?}: must be \"interval\" or \"hold\""
            )))
        }
    };
    let controller = match r.controller.as_str() {
        "geso" => ControllerKind::Geso,
        "pdff" => ControllerKind::Pdff,
        other => {
            return Err(value_error(format!(
                "--controller {other:?}: must be \"geso\" or \"pdff\""
            )))
        }
    };
    Ok(AxisRequest {
        plant,
        speed: r.speed,
        trajectory,
        sample_time: r.sample_time,
        mass: r.mass,
        input_gain: r.input_gain,
        damping: r.damping,
        lag: r.lag,
        delay: r.delay,
        kp: r.kp,
        kd: r.kd,
        wc: r.wc,
        compensation,
        controller,
        noise: r.noise,
        ripple_frequency: r.ripple_frequency,
        ripple_force: r.ripple_force,
        accept_rejected: r.accept_rejected,
    })
}

fn observer_of(json: &str) -> PyResult<geso::analysis::report::Observer> {
    use geso::analysis::report::Observer;
    let o: PyObserver = serde_json::from_str(json).map_err(value_error)?;
    if let Some(text) = &o.design_json {
        let file = DesignFile::parse(text, FileFormat::Json).map_err(value_error)?;
        return Ok(Observer::Design {
            file: Box::new(file),
            axis: o.axis,
            label: "--design".into(),
        });
    }
    let order = o.order.unwrap_or(5);
    match o.poles {
        Some(p) => {
            let set = PoleSet::new(p.iter().map(|z| Complex64::new(z[0], z[1])).collect())
                .map_err(|e| value_error(format!("--poles: {e}")))?;
            Ok(Observer::Poles { order, poles: set })
        }
        None => Ok(Observer::Bandwidth {
            order,
            bandwidth: o.bandwidth.unwrap_or(300.0),
        }),
    }
}

/// `geso analyze`'s report (JSON) of the request and observer (JSON), at `eps`.
#[pyfunction]
#[pyo3(signature = (request_json, observer_json, eps = None))]
fn analyze(
    py: Python<'_>,
    request_json: &str,
    observer_json: &str,
    eps: Option<f64>,
) -> PyResult<String> {
    let req = axis_request(request_json)?;
    let observer = observer_of(observer_json)?;
    interruptible(py, None, move || {
        let r = geso::analysis::report::resolve_observer(&req, &observer, eps)?;
        let rep = geso::analysis::report::analyze(&r)?;
        serde_json::to_string(&rep).map_err(|e| geso::request::RequestError {
            code: 1,
            message: e.to_string(),
        })
    })?
    .map_err(request_error)
}

/// `geso tune`'s result (JSON): the requirements, every value's source, every design tried,
/// and the best one's design file.
#[pyfunction]
#[pyo3(signature = (request_json, min_modulus, eps_range, max_order, points, min_bandwidth = None, max_bandwidth = None))]
#[allow(clippy::too_many_arguments)]
fn tune(
    py: Python<'_>,
    request_json: &str,
    min_modulus: f64,
    eps_range: Option<Vec<f64>>,
    max_order: usize,
    points: usize,
    min_bandwidth: Option<f64>,
    max_bandwidth: Option<f64>,
) -> PyResult<String> {
    use geso::analysis::tune::{design_file, tune_axis, TuneOptions};
    let req = axis_request(request_json)?;
    let opts = TuneOptions {
        min_modulus,
        eps_range,
        max_order,
        points,
        min_bandwidth,
        max_bandwidth,
    };
    let work = opts.clone();
    let out = interruptible(py, None, move || tune_axis(&req, &work))?.map_err(request_error)?;
    let r = &out.resolved;
    let best = &out.candidates[0];
    let file =
        design_file(&r.axis, best, r.law_ratio, r.plant_name.as_deref()).map_err(from_design)?;
    let value = serde_json::json!({
        "noise": r.noise,
        "forcings": r.forcings,
        "sources": r.sources,
        "left_out": r.left_out,
        "plant": r.plant_name,
        "sample_time": r.axis.sample_time,
        "mass": r.axis.mass,
        "min_modulus": min_modulus,
        "eps_range": out.eps_range,
        "bandwidth_grid": out.bandwidth_grid,
        "best_on_grid_edge": out.best_on_grid_edge,
        "candidates": out.candidates,
        "design": serde_json::from_str::<serde_json::Value>(&file.to_text(FileFormat::Json).map_err(design_error)?).map_err(design_error)?,
    });
    Ok(value.to_string())
}

/// The sampled and the continuous closed loop of the request as state-space matrices:
/// `{"sampled": {"a", "b", "c", "d", "dt", "open_loop": (a0, b, c, d)}, "continuous": ...,
/// "inputs": [...], "outputs": [...]}`.
#[pyfunction]
#[pyo3(signature = (request_json, observer_json, eps = None))]
fn loop_statespace<'py>(
    py: Python<'py>,
    request_json: &str,
    observer_json: &str,
    eps: Option<f64>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let req = axis_request(request_json)?;
    let observer = observer_of(observer_json)?;
    let (sampled, continuous) = interruptible(py, None, move || {
        let r = geso::analysis::report::resolve_observer(&req, &observer, eps)?;
        let f = geso::analysis::report::failed;
        Ok((
            r.axis.sampled().map_err(f)?,
            r.axis.continuous().map_err(f)?,
        ))
    })?
    .map_err(request_error)?;
    let out = pyo3::types::PyDict::new(py);
    for (name, cl) in [("sampled", &sampled), ("continuous", &continuous)] {
        let d = pyo3::types::PyDict::new(py);
        d.set_item("a", to_numpy(py, &cl.a))?;
        d.set_item("b", to_numpy(py, &cl.b))?;
        d.set_item("c", to_numpy(py, &cl.c))?;
        d.set_item("d", to_numpy(py, &cl.d))?;
        d.set_item("dt", cl.sample_time.unwrap_or(0.0))?;
        d.set_item("eps", cl.eps)?;
        // the loop broken at the plant input: L = -eps k^T (zI - A_0)^-1 b
        let b = Mat::from_fn(cl.b_eps.nrows(), 1, |i, _| cl.eps * cl.b_eps[(i, 0)]);
        let k = Mat::from_fn(1, cl.k_row.ncols(), |_, j| -cl.k_row[(0, j)]);
        d.set_item(
            "open_loop",
            (
                to_numpy(py, &cl.a0),
                to_numpy(py, &b),
                to_numpy(py, &k),
                to_numpy(py, &Mat::<f64>::zeros(1, 1)),
            ),
        )?;
        out.set_item(name, d)?;
    }
    out.set_item("inputs", geso::analysis::loop_model::INPUTS.to_vec())?;
    out.set_item("outputs", geso::analysis::loop_model::OUTPUTS.to_vec())?;
    Ok(out)
}

/// One run of the sampled loop around a plant file's axis along a trajectory (`geso simulate
/// --plant --trajectory [--design]` without figures): the summary as JSON and the trace as
/// columns `t`, `q_<axis>`, ..., `saturated`.
#[pyfunction]
#[pyo3(signature = (plant_toml, trajectory_csv, design_json = None, controller = "geso", order = 5,
    bandwidth = 300.0, sample_time = 1e-4, kp = None, kd = None, wc = None))]
#[allow(clippy::too_many_arguments)]
fn simulate_plant<'py>(
    py: Python<'py>,
    plant_toml: &str,
    trajectory_csv: &str,
    design_json: Option<&str>,
    controller: &str,
    order: usize,
    bandwidth: f64,
    sample_time: f64,
    kp: Option<f64>,
    kd: Option<f64>,
    wc: Option<f64>,
) -> PyResult<(String, Bound<'py, pyo3::types::PyDict>)> {
    use geso::closed_loop::{ClosedLoopConfig, SimError};
    use geso::control::{ControllerKind, LawGains};
    use geso::plant::single_axis::SingleAxis;
    use geso::plant::Plant;
    use stage_model::trajectory::Trajectory;
    let mut plant =
        SingleAxis::from_toml(plant_toml).map_err(|e| value_error(format!("--plant: {e}")))?;
    let name = plant.axis_name(0);
    let traj = geso::trajectory_file::parse(trajectory_csv.as_bytes(), std::slice::from_ref(&name))
        .map_err(|e| value_error(format!("--trajectory: {e}")))?;
    let controller = match controller {
        "geso" => ControllerKind::Geso,
        "pdff" => ControllerKind::Pdff,
        other => {
            return Err(value_error(format!(
                "--controller {other:?}: must be \"geso\" or \"pdff\""
            )))
        }
    };
    let nominal = plant.nominal_mass()[0];
    let (order, sample_time, gains, w_o, poles, file_law) = match design_json {
        Some(text) => {
            let f = DesignFile::parse(text, FileFormat::Json).map_err(value_error)?;
            let d = &f.design;
            let Some(disc) = &d.discrete else {
                return Err(value_error(
                    "--design: has no discrete design; design it with sample_time",
                ));
            };
            if d.axes != 1 || (d.input_gain[0] - 1.0 / nominal).abs() > 1e-9 / nominal {
                return Err(value_error(format!(
                    "--design: must be one axis with input gain 1 / nominal mass = {}",
                    observer_design::limits::num(1.0 / nominal)
                )));
            }
            let p = d.poles[0].clone();
            (
                d.order,
                disc.sample_time,
                Some(disc.gains.clone()),
                p.max_modulus(),
                Some(p),
                f.law.clone(),
            )
        }
        None => (order, sample_time, None, bandwidth, None, None),
    };
    let (law, law_source) = match (kp, kd, wc, file_law) {
        (Some(kp), Some(kd), _, _) => (
            LawGains {
                kp: [kp; 3],
                kd: [kd; 3],
            },
            "flags",
        ),
        (Some(_), None, _, _) | (None, Some(_), _, _) => {
            return Err(value_error("--kp and --kd: give both (or --wc)"))
        }
        (None, None, Some(wc), _) => (LawGains::bandwidth(wc, 1.0), "flags"),
        (None, None, None, Some(l)) => (
            LawGains {
                kp: [l.kp[0]; 3],
                kd: [l.kd[0]; 3],
            },
            "design file",
        ),
        (None, None, None, None) => (
            LawGains::bandwidth(geso::request::LAW_RATIO * w_o, 1.0),
            "rule: w_c = w_o / 4, k_p = w_c^2, k_d = 2 w_c (give --wc to choose)",
        ),
    };
    let cfg = ClosedLoopConfig {
        controller,
        order,
        bandwidth: w_o,
        sample_time,
        substeps: plant.default_substeps(sample_time),
        feedforward_lead: 0.5 * sample_time,
        law,
        observer_gains: gains,
        settle: 0.0,
        ..ClosedLoopConfig::default()
    };
    if cfg.substeps > 256 {
        return Err(value_error(format!(
            "--plant: its stiffest rate needs {} RK4 substeps per sample, more than 256",
            cfg.substeps
        )));
    }
    geso::closed_loop::check_with(
        &cfg,
        traj.end(),
        geso::sampled_loop::MAX_INITIAL_POSITION,
        1,
    )
    .map_err(|e| value_error(e.to_string()))?;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let cfg = ClosedLoopConfig {
        interrupt: Some(stop.clone()),
        ..cfg
    };
    let run_cfg = cfg.clone();
    let (summary, samples, plant) = interruptible(py, Some(stop), move || {
        let mut samples = Vec::new();
        let r =
            geso::sampled_loop::run_plant(&mut plant, &traj, &run_cfg, |s| samples.push(s.clone()));
        (r, samples, plant)
    })?;
    let summary = summary.map_err(|e| match e {
        SimError::Range(r) => value_error(r),
        other => design_error(other),
    })?;
    let verdict =
        geso::sampled_loop::linear_verdict(plant.params(), &cfg, poles.as_ref(), controller);
    let summary = summary.with_linear_verdict(verdict);
    let mut value = serde_json::to_value(&summary).map_err(design_error)?;
    value["status"] = serde_json::to_value(summary.status()).map_err(design_error)?;
    value["law"] = serde_json::json!({"kp": law.kp[0], "kd": law.kd[0], "source": law_source});
    let columns = trace_columns(py, &samples, &[name.as_str()])?;
    Ok((value.to_string(), columns))
}

/// The trace of a run as numpy columns named like `trace.csv`'s: `t`, then per field and
/// axis `q_x`, `q_ref_x`, ..., `y_phi` (the axes named `axes`, in order), then `saturated`.
fn trace_columns<'py>(
    py: Python<'py>,
    samples: &[geso::closed_loop::Sample],
    axes: &[&str],
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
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
    for (field, get) in fields {
        for (a, axis) in axes.iter().enumerate() {
            let column: Vec<f64> = samples.iter().map(|s| get(s)[a]).collect();
            columns.set_item(
                format!("{field}_{axis}"),
                numpy::PyArray1::from_vec(py, column),
            )?;
        }
    }
    columns.set_item(
        "saturated",
        numpy::PyArray1::from_vec(py, samples.iter().map(|s| s.saturated).collect()),
    )?;
    Ok(columns)
}

/// The package version.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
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
    m.add("DesignError", m.py().get_type::<DesignError>())?;
    m.add_function(wrap_pyfunction!(design, m)?)?;
    m.add_function(wrap_pyfunction!(read_design, m)?)?;
    m.add_function(wrap_pyfunction!(lyap, m)?)?;
    m.add_function(wrap_pyfunction!(dlyap, m)?)?;
    m.add_function(wrap_pyfunction!(place_observer, m)?)?;
    m.add_function(wrap_pyfunction!(codegen_source, m)?)?;
    m.add_function(wrap_pyfunction!(limits, m)?)?;
    m.add_function(wrap_pyfunction!(parse_poles, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    m.add_function(wrap_pyfunction!(loop_statespace, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_plant, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify_columns, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify_csv, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify_trace, m)?)?;
    Ok(())
}
