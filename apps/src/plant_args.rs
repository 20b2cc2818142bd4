//! The axis `geso analyze` and `geso tune` analyse, from the flags or from a plant file (the
//! one `geso simulate --plant` reads), every value with its source.
//!
//! Each value comes from, in this order: its flag; the design file (`--design`: the
//! model's input gain, the sample time, the law gains it carries); the plant file
//! (`--plant`: mass, nominal mass, damping, current lag, sensor delay and noise, the
//! disturbances); a rule the report names (with a plant file and no law gains given, the
//! tracking law at `w_c = w_o / 4`, `k_p = w_c^2`, `k_d = 2 w_c`); without a plant file,
//! the paper's stage (named as such). A position ripple of the plant file becomes a
//! frequency at `--speed`, or the worst frequency up to the fastest speed of
//! `--trajectory` ([`geso::analysis::forcing`]).

use crate::Failure;
use clap::{Args, ValueEnum};
use geso::analysis::forcing::{Band, Forcing};
use geso::analysis::loop_model::AxisLoop;
use geso::control::{Compensation, ControllerKind};
use geso::plant::single_axis::AxisParams;
use observer_design::limits::num;
use serde::Serialize;
use stage_model::trajectory::Trajectory;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Compensation of the sampled law.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum CompensationArg {
    /// the interval average of the disturbance estimate (the default of `geso simulate`)
    Interval,
    /// the estimate held over the interval
    Hold,
}

/// Control law.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ControllerArg {
    /// law (10) with the GESO
    Geso,
    /// PD with acceleration feed-forward
    Pdff,
}

/// The tracking law's bandwidth over the observer's when a plant file gives no law:
/// `w_c = w_o / 4` (the observer 3 to 5 times faster than the loop, the usual ADRC rule).
pub const LAW_RATIO: f64 = 0.25;

/// The plant, the law, the sample time and the stated noise and ripple: shared by `geso
/// analyze` and `geso tune`.
#[derive(Args, Debug)]
pub struct PlantArgs {
    /// A plant file (TOML, the one `geso simulate --plant` reads): the true and nominal
    /// mass, damping, current lag, sensor delay and noise and the disturbances come from it
    /// (a flag given as well overrides its value); eps = M / mass.
    #[arg(long)]
    pub plant: Option<PathBuf>,
    /// With --plant: the constant speed in m/s, in (0, 100], at which each position ripple
    /// of the file (`disturbance.ripple`, period p) is priced, at 2 pi v / p.
    #[arg(long, requires = "plant", allow_hyphen_values = true)]
    pub speed: Option<f64>,
    /// With --plant: a trajectory file (the one `geso simulate --trajectory` reads); each
    /// position ripple is priced at its worst frequency up to 2 pi v_max / p, v_max the
    /// move's fastest speed.
    #[arg(long, requires = "plant", conflicts_with = "speed")]
    pub trajectory: Option<PathBuf>,
    /// Sample time T in seconds, in [1e-7, 1e-2]; default 1e-4.
    #[arg(long, short = 't', allow_hyphen_values = true)]
    pub sample_time: Option<f64>,
    /// Nominal mass M of the model and the law (kg, or kg m^2 for a yaw axis), in
    /// [1e-6, 1e6]; default the plant file's nominal_mass, else the stage's 8 kg mover.
    #[arg(long, allow_hyphen_values = true)]
    pub mass: Option<f64>,
    /// The model's input gain beta = 1 / M instead of --mass (as `geso design -b`, one
    /// axis), in [1e-6, 1e6].
    #[arg(long, short = 'b', conflicts_with = "mass", allow_hyphen_values = true)]
    pub input_gain: Option<f64>,
    /// Plant viscous damping D in N s/m, in [0, 1e6]; default the plant file's, else 2.5,
    /// the stage's lumped damping plus its eddy currents.
    #[arg(long, allow_hyphen_values = true)]
    pub damping: Option<f64>,
    /// Current-loop time constant in seconds, in [0, 1] (0 = no lag); default the plant
    /// file's `lag`, else the stage's 50 us.
    #[arg(long, allow_hyphen_values = true)]
    pub lag: Option<f64>,
    /// The sensor delivers the position one sample late (the plant file's `sensor.delay`,
    /// the stage file's `sensor.delay`).
    #[arg(long)]
    pub delay: bool,
    /// Position gain kp of law (10) in 1/s^2, in (0, 1e12]; default from --wc, the design
    /// file, the rule w_c = w_o / 4 with --plant, else the paper's (4 pi)^2.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "wc")]
    pub kp: Option<f64>,
    /// Velocity gain kd of law (10) in 1/s, in (0, 1e6]; default as --kp (the paper's
    /// 2 (0.7) (4 pi)).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "wc")]
    pub kd: Option<f64>,
    /// Closed-loop bandwidth w_c in rad/s, in [1e-6, 5e5]: k_p = w_c^2, k_d = 2 w_c (as
    /// `geso simulate --wc`).
    #[arg(long, allow_hyphen_values = true)]
    pub wc: Option<f64>,
    /// Disturbance estimate the sampled law subtracts over each hold interval.
    #[arg(long, value_enum, default_value_t = CompensationArg::Interval)]
    pub compensation: CompensationArg,
    /// Control law.
    #[arg(long, value_enum, default_value_t = ControllerArg::Geso)]
    pub controller: ControllerArg,
    /// Standard deviation of white sensor noise in m, in [0, 1e-3]: the predicted RMS
    /// position error and force it causes; default the plant file's `sensor.noise`, else
    /// 1e-9.
    #[arg(long, allow_hyphen_values = true)]
    pub noise: Option<f64>,
    /// Frequency of a sinusoidal input force in rad/s, in [1e-3, 1e6]: the steady error
    /// amplitude it causes (instead of the plant file's disturbances). A force-ripple
    /// harmonic k of magnet period p at speed v lies at 2 pi k v / p; default 78.5 rad/s,
    /// the 4th harmonic of the stage's 32 mm magnets at 0.1 m/s.
    #[arg(long, allow_hyphen_values = true)]
    pub ripple_frequency: Option<f64>,
    /// Amplitude of that force in N, in [0, 1e6]; default 0.05.
    #[arg(long, allow_hyphen_values = true)]
    pub ripple_force: Option<f64>,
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
    pub trajectory: Option<stage_model::tabulated::Tabulated>,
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
) -> Result<(), Failure> {
    let inside = if open_lo { v > lo } else { v >= lo } && v <= hi;
    if inside {
        return Ok(());
    }
    Err(Failure::usage(format!(
        "{name} {}: must be in {range}",
        num(v)
    )))
}

/// A plant file's forcing frequency `w` (rad/s) inside the analysis' range [1e-3, 1e6].
fn analysed_frequency(what: &str, w: f64) -> Result<(), Failure> {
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

impl PlantArgs {
    /// The loop of one axis with order `order` and bandwidth `bandwidth`, the plant file
    /// read, every value checked against its range and its source recorded. `eps` is the
    /// `--eps` flag (analyze), `design` what a design file brings.
    pub fn resolve(
        &self,
        order: usize,
        bandwidth: f64,
        eps: Option<f64>,
        design: FromDesign,
    ) -> Result<Resolved, Failure> {
        let mut sources = BTreeMap::new();
        let mut note = |name: &str, value: String, source: String| {
            sources.insert(name.to_string(), Sourced { value, source });
        };
        let flag = |f: &str| format!("flag {f}");
        let plant: Option<AxisParams> = match &self.plant {
            Some(p) => Some(crate::inputs::read_plant(p, "--plant")?.params().clone()),
            None => None,
        };
        let file = self
            .plant
            .as_ref()
            .map(|p| format!("plant file {}", p.display()))
            .unwrap_or_default();
        let stage = "default: the paper's stage".to_string();
        if !(1..=12).contains(&order) {
            return Err(Failure::usage(format!(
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
            return Err(Failure::usage(format!(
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
        let (eps, eps_source) = match (eps, &plant) {
            (Some(e), _) => (e, flag("--eps")),
            (None, Some(p)) => (mass / p.mass, format!("M / mass of the {file}")),
            (None, None) => (1.0, "default: 1 (the model's gain)".into()),
        };
        range_check("--eps", eps, 1e-3, 1e3, false, "[1e-3, 1e3]")?;
        note("eps", num(eps), eps_source);
        let pick = |name: &str, given: Option<f64>, in_file: Option<f64>, stage_value: f64| match (
            given, in_file,
        ) {
            (Some(v), _) => (v, format!("flag --{name}")),
            (None, Some(v)) => (v, file.clone()),
            (None, None) => (stage_value, stage.clone()),
        };
        let (damping, s) = pick(
            "damping",
            self.damping,
            plant.as_ref().map(|p| p.damping),
            2.5,
        );
        range_check("--damping", damping, 0.0, 1e6, false, "[0, 1e6]")?;
        note("damping", format!("{} N s/m", num(damping)), s);
        let (lag, s) = pick("lag", self.lag, plant.as_ref().map(|p| p.lag), 50e-6);
        range_check("--lag", lag, 0.0, 1.0, false, "[0, 1] s")?;
        note("lag", format!("{} s", num(lag)), s);
        let (delay, s) = match (&plant, self.delay) {
            (_, true) => (true, flag("--delay")),
            (Some(p), false) => (p.sensor.delay, file.clone()),
            (None, false) => (false, "default: none".into()),
        };
        note("delay", if delay { "one sample" } else { "none" }.into(), s);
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
                geso::analysis::eps_range::sig7(kp),
                geso::analysis::eps_range::sig7(kd)
            ),
            law_source,
        );
        let trajectory = match (&self.trajectory, &plant) {
            (Some(path), Some(p)) => Some(crate::inputs::read_trajectory(
                path,
                "--trajectory",
                std::slice::from_ref(&p.name),
            )?),
            _ => None,
        };
        let (forcings, left_out) =
            self.forcings(plant.as_ref(), trajectory.as_ref(), &file, &mut note)?;
        let axis = AxisLoop {
            order,
            bandwidth,
            poles: None,
            mass,
            damping,
            eps,
            lag: (lag > 0.0).then_some(lag),
            measurement_delay: delay,
            kp,
            kd,
            controller: match self.controller {
                ControllerArg::Geso => ControllerKind::Geso,
                ControllerArg::Pdff => ControllerKind::Pdff,
            },
            compensation: match self.compensation {
                CompensationArg::Interval => Compensation::Interval,
                CompensationArg::Hold => Compensation::Hold,
            },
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
        trajectory: Option<&stage_model::tabulated::Tabulated>,
        file: &str,
        note: &mut dyn FnMut(&str, String, String),
    ) -> Result<(Vec<Forcing>, Vec<String>), Failure> {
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
                force: s.amplitude.abs(),
                band: Band::At(w),
            });
        }
        if !d.ripple.is_empty() {
            let (speed, how) = match (self.speed, &self.trajectory) {
                (Some(v), _) => {
                    range_check("--speed", v, 0.0, 100.0, true, "(0, 100] m/s")?;
                    (v, format!("at the speed {} m/s of --speed", num(v)))
                }
                (None, Some(path)) => {
                    let Some(table) = trajectory else {
                        return Err(Failure::usage("--trajectory: needs --plant"));
                    };
                    let v = fastest_speed(table, table.times());
                    if !(v > 0.0) {
                        return Err(Failure::usage(format!(
                            "--trajectory {}: the axis does not move, so a position ripple has no frequency; give --speed",
                            path.display()
                        )));
                    }
                    (
                        v,
                        format!(
                            "the worst frequency up to the fastest speed {} m/s of {}",
                            num(v),
                            path.display()
                        ),
                    )
                }
                (None, None) => {
                    return Err(Failure::usage(format!(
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
                    force: r.amplitude.abs(),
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
        if d.coulomb > 0.0 {
            left_out.push(
                "disturbance.coulomb (nonlinear; `geso simulate --plant` has it)".to_string(),
            );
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
        note(
            "forcing",
            format!("{} sinusoidal terms", out.len()),
            file.to_string(),
        );
        Ok((out, left_out))
    }
}
