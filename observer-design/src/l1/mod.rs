//! Exact worst-case error per component: the L1 norm of an impulse response.
//!
//! For `e' = A e + b u` with `|u(t)| <= kappa`, the largest value component `j` can reach from
//! `e(0) = 0` is `kappa * ||h_j||_1` with `h_j(t) = e_j^T e^(A t) b`: the bound is attained by
//! the bang-bang input `u(t) = kappa sign h_j(T - t)` as `T -> infinity`. So
//! `kappa ||h_j||_1` is the tight answer to "how large can this estimation error get?", and a
//! value below it would be optimistic: every value returned here is an **upper bound** of
//! `||h_j||_1`, above it by at most the stated relative accuracy.
//!
//! Computation (module `system`). `A` is balanced (exact power-of-two similarity) and time is
//! cut into steps `Delta` with `||A||_1 Delta <= 1`. On each step every `h_j` is a power
//! series in the local time, truncated after 18 terms (the remainder below `e / 19!` of the
//! state), and `int |h_j|` over the step is bounded from above by [`abs_poly_integral`]:
//! every sign change is bracketed and its bracket's effect added, so no short lobe between
//! two sample points can be lost. The integration stops when a rigorous tail bound is below
//! `1e-13` of the accumulated value: with `K` such that `||e^(A K Delta)||_1 <= q <= 1/2`
//! (repeated squaring) and `G = prod max(1, ||e^(A 2^b Delta)||_1)`, the rest is at most
//! `e Delta K G ||x(t)||_1 / (1 - q)`, and it is added to the value.
//!
//! Two time scales (module `split`): when the decay rates fall into groups far apart (a slow
//! pole beside fast ones, a lightly damped pair beside a slow real pole), steps sized for the
//! fast group would have to last as long as the slow one. The slow invariant subspace is
//! split off by the spectral projector; once the fast part's rigorous bound (the same tail
//! bound on `e^(A t) (I - P)`) is below `1e-13` of the value, the integration goes on with the
//! slow system alone, at its own step size, and the fast part's bound is added. The spread-1e6
//! chain `-1, -1e6, -1e6` matches its closed form to 1e-12.
//!
//! The reported `relative_accuracy` is the added bounds over the value, plus a rounding
//! allowance of `64 eps sqrt(steps)` and the splits' residuals. The tests hold it against
//! closed forms and against an independent computation (the responses' residues, integrated
//! between their sign changes by Gauss-Legendre quadrature) on random lightly damped and
//! wide-spread pole sets: the value is never below the reference by more than it.
//!
//! ```
//! use observer_design::l1::impulse_l1;
//! // h(t) = e^{-2t}: ||h||_1 = 1/2.
//! let a = faer::mat![[-2.0]];
//! let r = impulse_l1(a.as_ref(), &[1.0]).unwrap();
//! assert!((r.values[0] - 0.5).abs() < 1e-13);
//! ```

mod poly;
mod split;
mod system;

pub use poly::abs_poly_integral;

use faer::{Mat, MatRef};

/// Finds `K = 2^p` with `||E^K||_F <= 1/2` by repeated squaring; returns `(K, ||E^K||_F)`,
/// or `None` if no power up to `2^40` contracts (E is not stable).
pub fn contraction(e: MatRef<'_, f64>) -> Option<(usize, f64)> {
    let mut p = e.to_owned();
    let mut k = 1usize;
    for _ in 0..=40 {
        let nrm = p.norm_l2();
        if !nrm.is_finite() {
            return None;
        }
        if nrm <= 0.5 {
            return Some((k, nrm));
        }
        p = &p * &p;
        k *= 2;
    }
    None
}

/// Errors of the L1 computation.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum L1Error {
    /// `A` is not stable.
    #[error("impulse-response norm needs a Hurwitz matrix: the response does not contract")]
    NotStable,
    /// A pole pair oscillates for so long that resolving its sign changes would exceed the
    /// step budget (found before any step is taken).
    #[error("a lightly damped pole pair oscillates through about {periods:.1e} periods before it is negligible beside the slowest mode: resolving its sign changes takes about {steps:.1e} steps, more than the budget of 4e6 (damp the pair more, or move the slowest pole closer to its decay rate)")]
    Oscillation {
        /// the pair's periods while it lives (scale-free: lifetime times frequency / 2 pi)
        periods: f64,
        /// the steps its sign changes need (at least)
        steps: f64,
    },
    /// The response did not decay within the step budget.
    #[error("the impulse response did not decay within {steps} steps (decay too slow relative to the fastest mode)")]
    TooSlow {
        /// steps taken
        steps: usize,
    },
}

/// L1 norms of the impulse responses to every state component, with their accuracy.
#[derive(Clone, Debug, PartialEq)]
pub struct L1Norms {
    /// An upper bound of `||e_j^T e^(At) b||_1` for every `j`.
    pub values: Vec<f64>,
    /// Bound on the relative error of every value: `values[j] (1 - relative_accuracy)` is
    /// below the norm.
    pub relative_accuracy: f64,
}

/// The pre-check's budget of steps (see [`check_oscillation`]).
const MAX_STEPS: usize = 4_000_000;
/// The steps the integration may take in all: the pre-check counts the least a lightly
/// damped pair needs (`4 omega / pi` per unit time), the steps take up to `||A||_1`.
const STEP_BUDGET: usize = 4 * MAX_STEPS;

/// Sets to zero the entries of `x` below `1e-200 ||x||`: fast modes that have decayed that
/// far change no digit of the result (a stable response grows by a bounded transient factor
/// at most), and left alone they sink into subnormal numbers, on which every multiplication
/// costs about a hundred times more.
pub(crate) fn flush_negligible(x: &mut [f64], norm: f64) {
    let tiny = 1e-200 * norm;
    for v in x.iter_mut() {
        if v.abs() < tiny {
            *v = 0.0;
        }
    }
}

/// Upper bounds of the L1 norms of `h_j(t) = e_j^T e^(At) b` for all `j` (see module docs).
pub fn impulse_l1(a: MatRef<'_, f64>, b: &[f64]) -> Result<L1Norms, L1Error> {
    let n = a.nrows();
    let bal = crate::dense::balance(a);
    check_oscillation(bal.matrix.as_ref())?;
    let identity = Mat::<f64>::identity(n, n);
    let part = system::integrate(a, identity.as_ref(), b, STEP_BUDGET).map_err(|e| match e {
        L1Error::TooSlow { .. } => L1Error::TooSlow { steps: STEP_BUDGET },
        other => other,
    })?;
    let added = (0..n)
        .map(|j| {
            if part.values[j] > 0.0 {
                part.slack[j] / part.values[j]
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max);
    Ok(L1Norms {
        values: part.values,
        relative_accuracy: added + part.relative,
    })
}

/// Refuses, before any step, a response whose oscillation outlasts the step budget: the
/// steps stay below `1 / |lambda|` while a mode of imaginary part `omega` lives (until it
/// is `e^-70` below the slowest mode, or until the slowest mode itself has decayed by
/// `e^-35`, where the integration ends), so such a mode needs at least
/// `lifetime 4 omega / pi` steps. More than [`MAX_STEPS`] is [`L1Error::Oscillation`] at
/// once, where the integration would fail after seconds.
fn check_oscillation(m: MatRef<'_, f64>) -> Result<(), L1Error> {
    let Ok(eig) = m.eigenvalues() else {
        return Err(L1Error::NotStable);
    };
    let sigma_max = eig.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    if !(sigma_max < 0.0) {
        return Err(L1Error::NotStable);
    }
    let end = 35.0 / -sigma_max;
    for z in &eig {
        let omega = z.im.abs();
        if omega == 0.0 {
            continue;
        }
        let gap = sigma_max - z.re;
        let lifetime = if gap > 0.0 {
            (70.0 / gap).min(end)
        } else {
            end
        };
        let steps = lifetime * 4.0 * omega / std::f64::consts::PI;
        if steps > MAX_STEPS as f64 {
            return Err(L1Error::Oscillation {
                periods: lifetime * omega / std::f64::consts::TAU,
                steps,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn abs_integral_of_a_line_through_a_root() {
        // |2s - 1| over [0, 1] = 1/2
        assert!((abs_poly_integral(&[-1.0, 2.0]) - 0.5).abs() < 1e-15);
        // |s^2 - 1/4|: 2 * (1/4*1/2 - 1/24) + ...
        let exact = {
            // int_0^{1/2} (1/4 - s^2) + int_{1/2}^1 (s^2 - 1/4)
            (0.125 - 1.0 / 24.0) + ((1.0 / 3.0 - 0.25) - (1.0 / 24.0 - 0.125))
        };
        assert!((abs_poly_integral(&[-0.25, 0.0, 1.0]) - exact).abs() < 1e-15);
    }

    /// Wide spreads (the split into time scales): for real poles the first component's response `1 / prod (s - p_i)` is a cascade of positive
    /// exponentials, so its L1 norm is exactly `1 / prod |p_i|`; spreads up to 1e6 cost
    /// milliseconds.
    #[test]
    fn real_pole_chains_match_their_closed_form() {
        use crate::placement::chain_gains;
        use crate::poles::PoleSet;
        for list in [
            "-1,-5e4,-5e4",
            "-1e-3,-1e-1,-10,-1e3,-1e2",
            "-1,-1e6,-1e6",
            "-1,-1e4,-1e4,-1e4,-1e4,-1e4,-1e4,-1e4,-1e4,-1e4,-1e4,-1e4,-1e4,-1e4",
            "-2,-3,-5e3,-7e3,-1e4",
        ] {
            let poles = PoleSet::parse_list(list).unwrap();
            let (w, acc) =
                crate::design::axis_worst_case(&poles, &chain_gains(&poles), 1.0).unwrap();
            let exact = 1.0 / poles.as_slice().iter().map(|p| p.norm()).product::<f64>();
            // the error grows with the spread (measured 1.3e-12 at 1e6, below the value); the
            // reported accuracy must cover it
            let rel = (w[0] - exact).abs() / exact;
            assert!(rel < 1e-9, "{list}: {} vs {exact}: {rel:e}", w[0]);
            assert!(
                rel <= acc,
                "{list}: error {rel:e} above the reported {acc:e}"
            );
            assert!(acc < 1e-8, "{list}: {acc:e}");
        }
    }

    /// A lightly damped fast pair that outlives the step budget (`-1, -10 +- 9e5 i`: about
    /// 1.1e6 periods before it is negligible) is refused before any step, with the reason,
    /// where the integration failed after 2.3 s; one just inside the budget is computed.
    #[test]
    fn a_pair_that_outlives_the_step_budget_is_refused_at_once() {
        use crate::placement::chain_gains;
        use crate::PoleSet;
        let chain = |list: &str| {
            let l = chain_gains(&PoleSet::parse_list(list).unwrap());
            let n = l.len();
            let a = Mat::from_fn(n, n, |i, j| {
                f64::from(u8::from(j == i + 1)) - if j == 0 { l[i] } else { 0.0 }
            });
            let mut b = vec![0.0; n];
            b[n - 1] = 1.0;
            impulse_l1(a.as_ref(), &b)
        };
        match chain("-1,-10+9e5i,-10-9e5i") {
            Err(L1Error::Oscillation { periods, steps }) => {
                assert!((periods / 1.1e6 - 1.0).abs() < 0.05, "{periods}");
                assert!(steps > MAX_STEPS as f64);
            }
            other => panic!("{other:?}"),
        }
        assert!(chain("-1,-100+1e5i,-100-1e5i").is_ok());
    }

    /// A fast, well-damped complex pair beside a slow real pole (`-0.1, -2e3 +- 2e4 i`, a
    /// spread of 2e5): the pair's oscillation once capped every step at `pi / (4 omega)` for
    /// the whole slow tail, 4e6 steps and a refusal; the split into time scales ends it. Against the responses in
    /// partial fractions, integrated by the trapezoid rule on 2e6 + 4e5 points.
    #[test]
    fn a_fast_complex_pair_beside_a_slow_pole_does_not_slow_the_tail() {
        use crate::placement::chain_gains;
        use crate::PoleSet;
        for list in ["-0.1,-2e3+2e4i,-2e3-2e4i", "-1,-2,-5e3+4e4i,-5e3-4e4i"] {
            let poles = PoleSet::parse_list(list).unwrap();
            let l = chain_gains(&poles);
            let n = l.len();
            let a = Mat::from_fn(n, n, |i, j| {
                f64::from(u8::from(j == i + 1)) - if j == 0 { l[i] } else { 0.0 }
            });
            let mut b = vec![0.0; n];
            b[n - 1] = 1.0;
            let r = impulse_l1(a.as_ref(), &b).unwrap();
            // h_j(t) = sum_i N_j(p_i) / prod_(k != i) (p_i - p_k) e^(p_i t) (distinct poles):
            // from e_j' = e_(j+1) - l_j e_0, e_(j+1) = s e_j + l_j e_0, so N_0 = 1 and
            // N_(j+1)(s) = s N_j(s) + l_j
            let p = poles.as_slice().to_vec();
            let residue = |j: usize, i: usize| {
                let mut num = num_complex::Complex64::new(1.0, 0.0);
                for lk in l.iter().take(j) {
                    num = num * p[i] + lk;
                }
                let den: num_complex::Complex64 =
                    (0..n).filter(|&k| k != i).map(|k| p[i] - p[k]).product();
                num / den
            };
            let h = |j: usize, t: f64| -> f64 {
                (0..n)
                    .map(|i| residue(j, i) * (p[i] * t).exp())
                    .sum::<num_complex::Complex64>()
                    .re
            };
            let slow = poles
                .as_slice()
                .iter()
                .map(|p| -p.re)
                .fold(f64::INFINITY, f64::min);
            let fast_end = 40.0 / poles.as_slice().iter().map(|p| -p.re).fold(0.0, f64::max);
            let tail_end = 40.0 / slow;
            for j in 0..n {
                let trapezoid = |lo: f64, hi: f64, points: usize| -> f64 {
                    let dt = (hi - lo) / points as f64;
                    (0..=points)
                        .map(|k| {
                            let w = if k == 0 || k == points { 0.5 } else { 1.0 };
                            w * h(j, lo + k as f64 * dt).abs()
                        })
                        .sum::<f64>()
                        * dt
                };
                let reference =
                    trapezoid(0.0, fast_end, 2_000_000) + trapezoid(fast_end, tail_end, 400_000);
                assert!(
                    (r.values[j] - reference).abs() <= 1e-6 * reference,
                    "{list}, component {j}: {} vs {reference}",
                    r.values[j]
                );
            }
        }
    }

    /// A lightly damped pair living for thousands of periods (decay 1e-3, 1 rad/s), against
    /// the closed form of `int e^(-a t) |sin(w t)| / w dt`.
    #[test]
    fn a_long_lightly_damped_oscillation_matches_its_closed_form() {
        let (a, w): (f64, f64) = (1e-3, 1.0);
        let m = faer::mat![[0.0, 1.0], [-(a * a + w * w), -2.0 * a]];
        let r = impulse_l1(m.as_ref(), &[0.0, 1.0]).unwrap();
        let e = (-a * std::f64::consts::PI / w).exp();
        let exact = (1.0 + e) / (a * a + w * w) / (1.0 - e);
        assert!(
            (r.values[0] - exact).abs() <= 1e-11 * exact,
            "{} vs {exact}",
            r.values[0]
        );
    }

    #[test]
    fn damped_oscillator_closed_form() {
        // h(t) = e^{-t} sin(w t) / w for A = [[0,1],[-(1+w^2), -2]], b = e2, first component.
        let w: f64 = 3.0;
        let a = faer::mat![[0.0, 1.0], [-(1.0 + w * w), -2.0]];
        let r = impulse_l1(a.as_ref(), &[0.0, 1.0]).unwrap();
        // int_0^inf e^{-t}|sin wt| dt = (1/(1+w^2)) * coth(pi/(2w)) * w ... closed form:
        // sum over half periods: int_0^{pi/w} e^{-t} sin(wt) dt * 1/(1 - e^{-pi/w})
        let half = w * (1.0 + (-std::f64::consts::PI / w).exp()) / (1.0 + w * w);
        let exact = half / (1.0 - (-std::f64::consts::PI / w).exp()) / w;
        assert!(
            (r.values[0] - exact).abs() <= 1e-11 * exact,
            "{} vs {}",
            r.values[0],
            exact
        );
        assert!(r.relative_accuracy < 1e-10);
    }
}
