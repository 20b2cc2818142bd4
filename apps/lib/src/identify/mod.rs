//! Identification of an axis from a recorded experiment: the plant file's numbers with their
//! intervals, from closed-loop data.
//!
//! The model is the plant file's ([`crate::plant::single_axis`]):
//! `M q'' + D q' = f + constant - stiffness q - F_c tanh(q' / v_c) + ripple(q)`, the force
//! `f` the held command through a first-order lag `tau`, the sensor `y_k = q_(k - delay)` plus
//! noise, rounded to its resolution. Written over two samples
//! ([`equation`]) it is linear in every unknown but the lag and the delay.
//!
//! Closed loop, the command depends on the measurement noise, so least squares on the
//! equation is biased (the regressors hold the noise the feedback put into the target). The
//! fit ([`fit`]) uses instrumental variables: the same regressors computed from the
//! reference, which the noise does not reach, and four more reference accelerations (the
//! surplus moments test the model, pick the delay and carry the lag). Without a reference
//! the instruments are the measurements three to six samples back (consistent when the
//! sensor noise is white). The intervals come from the moments' long-run covariance
//! (a sandwich with its flat-top kernel estimate), so a residual that is not white
//! (unmodelled forces) widens them.
//!
//! ```
//! use geso::identify::{identify, record::Record, Options};
//! // a 2 kg axis with D = 4 N s/m under state feedback and three tones, recorded without a
//! // reference: q'' = (u - D q') / M between the samples (u held, 20 steps per sample)
//! let (m, d, t) = (2.0, 4.0, 1e-3);
//! let (mut q, mut v) = (0.0f64, 0.0f64);
//! let (mut ts, mut us, mut ys) = (vec![], vec![], vec![]);
//! for k in 0..4000 {
//!     let tk = k as f64 * t;
//!     let tones = [(3.0, 0.0, 1.0), (17.0, 1.0, 0.5), (41.0, 2.0, 0.3)];
//!     let push: f64 = tones.iter().map(|(f, p, a)| a * (6.283185307179586 * f * tk + p).sin()).sum();
//!     let u = push - 20.0 * q - 2.0 * v;
//!     ts.push(tk);
//!     us.push(u);
//!     ys.push(q);
//!     for _ in 0..20 {
//!         let h = t / 20.0;
//!         let a = (u - d * v) / m;
//!         q += h * v + 0.5 * h * h * a;
//!         v += h * a;
//!     }
//! }
//! let record = Record::new(&ts, us, ys, None).unwrap();
//! let options = Options { coulomb_velocity: None, ..Options::default() };
//! let id = identify(&record, &options).unwrap();
//! assert!((id.value("mass") - m).abs() < 0.01 * m, "{:?}", id.estimate("mass"));
//! assert_eq!(id.fit.delay, 0);
//! ```

pub mod diagnose;
pub mod equation;
pub mod experiment;
pub mod fit;
pub mod gmm;
pub mod holdout;
pub mod picture;
pub mod plant_file;
pub mod record;
pub mod trace;

use equation::{Instruments, Structure};
use fit::{Estimate, Fit};
use observer_design::limits::num;
use record::Record;

/// Why an identification cannot be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// the CSV itself
    #[error("{0}")]
    Csv(String),
    /// the columns asked for or found
    #[error("{0}")]
    Columns(String),
    /// a field that is not a finite number
    #[error("row {row}, column {column:?}: {text:?} is not a finite number")]
    NotANumber {
        /// the line of the file (1 = the header)
        row: usize,
        /// the column
        column: String,
        /// the field
        text: String,
    },
    /// too few samples
    #[error("{samples} samples: an identification needs at least {min}")]
    TooShort {
        /// the samples
        samples: usize,
        /// the fewest
        min: usize,
    },
    /// too many samples
    #[error("more than {max} samples: split the record")]
    TooLong {
        /// the most
        max: usize,
    },
    /// time not increasing
    #[error("row {row}: the time {} does not increase (the row before: {})", num(*.time), num(*.previous))]
    TimeNotIncreasing {
        /// the line
        row: usize,
        /// the time before
        previous: f64,
        /// the time
        time: f64,
    },
    /// unequal steps
    #[error("row {row}: a time step of {} s where the record's mean step is {} s (more than 10 % off): the record must be sampled uniformly", num(*.step), num(*.sample_time))]
    Unequal {
        /// the line
        row: usize,
        /// the step
        step: f64,
        /// the mean step
        sample_time: f64,
    },
    /// a sample time outside the range
    #[error("the sample time {} s is outside [1e-7, 1] s", num(*.0))]
    SampleTime(f64),
    /// a value beyond the record's range
    #[error("row {row}, column {column:?}: {} is outside [-{limit:e}, {limit:e}] {unit}", num(*.value))]
    OutOfRange {
        /// the line
        row: usize,
        /// the column
        column: String,
        /// the value
        value: f64,
        /// the largest magnitude
        limit: f64,
        /// its unit
        unit: &'static str,
    },
    /// nothing excites the axis
    #[error("no excitation: {0}")]
    NoExcitation(String),
    /// clipped or saturated samples
    #[error("row {row}: {why}")]
    Saturated {
        /// the line
        row: usize,
        /// what was seen
        why: String,
    },
    /// the sensor does not follow the motion
    #[error("the sensor looks stuck: {0}")]
    Stuck(String),
    /// the data cannot separate the unknowns
    #[error("not identifiable: {0}")]
    NotIdentifiable(String),
    /// a plant file asked for without the drive's force limit
    #[error("the plant file needs the drive's force limit (N): the record's largest force, {peak} N, is only a lower bound of it (a move that needs more saturates)")]
    NoForceLimit {
        /// the record's largest force (N)
        peak: String,
    },
    /// an option outside its range
    #[error("{name} = {value}: {rule}")]
    Option {
        /// the option
        name: &'static str,
        /// its value
        value: String,
        /// the rule
        rule: &'static str,
    },
}

/// What the fit estimates besides mass, damping, lag, delay, constant and stiffness, and how
/// sure its intervals are.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// the intervals' confidence level, [0.5, 0.999]; default 0.95
    pub confidence: f64,
    /// the largest sensor delay tried (samples), 0..=8; default 3
    pub max_delay: usize,
    /// estimate Coulomb friction regularized over this velocity (m/s, [1e-9, 1]); `None`: no
    /// friction term. Default 1e-3 (the plant file's default `coulomb_velocity`).
    pub coulomb_velocity: Option<f64>,
    /// the force ripple's spatial period (m, [1e-6, 10]; the magnet pitch) and its number of
    /// harmonics (1..=8); `None`: no ripple term
    pub ripple: Option<(f64, usize)>,
    /// harmonics of the ripple's period in the motor's gain (0..=8, relative to the mean
    /// gain; a Lorentz motor's ripple proportional to the command); 0: none. Default 0.
    pub gain_harmonics: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            confidence: 0.95,
            max_delay: 3,
            coulomb_velocity: Some(1e-3),
            ripple: None,
            gain_harmonics: 0,
        }
    }
}

impl Options {
    /// Checks every option against its range.
    pub fn check(&self) -> Result<(), IdentifyError> {
        let num = observer_design::limits::num;
        let bad = |name, value: f64, rule| {
            Err(IdentifyError::Option {
                name,
                value: num(value),
                rule,
            })
        };
        if !(0.5..=0.999).contains(&self.confidence) {
            return bad("confidence", self.confidence, "must be in [0.5, 0.999]");
        }
        if self.max_delay > 8 {
            return bad(
                "max_delay",
                self.max_delay as f64,
                "must be in 0..=8 samples",
            );
        }
        if let Some(v) = self.coulomb_velocity {
            if !(1e-9..=1.0).contains(&v) {
                return bad("coulomb_velocity", v, "must be in [1e-9, 1] m/s");
            }
        }
        if let Some((p, h)) = self.ripple {
            if !(1e-6..=10.0).contains(&p) {
                return bad("ripple_period", p, "must be in [1e-6, 10] m");
            }
            if !(1..=8).contains(&h) {
                return bad("harmonics", h as f64, "must be in 1..=8");
            }
        }
        if self.gain_harmonics > 8 {
            return bad(
                "gain_harmonics",
                self.gain_harmonics as f64,
                "must be in 0..=8",
            );
        }
        if self.gain_harmonics > 0 && self.ripple.is_none() {
            return bad(
                "gain_harmonics",
                self.gain_harmonics as f64,
                "needs the ripple's period (ripple_period)",
            );
        }
        Ok(())
    }
}

/// A ripple harmonic: `amplitude sin(2 pi h q / period + phase)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Harmonic {
    /// the harmonic's spatial period (m): the pitch over `h`
    pub period: f64,
    /// its amplitude (N) with the interval
    pub amplitude: Estimate,
    /// its phase (rad)
    pub phase: f64,
}

/// The sensor's noise and resolution.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorEstimate {
    /// the finest grid every measurement lies on (m), `None` when there is none
    pub resolution: Option<f64>,
    /// the standard deviation of the noise besides the rounding (m)
    pub noise: Estimate,
}

/// What an identification found.
#[derive(Clone, Debug)]
pub struct Identification {
    /// the fit
    pub fit: Fit,
    /// the ripple harmonics
    pub ripple: Vec<Harmonic>,
    /// the gain ripple's harmonics (relative amplitudes)
    pub gain_ripple: Vec<Harmonic>,
    /// the sensor
    pub sensor: SensorEstimate,
    /// the record's sample time (s) and samples
    pub sample_time: f64,
    /// the samples
    pub samples: usize,
    /// the largest commanded force of the record (N)
    pub peak_force: f64,
    /// the samples marked saturated or found clipped, whose rows the fit left out
    /// ([`record::Record::excluded`])
    pub saturated: usize,
    /// the options it was made with
    pub options: Options,
}

impl Identification {
    /// A parameter's estimate by its name ([`equation::parameter_names`]).
    pub fn estimate(&self, name: &str) -> Option<&Estimate> {
        self.fit
            .parameters
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, e)| e)
    }

    /// A parameter's value (`NaN` when the model has none by that name).
    pub fn value(&self, name: &str) -> f64 {
        self.estimate(name).map_or(f64::NAN, |e| e.value)
    }

    /// How the fit was made, in a sentence.
    pub fn method(&self) -> &'static str {
        match self.fit.instruments {
            Instruments::Reference => {
                "instrumental variables (GMM), the reference as instrument: consistent in closed loop"
            }
            Instruments::Lagged => {
                "instrumental variables (GMM), the measurements 3-6 samples back as instruments (no reference column): consistent when the sensor noise is white"
            }
        }
    }
}

/// Identifies the axis of a checked record.
pub fn identify(rec: &Record, options: &Options) -> Result<Identification, IdentifyError> {
    options.check()?;
    let structure = Structure {
        coulomb_velocity: options.coulomb_velocity,
        ripple: options.ripple,
        gain_ripple: options.gain_harmonics,
        max_delay: options.max_delay,
    };
    let fit = fit::fit(rec, &structure, options.confidence)?;
    let mass = fit.parameters[0].1.value;
    if !(mass > 0.0) {
        return Err(IdentifyError::NotIdentifiable(format!(
            "the fitted mass {} kg is not positive: the record does not excite the inertia (accelerate the axis more, or give the reference column)",
            observer_design::limits::num(mass)
        )));
    }
    let ripple = harmonics(&fit, options, "ripple", options.ripple.map_or(0, |r| r.1));
    let gain_ripple = harmonics(&fit, options, "gain", options.gain_harmonics);
    let sensor = sensor_estimate(rec, &fit, mass, options.confidence);
    let peak_force = rec.u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    Ok(Identification {
        fit,
        ripple,
        gain_ripple,
        sensor,
        sample_time: rec.sample_time,
        samples: rec.len(),
        peak_force,
        saturated: rec.saturated_count(),
        options: options.clone(),
    })
}

/// The ripple's harmonics from their sine and cosine coefficients (the amplitude's interval
/// by the delta method).
fn harmonics(fit: &Fit, options: &Options, kind: &str, h: usize) -> Vec<Harmonic> {
    let Some((pitch, _)) = options.ripple else {
        return Vec::new();
    };
    if h == 0 {
        return Vec::new();
    }
    let zq = gmm::normal_quantile(0.5 + 0.5 * options.confidence);
    let first = fit
        .parameters
        .iter()
        .position(|(n, _)| *n == format!("{kind}_sin_1"))
        .expect("the ripple's columns");
    (0..h)
        .map(|k| {
            let (i, j) = (first + 2 * k, first + 2 * k + 1);
            let (a, b) = (fit.parameters[i].1.value, fit.parameters[j].1.value);
            let amp = a.hypot(b);
            let c = &fit.covariance;
            let var = if amp > 0.0 {
                (a * a * c[(i, i)] + b * b * c[(j, j)] + 2.0 * a * b * c[(i, j)]) / (amp * amp)
            } else {
                c[(i, i)].max(c[(j, j)])
            };
            let sd = var.max(0.0).sqrt();
            Harmonic {
                period: pitch / (k + 1) as f64,
                amplitude: Estimate {
                    value: amp,
                    low: (amp - zq * sd).max(0.0),
                    high: amp + zq * sd,
                },
                phase: b.atan2(a),
            }
        })
        .collect()
}

/// The finest grid the measurements lie on: the smallest step between distinct values
/// (sharpened to the span over its number of steps), halved until every value is a whole multiple of it (to 1e-3 of a step), at most 10 times.
pub fn resolution(y: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = y.to_vec();
    v.sort_by(f64::total_cmp);
    // values that differ by the rounding of their own computation are one value
    let scale = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    v.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * scale);
    let step = v
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    if !step.is_finite() || step <= 0.0 {
        return None;
    }
    // the smallest step carries the rounding of a subtraction: the whole span over its
    // number of steps is the grid to the full precision
    let span = v[v.len() - 1] - v[0];
    let mut q = span / (span / step).round();
    for _ in 0..10 {
        if v.iter().all(|x| {
            let k = x / q;
            (k - k.round()).abs() < 1e-3
        }) {
            return Some(q);
        }
        q /= 2.0;
    }
    None
}

/// The sensor noise from the residual: white noise `n` enters the equation as
/// `M (n_(k+1) - 2 n_k + n_(k-1)) / T^2`, whose autocovariances at lags 0 and 1 are `6 c` and
/// `-4 c` with `c = M^2 sigma^2 / T^4`, while a smooth unmodelled force adds nearly the same
/// to both: `sigma^2 = (gamma_0 - gamma_1) T^4 / (10 M^2)`, minus the rounding's
/// `resolution^2 / 12`. The interval: 20 blocks' estimates, their mean +- t sd / sqrt(20).
fn sensor_estimate(rec: &Record, fit: &Fit, mass: f64, confidence: f64) -> SensorEstimate {
    let res = resolution(&rec.y);
    let t4 = rec.sample_time.powi(4);
    let rounding = res.map_or(0.0, |q| q * q / 12.0);
    // over the rows that entered the fit (and the pairs of them, at lag 1)
    let variance = |e: &[f64], used: &[bool]| {
        let n = used.iter().filter(|&&u| u).count().max(1) as f64;
        let mean = e.iter().sum::<f64>() / n;
        let g0 = e
            .iter()
            .zip(used)
            .filter(|(_, &u)| u)
            .map(|(x, _)| (x - mean).powi(2))
            .sum::<f64>()
            / n;
        let pairs = used.windows(2).filter(|w| w[0] && w[1]).count().max(1) as f64;
        let g1 = e
            .windows(2)
            .zip(used.windows(2))
            .filter(|(_, u)| u[0] && u[1])
            .map(|(w, _)| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / pairs;
        (g0 - g1) * t4 / (10.0 * mass * mass)
    };
    let total = variance(&fit.residual, &fit.used);
    let blocks = 20;
    let len = fit.residual.len() / blocks;
    let parts: Vec<f64> = (0..blocks)
        .map(|b| {
            let range = b * len..(b + 1) * len;
            variance(&fit.residual[range.clone()], &fit.used[range])
        })
        .collect();
    let mean = parts.iter().sum::<f64>() / blocks as f64;
    let sd = (parts.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (blocks - 1) as f64).sqrt();
    let t = student_quantile(0.5 + 0.5 * confidence, blocks - 1);
    let half = t * sd / (blocks as f64).sqrt();
    let sigma = |v: f64| (v - rounding).max(0.0).sqrt();
    SensorEstimate {
        resolution: res,
        noise: Estimate {
            value: sigma(total),
            low: sigma(total - half),
            high: sigma(total + half),
        },
    }
}

/// Student's t quantile by the Cornish-Fisher expansion in `1 / nu` (about 1e-3 at nu = 19).
fn student_quantile(p: f64, nu: usize) -> f64 {
    let z = gmm::normal_quantile(p);
    let n = nu as f64;
    z + (z.powi(3) + z) / (4.0 * n)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
}
