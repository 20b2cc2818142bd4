#!/usr/bin/env python3
"""Reference results of scipy's robust pole placement (Tits-Yang, `place_poles`) on the
examples of scipy's own test suite and of Kautsky, Nichols and Van Dooren (1985), written to
tests/data/place_poles_reference.json for `cargo test -p tests --test placement_robust`.

Each case is a state-feedback problem eig(A - B K) = poles. The Rust test solves the dual
observer problem eig(A^T - L B^T) = poles (L = K^T), whose closed-loop eigenvector matrix has
the same condition number.

    pip install numpy scipy && python3 scripts/place_poles_reference.py
"""
import json
import warnings

import numpy as np
import scipy
from scipy.signal import place_poles

KNV1_A = np.array([1.380, -0.2077, 6.715, -5.676, -0.5814, -4.290, 0, 0.6750,
                   1.067, 4.273, -6.654, 5.893, 0.0480, 4.273, 1.343, -2.104]).reshape(4, 4)
KNV1_B = np.array([0, 5.679, 1.136, 1.136, 0, 0, -3.146, 0]).reshape(4, 2)
CAR_A = np.array([[0, 7, 0, 0], [0, 0, 0, 7 / 3.0], [0, 0, 0, 0], [0, 0, 0, 0]])
CAR_B = np.array([[0, 0], [0, 0], [1, 0], [0, 1]], dtype=float)
MC_A = np.array([-2148, -2902, -2267, -598, -1722, -1829, -165, -283, -2546, -167, -754,
                 -2285, -543, -1700, -584, -2978, -925, -1300, -1583, -984, -386, -2650,
                 -764, -897, -517, -1598, 2, -1709, -291, -338, -153, -1804, -1106, -1168,
                 -867, -2297], dtype=float).reshape(6, 6)
MC_B = np.array([-108, -374, -524, -1285, -1232, -161, -1204, -672, -637, -15, -483, -23,
                 -931, -780, -1245, -1129, -1290, -1502, -952, -1374, -62, -964, -930, -939,
                 -792, -756, -1437, -491, -1543, -686], dtype=float).reshape(6, 5)
BIG_A = np.ones((11, 11)) - np.eye(11)
BIG_B = np.ones((11, 10)) - np.diag([1] * 10, 1)[:, 1:]
BIG_A[:6, :6] = MC_A
BIG_B[:6, :5] = MC_B
FIVE_A = np.array([0, 7, 0, 0, 0, 0, 0, 7 / 3.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 5,
                   0, 0, 0, 0, 9], dtype=float).reshape(5, 5)
FIVE_B = np.array([0, 0, 0, 0, 1, 0, 0, 1, 2, 3], dtype=float).reshape(5, 2)
SQUARE_B = np.array([0, 5.679, 1.136, 1.136, 0, 0, -3.146, 0, 1, 2, 3, 4, 5, 6, 7, 8],
                    dtype=float).reshape(4, 4)
KNV2_A = np.array([[-0.1094, 0.0628, 0.0, 0.0, 0.0],
                   [1.306, -2.132, 0.9807, 0.0, 0.0],
                   [0.0, 1.595, -3.149, 1.547, 0.0],
                   [0.0, 0.0355, 2.632, -4.257, 1.855],
                   [0.0, 0.00227, 0.0, 0.1636, -0.1625]])
KNV2_B = np.array([[0.0, 0.0], [0.0638, 0.0], [0.0838, -0.1396], [0.1004, -0.206],
                   [0.0063, -0.0128]])
BYERS3_A = np.array([[-65.0, 65.0, -19.5, 19.5], [0.1, -0.1, 0.0, 0.0],
                     [1.0, 0.0, -0.5, -1.0], [0.0, 0.0, 0.4, 0.0]])
BYERS3_B = np.array([[65.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.4]])
D1 = np.diag([1, 10, 0.1, 0.1, 10])
BYERS5_A = D1 @ np.array([[-1.29e-1, 0.0, 3.96e-2, 2.5e-2, 1.91e-2],
                          [3.29e-3, 0.0, -7.79e-5, 1.22e-4, -6.21e-1],
                          [7.18e-2, 0.0, -1.0e-1, 8.87e-4, -3.85],
                          [4.11e-2, 0.0, 0.0, -8.22e-2, 0.0],
                          [3.51e-4, 0.0, 3.5e-5, 4.26e-5, -7.43e-2]]) @ np.diag([1, 0.1, 10, 10, 0.1])
BYERS5_B = D1 @ np.array([[0.0, 1.39e-3], [0.0, 3.59e-5], [0.0, -9.89e-3], [2.49e-5, 0.0],
                          [0.0, -5.34e-6]]) @ np.diag([10000, 100])

CASES = [
    ("knv1", KNV1_A, KNV1_B, [-0.2, -0.5, -5.0566, -8.6659]),
    ("knv1-repeated-unstable", KNV1_A, KNV1_B, [2, 2, 3, 3]),
    ("knv1-repeated", KNV1_A, KNV1_B, [-1, -1, -2, -2]),
    ("car", CAR_A, CAR_B, [-3, -1, -2 - 1j, -2 + 1j]),
    ("car-near-imaginary", CAR_A, CAR_B, [-1e-6j, 1e-6j, -10, 10]),
    ("car-repeated", CAR_A, CAR_B, [-2, -2, -3, -3]),
    ("monte-carlo-6x5", MC_A, MC_B, [-25 - 29j, -25 + 29j, 31 - 42j, 31 + 42j, 33 - 41j,
                                     33 + 41j]),
    ("big-11x10", BIG_A, BIG_B, [-10, -20, -30, 40, 50, 60, 70, -20 - 5j, -20 + 5j, 5 + 3j,
                                 5 - 3j]),
    ("big-10x9-real", BIG_A[:-1, :-1], BIG_B[:-1, :-1], [-10, -20, -30, -40, -50, -60, -70,
                                                        -80, -90, -100]),
    ("big-10x9-complex", BIG_A[:-1, :-1], BIG_B[:-1, :-1],
     [-10 + 10j, -20 + 20j, -30 + 30j, -40 + 40j, -50 + 50j, -10 - 10j, -20 - 20j, -30 - 30j,
      -40 - 40j, -50 - 50j]),
    ("five-one-real", FIVE_A, FIVE_B, [-2, -3 + 1j, -3 - 1j, -1 + 1j, -1 - 1j]),
    ("five-three-real", FIVE_A, FIVE_B, [-2, -3, -4, -1 + 1j, -1 - 1j]),
    ("square-b-real", KNV1_A, SQUARE_B, [-0.2, -0.5, -5.0566, -8.6659]),
    ("square-b-complex", KNV1_A, SQUARE_B, [-2 + 1j, -2 - 1j, -3, -2]),
    ("single-column-b", KNV1_A, SQUARE_B[:, :1], [-2 + 1j, -2 - 1j, -3, -2]),
    ("knv2", KNV2_A, KNV2_B, [-0.2, -0.5, -1.0, -1 + 1j, -1 - 1j]),
    ("byers3", BYERS3_A, BYERS3_B, [-1, -2, -3, -4]),
    ("byers5", BYERS5_A, BYERS5_B, [-0.01, -0.02, -0.03, -0.04, -0.05]),
]


def matched_error(requested, computed):
    computed = list(computed)
    worst = 0.0
    for q in requested:
        k = int(np.argmin([abs(c - q) for c in computed]))
        worst = max(worst, abs(computed.pop(k) - q))
    return worst / max(abs(q) for q in requested)


def main():
    out = {"scipy": scipy.__version__, "cases": []}
    for name, a, b, poles in CASES:
        poles = np.array(poles, dtype=complex)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fsf = place_poles(a, b, poles, method="YT", maxiter=1000)
        closed = a - b @ fsf.gain_matrix
        eig = np.linalg.eigvals(closed)
        out["cases"].append({
            "name": name,
            "a": a.tolist(),
            "b": b.tolist(),
            "poles": [[p.real, p.imag] for p in poles],
            "scipy_condition": float(np.linalg.cond(fsf.X)),
            "scipy_pole_error": float(matched_error(poles, eig)),
        })
        print(f"{name:24} kappa {np.linalg.cond(fsf.X):10.4g}  "
              f"pole error {matched_error(poles, eig):.2e}")
    with open("tests/data/place_poles_reference.json", "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
