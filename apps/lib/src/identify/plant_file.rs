//! An identification as the plant file that `geso simulate`, `analyze` and `tune` read, and
//! as the table `geso identify` prints.

use super::{Identification, IdentifyError};
use crate::plant::identified::Identified;
use crate::plant::single_axis::{AxisParams, AxisSensor, Disturbance, Ripple};

pub use crate::plant::identified::REJECT_P;

fn interval(e: &super::fit::Estimate) -> [f64; 2] {
    [e.low, e.high]
}

/// Checks the force limit to write into the plant file: `None` (the record's largest force)
/// or a value in (0, 1e9] N.
pub fn check_force_limit(force_limit: Option<f64>) -> Result<(), IdentifyError> {
    match force_limit {
        Some(f) if !(f.is_finite() && f > 0.0 && f <= 1e9) => Err(IdentifyError::Option {
            name: "force_limit",
            value: observer_design::limits::num(f),
            rule: "must be in (0, 1e9] N",
        }),
        _ => Ok(()),
    }
}

/// The plant file's terms of fitted harmonics.
fn terms(harmonics: &[super::Harmonic]) -> Vec<Ripple> {
    harmonics
        .iter()
        .map(|h| Ripple {
            amplitude: h.amplitude.value,
            period: h.period,
            phase: h.phase,
        })
        .collect()
}

impl Identification {
    /// The plant file of the identified axis named `name`, with the drive's `force_limit`
    /// (N): `None` is refused ([`IdentifyError::NoForceLimit`]), since the record's largest
    /// force is only a lower bound of it. Estimates outside a key's range (a negative damping
    /// or friction, within its interval of 0) are written at the range's end.
    pub fn to_plant(
        &self,
        name: &str,
        force_limit: Option<f64>,
    ) -> Result<AxisParams, IdentifyError> {
        let fit = &self.fit;
        let get = |n: &str| self.estimate(n);
        let mass = get("mass").expect("always fitted");
        let damping = get("damping").expect("always fitted");
        let constant = get("constant").expect("always fitted");
        let stiffness = get("stiffness").expect("always fitted");
        let coulomb = get("coulomb");
        let force_limit = force_limit.ok_or_else(|| IdentifyError::NoForceLimit {
            peak: format!("{:.4}", self.peak_force),
        })?;
        let params = AxisParams {
            name: name.to_string(),
            mass: mass.value,
            nominal_mass: None,
            damping: damping.value.clamp(0.0, 1e6),
            force_limit,
            // a lag below a thousandth of the sample time acts as none on the sampled axis
            // (and would need that many more substeps to simulate); its interval stays below
            lag: if fit.lag.value < 1e-3 * self.sample_time {
                0.0
            } else {
                fit.lag.value.min(1.0)
            },
            sensor: AxisSensor {
                resolution: self.sensor.resolution.unwrap_or(1e-12).clamp(1e-12, 1e-3),
                noise: self.sensor.noise.value.min(1e-3),
                seed: 1,
                delay: fit.delay as u32,
            },
            disturbance: Disturbance {
                constant: constant.value,
                coulomb: coulomb.map_or(0.0, |c| c.value.max(0.0)),
                coulomb_velocity: self.options.coulomb_velocity.unwrap_or(1e-3),
                stiffness: stiffness.value.clamp(-1e6, 1e6),
                sinusoid: Vec::new(),
                ripple: terms(&self.ripple),
                gain_ripple: terms(&self.gain_ripple),
            },
            identified: Some(Identified {
                method: self.method().to_string(),
                confidence: self.options.confidence,
                samples: self.samples,
                sample_time: self.sample_time,
                mass: interval(mass),
                damping: Some(interval(damping)),
                lag: Some(interval(&fit.lag)),
                delay: fit.delay,
                delays: if fit.consistent_delays.len() > 1 {
                    fit.consistent_delays.clone()
                } else {
                    Vec::new()
                },
                model_test_p: Some(fit.j.2),
                constant: Some(interval(constant)),
                stiffness: Some(interval(stiffness)),
                coulomb: coulomb.map(interval),
                noise: Some(interval(&self.sensor.noise)),
                misfit: self.misfit(),
                model_test_level: Some(fit.diagnosis.level),
            }),
        };
        params.validate().map_err(|e| {
            IdentifyError::NotIdentifiable(format!("the estimates do not make a plant file: {e}"))
        })?;
        Ok(params)
    }

    /// The plant file's text (TOML) of [`Identification::to_plant`], after a comment that
    /// names the record (`source`) and the method: what `geso identify -o` writes.
    pub fn plant_file_text(
        &self,
        name: &str,
        force_limit: Option<f64>,
        source: &str,
    ) -> Result<String, IdentifyError> {
        let plant = self.to_plant(name, force_limit)?;
        // floats in exponent form outside [1e-3, 1e5) (`resolution = 1e-9`, not nine zeros)
        let text = toml::to_string(&plant)
            .map(|t| observer_design::limits::toml_exponent_form(&t))
            .map_err(|e| IdentifyError::NotIdentifiable(format!("the plant file: {e}")))?;
        Ok(format!(
            "# identified by `geso identify` from {source}: {}\n# every key: geso::plant::single_axis; the intervals: [identified]\n{text}",
            self.method()
        ))
    }

    /// Whether the data decide the delay: `None` when one delay alone is consistent with
    /// them, else the sentence that says which are and what to do.
    pub fn delay_note(&self) -> Option<String> {
        let f = &self.fit;
        if f.consistent_delays.len() < 2 {
            return None;
        }
        let list: Vec<String> = f.consistent_delays.iter().map(|d| d.to_string()).collect();
        Some(format!(
            "not decided: the delays {} are consistent with the data (J below the chi-square {} % point {:.3}, or within z^2 of the smallest); every interval holds the estimates at each of them. To decide it, excite through the reference (the experiment of --design-experiment) rather than the command, or record longer",
            list.join(", "),
            observer_design::limits::num(100.0 * self.options.confidence),
            super::fit::chi_square_quantile(self.options.confidence, f.j.1)
        ))
    }

    /// The report: every estimate with its interval and unit, then the fit's quality.
    pub fn table(&self) -> String {
        let num = observer_design::limits::num;
        let level = format!("{} % interval", num(100.0 * self.options.confidence));
        let mut s = format!(
            "  {:<17} {:>14}   {:<32} unit\n",
            "parameter", "estimate", level
        );
        let mut row = |name: &str, e: &super::fit::Estimate, unit: &str| {
            let interval = format!("[{:.6e}, {:.6e}]", e.low, e.high);
            s.push_str(&format!(
                "  {name:<17} {:>14}   {interval:<32} {unit}\n",
                format!("{:.6e}", e.value)
            ));
        };
        let units = [
            ("mass", "kg"),
            ("damping", "N s/m"),
            ("constant", "N"),
            ("stiffness", "N/m"),
            ("coulomb", "N"),
        ];
        for (n, unit) in units {
            if let Some(e) = self.estimate(n) {
                row(n, e, unit);
            }
        }
        row("lag", &self.fit.lag, "s");
        for (k, h) in self.ripple.iter().enumerate() {
            row(
                &format!("ripple[{k}]"),
                &h.amplitude,
                &format!("N, period {} m, phase {:.4} rad", num(h.period), h.phase),
            );
        }
        for (k, h) in self.gain_ripple.iter().enumerate() {
            row(
                &format!("gain_ripple[{k}]"),
                &h.amplitude,
                &format!(
                    "of the gain, period {} m, phase {:.4} rad",
                    num(h.period),
                    h.phase
                ),
            );
        }
        row("sensor.noise", &self.sensor.noise, "m");
        let f = &self.fit;
        let others: Vec<String> = f
            .delay_j
            .iter()
            .enumerate()
            .filter(|(d, _)| *d != f.delay)
            .map(|(d, j)| format!("{d}: {j:.3e}"))
            .collect();
        s.push_str(&format!(
            "  {:<17} {:>14}   (Hansen's J {:.3e}, the smallest; at the other delays {})  samples\n",
            "delay",
            f.delay,
            f.delay_j[f.delay],
            others.join(", ")
        ));
        if let Some(note) = self.delay_note() {
            s.push_str(&format!("  {:<17} {note}\n", ""));
        }
        s.push_str(&format!(
            "  {:<17} {:>14}   (the finest grid of the measurements{})\n",
            "sensor.resolution",
            self.sensor
                .resolution
                .map_or("none".into(), |r| format!("{r:.4e}")),
            if self.sensor.resolution.is_none() {
                ": none found"
            } else {
                ""
            }
        ));
        let (j, dof, p) = f.j;
        let level = f.diagnosis.level;
        let verdict = if p < level {
            format!("the model test rejects it at {:.2e}", level)
        } else {
            format!("not rejected at {level:.2e}")
        };
        let left_out = f.used.iter().filter(|&&u| !u).count();
        let saturated = if left_out > 0 {
            format!(
                " ({left_out} rows, {:.2} %, left out: {} samples saturated or clipped and the {} after each)",
                100.0 * left_out as f64 / f.used.len() as f64,
                self.saturated,
                super::record::SATURATION_MARGIN
            )
        } else {
            String::new()
        };
        s.push_str(&format!(
            "fit: {} rows{saturated}; residual force RMS {:.4e} N, {:.2} % of the force's variance explained; Hansen's J = {:.3} with {dof} degrees of freedom, p = {:.3}: {verdict} (long-run covariance: Parzen kernel, bandwidth {} samples; intervals: {})\n",
            f.rows,
            f.residual_rms,
            100.0 * f.explained,
            j,
            p,
            f.bandwidth,
            if f.flat_top {
                "its sandwich with the flat-top kernel"
            } else {
                "Parzen's (the flat-top sandwich was not positive)"
            }
        ));
        let tests: Vec<String> = f
            .diagnosis
            .tests
            .iter()
            .map(|t| {
                format!(
                    "{} F = {:.3} ({}, {}) p = {:.3e}{}",
                    t.name,
                    t.statistic,
                    t.dof.0,
                    t.dof.1,
                    t.p,
                    t.period
                        .map(|p| format!(" (smallest at the period {:.2} mm", 1e3 * p))
                        .unwrap_or_default()
                        + &t.scanned
                            .map(|(long, short)| {
                                format!(
                                    " of those scanned, {:.2} mm down to {:.2} mm)",
                                    1e3 * long,
                                    1e3 * short
                                )
                            })
                            .unwrap_or_default()
                )
            })
            .collect();
        s.push_str(&format!(
            "residual tests (each and J at {level:.2e}, so the model is rejected at most at {} % when it holds): {}\n",
            num(100.0 * REJECT_P),
            tests.join("; ")
        ));
        if let Some((held, seen)) = f.holdout {
            s.push_str(&format!(
                "held out: the model fitted to the first {:.0} % of the record predicts the equation's force over the rest with a fit of {held:.2} % (on the part it was fitted to: {seen:.2} %; both forces averaged over +- {} samples, below the noise)\n",
                100.0 * super::holdout::FITTED_SHARE,
                super::holdout::SMOOTH
            ));
        }
        let misfit = self.misfit();
        if misfit.is_empty() {
            s.push_str(
                "verdict: the model is not rejected: the residual shows nothing it misses\n",
            );
        } else {
            s.push_str("verdict: the data reject the model; `geso tune` and `geso analyze` refuse this plant file unless --accept-rejected:\n");
            for m in &misfit {
                s.push_str(&format!("  - {m}\n"));
            }
        }
        s
    }

    /// What the data show the model misses, one sentence each (empty: nothing): Hansen's J
    /// and the residual's tests ([`super::diagnose`]), each at the shared level.
    pub fn misfit(&self) -> Vec<String> {
        let f = &self.fit;
        let mut out = Vec::new();
        if f.j.2 < f.diagnosis.level {
            out.push(format!(
                "the model test rejects the model (Hansen's J p = {:.1e}): a force it does not hold (a time-periodic disturbance, a wrong ripple period, a delay beyond --max-delay) biases the estimates",
                f.j.2
            ));
        }
        out.extend(f.diagnosis.findings());
        out
    }
}
