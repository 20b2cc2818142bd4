//! The input-gain error `eps` from a running GESO's disturbance estimate.
//!
//! The observer assumes `q'' = beta u + f` with the model's gain `beta = 1 / M`. When the
//! plant's gain is `eps beta`, its lumped disturbance holds `(eps - 1) beta u` beside the rest,
//! here a constant, a viscous and a spring term:
//!
//! ```text
//! f_hat_k = (eps - 1) beta u_k + c_0 + c_1 v_k + c_2 y_k + e_k
//! ```
//!
//! (`v` the velocity: the observer's estimate when logged, else the central difference of
//! `y`). An axis whose sensor is `d` samples late and whose force follows the command
//! through a lag shows the observer the force `F_seen` of `d` samples before, lagged
//! ([`seen_force`]); the fit then reads `f_hat_k + beta u_k = eps beta F_seen_k + c_0 + ..`,
//! which is the line above when there is neither. The command depends on `f_hat` through the law (`u = M (v_law - f_hat)`), so least
//! squares is biased by the estimate's own noise; with the reference the fit is the
//! instrumental-variable one (exactly identified), the instruments the reference's
//! acceleration, 1, velocity and position, which the noise does not reach. Its interval
//! comes from the moments' long-run covariance (Parzen kernel, [`super::gmm`]). A GESO of
//! order `m` follows a disturbance polynomial of degree below `m` without lag, so the
//! estimate's own dynamics leave a move's slow content in place.
//!
//! ```
//! use geso::identify::trace::{estimate_eps, AxisTrace, Dynamics};
//! // a disturbance estimate that holds 0.3 beta u and a constant: eps = 1.3
//! let (beta, t) = (0.125, 1e-4);
//! let r: Vec<f64> = (0..5000).map(|k| 0.01 * (1.0 - (k as f64 * t * 7.0).cos())).collect();
//! let u: Vec<f64> = (0..5000).map(|k| 8.0 * 0.49 * 0.01 * (k as f64 * t * 7.0).cos() + 0.2).collect();
//! let f_hat: Vec<f64> = u.iter().map(|u| 0.3 * beta * u + 0.01).collect();
//! let trace = AxisTrace { sample_time: t, u, f_hat, y: None, velocity: None, r: Some(r) };
//! let e = estimate_eps(&trace, beta, Dynamics::default(), 0.95).unwrap();
//! assert!((e.eps.value - 1.3).abs() < 1e-9);
//! ```

use super::fit::Estimate;
use super::gmm;
use super::record::{
    check_magnitude, check_time, check_unsaturated, read_csv, BURN_IN, MAX_FORCE, MAX_POSITION,
};
use super::IdentifyError;
use nalgebra::DMatrix;

/// The columns of one axis in a trace, by their CSV names.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TraceColumns {
    /// the axis's name
    pub axis: String,
    /// the time (s)
    pub t: String,
    /// the command the observer was given (N, or N m)
    pub u: String,
    /// the observer's disturbance estimate (in acceleration, `q'' = beta u + f`)
    pub f_hat: String,
    /// the measured position
    pub y: Option<String>,
    /// the observer's velocity estimate
    pub velocity: Option<String>,
    /// the reference position
    pub r: Option<String>,
    /// a 0/1 column that marks saturated samples
    pub saturated: Option<String>,
}

impl TraceColumns {
    /// `t,u,f_hat`, `t,u,f_hat,y` or `t,u,f_hat,y,r` for the axis `axis` (a firmware log's
    /// names, as `--columns` takes them).
    pub fn parse(list: &str, axis: &str) -> Result<Self, IdentifyError> {
        let names: Vec<&str> = list.split(',').map(str::trim).collect();
        if !(3..=5).contains(&names.len()) || names.iter().any(|n| n.is_empty()) {
            return Err(IdentifyError::Columns(format!(
                "{list:?}: give 3 to 5 column names, t,u,f_hat[,y[,r]]"
            )));
        }
        Ok(Self {
            axis: axis.to_string(),
            t: names[0].into(),
            u: names[1].into(),
            f_hat: names[2].into(),
            y: names.get(3).map(|s| s.to_string()),
            velocity: None,
            r: names.get(4).map(|s| s.to_string()),
            saturated: None,
        })
    }

    /// Every axis of a `geso simulate` trace (`tau_r_A`, `f_hat_A`, `y_A`, `qd_hat_A`,
    /// `q_ref_A`, `saturated`).
    pub fn detect(header: &[&str]) -> Result<Vec<Self>, IdentifyError> {
        let has = |n: &str| header.contains(&n);
        let axes: Vec<Self> = header
            .iter()
            .filter_map(|h| h.strip_prefix("f_hat_"))
            .filter(|a| has(&format!("tau_r_{a}")))
            .map(|a| {
                let opt = |n: String| has(&n).then_some(n);
                Self {
                    axis: a.to_string(),
                    t: "t".into(),
                    u: format!("tau_r_{a}"),
                    f_hat: format!("f_hat_{a}"),
                    y: opt(format!("y_{a}")),
                    velocity: opt(format!("qd_hat_{a}")),
                    r: opt(format!("q_ref_{a}")),
                    saturated: opt("saturated".into()),
                }
            })
            .collect();
        if axes.is_empty() {
            return Err(IdentifyError::Columns(format!(
                "the header {:?} is not a geso trace's (tau_r_A, f_hat_A): name the columns with --columns t,u,f_hat[,y[,r]]",
                header.join(",")
            )));
        }
        Ok(axes)
    }
}

/// Keeps the axis named `axis` of a trace's `axes`; the error says which axes there are
/// (`the trace has the axes x, y, phi`).
pub fn only_axis(mut axes: Vec<TraceColumns>, axis: &str) -> Result<Vec<TraceColumns>, String> {
    let names: Vec<String> = axes.iter().map(|c| c.axis.clone()).collect();
    axes.retain(|c| c.axis == axis);
    if axes.is_empty() {
        Err(format!("the trace has the axes {}", names.join(", ")))
    } else {
        Ok(axes)
    }
}

/// The model's mass (or inertia) a stage's observer assumes on `axis` and its key: `mover.mass`
/// for x and y, `mover.inertia` for phi; the error for another axis name.
pub fn stage_mass(
    params: &stage_model::params::StageParams,
    axis: &str,
) -> Result<(f64, &'static str), String> {
    match axis {
        "x" | "y" => Ok((params.mover.mass, "mover.mass")),
        "phi" => Ok((params.mover.inertia, "mover.inertia")),
        other => Err(format!(
            "axis {other:?}: a stage has the axes x, y and phi; give the model's --mass or --input-gain (what the observer assumed)"
        )),
    }
}

/// One axis of a trace, its samples checked.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisTrace {
    /// the sample time (s)
    pub sample_time: f64,
    /// the command per sample
    pub u: Vec<f64>,
    /// the disturbance estimate per sample
    pub f_hat: Vec<f64>,
    /// the measured position
    pub y: Option<Vec<f64>>,
    /// the velocity estimate
    pub velocity: Option<Vec<f64>>,
    /// the reference
    pub r: Option<Vec<f64>>,
}

/// Reads the axes `axes` of a trace's CSV text, each checked: the time as
/// [`super::record::check_time`] requires, no sample marked saturated.
pub fn read_trace(text: &str, axes: &[TraceColumns]) -> Result<Vec<AxisTrace>, IdentifyError> {
    let mut names: Vec<String> = vec![axes[0].t.clone()];
    let mut at = |n: &String| match names.iter().position(|m| m == n) {
        Some(i) => i,
        None => {
            names.push(n.clone());
            names.len() - 1
        }
    };
    struct Index {
        u: usize,
        f: usize,
        y: Option<usize>,
        v: Option<usize>,
        r: Option<usize>,
        s: Option<usize>,
    }
    let index: Vec<Index> = axes
        .iter()
        .map(|c| Index {
            u: at(&c.u),
            f: at(&c.f_hat),
            y: c.y.as_ref().map(&mut at),
            v: c.velocity.as_ref().map(&mut at),
            r: c.r.as_ref().map(&mut at),
            s: c.saturated.as_ref().map(&mut at),
        })
        .collect();
    let picked = names.clone();
    let data = read_csv(text, |_| Ok(picked))?;
    let sample_time = check_time(&data[0])?;
    let col = |i: usize| data[i].clone();
    let mut out = Vec::new();
    for (c, i) in axes.iter().zip(&index) {
        if let (Some(s), Some(name)) = (i.s, &c.saturated) {
            check_unsaturated(&data[s], name)?;
        }
        // forces (the command and the estimate) and positions within the record's range
        for (k, unit, limit) in [
            (Some(i.u), "N", MAX_FORCE),
            (Some(i.f), "N", MAX_FORCE),
            (i.y, "m", MAX_POSITION),
            (i.r, "m", MAX_POSITION),
        ] {
            if let Some(k) = k {
                check_magnitude(&data[k], &names[k], limit, unit)?;
            }
        }
        out.push(AxisTrace {
            sample_time,
            u: col(i.u),
            f_hat: col(i.f),
            y: i.y.map(col),
            velocity: i.v.map(col),
            r: i.r.map(col),
        });
    }
    Ok(out)
}

/// What [`estimate_eps`] found for one axis.
#[derive(Clone, Debug, PartialEq)]
pub struct EpsEstimate {
    /// `eps`, the plant's input gain over the model's, with its interval
    pub eps: Estimate,
    /// the model's input gain `beta` used
    pub input_gain: f64,
    /// the instruments: the reference (`true`), or none (least squares, biased)
    pub reference: bool,
    /// the rest's terms (`constant`, `velocity`, `position`) with their intervals
    pub rest: Vec<(String, Estimate)>,
    /// the rows fitted
    pub rows: usize,
    /// the residual's RMS (the estimate's units)
    pub residual_rms: f64,
    /// `1 - var(residual) / var(f_hat)`
    pub explained: f64,
    /// the long-run covariance's bandwidth (samples)
    pub bandwidth: usize,
}

impl EpsEstimate {
    /// How the fit was made, in a sentence.
    pub fn method(&self) -> &'static str {
        if self.reference {
            "instrumental variables, the reference as instrument: consistent in closed loop"
        } else {
            "least squares (no reference column): the estimate's own noise, fed back through the law, biases it"
        }
    }
}

fn central(v: &[f64], k: usize, t: f64) -> f64 {
    (v[k + 1] - v[k - 1]) / (2.0 * t)
}

fn second(v: &[f64], k: usize, t: f64) -> f64 {
    (v[k + 1] - 2.0 * v[k] + v[k - 1]) / (t * t)
}

/// What lies between the command and the measured motion on the axis (the sensor's delay
/// and the current loop's lag, from the plant file or the stage's; default none), and the
/// instruments' averaging window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics {
    /// the sensor delay (samples), 0..=8
    pub delay: usize,
    /// the current loop's first-order lag (s), [0, 1]
    pub lag: f64,
    /// the instruments are the reference's signals averaged over `+- window` (s, [0, 1];
    /// default [`INSTRUMENT_WINDOW`]): a low-pass that keeps what the observer's estimate
    /// follows. Above its bandwidth the estimate lags the disturbance, and an instrument
    /// that reaches there reads that lag as a wrong eps (on the linear-motor axis at 2 kHz
    /// with a 300 rad/s observer: 0.916 for a true 1 without averaging, 0.9992 with it)
    pub window: f64,
}

/// The default half-width of the instruments' averaging window (s): a centred mean over
/// +- 25 ms, whose gain falls to a half near 9 Hz (57 rad/s) and has its first zero at
/// 20 Hz, below the bandwidth of the observers this is meant for (300 rad/s and up).
pub const INSTRUMENT_WINDOW: f64 = 0.025;

impl Default for Dynamics {
    fn default() -> Self {
        Self {
            delay: 0,
            lag: 0.0,
            window: INSTRUMENT_WINDOW,
        }
    }
}

/// The centred mean of `v` over `+- half` samples (fewer at the ends).
fn centered_mean(v: &[f64], half: usize) -> Vec<f64> {
    let n = v.len();
    let mut sum = vec![0.0; n + 1];
    for i in 0..n {
        sum[i + 1] = sum[i] + v[i];
    }
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            (sum[b] - sum[a]) / (b - a) as f64
        })
        .collect()
}

/// The force the observer's estimate `f_hat_k` sees: the mean over the hold interval
/// `[t_(k-d), t_(k-d+1)]` of the force after the lag (`u_(k-d)` without one): the sensor
/// shows the motion `d` samples late, and the estimate is the disturbance over the
/// interval the command `u_k` is held in, as the observer's model sees it. Entries before
/// the delay hold the first command.
pub fn seen_force(u: &[f64], sample_time: f64, dynamics: Dynamics) -> Vec<f64> {
    let n = u.len();
    let mut mean = vec![0.0; n];
    let tau = dynamics.lag;
    let (decay, share) = if tau > 0.0 {
        let a = sample_time / tau;
        ((-a).exp(), -(-a).exp_m1() / a)
    } else {
        (0.0, 0.0)
    };
    // the force at the interval's start, then its mean over the interval under u_j
    let mut f = u[0];
    for j in 0..n {
        mean[j] = u[j] + (f - u[j]) * share;
        f = u[j] + (f - u[j]) * decay;
    }
    let d = dynamics.delay.min(n);
    (0..n).map(|k| mean[k.saturating_sub(d)]).collect()
}

/// `eps` of one axis from its trace and the model's input gain `beta` (`1 / M`), with an
/// interval at `confidence` (in [0.5, 0.999]); `dynamics` the axis's sensor delay and
/// current lag, which the fit's force then holds (`f_hat + beta u = eps beta F_seen + ..`,
/// [`seen_force`]): without them a delayed or lagged axis reads as a lower eps.
pub fn estimate_eps(
    tr: &AxisTrace,
    beta: f64,
    dynamics: Dynamics,
    confidence: f64,
) -> Result<EpsEstimate, IdentifyError> {
    if !(0.0..=1.0).contains(&dynamics.window) {
        return Err(IdentifyError::Option {
            name: "trace_window",
            value: observer_design::limits::num(dynamics.window),
            rule: "must be in [0, 1] s",
        });
    }
    if dynamics.delay > 8 || !(0.0..=1.0).contains(&dynamics.lag) {
        return Err(IdentifyError::Option {
            name: if dynamics.delay > 8 { "delay" } else { "lag" },
            value: if dynamics.delay > 8 {
                dynamics.delay.to_string()
            } else {
                observer_design::limits::num(dynamics.lag)
            },
            rule: if dynamics.delay > 8 {
                "must be in 0..=8 samples"
            } else {
                "must be in [0, 1] s"
            },
        });
    }
    if !(beta.is_finite() && beta > 0.0) {
        return Err(IdentifyError::Option {
            name: "input_gain",
            value: observer_design::limits::num(beta),
            rule: "must be positive and finite",
        });
    }
    if !(0.5..=0.999).contains(&confidence) {
        return Err(IdentifyError::Option {
            name: "confidence",
            value: observer_design::limits::num(confidence),
            rule: "must be in [0.5, 0.999]",
        });
    }
    let n = tr.u.len();
    let t = tr.sample_time;
    if n < BURN_IN + 100 {
        return Err(IdentifyError::TooShort {
            samples: n,
            min: BURN_IN + 100,
        });
    }
    let (lo, hi) = tr.f_hat[BURN_IN..]
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if hi == lo {
        return Err(IdentifyError::NoExcitation(format!(
            "the disturbance estimate is {} in every sample: not the trace of a running GESO (a PD+FF run has none)",
            observer_design::limits::num(lo)
        )));
    }
    let rows = BURN_IN..n - 1;
    let column = |f: &dyn Fn(usize) -> f64| rows.clone().map(f).collect::<Vec<f64>>();
    let mut names = vec!["input".to_string(), "constant".into()];
    let seen = seen_force(&tr.u, t, dynamics);
    let mut x = vec![column(&|k| beta * seen[k]), column(&|_| 1.0)];
    if let Some(y) = &tr.y {
        let v = match &tr.velocity {
            Some(v) => column(&|k| v[k]),
            None => column(&|k| central(y, k, t)),
        };
        x.push(v);
        x.push(column(&|k| y[k]));
        names.extend(["velocity".into(), "position".into()]);
    }
    let z = match &tr.r {
        Some(r) => {
            let acc = column(&|k| second(r, k, t));
            let rms = (gmm::dot(&acc, &acc) / acc.len() as f64).sqrt();
            let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs())) / (t * t);
            if !(rms > 1e-9 * scale.max(f64::MIN_POSITIVE)) {
                return Err(IdentifyError::NoExcitation(
                    "the reference does not accelerate the axis: nothing separates the input's share of the disturbance estimate from the rest".into(),
                ));
            }
            let mut z = vec![acc, column(&|_| 1.0)];
            if tr.y.is_some() {
                z.push(column(&|k| central(r, k, t)));
                z.push(column(&|k| r[k]));
            }
            // only what the observer's estimate follows: the reference's slow content
            let half = (dynamics.window / t).round() as usize;
            for c in z.iter_mut().filter(|_| half > 0) {
                *c = centered_mean(c, half);
            }
            Some(z)
        }
        None => None,
    };
    // the observer's whole acceleration over the interval: its model's beta u and f_hat
    let target = column(&|k| tr.f_hat[k] + beta * tr.u[k]);
    let sx = gmm::unit_rms(&mut x);
    let reference = z.is_some();
    let mut z = z.unwrap_or_else(|| x.clone());
    gmm::unit_rms(&mut z);
    let a = gmm::cross(&z, &x);
    let b = gmm::project(&z, &target);
    let lu = a.clone().lu();
    let singular = || {
        IdentifyError::NotIdentifiable(
            "the command, the velocity and the position are not independent in this record (a constant or a proportional input): move the axis along a reference that accelerates".into(),
        )
    };
    let theta = lu.solve(&b).ok_or_else(singular)?;
    let resid: Vec<f64> = (0..target.len())
        .map(|j| target[j] - (0..x.len()).map(|i| x[i][j] * theta[i]).sum::<f64>())
        .collect();
    let gmm::LongRun {
        parzen: s,
        bandwidth,
        ..
    } = gmm::long_run_covariance(&z, &resid);
    let inv: DMatrix<f64> = lu.try_inverse().ok_or_else(singular)?;
    let rcount = target.len() as f64;
    let cov = &inv * s * inv.transpose() / rcount;
    let zq = gmm::normal_quantile(0.5 + 0.5 * confidence);
    let est = |i: usize, offset: f64| {
        let sd = cov[(i, i)].max(0.0).sqrt() * sx[i];
        let value = theta[i] * sx[i] + offset;
        Estimate {
            value,
            low: value - zq * sd,
            high: value + zq * sd,
        }
    };
    let eps = est(0, 0.0);
    let rest = (1..x.len())
        .map(|i| (names[i].clone(), est(i, 0.0)))
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let var = |v: &[f64]| {
        let m = mean(v);
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64
    };
    let residual_rms = (gmm::dot(&resid, &resid) / rcount).sqrt();
    let f_hat = column(&|k| tr.f_hat[k]);
    let explained = 1.0 - var(&resid) / var(&f_hat).max(f64::MIN_POSITIVE);
    Ok(EpsEstimate {
        eps,
        input_gain: beta,
        reference,
        rest,
        rows: target.len(),
        residual_rms,
        explained,
        bandwidth,
    })
}
