//! The documented ranges of every design input, checked before any computation.
//!
//! Each range keeps the design inside the space where its algorithms are accurate and where
//! their cost is bounded (every design inside the ranges takes well under a second on a
//! 2-core machine and a few MB). The costs that depend on ratios of the inputs are:
//!
//! * the spread `max |s| / min |Re s|` is limited to [`MAX_SPREAD`] = 1e6: the exact worst
//!   cases step through the slow modes in doubling steps, so a design at spread 1e5 takes at
//!   most about a second (m = 12); at spread 1e6 with a pole repeated ten or more times their
//!   step budget can run out (exit 1, in about 2.5 s). `geso bound` (the tracking cascade and
//!   the simulated bang-bang check) and the LMI synthesis region stay at spreads of 1e3, the
//!   range they are tested over; the exact worst cases (observer-design's `l1`) alone
//!   take spreads of 1e6 in milliseconds (doubling steps after the fast modes decay);
//! * the discrete worst cases (observer-design's `sampled_l1`) span about `1 / (alpha T)` samples;
//!   after the first 200 they are summed in doubling blocks, so their cost no longer
//!   grows with `1 / (alpha T)` (`alpha T = 1e-9` in 0.1 s at m = 12); below
//!   `alpha T = `[`MIN_ALPHA_T`] the doubled powers of the sampled error map stop contracting
//!   within `2^40` samples;
//! * the ZOH poles `z = e^(sT)` are computed in delta form; with `max |s| T` above
//!   [`MAX_MODULUS_T`] they underflow towards `z = 0` and the Stein equation loses its digits.
//!
//! | input | range |
//! |---|---|
//! | order `m` | [`ORDER`] `1..=12` |
//! | axes | [`AXES`] `1..=16` |
//! | bandwidth `w_o`, and `|s|` of every explicit pole | [`POLE_MODULUS`] `[1e-3, 1e6]` rad/s |
//! | pole spread `max |s| / min |Re s|` per axis | `<= 1e6` ([`MAX_SPREAD`]) |
//! | input gain `beta` (absolute value) | [`INPUT_GAIN`] `[1e-6, 1e6]` |
//! | `kappa_m` | [`KAPPA`] `(0, 1e12]` |
//! | sample time `T` | [`SAMPLE_TIME`] `[1e-7, 1e-2]` s |
//! | `max |s| T` | `<= 10` ([`MAX_MODULUS_T`]) |
//! | `alpha T` (slowest decay rate times `T`) | `>= 1e-9` ([`MIN_ALPHA_T`]) |
//!
//! ```
//! use observer_core::spec::{check_ranges, DesignSpec, SpecError};
//! let spec = DesignSpec { order: 30, axes: 1, bandwidth: Some(300.0), ..DesignSpec::default() };
//! let e = check_ranges(&spec).unwrap_err();
//! assert!(matches!(e, SpecError::Range(ref r) if r.name == "order"));
//! assert!(e.to_string().contains("1..=12"));
//! ```

use crate::poles::PoleSet;
use std::ops::RangeInclusive;

/// Disturbance-model orders `m`.
pub const ORDER: RangeInclusive<usize> = 1..=12;
/// Number of axes.
pub const AXES: RangeInclusive<usize> = 1..=16;
/// `|s|` of every observer pole (and the bandwidth), rad/s.
pub const POLE_MODULUS: (f64, f64) = (1e-3, 1e6);
/// Largest `max |s| / min |Re s|` of one axis' poles.
pub const MAX_SPREAD: f64 = 1e6;
/// `|beta|` of every axis.
pub const INPUT_GAIN: (f64, f64) = (1e-6, 1e6);
/// `kappa_m`: the lower end is excluded.
pub const KAPPA: (f64, f64) = (0.0, 1e12);
/// Sample time `T` in seconds.
pub const SAMPLE_TIME: (f64, f64) = (1e-7, 1e-2);
/// Largest `max |s| T`.
pub const MAX_MODULUS_T: f64 = 10.0;
/// Smallest `alpha T`, `alpha = min |Re s|`.
pub const MIN_ALPHA_T: f64 = 1e-9;

/// An input outside its documented range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{name} = {value}: {rule}")]
pub struct RangeError {
    /// the input's name (a [`crate::spec::DesignSpec`] field: `order`, `axes`, `bandwidth`,
    /// `poles`, `input_gain`, `kappa`, `sample_time`)
    pub name: &'static str,
    /// the value as given
    pub value: String,
    /// the rule it breaks, with the range
    pub rule: String,
}

impl RangeError {
    fn new(name: &'static str, value: impl std::fmt::Display, rule: String) -> Self {
        Self {
            name,
            value: value.to_string(),
            rule,
        }
    }
}

/// A number as messages print it: the shortest text that reads back to the same `f64`, in
/// exponent form outside `[1e-3, 1e5)` (`1e308`, not 309 digits; `2.5e-7`, `300`).
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-3..1e5).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A user's text as a message shows it: control characters escaped (a newline as `\n`, so
/// that an error stays one line) and cut after `max` characters with `...` and the full
/// length.
///
/// ```
/// use observer_core::limits::quoted;
/// assert_eq!(quoted("out\ndir", 64), "out\\ndir");
/// assert_eq!(quoted(&"x".repeat(100), 8), "xxxxxxxx... (100 characters)");
/// ```
pub fn quoted(text: &str, max: usize) -> String {
    let count = text.chars().count();
    let mut s: String = text
        .chars()
        .take(max)
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect();
    if count > max {
        s.push_str(&format!("... ({count} characters)"));
    }
    s
}

/// TOML text with every float literal outside `[1e-3, 1e5)` rewritten in exponent form
/// (`1e-300`, not 300 zeros; the `toml` crate writes floats in plain decimal). Quoted
/// strings and comments are left as they are; integers too.
///
/// ```
/// use observer_core::limits::toml_exponent_form;
/// let t = "a = 0.000000000001\nb = [2.5, 300000000000.0]\nname = \"0.0000001\"\nn = 5\n";
/// assert_eq!(toml_exponent_form(t), "a = 1e-12\nb = [2.5, 3e11]\nname = \"0.0000001\"\nn = 5\n");
/// ```
pub fn toml_exponent_form(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.char_indices().peekable();
    let bytes = text.as_bytes();
    while let Some((i, c)) = chars.next() {
        match c {
            '"' | '\'' => {
                // a string (basic with escapes, or literal) up to its closing quote
                out.push(c);
                let mut escaped = false;
                for (_, d) in chars.by_ref() {
                    out.push(d);
                    if c == '"' && d == '\\' && !escaped {
                        escaped = true;
                        continue;
                    }
                    if d == c && !escaped {
                        break;
                    }
                    escaped = false;
                }
            }
            '#' => {
                out.push(c);
                while let Some(&(_, d)) = chars.peek() {
                    if d == '\n' {
                        break;
                    }
                    out.push(d);
                    chars.next();
                }
            }
            '-' | '+' | '0'..='9' if i == 0 || !is_word(bytes[i - 1]) => {
                let mut end = i + c.len_utf8();
                while let Some(&(j, d)) = chars.peek() {
                    if d.is_ascii_alphanumeric() || matches!(d, '.' | '-' | '+' | '_') {
                        end = j + d.len_utf8();
                        chars.next();
                    } else {
                        break;
                    }
                }
                let token = &text[i..end];
                let is_float = token.contains('.') && !token.contains(':');
                match token.replace('_', "").parse::<f64>() {
                    Ok(v) if is_float && v.is_finite() => {
                        let s = num(v);
                        // TOML floats need a fraction or an exponent
                        if s.contains(['.', 'e']) {
                            out.push_str(&s);
                        } else {
                            out.push_str(&format!("{s}.0"));
                        }
                    }
                    _ => out.push_str(token),
                }
            }
            _ => out.push(c),
        }
    }
    out
}

fn is_word(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_' || b == b'.'
}

/// `n` and the noun in the number it takes: `count(1, "axis", "axes")` is `"1 axis"`,
/// `count(3, "axis", "axes")` is `"3 axes"`.
///
/// ```
/// use observer_core::limits::count;
/// assert_eq!(count(1, "axis", "axes"), "1 axis");
/// assert_eq!(count(0, "axis", "axes"), "0 axes");
/// ```
pub fn count(n: usize, singular: &str, plural: &str) -> String {
    format!("{n} {}", if n == 1 { singular } else { plural })
}

/// Relative slack of the combined limits (`max|s| T`, `alpha T`, the spread), so that a
/// product that is on the limit in decimal (`2e3 * 1e-7`) is not refused for its rounding.
const SLACK: f64 = 1e-12;

/// `true` when `v` lies in `[lo, hi]` (NaN never does).
pub fn within(v: f64, (lo, hi): (f64, f64)) -> bool {
    v >= lo && v <= hi
}

/// Checks the order `m`.
pub fn check_order(order: usize) -> Result<(), RangeError> {
    if ORDER.contains(&order) {
        return Ok(());
    }
    Err(RangeError::new(
        "order",
        order,
        format!(
            "must be an integer in {}..={} (the disturbance model needs m >= 1; beyond m = {} the gains span more than f64 can hold at high bandwidth)",
            ORDER.start(),
            ORDER.end(),
            ORDER.end()
        ),
    ))
}

/// Checks the number of axes.
pub fn check_axes(axes: usize) -> Result<(), RangeError> {
    if AXES.contains(&axes) {
        return Ok(());
    }
    Err(RangeError::new(
        "axes",
        axes,
        format!(
            "must be an integer in {}..={} (the bound (9) couples all axes in one Lyapunov equation)",
            AXES.start(),
            AXES.end()
        ),
    ))
}

/// Checks a bandwidth `w_o` (rad/s).
pub fn check_bandwidth(w: f64) -> Result<(), RangeError> {
    if within(w, POLE_MODULUS) {
        return Ok(());
    }
    Err(RangeError::new(
        "bandwidth",
        num(w),
        format!(
            "must be in [{:e}, {:e}] rad/s",
            POLE_MODULUS.0, POLE_MODULUS.1
        ),
    ))
}

/// `max |s| / min |Re s|` of a pole set.
pub fn spread(poles: &PoleSet) -> f64 {
    poles.max_modulus() / poles.alpha()
}

/// Checks an explicit pole set: every modulus in [`POLE_MODULUS`] and the spread at most
/// [`MAX_SPREAD`] (stability and conjugate pairs are checked by [`PoleSet::new`]).
pub fn check_poles(poles: &PoleSet) -> Result<(), RangeError> {
    for s in poles.as_slice() {
        if !within(s.norm(), POLE_MODULUS) {
            return Err(RangeError::new(
                "poles",
                crate::poles::format_pole(*s),
                format!(
                    "every pole's modulus |s| must be in [{:e}, {:e}] rad/s",
                    POLE_MODULUS.0, POLE_MODULUS.1
                ),
            ));
        }
    }
    let r = spread(poles);
    if !(r <= MAX_SPREAD * (1.0 + SLACK)) {
        return Err(RangeError::new(
            "poles",
            poles
                .as_slice()
                .iter()
                .map(|s| crate::poles::format_pole(*s))
                .collect::<Vec<_>>()
                .join(","),
            format!("the spread max|s| / min|Re s| = {r:.3e} exceeds {MAX_SPREAD:e}"),
        ));
    }
    Ok(())
}

/// Checks an input gain `beta`.
pub fn check_input_gain(beta: f64) -> Result<(), RangeError> {
    if within(beta.abs(), INPUT_GAIN) {
        return Ok(());
    }
    Err(RangeError::new(
        "input_gain",
        num(beta),
        format!(
            "|beta| must be in [{:e}, {:e}] (1/kg or 1/(kg m^2))",
            INPUT_GAIN.0, INPUT_GAIN.1
        ),
    ))
}

/// Checks `kappa_m`.
pub fn check_kappa(kappa: f64) -> Result<(), RangeError> {
    if kappa > KAPPA.0 && kappa <= KAPPA.1 {
        return Ok(());
    }
    Err(RangeError::new(
        "kappa",
        num(kappa),
        format!("must be in (0, {:e}] (units of xi per s^m)", KAPPA.1),
    ))
}

/// Checks a sample time on its own.
pub fn check_sample_time(t: f64) -> Result<(), RangeError> {
    if within(t, SAMPLE_TIME) {
        return Ok(());
    }
    Err(RangeError::new(
        "sample_time",
        num(t),
        format!("must be in [{:e}, {:e}] s", SAMPLE_TIME.0, SAMPLE_TIME.1),
    ))
}

/// Checks `max |s| T <= MAX_MODULUS_T`: the ZOH observer of these poles at this sample
/// time is computable (the simulator's rule; see [`check_sampled_cost`] for the design's).
pub fn check_sampled(poles: &PoleSet, t: f64) -> Result<(), RangeError> {
    check_sample_time(t)?;
    let wt = poles.max_modulus() * t;
    if !(wt <= MAX_MODULUS_T * (1.0 + SLACK)) {
        return Err(RangeError::new(
            "sample_time",
            num(t),
            format!(
                "max|s| T = {wt:.3e} exceeds {MAX_MODULUS_T} (the discrete poles e^(sT) underflow towards 0): sample faster or lower the bandwidth"
            ),
        ));
    }
    Ok(())
}

/// [`check_sampled`] plus `alpha T >= MIN_ALPHA_T`: the discrete worst-case sums over the
/// samples of the decay time stay bounded.
pub fn check_sampled_cost(poles: &PoleSet, t: f64) -> Result<(), RangeError> {
    check_sampled(poles, t)?;
    let at = poles.alpha() * t;
    if !(at >= MIN_ALPHA_T * (1.0 - SLACK)) {
        return Err(RangeError::new(
            "sample_time",
            num(t),
            format!(
                "alpha T = {at:.3e} is below {MIN_ALPHA_T:e} (alpha = min|Re s| = {:.3e} rad/s): the discrete worst cases span about 1/(alpha T) samples and the doubled powers of the sampled error map stop contracting; sample slower or move the slowest pole left",
                poles.alpha()
            ),
        ));
    }
    Ok(())
}
