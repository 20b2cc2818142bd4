"""The paper's observer from Python, and where scipy and python-control go wrong.

1. the paper's GESO (m = 5, poles at -300 rad/s, 10 kHz) with its gains and bounds;
2. the order-15 integrator chain with poles -1..-15: the observer gains from geso against
   scipy.signal.place_poles, checked against the exact integer coefficients;
3. the Lyapunov equation of the error matrix at w_o = 1e4 (entries from 1 to 1e28):
   geso.lyap, scipy and python-control against a reference by a second method;
4. the closed loop of the paper's scenario, GESO and PD+FF, and a figure of their tracking
   errors (tracking_error.png) when matplotlib is installed.

Run: python python/examples/compare_scipy.py [--no-plot]
"""

import sys

import numpy as np

import geso


def main(plot: bool) -> None:
    paper = geso.design(order=5, axes=3, bandwidth=300.0, input_gain=[0.125, 0.125, 10.0], sample_time=1e-4)
    print(paper)
    print("gains of y:", paper.gains[1])
    print("current-observer gains of y:", paper.discrete.gains[1])
    print("exact worst case of the disturbance estimate (kappa_m = 1):", paper.bound["component_worst_case"][1][2])

    # 2. the order-15 integrator chain with poles -1..-15: the exact gains are the integer
    # coefficients of (s + 1)(s + 2)...(s + 15), all below 2^53
    n = 15
    exact = np.poly(-np.arange(1.0, n + 1))[1:]
    a = np.diag(np.ones(n - 1), 1)
    c = np.zeros((1, n))
    c[0, 0] = 1.0
    ours = geso.place(a, c, list(-np.arange(1.0, n + 1))).ravel()
    print(f"geso place: largest relative gain error {np.abs(ours / exact - 1).max():.1e}")
    try:
        from scipy.signal import place_poles

        k = place_poles(a.T, c.T, -np.arange(1.0, n + 1)).gain_matrix.ravel()
        print(f"scipy place_poles: largest relative gain error {np.abs(k / exact - 1).max():.1e}")
    except ImportError:
        print("scipy not installed: skipping its place_poles")

    # 3. Lyapunov at high bandwidth: A^T P + P A = -I for the error matrix A at w_o = 1e4.
    # A reference by a second method: A = w D A_1 D^-1 with D = diag(w^k) and A_1 the
    # w_o = 1 matrix, so D P D = sum_k w^(2k-1) X_k with A_1^T X_k + X_k A_1 = -e_k e_k^T,
    # each well conditioned. Errors are measured in those coordinates, entry (i, j)
    # relative to sqrt(X_ii X_jj).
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

    def scaled_error(p):
        return (np.abs(dd @ p @ dd - x_ref) / scale).max()

    p = geso.lyap(e.T, np.eye(n))
    print(f"geso lyap: error {scaled_error(p):.1e} against the scaled reference")
    try:
        import warnings

        from scipy.linalg import solve_continuous_lyapunov

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ps = solve_continuous_lyapunov(e.T, -np.eye(n))
        print(f"scipy solve_continuous_lyapunov: error {scaled_error(ps):.1e} against the scaled reference")
    except ImportError:
        print("scipy not installed: skipping its Lyapunov solver")
    try:
        import warnings

        import control

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pc = control.lyap(e.T, np.eye(n))
        print(f"python-control lyap: error {scaled_error(pc):.1e} against the scaled reference")
    except ImportError:
        print("python-control not installed: skipping its lyap")

    # 4. the closed loop: the paper's scenario with the GESO and with PD+FF
    runs = {c: geso.simulate(scenario="paper", controller=c) for c in ("geso", "pdff")}
    for c, (summary, _) in runs.items():
        print(f"{c}: RMS tracking error of y {summary['y']['rms_error']:.3e} m ({summary['status']})")
    if plot:
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib not installed: no figure")
            return
        fig, axes = plt.subplots(2, 1, sharex=True)
        for ax, (c, (_, trace)) in zip(axes, runs.items()):
            ax.plot(trace["t"], trace["q_y"] - trace["q_ref_y"], label=c)
            ax.set_ylabel("e_y (m)")
            ax.legend()
        axes[-1].set_xlabel("t (s)")
        fig.savefig("tracking_error.png", dpi=120)
        print("wrote tracking_error.png")


if __name__ == "__main__":
    main(plot="--no-plot" not in sys.argv)
