"""The engineer's own axis in Python (analyze, tune, the loop as state space, plots), at
parity with the command line, and the package's input safety."""

import json
import pathlib
import subprocess
import threading

import numpy as np
import pytest

import geso

ROOT = pathlib.Path(__file__).resolve().parents[2]
LM = ROOT / "examples" / "linear-motor"


def _cli_json(exe, *args):
    out = subprocess.run([exe, *args, "-f", "json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _lm_plant(delay):
    """examples/linear-motor/lm.toml as a dict, with its sensor ``delay``."""
    return {
        "name": "x",
        "mass": 2.5,
        "damping": 10.0,
        "force_limit": 80.0,
        "lag": 1e-4,
        "sensor": {"resolution": 1e-9, "noise": 5e-9, "delay": delay},
        "disturbance": {"ripple": [{"amplitude": 0.3, "period": 0.008}]},
    }


def test_analyze_with_a_plant_file_is_the_command_lines_report(geso_bin):
    plant, move = str(LM / "lm.toml"), str(LM / "move.csv")
    py = geso.analyze(plant=plant, trajectory=move, sample_time=5e-4).to_dict()
    cli = _cli_json(geso_bin, "analyze", "--plant", plant, "--trajectory", move, "-t", "5e-4")
    # the same numbers (the labels name the file the same way)
    assert py["sampled"] == cli["sampled"]
    assert py["continuous"] == cli["continuous"]
    assert py["axis"]["sources"]["law"] == cli["axis"]["sources"]["law"]
    # a dict plant and a DataFrame or arrays trajectory are the same axis and move
    import pandas

    frame = pandas.read_csv(move, comment="#")
    as_dict = {c: frame[c].to_numpy() for c in frame.columns}
    plant_dict = _lm_plant(delay=True)
    for traj in (frame, as_dict):
        r = geso.analyze(plant=plant_dict, trajectory=traj, sample_time=5e-4)
        assert r.sampled.to_dict() == py["sampled"]
    r = geso.analyze(plant=plant, trajectory=move, sample_time=5e-4)
    assert r.sampled.closed_loop_poles.dtype == complex
    assert set(r.sampled.responses) >= {"disturbance_to_error", "loop_at_plant_input"}
    assert r.sampled.move_error["rms"] > 0


def test_tune_with_a_plant_file_is_the_command_lines_pick_and_carries_the_law(geso_bin):
    plant, move = str(LM / "lm.toml"), str(LM / "move.csv")
    t = geso.tune(plant=plant, trajectory=move, sample_time=5e-4)
    cli = _cli_json(geso_bin, "tune", "--plant", plant, "--trajectory", move, "-t", "5e-4")
    assert t.candidates == cli["candidates"]
    assert t.design.order == t.best["order"]
    assert t.law["kp"] == [t.best["law"][0]]
    # the design it returns is the one the command line writes with -o
    assert t.to_dict()["design"]["plant"] == "x"
    c_header, _ = geso.codegen(t.design, lang="c")
    assert "observer" in c_header.lower()


def test_loop_statespace_reproduces_the_margins_and_poles_in_python_control():
    control = pytest.importorskip("control")
    kw = dict(plant=str(LM / "lm.toml"), speed=0.1875, sample_time=5e-4, wc=40.0)
    a = geso.analyze(**kw)
    r = geso.loop_statespace(**kw)
    assert r["inputs"] == ["q_ref", "qd_ref", "qdd_ref", "noise", "disturbance"]
    cl = control.ss(*r["ss"])
    p, q = np.sort_complex(control.poles(cl)), np.sort_complex(a.sampled.closed_loop_poles)
    assert np.max(np.abs(p - q)) < 1e-9
    gm, pm, wcg, wcp = control.margin(control.ss(*r["open_loop"]))
    m = a.sampled.margins
    assert abs(pm - m["phase_deg"]["value"]) < 1e-6 * abs(pm)
    assert abs(wcp - m["phase_deg"]["omega"]) < 1e-6 * wcp
    # python-control's gain margin is the nearest crossing, up or down
    nearest = min(
        (mm for mm in (m["gain_db"], m["gain_low_db"]) if mm),
        key=lambda mm: abs(mm["value"]),
    )
    assert abs(20 * np.log10(gm) - nearest["value"]) < 1e-5
    # the continuous loop too
    rc = geso.loop_statespace(discrete=False, **kw)
    pc = np.sort_complex(control.poles(control.ss(*rc["ss"])))
    qc = np.sort_complex(a.continuous.closed_loop_poles)
    assert np.max(np.abs(pc - qc) / np.abs(qc)) < 1e-9


def test_the_plots_draw_an_analysis_and_a_trace():
    pytest.importorskip("matplotlib")
    import geso.plot

    fig = geso.plot.bode(geso.analyze())
    assert len(fig.axes) == 2
    _, trace = geso.simulate(duration=0.05)
    fig = geso.plot.trace(trace, axis="y")
    assert len(fig.axes) == 3
    with pytest.raises(ValueError, match="loop"):
        geso.plot.bode(geso.analyze(), loop="neither")


@pytest.mark.parametrize(
    "call, kind, words",
    [
        (lambda: geso.lyap(np.array([[-1 + 1j, 0], [0, -2]]), np.eye(2)), TypeError, "complex"),
        (lambda: geso.dlyap(np.eye(2) * 0.5, np.eye(2, dtype=complex)), TypeError, "complex"),
        (lambda: geso.place(np.eye(2) * 1j, np.eye(1, 2), [-1, -2]), TypeError, "complex"),
        (
            lambda: geso.dlyap(np.array([[0.5, 1e200], [0, 0.5]]), np.eye(2)),
            ValueError,
            "beyond f64",
        ),
        (lambda: geso.lyap(np.array([[np.nan]]), np.eye(1)), ValueError, "finite"),
        (lambda: geso.design(order=5, sample_time=float("nan")), ValueError, "sample_time=nan"),
        (lambda: geso.design(order=-1), ValueError, "order=-1: must be an integer in 1..=12"),
        (lambda: geso.design(order=5.7), ValueError, "order=5.7"),
        (lambda: geso.design(order="5"), TypeError, "order='5'"),
        (lambda: geso.lyap(np.ones(3), np.eye(3)), ValueError, "a: must be a 2-D array"),
        (lambda: geso.lyap(np.zeros((2001, 2001)), np.eye(2001)), ValueError, "2000x2000"),
        (lambda: geso.analyze(lag=2.0), ValueError, "lag 2: must be in [0, 1] s"),
        (lambda: geso.analyze(controller="pid"), ValueError, "controller='pid'"),
        (lambda: geso.analyze(plant=str(LM / "lm.toml")), ValueError, "give speed"),
        (lambda: geso.tune(max_order=13), ValueError, "max_order=13"),
        (lambda: geso.analyze(plant={"mass": 1.0}), ValueError, "force_limit"),
    ],
)
def test_bad_input_is_refused_in_the_command_lines_words(call, kind, words):
    with pytest.raises(kind) as e:
        call()
    assert words in str(e.value)
    assert "line 1 column" not in str(e.value)


def test_the_package_names_itself():
    assert geso.DesignError.__module__ == "geso"
    assert geso.DesignError.__qualname__ == "DesignError"
    assert geso.__version__.count(".") == 2
    for f in (geso.analyze, geso.tune, geso.identify, geso.identify_trace, geso.loop_statespace, geso.lyap, geso.dlyap, geso.place):
        assert ">>>" in f.__doc__, f.__name__


def test_the_solves_release_the_interpreter_lock(ticks_during):
    # a second thread ticks while a 500 x 500 lyap runs: with the lock held it could not
    a = -np.eye(500) + 0.01 * np.random.default_rng(1).standard_normal((500, 500))
    during = ticks_during(lambda: geso.lyap(a, np.eye(500)))
    assert during >= 3, during


def test_the_docstring_examples_run():
    import doctest

    import geso.plot

    for module in (geso, geso.plot):
        r = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
        assert r.failed == 0, (module.__name__, r)
    assert doctest.testmod(geso).attempted >= 15


def test_simulate_runs_your_axis_as_the_command_line_does(geso_bin, tmp_path):
    plant, move = str(LM / "lm.toml"), str(LM / "move.csv")
    t = geso.tune(plant=plant, trajectory=move, sample_time=5e-4)
    summary, trace = geso.simulate(plant=plant, trajectory=move, design=t.design)
    assert summary["status"] == "ok" and summary["linear_stable"] is True
    assert summary["law"]["source"] == "design file"
    design_file = tmp_path / "design.json"
    design_file.write_text(t.design.to_json())
    out = subprocess.run(
        [geso_bin, "simulate", "--plant", plant, "--trajectory", move, "--design", str(design_file), "--out", str(tmp_path / "run")],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    cli = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["axes"][0]["rms_error"] == cli["axes"][0]["rms_error"]
    # the simulated error is tune's prediction to within 20 % (measured 0.951)
    assert abs(summary["axes"][0]["rms_error"] / t.best["total_rms"] - 1) < 0.2
    # pandas is installed here: the trace is a DataFrame; as_frame=False gives the arrays
    assert list(trace.columns[:3]) == ["t", "q_x", "q_ref_x"]
    arrays = geso.simulate(plant=plant, trajectory=move, design=t.design, as_frame=False)[1]
    assert isinstance(arrays, dict)
    np.testing.assert_array_equal(arrays["q_x"], trace["q_x"].to_numpy())
    with pytest.raises(ValueError, match="give both"):
        geso.simulate(plant=plant)


def test_ctrl_c_interrupts_a_long_simulation():
    # Ctrl-C every 0.2 s while long simulations (6e5 samples each) run one after another:
    # the KeyboardInterrupt comes out of a call (from inside the library's worker wait), and
    # the next call runs as usual. Ctrl-C repeats until it is seen and at most 30
    # simulations run, so that a lost one fails the test instead of hanging it (one lost to
    # an ignored SIGINT once left 1000 simulations running for a quarter of an hour)
    import _thread
    import signal
    import time

    # a process started in the background by a shell without job control (as CI may be)
    # inherits SIGINT ignored, and Python then leaves it so: interrupt_main does nothing.
    # Ctrl-C in an interactive session raises KeyboardInterrupt: the handler of that case
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    done = threading.Event()

    def interrupter():
        while not done.wait(0.2):
            _thread.interrupt_main()

    thread = threading.Thread(target=interrupter, daemon=True)
    thread.start()
    try:
        with pytest.raises(KeyboardInterrupt) as e:
            for _ in range(30):
                geso.simulate(sample_time=2.5e-6, duration=1.5)
    finally:
        done.set()
        thread.join()
        # a Ctrl-C sent just before the interrupter stopped is taken here, not later
        try:
            for _ in range(10):
                time.sleep(0.01)
        except KeyboardInterrupt:
            pass
        signal.signal(signal.SIGINT, previous)
    assert any("geso" in str(entry.path) for entry in e.traceback[1:]), e.traceback
    summary, _ = geso.simulate(duration=0.05)
    assert summary["status"] == "ok"


def test_a_sensor_delay_of_several_samples_from_the_plant_or_the_argument(geso_bin):
    plant = str(LM / "lm.toml")
    kw = dict(speed=0.1875, sample_time=1e-4)
    by_argument = geso.analyze(plant=plant, delay=3, **kw).to_dict()
    cli = _cli_json(geso_bin, "analyze", "--plant", plant, "--speed", "0.1875", "-t", "1e-4", "--delay", "3")
    assert by_argument["sampled"] == cli["sampled"]
    assert by_argument["axis"]["measurement_delay"] == 3
    plant_dict = _lm_plant(delay=3)
    assert geso.analyze(plant=plant_dict, **kw).to_dict()["sampled"] == cli["sampled"]
    # True is one sample, as in a plant file; the three samples shrink the eps range
    # (1.9386 -> 1.4897 at its top)
    one = geso.analyze(plant=plant, delay=True, **kw).sampled.eps_range
    assert np.array_equal(one, geso.analyze(plant=plant, delay=1, **kw).sampled.eps_range)
    assert by_argument["sampled"]["eps_range"]["high"] < one[1]
    for bad, kind, words in [
        (9, ValueError, "delay=9: must be an integer in 0..=8"),
        (1.5, ValueError, "delay=1.5: must be an integer in 0..=8"),
        ("2", TypeError, "delay='2': must be an integer in 0..=8"),
    ]:
        with pytest.raises(kind, match=words):
            geso.analyze(plant=plant, delay=bad, **kw)
