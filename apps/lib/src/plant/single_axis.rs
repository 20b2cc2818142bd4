//! A user's own axis: `M q'' + D q' = u + d(t, q, q')`, read from a plant file.
//!
//! The disturbance is the sum of the terms the file lists:
//!
//! ```text
//! d(t, q, q') = constant
//!             - stiffness q                                  (a spring: cables, hoses)
//!             + sum A_k sin(2 pi f_k t + phi_k)             (sinusoids in time)
//!             + sum A_k sin(2 pi q / p_k + phi_k)           (ripple periodic in position)
//!             - F_c tanh(q' / v_c)                           (Coulomb friction)
//! ```
//!
//! and the motor's gain may vary over position (a Lorentz motor's force ripple proportional
//! to the command): the force `f` of the current loop acts as
//! `f (1 + sum g_k sin(2 pi q / p_k + phi_k))`.
//!
//! The Coulomb term is regularized over `v_c` (`coulomb_velocity`) so that a fixed-step
//! integrator is well defined: below `v_c` it acts like a damper of `F_c / v_c`. The
//! commanded force is clipped to `force_limit` (reported as saturated when it reaches it)
//! and held over each sample; with a current-loop time constant `lag` the force `u` acting
//! on the mass follows it as `lag u' = u_cmd - u` (the observer is fed the command, as on a
//! real drive; over a sample that force is exact, `u_cmd + (u_0 - u_cmd) e^(-s / lag)`). The
//! sensor rounds `q` plus Gaussian noise to its resolution, and with `sensor.delay = d`
//! delivers it `d` samples late (`y_k = q_(k-d)`; the first `d` samples read the first
//! measurement). The axis is integrated by RK4 with
//! [`SingleAxis::default_substeps`] steps per sample (at least one step per unit of the
//! stiffest rate, `h (D + F_c / v_c) / M <= 1` and `h <= lag`). For a rotary axis read
//! kg m^2, N m, rad for kg, N, m.
//!
//! A plant file, with every key, its unit, default and range (a key left out takes its
//! default; an unknown key is an error):
//!
//! ```toml
//! name = "z"              # axis name, 1..=16 letters, digits or _; default "q"
//! mass = 2.0              # kg, the true mass, [1e-6, 1e6]
//! nominal_mass = 2.2      # kg, what the controller and the observer assume; default = mass
//! damping = 5.0           # N s/m, [0, 1e6]; default 0
//! force_limit = 50.0      # N, (0, 1e9]
//! lag = 5e-5              # s, current-loop time constant, [0, 1]; default 0 (none)
//!
//! [sensor]
//! resolution = 1e-8       # m, [1e-12, 1e-3]; default 1e-9
//! noise = 0.0             # m, standard deviation, [0, 1e-3]; default 0
//! seed = 1                # noise generator seed; default 1
//! delay = 1               # samples the position arrives late, 0..=8 (true = 1, false = 0); default 0
//!
//! [disturbance]           # every term defaults to none
//! constant = 0.5          # N, |.| <= 1e9
//! coulomb = 0.3           # N, F_c, [0, 1e9]
//! coulomb_velocity = 1e-3 # m/s, v_c, [1e-9, 1]; default 1e-3
//! stiffness = 10.0        # N/m, a spring towards q = 0, [-1e6, 1e6]; default 0
//!
//! [[disturbance.sinusoid]] # at most 16
//! amplitude = 0.2         # N, |.| <= 1e9
//! frequency = 5.0         # Hz, [0, 1e5]
//! phase = 0.0             # rad, |.| <= 1e3; default 0
//!
//! [[disturbance.ripple]]   # at most 16
//! amplitude = 0.1         # N, |.| <= 1e9
//! period = 0.02           # m, [1e-6, 10]
//! phase = 0.0             # rad, |.| <= 1e3; default 0
//!
//! [[disturbance.gain_ripple]] # at most 16: the motor's gain over position
//! amplitude = 0.005       # relative to the gain, |.| <= 0.5 (their sum too)
//! period = 0.016          # m, [1e-6, 10]
//! phase = 0.0             # rad, |.| <= 1e3; default 0
//!
//! [identified]             # written by `geso identify`: the intervals of its estimates
//! ```
//!
//! The `[identified]` table ([`super::identified::Identified`]) is read and checked but not
//! simulated: it records the intervals of the estimates.

use super::{Actuation, Plant};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// The plant file: the axis, its sensor and its disturbances (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisParams {
    /// axis name
    #[serde(default = "default_name")]
    pub name: String,
    /// true mass (kg)
    pub mass: f64,
    /// the mass the controller and the observer assume (kg); `None` = `mass`
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_mass: Option<f64>,
    /// viscous damping (N s/m)
    #[serde(default)]
    pub damping: f64,
    /// largest applied force (N)
    pub force_limit: f64,
    /// current-loop time constant (s), 0 = none
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lag: f64,
    /// the sensor
    #[serde(default)]
    pub sensor: AxisSensor,
    /// the disturbance terms
    #[serde(default)]
    pub disturbance: Disturbance,
    /// what an identification found (`geso identify`): the estimates' intervals
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identified: Option<super::identified::Identified>,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_zero_samples(v: &u32) -> bool {
    *v == 0
}

/// The largest sensor delay of a plant file (samples).
pub const MAX_SENSOR_DELAY: u32 = 8;

/// `sensor.delay`: a whole number of samples, or `true` (1) and `false` (0) as plant files
/// before integer delays wrote it.
fn samples_or_bool<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    struct Samples;
    impl serde::de::Visitor<'_> for Samples {
        type Value = u32;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(
                f,
                "a whole number of samples in 0..={MAX_SENSOR_DELAY}, or true (1) or false (0)"
            )
        }
        fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<u32, E> {
            Ok(u32::from(v))
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<u32, E> {
            u32::try_from(v).map_err(|_| E::invalid_value(serde::de::Unexpected::Signed(v), &self))
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<u32, E> {
            u32::try_from(v)
                .map_err(|_| E::invalid_value(serde::de::Unexpected::Unsigned(v), &self))
        }
    }
    d.deserialize_any(Samples)
}

fn default_name() -> String {
    "q".into()
}

/// The sensor of the axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSensor {
    /// quantization step (m)
    #[serde(default = "default_resolution")]
    pub resolution: f64,
    /// standard deviation of additive Gaussian noise (m)
    #[serde(default)]
    pub noise: f64,
    /// noise generator seed
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// the samples the position arrives late, 0..=[`MAX_SENSOR_DELAY`] (`true` reads as 1,
    /// `false` as 0)
    #[serde(
        default,
        deserialize_with = "samples_or_bool",
        skip_serializing_if = "is_zero_samples"
    )]
    pub delay: u32,
}

fn default_resolution() -> f64 {
    1e-9
}

fn default_seed() -> u64 {
    1
}

impl Default for AxisSensor {
    fn default() -> Self {
        Self {
            resolution: default_resolution(),
            noise: 0.0,
            seed: default_seed(),
            delay: 0,
        }
    }
}

/// The disturbance `d(t, q, q')` (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// constant force (N)
    #[serde(default)]
    pub constant: f64,
    /// Coulomb friction level `F_c` (N)
    #[serde(default)]
    pub coulomb: f64,
    /// regularization velocity `v_c` of the friction (m/s)
    #[serde(default = "default_coulomb_velocity")]
    pub coulomb_velocity: f64,
    /// a spring towards `q = 0` (N/m): the force `-stiffness q`
    #[serde(default, skip_serializing_if = "is_zero")]
    pub stiffness: f64,
    /// sinusoids in time
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sinusoid: Vec<Sinusoid>,
    /// position-periodic ripple
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ripple: Vec<Ripple>,
    /// the motor's gain over position (amplitudes relative to the gain)
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gain_ripple: Vec<Ripple>,
}

fn default_coulomb_velocity() -> f64 {
    1e-3
}

impl Default for Disturbance {
    fn default() -> Self {
        Self {
            constant: 0.0,
            coulomb: 0.0,
            coulomb_velocity: default_coulomb_velocity(),
            stiffness: 0.0,
            sinusoid: Vec::new(),
            ripple: Vec::new(),
            gain_ripple: Vec::new(),
        }
    }
}

/// `A sin(2 pi f t + phi)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sinusoid {
    /// amplitude (N)
    pub amplitude: f64,
    /// frequency (Hz)
    pub frequency: f64,
    /// phase (rad)
    #[serde(default)]
    pub phase: f64,
}

/// `A sin(2 pi q / p + phi)` (newtons for `disturbance.ripple`, relative to the motor's gain
/// for `disturbance.gain_ripple`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ripple {
    /// amplitude (N)
    pub amplitude: f64,
    /// spatial period (m)
    pub period: f64,
    /// phase (rad)
    #[serde(default)]
    pub phase: f64,
}

/// A plant file that cannot be read or breaks a range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlantFileError {
    /// not TOML of the format
    #[error("{0}")]
    Format(String),
    /// a value outside its range
    #[error("{key} = {value}: {rule}")]
    Range {
        /// the key, with its table (`disturbance.sinusoid[1].frequency`)
        key: String,
        /// the value as written
        value: String,
        /// the rule
        rule: &'static str,
    },
}

/// The most sinusoid or ripple terms.
pub const MAX_TERMS: usize = 16;

impl AxisParams {
    /// Checks every value against its range (the module docs).
    pub fn validate(&self) -> Result<(), PlantFileError> {
        let bad = |key: &str, value: String, rule: &'static str| {
            Err(PlantFileError::Range {
                key: key.to_string(),
                value,
                rule,
            })
        };
        let num = observer_design::limits::num;
        let name_ok = (1..=16).contains(&self.name.len())
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
            && self.name != "t";
        if !name_ok {
            return bad(
                "name",
                format!("{:?}", self.name),
                "1..=16 ASCII letters, digits or _, not t (the time column of its files)",
            );
        }
        let within = |v: f64, lo: f64, hi: f64| v.is_finite() && v >= lo && v <= hi;
        let checks: [(&str, f64, f64, f64, &'static str); 14] = [
            ("mass", self.mass, 1e-6, 1e6, "must be in [1e-6, 1e6] kg"),
            (
                "nominal_mass",
                self.nominal_mass.unwrap_or(self.mass),
                1e-6,
                1e6,
                "must be in [1e-6, 1e6] kg",
            ),
            (
                "damping",
                self.damping,
                0.0,
                1e6,
                "must be in [0, 1e6] N s/m",
            ),
            (
                "force_limit",
                self.force_limit,
                f64::MIN_POSITIVE,
                1e9,
                "must be in (0, 1e9] N",
            ),
            ("lag", self.lag, 0.0, 1.0, "must be in [0, 1] s"),
            (
                "sensor.resolution",
                self.sensor.resolution,
                1e-12,
                1e-3,
                "must be in [1e-12, 1e-3] m",
            ),
            (
                "sensor.noise",
                self.sensor.noise,
                0.0,
                1e-3,
                "must be in [0, 1e-3] m",
            ),
            (
                "disturbance.constant",
                self.disturbance.constant,
                -1e9,
                1e9,
                "must be in [-1e9, 1e9] N",
            ),
            (
                "disturbance.coulomb",
                self.disturbance.coulomb,
                0.0,
                1e9,
                "must be in [0, 1e9] N",
            ),
            (
                "disturbance.coulomb_velocity",
                self.disturbance.coulomb_velocity,
                1e-9,
                1.0,
                "must be in [1e-9, 1] m/s",
            ),
            (
                "disturbance.stiffness",
                self.disturbance.stiffness,
                -1e6,
                1e6,
                "must be in [-1e6, 1e6] N/m",
            ),
            (
                "disturbance.sinusoid",
                self.disturbance.sinusoid.len() as f64,
                0.0,
                MAX_TERMS as f64,
                "at most 16 terms",
            ),
            (
                "disturbance.ripple",
                self.disturbance.ripple.len() as f64,
                0.0,
                MAX_TERMS as f64,
                "at most 16 terms",
            ),
            (
                "disturbance.gain_ripple",
                self.disturbance.gain_ripple.len() as f64,
                0.0,
                MAX_TERMS as f64,
                "at most 16 terms",
            ),
        ];
        for (key, v, lo, hi, rule) in checks {
            if !within(v, lo, hi) {
                return bad(key, num(v), rule);
            }
        }
        if self.sensor.delay > MAX_SENSOR_DELAY {
            return bad(
                "sensor.delay",
                self.sensor.delay.to_string(),
                "must be in 0..=8 samples",
            );
        }
        if let Some(Err((key, value, rule))) = self.identified.as_ref().map(|i| i.check()) {
            return bad(&key, value, rule);
        }
        let own = [
            ("mass", self.mass),
            ("damping", self.damping),
            ("lag", self.lag),
            ("constant", self.disturbance.constant),
            ("stiffness", self.disturbance.stiffness),
            ("coulomb", self.disturbance.coulomb),
            ("noise", self.sensor.noise),
        ];
        if let Some(Err((key, value, rule))) = self.identified.as_ref().map(|i| i.check_holds(&own))
        {
            return bad(&key, value, rule);
        }
        for (i, s) in self.disturbance.sinusoid.iter().enumerate() {
            let key = |k: &str| format!("disturbance.sinusoid[{i}].{k}");
            if !within(s.amplitude, -1e9, 1e9) {
                return bad(
                    &key("amplitude"),
                    num(s.amplitude),
                    "must be in [-1e9, 1e9] N",
                );
            }
            if !within(s.frequency, 0.0, 1e5) {
                return bad(
                    &key("frequency"),
                    num(s.frequency),
                    "must be in [0, 1e5] Hz",
                );
            }
            if !within(s.phase, -1e3, 1e3) {
                return bad(&key("phase"), num(s.phase), "must be in [-1e3, 1e3] rad");
            }
        }
        let ripples = [
            (
                "ripple",
                &self.disturbance.ripple,
                1e9,
                "must be in [-1e9, 1e9] N",
            ),
            (
                "gain_ripple",
                &self.disturbance.gain_ripple,
                0.5,
                "must be in [-0.5, 0.5] (relative to the gain)",
            ),
        ];
        for (table, terms, largest, rule) in ripples {
            if let Err((key, value, rule)) = check_ripples(table, terms, largest, rule) {
                return bad(&key, value, rule);
            }
        }
        let spread = self.gain_spread();
        if spread > 0.5 {
            return bad(
                "disturbance.gain_ripple",
                format!("{} (the sum of |amplitude|)", num(spread)),
                "must be at most 0.5: the gain stays within [0.5, 1.5]",
            );
        }
        Ok(())
    }

    /// How far the motor's gain strays from 1 along the travel: `sum |g_k|` of
    /// `disturbance.gain_ripple` (0 without).
    pub fn gain_spread(&self) -> f64 {
        self.disturbance
            .gain_ripple
            .iter()
            .map(|g| g.amplitude.abs())
            .sum()
    }

    /// The motor's gain at `q`: `1 + sum g_k sin(2 pi q / p_k + phi_k)`.
    pub fn gain(&self, q: f64) -> f64 {
        1.0 + self
            .disturbance
            .gain_ripple
            .iter()
            .map(|r| r.amplitude * (TAU * q / r.period + r.phase).sin())
            .sum::<f64>()
    }
}

/// The ranges of one table of ripple terms: amplitudes within `largest`, periods in
/// [1e-6, 10] m, phases within 1e3 rad.
fn check_ripples(
    table: &str,
    terms: &[Ripple],
    largest: f64,
    amplitude_rule: &'static str,
) -> Result<(), (String, String, &'static str)> {
    let num = observer_design::limits::num;
    let within = |v: f64, lo: f64, hi: f64| v.is_finite() && v >= lo && v <= hi;
    let bad = |key: String, value: f64, rule| Err((key, num(value), rule));
    {
        for (i, r) in terms.iter().enumerate() {
            let key = |k: &str| format!("disturbance.{table}[{i}].{k}");
            if !within(r.amplitude, -largest, largest) {
                return bad(key("amplitude"), r.amplitude, amplitude_rule);
            }
            if !within(r.period, 1e-6, 10.0) {
                return bad(key("period"), r.period, "must be in [1e-6, 10] m");
            }
            if !within(r.phase, -1e3, 1e3) {
                return bad(key("phase"), r.phase, "must be in [-1e3, 1e3] rad");
            }
        }
    }
    Ok(())
}

impl AxisParams {
    /// `d(t, q, q')` (N).
    pub fn disturbance(&self, t: f64, q: f64, qd: f64) -> f64 {
        let d = &self.disturbance;
        let mut f = d.constant - d.stiffness * q;
        for s in &d.sinusoid {
            f += s.amplitude * (TAU * s.frequency * t + s.phase).sin();
        }
        for r in &d.ripple {
            f += r.amplitude * (TAU * q / r.period + r.phase).sin();
        }
        if d.coulomb > 0.0 {
            f -= d.coulomb * (qd / d.coulomb_velocity).tanh();
        }
        f
    }

    /// The stiffest rate of the dynamics (1/s): the largest of
    /// `(D + F_c / v_c + sum 2 pi |A_k| / p_k + sum 2 pi |g_k| F_max / p_k) / M` (the damper,
    /// the friction's slope at rest, the ripple's spring and the gain ripple's at the force
    /// limit), the spring's `sqrt(|stiffness| / M)` and `1 / lag`.
    pub fn stiffest_rate(&self) -> f64 {
        self.stiffest().0
    }

    /// [`AxisParams::stiffest_rate`] with the term that sets it and what makes it smaller,
    /// for a message that names the real cause.
    pub fn stiffest(&self) -> (f64, &'static str) {
        let d = &self.disturbance;
        // the gain ripple's spring at the largest force
        let ripple: f64 = d
            .ripple
            .iter()
            .map(|r| TAU * r.amplitude.abs() / r.period)
            .chain(
                d.gain_ripple
                    .iter()
                    .map(|r| TAU * r.amplitude.abs() * self.force_limit / r.period),
            )
            .sum();
        let terms = [
            (
                self.damping / self.mass,
                "damping / mass: lower the damping or raise the mass",
            ),
            (
                d.coulomb / d.coulomb_velocity / self.mass,
                "the friction's slope at rest, coulomb / coulomb_velocity / mass: raise disturbance.coulomb_velocity",
            ),
            (
                ripple / self.mass,
                "the ripple's spring, sum 2 pi |amplitude| / period / mass (the gain ripple's at the force limit): check the ripple's periods",
            ),
        ];
        let damped: f64 = terms.iter().map(|t| t.0).sum();
        let dominant = terms
            .iter()
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map_or("", |t| t.1);
        let mut best = (damped, dominant);
        let spring = (d.stiffness.abs() / self.mass).sqrt();
        if spring > best.0 {
            best = (
                spring,
                "the spring's sqrt(|stiffness| / mass): check disturbance.stiffness",
            );
        }
        if self.lag > 0.0 && 1.0 / self.lag > best.0 {
            best = (
                1.0 / self.lag,
                "the current loop's 1 / lag: a lag far below the sample time acts as none (lag = 0 leaves it out)",
            );
        }
        best
    }
}

/// The axis of a plant file, with its state.
#[derive(Clone, Debug)]
pub struct SingleAxis {
    params: AxisParams,
    t: f64,
    q: f64,
    qd: f64,
    /// the commanded force, held
    u: f64,
    /// the force acting on the mass (`u` itself without a lag)
    f: f64,
    /// the last `sensor.delay + 1` measurements, the oldest first
    history: std::collections::VecDeque<f64>,
    start_acceleration: Option<f64>,
    rng: observer_design::placement::Random,
}

impl SingleAxis {
    /// The axis of validated parameters, at rest at 0.
    pub fn new(params: AxisParams) -> Result<Self, PlantFileError> {
        params.validate()?;
        let seed = params.sensor.seed;
        let delay = params.sensor.delay as usize;
        Ok(Self {
            params,
            t: 0.0,
            q: 0.0,
            qd: 0.0,
            u: 0.0,
            f: 0.0,
            history: std::collections::VecDeque::with_capacity(delay + 1),
            start_acceleration: None,
            rng: observer_design::placement::Random::seeded(seed),
        })
    }

    /// Reads a plant file's text (see the module docs).
    pub fn from_toml(text: &str) -> Result<Self, PlantFileError> {
        let params: AxisParams =
            toml::from_str(text).map_err(|e| PlantFileError::Format(e.message().to_string()))?;
        Self::new(params)
    }

    /// The parameters.
    pub fn params(&self) -> &AxisParams {
        &self.params
    }

    /// Time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// `q''` with the force `f` acting.
    fn acceleration(&self, t: f64, q: f64, qd: f64, f: f64) -> f64 {
        let p = &self.params;
        (f * p.gain(q) + p.disturbance(t, q, qd) - p.damping * qd) / p.mass
    }
}

impl Plant for SingleAxis {
    fn axes(&self) -> usize {
        1
    }

    fn axis_name(&self, _axis: usize) -> String {
        self.params.name.clone()
    }

    fn nominal_mass(&self) -> [f64; 3] {
        [
            self.params.nominal_mass.unwrap_or(self.params.mass),
            0.0,
            0.0,
        ]
    }

    fn force_limit(&self) -> [f64; 3] {
        [self.params.force_limit, 0.0, 0.0]
    }

    fn resolution(&self) -> [f64; 3] {
        [self.params.sensor.resolution, 0.0, 0.0]
    }

    fn set_motion(&mut self, position: [f64; 3], velocity: [f64; 3]) {
        self.q = position[0];
        self.qd = velocity[0];
    }

    fn measure(&mut self) -> [f64; 3] {
        let s = &self.params.sensor;
        let noisy = if s.noise > 0.0 {
            self.q + s.noise * self.rng.normal()
        } else {
            self.q
        };
        let now = (noisy / s.resolution).round() * s.resolution;
        if self.history.len() > s.delay as usize {
            self.history.pop_front();
        }
        self.history.push_back(now);
        [self.history[0], 0.0, 0.0]
    }

    fn command(&mut self, tau_r: [f64; 3], _y: [f64; 3]) -> Result<Actuation, String> {
        let limit = self.params.force_limit;
        self.u = tau_r[0].clamp(-limit, limit);
        if self.params.lag == 0.0 {
            self.f = self.u;
        }
        Ok(Actuation {
            force: [self.u, 0.0, 0.0],
            saturated: tau_r[0].abs() >= limit,
        })
    }

    /// RK4 on `(q, q')` with the force on the mass taken exactly at every stage: over a
    /// sample the command is held, so the lag's force is `u + (f_0 - u) e^(-s / lag)`.
    fn advance(&mut self, span: f64, substeps: u32) {
        let steps = substeps.max(1);
        let h = span / steps as f64;
        let (mut q, mut v) = (self.q, self.qd);
        let (u, f0, lag) = (self.u, self.f, self.params.lag);
        let force = |s: f64| {
            if lag > 0.0 {
                u + (f0 - u) * (-s / lag).exp()
            } else {
                u
            }
        };
        self.start_acceleration = None;
        for k in 0..steps {
            let s = k as f64 * h;
            let t = self.t + s;
            let (fa, fm, fb) = (force(s), force(s + 0.5 * h), force(s + h));
            let a1 = self.acceleration(t, q, v, fa);
            let (q2, v2) = (q + 0.5 * h * v, v + 0.5 * h * a1);
            let a2 = self.acceleration(t + 0.5 * h, q2, v2, fm);
            let (q3, v3) = (q + 0.5 * h * v2, v + 0.5 * h * a2);
            let a3 = self.acceleration(t + 0.5 * h, q3, v3, fm);
            let (q4, v4) = (q + h * v3, v + h * a3);
            let a4 = self.acceleration(t + h, q4, v4, fb);
            q += h / 6.0 * (v + 2.0 * (v2 + v3) + v4);
            v += h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4);
            self.start_acceleration.get_or_insert(a1);
        }
        self.q = q;
        self.qd = v;
        self.f = force(span);
        self.t += span;
    }

    fn position(&self) -> [f64; 3] {
        [self.q, 0.0, 0.0]
    }

    fn velocity(&self) -> [f64; 3] {
        [self.qd, 0.0, 0.0]
    }

    fn start_acceleration(&self) -> Option<[f64; 3]> {
        self.start_acceleration.map(|a| [a, 0.0, 0.0])
    }

    /// `ceil(T * stiffest_rate)`, at least 1: RK4 steps of at most one time constant of the
    /// stiffest rate (RK4 is stable to 2.78 on a real rate; 1 keeps the error at the
    /// fourth-order level). Above 256 the loop refuses the run, naming the rate.
    fn default_substeps(&self, sample_time: f64) -> u32 {
        let n = (sample_time * self.params.stiffest_rate()).ceil();
        if n.is_finite() && n >= 1.0 {
            n.min(u32::MAX as f64) as u32
        } else {
            1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_current_lag_is_a_first_order_force() {
        // M = 2, no damping, lag 1 ms, 4 N from rest: u(t) = 4 (1 - e^(-t/lag)),
        // v(t) = (4 / M) (t - lag (1 - e^(-t/lag))), exactly
        let text = "mass = 2.0\nforce_limit = 10.0\nlag = 1e-3";
        let mut axis = SingleAxis::from_toml(text).unwrap();
        let y = axis.measure();
        axis.command([4.0, 0.0, 0.0], y).unwrap();
        axis.advance(5e-3, axis.default_substeps(5e-3) * 4);
        let (t, lag) = (5e-3f64, 1e-3f64);
        let v = 2.0 * (t - lag * (1.0 - (-t / lag).exp()));
        // the force is exact; RK4 at h = lag / 4 integrates it into v by Simpson's rule,
        // whose error on e^(-t/lag) is (h / lag)^4 / 2880 = 1.4e-6 of the lag's transient,
        // a quarter of v: 3.4e-7 of v (measured 3.36e-7); 1e-6 bounds it
        assert!(
            (axis.velocity()[0] - v).abs() < 1e-6 * v,
            "{}",
            axis.velocity()[0]
        );
        assert_eq!(axis.default_substeps(5e-3), 5);
    }

    #[test]
    fn a_delay_of_d_samples_returns_the_measurement_d_samples_back() {
        for d in 0..=MAX_SENSOR_DELAY {
            let text = format!("mass = 1.0\nforce_limit = 10.0\n[sensor]\ndelay = {d}");
            let mut axis = SingleAxis::from_toml(&text).unwrap();
            assert_eq!(axis.params().sensor.delay, d);
            for k in 0..20u32 {
                axis.set_motion([f64::from(k) * 1e-3, 0.0, 0.0], [0.0; 3]);
                let y = axis.measure()[0];
                let want = f64::from(k.saturating_sub(d)) * 1e-3;
                assert!((y - want).abs() < 1e-12, "delay {d}, sample {k}: {y}");
            }
        }
        let e = SingleAxis::from_toml("mass = 1.0\nforce_limit = 1.0\n[sensor]\ndelay = 9")
            .unwrap_err();
        assert_eq!(e.to_string(), "sensor.delay = 9: must be in 0..=8 samples");
        for bad in ["-1", "1.5", "\"one\""] {
            let text = format!("mass = 1.0\nforce_limit = 1.0\n[sensor]\ndelay = {bad}");
            let e = SingleAxis::from_toml(&text).unwrap_err().to_string();
            assert!(
                e.contains("a whole number of samples in 0..=8"),
                "{bad}: {e}"
            );
        }
        // written as a number, and not at all when 0
        let mut p = SingleAxis::from_toml("mass = 1.0\nforce_limit = 1.0\n[sensor]\ndelay = true")
            .unwrap()
            .params()
            .clone();
        assert!(toml::to_string(&p).unwrap().contains("delay = 1\n"));
        p.sensor.delay = 0;
        assert!(!toml::to_string(&p).unwrap().contains("delay"));
    }

    #[test]
    fn the_delayed_sensor_returns_the_previous_sample() {
        let text = "mass = 1.0\nforce_limit = 10.0\n[sensor]\ndelay = true\nresolution = 1e-9";
        let mut axis = SingleAxis::from_toml(text).unwrap();
        axis.set_motion([1e-3, 0.0, 0.0], [0.0; 3]);
        assert!((axis.measure()[0] - 1e-3).abs() < 1e-12);
        axis.set_motion([2e-3, 0.0, 0.0], [0.0; 3]);
        assert!((axis.measure()[0] - 1e-3).abs() < 1e-12);
        assert!((axis.measure()[0] - 2e-3).abs() < 1e-12);
    }

    #[test]
    fn a_gain_ripple_scales_the_force_at_the_position() {
        // 4 N at rest at q = 3 mm with the gain 1 + 0.02 sin(2 pi q / 8 mm + 0.3): the first
        // acceleration is 4 (1 + 0.02 sin(..)) / M, exactly
        let text = "mass = 2.0\nforce_limit = 10.0\n[[disturbance.gain_ripple]]\namplitude = 0.02\nperiod = 0.008\nphase = 0.3";
        let mut axis = SingleAxis::from_toml(text).unwrap();
        axis.set_motion([3e-3, 0.0, 0.0], [0.0; 3]);
        let y = axis.measure();
        axis.command([4.0, 0.0, 0.0], y).unwrap();
        axis.advance(1e-4, 1);
        let gain = 1.0 + 0.02 * (TAU * 3e-3 / 0.008 + 0.3).sin();
        assert_eq!(axis.params().gain(3e-3), gain);
        let a = axis.start_acceleration().unwrap()[0];
        assert!((a - 4.0 * gain / 2.0).abs() < 1e-15, "{a}");
        // the gain ripple's spring at the force limit sets the substeps' rate
        assert_eq!(
            axis.params().stiffest_rate(),
            TAU * 0.02 * 10.0 / 0.008 / 2.0
        );
        let e = SingleAxis::from_toml(
            "mass = 1.0\nforce_limit = 1.0\n[[disturbance.gain_ripple]]\namplitude = 0.7\nperiod = 0.01",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "disturbance.gain_ripple[0].amplitude = 0.7: must be in [-0.5, 0.5] (relative to the gain)"
        );
        let e = SingleAxis::from_toml(
            "mass = 1.0\nforce_limit = 1.0\n[[disturbance.gain_ripple]]\namplitude = 0.4\nperiod = 0.01\n[[disturbance.gain_ripple]]\namplitude = -0.3\nperiod = 0.005",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "disturbance.gain_ripple = 0.7 (the sum of |amplitude|): must be at most 0.5: the gain stays within [0.5, 1.5]"
        );
    }

    #[test]
    fn a_lag_outside_its_range_names_the_key() {
        let e = SingleAxis::from_toml("mass = 1.0\nforce_limit = 1.0\nlag = 2.0").unwrap_err();
        assert_eq!(e.to_string(), "lag = 2: must be in [0, 1] s");
    }
}
