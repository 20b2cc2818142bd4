//! Reading design files: the layout's version, JSON read with every key checked for
//! duplicates, TOML, the keys of the format, the tracking law and plant name a file may
//! carry, and the comparison of stored numbers with the numbers its spec designs.
//!
//! `observer-design`'s `design_file` writes the files and reads them whole (bounds too);
//! [`read`] and [`FileRead::sampled`] read what generated code needs, the derive's path:
//! the spec, designed again by [`SampledDesign::new`], and every stored number the code is
//! built from checked against it (relative 1e-9), so firmware never builds from stale gains.
//!
//! ```
//! use observer_core::design_file::{read, FileFormat, ReadError};
//! let text = r#"{"format_version": 2, "spec": {}}"#;
//! assert!(matches!(read(text, FileFormat::Json), Err(ReadError::Version { found: 2 })));
//! ```

use crate::sampled::{SampledDesign, SampledError};
use crate::spec::DesignSpec;
use serde::{Deserialize, Serialize};
use serde_json::Value;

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
pub enum ReadError {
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
    Spec(#[from] SampledError),
    /// The stored design is not the spec's design.
    #[error("its numbers differ from the design of its spec at {at}: the file was edited or written by other numerics; write it again with `geso design -o`")]
    Stale {
        /// where, and the two values
        at: String,
    },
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
    pub fn validate(&self, axes: usize) -> Result<(), ReadError> {
        let key = |k: &str, rule: String| ReadError::Key {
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
pub fn rounding_agrees(a: f64, b: f64) -> bool {
    let (lo, hi) = (a.abs().min(b.abs()), a.abs().max(b.abs()));
    hi <= 1e-10 || hi <= 10.0 * lo
}

/// The first place where two JSON values differ: a number by more than 1e-9 relative (a
/// rounding-error measure by [`rounding_agrees`]), or anything else at all; `None` when
/// they agree.
pub fn first_difference(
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

/// Every top-level key a design file may hold.
pub const TOP_LEVEL_KEYS: [&str; 11] = [
    "format_version",
    "spec",
    "law",
    "plant",
    "order",
    "axes",
    "input_gain",
    "poles",
    "gains",
    "bound",
    "discrete",
];

/// The file's text as a JSON value (TOML converted), with duplicate keys refused and its
/// `format_version` checked.
pub fn read_value(text: &str, format: FileFormat) -> Result<Value, ReadError> {
    let first = |e: String| ReadError::Syntax(e.lines().next().unwrap_or("").to_string());
    let value: Value = match format {
        FileFormat::Json => {
            let strict: Strict = serde_json::from_str(text).map_err(|e| {
                let m = e.to_string();
                match m.strip_prefix(DUPLICATE) {
                    Some(rest) => {
                        let key = rest.split('`').next().unwrap_or("").to_string();
                        ReadError::Key {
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
        None => Err(ReadError::Unversioned),
        Some(v) if v.as_u64() == Some(FORMAT_VERSION as u64) => Ok(value),
        Some(v) => Err(ReadError::Version {
            found: v.as_u64().unwrap_or(u64::MAX),
        }),
    }
}

/// The first top-level key of `given` that is not in `known`, as an error naming the
/// nearest known key.
pub fn unknown_key<'a>(
    given: &serde_json::Map<String, Value>,
    known: impl Iterator<Item = &'a str> + Clone,
) -> Option<ReadError> {
    let key = given
        .keys()
        .find(|k| !known.clone().any(|n| n == k.as_str()))?;
    let nearest = known
        .map(|k| (strsim::jaro_winkler(k, key), k))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .filter(|(score, _)| *score > 0.8)
        .map(|(_, k)| format!(" (did you mean `{k}`?)"))
        .unwrap_or_default();
    Some(ReadError::Key {
        key: crate::limits::quoted(key, 64),
        rule: format!("not a key of a design file{nearest}"),
    })
}

/// Checks a plant name: 1..=16 ASCII letters, digits or `_`.
pub fn check_plant_name(name: &str) -> Result<(), ReadError> {
    let ok = (1..=16).contains(&name.len())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        return Ok(());
    }
    Err(ReadError::Key {
        key: "plant".into(),
        rule: format!(
            "{}: 1..=16 ASCII letters, digits or _ (a plant file's name)",
            crate::limits::quoted(name, 32)
        ),
    })
}

/// The parts of a design file every reader checks.
#[derive(Deserialize)]
struct Header {
    spec: DesignSpec,
    #[serde(default)]
    law: Option<Law>,
    #[serde(default)]
    plant: Option<String>,
}

/// A design file read up to its spec (see [`read`]).
#[derive(Clone, Debug)]
pub struct FileRead {
    /// the spec the design came from
    pub spec: DesignSpec,
    value: Value,
}

/// Reads a design file up to its spec: version, duplicate and unknown keys, the spec, the
/// law and the plant name. [`FileRead::sampled`] designs it and checks the stored numbers.
pub fn read(text: &str, format: FileFormat) -> Result<FileRead, ReadError> {
    let value = read_value(text, format)?;
    let header: Header = serde_json::from_value(value.clone())
        .map_err(|e| ReadError::Syntax(e.to_string().lines().next().unwrap_or("").into()))?;
    if let Some(e) = value
        .as_object()
        .and_then(|o| unknown_key(o, TOP_LEVEL_KEYS.iter().copied()))
    {
        return Err(e);
    }
    if let Some(law) = &header.law {
        law.validate(header.spec.axes)?;
    }
    if let Some(name) = &header.plant {
        check_plant_name(name)?;
    }
    Ok(FileRead {
        spec: header.spec,
        value,
    })
}

impl FileRead {
    /// The spec's sampled design, with every stored number it holds (order, axes, input
    /// gains, poles, continuous gains, and of `discrete` the sample time, `Phi`, `Gamma`,
    /// the current and predictor gains and the `z` poles) checked against it.
    pub fn sampled(&self) -> Result<SampledDesign, ReadError> {
        let d = SampledDesign::new(&self.spec)?;
        let poles: Vec<Vec<[f64; 2]>> = d.poles.iter().map(|p| p.clone().into()).collect();
        let fresh = serde_json::json!({
            "order": d.order,
            "axes": d.axes,
            "input_gain": d.input_gain,
            "poles": poles,
            "gains": d.gains,
            "discrete": {
                "sample_time": d.sample_time,
                "phi": d.phi,
                "gamma": d.gamma,
                "gains": d.discrete_gains,
                "predictor_gains": d.predictor_gains,
                "poles_z": d.poles_z,
            },
        });
        if let Some(at) = first_difference(&subset(&self.value, &fresh), &fresh, "") {
            return Err(ReadError::Stale { at });
        }
        Ok(d)
    }
}

/// The entries of `stored` at the keys of `shape` (recursively for objects); a missing key
/// is `null`, which differs from any number.
fn subset(stored: &Value, shape: &Value) -> Value {
    match shape {
        Value::Object(keys) => Value::Object(
            keys.iter()
                .map(|(k, v)| {
                    let s = stored.get(k).map_or(Value::Null, |s| subset(s, v));
                    (k.clone(), s)
                })
                .collect(),
        ),
        _ => stored.clone(),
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
