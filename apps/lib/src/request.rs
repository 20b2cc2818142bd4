//! The axis a linear analysis (`geso analyze`, `geso tune`, Python's `geso.analyze`) is
//! about, from explicit values or a plant file, every value with its source.
//!
//! Each value comes from, in this order: its explicit value (a flag of the command line, an
//! argument in Python); the design file (the model's input gain, the sample time, the law
//! gains it carries); the plant file (mass, nominal mass, damping, current lag, sensor delay
//! and noise, the disturbances); a rule the report names (with a plant file and no law gains
//! given, the tracking law at `w_c = w_o / 4`, `k_p = w_c^2`, `k_d = 2 w_c`); without a
//! plant file, the paper's stage (named as such). A position ripple of the plant file
//! becomes a frequency at a stated speed, or the worst frequency up to the fastest speed of
//! a trajectory ([`crate::analysis::forcing`]).
//!
//! Errors name the value by its command-line flag (`--lag 2: must be in [0, 1] s`); the
//! Python package names the argument instead.
//!
//! ```
//! use geso::request::{AxisRequest, FromDesign};
//! let r = AxisRequest::default().resolve(5, 300.0, None, FromDesign::default()).unwrap();
//! assert_eq!(r.axis.mass, 8.0);
//! assert_eq!(r.sources["mass"].source, "default: the paper's stage");
//! let e = AxisRequest { lag: Some(2.0), ..Default::default() }
//!     .resolve(5, 300.0, None, FromDesign::default())
//!     .unwrap_err();
//! assert_eq!(e.to_string(), "--lag 2: must be in [0, 1] s");
//! ```

use crate::analysis::forcing::{Band, Forcing};
use crate::analysis::loop_model::AxisLoop;
use crate::control::{Compensation, ControllerKind};
use crate::plant::single_axis::AxisParams;
use observer_design::limits::num;
use serde::Serialize;
use stage_model::tabulated::Tabulated;
use stage_model::trajectory::Trajectory;
use std::collections::BTreeMap;

/// The tracking law's bandwidth over the observer's when a plant file gives no law:
/// `w_c = w_o / 4` (the observer 3 to 5 times faster than the loop, the usual ADRC rule).
pub const LAW_RATIO: f64 = 0.25;

/// A request that cannot be carried out: bad input (`code` 2) or a valid request the
/// analysis cannot answer (`code` 1).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct RequestError {
    /// 2 for bad input, 1 otherwise (the command line's exit code)
    pub code: u8,
    /// one line
    pub message: String,
}

impl RequestError {
    /// Bad input.
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            code: 2,
            message: message.into(),
        }
    }
}

/// A plant file read, with how to name it (`plant file lm.toml`).
#[derive(Clone, Debug)]
pub struct PlantInput {
    /// the parameters
    pub params: AxisParams,
    /// where they came from
    pub label: String,
}

/// A trajectory read, with how to name it (its path).
#[derive(Clone, Debug)]
pub struct TrajectoryInput {
    /// the reference
    pub table: Tabulated,
    /// where it came from
    pub label: String,
}

/// What the analysis is asked about: every value optional (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct AxisRequest {
    /// the plant file
    pub plant: Option<PlantInput>,
    /// the speed at which a position ripple is priced (m/s)
    pub speed: Option<f64>,
    /// the move: a position ripple at its worst frequency up to the move's fastest speed,
    /// and the move's own error in the linear loop
    pub trajectory: Option<TrajectoryInput>,
    /// T (s)
    pub sample_time: Option<f64>,
    /// the model's mass (kg)
    pub mass: Option<f64>,
    /// the model's input gain `1 / M` instead of `mass`
    pub input_gain: Option<f64>,
    /// D (N s/m)
    pub damping: Option<f64>,
    /// current-loop time constant (s)
    pub lag: Option<f64>,
    /// the sensor delay in samples, 0..=8 (`Some` overrides the plant file)
    pub delay: Option<u32>,
    /// law gain k_p
    pub kp: Option<f64>,
    /// law gain k_d
    pub kd: Option<f64>,
    /// law bandwidth: `k_p = w_c^2`, `k_d = 2 w_c`
    pub wc: Option<f64>,
    /// compensation of the sampled law
    pub compensation: Compensation,
    /// the law
    pub controller: ControllerKind,
    /// white sensor noise (m)
    pub noise: Option<f64>,
    /// one sinusoidal input force's frequency (rad/s), instead of the plant file's
    pub ripple_frequency: Option<f64>,
    /// its amplitude (N)
    pub ripple_force: Option<f64>,
    /// analyse a plant file whose identification the data reject
    /// ([`crate::plant::identified::Identified::rejection`]); otherwise it is refused
    pub accept_rejected: bool,
}

/// A value and where it came from.
#[derive(Clone, Debug, Serialize)]
pub struct Sourced {
    /// the value as shown
    pub value: String,
    /// `flag --lag`, `plant file lm.toml`, `rule: ...`, `default: the paper's stage`
    pub source: String,
}

/// The analysed axis with the sources of its values.
#[derive(Debug)]
pub struct Resolved {
    /// the loop (order and bandwidth as requested)
    pub axis: AxisLoop,
    /// white sensor noise (m)
    pub noise: f64,
    /// the sinusoidal input forces priced
    pub forcings: Vec<Forcing>,
    /// `Some(r)`: the law follows the observer's bandwidth, `w_c = r w_o`
    pub law_ratio: Option<f64>,
    /// every value's source, by name
    pub sources: BTreeMap<String, Sourced>,
    /// the plant file's axis name
    pub plant_name: Option<String>,
    /// what the linear analysis leaves out of the plant file
    pub left_out: Vec<String>,
    /// the move of `--trajectory`
    pub trajectory: Option<Tabulated>,
}

/// What the design file (`--design`) brings.
#[derive(Clone, Copy, Debug, Default)]
pub struct FromDesign {
    /// the model's input gain of the axis
    pub input_gain: Option<f64>,
    /// the sample time
    pub sample_time: Option<f64>,
    /// the law gains `[k_p, k_d]` it carries
    pub law: Option<[f64; 2]>,
}

/// `lo <= v <= hi` (or `lo < v` when `open_lo`), else the flag, the value and `range`.
pub fn range_check(
    name: &str,
    v: f64,
    lo: f64,
    hi: f64,
    open_lo: bool,
    range: &str,
) -> Result<(), RequestError> {
    let inside = if open_lo { v > lo } else { v >= lo } && v <= hi;
    if inside {
        return Ok(());
    }
    Err(RequestError::usage(format!(
        "{name} {}: must be in {range}",
        num(v)
    )))
}

/// A plant file's forcing frequency `w` (rad/s) inside the analysis' range [1e-3, 1e6].
fn analysed_frequency(what: &str, w: f64) -> Result<(), RequestError> {
    range_check(
        &format!("--plant {what}"),
        w,
        1e-3,
        1e6,
        false,
        "[1e-3, 1e6] rad/s for the analysis",
    )
}

/// The fastest speed of a trajectory (m/s): `|q'|` at 20 points per row interval, at
/// most 2e5 points, and at every row.
fn fastest_speed(t: &dyn Trajectory, times: &[f64]) -> f64 {
    let per = (200_000 / times.len().max(1)).clamp(1, 20);
    let mut v: f64 = 0.0;
    for w in times.windows(2) {
        for k in 0..per {
            let s = w[0] + (w[1] - w[0]) * k as f64 / per as f64;
            v = v.max(t.eval(s).d[1][0].abs());
        }
    }
    if let Some(last) = times.last() {
        v = v.max(t.eval(*last).d[1][0].abs());
    }
    v
}

impl AxisRequest {
    /// The loop of one axis with order `order` and bandwidth `bandwidth`, the plant file
    /// read, every value checked against its range and its source recorded. `eps` is the
    /// `--eps` flag (analyze), `design` what a design file brings.
    pub fn resolve(
        &self,
        order: usize,
        bandwidth: f64,
        eps: Option<f64>,
        design: FromDesign,
    ) -> Result<Resolved, RequestError> {
        let mut sources = BTreeMap::new();
        let mut note = |name: &str, value: String, source: String| {
            sources.insert(name.to_string(), Sourced { value, source });
        };
        let flag = |f: &str| format!("flag {f}");
        let plant: Option<AxisParams> = self.plant.as_ref().map(|p| p.params.clone());
        let file = self
            .plant
            .as_ref()
            .map(|p| p.label.clone())
            .unwrap_or_default();
        let stage = "default: the paper's stage".to_string();
        if let Some(why) = plant
            .as_ref()
            .and_then(|p| p.identified.as_ref())
            .and_then(|i| i.rejection())
        {
            if !self.accept_rejected {
                return Err(RequestError {
                    code: 1,
                    message: format!(
                        "--plant: the identification in the {file} is rejected by its data: {why}; its estimates carry a bias their intervals do not hold: identify again with what the report says the model misses, or analyse it as it is with --accept-rejected"
                    ),
                });
            }
            note(
                "identification",
                "rejected by its data, accepted".into(),
                format!("flag --accept-rejected: {why}"),
            );
        }
        if !(1..=12).contains(&order) {
            return Err(RequestError::usage(format!(
                "--order {order}: must be an integer in 1..=12"
            )));
        }
        range_check("--bandwidth", bandwidth, 1e-3, 1e6, false, "[1e-3, 1e6]")?;
        let (t, t_source) = match (self.sample_time, design.sample_time) {
            (Some(t), _) => (t, flag("--sample-time")),
            (None, Some(t)) => (t, "design file".into()),
            (None, None) => (1e-4, "default: 1e-4 s".into()),
        };
        range_check("--sample-time", t, 1e-7, 1e-2, false, "[1e-7, 1e-2]")?;
        note("sample_time", format!("{} s", num(t)), t_source);
        if bandwidth * t > 10.0 {
            return Err(RequestError::usage(format!(
                "--bandwidth {}: w_o T = {} must be <= 10",
                num(bandwidth),
                num(bandwidth * t)
            )));
        }
        if let Some(m) = self.mass {
            range_check("--mass", m, 1e-6, 1e6, false, "[1e-6, 1e6]")?;
        }
        if let Some(beta) = self.input_gain {
            range_check("--input-gain", beta, 1e-6, 1e6, false, "[1e-6, 1e6]")?;
        }
        let (mass, mass_source) = match (self.mass, self.input_gain, design.input_gain, &plant) {
            (Some(m), _, _, _) => (m, flag("--mass")),
            (None, Some(b), _, _) => (1.0 / b, flag("--input-gain")),
            (None, None, Some(b), _) => (1.0 / b, "design file: 1 / input gain".into()),
            (None, None, None, Some(p)) => (
                p.nominal_mass.unwrap_or(p.mass),
                format!(
                    "{file}: {}",
                    if p.nominal_mass.is_some() {
                        "nominal_mass"
                    } else {
                        "mass"
                    }
                ),
            ),
            (None, None, None, None) => (8.0, stage.clone()),
        };
        note("mass", format!("{} kg", num(mass)), mass_source);
        let eps_given = eps;
        let (eps, eps_source) = match (eps, &plant) {
            (Some(e), _) => (e, flag("--eps")),
            (None, Some(p)) => (mass / p.mass, format!("M / mass of the {file}")),
            (None, None) => (1.0, "default: 1 (the model's gain)".into()),
        };
        if eps_given.is_some() {
            range_check("--eps", eps, 1e-3, 1e3, false, "[1e-3, 1e3]")?;
        } else if !(1e-3..=1e3).contains(&eps) {
            // eps from the masses: name them, not a flag the user never gave
            return Err(RequestError::usage(format!(
                "eps = {} ({eps_source}, {} kg / {} kg): must be in [1e-3, 1e3]; bring the model's mass closer to the plant's",
                num(eps),
                num(mass),
                num(plant.as_ref().map_or(1.0, |p| p.mass))
            )));
        }
        note("eps", num(eps), eps_source);
        let pick = |name: &str, given: Option<f64>, in_file: Option<f64>, stage_value: f64| match (
            given, in_file,
        ) {
            (Some(v), _) => (v, format!("flag --{name}")),
            (None, Some(v)) => (v, file.clone()),
            (None, None) => (stage_value, stage.clone()),
        };
        // the loop model's plant is `M q'' = eps u - D q' + d` with the model's mass `M`; a
        // plant file's forces act on its true mass, so its damping and forces enter times
        // `M / mass` (1 when the file has no nominal_mass)
        let per_model_mass = plant.as_ref().map_or(1.0, |p| mass / p.mass);
        let (damping, mut s) = pick(
            "damping",
            self.damping,
            plant.as_ref().map(|p| p.damping * per_model_mass),
            2.5,
        );
        if self.damping.is_none() && plant.is_some() && per_model_mass != 1.0 {
            s = format!(
                "{s}: damping {} N s/m x M / mass = {}",
                num(plant.as_ref().map_or(0.0, |p| p.damping)),
                num(per_model_mass)
            );
        }
        range_check("--damping", damping, 0.0, 1e6, false, "[0, 1e6]")?;
        note("damping", format!("{} N s/m", num(damping)), s);
        let (lag, s) = pick("lag", self.lag, plant.as_ref().map(|p| p.lag), 50e-6);
        range_check("--lag", lag, 0.0, 1.0, false, "[0, 1] s")?;
        note("lag", format!("{} s", num(lag)), s);
        let (delay, s) = match (&plant, self.delay) {
            (_, Some(d)) => (d, flag("--delay")),
            (Some(p), None) => (p.sensor.delay, file.clone()),
            (None, None) => (0, "default: none".into()),
        };
        range_check(
            "--delay",
            f64::from(delay),
            0.0,
            crate::analysis::loop_model::MAX_MEASUREMENT_DELAY as f64,
            false,
            "0..=8 samples",
        )?;
        let delay_text = match delay {
            0 => "none".to_string(),
            1 => "one sample".to_string(),
            d => format!("{d} samples"),
        };
        note("delay", delay_text, s);
        let (noise, s) = pick(
            "noise",
            self.noise,
            plant.as_ref().map(|p| p.sensor.noise),
            1e-9,
        );
        range_check("--noise", noise, 0.0, 1e-3, false, "[0, 1e-3] m")?;
        note("noise", format!("{} m", num(noise)), s);
        let (kp, kd, mut law_ratio, mut law_source) = match (self.wc, design.law) {
            (Some(wc), _) => {
                range_check("--wc", wc, 1e-6, 5e5, false, "[1e-6, 5e5] rad/s")?;
                (
                    wc * wc,
                    2.0 * wc,
                    None,
                    "flag --wc: k_p = w_c^2, k_d = 2 w_c".to_string(),
                )
            }
            (None, Some([kp, kd])) => (kp, kd, None, "design file".into()),
            (None, None) if plant.is_some() => {
                let wc = LAW_RATIO * bandwidth;
                (
                    wc * wc,
                    2.0 * wc,
                    Some(LAW_RATIO),
                    "rule: w_c = w_o / 4, k_p = w_c^2, k_d = 2 w_c (give --wc to choose)".into(),
                )
            }
            (None, None) => {
                let w0 = 4.0 * std::f64::consts::PI;
                (
                    w0 * w0,
                    1.4 * w0,
                    None,
                    "default: the paper's w0 = 4 pi, zeta = 0.7".into(),
                )
            }
        };
        let (kp, kd) = (self.kp.unwrap_or(kp), self.kd.unwrap_or(kd));
        match (self.kp.is_some(), self.kd.is_some()) {
            (true, true) => law_source = "flags --kp, --kd".into(),
            (true, false) => law_source = format!("flag --kp; k_d from {law_source}"),
            (false, true) => law_source = format!("flag --kd; k_p from {law_source}"),
            (false, false) => {}
        }
        if self.kp.is_some() || self.kd.is_some() {
            law_ratio = None;
        }
        range_check("--kp", kp, 0.0, 1e12, true, "(0, 1e12]")?;
        range_check("--kd", kd, 0.0, 1e6, true, "(0, 1e6]")?;
        note(
            "law",
            format!(
                "k_p = {}, k_d = {}",
                crate::analysis::eps_range::sig7(kp),
                crate::analysis::eps_range::sig7(kd)
            ),
            law_source,
        );
        let trajectory = match (&self.trajectory, &plant) {
            (Some(t), Some(_)) => Some(t.table.clone()),
            (Some(_), None) => return Err(RequestError::usage("--trajectory: needs --plant")),
            (None, _) => None,
        };
        if self.speed.is_some() && plant.is_none() {
            return Err(RequestError::usage("--speed: needs --plant"));
        }
        let (forcings, left_out) = self.forcings(
            plant.as_ref(),
            per_model_mass,
            trajectory.as_ref(),
            &file,
            &mut note,
        )?;
        let axis = AxisLoop {
            order,
            bandwidth,
            poles: None,
            mass,
            damping,
            eps,
            lag: (lag > 0.0).then_some(lag),
            measurement_delay: delay as usize,
            kp,
            kd,
            controller: self.controller,
            compensation: self.compensation,
            sample_time: t,
        };
        Ok(Resolved {
            axis,
            noise,
            forcings,
            law_ratio,
            sources,
            plant_name: plant.map(|p| p.name),
            left_out,
            trajectory,
        })
    }

    /// The sinusoidal input forces: the flags', the plant file's terms, or the stage's
    /// ripple harmonic; and what the plant file has that the linear analysis leaves out.
    fn forcings(
        &self,
        plant: Option<&AxisParams>,
        per_model_mass: f64,
        trajectory: Option<&Tabulated>,
        file: &str,
        note: &mut dyn FnMut(&str, String, String),
    ) -> Result<(Vec<Forcing>, Vec<String>), RequestError> {
        if let Some(w) = self.ripple_frequency {
            range_check(
                "--ripple-frequency",
                w,
                1e-3,
                1e6,
                false,
                "[1e-3, 1e6] rad/s",
            )?;
        }
        if let Some(f) = self.ripple_force {
            range_check("--ripple-force", f, 0.0, 1e6, false, "[0, 1e6] N")?;
        }
        let Some(p) =
            plant.filter(|_| self.ripple_frequency.is_none() && self.ripple_force.is_none())
        else {
            let w = self
                .ripple_frequency
                .unwrap_or(std::f64::consts::TAU * 4.0 * 0.1 / 0.032);
            let f = self.ripple_force.unwrap_or(0.05);
            let source = if self.ripple_frequency.is_some() || self.ripple_force.is_some() {
                "flags --ripple-frequency, --ripple-force".to_string()
            } else {
                "default: the stage's 4th ripple harmonic at 0.1 m/s".to_string()
            };
            note(
                "forcing",
                format!("{} N at {} rad/s", num(f), num(w)),
                source,
            );
            return Ok((
                vec![Forcing {
                    label: "input force".into(),
                    force: f,
                    band: Band::At(w),
                }],
                Vec::new(),
            ));
        };
        let d = &p.disturbance;
        let mut out = Vec::new();
        let mut left_out = Vec::new();
        for (i, s) in d.sinusoid.iter().enumerate() {
            let w = std::f64::consts::TAU * s.frequency;
            if s.frequency == 0.0 {
                left_out.push(format!(
                    "disturbance.sinusoid[{i}] at 0 Hz (a constant: the observer removes it in steady state)"
                ));
                continue;
            }
            analysed_frequency(&format!("disturbance.sinusoid[{i}] frequency (2 pi f)"), w)?;
            out.push(Forcing {
                label: format!("disturbance.sinusoid[{i}] at {} Hz", num(s.frequency)),
                force: s.amplitude.abs() * per_model_mass,
                band: Band::At(w),
            });
        }
        if !d.ripple.is_empty() {
            let (speed, how) = match (self.speed, &self.trajectory) {
                (Some(v), _) => {
                    range_check("--speed", v, 0.0, 100.0, true, "(0, 100] m/s")?;
                    (v, format!("at the speed {} m/s of --speed", num(v)))
                }
                (None, Some(input)) => {
                    let Some(table) = trajectory else {
                        return Err(RequestError::usage("--trajectory: needs --plant"));
                    };
                    let v = fastest_speed(table, table.times());
                    if !(v > 0.0) {
                        return Err(RequestError::usage(format!(
                            "--trajectory {}: the axis does not move, so a position ripple has no frequency; give --speed",
                            input.label
                        )));
                    }
                    (
                        v,
                        format!(
                            "the worst frequency up to the fastest speed {} m/s of {}",
                            num(v),
                            input.label
                        ),
                    )
                }
                (None, None) => {
                    return Err(RequestError::usage(format!(
                        "--plant: {file} has a position ripple (disturbance.ripple), which has a frequency only at a speed: give --speed V (m/s) or --trajectory FILE (the worst speed of the move)"
                    )))
                }
            };
            for (i, r) in d.ripple.iter().enumerate() {
                let w = std::f64::consts::TAU * speed / r.period;
                analysed_frequency(
                    &format!("disturbance.ripple[{i}] frequency (2 pi v / period)"),
                    w,
                )?;
                out.push(Forcing {
                    label: format!("disturbance.ripple[{i}], period {} m", num(r.period)),
                    force: r.amplitude.abs() * per_model_mass,
                    band: if self.speed.is_some() {
                        Band::At(w)
                    } else {
                        Band::WorstUpTo(w)
                    },
                });
            }
            note("ripple", how, file.to_string());
        }
        if d.constant != 0.0 {
            left_out
                .push("disturbance.constant (the observer removes it in steady state)".to_string());
        }
        if d.stiffness != 0.0 {
            left_out.push(format!(
                "disturbance.stiffness {} N/m (a spring; `geso simulate --plant` has it)",
                num(d.stiffness)
            ));
        }
        if d.coulomb > 0.0 {
            left_out.push(
                "disturbance.coulomb (nonlinear; `geso simulate --plant` has it)".to_string(),
            );
        }
        if !d.gain_ripple.is_empty() {
            let spread = p.gain_spread();
            left_out.push(format!(
                "disturbance.gain_ripple (the motor's gain over position, within 1 +- {}: eps moves along the travel; keep the eps range around it, as `geso tune` does; `geso simulate --plant` has it)",
                num(spread)
            ));
        }
        if p.sensor.resolution > 0.0 {
            left_out.push(format!(
                "sensor.resolution {} m (quantization; about {:.2e} m of white noise while moving, `geso simulate --plant` has it)",
                num(p.sensor.resolution),
                p.sensor.resolution / 12f64.sqrt()
            ));
        }
        if p.force_limit.is_finite() {
            left_out.push(format!("force_limit {} N (saturation)", num(p.force_limit)));
        }
        let scaled = if per_model_mass != 1.0 && !out.is_empty() {
            format!(" (forces x M / mass = {})", num(per_model_mass))
        } else {
            String::new()
        };
        note(
            "forcing",
            format!("{} sinusoidal terms{scaled}", out.len()),
            file.to_string(),
        );
        Ok((out, left_out))
    }
}
