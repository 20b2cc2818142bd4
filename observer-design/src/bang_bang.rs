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

/// The most ZOH steps a simulation takes: it bounds the cost (`n` simulations of
/// `MAX_STEPS` steps of `n^2` operations) and the memory (`n MAX_STEPS` signs) whatever the
/// spread of `A`'s modes.
pub const MAX_STEPS: usize = 200_000;

/// `(e^(A h), int_0^h e^(A s) b ds)`: Taylor series (30 terms) on `h / 2^k` with
/// `||A h / 2^k||_1 <= 1/8`, then `k` doublings `Phi(2h) = Phi(h)^2`,
/// `Gamma(2h) = (Phi(h) + I) Gamma(h)`.
fn zoh(a: MatRef<'_, f64>, b: &[f64], h: f64) -> (Mat<f64>, Vec<f64>) {
    let n = a.nrows();
    let norm1 = (0..n)
        .map(|c| (0..n).map(|r| a[(r, c)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut doublings = 0;
    let mut hs = h;
    while norm1 * hs > 0.125 && doublings < 60 {
        hs *= 0.5;
        doublings += 1;
    }
    let mut phi = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    // Gamma = sum_k A^k h^(k+1) / (k+1)! b
    let mut gamma_m = Mat::<f64>::identity(n, n) * faer::Scale(hs);
    let mut gterm = gamma_m.clone();
    for k in 1..30 {
        term = &term * a * faer::Scale(hs / k as f64);
        phi += &term;
        gterm = &gterm * a * faer::Scale(hs / (k + 1) as f64);
        gamma_m += &gterm;
    }
    let mut gamma = Mat::from_fn(n, 1, |i, _| (0..n).map(|j| gamma_m[(i, j)] * b[j]).sum());
    for _ in 0..doublings {
        gamma = &phi * &gamma + &gamma;
        phi = &phi * &phi;
    }
    (phi, (0..n).map(|i| gamma[(i, 0)]).collect())
}

/// `y = M x` for a row-major `n x n` matrix `m`.
fn mat_vec(m: &[f64], x: &[f64], y: &mut [f64]) {
    for (yr, row) in y.iter_mut().zip(m.chunks_exact(x.len())) {
        *yr = row.iter().zip(x).map(|(a, b)| a * b).sum();
    }
}

/// `|e_j(T)|` under the aligned bang-bang input of amplitude `kappa` over the horizon `T`
/// (in the time unit of `A`), from `e(0) = 0`.
pub fn aligned_bang_bang(a: MatRef<'_, f64>, b: &[f64], j: usize, kappa: f64, horizon: f64) -> f64 {
    aligned_bang_bang_all(a, b, kappa, horizon)[j]
}

/// [`aligned_bang_bang`] for every component `j` (each with its own aligned input), with
/// one ZOH and one impulse-response propagation shared by all. The step is
/// `h = horizon / N` with `N = min(8 ||A||_1 horizon, MAX_STEPS)`.
pub fn aligned_bang_bang_all(a: MatRef<'_, f64>, b: &[f64], kappa: f64, horizon: f64) -> Vec<f64> {
    let n = a.nrows();
    let norm1 = (0..n)
        .map(|c| (0..n).map(|r| a[(r, c)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let want = horizon * norm1 * 8.0;
    let steps = if want.is_finite() {
        (want.ceil() as usize).clamp(1, MAX_STEPS)
    } else {
        MAX_STEPS
    };
    let h = horizon / steps as f64;
    let (phi, gamma) = zoh(a, b, h);
    let (half, _) = zoh(a, b, 0.5 * h);
    let phi_rm: Vec<f64> = (0..n * n).map(|k| phi[(k / n, k % n)]).collect();
    // the impulse response at the midpoints t_k + h/2, all components: signs[k * n + j]
    let mut x: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| half[(i, j)] * b[j]).sum())
        .collect();
    let mut next = vec![0.0; n];
    let mut signs: Vec<i8> = Vec::with_capacity(steps * n);
    for _ in 0..steps {
        signs.extend(x.iter().map(|v| v.signum() as i8));
        mat_vec(&phi_rm, &x, &mut next);
        std::mem::swap(&mut x, &mut next);
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        crate::l1::flush_negligible(&mut x, norm);
    }
    (0..n)
        .map(|j| {
            let mut s = vec![0.0; n];
            for k in 0..steps {
                let u = kappa * f64::from(signs[(steps - 1 - k) * n + j]);
                mat_vec(&phi_rm, &s, &mut next);
                for ((si, ni), g) in s.iter_mut().zip(&next).zip(&gamma) {
                    *si = ni + g * u;
                }
            }
            s[j].abs()
        })
        .collect()
}
