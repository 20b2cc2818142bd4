//! The design file: one versioned file that carries a design from `geso design` through
//! every command that takes `--design FILE` (`codegen`, `simulate`, `bound`, `analyze`) to
//! the derive (`#[geso(design = "design.json")]`).
//!
//! The file is the [`Design`] (gains, poles, discrete data, bounds: the fields of a design
//! at the top level, as `geso design -f json` has always written them) plus
//! `format_version` ([`FORMAT_VERSION`]) and the [`DesignSpec`] it came from. The spec is
//! authoritative: [`DesignFile::parse`] designs it again and requires every stored number to
//! match (relative 1e-9) and everything else to be equal, so that a file edited by hand, or
//! written by a version whose numerics differ, is refused rather than silently used with
//! other numbers. The measures of rounding error ([`ROUNDING_MEASURES`]: residuals, the
//! forward error estimate, the accuracy of the worst-case sums) are the exception: they
//! depend on the processor's vector width and fused multiply-adds, so they agree when both
//! are at most 1e-10 or within a factor of 10 of each other.
//!
//! ```
//! use observer_design::design_file::{DesignFile, FileFormat};
//! use observer_design::DesignSpec;
//! let file = DesignFile::new(&DesignSpec::paper()).unwrap();
//! let text = file.to_text(FileFormat::Json).unwrap();
//! let back = DesignFile::parse(&text, FileFormat::Json).unwrap();
//! assert_eq!(back.spec, DesignSpec::paper());
//! assert_eq!(back.design.gains, file.design.gains);
//! ```

use crate::design::{Design, DesignError, DesignSpec};
pub use observer_core::design_file::ReadError;
use observer_core::design_file::{check_plant_name, first_difference, read_value};
pub use observer_core::design_file::{FileFormat, Law, FORMAT_VERSION, ROUNDING_MEASURES};
use serde::{Deserialize, Serialize};

/// Errors of reading a design file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignFileError {
    /// Not a design file of this version, a key given twice or unknown, a bad law or plant
    /// name, or stored numbers that are not its spec's design ([`ReadError`]).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The spec does not design.
    #[error("its spec does not design: {0}")]
    Spec(#[from] DesignError),
    /// Serialization failed (not expected for a computed design).
    #[error("cannot write the design file: {0}")]
    Write(String),
}

/// A versioned design file (see module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignFile {
    /// [`FORMAT_VERSION`]
    pub format_version: u32,
    /// the request the design came from
    pub spec: DesignSpec,
    /// the tracking law the design goes with (`geso tune -o FILE` writes it), if any
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<Law>,
    /// the name of the plant the design was tuned for (`geso tune --plant`), if any
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<String>,
    /// the design
    #[serde(flatten)]
    pub design: Design,
}

impl DesignFile {
    /// Designs `spec` and wraps it.
    pub fn new(spec: &DesignSpec) -> Result<Self, DesignError> {
        Ok(Self {
            format_version: FORMAT_VERSION,
            spec: spec.clone(),
            law: None,
            plant: None,
            design: Design::new(spec)?,
        })
    }

    /// The file's text.
    pub fn to_text(&self, format: FileFormat) -> Result<String, DesignFileError> {
        match format {
            FileFormat::Json => serde_json::to_string_pretty(self)
                .map_err(|e| DesignFileError::Write(e.to_string())),
            FileFormat::Toml => toml::to_string(self)
                .map(|t| crate::limits::toml_exponent_form(&t))
                .map_err(|e| DesignFileError::Write(e.to_string())),
        }
    }

    /// Reads a design file: the version, the spec, and the stored gains against the spec's
    /// design (see module docs). The design returned is the one computed from the spec.
    pub fn parse(text: &str, format: FileFormat) -> Result<Self, DesignFileError> {
        let first = |e: String| ReadError::Syntax(e.lines().next().unwrap_or("").to_string());
        let value = read_value(text, format)?;
        let stored: DesignFile =
            serde_json::from_value(value.clone()).map_err(|e| first(e.to_string()))?;
        // a top-level key the format does not have would be dropped silently by the flattened
        // design: refuse it, with the nearest known key
        let known =
            serde_json::to_value(&stored).map_err(|e| DesignFileError::Write(e.to_string()))?;
        if let (Some(given), Some(known)) = (value.as_object(), known.as_object()) {
            if let Some(e) =
                observer_core::design_file::unknown_key(given, known.keys().map(String::as_str))
            {
                return Err(e.into());
            }
        }
        if let Some(law) = &stored.law {
            law.validate(stored.spec.axes)?;
        }
        if let Some(name) = &stored.plant {
            check_plant_name(name)?;
        }
        let fresh = Self {
            law: stored.law.clone(),
            plant: stored.plant.clone(),
            ..Self::new(&stored.spec)?
        };
        let as_value =
            |d: &Design| serde_json::to_value(d).map_err(|e| DesignFileError::Write(e.to_string()));
        if let Some(at) =
            first_difference(&as_value(&stored.design)?, &as_value(&fresh.design)?, "")
        {
            return Err(ReadError::Stale { at }.into());
        }
        Ok(fresh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use observer_core::design_file::rounding_agrees;

    #[test]
    fn duplicate_and_unknown_keys_are_refused_by_name() {
        let json = DesignFile::new(&DesignSpec::paper())
            .unwrap()
            .to_text(FileFormat::Json)
            .unwrap();
        let twice = json.replacen(
            "\"format_version\": 1,",
            "\"format_version\": 2, \"format_version\": 1,",
            1,
        );
        assert_ne!(twice, json);
        match DesignFile::parse(&twice, FileFormat::Json) {
            Err(e @ DesignFileError::Read(ReadError::Key { .. })) => assert_eq!(
                e.to_string(),
                "key `format_version`: given twice; each key appears once"
            ),
            other => panic!("{other:?}"),
        }
        let unknown = json.replacen(
            "\"format_version\": 1,",
            "\"format_version\": 1, \"gain\": 3,",
            1,
        );
        match DesignFile::parse(&unknown, FileFormat::Json) {
            Err(e @ DesignFileError::Read(ReadError::Key { .. })) => assert_eq!(
                e.to_string(),
                "key `gain`: not a key of a design file (did you mean `gains`?)"
            ),
            other => panic!("{other:?}"),
        }
        // TOML refuses a duplicate in its parser
        let toml_text = DesignFile::new(&DesignSpec::paper())
            .unwrap()
            .to_text(FileFormat::Toml)
            .unwrap();
        let twice = toml_text.replacen(
            "format_version = 1",
            "format_version = 2\nformat_version = 1",
            1,
        );
        assert!(DesignFile::parse(&twice, FileFormat::Toml).is_err());
    }

    #[test]
    fn rounding_measures_agree_loosely_and_only_they() {
        // another processor's rounding: a tiny measure 3x off is the same design
        let file = DesignFile::new(&DesignSpec::paper()).unwrap();
        let mut value = serde_json::to_value(&file).unwrap();
        let fe = &mut value["bound"]["lyapunov"]["forward_error_estimate"];
        let stored = fe.as_f64().unwrap();
        assert!(stored > 0.0 && stored < 1e-10, "{stored}");
        *fe = serde_json::json!(3.0 * stored);
        let text = serde_json::to_string(&value).unwrap();
        assert!(DesignFile::parse(&text, FileFormat::Json).is_ok());
        // a measure that says the solve lost its accuracy is another design
        value["bound"]["lyapunov"]["forward_error_estimate"] = serde_json::json!(1e-3);
        let text = serde_json::to_string(&value).unwrap();
        assert!(matches!(
            DesignFile::parse(&text, FileFormat::Json),
            Err(DesignFileError::Read(ReadError::Stale { at })) if at.contains("forward_error_estimate")
        ));
        // the rule itself
        assert!(rounding_agrees(4.4e-15, 1.55e-14) && rounding_agrees(0.0, 1e-11));
        assert!(rounding_agrees(1e-6, 5e-6) && !rounding_agrees(1e-6, 2e-5));
        assert!(!rounding_agrees(0.0, 1e-9));
        // every other number keeps the 1e-9 rule: sep_estimate 0.1 % off is refused
        let mut value = serde_json::to_value(&file).unwrap();
        let sep = &mut value["bound"]["lyapunov"]["sep_estimate"];
        *sep = serde_json::json!(sep.as_f64().unwrap() * 1.001);
        let text = serde_json::to_string(&value).unwrap();
        assert!(DesignFile::parse(&text, FileFormat::Json).is_err());
    }

    #[test]
    fn both_formats_round_trip_and_edits_are_refused() {
        let file = DesignFile::new(&DesignSpec::paper()).unwrap();
        for format in [FileFormat::Json, FileFormat::Toml] {
            let text = file.to_text(format).unwrap();
            assert_eq!(DesignFile::parse(&text, format).unwrap(), file);
        }
        let json = file.to_text(FileFormat::Json).unwrap();
        let edited = json.replacen("2100.0", "2200.0", 1);
        assert_ne!(edited, json);
        match DesignFile::parse(&edited, FileFormat::Json) {
            Err(DesignFileError::Read(ReadError::Stale { at })) => {
                assert!(at.starts_with("gains[0][0] = 2.2e3"), "{at}")
            }
            other => panic!("{other:?}"),
        }
        let old = json.replacen("\"format_version\": 1,", "", 1);
        assert_eq!(
            DesignFile::parse(&old, FileFormat::Json),
            Err(DesignFileError::Read(ReadError::Unversioned))
        );
        let future = json.replacen("\"format_version\": 1,", "\"format_version\": 2,", 1);
        assert_eq!(
            DesignFile::parse(&future, FileFormat::Json),
            Err(DesignFileError::Read(ReadError::Version { found: 2 }))
        );
        assert!(matches!(
            DesignFile::parse("{", FileFormat::Json),
            Err(DesignFileError::Read(ReadError::Syntax(_)))
        ));
    }
}

#[cfg(test)]
mod law_tests {
    use super::*;

    fn with_law(law: &str, plant: &str) -> Result<DesignFile, DesignFileError> {
        let spec = DesignSpec {
            axes: 1,
            input_gain: vec![0.4],
            sample_time: Some(5e-4),
            ..DesignSpec::paper()
        };
        let text = DesignFile::new(&spec)
            .unwrap()
            .to_text(FileFormat::Json)
            .unwrap();
        let text = text.replacen('{', &format!("{{ {law} {plant}"), 1);
        DesignFile::parse(&text, FileFormat::Json)
    }

    #[test]
    fn the_law_and_the_plant_name_travel_with_the_design() {
        let f = with_law(
            r#""law": {"kp": [4096.0], "kd": [128.0], "rule": "w_c = w_o / 4"},"#,
            r#""plant": "x","#,
        )
        .unwrap();
        assert_eq!(f.law.as_ref().unwrap().axis(0), Some([4096.0, 128.0]));
        assert_eq!(f.plant.as_deref(), Some("x"));
        // written and read again
        let back =
            DesignFile::parse(&f.to_text(FileFormat::Toml).unwrap(), FileFormat::Toml).unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn a_bad_law_or_plant_name_is_refused_with_its_key() {
        for (law, plant, want) in [
            (
                r#""law": {"kp": [0.0], "kd": [1.0]},"#,
                "",
                "key `law.kp`: 0: each must be in (0, 1e12]",
            ),
            (
                r#""law": {"kp": [1.0, 2.0], "kd": [1.0]},"#,
                "",
                "key `law.kp`: 2 values for 1 axes; give one per axis",
            ),
            (
                r#""law": {"kp": [1.0], "kd": [2e6]},"#,
                "",
                "key `law.kd`: 2e6: each must be in (0, 1e6]",
            ),
            (
                "",
                r#""plant": "a b","#,
                "key `plant`: a b: 1..=16 ASCII letters, digits or _ (a plant file's name)",
            ),
        ] {
            let e = with_law(law, plant).unwrap_err();
            assert_eq!(e.to_string(), want);
        }
        let e = with_law(r#""law": {"kp": [1.0], "kd": [1.0], "ki": 3},"#, "").unwrap_err();
        assert!(e.to_string().contains("ki"), "{e}");
    }
}
