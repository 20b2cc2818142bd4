//! Exact zero-order-hold discretization of the stage observer and its discrete bounds.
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
//! Discrete bounds. `w[k] = int_0^T e^(N (T-s)) B_xi xi^(m)(t_k + s) ds`, so
//! `||w|| <= kappa sum_{k=1}^{n} T^k/k!` and `||v|| <= ||I - L_c C|| ||w|| =: v_max` for the
//! injected `v = (I - L_c C) w`. With `A_d^T P A_d - P = -Q`:
//! (solved in delta form, see [`crate::lyapunov::solve_stein_delta_blocks`]),
//! `V(e+) - V(e) < 0` whenever `||e|| > r_d = (b + sqrt(b^2 + lambda_min(Q) lambda_max(P)
//! v_max^2)) / lambda_min(Q)`, `b = ||A_d^T P|| v_max`, and the error ends in the level set of
//! radius `max(r_d, ||A_d|| r_d + v_max) sqrt(lambda_max(P)/lambda_min(P))`. The exact
//! worst case per component at the sample instants is
//! `kappa sum_i int_0^T |e_j^T A_d^i (I - L_c C) e^(N(T-s)) e_n| ds`, evaluated exactly
//! (polynomial pieces, see [`crate::l1`]).
//!
//! ```
//! use observer_design::{discrete::axis_discrete, poles::PoleSet};
//! let d = axis_discrete(&PoleSet::bandwidth(3, 100.0).unwrap(), 1e-3).unwrap();
//! let z = (-0.1f64).exp();
//! assert!((d.poles_z[0].re - z).abs() < 1e-15);
//! ```

use crate::bound::{extreme_eigenvalues, spectral_norm, BoundError, SolverReport};
use crate::lyapunov::{solve_stein_delta_blocks, LyapunovError};
use crate::poles::{PoleError, PoleSet};
use faer::Mat;
use serde::{Deserialize, Serialize};

/// Errors of the discretization.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DiscretizeError {
    /// The gains: a bad sample time, unusable mapped poles, a placement failure
    /// ([`observer_core::discrete::DiscretizeError`]).
    #[error(transparent)]
    Gains(#[from] observer_core::discrete::DiscretizeError),
    /// Stein solver failure.
    #[error(transparent)]
    Stein(#[from] LyapunovError),
    /// Bound failure.
    #[error(transparent)]
    Bound(#[from] BoundError),
    /// The exact worst case did not converge.
    #[error("the discrete worst-case sum did not converge within {steps} samples and blocks")]
    TooSlow {
        /// samples and blocks summed
        steps: usize,
    },
    /// The doubled powers of the sampled error map do not contract within `2^40` samples (or
    /// overflow first): the worst case cannot be bounded.
    #[error("the sampled error map's powers do not contract within 2^40 samples: the discrete worst case cannot be bounded (alpha T too small)")]
    NotContracting,
}

impl From<PoleError> for DiscretizeError {
    fn from(e: PoleError) -> Self {
        Self::Gains(e.into())
    }
}

/// `Phi = e^(N T)` of an integrator chain of dimension `n`.
pub fn chain_phi(n: usize, t: f64) -> Mat<f64> {
    let coef = observer_core::discrete::chain_phi_coefficients(n, t);
    Mat::from_fn(n, n, |i, j| if j >= i { coef[j - i] } else { 0.0 })
}

pub use observer_core::discrete::{z_poles, AxisDiscrete, DiscretizeError as GainsError};

/// Discrete current-observer gains of one axis (see module docs; the computation is
/// [`observer_core::discrete::axis_discrete`], shared with the derive).
pub fn axis_discrete(poles: &PoleSet, t: f64) -> Result<AxisDiscrete, DiscretizeError> {
    Ok(observer_core::discrete::axis_discrete(poles, t)?)
}

/// The discrete counterparts of bound (9) for the whole observer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscreteBound {
    /// `lambda_max(P)` of `A_d^T P A_d - P = -Q`.
    pub lambda_max_p: f64,
    /// `lambda_min(P)`.
    pub lambda_min_p: f64,
    /// `lambda_min(Q)`.
    pub lambda_min_q: f64,
    /// Largest pole modulus `max |z_i|`.
    pub spectral_radius: f64,
    /// Bound on the injected disturbance per sample, `v_max`.
    pub v_max: f64,
    /// `r_d`: outside this ball `V` decreases at every sample (`null` in files when beyond
    /// `f64`, see [`crate::overflow`]).
    #[serde(with = "crate::overflow", default = "crate::overflow::beyond")]
    pub radius_lyapunov: f64,
    /// The proven ultimate radius at the sample instants (`null` in files when beyond
    /// `f64`, see [`crate::overflow`]).
    #[serde(with = "crate::overflow", default = "crate::overflow::beyond")]
    pub radius_ultimate: f64,
    /// `log10` of the proven radius, finite even when the radius is beyond `f64`.
    #[serde(default)]
    pub radius_ultimate_log10: f64,
    /// Exact worst case per axis and component at the sample instants.
    pub component_worst_case: Vec<Vec<f64>>,
    /// Quality of the Stein solve.
    pub stein: SolverReport,
}

/// Per-axis data the discrete bound needs.
pub struct AxisInput<'a> {
    /// Continuous poles of the axis.
    pub poles: &'a PoleSet,
    /// Discrete design of the axis.
    pub discrete: &'a AxisDiscrete,
}

/// Computes [`DiscreteBound`] for axes sharing the sample time `t`, with `Q` in the paper's
/// state ordering (block `k` holds `eta_{k+1}` of all axes).
pub fn discrete_bound(
    axes: &[AxisInput<'_>],
    t: f64,
    q: faer::MatRef<'_, f64>,
    kappa: f64,
) -> Result<DiscreteBound, DiscretizeError> {
    let na = axes.len();
    let n = axes[0].poles.len();
    let dim = na * n;
    let phi = chain_phi(n, t);
    // Per-axis A_d = (I - L_c C) Phi; Q is permuted from the paper ordering to axis blocks.
    // Delta blocks D_a = A_d - I = (Phi - I) - L_c e_1^T Phi, formed without cancellation.
    let deltas: Vec<Mat<f64>> = axes
        .iter()
        .map(|ax| {
            let lc = &ax.discrete.gains;
            Mat::from_fn(n, n, |i, j| {
                (if j > i { phi[(i, j)] } else { 0.0 }) - lc[i] * phi[(0, j)]
            })
        })
        .collect();
    let q_blocks = crate::model::paper_to_axis_blocks(q, na, n);
    let delta_refs: Vec<_> = deltas.iter().map(|b| b.as_ref()).collect();
    let sol = solve_stein_delta_blocks(&delta_refs, q_blocks.as_ref())?;
    let mut a_d = crate::model::block_diag(&delta_refs);
    for i in 0..dim {
        a_d[(i, i)] += 1.0;
    }
    let mut m_full = Mat::<f64>::identity(dim, dim);
    for (a, ax) in axes.iter().enumerate() {
        for i in 0..n {
            m_full[(a * n + i, a * n)] -= ax.discrete.gains[i];
        }
    }
    let q_eig = crate::dense::sym_eigenvalues(q).ok_or(BoundError::Eigen)?;
    let lambda_min_q = q_eig[0];
    if !(lambda_min_q > 0.0) {
        return Err(BoundError::QNotPositive {
            lambda_min: lambda_min_q,
        }
        .into());
    }
    let (lambda_min_p, lambda_max_p) = extreme_eigenvalues(sol.p.as_ref())?;
    if !(lambda_min_p > 0.0) {
        return Err(BoundError::PNotPositive {
            lambda_min: lambda_min_p,
        }
        .into());
    }
    let mut w_sum = 0.0;
    let mut term = 1.0;
    for k in 1..=n {
        term *= t / k as f64;
        w_sum += term;
    }
    let v_max = spectral_norm(m_full.as_ref()) * kappa * w_sum;
    let atp = a_d.transpose() * &sol.p;
    let b = spectral_norm(atp.as_ref()) * v_max;
    // (b + sqrt(b^2 + lambda_min(Q) lambda_max(P) v_max^2)) / lambda_min(Q), with the
    // square root taken as a hypot: b^2 alone overflows f64 at high order and bandwidth
    let r_d = (b + b.hypot(lambda_min_q.sqrt() * lambda_max_p.sqrt() * v_max)) / lambda_min_q;
    let reach = spectral_norm(a_d.as_ref()) * r_d + v_max;
    let radius_ultimate = r_d.max(reach) * (lambda_max_p / lambda_min_p).sqrt();
    // the same in decimal logarithms, finite when the products overflow: with
    // c = sqrt(lambda_min(Q) lambda_max(P)) v_max and m = max(log b, log c),
    // log r_d = m + log(b' + hypot(b', c')) - log lambda_min(Q), b' = b / 10^m, c' = c / 10^m
    let log_b = spectral_norm(atp.as_ref()).log10() + v_max.log10();
    let log_c = 0.5 * (lambda_min_q.log10() + lambda_max_p.log10()) + v_max.log10();
    let top = log_b.max(log_c);
    let (bs, cs) = (10f64.powf(log_b - top), 10f64.powf(log_c - top));
    let log_r_d = top + (bs + bs.hypot(cs)).log10() - lambda_min_q.log10();
    // reach / r_d = ||A_d|| + v_max / r_d
    let reach_factor = spectral_norm(a_d.as_ref()) + 10f64.powf(v_max.log10() - log_r_d);
    let radius_ultimate_log10 = log_r_d
        + reach_factor.max(1.0).log10()
        + 0.5 * (lambda_max_p.log10() - lambda_min_p.log10());
    let spectral_radius = axes
        .iter()
        .flat_map(|a| a.discrete.poles_z.iter().map(|z| z.norm()))
        .fold(0.0, f64::max);
    let mut component_worst_case: Vec<Vec<f64>> = Vec::with_capacity(na);
    for (a, ax) in axes.iter().enumerate() {
        match (0..a).find(|&b| axes[b].discrete.gains == ax.discrete.gains) {
            Some(prev) => {
                let w = component_worst_case[prev].clone();
                component_worst_case.push(w);
            }
            None => component_worst_case.push(axis_worst_case(&ax.discrete.gains, t, kappa)?),
        }
    }
    Ok(DiscreteBound {
        lambda_max_p,
        lambda_min_p,
        lambda_min_q,
        spectral_radius,
        v_max,
        radius_lyapunov: r_d,
        radius_ultimate,
        radius_ultimate_log10,
        component_worst_case,
        stein: SolverReport::from(&sol),
    })
}

/// The scaled error map `A_d` and injection `M = I - L_c C` of one axis in the coordinates
/// `x_i T^(i-1)` (with the powers `T^i`): the inputs of [`crate::sampled_l1`].
pub fn scaled_error_maps(gains: &[f64], t: f64) -> (Mat<f64>, Mat<f64>, Vec<f64>) {
    let n = gains.len();
    let mut tp = vec![1.0; n];
    for i in 1..n {
        tp[i] = tp[i - 1] * t;
    }
    let lc: Vec<f64> = (0..n).map(|i| gains[i] * tp[i]).collect();
    let phi = chain_phi(n, 1.0);
    let a_d = Mat::from_fn(n, n, |i, j| phi[(i, j)] - lc[i] * phi[(0, j)]);
    let m = Mat::from_fn(n, n, |i, j| {
        (if i == j { 1.0 } else { 0.0 }) - if j == 0 { lc[i] } else { 0.0 }
    });
    (a_d, m, tp)
}

/// Exact worst case at the sample instants, one axis, computed in the scaled coordinates
/// `x_i T^(i-1)` and mapped back.
pub fn axis_worst_case(gains: &[f64], t: f64, kappa: f64) -> Result<Vec<f64>, DiscretizeError> {
    let n = gains.len();
    let (a_d, m, tp) = scaled_error_maps(gains, t);
    let acc =
        crate::sampled_l1::sampled_worst_case(a_d.as_ref(), m.as_ref()).map_err(|e| match e {
            crate::sampled_l1::SampledL1Error::TooSlow { steps } => {
                DiscretizeError::TooSlow { steps }
            }
            crate::sampled_l1::SampledL1Error::NotStable => DiscretizeError::NotContracting,
        })?;
    let scale = kappa * tp[n - 1] * t;
    Ok((0..n).map(|j| acc[j] * scale / tp[j]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::placement::{char_poly, poly_rel_error};
    use crate::poles::poly_mul;

    #[test]
    fn discrete_poles_are_placed_at_fast_sampling() {
        // Compare the delta-form polynomial of (A_d - I)/h, coefficient by coefficient: near
        // z = 1 that is the form in which accuracy decides stability.
        for &(w, t) in &[
            (10.0, 1e-4),
            (300.0, 1e-4),
            (1e4, 1e-4),
            (50.0, 1e-3),
            (1e5, 1e-4),
        ] {
            let n = 7;
            let poles = PoleSet::bandwidth(n, w).unwrap();
            let d = axis_discrete(&poles, t).unwrap();
            let phi = chain_phi(n, t);
            let h = (w * t).min(1.0);
            let mut sc = vec![1.0; n]; // T^i h^-i
            for i in 1..n {
                sc[i] = sc[i - 1] * t / h;
            }
            let delta = Mat::from_fn(n, n, |i, j| {
                ((if j > i { phi[(i, j)] } else { 0.0 }) - d.gains[i] * phi[(0, j)]) * sc[i]
                    / sc[j]
                    / h
            });
            let dz = (-w * t).exp_m1() / h;
            let mut target = vec![1.0];
            for _ in 0..n {
                target = poly_mul(&target, &[1.0, -dz]);
            }
            let got = char_poly(delta.as_ref());
            let err = poly_rel_error(&got, &target);
            assert!(err < 1e-9, "w={w} t={t}: {err:e}");
        }
    }
}
