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
//! A response that outlasts 200 such steps (the fastest modes' transient; the paper's
//! design needs about 950) continues in doubling steps `2^p dt` that add
//! `|e_j^T int e^(A s) ds x|` while the response keeps its sign (see `doubling_tail`), so
//! the cost follows the slow time scale: the spread-1e6 chain `-1, -1e6, -1e6` takes 2 ms
//! and matches its closed form to 1.7e-10 (the conditioning grows like the spread; the
//! reported accuracy adds `16 eps 2^p`).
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

/// One exact step of length `dt`: the Taylor coefficients of `x(t + s dt)` in `s`
/// (`c_0 = x`, `c_(i+1) = (B dt) c_i / (i + 1)` over the nonzeros of `B dt`), each
/// component's `|h_j|` integrated as a polynomial, and `x` moved to `t + dt`.
struct ExactStep {
    nonzeros: Vec<(usize, usize, f64)>,
    taylor: Vec<f64>,
    coef: Vec<f64>,
}

impl ExactStep {
    fn new(m: &Mat<f64>, dt: f64) -> Self {
        let n = m.nrows();
        let nonzeros = (0..n)
            .flat_map(|r| (0..n).map(move |c| (r, c)))
            .filter_map(|(r, c)| {
                let v = m[(r, c)] * dt;
                (v != 0.0).then_some((r, c, v))
            })
            .collect();
        Self {
            nonzeros,
            taylor: vec![0.0; (TERMS + 1) * n],
            coef: vec![0.0; TERMS + 1],
        }
    }

    /// Adds `d_j dt int_0^1 |c(s)_j| ds` to `acc[j]` and moves `x` by `dt`.
    fn take(&mut self, x: &mut [f64], d: &[f64], dt: f64, acc: &mut [f64]) {
        let n = x.len();
        let taylor = &mut self.taylor;
        taylor[..n].copy_from_slice(x);
        for i in 0..TERMS {
            let (done, rest) = taylor.split_at_mut((i + 1) * n);
            let cur = &done[i * n..];
            let next = &mut rest[..n];
            next.fill(0.0);
            for &(r, c, v) in &self.nonzeros {
                next[r] += v * cur[c];
            }
            let inv = 1.0 / (i + 1) as f64;
            next.iter_mut().for_each(|v| *v *= inv);
        }
        for j in 0..n {
            for (i, c) in self.coef.iter_mut().enumerate() {
                *c = taylor[i * n + j];
            }
            acc[j] += d[j] * dt * abs_poly_integral(&self.coef);
        }
        for (r, xr) in x.iter_mut().enumerate() {
            *xr = (0..=TERMS).map(|i| taylor[i * n + r]).sum();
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
    check_oscillation(m.as_ref())?;
    // the fixed steps can end by their tail bound only after a full window; a longer window
    // (a slow mode far below the fastest) leaves the tail to the doubling steps
    let window = window.min(FIXED_STEPS + 1);
    let mut norms = vec![0.0; window];
    let mut window_sum = 0.0;
    // balancing keeps A's sparsity (2n - 1 nonzeros for the observer's companion-like
    // error matrix): a step costs TERMS nonzero products
    let mut exact = ExactStep::new(m, dt);
    let mut acc = vec![0.0; n];
    let mut steps = 0;
    loop {
        exact.take(&mut x, d, dt, &mut acc);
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
        if steps >= FIXED_STEPS {
            // the fast modes have long decayed: the slow tail in doubling steps
            return doubling_tail(m, d, dt, &e, x, acc, steps);
        }
    }
}

/// Refuses, before any step, a response whose oscillation outlasts the step budget: the
/// steps stay below `pi / (4 omega)` while a mode of imaginary part `omega` lives (until it
/// is `e^-70` below the slowest mode, or until the slowest mode itself has decayed by
/// `e^-35`, where the integration ends), so such a mode needs at least
/// `lifetime 4 omega / pi` steps ([`doubling_tail`] takes at most twice that). More than
/// [`MAX_STEPS`] is [`L1Error::Oscillation`] at once, where the integration would fail after
/// seconds.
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

/// Fixed steps before the doubling steps take over (5000 before the doubling steps were
/// trusted on every design: the paper design's worst cases moved by at most 4e-15 relative,
/// its reported accuracy from 5.4e-13 to 1.1e-12, and the design became 3.4x cheaper).
const FIXED_STEPS: usize = 200;

/// The rest of the integral in steps `Delta_p = 2^p dt` (see module docs): with
/// `E_p = e^(B Delta_p)` and `Gamma_p = int_0^Delta_p e^(B s) ds` (by doubling from the
/// series at `dt`), a step adds `|e_j^T Gamma_p x|` when the response keeps its sign over
/// the step (checked at its start, middle and end, and by the two half-steps adding up to
/// the whole without cancellation); otherwise the step is halved, down to the exact
/// polynomial step at `dt`. Steps stay below `pi / (4 omega)`, `omega` the largest
/// imaginary part of `A`'s eigenvalues, so that no oscillation hides between the checks. After an accepted step the next one is twice as long, so the
/// cost follows the slow mode's time scale, not the fastest mode's. The tail is rigorous:
/// `||e^(B s)|| <= e M_p` for `s < Delta_p` with `M_p = prod_{i<p} max(1, ||E_i||)` (binary
/// powers), and once `||E_P|| <= q <= 1/2` the rest is at most
/// `e M_P Delta_P d_j ||x|| / (1 - q)`.
fn doubling_tail(
    m: &Mat<f64>,
    d: &[f64],
    dt: f64,
    e0: &Mat<f64>,
    mut x: Vec<f64>,
    mut acc: Vec<f64>,
    mut steps: usize,
) -> Result<L1Norms, L1Error> {
    let n = x.len();
    // Gamma_0 = sum_k B^k dt^(k+1) / (k+1)!
    let mut gamma = Mat::<f64>::identity(n, n) * faer::Scale(dt);
    let mut term = gamma.clone();
    for k in 1..=TERMS {
        term = (m * &term) * faer::Scale(dt / (k + 1) as f64);
        gamma += &term;
    }
    let mut levels: Vec<(Mat<f64>, Mat<f64>)> = vec![(e0.clone(), gamma)];
    let mut growth = vec![1.0_f64]; // M_p
    loop {
        let (ep, gp) = levels.last().expect("one level");
        let nrm = ep.norm_l2();
        if !nrm.is_finite() || levels.len() > 62 {
            return Err(L1Error::NotStable);
        }
        if nrm <= 0.5 {
            break;
        }
        let next = (ep * ep, gp + ep * gp);
        growth.push(growth.last().expect("one level") * nrm.max(1.0));
        levels.push(next);
    }
    let top = levels.len() - 1;
    let q = levels[top].0.norm_l2();
    // an oscillating mode changes sign every pi / omega: steps stay below a quarter of that,
    // so that the sign checks at their start, middle and end see every sign change
    // only while it lives: a mode decaying faster than the slowest by (sigma_max - sigma) t >
    // 70 is below e^-70 = 4e-31 of it relative and can no longer change a sign, so a fast
    // oscillation beside a slow real pole (-0.1 with -2e3 +- 2e4 i) stops capping the steps
    // once it has died out
    let eig = m.eigenvalues().map_err(|_| L1Error::NotStable)?;
    let sigma_max = eig.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    let step_top_at = |t: f64| -> usize {
        let omega = eig
            .iter()
            .filter(|z| (sigma_max - z.re) * t < 70.0)
            .map(|z| z.im.abs())
            .fold(0.0, f64::max);
        let mut st = top;
        while st > 1 && omega * dt * 2f64.powi(st as i32) > 0.25 * std::f64::consts::PI {
            st -= 1;
        }
        st
    };
    // the time of the fixed phase; from here on each step's length is added
    let mut t = steps as f64 * dt;
    let mut step_top = step_top_at(t);
    let to_rm = |a: &Mat<f64>| -> Vec<f64> { (0..n * n).map(|k| a[(k / n, k % n)]).collect() };
    let rm: Vec<(Vec<f64>, Vec<f64>)> = levels.iter().map(|(e, g)| (to_rm(e), to_rm(g))).collect();
    let mv = |a: &[f64], v: &[f64], out: &mut [f64]| {
        for (o, row) in out.iter_mut().zip(a.chunks_exact(n)) {
            *o = row.iter().zip(v).map(|(p, q)| p * q).sum();
        }
    };
    let mut exact = ExactStep::new(m, dt);
    let (mut yh, mut y, mut g1, mut g2, mut gw) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let mut p = 1usize;
    let same = |a: f64, b: f64| (a >= 0.0 && b >= 0.0) || (a <= 0.0 && b <= 0.0);
    while steps < MAX_STEPS {
        steps += 1;
        let p_now = p.min(step_top).max(1);
        let (e_half, g_half) = &rm[p_now - 1];
        let (e_full, g_full) = &rm[p_now];
        mv(e_half, &x, &mut yh);
        mv(e_full, &x, &mut y);
        mv(g_half, &x, &mut g1);
        mv(g_half, &yh, &mut g2);
        mv(g_full, &x, &mut gw);
        let accepted = (0..n).all(|j| {
            let parts = g1[j].abs() + g2[j].abs();
            same(x[j], yh[j])
                && same(yh[j], y[j])
                && same(g1[j], g2[j])
                && (parts - gw[j].abs()).abs() <= 1e-12 * parts + f64::MIN_POSITIVE
        });
        if accepted {
            for j in 0..n {
                acc[j] += d[j] * (g1[j].abs() + g2[j].abs());
            }
            x.copy_from_slice(&y);
            t += dt * 2f64.powi(p_now as i32);
            step_top = step_top_at(t);
            p = (p_now + 1).min(step_top);
        } else if p_now > 1 {
            p = p_now - 1;
            continue;
        } else {
            // the exact polynomial step at dt (as in the fixed phase)
            exact.take(&mut x, d, dt, &mut acc);
            t += dt;
            step_top = step_top_at(t);
        }
        let xn = x.iter().map(|t| t * t).sum::<f64>().sqrt();
        flush_negligible(&mut x, xn);
        let delta_top = dt * 2f64.powi(top as i32);
        let tail = |j: usize| 2.72 * growth[top] * delta_top * d[j] * xn / (1.0 - q);
        if (0..n).all(|j| tail(j) <= 1e-13 * acc[j] || tail(j) <= f64::MIN_POSITIVE) {
            let tail_rel = (0..n)
                .map(|j| if acc[j] > 0.0 { tail(j) / acc[j] } else { 0.0 })
                .fold(0.0, f64::max);
            // the response's conditioning grows with the ratio of the slowest time scale to
            // the fastest, 2^top (measured: 1.7e-10 at a pole spread of 1e6)
            return Ok(L1Norms {
                values: acc,
                relative_accuracy: tail_rel
                    + 16.0 * f64::EPSILON * (steps as f64).sqrt() * 4.0
                    + 16.0 * f64::EPSILON * 2f64.powi(top as i32),
            });
        }
    }
    Err(L1Error::TooSlow { steps })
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

    /// The doubling steps (responses that outlast the fixed steps): for real poles the
    /// first component's response `1 / prod (s - p_i)` is a cascade of positive
    /// exponentials, so its L1 norm is exactly `1 / prod |p_i|`; spreads up to 1e6 cost
    /// milliseconds.
    #[test]
    fn doubling_steps_match_the_closed_form_of_real_pole_chains() {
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
            // the error grows like the spread times eps (1.7e-10 at 1e6); the reported
            // accuracy must cover it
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
    /// spread of 2e5): the pair's oscillation once capped every doubling step at `pi / (4
    /// omega)` for the whole slow tail, 4e6 steps and a refusal. Against the responses in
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

    /// A lightly damped pair far beyond the fixed steps (decay 1e-3, 1 rad/s), against
    /// the closed form of `int e^(-a t) |sin(w t)| / w dt`.
    #[test]
    fn doubling_steps_follow_a_lightly_damped_oscillation() {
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
