//! Linear instrumental-variable estimation (the generalized method of moments) and what
//! its intervals need: the long-run covariance of the moments (Parzen's and a flat-top
//! kernel with Andrews' bandwidth), the normal and chi-square quantiles.
//!
//! With the target `F`, regressors `Phi` (R x K) and instruments `Z` (R x L, L > K), the
//! moments `g(theta) = Z' (F - Phi theta) / R` vanish in expectation at the truth. For a
//! weight `W` the estimate minimizes `J = R g' W g`:
//! `theta = (A' W A)^-1 A' W b`, `A = Z' Phi / R`, `b = Z' F / R`. With `W` the inverse of the
//! moments' long-run covariance `S`, `J` is chi-square with `L - K` degrees of freedom at the
//! truth (Hansen's test of the model) and `cov(theta) = (A' W A)^-1 / R`.

use nalgebra::{DMatrix, DVector};

/// The fewest lags of the long-run covariance ([`long_run_covariance`]).
pub const MIN_BANDWIDTH: usize = 50;

/// `a' b / R` of two sets of columns.
pub fn cross(a: &[Vec<f64>], b: &[Vec<f64>]) -> DMatrix<f64> {
    let r = a[0].len() as f64;
    DMatrix::from_fn(a.len(), b.len(), |i, j| dot(&a[i], &b[j]) / r)
}

/// `a' f / R`.
pub fn project(a: &[Vec<f64>], f: &[f64]) -> DVector<f64> {
    let r = f.len() as f64;
    DVector::from_iterator(a.len(), a.iter().map(|c| dot(c, f) / r))
}

/// Scales each column to unit RMS (an all-zero column stays), returning the factors: the
/// solves' conditioning then does not depend on the units.
pub fn unit_rms(cols: &mut [Vec<f64>]) -> Vec<f64> {
    cols.iter_mut()
        .map(|c| {
            let rms = (dot(c, c) / c.len() as f64).sqrt();
            let s = if rms > 0.0 { 1.0 / rms } else { 1.0 };
            c.iter_mut().for_each(|v| *v *= s);
            s
        })
        .collect()
}

/// The dot product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The estimate for a weight: `(theta, g)`, or `None` when `A' W A` is singular.
pub fn solve(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    w: &DMatrix<f64>,
) -> Option<(DVector<f64>, DVector<f64>)> {
    let awa = a.transpose() * w * a;
    let chol = awa.cholesky()?;
    let theta = chol.solve(&(a.transpose() * w * b));
    let g = b - a * &theta;
    Some((theta, g))
}

/// The inverse of a symmetric positive definite matrix, `None` when it is not.
pub fn inverse_spd(m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let sym = (m + m.transpose()) * 0.5;
    sym.cholesky().map(|c| c.inverse())
}

/// The long-run covariance of the moment series `h_j = z_j e_j` (columns of `z`, times
/// `e`), from the autocovariances up to the bandwidth (at least [`MIN_BANDWIDTH`], otherwise
/// Andrews' AR(1) plug-in rule for the Parzen kernel, `2.6614 (alpha R)^(1/5)`), weighted
/// by two kernels: Parzen's (positive definite: the GMM weight) and the flat-top
/// (trapezoidal) kernel of Politis and Romano, `w(x) = 1` for `x <= 1/2`, `2 (1 - x)` up to 1
/// (not always positive definite: the intervals' sandwich, [`super::fit`]).
///
/// Why two: sensor noise enters the equation differenced, `n_(k+1) - 2 n_k + n_(k-1)`
/// through the inertia (autocovariances `6, -4, 1`) and `n_(k+1) - n_(k-1)` through the
/// damper (`2, 0, -1`), both summing to zero, so a smooth instrument's moment has almost no
/// long-run variance from them. A kernel's weights `w_l < 1` at the first lags leave some
/// behind: Bartlett's `1 - l / (B + 1)` leaves `4 / (B + 1)` of the inertia's (the damping's
/// interval came out twice too wide: 100 of 100 runs covered), Parzen's `1 - 6 (l / B)^2`
/// cancels the inertia's to second order but leaves `12 / B^2` of the damper's; the flat top
/// weighs the first `B / 2` lags by exactly 1 and leaves none.
pub fn long_run_covariance(z: &[Vec<f64>], e: &[f64]) -> LongRun {
    let l = z.len();
    let r = e.len();
    let h: Vec<Vec<f64>> = z
        .iter()
        .map(|c| c.iter().zip(e).map(|(a, b)| a * b).collect())
        .collect();
    let (mut num, mut den) = (0.0, 0.0);
    for c in &h {
        let mean = c.iter().sum::<f64>() / r as f64;
        let (mut s01, mut s00) = (0.0, 0.0);
        for k in 1..r {
            s01 += (c[k] - mean) * (c[k - 1] - mean);
            s00 += (c[k - 1] - mean) * (c[k - 1] - mean);
        }
        if s00 <= 0.0 {
            continue;
        }
        let rho = (s01 / s00).clamp(-0.97, 0.97);
        let var = s00 / r as f64 * (1.0 - rho * rho);
        let v2 = var * var;
        num += 4.0 * rho * rho * v2 / (1.0 - rho).powi(8);
        den += v2 / (1.0 - rho).powi(4);
    }
    let alpha = if den > 0.0 { num / den } else { 0.0 };
    let rule = (2.6614 * (alpha * r as f64).powf(0.2)).ceil() as usize;
    let bandwidth = rule.max(MIN_BANDWIDTH).min((r / 10).max(1));
    let mut parzen = DMatrix::zeros(l, l);
    let mut flat_top = DMatrix::zeros(l, l);
    for lag in 0..=bandwidth {
        let x = lag as f64 / bandwidth as f64;
        let wp = if x <= 0.5 {
            1.0 - 6.0 * x * x + 6.0 * x * x * x
        } else {
            2.0 * (1.0 - x).powi(3)
        };
        let wf = if x <= 0.5 { 1.0 } else { 2.0 * (1.0 - x) };
        let g = DMatrix::from_fn(l, l, |i, j| {
            (lag..r).map(|k| h[i][k] * h[j][k - lag]).sum::<f64>() / r as f64
        });
        let g = if lag == 0 { g } else { &g + g.transpose() };
        parzen += &g * wp;
        flat_top += g * wf;
    }
    LongRun {
        parzen,
        flat_top,
        bandwidth,
    }
}

/// The moments' long-run covariance by two kernels ([`long_run_covariance`]).
#[derive(Clone, Debug)]
pub struct LongRun {
    /// Parzen's: positive definite
    pub parzen: DMatrix<f64>,
    /// the flat top's: without the noise's bias, not always positive definite
    pub flat_top: DMatrix<f64>,
    /// the bandwidth (samples)
    pub bandwidth: usize,
}

/// The standard normal quantile (Acklam's rational approximation, relative error below
/// 1.2e-9), for `p` in (0, 1).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// `P(X > x)` for `X` chi-square with `k` degrees of freedom: the regularized upper
/// incomplete gamma function `Q(k/2, x/2)` (series below `a + 1`, continued fraction above).
pub fn chi_square_survival(x: f64, k: usize) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let a = k as f64 / 2.0;
    let x = x / 2.0;
    let ln_pre = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * ln_pre.exp()).clamp(0.0, 1.0)
    } else {
        // Lentz's continued fraction
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (ln_pre.exp() * h).clamp(0.0, 1.0)
    }
}

/// `P(F > f)` for `F` with `d1` and `d2` degrees of freedom: the regularized incomplete
/// beta function `I_x(d2 / 2, d1 / 2)` at `x = d2 / (d2 + d1 f)` (Lentz's continued
/// fraction, on the side where it converges fast).
pub fn f_survival(f: f64, d1: usize, d2: usize) -> f64 {
    if !(f > 0.0) {
        return 1.0;
    }
    let (d1, d2) = (d1 as f64, d2 as f64);
    incomplete_beta(d2 / (d2 + d1 * f), 0.5 * d2, 0.5 * d1)
}

/// The regularized incomplete beta function `I_x(a, b)`.
fn incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    // the continued fraction converges for x < (a + 1) / (a + b + 2)
    let fraction = |x: f64, a: f64, b: f64| {
        let tiny = 1e-300;
        let away = |v: f64| if v.abs() < tiny { tiny } else { v };
        let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
        let mut c = 1.0;
        let mut d = 1.0 / away(1.0 - qab * x / qap);
        let mut h = d;
        // one step of Lentz's recurrence with the coefficient `aa`: the factor it multiplies by
        let step = |aa: f64, c: &mut f64, d: &mut f64| {
            *d = 1.0 / away(1.0 + aa * *d);
            *c = away(1.0 + aa / *c);
            *d * *c
        };
        for m in 1..10_000 {
            let m = m as f64;
            let m2 = 2.0 * m;
            h *= step(m * (b - m) * x / ((qam + m2) * (a + m2)), &mut c, &mut d);
            let delta = step(
                -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2)),
                &mut c,
                &mut d,
            );
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        h
    };
    if x < (a + 1.0) / (a + b + 2.0) {
        (ln_front.exp() * fraction(x, a, b) / a).clamp(0.0, 1.0)
    } else {
        (1.0 - ln_front.exp() * fraction(1.0 - x, b, a) / b).clamp(0.0, 1.0)
    }
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, 9 terms: about 1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_tables() {
        // the normal table: z(0.975) = 1.959963985, z(0.995) = 2.575829304
        assert!((normal_quantile(0.975) - 1.959_963_985).abs() < 1e-8);
        assert!((normal_quantile(0.005) + 2.575_829_304).abs() < 1e-8);
        // chi-square tables: P(X > 3.841459) = 0.05 at k = 1; P(X > 18.307038) = 0.05 at k = 10
        assert!((chi_square_survival(3.841_459, 1) - 0.05).abs() < 1e-7);
        assert!((chi_square_survival(18.307_038, 10) - 0.05).abs() < 1e-7);
        // k = 2: exactly e^(-x/2)
        assert!((chi_square_survival(7.0, 2) - (-3.5f64).exp()).abs() < 1e-14);
        // F tables: F(5, 10) at 3.325835 and F(8, 32) at 2.244396 leave 0.05; F(2, n)
        // exactly (1 + 2 f / n)^(-n / 2)
        assert!((f_survival(3.325_835, 5, 10) - 0.05).abs() < 1e-6);
        assert!((f_survival(2.244_396, 8, 32) - 0.05).abs() < 1e-6);
        let exact = (1.0f64 + 2.0 * 4.2 / 38.0).powf(-19.0);
        assert!((f_survival(4.2, 2, 38) - exact).abs() < 1e-13 * exact.max(1e-3));
    }

    #[test]
    fn a_just_identified_fit_is_least_squares_on_exact_data() {
        // F = 2 x1 - 3 x2 exactly: the moments vanish and theta is exact
        let x1: Vec<f64> = (0..100).map(|k| (k as f64 * 0.1).sin()).collect();
        let x2: Vec<f64> = (0..100).map(|k| (k as f64 * 0.37).cos()).collect();
        let f: Vec<f64> = x1.iter().zip(&x2).map(|(a, b)| 2.0 * a - 3.0 * b).collect();
        let cols = vec![x1, x2];
        let a = cross(&cols, &cols);
        let b = project(&cols, &f);
        let w = inverse_spd(&a).unwrap();
        let (theta, g) = solve(&a, &b, &w).unwrap();
        assert!((theta[0] - 2.0).abs() < 1e-12 && (theta[1] + 3.0).abs() < 1e-12);
        assert!(g.norm() < 1e-12);
    }
}
