//! Fixed-step classical Runge-Kutta (RK4) over a fixed-size state, with an integer number of
//! substeps per controller sample and the input held (ZOH). The substep count is an integer
//! given by the caller, never derived from a float ratio, so every sample takes exactly the
//! same steps. No allocation per step.
//!
//! ```
//! use nalgebra::SVector;
//! use stage_model::integrator::rk4;
//! // x' = -x over one unit of time in 100 steps: e^-1 to 1e-10.
//! let mut x = SVector::<f64, 1>::new(1.0);
//! rk4(|_, x| -x, 0.0, &mut x, 1.0, 100);
//! assert!((x[0] - (-1.0f64).exp()).abs() < 1e-10);
//! ```

use nalgebra::SVector;

/// Advances `x` from `t0` over `span` in `steps` equal RK4 steps of `f(t, x)`; returns the
/// final time.
pub fn rk4<const N: usize>(
    f: impl Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t0: f64,
    x: &mut SVector<f64, N>,
    span: f64,
    steps: u32,
) -> f64 {
    let steps = steps.max(1);
    let h = span / steps as f64;
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        let k1 = f(t, x);
        let k2 = f(t + 0.5 * h, &(*x + k1 * (0.5 * h)));
        let k3 = f(t + 0.5 * h, &(*x + k2 * (0.5 * h)));
        let k4 = f(t + h, &(*x + k3 * h));
        *x += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
    }
    t0 + span
}
