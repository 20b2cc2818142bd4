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
use serde::{Deserialize, Serialize};

/// The version of the layout this library writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// JSON or TOML.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileFormat {
    /// JSON (`.json`)
    Json,
    /// TOML (`.toml`)
    Toml,
}

impl FileFormat {
    /// TOML for a path ending in `.toml`, JSON otherwise.
    pub fn of_path(path: &std::path::Path) -> Self {
        if path.extension().is_some_and(|e| e == "toml") {
            FileFormat::Toml
        } else {
            FileFormat::Json
        }
    }
}

/// Errors of reading a design file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignFileError {
    /// Not JSON/TOML of a design file (the first line of the parser's message).
    #[error("not a design file: {0}")]
    Syntax(String),
    /// No `format_version`: a design written before the format was versioned.
    #[error("no format_version: not a versioned design file (write it again with `geso design -o FILE`)")]
    Unversioned,
    /// A version this library does not read.
    #[error("format_version {found}: this version reads format_version {FORMAT_VERSION}")]
    Version {
        /// the file's version
        found: u64,
    },
    /// A key given twice (at any level), or a top-level key the format does not have.
    #[error("key `{key}`: {rule}")]
    Key {
        /// the key (its path for a nested duplicate)
        key: String,
        /// why it is refused
        rule: String,
    },
    /// The spec does not design.
    #[error("its spec does not design: {0}")]
    Spec(#[from] DesignError),
    /// The stored design is not the spec's design.
    #[error("its numbers differ from the design of its spec at {at}: the file was edited or written by other numerics; write it again with `geso design -o`")]
    Stale {
        /// where, and the two values
        at: String,
    },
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

/// The gains of the tracking law `u = (a_ref + k_d (v_ref - v) + k_p (q_ref - q) - xi) / beta`
/// per axis, and the rule they came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Law {
    /// `k_p` per axis (1/s^2), each in (0, 1e12]
    pub kp: Vec<f64>,
    /// `k_d` per axis (1/s), each in (0, 1e6]
    pub kd: Vec<f64>,
    /// how they were chosen (`w_c = w_o / 4, k_p = w_c^2, k_d = 2 w_c`)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rule: Option<String>,
}

impl Law {
    /// `[k_p, k_d]` of axis `i`.
    pub fn axis(&self, i: usize) -> Option<[f64; 2]> {
        Some([*self.kp.get(i)?, *self.kd.get(i)?])
    }

    /// Checks one gain pair per axis of `axes`, each in its range.
    fn validate(&self, axes: usize) -> Result<(), DesignFileError> {
        let key = |k: &str, rule: String| DesignFileError::Key {
            key: format!("law.{k}"),
            rule,
        };
        for (name, v, hi) in [("kp", &self.kp, 1e12), ("kd", &self.kd, 1e6)] {
            if v.len() != axes {
                return Err(key(
                    name,
                    format!("{} values for {axes} axes; give one per axis", v.len()),
                ));
            }
            if let Some(x) = v.iter().find(|x| !(**x > 0.0 && **x <= hi)) {
                return Err(key(
                    name,
                    format!(
                        "{}: each must be in (0, {}]",
                        crate::limits::num(*x),
                        crate::limits::num(hi)
                    ),
                ));
            }
        }
        if let Some(r) = &self.rule {
            if r.len() > 200 {
                return Err(key("rule", "at most 200 characters".into()));
            }
        }
        Ok(())
    }
}

/// Fields that measure rounding error, compared loosely (see the module docs): on another
/// processor the same design measures, for example, a forward error estimate of 1.6e-14
/// instead of 4.4e-15.
pub const ROUNDING_MEASURES: [&str; 4] = [
    "residual",
    "balanced_residual",
    "forward_error_estimate",
    "component_worst_case_accuracy",
];

/// Whether two values of a rounding-error measure agree: both at most 1e-10, or within a
/// factor of 10.
fn rounding_agrees(a: f64, b: f64) -> bool {
    let (lo, hi) = (a.abs().min(b.abs()), a.abs().max(b.abs()));
    hi <= 1e-10 || hi <= 10.0 * lo
}

/// The first place where two JSON values differ: a number by more than 1e-9 relative (a
/// rounding-error measure by [`rounding_agrees`]), or anything else at all; `None` when
/// they agree.
fn first_difference(
    stored: &serde_json::Value,
    fresh: &serde_json::Value,
    at: &str,
) -> Option<String> {
    use serde_json::Value;
    match (stored, fresh) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64()?, b.as_f64()?);
            let scale = a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
            let field = at.rsplit('.').next().unwrap_or(at);
            let agree = if ROUNDING_MEASURES.contains(&field) {
                rounding_agrees(a, b)
            } else {
                (a - b).abs() / scale <= 1e-9
            };
            (!agree).then(|| format!("{at} = {a:e} (its spec designs {b:e})"))
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => a
            .iter()
            .zip(b)
            .enumerate()
            .find_map(|(i, (x, y))| first_difference(x, y, &format!("{at}[{i}]"))),
        (Value::Object(a), Value::Object(b)) if a.len() == b.len() => {
            a.iter().find_map(|(k, x)| {
                let name = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                match b.get(k) {
                    Some(y) => first_difference(x, y, &name),
                    None => Some(format!("{name} (not in the design of its spec)")),
                }
            })
        }
        (a, b) if a == b => None,
        _ => Some(format!(
            "{} (its spec designs another value)",
            if at.is_empty() { "the design" } else { at }
        )),
    }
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
        let first = |e: String| DesignFileError::Syntax(e.lines().next().unwrap_or("").to_string());
        let value: serde_json::Value = match format {
            FileFormat::Json => {
                let strict: Strict = serde_json::from_str(text).map_err(|e| {
                    let m = e.to_string();
                    match m.strip_prefix(DUPLICATE) {
                        Some(rest) => {
                            let key = rest.split('`').next().unwrap_or("").to_string();
                            DesignFileError::Key {
                                key,
                                rule: "given twice; each key appears once".into(),
                            }
                        }
                        None => first(m),
                    }
                })?;
                strict.0
            }
            FileFormat::Toml => {
                let t: toml::Value = toml::from_str(text).map_err(|e| first(e.to_string()))?;
                serde_json::to_value(t).map_err(|e| first(e.to_string()))?
            }
        };
        match value.get("format_version") {
            None => return Err(DesignFileError::Unversioned),
            Some(v) if v.as_u64() == Some(FORMAT_VERSION as u64) => {}
            Some(v) => {
                return Err(DesignFileError::Version {
                    found: v.as_u64().unwrap_or(u64::MAX),
                })
            }
        }
        let stored: DesignFile =
            serde_json::from_value(value.clone()).map_err(|e| first(e.to_string()))?;
        // a top-level key the format does not have would be dropped silently by the flattened
        // design: refuse it, with the nearest known key
        let known =
            serde_json::to_value(&stored).map_err(|e| DesignFileError::Write(e.to_string()))?;
        if let (Some(given), Some(known)) = (value.as_object(), known.as_object()) {
            if let Some(key) = given.keys().find(|k| !known.contains_key(*k)) {
                let nearest = known
                    .keys()
                    .map(|k| (strsim::jaro_winkler(k, key), k))
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .filter(|(score, _)| *score > 0.8)
                    .map(|(_, k)| format!(" (did you mean `{k}`?)"))
                    .unwrap_or_default();
                return Err(DesignFileError::Key {
                    key: crate::limits::quoted(key, 64),
                    rule: format!("not a key of a design file{nearest}"),
                });
            }
        }
        if let Some(law) = &stored.law {
            law.validate(stored.spec.axes)?;
        }
        if let Some(name) = &stored.plant {
            let ok = (1..=16).contains(&name.len())
                && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
            if !ok {
                return Err(DesignFileError::Key {
                    key: "plant".into(),
                    rule: format!(
                        "{}: 1..=16 ASCII letters, digits or _ (a plant file's name)",
                        crate::limits::quoted(name, 32)
                    ),
                });
            }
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
            return Err(DesignFileError::Stale { at });
        }
        Ok(fresh)
    }
}

/// The message prefix of a duplicate key found by [`Strict`].
const DUPLICATE: &str = "duplicate key `";

/// A JSON value read with every object's keys checked for duplicates (serde_json keeps the
/// last silently).
struct Strict(serde_json::Value);

impl<'de> Deserialize<'de> for Strict {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(StrictVisitor)
    }
}

struct StrictVisitor;

impl<'de> serde::de::Visitor<'de> for StrictVisitor {
    type Value = Strict;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Strict, E> {
        Ok(Strict(v.into()))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Strict, E> {
        Ok(Strict(v.into()))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Strict, E> {
        Ok(Strict(v.into()))
    }
    fn visit_f64<E>(self, v: f64) -> Result<Strict, E> {
        Ok(Strict(v.into()))
    }
    fn visit_str<E>(self, v: &str) -> Result<Strict, E> {
        Ok(Strict(v.into()))
    }
    fn visit_unit<E>(self) -> Result<Strict, E> {
        Ok(Strict(serde_json::Value::Null))
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Strict, A::Error> {
        let mut items = Vec::new();
        while let Some(Strict(v)) = seq.next_element()? {
            items.push(v);
        }
        Ok(Strict(serde_json::Value::Array(items)))
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Strict, A::Error> {
        let mut object = serde_json::Map::new();
        while let Some(key) = map.next_key::<String>()? {
            let Strict(value) = map.next_value()?;
            if object.contains_key(&key) {
                return Err(serde::de::Error::custom(format!(
                    "{DUPLICATE}{}`",
                    crate::limits::quoted(&key, 64)
                )));
            }
            object.insert(key, value);
        }
        Ok(Strict(serde_json::Value::Object(object)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
            Err(e @ DesignFileError::Key { .. }) => assert_eq!(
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
            Err(e @ DesignFileError::Key { .. }) => assert_eq!(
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
            Err(DesignFileError::Stale { at }) if at.contains("forward_error_estimate")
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
            Err(DesignFileError::Stale { at }) => {
                assert!(at.starts_with("gains[0][0] = 2.2e3"), "{at}")
            }
            other => panic!("{other:?}"),
        }
        let old = json.replacen("\"format_version\": 1,", "", 1);
        assert_eq!(
            DesignFile::parse(&old, FileFormat::Json),
            Err(DesignFileError::Unversioned)
        );
        let future = json.replacen("\"format_version\": 1,", "\"format_version\": 2,", 1);
        assert_eq!(
            DesignFile::parse(&future, FileFormat::Json),
            Err(DesignFileError::Version { found: 2 })
        );
        assert!(matches!(
            DesignFile::parse("{", FileFormat::Json),
            Err(DesignFileError::Syntax(_))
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
