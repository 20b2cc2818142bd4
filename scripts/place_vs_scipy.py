#!/usr/bin/env python3
"""`geso place` against scipy's Tits-Yang (`place_poles(method="YT")`) on random observable
MIMO pairs: n in 4..30 states, p in 2..5 outputs; distinct real, complex, repeated (up to p
copies) and lightly damped poles; well and badly scaled matrices. Run by
scripts/place-vs-scipy.sh, which builds geso and provides numpy and scipy.

For each pair both gains L are checked the same way, independently of either tool's own
report: the poles of A - L C (scipy.linalg.eig, matched to the requested ones) give the
pole error, relative to the largest requested pole (the tolerance geso documents). The
eigenvector condition is that of the dual closed loop A^T - C^T K (the observer's left
eigenvectors, the ones Tits-Yang shapes in both tools), measured independently of the
basis chosen inside a repeated eigenvalue: the eigenvectors of each requested pole's
cluster are orthonormalized (QR) before the 2-norm condition number is taken, which a
change of basis inside an eigenspace (a unitary block) leaves unchanged.

Prints one row per pair and a summary; exits 1 when geso refuses a pair that YT places to
1e-8, or when geso's condition exceeds 1.1x YT's on a pair both place to 1e-8.

    python3 scripts/place_vs_scipy.py GESO_BINARY [--pairs 50] [--seed 1]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np
import scipy.linalg as sla
from scipy.signal import place_poles

TOL = 1e-8


def random_poles(rng, n, p, kind):
    """n self-conjugate stable poles of the given kind."""
    poles = []
    while len(poles) < n:
        room = n - len(poles)
        mag = 10 ** rng.uniform(-0.5, 1.5)
        if kind in ("complex", "damped", "mixed") and room >= 2 and rng.random() < 0.7:
            zeta = 1e-3 if kind == "damped" else rng.uniform(0.05, 0.95)
            re, im = -zeta * mag, mag * np.sqrt(1 - zeta**2)
            copies = 1
            if kind == "mixed" and rng.random() < 0.4:
                copies = min(int(rng.integers(2, p + 1)), room // 2)
            for _ in range(copies):
                poles += [complex(re, im), complex(re, -im)]
        else:
            copies = 1
            if kind in ("repeated", "mixed") and rng.random() < 0.6:
                copies = min(int(rng.integers(2, p + 1)), room)
            poles += [complex(-mag, 0.0)] * copies
    return poles[:n]


def random_pair(rng, n, p, scaled):
    a = rng.standard_normal((n, n))
    c = rng.standard_normal((p, n))
    if scaled:
        d = 10 ** rng.uniform(-3, 3, n)
        a = (a * d[:, None]) / d[None, :]
        c = c / d[None, :]
    return a, c


def clusters(requested):
    """Groups of equal requested poles: list of (pole, multiplicity)."""
    out = []
    for s in requested:
        for i, (t, k) in enumerate(out):
            if abs(s - t) <= 1e-12 * max(1.0, abs(t)):
                out[i] = (t, k + 1)
                break
        else:
            out.append((s, 1))
    return out


def check(a, c, l, requested):
    """Relative pole error and basis-independent eigenvector condition of A - L C."""
    # the eigenvectors both methods shape: those of the dual closed loop (A - L C)^T =
    # A^T - C^T K (the observer's left eigenvectors), unit columns
    m = (a - l @ c).T
    w, v = sla.eig(m)
    used = np.zeros(len(w), dtype=bool)
    worst = 0.0
    cols = []
    # relative to the largest requested pole, as geso's tolerance is documented
    scale = max(abs(s) for s in requested)
    for s, k in clusters(requested):
        dist = np.abs(w - s)
        dist[used] = np.inf
        idx = np.argsort(dist)[:k]
        used[idx] = True
        worst = max(worst, float(np.max(dist[idx])) / scale)
        q, _ = np.linalg.qr(v[:, idx])
        cols.append(q)
    x = np.hstack(cols)
    cond = float(np.linalg.cond(x))
    return worst, cond


def run_geso(geso, a, c, poles, folder):
    path = os.path.join(folder, "sys.json")
    with open(path, "w") as f:
        json.dump({"a": a.tolist(), "c": c.tolist(),
                   "poles": [[s.real, s.imag] for s in poles]}, f)
    start = time.process_time()
    t0 = time.time()
    r = subprocess.run([geso, "place", "--system", path, "-f", "json"],
                       capture_output=True, text=True)
    elapsed = time.time() - t0
    del start
    if r.returncode != 0:
        return None, r.stderr.strip(), elapsed
    out = json.loads(r.stdout)
    return np.array(out["l"]), out.get("method", ""), elapsed


def run_yt(a, c, poles):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            res = place_poles(a.T, c.T, np.array(poles), method="YT", maxiter=100,
                              rtol=1e-6)
        except Exception as e:  # scipy refuses (e.g. a pole repeated more than rank B)
            return None, str(e).splitlines()[0]
    return res.gain_matrix.T, "YT"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("geso")
    ap.add_argument("--pairs", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    kinds = ["real", "complex", "repeated", "damped", "mixed"]
    rows, bad = [], []
    print("| # | n | p | poles | scaled | geso error | geso cond | geso s | YT error | YT cond | cond ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for i in range(args.pairs):
            n = int(rng.integers(4, 31))
            p = int(rng.integers(2, min(5, n) + 1))
            kind = kinds[i % len(kinds)]
            scaled = bool(i % 2)
            a, c = random_pair(rng, n, p, scaled)
            poles = random_poles(rng, n, p, kind)
            lg, how, secs = run_geso(args.geso, a, c, poles, folder)
            ly, yhow = run_yt(a, c, poles)
            g = check(a, c, lg, poles) if lg is not None else None
            y = check(a, c, ly, poles) if ly is not None else None
            g_ok = g is not None and g[0] <= TOL
            y_ok = y is not None and y[0] <= TOL
            ratio = g[1] / y[1] if (g_ok and y_ok) else float("nan")
            fmt = lambda r, k: f"{r[k]:.2e}" if r is not None else "refused"
            print(f"| {i} | {n} | {p} | {kind} | {'yes' if scaled else 'no'} | {fmt(g, 0)} | "
                  f"{fmt(g, 1)} | {secs:.2f} | {fmt(y, 0)} | {fmt(y, 1)} | "
                  f"{'' if np.isnan(ratio) else f'{ratio:.3f}'} |", flush=True)
            if y_ok and not g_ok:
                bad.append(f"pair {i}: geso {'refused: ' + how if g is None else f'error {g[0]:.1e}'} where YT reaches {y[0]:.1e}")
            if ratio > 1.1:
                bad.append(f"pair {i}: condition {g[1]:.3e} vs YT {y[1]:.3e} ({ratio:.2f}x)")
            rows.append((g_ok, y_ok, ratio, secs))
    both = [r for r in rows if r[0] and r[1]]
    ratios = [r[2] for r in both]
    print()
    print(f"{len(rows)} pairs: geso places {sum(r[0] for r in rows)} to {TOL:g}, YT "
          f"{sum(r[1] for r in rows)}; both {len(both)}; condition geso / YT on those: "
          f"median {np.median(ratios):.3f}, worst {max(ratios):.3f}; geso's slowest "
          f"{max(r[3] for r in rows):.2f} s")
    for b in bad:
        print("FAIL", b)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
