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
    pub mass: [f64; 2],
    /// the damping's interval (N s/m)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<[f64; 2]>,
    /// the lag's interval (s)
    #[serde(default, skip_serializing_if = "Option::is_none")]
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constant: Option<[f64; 2]>,
    /// the stiffness's interval (N/m)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<[f64; 2]>,
    /// the Coulomb friction's interval (N)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coulomb: Option<[f64; 2]>,
    /// the sensor noise's interval (m)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<[f64; 2]>,
    /// the level J's p-value is rejected at (the residual's tests share [`REJECT_P`]);
    /// `None`: [`REJECT_P`]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_test_level: Option<f64>,
    /// what the residual's tests found the model to miss, one sentence each (empty: none)
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub misfit: Vec<String>,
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
        let intervals = [
            ("mass", Some(self.mass)),
            ("damping", self.damping),
            ("lag", self.lag),
            ("constant", self.constant),
            ("stiffness", self.stiffness),
            ("coulomb", self.coulomb),
            ("noise", self.noise),
        ];
        for (key, v) in intervals {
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
        Ok(())
    }
}
