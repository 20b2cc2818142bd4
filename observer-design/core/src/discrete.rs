//! Exact zero-order-hold discretization of the integrator chain and the current observer's
//! gains.
//!
//! ZOH of the chain is exact: `Phi = e^(N T)` is upper-triangular Toeplitz with entries
//! `T^k / k!`, and the input column is `Gamma = beta (T^2/2, T, 0, ...)`. Observer poles map
//! as `z = e^(s T)`.
//!
//! Current-observer form (the standard of discrete ADRC; the order is part of the contract):
//!
//! ```text
//! correct:  eta^[k]   = eta-[k] + L_c (y[k] - C eta-[k])      (y[k] measured at t_k)
//! control:  u[k]      computed from eta^[k]
//! predict:  eta-[k+1] = Phi eta^[k] + Gamma u[k]              (u[k] the *applied* input)
//! ```
//!
//! The estimation error obeys `e[k+1] = (I - L_c C) Phi e[k] + (I - L_c C) w[k]`, so with the
//! predictor gain `L_p = Phi L_c` the poles are `eig(Phi - L_p C)`. `L_p` is placed on the
//! delta form `(Phi - I) - L_p C` with poles `z_i - 1` (computed with `expm1`), in the scaled
//! coordinates `x_i T^(i-1) h^-(i-1)` and divided by `h = min(w T, 1)` (`w` the largest pole
//! modulus): there `(Phi - I)/h` has entries `h^(k-1)/k!` and the poles are of order one, so
//! fast sampling (`z -> 1`) loses no digits. Then `L_c = Phi^-1 L_p`.
//!
//! ```
//! use observer_core::{discrete::axis_discrete, poles::PoleSet};
//! let d = axis_discrete(&PoleSet::bandwidth(3, 100.0).unwrap(), 1e-3).unwrap();
//! let z = (-0.1f64).exp();
//! assert!((d.poles_z[0].re - z).abs() < 1e-15);
//! ```

use crate::dense::Square;
use crate::placement::{single_output, PlacementError};
use crate::poles::{PoleError, PoleSet};
use num_complex::Complex64;

/// Errors of the discretization.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DiscretizeError {
    /// Bad sample time.
    #[error("sample time {value} must be a finite number > 0 (seconds)")]
    SampleTime {
        /// bad value
        value: f64,
    },
    /// The mapped poles are unusable (only possible for extreme `s T`).
    #[error("discrete poles: {0}")]
    Poles(#[from] PoleError),
    /// Placement failure.
    #[error(transparent)]
    Placement(#[from] PlacementError),
}

/// `T^k / k!` for `k = 0..n`: the entries of `Phi = e^(N T)` on its superdiagonals.
pub fn chain_phi_coefficients(n: usize, t: f64) -> Vec<f64> {
    let mut coef = vec![1.0; n];
    for k in 1..n {
        coef[k] = coef[k - 1] * t / k as f64;
    }
    coef
}

/// `Phi = e^(N T)` of an integrator chain of dimension `n`, as rows.
pub fn chain_phi_rows(n: usize, t: f64) -> Vec<Vec<f64>> {
    let coef = chain_phi_coefficients(n, t);
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| if j >= i { coef[j - i] } else { 0.0 })
                .collect()
        })
        .collect()
}

/// The ZOH input column `Gamma = beta (T^2/2, T, 0, ...)` of one axis with `n` states.
pub fn zoh_gamma(beta: f64, n: usize, t: f64) -> Vec<f64> {
    let mut g = vec![0.0; n];
    g[0] = beta * t * t / 2.0;
    g[1] = beta * t;
    g
}

/// `z = e^(s T)` for every pole.
pub fn z_poles(poles: &PoleSet, t: f64) -> Vec<Complex64> {
    poles.as_slice().iter().map(|s| (s * t).exp()).collect()
}

/// `z - 1 = e^(sT) - 1` without cancellation.
fn delta_pole(s: Complex64, t: f64) -> Complex64 {
    let (a, b) = (s.re * t, s.im * t);
    let half = (0.5 * b).sin();
    Complex64::new(a.exp_m1() * b.cos() - 2.0 * half * half, a.exp() * b.sin())
}

/// Discrete gains of one axis.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisDiscrete {
    /// Current-observer gain `L_c` (physical coordinates).
    pub gains: Vec<f64>,
    /// Predictor gain `L_p = Phi L_c`.
    pub predictor_gains: Vec<f64>,
    /// Discrete poles `z = e^(sT)`.
    pub poles_z: Vec<Complex64>,
}

/// Discrete current-observer gains of one axis (see module docs).
pub fn axis_discrete(poles: &PoleSet, t: f64) -> Result<AxisDiscrete, DiscretizeError> {
    if !(t.is_finite() && t > 0.0) {
        return Err(DiscretizeError::SampleTime { value: t });
    }
    let n = poles.len();
    let deltas = PoleSet::new(poles.as_slice().iter().map(|&s| delta_pole(s, t)).collect())?;
    // Delta form in the coordinates x_i T^(i-1) h^-(i-1), divided by h = min(w T, 1):
    // M = (e^(hN) - I) / h with entries h^(k-1) / k! on the k-th superdiagonal, poles
    // (z_i - 1) / h of order one, so every coefficient of the delta polynomial keeps its
    // relative accuracy even when z_i -> 1.
    let h = (poles.max_modulus() * t).min(1.0);
    let deltas = PoleSet::new(deltas.as_slice().iter().map(|d| d / h).collect())?;
    let mut fact = vec![1.0; n + 1];
    for k in 1..=n {
        fact[k] = fact[k - 1] * k as f64;
    }
    let m = Square::from_fn(n, |i, j| {
        if j > i {
            h.powi((j - i - 1) as i32) / fact[j - i]
        } else {
            0.0
        }
    });
    let mut e1 = vec![0.0; n];
    e1[0] = 1.0;
    let l_m = single_output(&m, &e1, deltas.as_slice())?;
    let mut hp = h;
    let lp_bar: Vec<f64> = l_m
        .iter()
        .map(|l| {
            let v = l * hp;
            hp *= h;
            v
        })
        .collect();
    // Phi_bar^-1 = e^{-N}: entries (-1)^k / k!
    let inv = chain_phi_coefficients(n, -1.0);
    let lc_bar: Vec<f64> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (if j >= i { inv[j - i] } else { 0.0 }) * lp_bar[j])
                .sum()
        })
        .collect();
    let mut tpow = 1.0;
    let mut gains = vec![0.0; n];
    let mut predictor_gains = vec![0.0; n];
    for i in 0..n {
        gains[i] = lc_bar[i] / tpow;
        predictor_gains[i] = lp_bar[i] / tpow;
        tpow *= t;
    }
    Ok(AxisDiscrete {
        gains,
        predictor_gains,
        poles_z: z_poles(poles, t),
    })
}

/// [`axis_discrete`] for every axis; axes with the same poles share the computation.
pub fn axes_discrete(poles: &[PoleSet], t: f64) -> Result<Vec<AxisDiscrete>, DiscretizeError> {
    let mut out: Vec<AxisDiscrete> = Vec::with_capacity(poles.len());
    for (a, p) in poles.iter().enumerate() {
        match (0..a).find(|&b| poles[b] == *p) {
            Some(prev) => {
                let d = out[prev].clone();
                out.push(d);
            }
            None => out.push(axis_discrete(p, t)?),
        }
    }
    Ok(out)
}
