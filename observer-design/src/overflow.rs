//! Radii beyond `f64`: bound (9)'s proven radius grows like `w_o^(2m)` and can exceed
//! `f64::MAX` at high order and bandwidth (its decimal logarithm is always reported beside
//! it). Such a radius is `f64::INFINITY` in Rust and `null` in JSON (a key left out in
//! TOML), and reads back as `f64::INFINITY`: a design file always round-trips.
//!
//! ```
//! #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
//! struct R {
//!     #[serde(with = "observer_design::overflow", default = "observer_design::overflow::beyond")]
//!     r: f64,
//! }
//! let json = serde_json::to_string(&R { r: f64::INFINITY }).unwrap();
//! assert_eq!(json, r#"{"r":null}"#);
//! assert_eq!(serde_json::from_str::<R>(&json).unwrap(), R { r: f64::INFINITY });
//! ```

use serde::{Deserialize, Deserializer, Serializer};

/// Writes a finite value as a number and anything else as `null` (`None`).
pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_some(v)
    } else {
        s.serialize_none()
    }
}

/// Reads a number, or `null` as `f64::INFINITY`.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// The value of a radius left out of a file: beyond `f64`.
pub fn beyond() -> f64 {
    f64::INFINITY
}

/// `log10(a * b)` of two positive numbers whose product may overflow.
pub fn log10_product(a: f64, b: f64) -> f64 {
    a.log10() + b.log10()
}

/// A radius for people: `1.234567e40`, or `10^412.3 (beyond f64)`.
pub fn format_radius(v: f64, log10: f64) -> String {
    if v.is_finite() {
        format!("{v:.6e}")
    } else {
        format!("10^{log10:.2} (beyond f64)")
    }
}
