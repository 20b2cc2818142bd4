//! The exact worst case of the sampled observer at the sample instants, in time independent
//! of `1 / (alpha T)`.
//!
//! In the scaled coordinates `x_i T^(i-1)` one sample's disturbance enters through the
//! polynomial kernel `k(tau)_c = tau^(n-1-c) / (n-1-c)!`, `tau in [0, 1]`, and the worst case
//! of component `j` is
//!
//! ```text
//! S_j = sum_{i >= 0} int_0^1 |f_j(i, tau)| dtau,   f_j(i, tau) = e_j^T G_i k(tau),
//! G_i = A_d^i M,
//! ```
//!
//! `A_d` the scaled error map and `M = I - L_c C`. The first samples are summed one by one,
//! each `int |f_j|` exactly as a polynomial ([`crate::l1::abs_poly_integral`]). Slow modes
//! (`alpha T` small) then leave a tail of about `1 / (alpha T)` samples; it is summed in
//! blocks of `B = 2^p` samples: with `P_p = A_d^(2^p)` and `S_p = sum_{l < 2^p} A_d^l` (by
//! doubling, `P_(p+1) = P_p^2`, `S_(p+1) = S_p + P_p S_p`), a block where `f_j` keeps its sign
//! adds exactly `|e_j^T S_p G_i kbar|`, `kbar_c = 1 / (n - c)!` the kernel's integral. The sign
//! is checked at the block's first, middle and next sample, at both ends of the sample, and by
//! the two half-blocks adding up without cancellation; blocks stay below a quarter of the
//! fastest discrete oscillation (`B max |arg z| <= pi / 4`). A rejected block is halved, down
//! to one exact sample; an accepted one is followed by one twice as long, so the cost follows
//! the slow mode's own time scale. The tail is rigorous: one sample adds at most
//! `sqrt(n) ||G_i e_c||` summed over the columns `c`; with `||P_top|| <= q <= 1/2` the
//! doubled Gramian `Y = sum_{l < 2^top} (A_d^l)^T A_d^l` is a Lyapunov function,
//! `A_d^T Y A_d <= Y - (1 - q^2) I`, so `sum_l ||A_d^l x|| <= ||x||_Y 2 tr(Y) / (1 - q^2)`
//! and the rest is at most `sqrt(n) sum_c ||G_i e_c||_Y 2 tr(Y) / (1 - q^2)` (finite even where
//! a Jordan block's transient makes products of the level norms overflow).

use crate::l1::abs_poly_integral;
use faer::{Mat, MatRef};

/// Samples summed one by one before the blocks take over (the fast modes' transient; 20 000
/// before the blocks were trusted on every design: the paper design's values moved by at most
/// 1.3e-13 relative, at a third of the cost).
pub const SINGLE_SAMPLES: usize = 200;
/// Most blocks and samples of the block phase (a guard: inside the ranges of
/// [`crate::limits`] the sums end far earlier).
pub const MAX_BLOCKS: usize = 2_000_000;

/// Why a worst-case sum stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampledL1Error {
    /// `A_d` is not Schur stable.
    #[error("the sampled error map does not contract (not Schur stable)")]
    NotStable,
    /// The guard stopped the sum.
    #[error("the discrete worst-case sum did not converge within {steps} blocks")]
    TooSlow {
        /// blocks and samples taken
        steps: usize,
    },
}

/// `S_j` for every component (see module docs), in scaled units.
pub fn sampled_worst_case(
    a_d: MatRef<'_, f64>,
    m: MatRef<'_, f64>,
) -> Result<Vec<f64>, SampledL1Error> {
    let n = a_d.nrows();
    let (window, q) = crate::l1::contraction(a_d).ok_or(SampledL1Error::NotStable)?;
    let mut fact = vec![1.0; n + 1];
    for k in 1..=n {
        fact[k] = fact[k - 1] * k as f64;
    }
    let mut g = m.to_owned();
    let mut next = Mat::<f64>::zeros(n, n);
    let mut acc = vec![0.0; n];
    let mut coef = vec![0.0; n];
    let single = SingleSample { n, fact: &fact };
    // phase 1: samples one by one, tail from a window with ||A_d^window|| <= q
    let window_fixed = window.min(SINGLE_SAMPLES + 1);
    let mut norms = vec![0.0; window_fixed];
    let mut window_sum = 0.0;
    for step in 0..SINGLE_SAMPLES {
        single.add(&g, &mut coef, &mut acc);
        mul_into(&mut next, a_d, &g);
        std::mem::swap(&mut g, &mut next);
        let gn = frobenius(&g) * (n as f64).sqrt();
        flush(&mut g, gn);
        window_sum += gn - norms[step % window_fixed];
        norms[step % window_fixed] = gn;
        if (step + 1) % window_fixed == 0 {
            window_sum = norms.iter().sum();
        }
        if window <= SINGLE_SAMPLES && step + 1 >= window {
            let tail = window_sum.max(0.0) / (1.0 - q);
            if (0..n).all(|j| tail <= 1e-13 * acc[j] || tail == 0.0) {
                return Ok(acc);
            }
        }
    }
    blocks(a_d, g, acc, &single)
}

/// One sample's exact contribution.
struct SingleSample<'a> {
    n: usize,
    fact: &'a [f64],
}

impl SingleSample<'_> {
    fn coefficients(&self, g: &Mat<f64>, j: usize, coef: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            coef[k] = g[(j, n - 1 - k)] / self.fact[k];
        }
    }

    fn add(&self, g: &Mat<f64>, coef: &mut [f64], acc: &mut [f64]) {
        for (j, a) in acc.iter_mut().enumerate() {
            self.coefficients(g, j, coef);
            *a += abs_poly_integral(coef);
        }
    }
}

fn mul_into(out: &mut Mat<f64>, a: MatRef<'_, f64>, b: &Mat<f64>) {
    faer::linalg::matmul::matmul(
        out.as_mut(),
        faer::Accum::Replace,
        a,
        b.as_ref(),
        1.0,
        faer::Par::Seq,
    );
}

fn frobenius(g: &Mat<f64>) -> f64 {
    let mut sq = 0.0;
    for c in 0..g.ncols() {
        sq += g.col(c).iter().map(|v| v * v).sum::<f64>();
    }
    sq.sqrt()
}

/// Decayed entries would sink into subnormal numbers (see `crate::l1::flush_negligible`).
fn flush(g: &mut Mat<f64>, norm: f64) {
    for c in 0..g.ncols() {
        for v in g.col_mut(c).iter_mut() {
            if v.abs() < 1e-200 * norm {
                *v = 0.0;
            }
        }
    }
}

/// Phase 2 of the module docs.
fn blocks(
    a_d: MatRef<'_, f64>,
    mut g: Mat<f64>,
    mut acc: Vec<f64>,
    single: &SingleSample<'_>,
) -> Result<Vec<f64>, SampledL1Error> {
    let n = a_d.nrows();
    let mut levels: Vec<(Mat<f64>, Mat<f64>)> = vec![(a_d.to_owned(), Mat::identity(n, n))];
    // Y_p = sum_{l < 2^p} (A_d^l)^T A_d^l, doubled as Y_(p+1) = Y_p + P_p^T Y_p P_p
    let mut y = Mat::<f64>::identity(n, n);
    loop {
        let (pp, sp) = levels.last().expect("one level");
        let nrm = pp.norm_l2();
        if !nrm.is_finite() || levels.len() > 62 {
            return Err(SampledL1Error::NotStable);
        }
        if nrm <= 0.5 {
            break;
        }
        y = &y + pp.transpose() * &y * pp;
        let next = (pp * pp, sp + pp * sp);
        levels.push(next);
    }
    let top = levels.len() - 1;
    let q = levels[top].0.norm_l2();
    // A_d^T Y A_d = Y - (I - P_top^T P_top) <= Y - (1 - q^2) I and Y >= I, so
    // ||A_d x||_Y^2 <= rho^2 ||x||_Y^2 with rho^2 = 1 - (1 - q^2) / lambda_max(Y), and
    // sum_l ||A_d^l x|| <= ||x||_Y / (1 - rho) <= ||x||_Y 2 tr(Y) / (1 - q^2)
    let trace: f64 = (0..n).map(|i| y[(i, i)]).sum();
    if !trace.is_finite() {
        return Err(SampledL1Error::NotStable);
    }
    let decay_factor = 2.0 * trace / (1.0 - q * q);
    let mut yg = Mat::<f64>::zeros(n, n);
    let omega = a_d
        .eigenvalues()
        .map_err(|_| SampledL1Error::NotStable)?
        .iter()
        .map(|z| z.im.atan2(z.re).abs())
        .fold(0.0, f64::max);
    let mut step_top = top;
    while step_top > 1 && omega * 2f64.powi(step_top as i32) > 0.25 * std::f64::consts::PI {
        step_top -= 1;
    }
    let fact = single.fact;
    // kbar_c = 1 / (n - c)!, k(0) = e_(n-1), k(1)_c = 1 / (n - 1 - c)!
    let kbar: Vec<f64> = (0..n).map(|c| 1.0 / fact[n - c]).collect();
    let k1: Vec<f64> = (0..n).map(|c| 1.0 / fact[n - 1 - c]).collect();
    let mut coef = vec![0.0; n];
    let (mut mid, mut end) = (Mat::<f64>::zeros(n, n), Mat::<f64>::zeros(n, n));
    let values = |w: &Mat<f64>, j: usize| -> (f64, f64) {
        let at1: f64 = (0..n).map(|c| w[(j, c)] * k1[c]).sum();
        (w[(j, n - 1)], at1)
    };
    let same = |a: f64, b: f64| (a >= 0.0 && b >= 0.0) || (a <= 0.0 && b <= 0.0);
    let mut p = 1usize;
    let mut steps = 0usize;
    let sqrt_n = (n as f64).sqrt();
    while steps < MAX_BLOCKS {
        steps += 1;
        let p_now = p.min(step_top).max(1);
        let (p_half, s_half) = (&levels[p_now - 1].0, &levels[p_now - 1].1);
        let p_full = &levels[p_now].0;
        mul_into(&mut mid, p_half.as_ref(), &g);
        mul_into(&mut end, p_full.as_ref(), &g);
        let u0: Vec<f64> = (0..n)
            .map(|r| (0..n).map(|c| g[(r, c)] * kbar[c]).sum())
            .collect();
        let u1: Vec<f64> = (0..n)
            .map(|r| (0..n).map(|c| mid[(r, c)] * kbar[c]).sum())
            .collect();
        let h1: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|c| s_half[(j, c)] * u0[c]).sum())
            .collect();
        let h2: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|c| s_half[(j, c)] * u1[c]).sum())
            .collect();
        let accepted = (0..n).all(|j| {
            let (a0, a1) = values(&g, j);
            let (b0, b1) = values(&mid, j);
            let (c0, c1) = values(&end, j);
            let signs = [a1, b0, b1, c0, c1, h1[j], h2[j]];
            if !signs.iter().all(|&v| same(a0, v)) {
                return false;
            }
            // no sign change inside the first sample either
            single.coefficients(&g, j, &mut coef);
            let whole = abs_poly_integral(&coef);
            let plain: f64 = (0..n).map(|c| g[(j, c)] * kbar[c]).sum::<f64>().abs();
            (whole - plain).abs() <= 1e-12 * whole + f64::MIN_POSITIVE
        });
        if accepted {
            for j in 0..n {
                acc[j] += h1[j].abs() + h2[j].abs();
            }
            std::mem::swap(&mut g, &mut end);
            p = (p_now + 1).min(step_top);
        } else if p_now > 1 {
            p = p_now - 1;
            continue;
        } else {
            single.add(&g, &mut coef, &mut acc);
            mul_into(&mut end, a_d, &g);
            std::mem::swap(&mut g, &mut end);
        }
        let gn = frobenius(&g);
        flush(&mut g, gn);
        mul_into(&mut yg, y.as_ref(), &g);
        let y_norms: f64 = (0..n)
            .map(|c| {
                (0..n)
                    .map(|r| g[(r, c)] * yg[(r, c)])
                    .sum::<f64>()
                    .max(0.0)
                    .sqrt()
            })
            .sum();
        let tail = sqrt_n * y_norms * decay_factor;
        if (0..n).all(|j| tail <= 1e-13 * acc[j] || tail <= f64::MIN_POSITIVE) {
            return Ok(acc);
        }
    }
    Err(SampledL1Error::TooSlow { steps })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discrete::{axis_discrete, scaled_error_maps};
    use crate::poles::PoleSet;
    use num_complex::Complex64;

    /// The plain sum over single samples, `samples` of them (no tail estimate).
    fn brute_force(a_d: &Mat<f64>, m: &Mat<f64>, samples: usize) -> Vec<f64> {
        let n = a_d.nrows();
        let mut fact = vec![1.0; n + 1];
        for k in 1..=n {
            fact[k] = fact[k - 1] * k as f64;
        }
        let single = SingleSample { n, fact: &fact };
        let (mut g, mut next) = (m.clone(), Mat::<f64>::zeros(n, n));
        let (mut acc, mut coef) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..samples {
            single.add(&g, &mut coef, &mut acc);
            mul_into(&mut next, a_d.as_ref(), &g);
            std::mem::swap(&mut g, &mut next);
        }
        acc
    }

    fn check(poles: &PoleSet, t: f64, samples: usize) {
        let d = axis_discrete(poles, t).unwrap();
        let (a_d, m, _) = scaled_error_maps(&d.gains, t);
        let fast = sampled_worst_case(a_d.as_ref(), m.as_ref()).unwrap();
        let slow = brute_force(&a_d, &m, samples);
        for (j, (f, s)) in fast.iter().zip(&slow).enumerate() {
            let rel = (f - s).abs() / s;
            assert!(
                rel < 1e-10,
                "component {j}: blocks {f:e}, single samples {s:e}, rel {rel:e}"
            );
        }
    }

    #[test]
    fn blocks_match_single_samples_at_slow_decay() {
        // the paper's axis (w_o T = 0.03): about 1500 samples, most of them in blocks
        check(&PoleSet::bandwidth(7, 300.0).unwrap(), 1e-4, 20_000);
        // alpha T = 1e-4: the response lasts about 4e5 samples, 2000 times the single phase
        check(&PoleSet::bandwidth(3, 1.0).unwrap(), 1e-4, 1_500_000);
        // the paper's order, real poles spread over a decade
        let p: Vec<Complex64> = [-1.0, -2.0, -3.0, -5.0, -7.0, -9.0, -10.0]
            .iter()
            .map(|&r| Complex64::new(r, 0.0))
            .collect();
        check(&PoleSet::new(p).unwrap(), 1e-4, 1_000_000);
        // a Jordan block of size 10: its transient overflows products of level norms, not Y
        check(&PoleSet::bandwidth(10, 2.0).unwrap(), 1e-4, 500_000);
    }

    #[test]
    fn blocks_follow_a_lightly_damped_pair() {
        // zeta = 0.05 at 20 rad/s, T = 1e-4: 2000 samples per period, many sign changes
        let p = vec![
            Complex64::new(-1.0, 20.0),
            Complex64::new(-1.0, -20.0),
            Complex64::new(-3.0, 0.0),
        ];
        check(&PoleSet::new(p).unwrap(), 1e-4, 600_000);
    }
}
