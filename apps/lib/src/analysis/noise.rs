//! The RMS position error and force that white sensor noise causes in the sampled loop,
//! from the Stein equation of the closed loop in its shifted form.
//!
//! With `nu[k]` independent, zero mean, standard deviation `sigma`, the stationary state
//! covariance of `z[k+1] = A z[k] + b_nu nu[k]` is `sigma^2 X`, with `X` the solution of
//!
//! ```text
//! X = A X A^T + b_nu b_nu^T,   in the shifted form   D X + X D^T + D X D^T = -b_nu b_nu^T
//! ```
//!
//! (`D = A - I`, built without cancellation: [`super::loop_model::ClosedLoop::a0_shift`]).
//! A fast sampled loop has poles within `1e-6` of `z = 1`, where the plain form must
//! resolve `1 - z_i z_j` against 1 (the doubling `X = sum A^k Q A^kT` once returned a
//! negative position variance there); the shifted form is solved by Bartels-Stewart on the
//! Schur form of the balanced `D` with one step of compensated refinement
//! ([`observer_design::lyapunov::solve_stein_delta_blocks`]). The output `o = c z + d nu`
//! has the variance `sigma^2 (c X c^T + d^2)`: each prediction is computed for a unit
//! sigma and scaled, so it is exactly proportional to sigma.
//!
//! Where the solve's estimated relative error exceeds `1e-8` (a fast loop with a cluster
//! of observer poles), the variances come from the second method instead, the
//! frequency-domain integral `(1 / pi) int_0^pi |H(e^(j theta))|^2 d theta`
//! ([`noise_integral`]); the tests compare the two where both hold. An integral that does
//! not converge, or a variance that comes out negative, is an error
//! ([`LoopError::Unresolved`]), never 0.
//!
//! ```
//! use geso::analysis::{loop_model::AxisLoop, noise::noise_rms};
//! let cl = AxisLoop::paper(1.0, Some(50e-6)).unwrap().sampled().unwrap();
//! let n = noise_rms(&cl, 1e-9).unwrap();
//! // the loop passes the noise to the position, attenuated, and to the force
//! assert!(n.position > 0.0 && n.position < 1e-9 && n.force > 0.0);
//! // exactly proportional to sigma: the unit prediction times sigma
//! let unit = noise_rms(&cl, 1.0).unwrap();
//! assert_eq!(n.position, unit.position * 1e-9);
//! ```

use super::loop_model::{ClosedLoop, LoopError};
use faer::Mat;
use serde::Serialize;

/// RMS responses to white sensor noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseRms {
    /// the noise standard deviation (m)
    pub sigma: f64,
    /// RMS true position error (m)
    pub position: f64,
    /// RMS force command (N)
    pub force: f64,
}

/// The RMS position error and force for white sensor noise of standard deviation `sigma`
/// (sampled loops only; the loop must be stable).
pub fn noise_rms(cl: &ClosedLoop, sigma: f64) -> Result<NoiseRms, LoopError> {
    if cl.sample_time.is_none() {
        return Err(LoopError::Parameter {
            name: "noise",
            value: sigma,
            rule: "white sensor noise is defined for the sampled loop only",
        });
    }
    if !(sigma.is_finite() && sigma >= 0.0) {
        return Err(LoopError::Parameter {
            name: "noise",
            value: sigma,
            rule: "must be a finite number >= 0 (m)",
        });
    }
    if !cl.is_stable() {
        return Err(LoopError::Unstable);
    }
    let unit = unit_noise_variances(cl)?;
    Ok(NoiseRms {
        sigma,
        position: unit[0].sqrt() * sigma,
        force: unit[1].sqrt() * sigma,
    })
}

/// The variances of the position and the force for unit white sensor noise (m^2 and N^2
/// per m^2): the shifted Stein equation where its estimated error is below `1e-8`, else
/// the frequency-domain integral ([`noise_integral`]).
pub fn unit_noise_variances(cl: &ClosedLoop) -> Result<[f64; 2], LoopError> {
    match stein_noise_variances(cl) {
        Ok((v, err)) if err <= 1e-8 => Ok(v),
        _ => noise_integral(cl),
    }
}

/// The frequency-domain integral of the noise variances, `(1 / pi) int_0^pi |H(e^(j
/// theta))|^2 d theta` for the position and the force (the second method): adaptive
/// Gauss-Kronrod (7-15) on `ln theta`, the interval split at every pole's angle and at
/// the angle plus and minus its distance to the circle (so that no resonance falls between
/// nodes), each evaluation a Hessenberg solve in the shifted form. An integral whose
/// error estimate exceeds `1e-6` of it, or that needs more than 400 000 evaluations, is an
/// error.
pub fn noise_integral(cl: &ClosedLoop) -> Result<[f64; 2], LoopError> {
    use super::hessenberg::HessenbergTransfer;
    use num_complex::Complex64;
    let n = cl.a.nrows();
    let d = cl.shifted_at(cl.eps)?;
    let b: Vec<f64> = (0..n).map(|i| cl.b[(i, 3)]).collect();
    let rows = [1, 2];
    let tf: Vec<HessenbergTransfer> = rows
        .iter()
        .map(|&r| {
            let c: Vec<f64> = (0..n).map(|j| cl.c[(r, j)]).collect();
            HessenbergTransfer::new(&d, &b, &c)
        })
        .collect();
    let f = |theta: f64| -> [f64; 2] {
        let half = 0.5 * theta;
        let zm1 = Complex64::new(-2.0 * half.sin().powi(2), theta.sin());
        std::array::from_fn(|k| (tf[k].at(zm1) + cl.d[(rows[k], 3)]).norm_sqr())
    };
    // breakpoints in (0, pi]: the poles' angles and their distances to the circle
    let poles = d.eigenvalues().map_err(|_| LoopError::Eigen)?;
    let mut cuts: Vec<f64> = Vec::new();
    for delta in poles {
        let z = delta + 1.0;
        let (angle, dist) = (z.arg().abs(), (1.0 - z.norm()).abs().max(1e-300));
        cuts.extend([angle, angle - dist, angle + dist, dist]);
    }
    let pi = std::f64::consts::PI;
    cuts.retain(|&c| c.is_finite() && c > 1e-300 && c < pi);
    cuts.push(pi);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
    let first = cuts[0] * 1e-6;
    // [0, first]: flat there (far below every pole's scale), the trapezoid of its ends
    let (f0, f1) = (f(0.0), f(first));
    let mut total = [0.5 * first * (f0[0] + f1[0]), 0.5 * first * (f0[1] + f1[1])];
    let mut error = [0.0; 2];
    let mut evaluations = 0usize;
    let mut stack: Vec<(f64, f64, usize)> = Vec::new();
    let mut lo = first.ln();
    for &c in &cuts {
        stack.push((lo, c.ln(), 0));
        lo = c.ln();
    }
    let mut pending = Vec::new();
    while let Some((a, bnd, depth)) = stack.pop() {
        let (k, g) = gauss_kronrod(
            &|u: f64| {
                let t = u.exp();
                let v = f(t);
                [v[0] * t, v[1] * t]
            },
            a,
            bnd,
        );
        evaluations += 15;
        if evaluations > 400_000 {
            return Err(LoopError::Unresolved(
                "the noise integral did not converge within 400 000 evaluations".into(),
            ));
        }
        let e = [(k[0] - g[0]).abs(), (k[1] - g[1]).abs()];
        pending.push((a, bnd, depth, k, e));
        // refine later, against the running total
        if stack.is_empty() {
            let sum: [f64; 2] = pending
                .iter()
                .fold(total, |s, p| [s[0] + p.3[0], s[1] + p.3[1]]);
            for (a, bnd, depth, k, e) in pending.drain(..) {
                let split = (0..2).any(|i| e[i] > 1e-10 * sum[i]) && depth < 60;
                if split {
                    let mid = 0.5 * (a + bnd);
                    stack.push((a, mid, depth + 1));
                    stack.push((mid, bnd, depth + 1));
                } else {
                    for i in 0..2 {
                        total[i] += k[i];
                        error[i] += e[i];
                    }
                }
            }
        }
    }
    let out = [total[0] / pi, total[1] / pi];
    for i in 0..2 {
        if !(out[i].is_finite() && error[i] <= 1e-6 * total[i]) {
            return Err(LoopError::Unresolved(format!(
                "the noise integral's error estimate {:e} exceeds 1e-6 of it",
                error[i] / total[i]
            )));
        }
    }
    Ok(out)
}

/// Gauss-Kronrod 7-15 of the two integrands over `[a, b]`: `(Kronrod, Gauss)`.
fn gauss_kronrod(f: &impl Fn(f64) -> [f64; 2], a: f64, b: f64) -> ([f64; 2], [f64; 2]) {
    const X: [f64; 8] = [
        0.991_455_371_120_812_6,
        0.949_107_912_342_758_5,
        0.864_864_423_359_769_1,
        0.741_531_185_599_394_4,
        0.586_087_235_467_691_1,
        0.405_845_151_377_397_2,
        0.207_784_955_007_898_5,
        0.0,
    ];
    const WK: [f64; 8] = [
        0.022_935_322_010_529_22,
        0.063_092_092_629_978_55,
        0.104_790_010_322_250_2,
        0.140_653_259_715_525_9,
        0.169_004_726_639_267_9,
        0.190_350_578_064_785_4,
        0.204_432_940_075_298_9,
        0.209_482_141_084_728,
    ];
    const WG: [f64; 4] = [
        0.129_484_966_168_869_7,
        0.279_705_391_489_276_7,
        0.381_830_050_505_118_9,
        0.417_959_183_673_469_4,
    ];
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    let mut k = [0.0; 2];
    let mut g = [0.0; 2];
    for (i, &x) in X.iter().enumerate() {
        let pts: &[f64] = if x == 0.0 { &[0.0] } else { &[x, -x] };
        for &p in pts {
            let v = f(c + h * p);
            for j in 0..2 {
                k[j] += WK[i] * v[j];
                if i % 2 == 1 {
                    g[j] += WG[i / 2] * v[j];
                }
            }
        }
    }
    ([k[0] * h, k[1] * h], [g[0] * h, g[1] * h])
}

/// The variances for unit noise from the shifted Stein equation, with the solver's
/// estimated relative error.
pub fn stein_noise_variances(cl: &ClosedLoop) -> Result<([f64; 2], f64), LoopError> {
    let n = cl.a.nrows();
    let d = cl.shifted_at(cl.eps)?;
    let b = Mat::from_fn(n, 1, |i, _| cl.b[(i, 3)]);
    let q = &b * b.transpose();
    // Phi^T P Phi - P = -Q with Phi = A^T: P = A P A^T + Q, D = Phi - I = (A - I)^T
    let dt = d.transpose().to_owned();
    let sol = observer_design::lyapunov::solve_stein_delta_blocks(&[dt.as_ref()], q.as_ref())
        .map_err(|e| LoopError::Unresolved(format!("the noise covariance: {e}")))?;
    let x = sol.p;
    let variance = |row: usize, name: &str| -> Result<f64, LoopError> {
        let c = Mat::from_fn(1, n, |_, j| cl.c[(row, j)]);
        let v = (&c * &x * c.transpose())[(0, 0)] + cl.d[(row, 3)].powi(2);
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(LoopError::Unresolved(format!(
                "the {name} variance from sensor noise came out as {v:e}: the covariance is not accurate enough"
            )))
        }
    };
    Ok((
        [variance(1, "position")?, variance(2, "force")?],
        sol.forward_error_estimate,
    ))
}
