//! What the model misses: tests of the fit's residual, each calibrated, the way an engineer
//! looks at it (MATLAB's `resid`, Ljung's book).
//!
//! Under the model the residual `e_j` of the two-sample equation holds only the sensor
//! noise, differenced over the samples `j + d - 1 ..= j + d + 1`, so it is uncorrelated with
//! anything the noise of those samples does not reach: a function of the reference, the
//! command two or more samples back, the residual itself three or more samples back. Each
//! test takes a set `x_j` of such signals and asks whether `g = sum_j x_j e_j / R` is zero.
//! Since the estimates were fitted to the same data, `g` is tested through the adjusted
//! series `h_j = (x_j - G_x P z_j) e_j` (`G_x` the derivative of `g` in the parameters and the
//! lag, `P = (G' W G)^-1 G' W` the fit's map from the moments to the estimates, `z_j` the
//! instruments), whose mean is `g` to first order and whose batch means are independent
//! under the model: Hotelling's `T^2` over 40 batches gives an exact F test.
//!
//! | test | signals `x_j` | what it finds | biases |
//! |---|---|---|---|
//! | velocity | `tanh(v / v_c)` (the model without friction: its `v_c`, else 10 times it), `v |v|` | friction the model does not hold, or a drag that grows with speed | damping, constant |
//! | position | `sin, cos(2 pi q / p)` for candidate periods `p` (a scan over position; the smallest p-value times the number of periods) | a force periodic in position (cogging), naming the period | mass, stiffness |
//! | command | `u` 2, 3, 4, 6, 8, 12, 16 and 24 samples back | dynamics the model does not hold (a resonance, a longer lag) | mass, lag, delay |
//! | residual | the residual 3 to 8 samples back | a slow force the model does not hold | the intervals |
//!
//! The signals are the reference's (or, without one, the measurement's 3 samples back, as
//! the instruments). The tests and Hansen's J share the level: each is rejected at
//! `REJECT_P / (number of tests)` (Bonferroni), so the model is rejected at most at
//! `REJECT_P` when it holds.

use super::gmm;

/// The batches of the F test.
pub const BATCHES: usize = 40;
/// The lags of the command test (samples).
pub const COMMAND_LAGS: [usize; 8] = [2, 3, 4, 6, 8, 12, 16, 24];
/// The lags of the residual test (samples).
pub const RESIDUAL_LAGS: [usize; 6] = [3, 4, 5, 6, 7, 8];
/// The most candidate periods of the position scan.
pub const MAX_PERIODS: usize = 128;

/// One test of the residual.
#[derive(Clone, Debug, PartialEq)]
pub struct Test {
    /// `velocity`, `position`, `command` or `residual`
    pub name: &'static str,
    /// the F statistic
    pub statistic: f64,
    /// its degrees of freedom
    pub dof: (usize, usize),
    /// the p-value (for the position scan: the smallest over the periods times their
    /// number, at most 1)
    pub p: f64,
    /// the position scan's period of the smallest p-value (m)
    pub period: Option<f64>,
    /// the position scan's periods, longest and shortest (m): a period outside them is not
    /// tested (the scan holds at most [`MAX_PERIODS`], from half the travel down)
    pub scanned: Option<(f64, f64)>,
}

/// What the tests found.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnosis {
    /// every test
    pub tests: Vec<Test>,
    /// the level each test is rejected at: `REJECT_P` over the number of tests with J
    pub level: f64,
}

impl Diagnosis {
    /// The tests rejected at [`Diagnosis::level`].
    pub fn rejected(&self) -> impl Iterator<Item = &Test> {
        self.tests.iter().filter(move |t| t.p < self.level)
    }

    /// One sentence per rejected test: what was found, which estimates it biases, what to
    /// do.
    pub fn findings(&self) -> Vec<String> {
        self.rejected()
            .map(|t| match t.name {
                "velocity" => format!(
                    "a force that depends on the velocity's sign or size (p = {:.1e}): friction or a drag the model does not hold, which biases the damping and the constant; fit friction (drop --no-friction, or set --coulomb-velocity)",
                    t.p
                ),
                "position" => {
                    let p = t.period.unwrap_or(f64::NAN);
                    // three significant digits
                    let digits = (2.0 - p.log10().floor()).clamp(0.0, 12.0) as usize;
                    format!(
                        "a force periodic in position with period {:.1} mm (p = {:.1e}), which biases the mass and the stiffness: rerun with --ripple-period {:.*}",
                        1e3 * p,
                        t.p,
                        digits,
                        p
                    )
                }
                "command" => format!(
                    "the residual follows the command 2 to 24 samples back (p = {:.1e}): dynamics the model does not hold (a resonance, a longer lag; or the loop's answer to another force found here), which bias the mass, the lag and the delay",
                    t.p
                ),
                _ => format!(
                    "the residual is correlated with itself 3 to 8 samples back (p = {:.1e}), beyond the noise's reach: a slow force the model does not hold; the intervals do not hold its bias",
                    t.p
                ),
            })
            .collect()
    }
}

/// What the tests need from the fit at its delay.
pub(crate) struct Basis<'a> {
    /// the residual per row (0 where a row is not used)
    pub e: &'a [f64],
    /// whether each row entered the fit
    pub used: &'a [bool],
    /// the fit's regressors (scaled as the parameters were fitted)
    pub phi: &'a [Vec<f64>],
    /// the target's derivative in the lag per row
    pub df: &'a [f64],
    /// `P z_j` per row: one series per parameter and the lag
    pub pz: Vec<Vec<f64>>,
}

impl Basis<'_> {
    /// The F test of `x` (columns over the rows, zero where a row is not used): `None`
    /// when the adjusted series' covariance is singular (a signal the model already holds).
    fn test(&self, mut x: Vec<Vec<f64>>) -> Option<(f64, (usize, usize), f64)> {
        super::equation::zero_unused(&mut x, self.used);
        let m = x.len();
        let rows = self.e.len();
        // G_x = [-X' Phi, X' dF] / R; then h_j = (x_j - G_x P z_j) e_j
        let r = rows as f64;
        let gx: Vec<Vec<f64>> = x
            .iter()
            .map(|c| {
                self.phi
                    .iter()
                    .map(|p| -gmm::dot(c, p) / r)
                    .chain([gmm::dot(c, self.df) / r])
                    .collect()
            })
            .collect();
        let len = rows / BATCHES;
        let mut means = vec![vec![0.0; m]; BATCHES];
        for (b, mean) in means.iter_mut().enumerate() {
            for j in b * len..(b + 1) * len {
                if !self.used[j] {
                    continue;
                }
                for (i, c) in x.iter().enumerate() {
                    let adjust: f64 = gx[i].iter().zip(&self.pz).map(|(g, q)| g * q[j]).sum();
                    mean[i] += (c[j] - adjust) * self.e[j];
                }
            }
            mean.iter_mut().for_each(|v| *v /= len as f64);
        }
        hotelling(&means)
    }
}

/// Hotelling's one-sample test that the batch means' mean is zero: `(F, dof, p)`, `None`
/// when their covariance is singular.
fn hotelling(means: &[Vec<f64>]) -> Option<(f64, (usize, usize), f64)> {
    let b = means.len();
    let m = means[0].len();
    if b <= m + 1 {
        return None;
    }
    let bar: Vec<f64> = (0..m)
        .map(|i| means.iter().map(|v| v[i]).sum::<f64>() / b as f64)
        .collect();
    let s = nalgebra::DMatrix::from_fn(m, m, |i, k| {
        means
            .iter()
            .map(|v| (v[i] - bar[i]) * (v[k] - bar[k]))
            .sum::<f64>()
            / (b - 1) as f64
    });
    // scaled to unit diagonal: a signal the fit already holds leaves an exact 0
    let d: Vec<f64> = (0..m).map(|i| s[(i, i)].sqrt()).collect();
    if d.iter().any(|&v| !(v > 0.0)) {
        return None;
    }
    let corr = nalgebra::DMatrix::from_fn(m, m, |i, k| s[(i, k)] / (d[i] * d[k]));
    if corr.clone().symmetric_eigen().eigenvalues.min() < 1e-10 {
        return None;
    }
    let inv = gmm::inverse_spd(&corr)?;
    let v = nalgebra::DVector::from_iterator(m, (0..m).map(|i| bar[i] / d[i]));
    let t2 = b as f64 * (v.transpose() * inv * v)[(0, 0)];
    let f = (b - m) as f64 / (m as f64 * (b - 1) as f64) * t2;
    let dof = (m, b - m);
    Some((f, dof, gmm::f_survival(f, dof.0, dof.1)))
}

/// The signals the tests are made of: from the reference `p` (position per sample) or the
/// lagged measurement, the command and the residual, over the equation's rows.
pub(crate) struct Signals<'a> {
    /// the driving position per sample (the reference, or the measurement 3 samples back)
    pub position: Vec<f64>,
    /// the command per sample
    pub u: &'a [f64],
    /// the first row's sample index
    pub first: usize,
    /// the sample time (s)
    pub sample_time: f64,
    /// the model's friction velocity, `None` without friction
    pub coulomb_velocity: Option<f64>,
    /// the model's ripple period, whose harmonics the scan leaves out
    pub ripple: Option<(f64, usize)>,
}

/// Adds a test's result, when it has one.
fn push(tests: &mut Vec<Test>, name: &'static str, result: Option<(f64, (usize, usize), f64)>) {
    if let Some((statistic, dof, p)) = result {
        tests.push(Test {
            name,
            statistic,
            dof,
            p,
            period: None,
            scanned: None,
        });
    }
}

/// Runs every test; the level is `REJECT_P` shared by them and J.
pub(crate) fn diagnose(basis: &Basis<'_>, sig: &Signals<'_>) -> Diagnosis {
    let rows = basis.e.len();
    let t = sig.sample_time;
    let p = &sig.position;
    let row = |j: usize| j + sig.first;
    let vel: Vec<f64> = (0..rows)
        .map(|j| (p[row(j) + 1] - p[row(j) - 1]) / (2.0 * t))
        .collect();
    let pos: Vec<f64> = (0..rows).map(|j| p[row(j)]).collect();
    let mut tests = Vec::new();
    // velocity
    let v_rms = (gmm::dot(&vel, &vel) / rows as f64).sqrt().max(1e-300);
    let vc = sig.coulomb_velocity.map_or(1e-3, |v| 10.0 * v);
    let velocity = vec![
        vel.iter().map(|v| (v / vc).tanh()).collect(),
        vel.iter().map(|v| v * v.abs() / (v_rms * v_rms)).collect(),
    ];
    push(&mut tests, "velocity", basis.test(velocity));
    // position: periods from 8 samples' travel at the top speed (or 1e-6 m) to half the
    // travel, spaced by a quarter of a cycle over the travel
    let (lo, hi) = pos
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let travel = hi - lo;
    let v_max = vel.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // in the spatial frequency 1 / p, equal steps of half a cycle over the travel (a period
    // between two of them drifts by at most a quarter cycle from the nearer), from 2 / travel
    // to 8 samples' travel at the top speed (or 1e-6 m), at most MAX_PERIODS of them
    let step = 0.5 / travel.max(1e-300);
    let shortest = (8.0 * v_max * t).max(1e-6);
    let harmonic = |k: f64| -> Option<(f64, (usize, usize), f64)> {
        let w = std::f64::consts::TAU * k;
        basis.test(vec![
            pos.iter().map(|q| (w * q).sin()).collect(),
            pos.iter().map(|q| (w * q).cos()).collect(),
        ])
    };
    let mut scan: Option<(f64, (usize, usize), f64, f64)> = None;
    let mut periods = 0;
    let mut k = 4.0 * step;
    while travel > 0.0 && k <= 1.0 / shortest && periods < MAX_PERIODS {
        // the model's own ripple harmonics are left out
        let modelled = sig
            .ripple
            .is_some_and(|(pitch, h)| (1..=h).any(|i| (k - i as f64 / pitch).abs() < 0.5 * step));
        if !modelled {
            periods += 1;
            if let Some((f, dof, pv)) = harmonic(k) {
                if scan.is_none_or(|s| pv < s.2) {
                    scan = Some((f, dof, pv, k));
                }
            }
        }
        k += step;
    }
    // the period named: the residual's periodogram over position, largest within a step
    // of the scan's (65 points; the test's adjustment moves its own peak towards what the
    // stiffness and the mass absorb)
    if let Some(best) = scan {
        let power = |k: f64| {
            let w = std::f64::consts::TAU * k;
            let (mut c, mut s) = (0.0, 0.0);
            for (q, e) in pos.iter().zip(basis.e) {
                c += e * (w * q).cos();
                s += e * (w * q).sin();
            }
            c * c + s * s
        };
        let peak = (0..65)
            .map(|i| best.3 + step * (i as f64 / 32.0 - 1.0))
            .filter(|&k| k > 0.0)
            .max_by(|a, b| power(*a).total_cmp(&power(*b)))
            .unwrap_or(best.3);
        // the p-value stays the scan's (the peak is not a test of its own)
        scan = Some((best.0, best.1, best.2, 1.0 / peak));
    }
    if let Some((f, dof, pv, period)) = scan {
        tests.push(Test {
            name: "position",
            statistic: f,
            dof,
            p: (pv * periods as f64).min(1.0),
            period: Some(period),
            scanned: Some((1.0 / (4.0 * step), 1.0 / (k - step))),
        });
    }
    // the command and the residual, back in time
    let back = |v: &dyn Fn(usize) -> f64, lag: usize| -> Vec<f64> {
        (0..rows)
            .map(|j| if j >= lag { v(j - lag) } else { 0.0 })
            .collect()
    };
    let u_row = |j: usize| sig.u[row(j)];
    let command = COMMAND_LAGS.iter().map(|&l| back(&u_row, l)).collect();
    push(&mut tests, "command", basis.test(command));
    let e_row = |j: usize| basis.e[j];
    let residual = RESIDUAL_LAGS.iter().map(|&l| back(&e_row, l)).collect();
    push(&mut tests, "residual", basis.test(residual));
    let level = super::plant_file::REJECT_P / (tests.len() + 1) as f64;
    Diagnosis { tests, level }
}
