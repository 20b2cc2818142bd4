//! The flags of the axis `geso analyze` and `geso tune` analyse: a thin shell over
//! [`geso::request`], which resolves every value and records its source; this module reads
//! the plant and trajectory files the flags name.

use crate::Failure;
use clap::{Args, ValueEnum};
use geso::control::{Compensation, ControllerKind};
use geso::request::{AxisRequest, PlantInput, RequestError, TrajectoryInput};
pub use geso::request::{Resolved, Sourced, LAW_RATIO};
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
    /// The sensor delivers the position this many samples late, 0..=8; `--delay` alone is
    /// one sample. Default the plant file's `sensor.delay`, else none.
    #[arg(long, value_name = "SAMPLES", num_args = 0..=1, default_missing_value = "1")]
    pub delay: Option<u32>,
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
    /// With --plant: analyse a plant file whose identification its data reject (its
    /// `[identified]` model test below p = 0.01, or a misfit the identification found);
    /// without it such a file is refused (exit 1), and with it the sources say so.
    #[arg(long, requires = "plant")]
    pub accept_rejected: bool,
}

/// A request's error as the command's failure (the same code and line).
pub fn failure(e: RequestError) -> Failure {
    Failure {
        code: e.code,
        message: e.message,
    }
}

impl PlantArgs {
    /// The request of the flags, the plant and trajectory files read.
    pub fn request(&self) -> Result<AxisRequest, Failure> {
        let plant = match &self.plant {
            Some(p) => Some(PlantInput {
                params: crate::inputs::read_plant(p, "--plant")?.params().clone(),
                label: format!("plant file {}", p.display()),
            }),
            None => None,
        };
        let trajectory = match (&self.trajectory, &plant) {
            (Some(path), Some(p)) => Some(TrajectoryInput {
                table: crate::inputs::read_trajectory(
                    path,
                    "--trajectory",
                    std::slice::from_ref(&p.params.name),
                )?,
                label: path.display().to_string(),
            }),
            _ => None,
        };
        Ok(AxisRequest {
            plant,
            speed: self.speed,
            trajectory,
            sample_time: self.sample_time,
            mass: self.mass,
            input_gain: self.input_gain,
            damping: self.damping,
            lag: self.lag,
            delay: self.delay,
            kp: self.kp,
            kd: self.kd,
            wc: self.wc,
            compensation: match self.compensation {
                CompensationArg::Interval => Compensation::Interval,
                CompensationArg::Hold => Compensation::Hold,
            },
            controller: match self.controller {
                ControllerArg::Geso => ControllerKind::Geso,
                ControllerArg::Pdff => ControllerKind::Pdff,
            },
            noise: self.noise,
            ripple_frequency: self.ripple_frequency,
            ripple_force: self.ripple_force,
            accept_rejected: self.accept_rejected,
        })
    }
}
