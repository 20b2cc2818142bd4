//! Stage parameters: one TOML file with units, loaded with serde, unknown keys rejected.
//!
//! The defaults (`params/default.toml`, shipped inside the crate) are the nominal values of
//! `DESIGN.md`. Every disturbance has an `enabled` switch and its own parameters.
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
    #[error("parameter {name} = {value}: {rule}")]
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
        merge(&mut merged, user);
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

    /// Checks every value against its rule.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ParamError::Invalid {
                    name,
                    value: v,
                    rule: "must be a finite number > 0",
                })
            }
        };
        let finite = |name: &'static str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ParamError::Invalid {
                    name,
                    value: v,
                    rule: "must be finite",
                })
            }
        };
        let nonneg = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(ParamError::Invalid {
                    name,
                    value: v,
                    rule: "must be a finite number >= 0",
                })
            }
        };
        let m = &self.mover;
        positive("mover.mass", m.mass)?;
        positive("mover.inertia", m.inertia)?;
        for v in m.com_offset {
            finite("mover.com_offset", v)?;
        }
        for v in m.damping {
            nonneg("mover.damping", v)?;
        }
        for v in m.input_gain_error {
            positive("mover.input_gain_error", v)?;
        }
        positive("motors.force_constant", self.motors.force_constant)?;
        positive("motors.magnet_period", self.motors.magnet_period)?;
        positive("motors.lever_arm", self.motors.lever_arm)?;
        positive("motors.current_limit", self.motors.current_limit)?;
        let d = &self.disturbances;
        nonneg("disturbances.current_offset.force", d.current_offset.force)?;
        finite("disturbances.gain_mismatch.gain", d.gain_mismatch.gain)?;
        if d.gain_mismatch.gain <= -1.0 {
            return Err(ParamError::Invalid {
                name: "disturbances.gain_mismatch.gain",
                value: d.gain_mismatch.gain,
                rule: "must be > -1",
            });
        }
        finite("disturbances.gain_mismatch.phase", d.gain_mismatch.phase)?;
        finite(
            "disturbances.field_distortion.third_harmonic",
            d.field_distortion.third_harmonic,
        )?;
        finite("disturbances.commutation.offset", d.commutation.offset)?;
        nonneg("disturbances.cogging.force", d.cogging.force)?;
        positive("disturbances.cogging.period", d.cogging.period)?;
        nonneg("disturbances.eddy_current.damping", d.eddy_current.damping)?;
        nonneg("disturbances.hose.stiffness", d.hose.stiffness)?;
        for v in d.hose.preload {
            finite("disturbances.hose.preload", v)?;
        }
        for v in d.slope.angle {
            finite("disturbances.slope.angle", v)?;
        }
        finite("disturbances.misalignment.angle", d.misalignment.angle)?;
        positive(
            "disturbances.current_lag.time_constant",
            d.current_lag.time_constant,
        )?;
        positive("disturbances.pwm_ripple.frequency", d.pwm_ripple.frequency)?;
        nonneg("disturbances.pwm_ripple.amplitude", d.pwm_ripple.amplitude)?;
        positive("sensor.resolution", self.sensor.resolution)?;
        positive("sensor.yaw_baseline", self.sensor.yaw_baseline)?;
        nonneg("sensor.noise", self.sensor.noise)?;
        Ok(())
    }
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
