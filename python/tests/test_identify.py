"""``geso.identify`` at parity with ``geso identify``: the same estimates and plant file from
a DataFrame, a dict of arrays or the CSV, the result usable as ``plant=``, errors in the
command line's words, the work without the interpreter lock."""

import pathlib
import os
import subprocess

import numpy as np
import pytest

import geso

ROOT = pathlib.Path(__file__).resolve().parents[2]
LM = ROOT / "examples" / "linear-motor"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The linear-motor axis (2.5 kg, D 10, lag 1e-4, one-sample delay) run along the
    identification experiment designed from a guess (2.3 kg): its trace, as the CSV and as a
    DataFrame, and the command line's plant file of it."""
    exe = os.environ.get("GESO_BIN", str(ROOT / "target" / "debug" / "geso"))
    d = tmp_path_factory.mktemp("identify")
    run = lambda *a: subprocess.run([exe, *a], capture_output=True, text=True, check=True)
    run("identify", "--design-experiment", "--mass", "2.3", "--force-limit", "80", "--duration", "2", "-o", str(d / "exp.csv"))
    run("simulate", "--plant", str(LM / "lm.toml"), "--trajectory", str(d / "exp.csv"), "--out", str(d / "run"))
    trace = d / "run" / "trace.csv"
    run("identify", "--data", str(trace), "--ripple-period", "0.008", "--harmonics", "1", "--force-limit", "80", "-o", str(d / "cli.toml"))
    import pandas

    return {"csv": trace, "frame": pandas.read_csv(trace, comment="#"), "cli": (d / "cli.toml").read_text(), "dir": d}


def _body(toml_text):
    """A plant file without its comment lines (they name the record's source)."""
    return "\n".join(l for l in toml_text.splitlines() if not l.startswith("#"))


def test_a_dataframe_a_dict_and_the_csv_give_the_command_lines_plant_file(recorded):
    opts = dict(ripple_period=0.008, harmonics=1, force_limit=80)
    from_frame = geso.identify(recorded["frame"], **opts)
    from_csv = geso.identify(str(recorded["csv"]), **opts)
    frame = recorded["frame"]
    from_dict = geso.identify({c: frame[c].to_numpy() for c in frame.columns}, **opts)
    assert _body(from_csv.plant_toml) == _body(recorded["cli"])
    assert from_frame.estimates == from_csv.estimates == from_dict.estimates
    mass, lo, hi = from_frame.estimates["mass"]
    assert lo < 2.5 < hi and abs(mass - 2.5) < 0.025
    assert from_frame.delay == 1
    assert from_frame.fit["model_rejected"] is False and from_frame.misfit == []
    assert {t["name"] for t in from_frame.fit["tests"]} >= {"velocity", "command", "residual"}
    assert all(t["p"] > from_frame.fit["level"] for t in from_frame.fit["tests"])
    assert "the reference as instrument" in from_frame.method
    assert "mass" in str(from_frame) and "Hansen's J" in str(from_frame)
    # the arrays by name, with the columns of a trace: the same numbers
    by_name = geso.identify(
        t=frame["t"], u=frame["tau_applied_x"], y=frame["y_x"], r=frame["q_ref_x"], **opts
    )
    assert by_name.estimates == from_frame.estimates
    named = geso.identify(frame, columns=("t", "tau_applied_x", "y_x", "q_ref_x"), **opts)
    assert named.estimates == from_frame.estimates


def test_the_result_is_a_plant_for_tune_and_simulate(recorded, tmp_path):
    ident = geso.identify(recorded["frame"], ripple_period=0.008, harmonics=1, force_limit=80)
    assert ident.delay_decided and ident.consistent_delays == [1] and ident.delay == 1
    t = geso.tune(ident, speed=0.1, max_order=2, points=4)
    assert "identified.mass" in t.sources["eps_range"]["source"]
    low, high = t.to_dict()["eps_range"]
    assert low < 1 < high < 1.05
    out = tmp_path / "identified.toml"
    ident.save(out)
    assert out.read_text() == ident.plant_toml
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(ValueError, match="not a regular file"):
        ident.save(tmp_path / "folder.toml")
    assert (tmp_path / "folder.toml").is_dir()
    # without the drive's force limit there is no plant file: the record's peak is only a
    # lower bound of it
    bare = geso.identify(recorded["frame"], ripple_period=0.008, harmonics=1)
    with pytest.raises(ValueError, match="force_limit: the plant file needs the drive's force limit"):
        bare.save(tmp_path / "bare.toml")
    assert not (tmp_path / "bare.toml").exists()


def test_a_misfit_is_found_and_tune_is_told(recorded):
    # the axis's 0.3 N of cogging over 8 mm, left out of the model: found, named, and tune
    # refuses the plant unless told to accept it
    ident = geso.identify(recorded["frame"], force_limit=80)
    assert ident.fit["model_rejected"]
    assert any("periodic in position with period 8.0 mm" in m for m in ident.misfit), ident.misfit
    with pytest.raises(geso.DesignError, match="accept_rejected"):
        geso.tune(ident, speed=0.1, max_order=2, points=4)
    t = geso.tune(ident, speed=0.1, max_order=2, points=4, accept_rejected=True)
    assert "accepted" in t.sources["identification"]["value"]
    # the picture: the cogging's 8 mm in the residual over position, the figure drawn
    pos, mean = ident.picture["by_position"].T
    assert mean.max() - mean.min() > 0.4 and ident.picture["spectrum"].shape[1] == 3
    import geso.plot as geso_plot

    fig = geso_plot.identification(ident)
    assert len(fig.axes) == 6 and "periodic in position" in fig._suptitle.get_text()
    assert ident.picture["response"].shape[1] == 7 and len(ident.picture["response"]) > 10


def test_saturated_samples_are_left_out_and_the_trace_names_the_axis(recorded):
    frame = recorded["frame"].copy()
    frame.loc[3000, "saturated"] = 1
    ident = geso.identify(frame, force_limit=80)
    assert "(12 rows, " in ident.report and "1 samples saturated or clipped" in ident.report
    assert 'name = "x"' in ident.plant_toml
    renamed = frame.rename(columns=lambda c: c.replace("_x", "_carriage"))
    assert 'name = "carriage"' in geso.identify(renamed, force_limit=80).plant_toml


@pytest.mark.parametrize(
    "kwargs, kind, words",
    [
        (dict(max_delay=9), ValueError, "max_delay=9: must be an integer in 0..=8"),
        (dict(confidence=1.5), ValueError, "confidence = 1.5: must be in [0.5, 0.999]"),
        (dict(force_limit=-1), ValueError, "force_limit = -1: must be in (0, 1e9] N"),
        (dict(ripple_period=1e-9), ValueError, "ripple_period = 1e-9: must be in [1e-6, 10] m"),
        (dict(columns=("t", "force", "y_x")), ValueError, 'no column "force"'),
        (dict(name="a b"), ValueError, "name='a b'"),
    ],
)
def test_bad_options_are_refused_in_the_command_lines_words(recorded, kwargs, kind, words):
    with pytest.raises(kind) as e:
        geso.identify(recorded["frame"], **kwargs)
    assert words in str(e.value)
    assert "--" not in str(e.value)


def test_bad_data_is_refused_naming_the_row(recorded):
    frame = recorded["frame"].copy()
    frame.loc[200:, "saturated"] = 1
    with pytest.raises(ValueError, match='row 202: .* samples are saturated or clipped'):
        geso.identify(frame)
    t = np.arange(5000) * 1e-4
    with pytest.raises(ValueError, match="no excitation"):
        geso.identify(t=t, u=np.ones_like(t), y=np.sin(t))
    with pytest.raises(ValueError, match="10 samples: an identification needs at least 1000"):
        geso.identify(t=t[:10], u=t[:10], y=t[:10])
    with pytest.raises(ValueError, match="different lengths"):
        geso.identify(t=t, u=t, y=t[:-1])
    with pytest.raises(TypeError, match="complex"):
        geso.identify(t=t, u=t + 1j, y=t)
    with pytest.raises(ValueError, match="1-D"):
        geso.identify(t=t, u=np.c_[t, t], y=t)
    with pytest.raises(ValueError, match="give the data or the arrays"):
        geso.identify(recorded["frame"], t=t)
    with pytest.raises(ValueError, match="give data, or the arrays t, u and y"):
        geso.identify(t=t, u=t)
    with pytest.raises(ValueError, match="not a regular file"):
        geso.identify(str(recorded["dir"]))


def test_identify_releases_the_interpreter_lock(recorded, ticks_during):
    frame = recorded["frame"]
    during = ticks_during(lambda: geso.identify(frame, ripple_period=0.008, harmonics=1))
    assert during >= 3, during


def _mean_force(u, dt, tau):
    """The hat-weighted mean force of the held commands through a first-order lag, by
    16-point Gauss-Legendre quadrature over each sample (a second derivation of the closed
    form the library uses): ``fbar_j = (int_0^T s f_l(s) ds + int_0^T (T - s) f_r(s) ds) / T^2``."""
    from scipy.signal import lfilter

    a = np.exp(-dt / tau)
    # the force at the sample times: f_j = a f_(j-1) + (1 - a) u_(j-1), from f_0 = u_0
    f = lfilter([0.0, 1.0 - a], [1.0, -a], u - u[0]) + u[0]
    x, w = np.polynomial.legendre.leggauss(16)
    s = 0.5 * dt * (x + 1.0)
    w = 0.5 * dt * w
    j = np.arange(1, len(u) - 1)
    # over [t_(j-1), t_j] the force relaxes from f_(j-1) towards u_(j-1); then towards u_j
    left = u[j - 1, None] + (f[j - 1, None] - u[j - 1, None]) * np.exp(-s / tau)
    right = u[j, None] + (f[j, None] - u[j, None]) * np.exp(-s / tau)
    out = np.zeros_like(u)
    out[j] = ((left * s) @ w + (right * (dt - s)) @ w) / dt**2
    return out


def test_scipy_least_squares_agrees_where_it_is_consistent(geso_bin, tmp_path):
    # an exact sensor (no noise, a 1e-12 m grid) and no delay: the equation's least squares
    # is consistent in closed loop too, so scipy's nonlinear least squares over (M, D,
    # constant, stiffness, lag), written here from the model's equation, must agree with
    # geso's instrumental variables on the same record
    from scipy.optimize import least_squares

    exp = tmp_path / "exp.csv"
    subprocess.run(
        [geso_bin, "identify", "--design-experiment", "--mass", "2.3", "--force-limit", "80", "--duration", "2", "-o", str(exp)],
        check=True,
        capture_output=True,
    )
    plant = {
        "name": "x",
        "mass": 2.5,
        "damping": 10.0,
        "force_limit": 80.0,
        "lag": 1e-4,
        "sensor": {"resolution": 1e-12, "noise": 0.0, "delay": False},
        "disturbance": {"constant": 0.3},
    }
    _, trace = geso.simulate(plant=plant, trajectory=str(exp))
    ident = geso.identify(trace, friction=False, max_delay=0)
    t, u, y = (trace[c].to_numpy() for c in ("t", "tau_applied_x", "y_x"))
    dt = (t[-1] - t[0]) / (len(t) - 1)
    j = np.arange(200, len(t) - 3)
    acc = (y[j + 1] - 2 * y[j] + y[j - 1]) / dt**2
    vel = (y[j + 1] - y[j - 1]) / (2 * dt)

    def residual(p):
        m, d, c, k, lag_us = p
        return (m * acc + d * vel - c + k * y[j] - _mean_force(u, dt, lag_us * 1e-6)[j]) / 80.0

    fit = least_squares(residual, x0=[2.0, 5.0, 0.0, 0.0, 50.0], x_scale=[1, 10, 1, 10, 100])
    m, d, c, k, lag_us = fit.x
    print(f"scipy: mass {m:.7f}, damping {d:.6f}, constant {c:.6f}, lag {lag_us:.5f} us; "
          f"geso: {ident.value('mass'):.7f}, {ident.value('damping'):.6f}, "
          f"{ident.value('constant'):.6f}, {ident.value('lag') * 1e6:.5f} us")
    # measured: 1.8e-5 apart, both 1e-4 below the truth (the simulator's RK4 and the
    # equation's trapezoid leave that floor, which the two estimators weigh differently)
    assert abs(m / ident.value("mass") - 1) < 5e-5
    assert abs(d / ident.value("damping") - 1) < 1e-3
    assert abs(lag_us * 1e-6 / ident.value("lag") - 1) < 1e-3
    assert abs(c - ident.value("constant")) < 1e-3
    # and both hold the truth the simulator was given
    assert abs(m / 2.5 - 1) < 2e-4 and abs(lag_us / 100 - 1) < 5e-3


def test_identify_trace_is_the_command_lines_eps(geso_bin, tmp_path):
    # the paper's y move on the built-in stage: Python's eps is the command line's, on the
    # same trace; x does not move and is refused, not guessed
    _, trace = geso.simulate()
    r = geso.identify_trace(trace)
    path = tmp_path / "trace.csv"
    trace.astype({"saturated": int}).to_csv(path, index=False)
    out = subprocess.run([geso_bin, "identify", "--trace", str(path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    row = next(l for l in out.stdout.splitlines() if l.startswith("  y "))
    assert abs(float(row.split()[1]) - r["y"]["eps"][0]) < 1e-6, (row, r["y"])
    assert "not accelerate" in r["x"]["error"] and "not accelerate" in r["phi"]["error"]
    assert geso.identify_trace(str(path), axis="y")["y"]["eps"] == r["y"]["eps"]
    # with the model's mass given, the axis's delay and lag are given too (else none)
    same = geso.identify_trace(trace, mass=8, axis="y", delay=r["y"]["delay"], lag=r["y"]["lag"])
    assert same["y"]["eps"] == r["y"]["eps"]
    with pytest.raises(ValueError, match="lag=-1: must be in"):
        geso.identify_trace(trace, lag=-1)
    with pytest.raises(ValueError, match="choose one with axis"):
        geso.identify_trace(trace, mass=8)
    with pytest.raises(geso.DesignError, match="no axis's eps could be estimated"):
        geso.identify_trace(trace, axis="x")
    with pytest.raises(ValueError, match="confidence = 2: must be in"):
        geso.identify_trace(trace, confidence=2)
    with pytest.raises(ValueError, match='axis "z": the trace has the axes x, y, phi'):
        geso.identify_trace(trace, axis="z")
