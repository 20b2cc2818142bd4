//! Exact worst-case error per component: the L1 norm of an impulse response.
//!
//! For `e' = A e + b u` with `|u(t)| <= kappa`, the largest value component `j` can reach from
//! `e(0) = 0` is `kappa * ||h_j||_1` with `h_j(t) = e_j^T e^(A t) b`: the bound is attained by
//! the bang-bang input `u(t) = kappa sign h_j(T - t)` as `T -> infinity`. So
//! `kappa ||h_j||_1` is the tight answer to "how large can this estimation error get?".
//!
//! Computation. `A` is balanced (exact power-of-two similarity) and time is cut into steps
//! `Delta` with `||A||_1 Delta <= 1`. On each step every `h_j` is a power series in the
//! local time, truncated after `K = 18` terms (truncation error below `1 / 19!` of `||x||`, i.e.
//! nothing in double precision), so it is integrated as a polynomial: sign changes are located
//! on a 32-point grid and refined by bisection, and each sign-definite piece is integrated
//! exactly with the antiderivative. The integration stops when a rigorous tail bound is
//! below `1e-13` of the accumulated value: with `K` such that `||e^(A K Delta)|| <= q <= 1/2`
//! (found by repeated squaring), the rest of the integral is at most
//! `e Delta sum_{last K steps} ||x_k|| / (1 - q)`. The reported
//! `relative_accuracy` adds that tail bound to a rounding allowance of `16 eps` per step.
//!
//! ```
//! use observer_design::l1::impulse_l1;
//! // h(t) = e^{-2t}: ||h||_1 = 1/2.
//! let a = faer::mat![[-2.0]];
//! let r = impulse_l1(a.as_ref(), &[1.0]).unwrap();
//! assert!((r.values[0] - 0.5).abs() < 1e-13);
//! ```

use crate::dense::balance;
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
    /// `||e_j^T e^(At) b||_1` for every `j`.
    pub values: Vec<f64>,
    /// Bound on the relative error of every value.
    pub relative_accuracy: f64,
}

const TERMS: usize = 18;
const GRID: usize = 32;
const MAX_STEPS: usize = 4_000_000;

/// Integral of `|p(s)|` over `[0, 1]` for a polynomial with coefficients `coef[i]` of `s^i`.
pub fn abs_poly_integral(coef: &[f64]) -> f64 {
    // Fast path: |c_0| >= sum_{i>0} |c_i| means no sign change in [0, 1] (at most a root at
    // s = 1), so |p| = sign(c_0) p; this includes p = 0.
    let tail: f64 = coef.iter().skip(1).map(|c| c.abs()).sum();
    if coef.first().is_some_and(|c0| c0.abs() >= tail) {
        let int: f64 = coef
            .iter()
            .enumerate()
            .map(|(i, c)| c / (i + 1) as f64)
            .sum();
        return int.abs();
    }
    let eval = |s: f64| coef.iter().rev().fold(0.0, |acc, c| acc * s + c);
    let anti = |s: f64| {
        coef.iter()
            .enumerate()
            .rev()
            .fold(0.0, |acc, (i, c)| acc * s + c / (i + 1) as f64)
            * s
    };
    let mut total = 0.0;
    let mut s0 = 0.0;
    let mut p0 = eval(0.0);
    let mut left = 0.0;
    for k in 1..=GRID {
        let s1 = k as f64 / GRID as f64;
        let p1 = eval(s1);
        if (p0 < 0.0 && p1 > 0.0) || (p0 > 0.0 && p1 < 0.0) {
            let (mut lo, mut hi) = (s0, s1);
            let neg_lo = p0 < 0.0;
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if (eval(mid) < 0.0) == neg_lo {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let root = 0.5 * (lo + hi);
            total += (anti(root) - anti(left)).abs();
            left = root;
        } else if p1 == 0.0 && k < GRID {
            // an exact root on the grid
            total += (anti(s1) - anti(left)).abs();
            left = s1;
        }
        s0 = s1;
        p0 = p1;
    }
    total + (anti(1.0) - anti(left)).abs()
}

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

/// L1 norms of `h_j(t) = e_j^T e^(At) b` for all `j` (see module docs).
pub fn impulse_l1(a: MatRef<'_, f64>, b: &[f64]) -> Result<L1Norms, L1Error> {
    let n = a.nrows();
    let bal = balance(a);
    let d = &bal.scale;
    let m = &bal.matrix;
    // h_j = d_j e_j^T e^{Bt} D^-1 b
    let mut x: Vec<f64> = (0..n).map(|i| b[i] / d[i]).collect();
    let norm1 = (0..n)
        .map(|j| (0..n).map(|i| m[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let dt = if norm1 > 0.0 { 1.0 / norm1 } else { 1.0 };
    // E = e^{B dt} by the same truncated series.
    let mut e = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    for k in 1..=TERMS {
        term = (m * &term) * (dt / k as f64);
        e += &term;
    }
    let (window, q) = contraction(e.as_ref()).ok_or(L1Error::NotStable)?;
    if window > MAX_STEPS {
        // the response needs more than the whole step budget just to halve
        return Err(L1Error::TooSlow { steps: window });
    }
    let mut norms = vec![0.0; window];
    let mut window_sum = 0.0;
    // The nonzeros of B dt (balancing keeps A's sparsity: 2n - 1 of them for the observer's
    // companion-like error matrix). The Taylor coefficients of x(t_k + s dt) in s are
    // c_0 = x_k, c_(i+1) = (B dt) c_i / (i + 1), and x_(k+1) = sum_i c_i: the series of
    // E = e^(B dt) applied to x_k, at a cost of TERMS nonzero products per step.
    let nonzeros: Vec<(usize, usize, f64)> = (0..n)
        .flat_map(|r| (0..n).map(move |c| (r, c)))
        .filter_map(|(r, c)| {
            let v = m[(r, c)] * dt;
            (v != 0.0).then_some((r, c, v))
        })
        .collect();
    let rows = (TERMS + 1) * n;
    let mut acc = vec![0.0; n];
    let mut taylor = vec![0.0; rows];
    let mut coef = vec![0.0; TERMS + 1];
    let mut w = vec![0.0; n];
    let mut steps = 0;
    loop {
        taylor[..n].copy_from_slice(&x);
        for i in 0..TERMS {
            let (done, rest) = taylor.split_at_mut((i + 1) * n);
            let cur = &done[i * n..];
            let next = &mut rest[..n];
            next.fill(0.0);
            for &(r, c, v) in &nonzeros {
                next[r] += v * cur[c];
            }
            let inv = 1.0 / (i + 1) as f64;
            for v in next.iter_mut() {
                *v *= inv;
            }
        }
        for j in 0..n {
            for (i, c) in coef.iter_mut().enumerate() {
                *c = taylor[i * n + j];
            }
            acc[j] += d[j] * dt * abs_poly_integral(&coef);
        }
        for (r, wr) in w.iter_mut().enumerate() {
            *wr = (0..=TERMS).map(|i| taylor[i * n + r]).sum();
        }
        x.copy_from_slice(&w);
        let xn = x.iter().map(|t| t * t).sum::<f64>().sqrt();
        flush_negligible(&mut x, xn);
        window_sum += xn - norms[steps % window];
        norms[steps % window] = xn;
        steps += 1;
        if steps % window == 0 {
            window_sum = norms.iter().sum();
        }
        // rigorous tail: one step contributes <= e dt d_j ||x_k|| (||A dt|| <= 1), and
        // ||x_{k+K}|| <= q ||x_k||, so the rest is <= e dt d_j window_sum / (1 - q).
        let tail = |j: usize| 2.72 * dt * d[j] * window_sum.max(0.0) / (1.0 - q);
        let tail_ok = steps >= window
            && (0..n).all(|j| tail(j) <= 1e-13 * acc[j] || tail(j) <= f64::MIN_POSITIVE);
        if tail_ok {
            let tail_rel = (0..n)
                .map(|j| if acc[j] > 0.0 { tail(j) / acc[j] } else { 0.0 })
                .fold(0.0, f64::max);
            return Ok(L1Norms {
                values: acc,
                relative_accuracy: tail_rel + 16.0 * f64::EPSILON * (steps as f64).sqrt() * 4.0,
            });
        }
        if steps >= MAX_STEPS {
            return Err(L1Error::TooSlow { steps });
        }
    }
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
