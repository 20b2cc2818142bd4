"""Median time of scipy.linalg.solve_continuous_lyapunov (LAPACK dgees + dtrsyl, the
Bartels-Stewart method) on random stable matrices -(I + G G^T / n) + (S - S^T) / 2, one
BLAS thread. Prints "n milliseconds relative_residual" per line."""
import os
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
import time
import numpy as np
from scipy.linalg import solve_continuous_lyapunov

for n in (21, 100, 400):
    rng = np.random.default_rng(42)
    g = rng.standard_normal((n, n))
    s = rng.standard_normal((n, n))
    a = -np.eye(n) - g @ g.T / n + 0.5 * (s - s.T)
    q = np.eye(n)
    times = []
    start = time.perf_counter()
    while len(times) < 5 or (time.perf_counter() - start < 3 and len(times) < 2000):
        t = time.perf_counter()
        p = solve_continuous_lyapunov(a.T, -q)  # A^T P + P A = -Q
        times.append(time.perf_counter() - t)
    r = np.linalg.norm(a.T @ p + p @ a + q) / (2 * np.linalg.norm(a) * np.linalg.norm(p) + np.linalg.norm(q))
    print(n, "%.4f" % (1e3 * sorted(times)[len(times) // 2]), "%.2e" % r)
