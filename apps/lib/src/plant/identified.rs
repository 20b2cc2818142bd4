//! The `[identified]` table of a plant file: what `geso identify` estimated, with the
//! interval of every estimate: the uncertainty that tuning needs.
//!
//! ```toml
//! [identified]
//! method = "instrumental variables (GMM), the reference as instrument"
//! confidence = 0.95        # the intervals' level, [0.5, 0.999]
//! samples = 60000          # the record's samples and its sample time (s)
//! sample_time = 1e-4
//! mass = [2.49, 2.51]      # kg, [low, high]
//! damping = [9.6, 10.4]    # N s/m
//! lag = [9.4e-5, 1.06e-4]  # s
//! delay = 1                # samples
//! # delays = [1, 2]        # only when the data do not decide the delay: those consistent
//! model_test_p = 0.42      # Hansen's J test: below 0.01 the data reject the model
//! ```
//!
//! Every interval is optional but `mass`; each is `[low, high]` with `low <= high`, finite.

use serde::{Deserialize, Serialize};

/// The intervals of an identification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Identified {
    /// how the estimates were made
    pub method: String,
    /// the intervals' confidence level
    pub confidence: f64,
    /// the record's samples
    pub samples: usize,
    /// the record's sample time (s)
    pub sample_time: f64,
    /// the mass's interval (kg)
    #[serde(deserialize_with = "pair")]
    pub mass: [f64; 2],
    /// the damping's interval (N s/m)
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_pair"
    )]
    pub damping: Option<[f64; 2]>,
    /// the lag's interval (s)
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_pair"
    )]
    pub lag: Option<[f64; 2]>,
    /// the sensor delay found (samples)
    #[serde(default)]
    pub delay: usize,
    /// the delays consistent with the data when they do not decide it (empty: decided);
    /// the intervals hold the estimates at each
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub delays: Vec<usize>,
    /// the p-value of the model test (Hansen's J): below 0.01 the data reject the model
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_test_p: Option<f64>,
    /// the constant force's interval (N)
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_pair"
    )]
    pub constant: Option<[f64; 2]>,
    /// the stiffness's interval (N/m)
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_pair"
    )]
    pub stiffness: Option<[f64; 2]>,
    /// the Coulomb friction's interval (N)
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_pair"
    )]
    pub coulomb: Option<[f64; 2]>,
    /// the sensor noise's interval (m)
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_pair"
    )]
    pub noise: Option<[f64; 2]>,
    /// the level J's p-value is rejected at (the residual's tests share [`REJECT_P`]);
    /// `None`: [`REJECT_P`]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_test_level: Option<f64>,
    /// what the residual's tests found the model to miss, one sentence each (empty: none)
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub misfit: Vec<String>,
}

/// An interval written as exactly two numbers (`[low, high]`; a third is an error, not
/// dropped).
fn pair<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v: Vec<f64> = Vec::deserialize(d)?;
    match v.as_slice() {
        [lo, hi] => Ok([*lo, *hi]),
        _ => Err(serde::de::Error::custom(format!(
            "an interval is [low, high], two numbers, not {}",
            v.len()
        ))),
    }
}

fn optional_pair<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    pair(d).map(Some)
}

/// Below this p-value of the model test the data reject the identified model.
pub const REJECT_P: f64 = 0.01;

impl Identified {
    /// Why the data reject the identified model (the model test below [`REJECT_P`], or a
    /// misfit the residual's tests found), `None` when they do not.
    pub fn rejection(&self) -> Option<String> {
        let num = observer_design::limits::num;
        let mut why: Vec<String> = Vec::new();
        let level = self.model_test_level.unwrap_or(REJECT_P);
        if let Some(p) = self.model_test_p.filter(|&p| p < level) {
            why.push(format!(
                "the model test rejects it (identified.model_test_p = {} < {})",
                num(p),
                num(level)
            ));
        }
        // the model test's own sentence is said above
        why.extend(
            self.misfit
                .iter()
                .filter(|m| !m.starts_with("the model test"))
                .cloned(),
        );
        (!why.is_empty()).then(|| why.join("; "))
    }

    /// Every interval the table can hold, by its parameter's name.
    fn intervals(&self) -> [(&'static str, Option<[f64; 2]>); 7] {
        [
            ("mass", Some(self.mass)),
            ("damping", self.damping),
            ("lag", self.lag),
            ("constant", self.constant),
            ("stiffness", self.stiffness),
            ("coulomb", self.coulomb),
            ("noise", self.noise),
        ]
    }

    /// Checks the level and the intervals: `(key, value, rule)` of the first that breaks one.
    pub fn check(&self) -> Result<(), (String, String, &'static str)> {
        let num = observer_design::limits::num;
        if !self.delays.is_empty()
            && (self.delays.iter().any(|&d| d > 8) || !self.delays.contains(&self.delay))
        {
            return Err((
                "identified.delays".into(),
                format!("{:?}", self.delays),
                "must be delays in 0..=8 samples that hold identified.delay",
            ));
        }
        if !(0.5..=0.999).contains(&self.confidence) {
            return Err((
                "identified.confidence".into(),
                num(self.confidence),
                "must be in [0.5, 0.999]",
            ));
        }
        for (key, v) in self.intervals() {
            if let Some([lo, hi]) = v {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err((
                        format!("identified.{key}"),
                        format!("[{}, {}]", num(lo), num(hi)),
                        "must be [low, high], finite, low <= high",
                    ));
                }
            }
        }
        if !(self.mass[0] > 0.0) {
            return Err((
                "identified.mass".into(),
                format!("[{}, {}]", num(self.mass[0]), num(self.mass[1])),
                "must be positive: a mass interval reaching 0 does not bound the input gain",
            ));
        }
        if !(self.sample_time.is_finite() && self.sample_time > 0.0 && self.sample_time <= 1.0) {
            return Err((
                "identified.sample_time".into(),
                num(self.sample_time),
                "must be a sample time in (0, 1] s",
            ));
        }
        if self.samples == 0 {
            return Err((
                "identified.samples".into(),
                "0".into(),
                "must be the record's samples, at least 1",
            ));
        }
        if self.delay > 8 {
            return Err((
                "identified.delay".into(),
                self.delay.to_string(),
                "must be in 0..=8 samples",
            ));
        }
        if let Some(p) = self.model_test_p.filter(|p| !(0.0..=1.0).contains(p)) {
            return Err((
                "identified.model_test_p".into(),
                num(p),
                "must be a p-value in [0, 1]",
            ));
        }
        if let Some(l) = self.model_test_level.filter(|l| !(*l > 0.0 && *l < 1.0)) {
            return Err((
                "identified.model_test_level".into(),
                num(l),
                "must be a level in (0, 1)",
            ));
        }
        Ok(())
    }

    /// Checks that every interval holds the plant file's own value of its parameter
    /// (`(name, value)` pairs: an interval beside the estimate it belongs to; a value of 0
    /// other than the mass is a term left out, as `geso identify` writes a lag below `T /
    /// 1000`).
    pub fn check_holds(
        &self,
        values: &[(&str, f64)],
    ) -> Result<(), (String, String, &'static str)> {
        let num = observer_design::limits::num;
        for (key, v) in self.intervals() {
            let (Some([lo, hi]), Some(&(_, value))) = (v, values.iter().find(|(n, _)| *n == key))
            else {
                continue;
            };
            if value == 0.0 && key != "mass" {
                continue;
            }
            // the interval's own rounding: its ends are printed to 17 digits
            let slack = 1e-12 * value.abs().max(lo.abs()).max(hi.abs());
            if value < lo - slack || value > hi + slack {
                return Err((
                    format!("identified.{key}"),
                    format!("[{}, {}] beside {key} = {}", num(lo), num(hi), num(value)),
                    "must hold the plant file's own value (the estimate it is the interval of)",
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::plant::single_axis::SingleAxis;

    const BASE: &str = "mass = 2.5\nforce_limit = 50.0\ndamping = 3.0\n";

    fn table(body: &str) -> String {
        format!(
            "{BASE}[identified]\nmethod = \"gmm\"\nconfidence = 0.95\nsamples = 1000\nsample_time = 1e-4\n{body}"
        )
    }

    /// The hostile tables of the audit: each refused, naming its key.
    #[test]
    fn a_lenient_table_is_refused_naming_its_key() {
        for (body, key) in [
            ("mass = [2.4, 2.5, 2.6]\n", "two numbers"),
            ("mass = [2.6, 2.7]\n", "identified.mass"),
            (
                "mass = [2.4, 2.6]\ndamping = [5.0, 6.0]\n",
                "identified.damping",
            ),
            (
                "mass = [2.4, 2.6]\nmodel_test_p = nan\n",
                "identified.model_test_p",
            ),
            (
                "mass = [2.4, 2.6]\nmodel_test_p = -0.5\n",
                "identified.model_test_p",
            ),
            (
                "mass = [2.4, 2.6]\ndelay = 1000000000\n",
                "identified.delay",
            ),
        ] {
            let err = SingleAxis::from_toml(&table(body)).unwrap_err().to_string();
            assert!(err.contains(key), "{body}: {err}");
        }
        for (field, key) in [
            ("sample_time = 1e-4", "sample_time = nan"),
            ("sample_time = 1e-4", "sample_time = inf"),
            ("sample_time = 1e-4", "sample_time = -1e-4"),
            ("samples = 1000", "samples = 0"),
        ] {
            let text = table("mass = [2.4, 2.6]\n").replace(field, key);
            let err = SingleAxis::from_toml(&text).unwrap_err().to_string();
            let name = key.split(' ').next().unwrap();
            assert!(err.contains(&format!("identified.{name}")), "{key}: {err}");
        }
        // the good table is read
        SingleAxis::from_toml(&table("mass = [2.4, 2.6]\ndamping = [2.0, 4.0]\n")).unwrap();
    }
}
