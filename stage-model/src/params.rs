//! Stage parameters: one TOML file with units, loaded with serde, unknown keys rejected.
//!
//! The defaults (`params/default.toml`, shipped inside the crate) are the nominal values of
//! realistic air-bearing Lorentz-force stages. Every disturbance has an `enabled` switch and its own parameters.
//!
//! ```
//! use stage_model::params::StageParams;
//! let p = StageParams::default();
//! assert_eq!(p.mover.mass, 8.0);
//! let err = StageParams::from_toml_str("[mover]\nmas = 3.0\n").unwrap_err();
//! assert!(err.to_string().contains("mas"));
//! ```

use serde::{Deserialize, Serialize};

/// The shipped default parameter file.
pub const DEFAULT_TOML: &str = include_str!("../params/default.toml");

/// Errors reading or validating parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// TOML syntax, unknown key, or wrong type (the message names the key).
    #[error("parameter file: {message}")]
    Toml {
        /// one-line description with the line number
        message: String,
    },
    /// File could not be read.
    #[error("cannot read parameter file {path}: {source}")]
    Io {
        /// path
        path: String,
        /// cause
        source: std::io::Error,
    },
    /// A value breaks its rule.
    #[error("parameter {name} = {value:?}: {rule}")]
    Invalid {
        /// dotted key
        name: &'static str,
        /// the value
        value: f64,
        /// the rule
        rule: &'static str,
    },
}

macro_rules! section {
    ($(#[$m:meta])* $name:ident { $($(#[$fm:meta])* $field:ident : $ty:ty),* $(,)? }) => {
        $(#[$m])*
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name { $($(#[$fm])* pub $field: $ty),* }
    };
}

section!(
    /// The rigid mover.
    Mover {
        /// kg
        mass: f64,
        /// kg m^2 about the centre of mass
        inertia: f64,
        /// m, body frame, relative to the measured point
        com_offset: [f64; 2],
        /// N s/m, N s/m, N m s/rad
        damping: [f64; 3],
        /// eps per axis
        input_gain_error: [f64; 3],
    }
);

section!(
    /// The four linear motors X1, X2, Y1, Y2.
    Motors {
        /// N/A
        force_constant: f64,
        /// m
        magnet_period: f64,
        /// m
        lever_arm: f64,
        /// A, phase-current amplitude limit
        current_limit: f64,
    }
);

section!(
    /// Current offsets (1st harmonic).
    CurrentOffset {
        /// switch
        enabled: bool,
        /// N
        force: f64,
    }
);
section!(
    /// Amplifier gain and phase mismatch (2nd harmonic).
    GainMismatch {
        /// switch
        enabled: bool,
        /// relative gain error of phase b
        gain: f64,
        /// rad
        phase: f64,
    }
);
section!(
    /// Field distortion (4th harmonic).
    FieldDistortion {
        /// switch
        enabled: bool,
        /// relative 3rd-harmonic content
        third_harmonic: f64,
    }
);
section!(
    /// Commutation angle errors.
    Commutation {
        /// switch
        enabled: bool,
        /// deg electrical
        offset: f64,
        /// whether the commutation accounts for yaw
        yaw_compensated: bool,
    }
);
section!(
    /// Cogging from ferrous parts.
    Cogging {
        /// switch
        enabled: bool,
        /// N
        force: f64,
        /// m
        period: f64,
    }
);
section!(
    /// Eddy-current damping.
    EddyCurrent {
        /// switch
        enabled: bool,
        /// N s/m
        damping: f64,
    }
);
section!(
    /// Hose and cable spring with preload.
    Hose {
        /// switch
        enabled: bool,
        /// N/m
        stiffness: f64,
        /// N
        preload: [f64; 2],
    }
);
section!(
    /// Levelling error.
    Slope {
        /// switch
        enabled: bool,
        /// rad
        angle: [f64; 2],
    }
);
section!(
    /// Force-axis misalignment.
    Misalignment {
        /// switch
        enabled: bool,
        /// rad
        angle: f64,
    }
);
section!(
    /// First-order current-loop lag.
    CurrentLag {
        /// switch
        enabled: bool,
        /// s
        time_constant: f64,
    }
);
section!(
    /// PWM current ripple.
    PwmRipple {
        /// switch
        enabled: bool,
        /// Hz
        frequency: f64,
        /// A
        amplitude: f64,
    }
);

section!(
    /// Every disturbance of the model.
    Disturbances {
        /// 1st harmonic
        current_offset: CurrentOffset,
        /// 2nd harmonic
        gain_mismatch: GainMismatch,
        /// 4th harmonic
        field_distortion: FieldDistortion,
        /// commutation errors
        commutation: Commutation,
        /// cogging
        cogging: Cogging,
        /// eddy currents
        eddy_current: EddyCurrent,
        /// hose spring
        hose: Hose,
        /// slope
        slope: Slope,
        /// misalignment
        misalignment: Misalignment,
        /// current lag
        current_lag: CurrentLag,
        /// PWM ripple
        pwm_ripple: PwmRipple,
    }
);

section!(
    /// Position sensor.
    Sensor {
        /// m
        resolution: f64,
        /// m
        yaw_baseline: f64,
        /// m (standard deviation)
        noise: f64,
        /// one-sample delay
        delay: bool,
        /// noise seed
        seed: u64,
    }
);

section!(
    /// All stage parameters.
    StageParams {
        /// mover
        mover: Mover,
        /// motors
        motors: Motors,
        /// disturbances
        disturbances: Disturbances,
        /// sensor
        sensor: Sensor,
    }
);

/// Deep merge of `over` into `base`: tables merge key by key, other values replace. Keys
/// that `base` lacks are kept, so that deserialization reports them as unknown.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

impl Default for StageParams {
    fn default() -> Self {
        Self::from_toml_str(DEFAULT_TOML).expect("the shipped default parameters are valid")
    }
}

impl StageParams {
    /// Parses and validates a parameter file's text. Keys that the file leaves out keep
    /// their shipped default values; unknown keys are errors.
    pub fn from_toml_str(text: &str) -> Result<Self, ParamError> {
        // One line that names the place: the source line the error points at.
        let one_line = |e: toml::de::Error, src: &str| {
            let at = e
                .span()
                .map(|sp| src[..sp.start.min(src.len())].matches('\n').count())
                .and_then(|line| src.lines().nth(line))
                .map(|l| format!(" at `{}`", l.trim()))
                .unwrap_or_default();
            ParamError::Toml {
                message: format!("{}{at}", e.message().trim().replace('\n', "; ")),
            }
        };
        let user: toml::Table = toml::from_str(text).map_err(|e| one_line(e, text))?;
        let mut merged: toml::Table =
            toml::from_str(DEFAULT_TOML).map_err(|e| one_line(e, DEFAULT_TOML))?;
        let default = merged.clone();
        merge(&mut merged, user);
        check_array_lengths(&default, &merged, "")?;
        let merged_text = toml::to_string(&merged).map_err(|e| ParamError::Toml {
            message: e.to_string(),
        })?;
        let p: Self = toml::from_str(&merged_text).map_err(|e| one_line(e, &merged_text))?;
        p.validate()?;
        Ok(p)
    }

    /// Reads and validates a parameter file.
    pub fn from_file(path: &std::path::Path) -> Result<Self, ParamError> {
        let text = std::fs::read_to_string(path).map_err(|source| ParamError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text)
    }

    /// Every switch off: the plant is exactly `M q'' + D q' = eps tau`.
    pub fn without_disturbances(mut self) -> Self {
        let d = &mut self.disturbances;
        d.current_offset.enabled = false;
        d.gain_mismatch.enabled = false;
        d.field_distortion.enabled = false;
        d.commutation.enabled = false;
        d.cogging.enabled = false;
        d.eddy_current.enabled = false;
        d.hose.enabled = false;
        d.slope.enabled = false;
        d.misalignment.enabled = false;
        d.current_lag.enabled = false;
        d.pwm_ripple.enabled = false;
        self
    }

    /// Checks every value against its documented range ([`RANGES`]).
    pub fn validate(&self) -> Result<(), ParamError> {
        let m = &self.mover;
        let d = &self.disturbances;
        let sn = &self.sensor;
        let values: Vec<(&'static str, f64)> = vec![
            ("mover.mass", m.mass),
            ("mover.inertia", m.inertia),
            ("mover.com_offset", m.com_offset[0]),
            ("mover.com_offset", m.com_offset[1]),
            ("mover.damping", m.damping[0]),
            ("mover.damping", m.damping[1]),
            ("mover.damping", m.damping[2]),
            ("mover.input_gain_error", m.input_gain_error[0]),
            ("mover.input_gain_error", m.input_gain_error[1]),
            ("mover.input_gain_error", m.input_gain_error[2]),
            ("motors.force_constant", self.motors.force_constant),
            ("motors.magnet_period", self.motors.magnet_period),
            ("motors.lever_arm", self.motors.lever_arm),
            ("motors.current_limit", self.motors.current_limit),
            ("disturbances.current_offset.force", d.current_offset.force),
            ("disturbances.gain_mismatch.gain", d.gain_mismatch.gain),
            ("disturbances.gain_mismatch.phase", d.gain_mismatch.phase),
            (
                "disturbances.field_distortion.third_harmonic",
                d.field_distortion.third_harmonic,
            ),
            ("disturbances.commutation.offset", d.commutation.offset),
            ("disturbances.cogging.force", d.cogging.force),
            ("disturbances.cogging.period", d.cogging.period),
            ("disturbances.eddy_current.damping", d.eddy_current.damping),
            ("disturbances.hose.stiffness", d.hose.stiffness),
            ("disturbances.hose.preload", d.hose.preload[0]),
            ("disturbances.hose.preload", d.hose.preload[1]),
            ("disturbances.slope.angle", d.slope.angle[0]),
            ("disturbances.slope.angle", d.slope.angle[1]),
            ("disturbances.misalignment.angle", d.misalignment.angle),
            (
                "disturbances.current_lag.time_constant",
                d.current_lag.time_constant,
            ),
            ("disturbances.pwm_ripple.frequency", d.pwm_ripple.frequency),
            ("disturbances.pwm_ripple.amplitude", d.pwm_ripple.amplitude),
            ("sensor.resolution", sn.resolution),
            ("sensor.yaw_baseline", sn.yaw_baseline),
            ("sensor.noise", sn.noise),
        ];
        for (name, value) in values {
            let r = range(name);
            if !(value >= r.min && value <= r.max) {
                return Err(ParamError::Invalid {
                    name,
                    value,
                    rule: r.rule,
                });
            }
        }
        Ok(())
    }
}

/// The documented range of one numeric key (both ends included).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyRange {
    /// dotted key
    pub name: &'static str,
    /// smallest allowed value
    pub min: f64,
    /// largest allowed value
    pub max: f64,
    /// the rule as written in error messages and docs/guide/errors-and-ranges.md
    pub rule: &'static str,
}

macro_rules! ranges {
    ($($name:literal: $min:expr, $max:expr, $rule:literal;)*) => {
        /// Every numeric key with its range and unit. The ranges are wide around
        /// realistic stages (masses of 2-20 kg, 10-60 N/A motors, 20-60 mm magnet
        /// periods, ...) and exclude values for which the model means nothing (a
        /// negative mass, a 1 km centre-of-mass offset) or the integration cannot be
        /// bounded. `sensor.seed` takes any u64.
        pub const RANGES: &[KeyRange] = &[$(KeyRange {
            name: $name,
            min: $min,
            max: $max,
            rule: $rule,
        }),*];
    };
}

ranges! {
    "mover.mass": 0.1, 1000.0, "must be in [0.1, 1000] kg";
    "mover.inertia": 1e-4, 100.0, "must be in [1e-4, 100] kg m^2";
    "mover.com_offset": -0.5, 0.5, "each entry must be in [-0.5, 0.5] m";
    "mover.damping": 0.0, 1e4, "each entry must be in [0, 1e4] N s/m (N m s/rad for yaw)";
    "mover.input_gain_error": 0.1, 10.0, "each entry (eps) must be in [0.1, 10]";
    "motors.force_constant": 0.1, 1000.0, "must be in [0.1, 1000] N/A";
    "motors.magnet_period": 1e-3, 1e9, "must be in [1e-3, 1e9] m (beyond 1 m: an ideal motor without commutation effects)";
    "motors.lever_arm": 1e-3, 2.0, "must be in [1e-3, 2] m";
    "motors.current_limit": 1e-2, 1000.0, "must be in [0.01, 1000] A";
    "disturbances.current_offset.force": 0.0, 100.0, "must be in [0, 100] N";
    "disturbances.gain_mismatch.gain": -0.5, 0.5, "must be in [-0.5, 0.5] (relative)";
    "disturbances.gain_mismatch.phase": -0.5, 0.5, "must be in [-0.5, 0.5] rad";
    "disturbances.field_distortion.third_harmonic": -0.5, 0.5, "must be in [-0.5, 0.5] (relative)";
    "disturbances.commutation.offset": -90.0, 90.0, "must be in [-90, 90] deg electrical";
    "disturbances.cogging.force": 0.0, 100.0, "must be in [0, 100] N";
    "disturbances.cogging.period": 1e-4, 1.0, "must be in [1e-4, 1] m";
    "disturbances.eddy_current.damping": 0.0, 1e4, "must be in [0, 1e4] N s/m";
    "disturbances.hose.stiffness": 0.0, 1e5, "must be in [0, 1e5] N/m";
    "disturbances.hose.preload": -100.0, 100.0, "each entry must be in [-100, 100] N";
    "disturbances.slope.angle": -0.1, 0.1, "each entry must be in [-0.1, 0.1] rad";
    "disturbances.misalignment.angle": -0.1, 0.1, "must be in [-0.1, 0.1] rad";
    "disturbances.current_lag.time_constant": 1e-6, 1e-2, "must be in [1e-6, 1e-2] s";
    "disturbances.pwm_ripple.frequency": 100.0, 1e6, "must be in [100, 1e6] Hz";
    "disturbances.pwm_ripple.amplitude": 0.0, 10.0, "must be in [0, 10] A";
    "sensor.resolution": 1e-15, 1e-3, "must be in [1e-15, 1e-3] m";
    "sensor.yaw_baseline": 1e-3, 10.0, "must be in [1e-3, 10] m";
    "sensor.noise": 0.0, 1e-3, "must be in [0, 1e-3] m";
}

/// The range of `name` (a key of [`RANGES`]).
pub fn range(name: &str) -> KeyRange {
    *RANGES
        .iter()
        .find(|r| r.name == name)
        .unwrap_or_else(|| panic!("{name} has a documented range"))
}

/// Every array of `default` must have the same length in `merged` (serde reads the first
/// entries of a longer TOML array into a fixed-size array and ignores the rest).
fn check_array_lengths(
    default: &toml::Table,
    merged: &toml::Table,
    prefix: &str,
) -> Result<(), ParamError> {
    for (k, v) in default {
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (v, merged.get(k)) {
            (toml::Value::Table(d), Some(toml::Value::Table(m))) => {
                check_array_lengths(d, m, &name)?
            }
            (toml::Value::Array(d), Some(toml::Value::Array(m))) if d.len() != m.len() => {
                return Err(ParamError::Toml {
                    message: format!(
                        "{name} has {} entries; it takes exactly {}",
                        m.len(),
                        d.len()
                    ),
                })
            }
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_files_keep_defaults() {
        let p = StageParams::from_toml_str("[mover]\nmass = 12.0\n").unwrap();
        assert_eq!(p.mover.mass, 12.0);
        assert_eq!(p.mover.inertia, 0.1);
        let e = StageParams::from_toml_str("[mover]\nmass = \"heavy\"\n")
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\n') && e.contains("mass = \"heavy\""), "{e}");
    }

    #[test]
    fn defaults_load_and_bad_values_are_named() {
        let p = StageParams::default();
        assert!(p.disturbances.current_lag.enabled);
        let text = DEFAULT_TOML.replace("mass = 8.0", "mass = -1.0");
        let e = StageParams::from_toml_str(&text).unwrap_err().to_string();
        assert!(e.contains("mover.mass") && e.contains("-1"), "{e}");
        let text = DEFAULT_TOML.replace("[sensor]", "[sensor]\nbogus = 1");
        let e = StageParams::from_toml_str(&text).unwrap_err().to_string();
        assert!(e.contains("bogus"), "{e}");
    }
}
