"""geso: extended state observers (GESO/GPIO) with certified error bounds.

The numerics are the Rust library's (``observer-design``, ``geso-codegen``); this package
converts to and from numpy and python-control. Invalid input raises ``ValueError`` with the
same one-line message the ``geso`` command line prints; a valid request the numerics cannot
carry out raises :class:`DesignError`.

>>> import geso
>>> d = geso.design(order=5, axes=1, bandwidth=300.0, input_gain=0.5, sample_time=1e-4)
>>> d.gains.shape
(1, 7)
>>> float(d.gains[0, 0])  # 7 w_o for all poles at -w_o
2100.0

Your own axis, from the plant file ``geso simulate --plant`` reads (every value of the
analysis comes from it, from an argument, or from a rule the report names):

>>> a = geso.analyze(plant={"mass": 2.5, "damping": 10.0, "force_limit": 80.0}, sample_time=5e-4)
>>> a.sampled.stable, a.axis["sources"]["law"]["source"].split(":")[0]
(True, 'rule')
"""

from __future__ import annotations

import json
import numbers
import os
import re
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _geso
from ._geso import DesignError

__version__: str = _geso.version()

__all__ = [
    "AnalyzeResult",
    "Design",
    "DesignError",
    "Discrete",
    "Identification",
    "LoopResult",
    "TuneResult",
    "analyze",
    "codegen",
    "design",
    "dlyap",
    "identify",
    "identify_trace",
    "loop_statespace",
    "lyap",
    "place",
    "simulate",
    "tune",
]


# --- argument checks: each error names the argument, its value and the rule ---------------


def _integer(name: str, v: Any, lo: int, hi: int) -> int:
    """An integral number in ``lo..=hi`` (``5.0`` is 5; ``5.7``, ``True`` and ``"5"`` are refused)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise TypeError(f"{name}={v!r}: must be an integer in {lo}..={hi}")
    if isinstance(v, numbers.Integral):
        iv = int(v)
    else:
        f = float(v)
        if not (np.isfinite(f) and f == int(f)):
            raise ValueError(f"{name}={v!r}: must be an integer in {lo}..={hi}")
        iv = int(f)
    if not lo <= iv <= hi:
        raise ValueError(f"{name}={v!r}: must be an integer in {lo}..={hi}")
    return iv


def _real(name: str, v: Any, rule: str = "must be a finite real number") -> float:
    """A finite real number (a numpy scalar is fine; a complex number, a bool or a string is not)."""
    if isinstance(v, bool) or isinstance(v, (complex, np.complexfloating)) or not isinstance(
        v, numbers.Real
    ):
        raise TypeError(f"{name}={v!r}: {rule}")
    f = float(v)
    if not np.isfinite(f):
        raise ValueError(f"{name}={v!r}: {rule}")
    return f


def _flag(name: str, v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise TypeError(f"{name}={v!r}: must be True or False")
    return bool(v)


def _opt_real(name: str, v: Any) -> Optional[float]:
    return None if v is None else _real(name, v)


def _choice(name: str, v: Any, options: Sequence[str]) -> str:
    if not isinstance(v, str) or v not in options:
        raise ValueError(f"{name}={v!r}: must be one of {', '.join(repr(o) for o in options)}")
    return v


def _real_array(name: str, a: Any) -> np.ndarray:
    """``a`` as an array of a real number type (complex, object and string arrays refused)."""
    arr = np.asarray(a)
    if np.iscomplexobj(arr):
        raise TypeError(f"{name}: a complex array (dtype {arr.dtype}); a real array is required")
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.floating)
        or np.issubdtype(arr.dtype, np.integer)
        or np.issubdtype(arr.dtype, np.bool_)
    ):
        raise TypeError(f"{name}: dtype {arr.dtype} is not a real number type")
    return arr


def _matrix(name: str, a: Any, max_n: int) -> np.ndarray:
    """A real 2-D array of at most ``max_n`` rows and columns, checked before any copy."""
    arr = _real_array(name, a)
    if arr.ndim != 2:
        raise ValueError(f"{name}: must be a 2-D array (a matrix), got shape {arr.shape}")
    if max(arr.shape) > max_n:
        raise ValueError(
            f"{name}: {arr.shape[0]}x{arr.shape[1]} is beyond the {max_n}x{max_n} this function takes"
        )
    out = np.ascontiguousarray(arr, dtype=float)
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name}: every entry must be finite")
    return out


_FLAG = re.compile(r"--([a-z][a-z-]*)")


def _python_words(message: str) -> str:
    """The library's message with the command line's ``--flag-name`` as ``flag_name``."""
    return _FLAG.sub(lambda m: m.group(1).replace("-", "_"), message)


def _call(f, *args):
    """Calls the extension; its errors speak the Python argument names."""
    try:
        return f(*args)
    except ValueError as e:
        raise ValueError(_python_words(str(e))) from None
    except DesignError as e:
        raise DesignError(_python_words(str(e))) from None

Poles = Union[str, Sequence[complex]]


def _pole_pairs(poles: Poles) -> list:
    """Poles as the ``[re, im]`` pairs of the design file; a string is read by the library's
    parser (``"-300,-400+100i,-400-100i"``, ``j`` works like ``i``)."""
    if isinstance(poles, str):
        return [list(p) for p in _call(_geso.parse_poles, poles)]
    out = []
    for p in poles:
        if isinstance(p, bool) or not isinstance(p, numbers.Number):
            raise TypeError(f"poles: {p!r} is not a number")
        z = complex(p)
        if not (np.isfinite(z.real) and np.isfinite(z.imag)):
            raise ValueError(f"poles: {p!r} is not finite")
        out.append([z.real, z.imag])
    return out


@dataclass(frozen=True)
class Discrete:
    """The exact ZOH design at ``sample_time`` (current-observer form)."""

    sample_time: float
    phi: np.ndarray
    """``Phi = e^(A_e T)``, the same for every axis, shape ``(n, n)``."""
    gamma: np.ndarray
    """``Gamma`` per axis, shape ``(axes, n)``."""
    gains: np.ndarray
    """current-observer gains ``L_c`` per axis, shape ``(axes, n)``."""
    predictor_gains: np.ndarray
    """predictor gains ``Phi L_c`` per axis, shape ``(axes, n)``."""
    poles_z: np.ndarray
    """the discrete poles ``z = e^(sT)`` per axis, complex, shape ``(axes, n)``."""
    bound: dict
    """the discrete bounds, as in the design file."""


class Design:
    """A complete observer design: what ``geso design`` prints and the design file holds.

    Attributes are numpy arrays: ``gains`` (axes x n), ``poles`` (complex, axes x n),
    ``input_gain`` (axes), ``bound`` (a dict: bound (9) and the exact worst cases) and
    ``discrete`` (a :class:`Discrete`, or ``None`` without a sample time).
    """

    def __init__(self, file_json: str):
        self._json = file_json
        f = json.loads(file_json)
        self._file = f
        self.format_version: int = f["format_version"]
        self.spec: dict = f["spec"]
        self.order: int = f["order"]
        self.axes: int = f["axes"]
        self.input_gain = np.asarray(f["input_gain"], dtype=float)
        self.poles = np.asarray(
            [[complex(re, im) for re, im in axis] for axis in f["poles"]], dtype=complex
        )
        self.gains = np.asarray(f["gains"], dtype=float)
        self.bound: dict = f["bound"]
        d = f.get("discrete")
        self.discrete: Optional[Discrete] = None
        if d is not None:
            self.discrete = Discrete(
                sample_time=float(d["sample_time"]),
                phi=np.asarray(d["phi"], dtype=float),
                gamma=np.asarray(d["gamma"], dtype=float),
                gains=np.asarray(d["gains"], dtype=float),
                predictor_gains=np.asarray(d["predictor_gains"], dtype=float),
                poles_z=np.asarray(
                    [[complex(re, im) for re, im in axis] for axis in d["poles_z"]],
                    dtype=complex,
                ),
                bound=d["bound"],
            )

    def __repr__(self) -> str:
        t = f", T = {self.discrete.sample_time:g} s" if self.discrete else ""
        return f"Design(order={self.order}, axes={self.axes}{t})"

    def to_json(self) -> str:
        """The design file (format version 1), as ``geso design -o FILE`` writes it."""
        return self._json

    @staticmethod
    def from_json(text: str) -> "Design":
        """Reads a design file of ``geso design -o FILE``. Its spec is designed again and a
        file whose numbers are not its spec's design is refused (``ValueError``)."""
        return Design(_geso.read_design(text))

    @staticmethod
    def from_toml(text: str) -> "Design":
        """Reads a TOML design file (``geso design -o FILE.toml``)."""
        return Design(_geso.read_design(text, toml=True))

    def error_matrix(self, axis: int = 0) -> np.ndarray:
        """The continuous error dynamics ``A_e - L C_e`` of one axis (the chain with the
        gains in its first column)."""
        if not 0 <= axis < self.axes:
            raise ValueError(f"axis {axis}: the design has axes 0..={self.axes - 1}")
        n = self.order + 2
        a = np.diag(np.ones(n - 1), 1)
        a[:, 0] -= self.gains[axis]
        return a

    def discrete_error_matrix(self, axis: int = 0) -> np.ndarray:
        """The discrete error dynamics ``(I - L_c C) Phi`` of one axis."""
        if self.discrete is None:
            raise ValueError("the design has no sample time: design it with sample_time=T")
        if not 0 <= axis < self.axes:
            raise ValueError(f"axis {axis}: the design has axes 0..={self.axes - 1}")
        n = self.order + 2
        c = np.zeros((1, n))
        c[0, 0] = 1.0
        l_c = self.discrete.gains[axis].reshape(n, 1)
        return (np.eye(n) - l_c @ c) @ self.discrete.phi

    def to_statespace(self, axis: int = 0, discrete: bool = False):
        """The observer's error dynamics of one axis as a ``control.StateSpace``: state the
        estimation error, input the disturbance's m-th derivative, output the error itself.
        ``discrete=True`` gives the sampled error dynamics (``dt`` the sample time)."""
        try:
            import control
        except ImportError:
            raise ImportError(
                "Design.to_statespace needs python-control: pip install control"
            ) from None
        n = self.order + 2
        b = np.zeros((n, 1))
        b[-1, 0] = 1.0
        c = np.eye(n)
        d = np.zeros((n, 1))
        if discrete:
            a = self.discrete_error_matrix(axis)
            return control.ss(a, b * self.discrete.sample_time, c, d, self.discrete.sample_time)
        return control.ss(self.error_matrix(axis), b, c, d)


def design(
    order: int,
    axes: int = 1,
    bandwidth: Optional[float] = None,
    poles: Optional[Union[Poles, Sequence[Poles]]] = None,
    input_gain: Union[float, Sequence[float]] = 0.125,
    kappa: float = 1.0,
    sample_time: Optional[float] = None,
) -> Design:
    """Designs a GESO of order ``m = order`` for ``axes`` axes.

    Give ``bandwidth`` (all ``m + 2`` poles at ``-bandwidth`` rad/s, 300 when neither is
    given) or ``poles`` (one list for every axis, or one per axis; a string such as
    ``"-300,-400+100i,-400-100i"`` or complex numbers). ``input_gain`` is ``beta`` per axis
    (1/kg; one value for every axis), ``kappa`` the bound on ``|xi^(m)|``, ``sample_time``
    adds the exact ZOH design. The ranges are the command line's: order 1..=12, axes
    1..=16, every ``|s|`` in [1e-3, 1e6] rad/s, ``|beta|`` in [1e-6, 1e6], kappa in
    (0, 1e12], T in [1e-7, 1e-2] s with ``max|s| T <= 10``.
    """
    if bandwidth is not None and poles is not None:
        raise ValueError("give bandwidth or poles, not both")
    max_order, max_axes = _geso.limits()
    spec: dict = {
        "order": _integer("order", order, 1, max_order),
        "axes": _integer("axes", axes, 1, max_axes),
        "kappa": _real("kappa", kappa),
    }
    gains = (
        [_real("input_gain", input_gain)]
        if np.isscalar(input_gain)
        else [_real(f"input_gain[{i}]", g) for i, g in enumerate(input_gain)]
    )
    spec["input_gain"] = gains
    if poles is None:
        spec["bandwidth"] = 300.0 if bandwidth is None else _real("bandwidth", bandwidth)
    else:
        per_axis = (
            not isinstance(poles, str)
            and len(poles) > 0
            and not np.isscalar(poles[0])
            and not isinstance(poles[0], complex)
        )
        lists = list(poles) if per_axis else [poles]
        spec["poles"] = [_pole_pairs(p) for p in lists]
    if sample_time is not None:
        spec["sample_time"] = _real("sample_time", sample_time)
    return Design(_call(_geso.design, json.dumps(spec)))


_MAX_LYAPUNOV = 2000


def lyap(a, q) -> np.ndarray:
    """``X`` with ``A X + X A^T + Q = 0``: python-control's ``lyap(A, Q)`` convention
    (scipy's ``solve_continuous_lyapunov(A, -Q)``). The library solves ``A^T P + P A = -Q``
    by Bartels-Stewart on the real Schur form with balancing, accurate on the badly scaled,
    defective error matrices of high-bandwidth observers. ``a`` and ``q`` are real square
    arrays of the same size, n <= 2000; the interpreter lock is released while it solves.

    >>> import numpy as np, geso
    >>> geso.lyap(np.array([[-1.0, 0.0], [0.0, -2.0]]), np.eye(2))
    array([[0.5 , 0.  ],
           [0.  , 0.25]])
    """
    return _call(_geso.lyap, _matrix("a", a, _MAX_LYAPUNOV), _matrix("q", q, _MAX_LYAPUNOV))


def dlyap(a, q) -> np.ndarray:
    """``X`` with ``A X A^T - X + Q = 0``: python-control's ``dlyap(A, Q)`` convention
    (scipy's ``solve_discrete_lyapunov(A, Q)``); real square arrays, n <= 2000.

    >>> import numpy as np, geso
    >>> geso.dlyap(np.array([[0.5]]), np.array([[0.75]]))
    array([[1.]])
    """
    return _call(_geso.dlyap, _matrix("a", a, _MAX_LYAPUNOV), _matrix("q", q, _MAX_LYAPUNOV))


def place(a, c, poles: Poles) -> np.ndarray:
    """The observer gain ``L`` (n x p) with ``eig(A - L C) = poles``: exact for one output,
    robust eigenstructure assignment for several. python-control's state-feedback
    ``place(A, B, p)`` returning ``K`` with ``eig(A - B K) = p`` is ``place(A.T, B.T, p).T``
    here. ``a`` is real n x n with n <= 64, ``c`` real p x n.

    >>> import numpy as np, geso
    >>> L = geso.place(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[1.0, 0.0]]), [-1, -2])
    >>> L.ravel().tolist()
    [3.0, 2.0]
    """
    pairs = _pole_pairs(poles)
    gain, _method, _error, _cond = _call(
        _geso.place_observer,
        _matrix("a", a, 64),
        _matrix("c", c, 64),
        [(_real("poles", re), _real("poles", im)) for re, im in pairs],
    )
    return gain


def codegen(d: Design, lang: str = "rust", float: str = "f64", name: str = "Observer"):
    """The generated fixed-size observer of a design: Rust source text (``lang="rust"``), or
    C as a ``(header, source)`` pair (``lang="c"``), in ``float`` ``"f64"`` or ``"f32"``.

    >>> import geso
    >>> header, source = geso.codegen(geso.design(order=1, input_gain=0.4, sample_time=5e-4), lang="c")
    >>> "void observer_correct(" in header
    True
    """
    if not isinstance(d, Design):
        raise TypeError(f"d={d!r}: must be a geso.Design")
    text = _call(_geso.codegen_source, d.to_json(), lang, float, name)
    if lang == "c":
        header, source = text.split("\f", 1)
        return header, source
    return text


def simulate(
    scenario: str = "paper",
    controller: str = "geso",
    observer: str = "discrete",
    order: int = 5,
    bandwidth: float = 300.0,
    sample_time: float = 1e-4,
    duration: Optional[float] = None,
    kp: Optional[float] = None,
    kd: Optional[float] = None,
    initial_pose: Optional[Sequence[float]] = None,
    observer_start: str = "reference",
    as_frame: Optional[bool] = None,
    plant=None,
    trajectory=None,
    design=None,
    wc: Optional[float] = None,
):
    """One closed-loop run of the built-in planar stage, as ``geso simulate`` runs it.

    ``scenario`` is ``"paper"`` (Fig. 5's 20 mm y move), ``"scan"`` or ``"circle"``;
    ``controller`` ``"geso"`` (law (10)) or ``"pdff"``; ``observer`` ``"discrete"``,
    ``"gpi-plus"`` or ``"continuous"``. ``kp``/``kd`` (together) replace the paper's
    ``w0 = 4 pi``, ``zeta = 0.7``. Returns ``(summary, trace)``: the summary as a dict (per
    axis ``x``, ``y``, ``phi``: ``rms_error``, ``max_error``, ``peak_force``, ...; and
    ``status``), the trace with columns named like ``trace.csv``'s (``t``, ``q_x``,
    ``q_ref_x``, ..., ``saturated``): a ``pandas.DataFrame`` when pandas is installed, else a
    dict of numpy arrays (``as_frame=False`` always gives the dict, ``True`` requires
    pandas).

    With ``plant`` (a plant file's path or a dict of its keys) and ``trajectory`` (a CSV
    path, a DataFrame or a dict of arrays) it runs ``geso simulate --plant --trajectory``'s
    loop around the user's axis instead: the observer from ``design`` (a :class:`Design` or
    a design file's path, with the law it carries) or ``order``/``bandwidth``/
    ``sample_time``; the law from ``kp``/``kd``, ``wc``, the design, or the rule
    ``w_c = w_o / 4``. Its summary has ``status`` (stable as ``geso analyze`` defines it),
    ``linear_stable``, ``law`` (with its source) and per axis ``rms_error``, ...; the trace's
    columns are named after the plant's axis (``q_x``, ...).

    >>> import geso
    >>> summary, trace = geso.simulate(duration=0.05)
    >>> summary["status"], len(trace["t"])
    ('ok', 500)
    """
    if plant is not None or trajectory is not None or design is not None or wc is not None:
        if plant is None or trajectory is None:
            raise ValueError("plant and trajectory: give both for a run around your own axis")
        plant_toml, _ = _plant_toml(plant)
        m = re.search(r'^name\s*=\s*"([A-Za-z0-9_]{1,16})"', plant_toml, re.M)
        csv, _ = _trajectory_csv(trajectory, m.group(1) if m else "q")
        design_json = None
        if design is not None:
            if isinstance(design, (str, os.PathLike)):
                with open(os.fspath(design), encoding="utf-8") as f:
                    text = f.read()
                design = (
                    Design.from_toml(text) if os.fspath(design).endswith(".toml") else Design.from_json(text)
                )
            if not isinstance(design, Design):
                raise TypeError(f"design={design!r}: a geso.Design or a design file's path")
            design_json = design.to_json()
        text, columns = _call(
            _geso.simulate_plant,
            plant_toml,
            csv,
            design_json,
            _choice("controller", controller, ["geso", "pdff"]),
            _integer("order", order, 1, _geso.limits()[0]),
            _real("bandwidth", bandwidth),
            _real("sample_time", sample_time),
            _opt_real("kp", kp),
            _opt_real("kd", kd),
            _opt_real("wc", wc),
        )
        summary = json.loads(text)
        return summary, _trace(columns, as_frame)
    pose = None if initial_pose is None else tuple(_real("initial_pose", v) for v in initial_pose)
    if pose is not None and len(pose) != 3:
        raise ValueError(f"initial_pose={initial_pose!r}: give three numbers x, y, phi")
    text, columns = _call(
        _geso.simulate,
        scenario,
        controller,
        observer,
        _integer("order", order, 1, _geso.limits()[0]),
        _real("bandwidth", bandwidth),
        _real("sample_time", sample_time),
        _opt_real("duration", duration),
        _opt_real("kp", kp),
        _opt_real("kd", kd),
        pose,
        observer_start,
    )
    summary = json.loads(text)
    return summary, _trace(columns, as_frame)


def _trace(columns: dict, as_frame: Optional[bool]):
    """The trace: a DataFrame when pandas is present (``as_frame=None``) or asked for
    (``True``), else the dict of numpy arrays."""
    if as_frame is False:
        return columns
    try:
        import pandas
    except ImportError:
        if as_frame:
            raise ImportError("simulate(as_frame=True) needs pandas: pip install pandas") from None
        return columns
    return pandas.DataFrame(columns)


# --- the engineer's own axis: analyze, tune, the loop as state space -----------------------


def _text_file(name: str, path, limit: int, too_big: str) -> str:
    """The text of the regular file ``path`` of at most ``limit`` bytes (the argument ``name``
    in the errors; ``too_big`` says what to do about a larger one)."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"{name}={path!r}: not a regular file")
    if os.path.getsize(path) > limit:
        raise ValueError(f"{name}={path!r}: {too_big}")
    with open(path, encoding="utf-8") as f:
        return f.read()


def _plant_toml(plant: Any) -> tuple:
    """A plant file's text and its label: a path to a TOML file, a dict of its keys, or an
    :class:`Identification`."""
    if plant is None:
        return None, None
    if isinstance(plant, Identification):
        return plant.plant_toml, "identified plant"
    if isinstance(plant, dict):
        return _toml_of(plant), "plant dict"
    if isinstance(plant, (str, os.PathLike)):
        text = _text_file("plant", plant, 1 << 20, "larger than 1 MiB; a plant file is a few lines")
        return text, f"plant file {os.fspath(plant)}"
    raise TypeError(f"plant={plant!r}: give a path to a plant file or a dict of its keys")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        f = float(v)
        if not np.isfinite(f):
            raise ValueError(f"plant: {v!r} is not finite")
        return repr(f)
    if isinstance(v, str):
        return json.dumps(v)
    raise TypeError(f"plant: {v!r} is not a number, a bool or a string")


def _toml_of(d: dict) -> str:
    """The TOML of a plant dict: scalars, tables (``sensor``, ``disturbance``) and arrays of
    tables (``disturbance.sinusoid``, ``disturbance.ripple``)."""
    lines: List[str] = []
    tables: List[tuple] = []

    def emit(prefix: str, table: dict):
        for k, v in table.items():
            if isinstance(v, dict):
                tables.append((f"{prefix}{k}", v))
            elif isinstance(v, (list, tuple)) and all(isinstance(x, dict) for x in v):
                for x in v:
                    tables.append((f"[{prefix}{k}]", x))
            else:
                lines.append(f"{k} = {_toml_value(v)}")

    emit("", d)
    while tables:
        name, t = tables.pop(0)
        lines.append(f"[{name}]")
        inner = [(k, v) for k, v in t.items()]
        for k, v in inner:
            if isinstance(v, (list, tuple)) and all(isinstance(x, dict) for x in v):
                for x in v:
                    tables.append((f"[{name}.{k}]", x))
            elif isinstance(v, dict):
                tables.append((f"{name}.{k}", v))
            else:
                lines.append(f"{k} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def _trajectory_csv(trajectory: Any, axis: str) -> tuple:
    """A trajectory's CSV text and its label: a CSV path, a ``pandas.DataFrame`` with the
    file's columns, or a dict of numpy arrays (``t``, ``<axis>``, optionally ``<axis>_vel``,
    ``<axis>_acc``)."""
    if trajectory is None:
        return None, None
    if isinstance(trajectory, (str, os.PathLike)):
        path = os.fspath(trajectory)
        return _text_file("trajectory", path, 64 << 20, "larger than 64 MiB"), path
    if hasattr(trajectory, "to_dict") and hasattr(trajectory, "columns"):
        trajectory = {str(c): trajectory[c].to_numpy() for c in trajectory.columns}
    if not isinstance(trajectory, dict):
        raise TypeError(
            f"trajectory: give a CSV path, a DataFrame or a dict of arrays (t, {axis}, ...)"
        )
    names = list(trajectory)
    cols = []
    for n in names:
        c = np.asarray(trajectory[n])
        if np.iscomplexobj(c) or c.ndim != 1:
            raise ValueError(f"trajectory[{n!r}]: must be a real 1-D array, got shape {c.shape}")
        cols.append(np.asarray(c, dtype=float))
    if len({len(c) for c in cols}) > 1:
        raise ValueError("trajectory: every column must have the same length")
    rows = [",".join(names)]
    for k in range(len(cols[0]) if cols else 0):
        rows.append(",".join(repr(float(c[k])) for c in cols))
    return "\n".join(rows) + "\n", "trajectory arrays"


def _request(
    plant=None,
    trajectory=None,
    speed=None,
    sample_time=None,
    mass=None,
    input_gain=None,
    damping=None,
    lag=None,
    delay=None,
    kp=None,
    kd=None,
    wc=None,
    compensation="interval",
    controller="geso",
    noise=None,
    ripple_frequency=None,
    ripple_force=None,
    accept_rejected=False,
) -> str:
    plant_toml, plant_label = _plant_toml(plant)
    axis_name = "q"
    if plant_toml is not None:
        m = re.search(r'^name\s*=\s*"([A-Za-z0-9_]{1,16})"', plant_toml, re.M)
        axis_name = m.group(1) if m else "q"
    csv, csv_label = _trajectory_csv(trajectory, axis_name)
    if isinstance(delay, (bool, np.bool_)):
        delay = int(bool(delay))
    elif delay is not None:
        delay = _integer("delay", delay, 0, 8)
    return json.dumps(
        {
            "plant_toml": plant_toml,
            "plant_label": plant_label,
            "trajectory_csv": csv,
            "trajectory_label": csv_label,
            "speed": _opt_real("speed", speed),
            "sample_time": _opt_real("sample_time", sample_time),
            "mass": _opt_real("mass", mass),
            "input_gain": _opt_real("input_gain", input_gain),
            "damping": _opt_real("damping", damping),
            "lag": _opt_real("lag", lag),
            "delay": delay,
            "kp": _opt_real("kp", kp),
            "kd": _opt_real("kd", kd),
            "wc": _opt_real("wc", wc),
            "compensation": _choice("compensation", compensation, ["interval", "hold"]),
            "controller": _choice("controller", controller, ["geso", "pdff"]),
            "noise": _opt_real("noise", noise),
            "ripple_frequency": _opt_real("ripple_frequency", ripple_frequency),
            "ripple_force": _opt_real("ripple_force", ripple_force),
            "accept_rejected": _flag("accept_rejected", accept_rejected),
        }
    )


def _observer(order, bandwidth, poles, design, axis) -> str:
    if design is not None:
        if bandwidth is not None or poles is not None:
            raise ValueError("design: gives the observer; leave out bandwidth and poles")
        if isinstance(design, (str, os.PathLike)):
            with open(os.fspath(design), encoding="utf-8") as f:
                text = f.read()
            design = Design.from_toml(text) if os.fspath(design).endswith(".toml") else Design.from_json(text)
        if not isinstance(design, Design):
            raise TypeError(f"design={design!r}: a geso.Design or a design file's path")
        return json.dumps(
            {"design_json": design.to_json(), "axis": None if axis is None else _integer("axis", axis, 0, 15)}
        )
    if axis is not None:
        raise ValueError("axis: needs design")
    if bandwidth is not None and poles is not None:
        raise ValueError("give bandwidth or poles, not both")
    o: Dict[str, Any] = {"order": _integer("order", order, 1, _geso.limits()[0])}
    if poles is not None:
        o["poles"] = _pole_pairs(poles)
    else:
        o["bandwidth"] = 300.0 if bandwidth is None else _real("bandwidth", bandwidth)
    return json.dumps(o)


def _complex(pairs) -> np.ndarray:
    return np.asarray([complex(re, im) for re, im in pairs], dtype=complex)


class LoopResult:
    """The analysis of one loop (sampled or continuous): ``stable``, ``eps_range`` (low, high;
    ``eps_crossings`` every crossing), ``margins`` (a dict), ``closed_loop_poles`` (complex
    array: z for the sampled loop, s for the continuous one), ``omega`` and ``responses``
    (name -> complex array), ``noise``, ``ripple`` (list of dicts), ``move_error`` and
    ``predicted_rms_error`` (sampled loop)."""

    def __init__(self, d: dict):
        self._d = d
        self.stable: bool = d["stable"]
        r = d["eps_range"]
        self.eps_range = np.array([r["low"], r["high"]], dtype=float)
        self.eps_crossings = np.asarray(d["eps_crossings"], dtype=float)
        self.margins: dict = d["margins"]
        self.closed_loop_poles = _complex(d["closed_loop_poles"])
        fr = d["frequency_response"]
        self.omega = np.asarray(fr["omega"], dtype=float)
        self.responses: Dict[str, np.ndarray] = {
            name: _complex(v) for name, v in zip(d["responses"], fr["values"])
        }
        self.noise: Optional[dict] = d.get("noise")
        self.ripple: List[dict] = d.get("ripple") or []
        self.move_error: Optional[dict] = d.get("move_error")
        self.predicted_rms_error: Optional[float] = d.get("predicted_rms_error")

    def to_dict(self) -> dict:
        """The report as ``geso analyze -f json`` writes it."""
        return self._d

    def __repr__(self) -> str:
        return f"LoopResult(stable={self.stable}, eps_range=({self.eps_range[0]:.6g}, {self.eps_range[1]:.6g}))"


class AnalyzeResult:
    """``geso analyze``'s report: ``axis`` (the values analysed, with ``sources``),
    ``sampled`` and ``continuous`` (:class:`LoopResult`)."""

    def __init__(self, text: str):
        self._d = json.loads(text)
        self.axis: dict = self._d["axis"]
        self.sampled = LoopResult(self._d["sampled"])
        self.continuous = LoopResult(self._d["continuous"])

    def to_dict(self) -> dict:
        """The report as ``geso analyze -f json`` writes it."""
        return self._d

    def __repr__(self) -> str:
        return f"AnalyzeResult(m={self.axis['order']}, T={self.axis['sample_time']:g} s, sampled={self.sampled!r})"


def analyze(
    plant=None,
    *,
    design=None,
    order: int = 5,
    bandwidth: Optional[float] = None,
    poles=None,
    axis: Optional[int] = None,
    eps: Optional[float] = None,
    trajectory=None,
    speed: Optional[float] = None,
    sample_time: Optional[float] = None,
    mass: Optional[float] = None,
    input_gain: Optional[float] = None,
    damping: Optional[float] = None,
    lag: Optional[float] = None,
    delay: Optional[int] = None,
    kp: Optional[float] = None,
    kd: Optional[float] = None,
    wc: Optional[float] = None,
    compensation: str = "interval",
    controller: str = "geso",
    noise: Optional[float] = None,
    ripple_frequency: Optional[float] = None,
    ripple_force: Optional[float] = None,
    accept_rejected: bool = False,
) -> AnalyzeResult:
    """``geso analyze``: the linear analysis of one axis (stable eps range, margins,
    closed-loop poles, frequency responses, noise, forces, the move), the same options and
    ranges as the command line (``geso analyze --help``).

    ``plant`` is a plant file's path or a dict of its keys (``geso simulate --plant``'s
    file); ``design`` a :class:`Design` or a design file's path (its order, poles, input
    gain, sample time and law); ``trajectory`` a CSV path, a DataFrame or a dict of arrays.
    Each value comes from its argument, the design, the plant, a named rule, or (without a
    plant) the paper's stage: ``result.axis["sources"]`` lists them. The work runs without
    the interpreter lock.

    >>> import geso
    >>> r = geso.analyze()
    >>> round(float(r.sampled.eps_range[1]), 4)  # the paper's y axis
    2.6049
    """
    text = _call(
        _geso.analyze,
        _request(plant, trajectory, speed, sample_time, mass, input_gain, damping, lag, delay,
                 kp, kd, wc, compensation, controller, noise, ripple_frequency, ripple_force,
                 accept_rejected),
        _observer(order, bandwidth, poles, design, axis),
        _opt_real("eps", eps),
    )
    return AnalyzeResult(text)


class TuneResult:
    """``geso tune``'s result: ``best`` (the best design's row), ``candidates`` (every design
    tried, accepted ones first), ``sources``, ``bandwidth_grid``, ``best_on_grid_edge`` and
    ``design`` (the best design as a :class:`Design`, carrying the law's gains)."""

    def __init__(self, text: str):
        self._d = json.loads(text)
        self.candidates: List[dict] = self._d["candidates"]
        self.best: dict = self.candidates[0]
        self.sources: dict = self._d["sources"]
        self.bandwidth_grid = np.asarray(self._d["bandwidth_grid"], dtype=float)
        self.best_on_grid_edge: str = self._d["best_on_grid_edge"]
        self.design = Design(json.dumps(self._d["design"]))
        self.law: dict = self._d["design"]["law"]

    def to_dict(self) -> dict:
        """Everything, as ``geso tune -f json`` holds it."""
        return self._d

    def __repr__(self) -> str:
        b = self.best
        return f"TuneResult(best m={b['order']}, w_o={b['bandwidth']:.4g} rad/s, predicted {b['total_rms']:.4g} m)"


def tune(
    plant=None,
    *,
    trajectory=None,
    speed: Optional[float] = None,
    min_modulus: float = 0.3,
    eps_range: Optional[Sequence[float]] = None,
    max_order: int = 8,
    points: int = 25,
    min_bandwidth: Optional[float] = None,
    max_bandwidth: Optional[float] = None,
    sample_time: Optional[float] = None,
    mass: Optional[float] = None,
    input_gain: Optional[float] = None,
    damping: Optional[float] = None,
    lag: Optional[float] = None,
    delay: Optional[int] = None,
    kp: Optional[float] = None,
    kd: Optional[float] = None,
    wc: Optional[float] = None,
    compensation: str = "interval",
    controller: str = "geso",
    noise: Optional[float] = None,
    ripple_frequency: Optional[float] = None,
    ripple_force: Optional[float] = None,
    accept_rejected: bool = False,
) -> TuneResult:
    """``geso tune``: the order and bandwidth with the least predicted RMS error (noise,
    forces, and the move of ``trajectory``) among the designs stable over ``eps_range`` with
    a modulus margin of at least ``min_modulus``; the same options and ranges as the command
    line. With a ``plant`` the law follows each design (``w_c = w_o / 4``) unless ``wc`` or
    ``kp``/``kd`` fix it. Without ``eps_range``, the range comes from the plant file's
    identified mass interval (``geso identify``; its sides widened 3x), else (0.8, 1.25);
    ``sources["eps_range"]`` says which.

    >>> import geso
    >>> t = geso.tune(max_order=3, points=5)
    >>> t.best["accepted"], t.design.order == t.best["order"]
    (True, True)
    """
    lohi = None if eps_range is None else [_real("eps_range", v) for v in eps_range]
    text = _call(
        _geso.tune,
        _request(plant, trajectory, speed, sample_time, mass, input_gain, damping, lag, delay,
                 kp, kd, wc, compensation, controller, noise, ripple_frequency, ripple_force,
                 accept_rejected),
        _real("min_modulus", min_modulus),
        lohi,
        _integer("max_order", max_order, 1, 12),
        _integer("points", points, 2, 50),
        _opt_real("min_bandwidth", min_bandwidth),
        _opt_real("max_bandwidth", max_bandwidth),
    )
    return TuneResult(text)


def loop_statespace(plant=None, *, discrete: bool = True, **kwargs) -> dict:
    """The closed loop :func:`analyze` analyses, as state-space matrices: a dict with
    ``A, B, C, D, dt`` (``control.ss(*r["ss"])`` builds it; ``dt`` 0 for the continuous
    loop), ``inputs`` (``q_ref, qd_ref, qdd_ref, noise, disturbance``), ``outputs``
    (``error, position, force``) and ``open_loop``, the loop broken at the plant input
    (``control.margin(control.ss(*r["open_loop"]))`` gives ``geso analyze``'s margins). The
    arguments are :func:`analyze`'s; the state is scaled (a similarity transform of the
    model's coordinates: the same poles and responses).

    >>> import geso, numpy as np
    >>> r = geso.loop_statespace()
    >>> A, B, C, D, dt = r["ss"]
    >>> bool(np.max(np.abs(np.linalg.eigvals(A))) < 1.0)
    True
    """
    keys = ("design", "order", "bandwidth", "poles", "axis", "eps")
    obs = {k: kwargs.pop(k) for k in keys if k in kwargs}
    text_req = _request(plant, **kwargs)
    r = _call(
        _geso.loop_statespace,
        text_req,
        _observer(obs.get("order", 5), obs.get("bandwidth"), obs.get("poles"), obs.get("design"), obs.get("axis")),
        _opt_real("eps", obs.get("eps")),
    )
    part = r["sampled" if discrete else "continuous"]
    return {
        "ss": (part["a"], part["b"], part["c"], part["d"], part["dt"]),
        "open_loop": tuple(part["open_loop"]) + (part["dt"],),
        "inputs": list(r["inputs"]),
        "outputs": list(r["outputs"]),
        "eps": part["eps"],
    }


# --- identification: a recorded experiment to the plant file, with intervals --------------


class Identification:
    """``geso identify``'s result: the plant file with an interval on every number.

    ``estimates`` maps each name (``mass``, ``damping``, ``constant``, ``stiffness``,
    ``coulomb`` when estimated, ``lag``, ``sensor.noise``) to ``(value, low, high)`` at
    ``confidence``; ``ripple`` lists the harmonics (``period``, ``amplitude`` as the same
    triple, ``phase``); ``delay`` is the sensor delay (samples), the one of the smallest J,
    ``consistent_delays`` those the data do not reject (``delay_decided`` when one alone:
    otherwise every interval holds the estimates at each), ``resolution`` the
    measurements' grid (m, or None); ``fit`` the fit's quality (``rows``, ``residual_rms``,
    ``explained``, Hansen's ``j`` with ``dof`` and its p-value ``p``, the residual's
    ``tests`` (``name``, ``statistic``, ``dof``, ``p``, ``period``) each at ``level``, and
    ``model_rejected`` when J or a test rejects); ``misfit`` says what the data show the
    model misses, one sentence each, which estimates it biases and what to do (``tune``
    and ``analyze`` refuse such a plant unless ``accept_rejected=True``); ``method`` says
    how it was made; ``report`` (also ``str(result)``) is
    the command line's table. ``plant_toml`` is the plant file's text; the result itself
    can be passed as ``plant=`` to :func:`analyze`, :func:`tune` and :func:`simulate`.
    ``picture`` holds the data of ``geso identify --figures`` (``time``: t, the equation's
    force, the model's; ``by_position`` and ``by_velocity``: the residual's binned mean;
    ``spectrum``: Hz, the residual's and the force's PSD; ``response``: Hz, the plant's
    response from the record by the indirect method (magnitude in m/N, phase in deg), the
    model's (magnitude, phase) and its magnitude's band over the intervals), drawn by
    :func:`geso.plot.identification`.
    """

    def __init__(self, text: str):
        self._d = json.loads(text)
        d = self._d
        self.report: str = d["report"]
        self.method: str = d["method"]
        self.estimates: Dict[str, tuple] = {k: tuple(v) for k, v in d["estimates"].items()}
        self.ripple: List[dict] = [
            {**h, "amplitude": tuple(h["amplitude"])} for h in d["ripple"]
        ]
        self.gain_ripple: List[dict] = [
            {**h, "amplitude": tuple(h["amplitude"])} for h in d["gain_ripple"]
        ]
        self.delay: int = d["delay"]
        self.consistent_delays: List[int] = d["consistent_delays"]
        self.delay_decided: bool = len(self.consistent_delays) == 1
        self.resolution: Optional[float] = d["resolution"]
        self.fit: dict = d["fit"]
        self.misfit: List[str] = d["fit"]["misfit"]
        pic = d["picture"]
        self.picture: Dict[str, np.ndarray] = {
            k: np.asarray(pic[k], dtype=float).reshape(-1, w)
            for k, w in (("time", 3), ("by_position", 2), ("by_velocity", 2), ("spectrum", 3), ("response", 7))
        }
        self.sample_time: float = d["sample_time"]
        self.samples: int = d["samples"]
        self.confidence: float = d["confidence"]

    def value(self, name: str) -> float:
        """The estimate of ``name`` (a key of ``estimates``)."""
        if name not in self.estimates:
            raise KeyError(f"{name!r}: not estimated (one of {', '.join(self.estimates)})")
        return self.estimates[name][0]

    @property
    def plant_toml(self) -> str:
        """The plant file's text (``geso identify -o``'s); ``ValueError`` without
        ``force_limit`` (the record's largest force is only a lower bound of the drive's),
        :class:`DesignError` when the estimates do not make one (a value outside the plant
        file's ranges)."""
        if self._d["plant_toml"] is None:
            kind = ValueError if self._d.get("plant_error_usage") else DesignError
            raise kind(_python_words(self._d["plant_error"]))
        return self._d["plant_toml"]

    def save(self, path) -> None:
        """Writes the plant file to ``path`` (a new file, or a regular file it replaces;
        anything else is refused untouched)."""
        path = os.fspath(path)
        if os.path.lexists(path) and not os.path.isfile(path):
            raise ValueError(f"path={path!r}: not a regular file; it is left as it is")
        text = self.plant_toml
        tmp = f"{path}.tmp-{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)

    def to_dict(self) -> dict:
        """Everything, as the extension returned it."""
        return self._d

    def __str__(self) -> str:
        return self.report

    def __repr__(self) -> str:
        m, lo, hi = self.estimates["mass"]
        return f"Identification(mass={m:.6g} kg in [{lo:.6g}, {hi:.6g}], delay={self.delay}, p={self.fit['p']:.3g})"


def _column(name: str, c: Any) -> np.ndarray:
    """A real 1-D column as contiguous float64, checked before any copy."""
    arr = _real_array(name, c)
    if arr.ndim != 1:
        raise ValueError(f"{name}: must be a 1-D array, got shape {arr.shape}")
    return np.ascontiguousarray(arr, dtype=float)


def identify(
    data=None,
    *,
    t=None,
    u=None,
    y=None,
    r=None,
    columns: Optional[Sequence[str]] = None,
    name: Optional[str] = None,
    force_limit: Optional[float] = None,
    ripple_period: Optional[float] = None,
    harmonics: int = 2,
    gain_harmonics: int = 0,
    coulomb_velocity: float = 1e-3,
    friction: bool = True,
    max_delay: int = 3,
    confidence: float = 0.95,
) -> Identification:
    """``geso identify``: the plant file of an axis, with intervals, from a recorded
    experiment (closed loop: the reference as instrument). The same options, ranges and
    errors as the command line (``geso identify --help``); the work runs without the
    interpreter lock.

    ``data`` is a CSV path, a ``pandas.DataFrame`` or a dict of arrays whose columns are
    found as the command line finds them (a ``geso simulate`` trace of one axis, else
    ``t, u, y`` and ``r`` when present) or named by ``columns`` (``("time", "force", "pos")``
    or with the reference fourth); or give the arrays ``t`` (s), ``u`` (the commanded
    force, N), ``y`` (the measured position, m) and optionally ``r`` (the reference, m).
    Errors name the row as the CSV would (the header is row 1: sample ``k`` is row ``k + 2``).

    >>> import geso, numpy as np
    >>> dt, m, rng = 1e-3, 2.0, np.random.default_rng(1)
    >>> tt = np.arange(4000) * dt
    >>> uu = np.sin(2 * np.pi * 3 * tt) + 0.5 * np.sin(2 * np.pi * 17 * tt + 1)
    >>> vel = np.concatenate([[0], np.cumsum(uu[:-1]) * dt / m])
    >>> pos = np.concatenate([[0], np.cumsum(vel[:-1] + 0.5 * dt * uu[:-1] / m) * dt])
    >>> y = pos + rng.normal(0.0, 10e-9, tt.size)  # open loop, 10 nm of sensor noise
    >>> ident = geso.identify(t=tt, u=uu, y=y, friction=False, max_delay=1)
    >>> lo, hi = ident.estimates["mass"][1:]
    >>> bool(lo < m < hi and hi - lo < 0.01 * m), ident.delay, ident.fit["model_rejected"]
    (True, 0, False)
    """
    opts = {
        "confidence": _real("confidence", confidence),
        "max_delay": _integer("max_delay", max_delay, 0, 8),
        "coulomb_velocity": _real("coulomb_velocity", coulomb_velocity) if friction else None,
        "ripple_period": _opt_real("ripple_period", ripple_period),
        "harmonics": _integer("harmonics", harmonics, 1, 8),
        "gain_harmonics": _integer("gain_harmonics", gain_harmonics, 0, 8),
        "name": name,
        "force_limit": _opt_real("force_limit", force_limit),
        "source": "data",
    }
    if name is not None and not isinstance(name, str):
        raise TypeError(f"name={name!r}: 1..=16 ASCII letters, digits or _")
    if name is not None and not re.fullmatch(r"[A-Za-z0-9_]{1,16}", name):
        raise ValueError(f"name={name!r}: 1..=16 ASCII letters, digits or _")
    if columns is not None:
        if isinstance(columns, str) or not all(isinstance(c, str) for c in columns):
            raise TypeError(f"columns={columns!r}: a sequence of 3 or 4 column names")
        columns = ",".join(columns)
    arrays = {"t": t, "u": u, "y": y, "r": r}
    given = [k for k, v in arrays.items() if v is not None]
    if data is not None and given:
        raise ValueError(f"data and {', '.join(given)}: give the data or the arrays, not both")
    if isinstance(data, (str, os.PathLike)):
        path = os.fspath(data)
        text = _text_file("data", path, 256 << 20, "larger than 256 MiB; split the record")
        opts["source"] = path
        return Identification(_call(_geso.identify_csv, text, columns, json.dumps(opts)))
    if data is not None:
        if hasattr(data, "columns") and hasattr(data, "to_numpy"):
            table = {str(c): data[c] for c in data.columns}
            opts["source"] = "DataFrame"
        elif isinstance(data, dict):
            table = {str(k): v for k, v in data.items()}
            opts["source"] = "dict"
        else:
            raise TypeError(f"data: give a CSV path, a DataFrame or a dict of arrays, not {type(data).__name__}")
        ct, cu, cy, cr, cs = _call(_geso.identify_columns, list(table), columns)
        if name is None and cu.startswith("tau_applied_"):
            opts["name"] = cu[len("tau_applied_"):]  # a trace's axis names the plant's
        picked = {"t": table[ct], "u": table[cu], "y": table[cy], "r": None if cr is None else table[cr]}
        names = {"t": ct, "u": cu, "y": cy, "r": cr}
        sat = (cs, _column(cs, np.asarray(table[cs]))) if cs is not None else (None, None)
    else:
        missing = [k for k in ("t", "u", "y") if arrays[k] is None]
        if missing:
            raise ValueError(f"{', '.join(missing)}: give data, or the arrays t, u and y (and r)")
        picked, names, sat = arrays, {k: k for k in arrays}, (None, None)
        opts["source"] = "arrays"
    cols = {k: None if v is None else _column(names[k], v) for k, v in picked.items()}
    lengths = {names[k]: len(v) for k, v in cols.items() if v is not None}
    if len(set(lengths.values())) > 1:
        raise ValueError(
            "the columns have different lengths: "
            + ", ".join(f"{k} {n}" for k, n in lengths.items())
        )
    text = _call(_geso.identify_arrays, cols["t"], cols["u"], cols["y"], cols["r"], sat[0], sat[1], json.dumps(opts))
    return Identification(text)


def identify_trace(
    trace,
    *,
    mass: Optional[float] = None,
    input_gain: Optional[float] = None,
    axis: Optional[str] = None,
    columns: Optional[Sequence[str]] = None,
    confidence: float = 0.95,
    delay: Optional[int] = None,
    lag: Optional[float] = None,
    window: float = 0.025,
) -> Dict[str, dict]:
    """``geso identify --trace``: eps, the plant's input gain over the model's, from a
    running GESO's disturbance estimate, ``f_hat + beta u = eps beta F_seen + c_0 + c_1 v +
    c_2 y`` with ``F_seen`` the command through the axis's ``lag`` (s) and ``delay``
    (samples; both default to the built-in stage's when its gain is used, else 0), by
    instrumental variables with the reference averaged over ``+- window`` s (what the
    observer's estimate follows). ``trace`` is a ``geso simulate`` trace (a
    DataFrame, a dict of arrays or a CSV path; every axis, or ``axis``) or a firmware log whose
    ``columns`` name ``t, u, f_hat[, y[, r]]``. The model's gain ``beta`` is ``input_gain``
    or ``1 / mass`` (one axis), else the built-in stage's (axes x, y, phi). Returns a dict
    axis -> ``{"eps": (value, low, high), "input_gain", "method", "rows", "residual_rms",
    "explained"}``, or ``{"error": why}`` for an axis that cannot be estimated;
    :class:`DesignError` when none can (the command line's exit 1).

    >>> import geso
    >>> _, trace = geso.simulate(duration=0.5)
    >>> r = geso.identify_trace(trace)
    >>> eps, lo, hi = r["y"]["eps"]  # the built-in stage's gain is the model's, to 0.3 %
    >>> bool(lo < eps < hi and abs(eps - 1) < 0.01), "not accelerate" in r["x"]["error"]
    (True, True)
    """
    if mass is not None and input_gain is not None:
        raise ValueError("mass and input_gain: give one of them")
    gain = _opt_real("input_gain", input_gain)
    if mass is not None:
        m = _real("mass", mass)
        if not 1e-6 <= m <= 1e6:
            raise ValueError(f"mass={mass!r}: must be in [1e-6, 1e6] kg")
        gain = 1.0 / m
    if axis is not None and not isinstance(axis, str):
        raise TypeError(f"axis={axis!r}: an axis name")
    if columns is not None:
        if isinstance(columns, str) or not all(isinstance(c, str) for c in columns):
            raise TypeError(f"columns={columns!r}: a sequence of 3 to 5 column names")
        columns = ",".join(columns)
    if isinstance(trace, (str, os.PathLike)):
        source = os.fspath(trace)
        text = _text_file("trace", source, 256 << 20, "larger than 256 MiB; split the record")
    else:
        if hasattr(trace, "columns") and hasattr(trace, "to_numpy"):
            table = {str(c): trace[c] for c in trace.columns}
        elif isinstance(trace, dict):
            table = dict(trace)
        else:
            raise TypeError(f"trace: give a CSV path, a DataFrame or a dict of arrays, not {type(trace).__name__}")
        cols = {k: _column(k, v) for k, v in table.items()}
        if len({len(c) for c in cols.values()}) > 1:
            raise ValueError("trace: every column must have the same length")
        names = list(cols)
        data = np.column_stack([cols[n] for n in names]) if names else np.zeros((0, 0))
        import io

        buf = io.StringIO()
        buf.write(",".join(names) + "\n")
        np.savetxt(buf, data, delimiter=",", fmt="%.17g")
        text, source = buf.getvalue(), "trace"
    d = None if delay is None else _integer("delay", delay, 0, 8)
    lg = _opt_real("lag", lag)
    if lg is not None and not 0.0 <= lg <= 1.0:
        raise ValueError(f"lag={lag!r}: must be in [0, 1] s")
    w = _real("window", window)
    if not 0.0 <= w <= 1.0:
        raise ValueError(f"window={window!r}: must be in [0, 1] s")
    out = json.loads(
        _call(_geso.identify_trace, text, columns, axis, gain, _real("confidence", confidence), source, d, lg, w)
    )
    result = {}
    for r in out:
        if "eps" in r:
            r["eps"] = tuple(r["eps"])
        result[r.pop("axis")] = r
    if all("error" in r for r in result.values()):
        raise DesignError(
            f"trace: no axis's eps could be estimated: "
            + "; ".join(f"{a}: {r['error']}" for a, r in result.items())
        )
    return result
