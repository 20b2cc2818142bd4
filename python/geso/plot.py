"""Figures of :func:`geso.analyze`, :func:`geso.simulate` and :func:`geso.identify` results, with matplotlib
(``pip install "./python[plot]"``).

>>> import geso, geso.plot                     # doctest: +SKIP
>>> fig = geso.plot.bode(geso.analyze())       # doctest: +SKIP
>>> fig.savefig("bode.png")                    # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np


def _pyplot():
    try:
        import matplotlib

        if matplotlib.get_backend().lower() not in ("agg",) and not _interactive():
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise ImportError('geso.plot needs matplotlib: pip install "./python[plot]"') from None
    return plt


def _interactive() -> bool:
    import os

    return bool(os.environ.get("DISPLAY")) or bool(os.environ.get("MPLBACKEND"))


def bode(result: Any, loop: str = "sampled", responses: Optional[Sequence[str]] = None):
    """Magnitude (dB) and phase (deg) of the frequency responses of an
    :class:`geso.AnalyzeResult` (``loop`` ``"sampled"`` or ``"continuous"``), with the gain
    and phase crossovers of the margins marked. Returns the matplotlib figure."""
    plt = _pyplot()
    lr = getattr(result, loop, None)
    if lr is None:
        raise ValueError(f"loop={loop!r}: must be 'sampled' or 'continuous'")
    names = list(responses) if responses is not None else list(lr.responses)
    unknown = [n for n in names if n not in lr.responses]
    if unknown:
        raise ValueError(f"responses: {unknown} not among {list(lr.responses)}")
    fig, (mag, ph) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for n in names:
        h = lr.responses[n]
        mag.semilogx(lr.omega, 20 * np.log10(np.maximum(np.abs(h), 1e-300)), label=n)
        ph.semilogx(lr.omega, np.degrees(np.angle(h)), label=n)
    m = lr.margins
    for key, style in (("phase_deg", "--"), ("gain_db", ":"), ("gain_low_db", ":")):
        if m.get(key):
            for ax in (mag, ph):
                ax.axvline(m[key]["omega"], color="k", linestyle=style, linewidth=0.8)
    mag.set_ylabel("magnitude (dB)")
    ph.set_ylabel("phase (deg)")
    ph.set_xlabel("frequency (rad/s)")
    mag.legend(fontsize="small")
    mag.set_title(f"{loop} loop: m = {result.axis['order']}, T = {result.axis['sample_time']:g} s")
    fig.tight_layout()
    return fig


def trace(trace: Any, axis: str = "y"):
    """Position error, force and disturbance estimate of a :func:`geso.simulate` trace (a
    dict of arrays or a DataFrame) on ``axis``. Returns the matplotlib figure."""
    plt = _pyplot()
    col = lambda name: np.asarray(trace[f"{name}_{axis}"])  # noqa: E731
    try:
        t = np.asarray(trace["t"])
        err = col("q") - col("q_ref")
        force, f_hat = col("tau_r"), col("f_hat")
    except KeyError as e:
        raise ValueError(f"trace: no column {e.args[0]!r} (axis={axis!r})") from None
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    axes[0].plot(t, err)
    axes[0].set_ylabel("error (m)")
    axes[1].plot(t, force)
    axes[1].set_ylabel("force (N)")
    axes[2].plot(t, f_hat)
    axes[2].set_ylabel("disturbance estimate")
    axes[2].set_xlabel("t (s)")
    fig.tight_layout()
    return fig


def identification(ident: Any):
    """The pictures of a :func:`geso.identify` fit (``geso identify --figures``'s): the
    equation's force against the model's and the residual over time, the residual's mean
    over position (cogging) and over velocity (friction), and the spectra of the residual
    and of the force (a resonance). The findings (``ident.misfit``) in the title. Returns the
    matplotlib figure."""
    plt = _pyplot()
    pic = getattr(ident, "picture", None)
    if pic is None:
        raise TypeError(f"ident: a geso.identify result, not {type(ident).__name__}")
    fig, ax = plt.subplots(2, 3, figsize=(15, 7))
    t = pic["time"]
    ax[0, 0].plot(t[:, 0], t[:, 1], label="the equation's force")
    ax[0, 0].plot(t[:, 0], t[:, 2], label="the model's")
    ax[0, 0].plot(t[:, 0], t[:, 1] - t[:, 2], label="residual")
    ax[0, 0].set_xlabel("t (s)")
    ax[0, 0].set_ylabel("force (N)")
    ax[0, 0].legend(fontsize="small")
    for a, key, label in ((ax[0, 1], "by_position", "position (m)"), (ax[1, 0], "by_velocity", "velocity (m/s)")):
        a.plot(pic[key][:, 0], pic[key][:, 1])
        a.set_xlabel(label)
        a.set_ylabel("mean residual (N)")
    sp = pic["spectrum"]
    ax[1, 1].semilogy(sp[:, 0], sp[:, 1], label="residual")
    ax[1, 1].semilogy(sp[:, 0], sp[:, 2], label="force")
    ax[1, 1].set_xlabel("frequency (Hz)")
    ax[1, 1].set_ylabel("PSD (N^2/Hz)")
    ax[1, 1].legend(fontsize="small")
    g = pic["response"]
    if len(g):
        ax[0, 2].loglog(g[:, 0], g[:, 1], "o", markersize=3, label="the record's (indirect)")
        ax[0, 2].loglog(g[:, 0], g[:, 3], label="the model's")
        ax[0, 2].fill_between(g[:, 0], g[:, 5], g[:, 6], alpha=0.3, label="over the intervals")
        ax[1, 2].semilogx(g[:, 0], g[:, 2], "o", markersize=3)
        ax[1, 2].semilogx(g[:, 0], g[:, 4])
        ax[0, 2].legend(fontsize="small")
    ax[0, 2].set_ylabel("|G| (m/N)")
    ax[1, 2].set_ylabel("phase (deg)")
    ax[1, 2].set_xlabel("frequency (Hz)")
    found = "; ".join(m.split(" (p =")[0] for m in ident.misfit) or "the model is not rejected"
    fig.suptitle(found if len(found) < 120 else found[:117] + "...", fontsize="small")
    fig.tight_layout()
    return fig
