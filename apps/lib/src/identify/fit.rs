//! The fit: the delay and the lag by the model test, the rest by efficient GMM, and the
//! intervals from the moments' long-run covariance.
//!
//! 1. For every delay `0..=max_delay` and every lag on a grid (0 and 0.01 T .. 20 T, its
//!    top grown 4x while the best lag lies on it, up to [`MAX_LAG_SAMPLES`] or 1 s, beyond
//!    which the lag is refused, never capped), the two-stage least-squares fit and its
//!    objective; the smallest gives a first delay and lag.
//! 2. At that delay, the moments' long-run covariance `S` from the first fit's residuals,
//!    then at every delay the lag that minimizes Hansen's `J = R g' S^-1 g` (golden section
//!    on the grid's best bracket) with the other unknowns in closed form. The delay is the
//!    one of the smallest `J` (the criterion the report prints); when that is not the first
//!    delay, `S` is made again there (at most 3 rounds).
//! 3. The delays the data do not reject: `J` below the chi-square point at the level, or
//!    within `z^2` of the smallest. One alone, and the delay is decided; more, and it is
//!    not: every interval is then the hull of the intervals at each of them.
//! 4. At a delay, the covariance of (theta, lag) from `(G' S^-1 G)^-1 / R`, `G` the
//!    moments' Jacobian (the lag's column by a central difference), as the sandwich
//!    `(G' W G)^-1 G' W S_flat W G (G' W G)^-1 / R` with `W = S^-1` Parzen's and `S_flat`
//!    the flat-top kernel's estimate where its variances are positive
//!    ([`gmm::long_run_covariance`] says why); the lag's interval is the profile
//!    `{tau : J(tau) - J(tau_hat) <= z^2}`, which stays honest at the boundary `tau = 0`.

use super::diagnose;
use super::equation::{self, Instruments, Structure};
use super::gmm;
use super::record::Record;
use super::IdentifyError;
use nalgebra::{DMatrix, DVector};

/// The top of the first lag grid, in sample times: it grows 4x while the best lag lies on
/// it, up to [`MAX_LAG_SAMPLES`].
pub const INITIAL_LAG_SAMPLES: f64 = 20.0;
/// The longest lag the fit represents, in sample times (and at most 1 s, the plant file's
/// range): a lag the record does not bound below it is refused, not capped.
pub const MAX_LAG_SAMPLES: f64 = 1000.0;

/// The longest lag the fit represents at the sample time `t`, in sample times.
fn max_lag_samples(t: f64) -> f64 {
    MAX_LAG_SAMPLES.min(1.0 / t)
}

/// The chi-square quantile at `p` with `k` degrees of freedom (bisection on the survival).
pub fn chi_square_quantile(p: f64, k: usize) -> f64 {
    let (mut lo, mut hi) = (0.0, 10.0 * k as f64 + 100.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if 1.0 - gmm::chi_square_survival(mid, k) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Hansen's J of the fit to a target with the weight `w`.
fn hansen(tg: &Target, d: &Delay, w: &DMatrix<f64>, rows: usize) -> f64 {
    gmm::solve(&d.zphi, &tg.zf, w)
        .map(|(_, g)| rows as f64 * (g.transpose() * w * &g)[(0, 0)])
        .unwrap_or(f64::INFINITY)
}

/// The efficient fit at one delay.
struct AtDelay {
    estimates: Vec<Estimate>,
    lag: Estimate,
    covariance: DMatrix<f64>,
    flat_top: bool,
    j: f64,
    residual: Vec<f64>,
    target: Target,
    /// the target's derivative in the lag per row
    df: Vec<f64>,
    /// `P z_j` per row, `P = (G' W G)^-1 G' W`: one series per parameter and the lag
    pz: Vec<Vec<f64>>,
}

enum AtDelayError {
    /// the lag's interval reaches the longest lag
    TooLong,
    /// the information matrix is singular
    Singular,
}

/// The lag by Hansen's J at the delay `d` with the weight `w2`, the covariance of (theta,
/// lag) as the sandwich, and the lag's profile interval, its top grown (4x) up to `longest`
/// samples while J stays below the limit there.
#[allow(clippy::too_many_arguments)]
fn at_delay(
    rec: &Record,
    s: &Structure,
    z: &[Vec<f64>],
    used: &[bool],
    d: &Delay,
    names: &[String],
    w2: &DMatrix<f64>,
    long_run: &gmm::LongRun,
    grid: &[f64],
    longest: f64,
    zq: f64,
) -> Result<AtDelay, AtDelayError> {
    let t = rec.sample_time;
    let rows = z[0].len();
    let mut crit = |tau: f64| hansen(&target(rec, s, z, used, tau), d, w2, rows);
    let (tau, j) = minimize_lag(grid, &mut crit);
    let tg = target(rec, s, z, used, tau);
    let (theta, _) = gmm::solve(&d.zphi, &tg.zf, w2).ok_or(AtDelayError::Singular)?;
    // covariance: G = [-A, dZ'F/dtau]
    let h = (1e-3 * tau).max(1e-4 * t);
    let (lo, hi) = ((tau - h).max(0.0), tau + h);
    let (t_hi, t_lo) = (target(rec, s, z, used, hi), target(rec, s, z, used, lo));
    let dzf = (&t_hi.zf - &t_lo.zf) / (hi - lo);
    let df: Vec<f64> = t_hi
        .f
        .iter()
        .zip(&t_lo.f)
        .map(|(a, b)| (a - b) / (hi - lo))
        .collect();
    let k = names.len();
    let mut g = DMatrix::zeros(z.len(), k + 1);
    g.view_mut((0, 0), (z.len(), k)).copy_from(&(-&d.zphi));
    g.set_column(k, &dzf);
    let info = g.transpose() * w2 * &g;
    let info_inverse = gmm::inverse_spd(&info).ok_or(AtDelayError::Singular)?;
    let p = &info_inverse * g.transpose() * w2;
    let pz: Vec<Vec<f64>> = (0..k + 1)
        .map(|i| {
            (0..rows)
                .map(|j| (0..z.len()).map(|l| p[(i, l)] * z[l][j]).sum())
                .collect()
        })
        .collect();
    // the sandwich with the flat top's long-run covariance (the weight stays Parzen's):
    // `(G' W G)^-1 G' W S_flat W G (G' W G)^-1`, where every variance it gives is positive
    let wg = w2 * &g;
    let sandwich = &info_inverse * (wg.transpose() * &long_run.flat_top * &wg) * &info_inverse;
    let flat_top = (0..k + 1).all(|i| sandwich[(i, i)] > 0.0);
    let cov_scaled = if flat_top { sandwich } else { info_inverse } / rows as f64;
    // the regressors were scaled to unit RMS; the lag was not
    let unscale = DVector::from_iterator(k + 1, d.scale.iter().copied().chain([1.0]));
    let covariance = DMatrix::from_fn(k + 1, k + 1, |i, jj| {
        cov_scaled[(i, jj)] * unscale[i] * unscale[jj]
    });
    let estimates = (0..k)
        .map(|i| Estimate::symmetric(theta[i] * d.scale[i], covariance[(i, i)].sqrt(), zq))
        .collect();
    // the lag's profile interval
    let limit = j + zq * zq;
    let bisect = |mut inside: f64, mut outside: f64, crit: &mut dyn FnMut(f64) -> f64| {
        for _ in 0..50 {
            let mid = 0.5 * (inside + outside);
            if crit(mid) <= limit {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        inside
    };
    let low = if tau == 0.0 || crit(0.0) <= limit {
        0.0
    } else {
        bisect(tau, 0.0, &mut crit)
    };
    let mut top = grid[grid.len() - 1].max(tau);
    while crit(top) <= limit {
        if top >= longest * t {
            return Err(AtDelayError::TooLong);
        }
        top = (4.0 * top).min(longest * t);
    }
    let high = bisect(tau, top, &mut crit);
    let residual = residual(&tg, d, &theta);
    Ok(AtDelay {
        estimates,
        lag: Estimate {
            value: tau,
            low,
            high,
        },
        covariance,
        flat_top,
        j,
        residual,
        target: tg,
        df,
        pz,
    })
}

/// One fitted number with its interval.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Estimate {
    /// the estimate
    pub value: f64,
    /// the interval's lower end
    pub low: f64,
    /// the interval's upper end
    pub high: f64,
}

impl Estimate {
    fn symmetric(value: f64, sd: f64, z: f64) -> Self {
        Self {
            value,
            low: value - z * sd,
            high: value + z * sd,
        }
    }

    /// Whether `x` is inside the interval.
    pub fn holds(&self, x: f64) -> bool {
        self.low <= x && x <= self.high
    }
}

/// What the fit returns, in the units of the plant file.
#[derive(Clone, Debug)]
pub struct Fit {
    /// the parameter names ([`equation::parameter_names`]) with their estimates
    pub parameters: Vec<(String, Estimate)>,
    /// the joint covariance of the parameters (their order) and the lag (last)
    pub covariance: DMatrix<f64>,
    /// the current-loop lag (s)
    pub lag: Estimate,
    /// the sensor delay (samples): the one of the smallest J in `delay_j`
    pub delay: usize,
    /// the delays the data do not reject (J below the chi-square point at the level, or
    /// within `z^2` of the smallest): more than one, and the delay is not decided; the
    /// intervals then hold the estimates at each
    pub consistent_delays: Vec<usize>,
    /// Hansen's J at each delay tried, with the chosen delay's weight
    pub delay_j: Vec<f64>,
    /// how the instruments were made
    pub instruments: Instruments,
    /// Hansen's J at the estimate, its degrees of freedom and its p-value
    pub j: (f64, usize, f64),
    /// the long-run covariance's bandwidth (samples)
    pub bandwidth: usize,
    /// whether the intervals are the flat-top kernel's sandwich (else Parzen's, where the
    /// sandwich is not positive)
    pub flat_top: bool,
    /// the residual force: RMS (N) and the share of the force's variance explained
    pub residual_rms: f64,
    /// `1 - var(residual) / var(force)`
    pub explained: f64,
    /// the residual series (N), for the noise estimate
    pub residual: Vec<f64>,
    /// the equation's force per row (N): the command's mean after the lag
    pub force: Vec<f64>,
    /// the rows used
    pub rows: usize,
    /// whether each row of the equation entered the fit (not when a command it holds was
    /// saturated: [`super::record::Record::excluded`]); the residual is 0 where it did not
    pub used: Vec<bool>,
    /// the residual's tests ([`diagnose`])
    pub diagnosis: diagnose::Diagnosis,
    /// the fit in percent on the record's last 30 % by the model fitted to its first 70 %,
    /// and on that first part ([`super::holdout`]); `None` for a record too short to split
    pub holdout: Option<(f64, f64)>,
}

/// The data of one delay: regressors scaled to unit RMS and their cross products with the
/// instruments.
struct Delay {
    phi: Vec<Vec<f64>>,
    scale: Vec<f64>,
    zphi: DMatrix<f64>,
}

/// The fit's moments at one lag: the target rows and `Z' F / R`.
struct Target {
    f: Vec<f64>,
    zf: DVector<f64>,
}

fn target(rec: &Record, s: &Structure, z: &[Vec<f64>], used: &[bool], tau: f64) -> Target {
    let all = equation::mean_force(&rec.u, rec.sample_time, tau);
    let mut f = vec![all[equation::rows(rec.len(), s)].to_vec()];
    equation::zero_unused(&mut f, used);
    let f = f.pop().expect("one column");
    let zf = gmm::project(z, &f);
    Target { f, zf }
}

fn residual(t: &Target, d: &Delay, theta: &DVector<f64>) -> Vec<f64> {
    let mut e = t.f.clone();
    for (c, th) in d.phi.iter().zip(theta.iter()) {
        e.iter_mut().zip(c).for_each(|(e, x)| *e -= th * x);
    }
    e
}

/// Golden-section minimum of `f` over `[a, b]`.
fn golden(mut a: f64, mut b: f64, f: &mut impl FnMut(f64) -> f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..60 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
        if (b - a).abs() <= 1e-9 * b.abs().max(1e-300) {
            break;
        }
    }
    0.5 * (a + b)
}

/// The lags of a search: 0 and 0.01 T .. `top` T, geometrically.
fn lag_grid(t: f64, top: f64) -> Vec<f64> {
    let n = 49;
    let (lo, hi) = (0.01f64.ln(), top.ln());
    std::iter::once(0.0)
        .chain((0..n).map(|i| t * (lo + (hi - lo) * i as f64 / (n - 1) as f64).exp()))
        .collect()
}

/// Minimizes `crit` over the lag: the grid, then golden section between the best point's
/// neighbours (the lags are searched in `ln`, 0 between 0 and the first grid point).
fn minimize_lag(grid: &[f64], crit: &mut impl FnMut(f64) -> f64) -> (f64, f64) {
    let values: Vec<f64> = grid.iter().map(|&tau| crit(tau)).collect();
    let best = (0..grid.len())
        .min_by(|&a, &b| values[a].total_cmp(&values[b]))
        .expect("a grid");
    let lo = grid[best.saturating_sub(1)];
    let hi = grid[(best + 1).min(grid.len() - 1)];
    let tau = if best <= 1 {
        golden(0.0, hi, crit)
    } else {
        golden(lo.ln(), hi.ln(), &mut |x| crit(x.exp())).exp()
    };
    let v = crit(tau);
    if v <= values[best] {
        (tau, v)
    } else {
        (grid[best], values[best])
    }
}

/// Fits the structure to the record at the confidence level (0.5 .. 0.999).
pub fn fit(rec: &Record, s: &Structure, confidence: f64) -> Result<Fit, IdentifyError> {
    let mut f = fit_without_checks(rec, s, confidence)?;
    f.holdout = super::holdout::holdout(rec, s, confidence);
    Ok(f)
}

/// [`fit`] without the held-out check ([`super::holdout`]), which fits a part of the record.
pub(crate) fn fit_without_checks(
    rec: &Record,
    s: &Structure,
    confidence: f64,
) -> Result<Fit, IdentifyError> {
    let (mut z, instruments) = equation::instruments(rec, s);
    let used = equation::used_rows(rec, s);
    equation::zero_unused(&mut z.cols, &used);
    gmm::unit_rms(&mut z.cols);
    let z = z.cols;
    let zz = gmm::cross(&z, &z);
    let w1 = gmm::inverse_spd(&zz).ok_or_else(|| {
        IdentifyError::NotIdentifiable(match instruments {
            Instruments::Reference => "the reference's signals are linearly dependent: it must accelerate, move at different speeds and cover more than a ripple period".into(),
            Instruments::Lagged => "the measured motion's signals are linearly dependent: the axis must accelerate and move at different speeds".into(),
        })
    })?;
    let names = equation::parameter_names(s);
    // the gain ripple's columns hold the force at the lag of a fit without them
    let force = if s.gain_ripple > 0 {
        let first = fit_without_checks(
            rec,
            &Structure {
                gain_ripple: 0,
                ..s.clone()
            },
            confidence,
        )?;
        Some(equation::mean_force(
            &rec.u,
            rec.sample_time,
            first.lag.value,
        ))
    } else {
        None
    };
    let delays: Vec<Delay> = (0..=s.max_delay)
        .map(|d| {
            let mut phi = equation::regressors(rec, s, d, force.as_deref()).cols;
            equation::zero_unused(&mut phi, &used);
            let scale = gmm::unit_rms(&mut phi);
            let zphi = gmm::cross(&z, &phi);
            Delay { phi, scale, zphi }
        })
        .collect();
    let rows = z[0].len();
    let t = rec.sample_time;
    // 1. two-stage least squares at every delay and lag: its objective `g' (Z'Z/R)^-1 g`,
    // comparable across them because the instruments are the same (Sargan's statistic
    // divides it by each fit's own residual variance, which rewards a bad fit when the
    // sensor noise is small)
    let sargan = |tg: &Target, d: &Delay| -> f64 {
        match gmm::solve(&d.zphi, &tg.zf, &w1) {
            Some((_, g)) => (g.transpose() * &w1 * &g)[(0, 0)],
            None => f64::INFINITY,
        }
    };
    // the grid's top grows (4x) while the best lag lies on it, up to the longest lag
    let longest = max_lag_samples(t);
    let mut top = INITIAL_LAG_SAMPLES.min(longest);
    let (grid, best) = loop {
        let grid = lag_grid(t, top);
        let mut best = (f64::INFINITY, 0, 0.0);
        for &tau in &grid {
            let tg = target(rec, s, &z, &used, tau);
            for (di, d) in delays.iter().enumerate() {
                let v = sargan(&tg, d);
                if v < best.0 {
                    best = (v, di, tau);
                }
            }
        }
        if best.2 < grid[grid.len() - 1] || top >= longest {
            break (grid, best);
        }
        top = (4.0 * top).min(longest);
    };
    if !best.0.is_finite() {
        return Err(IdentifyError::NotIdentifiable(format!(
            "the fit is singular: the data do not separate {}",
            names.join(", ")
        )));
    }
    let too_long = || {
        IdentifyError::NotIdentifiable(format!(
            "the current loop's lag reaches {} s ({} samples), the longest the fit represents (at most 1 s and {MAX_LAG_SAMPLES} samples): the record does not bound it; excite the axis at frequencies near 1 / lag, or sample slower",
            observer_design::limits::num(longest * t),
            observer_design::limits::num(longest)
        ))
    };
    if best.2 >= grid[grid.len() - 1] {
        return Err(too_long());
    }
    // 2. the long-run covariance at a first fit, then Hansen's J at every delay with that
    // weight; the delay is the one of the smallest J (the criterion the report prints),
    // and the weight is made again at it until the choice stays (at most 3 rounds)
    let mut delay = best.1;
    let mut rounds = 0;
    let (long_run, w2, delay_j) = loop {
        let d = &delays[delay];
        let (tau1, _) = minimize_lag(&grid, &mut |tau| sargan(&target(rec, s, &z, &used, tau), d));
        let t1 = target(rec, s, &z, &used, tau1);
        let (theta1, _) = gmm::solve(&d.zphi, &t1.zf, &w1).expect("solved in the search");
        let e1 = residual(&t1, d, &theta1);
        let long_run = gmm::long_run_covariance(&z, &e1);
        let w2 = gmm::inverse_spd(&long_run.parzen).ok_or_else(|| {
            IdentifyError::NotIdentifiable("the moments' covariance is singular: the residual vanishes (noise-free data with nothing unmodelled?)".into())
        })?;
        let delay_j: Vec<f64> = delays
            .iter()
            .map(|dd| {
                minimize_lag(&grid, &mut |tau| {
                    hansen(&target(rec, s, &z, &used, tau), dd, &w2, rows)
                })
                .1
            })
            .collect();
        let smallest = (0..delay_j.len())
            .min_by(|&a, &b| delay_j[a].total_cmp(&delay_j[b]))
            .expect("a delay");
        rounds += 1;
        if smallest == delay || rounds == 3 {
            // the delay of the smallest J printed (after 3 rounds the weight is the last
            // round's: the choice then cycles between delays the data hardly tell apart)
            delay = smallest;
            break (long_run, w2, delay_j);
        }
        delay = smallest;
    };
    let bandwidth = long_run.bandwidth;
    let dof = z.len() - names.len() - 1;
    let zq = gmm::normal_quantile(0.5 + 0.5 * confidence);
    // 3. the delays the data do not reject: J below the chi-square point at the level, or
    // within z^2 of the smallest (the profile rule the lag's interval follows)
    let point = chi_square_quantile(confidence, dof);
    let j_min = delay_j[delay];
    let consistent: Vec<usize> = (0..delay_j.len())
        .filter(|&d| d == delay || delay_j[d] <= point || delay_j[d] - j_min <= zq * zq)
        .collect();
    // 4. the estimates at every consistent delay; the value is the chosen delay's, the
    // interval the hull over them (the delay not decided, its spread is carried)
    let at = |d: usize| -> Result<AtDelay, IdentifyError> {
        at_delay(
            rec, s, &z, &used, &delays[d], &names, &w2, &long_run, &grid, longest, zq,
        )
        .map_err(|e| match e {
            AtDelayError::TooLong => too_long(),
            AtDelayError::Singular => IdentifyError::NotIdentifiable(format!(
                "the lag cannot be told apart from the other unknowns ({}): excite the axis at higher frequencies",
                names.join(", ")
            )),
        })
    };
    let chosen = at(delay)?;
    let mut parameters: Vec<(String, Estimate)> = names
        .iter()
        .zip(&chosen.estimates)
        .map(|(n, e)| (n.clone(), e.clone()))
        .collect();
    let mut lag = chosen.lag.clone();
    for &d in consistent.iter().filter(|&&d| d != delay) {
        let other = at(d)?;
        for ((_, e), o) in parameters.iter_mut().zip(&other.estimates) {
            e.low = e.low.min(o.low);
            e.high = e.high.max(o.high);
        }
        lag.low = lag.low.min(other.lag.low);
        lag.high = lag.high.max(other.lag.high);
    }
    // 5. the residual's tests, at the chosen delay
    let first = equation::rows(rec.len(), s).start;
    let position = match &rec.r {
        Some(r) => r.clone(),
        None => (0..rec.len()).map(|k| rec.y[k.saturating_sub(3)]).collect(),
    };
    let diagnosis = diagnose::diagnose(
        &diagnose::Basis {
            e: &chosen.residual,
            used: &used,
            phi: &delays[delay].phi,
            df: &chosen.df,
            pz: chosen.pz,
        },
        &diagnose::Signals {
            position,
            u: &rec.u,
            first,
            sample_time: t,
            coulomb_velocity: s.coulomb_velocity,
            ripple: s.ripple,
        },
    );
    let (covariance, flat_top, j, e, tg) = (
        chosen.covariance,
        chosen.flat_top,
        chosen.j,
        chosen.residual,
        chosen.target,
    );
    let used_count = used.iter().filter(|&&u| u).count();
    let variance = |x: &[f64]| {
        let n = used_count as f64;
        let mean = x.iter().sum::<f64>() / n;
        let sq = x.iter().zip(&used).filter(|(_, &u)| u);
        sq.map(|(x, _)| (x - mean).powi(2)).sum::<f64>() / n
    };
    let (var_f, var_e) = (variance(&tg.f), variance(&e));
    Ok(Fit {
        parameters,
        covariance,
        lag,
        delay,
        consistent_delays: consistent,
        delay_j,
        instruments,
        j: (j, dof, gmm::chi_square_survival(j, dof)),
        bandwidth,
        flat_top,
        residual_rms: (gmm::dot(&e, &e) / used_count as f64).sqrt(),
        explained: if var_f > 0.0 {
            1.0 - var_e / var_f
        } else {
            0.0
        },
        residual: e,
        force: tg.f,
        rows: used_count,
        used,
        diagnosis,
        holdout: None,
    })
}
