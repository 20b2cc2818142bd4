#!/usr/bin/env python3
"""SLICOT references for the Lyapunov and Stein solvers: the CTLEX and DTLEX benchmark
examples (Kressner, Mehrmann and Penzl 1999; generators BB03AD and BB04AD) solved by SB03MD
with its separation and forward-error estimates, written to
tests/data/lyapunov_benchmarks.json for `cargo test -p tests --test lyapunov_benchmarks`.

    pip install numpy ctrlsys && python3 scripts/lyapunov_benchmarks_reference.py
"""
import json

import ctrlsys
import numpy as np

CASES = [
    ("ctlex-4.1-r1.5-s1.5", "C", [4, 1], [1.5, 1.5], 10),
    ("ctlex-4.1-r3-s3", "C", [4, 1], [3.0, 3.0], 10),
    ("dtlex-4.1-r1.5-s1.5", "D", [4, 1], [1.5, 1.5], 10),
    ("dtlex-4.1-r2-s2", "D", [4, 1], [2.0, 2.0], 10),
    ("dtlex-4.1-r3-s3", "D", [4, 1], [3.0, 3.0], 10),
]


def main():
    out = {"cases": []}
    for name, dico, nr, dpar, n in CASES:
        gen = ctrlsys.bb03ad if dico == "C" else ctrlsys.bb04ad
        res = gen("N", np.array(nr, dtype=np.int32), np.array(dpar), np.array([n], dtype=np.int32))
        n = res[1]
        a, y, x = (np.asfortranarray(res[k][:n, :n]) for k in (4, 5, 7))
        xs, _, _, _, _, scale, sep, ferr, info = ctrlsys.sb03md(
            dico, "B", "N", "N", n, a.copy(order="F"), y.copy(order="F"))
        assert info == 0, info
        err = np.linalg.norm(xs / scale - x) / np.linalg.norm(x)
        out["cases"].append({
            "name": name, "continuous": dico == "C", "a": a.tolist(), "y": y.tolist(),
            "x": x.tolist(), "sb03md_sep": sep, "sb03md_ferr": ferr, "sb03md_error": err,
        })
        print(f"{name:22} sep {sep:9.2e}  ferr {ferr:9.2e}  error {err:9.2e}")
    with open("tests/data/lyapunov_benchmarks.json", "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
