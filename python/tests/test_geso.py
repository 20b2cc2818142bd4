"""The Python package against closed forms, python-control and the command line."""

import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import geso

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_bandwidth_gains_are_binomials_times_powers():
    # all n = m + 2 poles at -w: (s + w)^n, so l_k = C(n, k) w^k
    w, m = 300.0, 5
    d = geso.design(order=m, axes=2, bandwidth=w, input_gain=[0.125, 10.0])
    n = m + 2
    want = [math.comb(n, k) * w**k for k in range(1, n + 1)]
    assert d.gains.shape == (2, n)
    np.testing.assert_allclose(d.gains[1], want, rtol=1e-15)
    np.testing.assert_array_equal(d.input_gain, [0.125, 10.0])
    assert d.discrete is None


def test_explicit_poles_give_the_characteristic_polynomial():
    d = geso.design(order=1, poles="-1,-2,-3")
    # (s + 1)(s + 2)(s + 3) = s^3 + 6 s^2 + 11 s + 6
    np.testing.assert_array_equal(d.gains[0], [6.0, 11.0, 6.0])
    d2 = geso.design(order=1, poles=[-1, -2, -3])
    np.testing.assert_array_equal(d2.gains, d.gains)
    # and the error matrix has exactly those eigenvalues
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(d.error_matrix()).real), [-3, -2, -1])


def test_the_discrete_design_has_the_poles_z_equal_e_to_the_s_t():
    t = 1e-4
    d = geso.design(order=5, axes=3, bandwidth=300.0, input_gain=[0.125, 0.125, 10.0], sample_time=t)
    z = np.linalg.eigvals(d.discrete_error_matrix(1))
    # a pole of multiplicity 7: the computed eigenvalues scatter by eps^(1/7) around e^(-300 T)
    np.testing.assert_allclose(np.abs(z), math.exp(-300.0 * t), rtol=1e-2)
    np.testing.assert_allclose(d.discrete.poles_z[1].real, math.exp(-300.0 * t), rtol=1e-15)


def test_lyap_and_dlyap_use_python_controls_conventions():
    control = pytest.importorskip("control")
    rng = np.random.default_rng(7)
    n = 6
    a = -3.0 * np.eye(n) + 0.5 * rng.standard_normal((n, n))
    q = rng.standard_normal((n, n))
    q = q @ q.T + np.eye(n)
    x = geso.lyap(a, q)
    np.testing.assert_allclose(a @ x + x @ a.T + q, 0.0, atol=1e-12 * np.abs(q).max())
    np.testing.assert_allclose(x, control.lyap(a, q), rtol=1e-10, atol=1e-12)
    phi = 0.3 * a / np.abs(np.linalg.eigvals(a)).max()
    xd = geso.dlyap(phi, q)
    np.testing.assert_allclose(phi @ xd @ phi.T - xd + q, 0.0, atol=1e-12 * np.abs(q).max())
    np.testing.assert_allclose(xd, control.dlyap(phi, q), rtol=1e-10, atol=1e-12)


def test_lyap_is_exact_on_a_badly_scaled_defective_matrix():
    # a Jordan block at -1e4 (the observer of all poles at -w_o, up to a similarity) with
    # X = I: Q = -(A + A^T) is exact in floating point, so the solution must be I
    w, n = 1e4, 7
    a = -w * np.eye(n) + np.diag(np.ones(n - 1), 1)
    q = -(a + a.T)
    x = geso.lyap(a, q)
    np.testing.assert_allclose(x, np.eye(n), atol=1e-12)


def test_lyap_is_accurate_on_the_high_bandwidth_geso_against_a_scaled_reference():
    # the error matrix of m = 5 at w_o = 1e4 (entries 1 to 2e28) is A = w D A_1 D^-1 with
    # D = diag(w^k) and A_1 the w_o = 1 matrix; so D P D = sum_k w^(2k-1) X_k with
    # A_1^T X_k + X_k A_1 = -e_k e_k^T, each well conditioned: a second method. Entry (i, j)
    # is compared relative to sqrt(X_ii X_jj). Measured: 1.2e-13; scipy's solver: 1.0.
    w, n = 1e4, 7
    e = geso.design(order=5, bandwidth=w).error_matrix()
    a1 = geso.design(order=5, bandwidth=1.0).error_matrix()
    dd = np.diag(w ** np.arange(n))
    # the well-conditioned w = 1 equations by the Kronecker form, a dense linear solve:
    # vec(A_1^T X + X A_1) = (I (x) A_1^T + A_1^T (x) I) vec(X)
    kron = np.kron(np.eye(n), a1.T) + np.kron(a1.T, np.eye(n))
    x_ref = np.zeros((n, n))
    for k in range(n):
        ek = np.zeros((n, n))
        ek[k, k] = 1.0
        xk = np.linalg.solve(kron, -ek.reshape(-1, order="F")).reshape(n, n, order="F")
        x_ref += w ** (2 * k - 1) * xk
    scale = np.sqrt(np.outer(np.diag(x_ref), np.diag(x_ref)))
    p = geso.lyap(e.T, np.eye(n))
    assert (np.abs(dd @ p @ dd - x_ref) / scale).max() < 1e-10
    assert np.all(np.linalg.eigvalsh((p + p.T) / 2) > 0)


def test_place_puts_the_observer_poles_where_asked():
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    c = np.array([[1.0, 0.0, 0.0]])
    l = geso.place(a, c, "-1,-2+1i,-2-1i")
    eig = np.sort_complex(np.linalg.eigvals(a - l @ c))
    np.testing.assert_allclose(eig, np.sort_complex([-1, -2 + 1j, -2 - 1j]), atol=1e-12)
    # two outputs: robust assignment
    c2 = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    l2 = geso.place(a, c2, [-1, -2, -3])
    assert l2.shape == (3, 2)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(a - l2 @ c2).real), [-3, -2, -1], atol=1e-10)


def test_invalid_input_is_a_value_error_with_the_librarys_message():
    with pytest.raises(ValueError, match="order"):
        geso.design(order=0)
    with pytest.raises(ValueError, match="not stable"):
        geso.design(order=1, poles="-1,2,-3")
    with pytest.raises(ValueError, match="must be a non-empty square matrix"):
        geso.lyap(np.ones((2, 3)), np.eye(2))
    with pytest.raises(ValueError, match="finite"):
        geso.lyap(np.array([[np.nan]]), np.eye(1))
    with pytest.raises(ValueError, match="lang"):
        geso.codegen(geso.design(order=1), lang="fortran")


def test_a_request_the_numerics_cannot_carry_out_is_a_design_error():
    # eigenvalues +1 and -1 of A: A X + X A^T + Q = 0 is singular
    with pytest.raises(geso.DesignError):
        geso.lyap(np.diag([1.0, -1.0]), np.eye(2))
    assert issubclass(geso.DesignError, Exception)
    assert not issubclass(geso.DesignError, ValueError)


def _cli():
    exe = os.environ.get("GESO_BIN", str(ROOT / "target" / "debug" / "geso"))
    assert os.path.exists(exe), f"the geso binary is needed at {exe} (cargo build -p geso, or set GESO_BIN)"
    return exe


def test_design_files_round_trip_between_python_and_the_cli(tmp_path):
    d = geso.design(order=3, axes=2, poles="-200,-250,-300+40i,-300-40i,-350", input_gain=[0.5, 2.0], sample_time=2e-4)
    # Python -> CLI: the CLI reads the file and prints the same design
    f = tmp_path / "d.json"
    f.write_text(d.to_json())
    out = subprocess.run([_cli(), "design", "--design", str(f), "-f", "json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    cli = json.loads(out.stdout)
    np.testing.assert_array_equal(np.asarray(cli["gains"]), d.gains)
    np.testing.assert_array_equal(np.asarray(cli["discrete"]["gains"]), d.discrete.gains)
    # CLI -> Python
    g = tmp_path / "e.toml"
    out = subprocess.run(
        [_cli(), "design", "-m", "3", "-n", "2", "--poles=-200,-250,-300+40i,-300-40i,-350", "-b", "0.5,2", "-t", "2e-4", "-o", str(g)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    back = geso.Design.from_toml(g.read_text())
    np.testing.assert_array_equal(back.gains, d.gains)
    # an edited file is refused, as the CLI refuses it
    edited = json.loads(d.to_json())
    edited["gains"][0][0] *= 1.01
    with pytest.raises(ValueError, match="gains"):
        geso.Design.from_json(json.dumps(edited))


def test_codegen_returns_the_generated_source():
    d = geso.design(order=5, axes=1, bandwidth=300.0, input_gain=0.5, sample_time=1e-4)
    rust = geso.codegen(d, name="AxisObserver")
    assert "pub struct AxisObserver" in rust and "pub fn correct" in rust
    header, source = geso.codegen(d, lang="c", float="f32", name="AxisObserver")
    assert "axis_observer_correct" in header and "float" in source


def test_to_statespace_has_the_design_poles():
    control = pytest.importorskip("control")
    d = geso.design(order=1, poles="-1,-2,-3", sample_time=0.01)
    sys = d.to_statespace()
    np.testing.assert_allclose(np.sort(control.poles(sys).real), [-3, -2, -1], atol=1e-9)
    sysd = d.to_statespace(discrete=True)
    assert sysd.dt == 0.01
    np.testing.assert_allclose(np.sort(np.abs(control.poles(sysd))), np.exp([-3 * 0.01, -2 * 0.01, -1 * 0.01]), rtol=1e-9)


def test_the_example_script_runs():
    script = ROOT / "python" / "examples" / "compare_scipy.py"
    out = subprocess.run([sys.executable, str(script), "--no-plot"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "geso place: largest relative gain error 0.0e+00" in out.stdout
    assert "geso lyap: error" in out.stdout
    assert "geso: RMS tracking error of y" in out.stdout


def test_simulate_runs_the_paper_scenario_like_the_cli(tmp_path):
    summary, trace = geso.simulate(scenario="scan", duration=0.3)
    assert summary["status"] == "ok"
    assert trace["t"].shape == (3000,)
    np.testing.assert_allclose(trace["t"][1], 1e-4)
    # the CLI's run of the same configuration: the same errors
    pd_summary, _ = geso.simulate(scenario="scan", controller="pdff", duration=0.3)
    assert pd_summary["x"]["rms_error"] > 100 * summary["x"]["rms_error"]
    out = subprocess.run([_cli(), "simulate", "--scenario", "paper", "--out", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    cli = json.loads((tmp_path / "summary.json").read_text())
    py, _ = geso.simulate()
    assert py["y"] == cli["y"]
    with pytest.raises(ValueError, match="scenario"):
        geso.simulate(scenario="spiral")
    with pytest.raises(ValueError, match="order"):
        geso.simulate(order=0)


def test_the_readme_session_runs_as_written(tmp_path, monkeypatch):
    import doctest
    import re

    text = (ROOT / "docs" / "guide" / "python.md").read_text()
    section = text[text.index("# Python: `pip install ./python`"):]
    block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    test = doctest.DocTestParser().get_doctest(block, {}, "guide", "docs/guide/python.md", 0)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0 and result.attempted >= 6, result
    assert (tmp_path / "design.json").exists()
