"""Residuals of scipy.linalg.solve_continuous_lyapunov on the paper's observer error
matrix (m = 5, 3 axes, all poles at -w_o, Q = I), in two measures:
normwise ||R||_F / (2 ||A||_F ||P||_F + ||Q||_F) and relative to the right-hand side
||R||_F / ||Q||_F, R = A^T P + P A + Q, and the relative error of P_11 against the
time-scaling closed form P(w) = S^-1 P_z S^-1 / w (P_z from a Kronecker solve at w = 1 with
Q_z = S^2, S = diag(w^k)). Prints "w_o normwise rhs_relative p11_error"."""
import numpy as np
from math import comb
from scipy.linalg import solve_continuous_lyapunov

m, axes = 5, 3
n = m + 2
def kron_p11(a, q):
    k = np.kron(np.eye(len(a)), a.T) + np.kron(a.T, np.eye(len(a)))
    return np.linalg.solve(k, -q.flatten(order="F"))[0]

blk1 = np.diag(np.ones(n - 1), 1)
blk1[:, 0] -= [comb(n, k) for k in range(1, n + 1)]
for w in (10.0, 100.0, 1e3, 5e3, 1e4, 1e5):
    l = [comb(n, k) * w**k for k in range(1, n + 1)]
    blk = np.diag(np.ones(n - 1), 1)
    blk[:, 0] -= l
    a = np.kron(blk, np.eye(axes))  # paper ordering: block k holds eta_{k+1} of all axes
    q = np.eye(n * axes)
    with np.errstate(all="ignore"):
        p = solve_continuous_lyapunov(a.T, -q)
        res = np.linalg.norm(a.T @ p + p @ a + q)
        r = res / (2 * np.linalg.norm(a) * np.linalg.norm(p) + np.linalg.norm(q))
    p11 = kron_p11(blk1, np.diag([w ** (2 * k) for k in range(n)])) / w
    print("%g %.1e %.1e %.1e" % (w, r, res / np.linalg.norm(q), abs(p[0, 0] - p11) / p11))
