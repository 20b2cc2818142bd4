//! A simulated worst case: the bang-bang input aligned with the impulse response.
//!
//! For `e' = A e + b u`, `|u| <= kappa`, the input `u(t) = kappa sign h_j(T - t)` drives
//! component `j` to `kappa int_0^T |h_j|` at time `T` (see [`crate::l1`]). This module
//! simulates it: exact ZOH steps `Phi = e^(A h)`, `Gamma = int_0^h e^(A s) b ds` (Taylor
//! series, `||A h||_1 <= 1/8`), the signs of `h_j` sampled at the step midpoints. The result
//! is a lower estimate of the exact worst case (the sampled switching times are up to `h/2`
//! off), which the tests compare against it.
//!
//! ```
//! use observer_design::bang_bang::aligned_bang_bang;
//! // h(t) = e^{-t}: the worst case kappa ||h||_1 = 1 is reached to within the step error
//! let a = faer::mat![[-1.0]];
//! let v = aligned_bang_bang(a.as_ref(), &[1.0], 0, 1.0, 40.0);
//! assert!(v <= 1.0 && v > 0.999);
//! ```

use faer::{Mat, MatRef};

/// `(e^(A h), int_0^h e^(A s) b ds)` by their Taylor series (30 terms for `||A h|| <= 1/8`).
fn zoh(a: MatRef<'_, f64>, b: &[f64], h: f64) -> (Mat<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut phi = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    // Gamma = sum_k A^k h^(k+1) / (k+1)! b
    let mut gamma_m = Mat::<f64>::identity(n, n) * faer::Scale(h);
    let mut gterm = gamma_m.clone();
    for k in 1..30 {
        term = &term * a * faer::Scale(h / k as f64);
        phi += &term;
        gterm = &gterm * a * faer::Scale(h / (k + 1) as f64);
        gamma_m += &gterm;
    }
    let gamma = (0..n)
        .map(|i| (0..n).map(|j| gamma_m[(i, j)] * b[j]).sum())
        .collect();
    (phi, gamma)
}

/// `|e_j(T)|` under the aligned bang-bang input of amplitude `kappa` over the horizon `T`
/// (in the time unit of `A`), from `e(0) = 0`.
pub fn aligned_bang_bang(a: MatRef<'_, f64>, b: &[f64], j: usize, kappa: f64, horizon: f64) -> f64 {
    aligned_bang_bang_all(a, b, kappa, horizon)[j]
}

/// [`aligned_bang_bang`] for every component `j` (each with its own aligned input), with
/// one ZOH and one impulse-response propagation shared by all.
pub fn aligned_bang_bang_all(a: MatRef<'_, f64>, b: &[f64], kappa: f64, horizon: f64) -> Vec<f64> {
    let n = a.nrows();
    let norm1 = (0..n)
        .map(|c| (0..n).map(|r| a[(r, c)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let steps = ((horizon * norm1 * 8.0).ceil() as usize).clamp(1, 4_000_000);
    let h = horizon / steps as f64;
    let (phi, gamma) = zoh(a, b, h);
    let (half, _) = zoh(a, b, 0.5 * h);
    // the impulse response at the midpoints t_k + h/2, all components: signs[k * n + j]
    let mut x = &half * Mat::from_fn(n, 1, |i, _| b[i]);
    let mut signs = Vec::with_capacity(steps * n);
    for _ in 0..steps {
        signs.extend((0..n).map(|j| x[(j, 0)].signum()));
        x = &phi * &x;
    }
    (0..n)
        .map(|j| {
            let mut s = Mat::<f64>::zeros(n, 1);
            for k in 0..steps {
                let u = kappa * signs[(steps - 1 - k) * n + j];
                s = &phi * &s + Mat::from_fn(n, 1, |i, _| gamma[i] * u);
            }
            s[(j, 0)].abs()
        })
        .collect()
}
