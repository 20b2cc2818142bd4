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
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Optional, Sequence, Union

import numpy as np

from . import _geso
from ._geso import DesignError

__all__ = [
    "Design",
    "DesignError",
    "Discrete",
    "codegen",
    "design",
    "dlyap",
    "lyap",
    "place",
    "simulate",
]

Poles = Union[str, Sequence[complex]]


def _pole_pairs(poles: Poles) -> list:
    """Poles as the ``[re, im]`` pairs of the design file; a string is read by the library's
    parser (``"-300,-400+100i,-400-100i"``, ``j`` works like ``i``)."""
    if isinstance(poles, str):
        return [list(p) for p in _geso.parse_poles(poles)]
    return [[complex(p).real, complex(p).imag] for p in poles]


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
    spec: dict = {"order": int(order), "axes": int(axes), "kappa": float(kappa)}
    gains = [float(input_gain)] if np.isscalar(input_gain) else [float(g) for g in input_gain]
    spec["input_gain"] = gains
    if poles is None:
        spec["bandwidth"] = float(300.0 if bandwidth is None else bandwidth)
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
        spec["sample_time"] = float(sample_time)
    return Design(_geso.design(json.dumps(spec)))


def lyap(a, q) -> np.ndarray:
    """``X`` with ``A X + X A^T + Q = 0``: python-control's ``lyap(A, Q)`` convention
    (scipy's ``solve_continuous_lyapunov(A, -Q)``). The library solves ``A^T P + P A = -Q``
    by Bartels-Stewart on the real Schur form with balancing, accurate on the badly scaled,
    defective error matrices of high-bandwidth observers."""
    return _geso.lyap(np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(q, dtype=float))


def dlyap(a, q) -> np.ndarray:
    """``X`` with ``A X A^T - X + Q = 0``: python-control's ``dlyap(A, Q)`` convention
    (scipy's ``solve_discrete_lyapunov(A, Q)``)."""
    return _geso.dlyap(np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(q, dtype=float))


def place(a, c, poles: Poles) -> np.ndarray:
    """The observer gain ``L`` (n x p) with ``eig(A - L C) = poles``: exact for one output,
    robust eigenstructure assignment for several. python-control's state-feedback
    ``place(A, B, p)`` returning ``K`` with ``eig(A - B K) = p`` is ``place(A.T, B.T, p).T``
    here."""
    pairs = _pole_pairs(poles)
    gain, _method, _error, _cond = _geso.place_observer(
        np.ascontiguousarray(a, dtype=float),
        np.ascontiguousarray(c, dtype=float),
        [(float(re), float(im)) for re, im in pairs],
    )
    return gain


def codegen(d: Design, lang: str = "rust", float: str = "f64", name: str = "Observer"):
    """The generated fixed-size observer of a design: Rust source text (``lang="rust"``), or
    C as a ``(header, source)`` pair (``lang="c"``), in ``float`` ``"f64"`` or ``"f32"``."""
    text = _geso.codegen_source(d.to_json(), lang, float, name)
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
    as_frame: bool = False,
):
    """One closed-loop run of the built-in planar stage, as ``geso simulate`` runs it.

    ``scenario`` is ``"paper"`` (Fig. 5's 20 mm y move), ``"scan"`` or ``"circle"``;
    ``controller`` ``"geso"`` (law (10)) or ``"pdff"``; ``observer`` ``"discrete"``,
    ``"gpi-plus"`` or ``"continuous"``. ``kp``/``kd`` (together) replace the paper's
    ``w0 = 4 pi``, ``zeta = 0.7``. Returns ``(summary, trace)``: the summary as a dict (per
    axis ``x``, ``y``, ``phi``: ``rms_error``, ``max_error``, ``peak_force``, ...; and
    ``status``), the trace as a dict of numpy arrays named like ``trace.csv``'s columns
    (``t``, ``q_x``, ``q_ref_x``, ..., ``saturated``), or a ``pandas.DataFrame`` with
    ``as_frame=True``.
    """
    pose = None if initial_pose is None else tuple(float(v) for v in initial_pose)
    if pose is not None and len(pose) != 3:
        raise ValueError(f"initial_pose {initial_pose!r}: give three numbers x, y, phi")
    text, columns = _geso.simulate(
        scenario,
        controller,
        observer,
        int(order),
        float(bandwidth),
        float(sample_time),
        None if duration is None else float(duration),
        None if kp is None else float(kp),
        None if kd is None else float(kd),
        pose,
        observer_start,
    )
    summary = json.loads(text)
    if as_frame:
        try:
            import pandas
        except ImportError:
            raise ImportError("simulate(as_frame=True) needs pandas: pip install pandas") from None
        return summary, pandas.DataFrame(columns)
    return summary, columns
