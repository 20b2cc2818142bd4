//! The flags of the closed loop that `geso simulate`, `geso sweep` and `geso tune` share
//! (`LoopArgs`), and the run they set up (`Setup`: the stage or a plant file, a scenario or a
//! trajectory file, the observer's design).

use crate::report::AXES;
use crate::Failure;
use clap::{Args, ValueEnum};
use geso::closed_loop::ClosedLoopConfig;
use geso::control::{ControllerKind, LawGains};
use geso::observers::ObserverKind;
use geso::plant::single_axis::SingleAxis;
use geso::plant::Plant;
use geso::scenario::Scenario;
use observer_design::limits::{count, num};
use stage_model::params::StageParams;
use stage_model::stage::Stage;
use stage_model::tabulated::Tabulated;
use stage_model::trajectory::Trajectory;
use std::path::PathBuf;

/// Scenario names on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ScenarioArg {
    /// Fig. 5: a 20 mm y-axis move in 0.5 s
    Paper,
    /// a 40 mm x scan at 0.1 m/s
    Scan,
    /// a 10 mm radius circle at 0.05 m/s
    Circle,
}

/// Controller names on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ControllerArg {
    /// law (10) with the GESO
    Geso,
    /// PD with acceleration feed-forward
    Pdff,
}

/// Observer names on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ObserverArg {
    /// exact ZOH current observer (default)
    Discrete,
    /// GPI with integral injection (for noisy measurements)
    GpiPlus,
    /// continuous-time observer (7) integrated with the plant
    Continuous,
}

/// Disturbance compensation of the sampled law on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum CompensationArg {
    /// the disturbance averaged over the coming hold interval, from the GESO's derivative
    /// estimates: sum_j xi^(j) T^j / (j+1)!
    Interval,
    /// xi^[k] held over the interval (law (10) sampled as written)
    Hold,
}

/// When the control law runs, on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum TimingArg {
    /// at every sample, the force held over the sample (a digital controller)
    Sampled,
    /// inside every RK4 stage, from the continuous-time observer (--observer continuous)
    Continuous,
}

/// Where the observer starts, on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ObserverStartArg {
    /// at the reference's start pose
    Reference,
    /// at the first measurement
    Measurement,
}

/// The simulation set-up on the command line.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum SetupArg {
    /// the stage as built: quantized encoders, sampled controller and observer, current loops
    Realistic,
    /// the paper's simulation: ideal sensor, no current-loop lag, continuous-time observer
    /// and law integrated with the plant, and the mover starting 10 um (y) away from the
    /// observer's zero estimate (unless --initial-pose says otherwise), so that Fig. 5
    /// shows the initial peaking; implies --observer continuous --timing continuous
    Paper,
}

/// The initial pose of `--setup paper` when `--initial-pose` is not given (m, m, rad).
pub const PAPER_SETUP_INITIAL_POSE: [f64; 3] = [0.0, 1e-5, 0.0];

/// The sensor resolution of `--setup paper` (m): the smallest the stage accepts, ideal for
/// any motion of this stage.
pub const IDEAL_RESOLUTION: f64 = 1e-15;

/// Options shared by `simulate` and `sweep`.
#[derive(Args, Debug, Clone)]
pub struct LoopArgs {
    /// Reference scenario.
    #[arg(long, value_enum, default_value_t = ScenarioArg::Paper)]
    pub scenario: ScenarioArg,
    /// Stage parameter file (TOML, units and ranges as in stage-model/params/default.toml
    /// and docs/guide/errors-and-ranges.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Control law.
    #[arg(long, value_enum, default_value_t = ControllerArg::Geso)]
    pub controller: ControllerArg,
    /// Observer: exact ZOH current observer, GPI with integral injection, or the
    /// continuous-time observer (7) integrated with the plant.
    #[arg(long, value_enum, default_value_t = ObserverArg::Discrete)]
    pub observer: ObserverArg,
    /// Observer bandwidth w_o in rad/s, in [1e-3, 1e6] with w_o T <= 10.
    #[arg(long, default_value_t = 300.0, allow_hyphen_values = true)]
    pub bandwidth: f64,
    /// Observer order m, in 1..=12.
    #[arg(long, default_value_t = 5, allow_hyphen_values = true)]
    pub order: usize,
    /// Controller sample time in seconds, in [1e-7, 1e-2]; a run takes at most 6e5 RK4
    /// steps (duration / T times --substeps) and a command's runs 2.52e6 together, so
    /// T >= 3.6e-6 s for `geso simulate` on the paper scenario (1.5 s, six runs; seven and
    /// 4.2e-6 s with --setup paper) with the default single substep.
    #[arg(long, default_value_t = 1e-4, allow_hyphen_values = true)]
    pub sample_time: f64,
    /// RK4 substeps per sample, in 1..=256; the default is the fewest whose positions stay
    /// within 1 % of the encoder step of a 16-substep run over the paper scenario: 1, or 2
    /// with --observer continuous and the current lag on; with the PWM ripple on, at least
    /// 4 per PWM period (8 at 20 kHz and T = 1e-4 s: fewer integrate the ripple as a
    /// constant force).
    #[arg(long, allow_hyphen_values = true)]
    pub substeps: Option<u32>,
    /// Simulation set-up: the realistic stage, or the paper's idealized simulation.
    #[arg(long, value_enum, default_value_t = SetupArg::Realistic)]
    pub setup: SetupArg,
    /// When the control law runs: sampled (held force) or continuous (inside the RK4
    /// stages, needs --observer continuous).
    #[arg(long, value_enum, default_value_t = TimingArg::Sampled)]
    pub timing: TimingArg,
    /// Disturbance estimate the sampled law subtracts over each hold interval.
    #[arg(long, value_enum, default_value_t = CompensationArg::Interval)]
    pub compensation: CompensationArg,
    /// Smooth-clutch time of the disturbance compensation in seconds, in [0, 10] (0 = off).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub clutch: f64,
    /// True initial pose "x,y,phi" (m, m, rad), each in [-0.05, 0.05]; default: at rest at
    /// the reference's start. The observer starts at the reference's start (see
    /// --observer-start), so a pose away from it shows the initial peaking that --clutch
    /// removes.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub initial_pose: Option<Vec<f64>>,
    /// Where the observer's position estimates start: at the reference's start pose, or at
    /// the first measurement (no initial peaking wherever the mover starts).
    #[arg(long, value_enum, default_value_t = ObserverStartArg::Reference)]
    pub observer_start: ObserverStartArg,
    /// Run the runtime observer even where the compile-time generated one (the paper's
    /// design, `geso::observers::PaperGeso`) applies.
    #[arg(long)]
    pub runtime_observer: bool,
    /// A user's own axis from a plant file (TOML: mass, damping, force limit, sensor and
    /// disturbances; see docs/guide/simulating.md): the sampled loop runs around it instead of the stage.
    #[arg(long, conflicts_with_all = ["config", "setup"])]
    pub plant: Option<PathBuf>,
    /// A reference trajectory from a CSV file (columns t, then per axis its position and
    /// optionally <axis>_vel, <axis>_acc; see docs/guide/simulating.md) instead of --scenario.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// A design file written by `geso design -o FILE` with --sample-time: the observer's
    /// order, discrete gains and sample time come from it (instead of --order, --bandwidth
    /// and --sample-time); its axes and input gains must be the plant's (beta = 1 / nominal
    /// mass, to 1e-9).
    #[arg(long, conflicts_with_all = ["order", "bandwidth", "sample_time"])]
    pub design: Option<PathBuf>,
    /// Tracking-law stiffness k_p in 1/s^2, one value for every axis or one per axis, each
    /// in (0, 1e12]; needs --kd. Default: the paper's w0 = 4 pi, zeta = 0.7
    /// (k_p = 157.9, k_d = 17.59).
    #[arg(
        long,
        value_delimiter = ',',
        requires = "kd",
        conflicts_with = "wc",
        allow_hyphen_values = true
    )]
    pub kp: Option<Vec<f64>>,
    /// Tracking-law damping k_d in 1/s, one value or one per axis, each in [0, 1e6]; needs
    /// --kp.
    #[arg(
        long,
        value_delimiter = ',',
        requires = "kp",
        conflicts_with = "wc",
        allow_hyphen_values = true
    )]
    pub kd: Option<Vec<f64>>,
    /// Closed-loop bandwidth w_c in rad/s, in [1e-6, 5e5]: k_p = w_c^2, k_d = 2 w_c (both
    /// tracking poles at -w_c, as in the ADRC literature; k_d stays within its 1e6).
    #[arg(long, allow_hyphen_values = true)]
    pub wc: Option<f64>,
    /// Start of the summary's window in seconds, in [0, 100] and before the run's end: the
    /// RMS and max errors are taken over t >= SETTLE (the whole run's max error beside
    /// them). Default: 0.1 s on a built-in scenario (after the start-up transient), 0 (the
    /// whole run) with --plant or --trajectory.
    #[arg(long, allow_hyphen_values = true)]
    pub settle: Option<f64>,
    /// Output folder, created if missing (links to a folder are followed); the files in it
    /// are replaced only if they are regular files.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

/// The tracking-law gains of `--kp/--kd` or `--wc`; `None` when neither is given.
fn law_flags(args: &LoopArgs) -> Result<Option<LawGains>, Failure> {
    let per_axis = |flag: &str, v: &[f64], ok: &dyn Fn(f64) -> bool, rule: &str| {
        let shown = v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(",");
        if !(v.len() == 1 || v.len() == 3) || !v.iter().all(|x| ok(*x)) {
            return Err(Failure::usage(format!(
                "{flag} {shown}: give one value for every axis or three (x,y,phi), each {rule}"
            )));
        }
        Ok(std::array::from_fn(|a| v[a.min(v.len() - 1)]))
    };
    match (&args.kp, &args.kd, args.wc) {
        (Some(kp), Some(kd), _) => Ok(Some(LawGains {
            kp: per_axis("--kp", kp, &|x| x > 0.0 && x <= 1e12, "in (0, 1e12] 1/s^2")?,
            kd: per_axis("--kd", kd, &|x| (0.0..=1e6).contains(&x), "in [0, 1e6] 1/s")?,
        })),
        (_, _, Some(wc)) if (1e-6..=5e5).contains(&wc) => Ok(Some(LawGains::bandwidth(wc, 1.0))),
        (_, _, Some(wc)) => Err(Failure::usage(format!(
            "--wc {}: must be in [1e-6, 5e5] rad/s (k_d = 2 w_c stays within 1e6)",
            num(wc)
        ))),
        _ => Ok(None),
    }
}

/// The observer of a design file for a plant of `nominal_mass` per axis (`axes` of them).
pub struct DesignObserver {
    /// m
    pub order: usize,
    /// T (s)
    pub sample_time: f64,
    /// the current observer's gains per axis
    pub gains: Vec<Vec<f64>>,
    /// the largest pole modulus of axis 0 (w_o of a bandwidth design, rad/s)
    pub bandwidth: f64,
    /// the observer poles of axis 0
    pub poles: Option<observer_design::PoleSet>,
    /// the law the file carries (`geso tune -o`)
    pub law: Option<observer_design::design_file::Law>,
}

/// The observer of a design file for a plant of `nominal_mass` per axis (`axes` of them):
/// its order, sample time, current-observer gains and the law it carries.
pub fn design_observer(
    path: &std::path::Path,
    axes: usize,
    nominal_mass: [f64; 3],
) -> Result<DesignObserver, Failure> {
    let file = crate::commands::design::read_design_file(path, "--design")?;
    let d = &file.design;
    let shown = path.display();
    let Some(discrete) = &d.discrete else {
        return Err(Failure::usage(format!(
            "--design {shown}: has no discrete design; write it with `geso design --sample-time T -o FILE`"
        )));
    };
    if d.axes != axes {
        return Err(Failure::usage(format!(
            "--design {shown}: {}, the plant has {axes}",
            count(d.axes, "axis", "axes")
        )));
    }
    for a in 0..axes {
        let want = 1.0 / nominal_mass[a];
        let got = d.input_gain[a];
        if !((got - want).abs() <= 1e-9 * want.abs()) {
            return Err(Failure::usage(format!(
                "--design {shown}: input gain {} of axis {a} is not 1 / nominal mass = {} of the plant; design for the plant's nominal mass (geso design --input-gain)",
                num(got),
                num(want)
            )));
        }
    }
    Ok(DesignObserver {
        order: d.order,
        sample_time: discrete.sample_time,
        gains: discrete.gains.clone(),
        bandwidth: d.poles.first().map_or(0.0, |p| p.max_modulus()),
        poles: d.poles.first().cloned(),
        law: file.law.clone(),
    })
}

/// What `geso simulate` runs: the configuration, and the user's plant and trajectory when
/// `--plant` and `--trajectory` give them.
pub struct Setup {
    /// the configuration (for a plant or trajectory run: `scenario` and, with a plant,
    /// `params` unused)
    pub cfg: ClosedLoopConfig,
    /// the user's axis
    pub plant: Option<SingleAxis>,
    /// the reference from the CSV file
    pub trajectory: Option<Tabulated>,
    /// where the law's gains came from (flags, the design file, the rule w_c = w_o / 4 for
    /// a plant file, the paper's)
    pub law_source: String,
    /// the observer poles of axis 0 of a design file
    pub observer_poles: Option<observer_design::PoleSet>,
}

impl Setup {
    /// Whether this runs through [`geso::sampled_loop::run_plant`] (a plant file or a
    /// trajectory file), not the built-in stage scenarios.
    pub fn is_custom(&self) -> bool {
        self.plant.is_some() || self.trajectory.is_some()
    }

    /// A fresh plant of the run: the user's axis, or the stage of the configuration.
    pub fn new_plant(&self) -> Result<Box<dyn Plant>, Failure> {
        Ok(match &self.plant {
            Some(p) => Box::new(p.clone()),
            None => Box::new(
                Stage::new(self.cfg.params.clone()).map_err(|e| Failure::usage(e.to_string()))?,
            ),
        })
    }

    /// The reference: the trajectory file, or the scenario's (for a user's single axis, the
    /// scenario's moving axis).
    pub fn reference(&self) -> Box<dyn Trajectory> {
        match (&self.trajectory, &self.plant) {
            (Some(t), _) => Box::new(t.clone()),
            (None, Some(_)) => Box::new(AxisOf {
                inner: self.cfg.scenario.trajectory().0,
                axis: main_axis(self.cfg.scenario),
            }),
            (None, None) => self.cfg.scenario.trajectory().0,
        }
    }
}

/// One axis of a trajectory as the first entry (a scenario's moving axis for a single-axis
/// plant).
struct AxisOf {
    inner: Box<dyn Trajectory>,
    axis: usize,
}

impl Trajectory for AxisOf {
    fn eval(&self, t: f64) -> stage_model::trajectory::Reference {
        let mut r = self.inner.eval(t);
        for d in r.d.iter_mut() {
            *d = [d[self.axis], 0.0, 0.0];
        }
        r
    }

    fn end(&self) -> f64 {
        self.inner.end()
    }
}

impl LoopArgs {
    /// Validated configuration (errors name the flag; nothing is written before this).
    pub fn config(&self) -> Result<ClosedLoopConfig, Failure> {
        Ok(self.setup()?.cfg)
    }

    /// The user's plant of `--plant`, read and validated.
    fn read_plant(&self) -> Result<Option<SingleAxis>, Failure> {
        self.plant
            .as_deref()
            .map(|path| crate::inputs::read_plant(path, "--plant"))
            .transpose()
    }

    /// Validated configuration with the plant and the trajectory of `--plant` and
    /// `--trajectory` (errors name the flag; nothing is written before this).
    pub fn setup(&self) -> Result<Setup, Failure> {
        let mut params = match &self.config {
            None => StageParams::default(),
            Some(p) => {
                crate::output::check_input(p, "--config")?;
                StageParams::from_file(p)
                    .map_err(|e| Failure::usage(format!("--config {}: {e}", p.display())))?
            }
        };
        if !(self.clutch >= 0.0 && self.clutch <= 10.0) {
            return Err(Failure::usage(format!(
                "--clutch {}: must be in [0, 10] s",
                num(self.clutch)
            )));
        }
        let paper = self.setup == SetupArg::Paper;
        // the paper's setup runs the continuous law: a sampled-law flag would do nothing
        if paper && self.compensation == CompensationArg::Hold {
            return Err(Failure::usage(
                "--compensation hold: has no effect with --setup paper, whose law runs continuously (the held estimate is a sampled-law choice); leave one of them out",
            ));
        }
        if paper {
            params.sensor.resolution = IDEAL_RESOLUTION;
            params.sensor.noise = 0.0;
            params.sensor.delay = false;
            params.disturbances.current_lag.enabled = false;
        }
        let plant = self.read_plant()?;
        let custom = plant.is_some() || self.trajectory.is_some();
        if custom {
            let refused = [
                (paper, "--setup paper"),
                (
                    self.observer == ObserverArg::Continuous,
                    "--observer continuous",
                ),
                (self.timing == TimingArg::Continuous, "--timing continuous"),
            ];
            if let Some((_, flag)) = refused.iter().find(|(on, _)| *on) {
                return Err(Failure::usage(format!(
                    "{flag}: --plant and --trajectory run the sampled loop (--observer discrete or gpi-plus, --timing sampled, --setup realistic)"
                )));
            }
        }
        let axes = plant.as_ref().map_or(3, |p| p.axes());
        let nominal_mass = match &plant {
            Some(p) => p.nominal_mass(),
            None => [params.mover.mass, params.mover.mass, params.mover.inertia],
        };
        // a user's axis may start anywhere in the loop's range; the stage within its travel
        let pose_limit = if plant.is_some() {
            geso::sampled_loop::MAX_INITIAL_POSITION
        } else {
            0.05
        };
        let initial_pose = match &self.initial_pose {
            None if paper => Some(PAPER_SETUP_INITIAL_POSE),
            None => None,
            Some(v)
                if v.len() == 1 && axes == 1 && v[0].is_finite() && v[0].abs() <= pose_limit =>
            {
                Some([v[0], 0.0, 0.0])
            }
            Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite() && x.abs() <= pose_limit) => {
                Some([v[0], v[1], v[2]])
            }
            Some(v) => {
                let shown = if v.len() <= 3 {
                    v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(",")
                } else {
                    format!("({} numbers)", v.len())
                };
                let what = if axes == 1 {
                    "one number (the axis' position)"
                } else {
                    "three numbers x,y,phi"
                };
                return Err(Failure::usage(format!(
                    "--initial-pose {shown}: give {what}, each in [-{pose_limit}, {pose_limit}] (m or rad)"
                )));
            }
        };
        let flags = law_flags(self)?;
        let (order, sample_time, observer_gains, w_o, file_law, observer_poles) = match &self.design
        {
            Some(path) => {
                if self.observer != ObserverArg::Discrete {
                    return Err(Failure::usage(
                        "--design: a design file gives the discrete observer's gains (--observer discrete)",
                    ));
                }
                let d = design_observer(path, axes, nominal_mass)?;
                (
                    d.order,
                    d.sample_time,
                    Some(d.gains),
                    d.bandwidth,
                    d.law,
                    d.poles,
                )
            }
            None => (
                self.order,
                self.sample_time,
                None,
                self.bandwidth,
                None,
                None,
            ),
        };
        let (law, law_source) = match (flags, file_law) {
            (Some(l), _) => (l, "flags".to_string()),
            (None, Some(l)) => (
                LawGains {
                    kp: std::array::from_fn(|a| l.kp[a.min(l.kp.len() - 1)]),
                    kd: std::array::from_fn(|a| l.kd[a.min(l.kd.len() - 1)]),
                },
                "design file".to_string(),
            ),
            (None, None) if plant.is_some() => {
                let wc = crate::plant_args::LAW_RATIO * w_o;
                if !(1e-6..=5e5).contains(&wc) {
                    return Err(Failure::usage(format!(
                        "--plant: the rule w_c = w_o / 4 gives w_c = {} rad/s, outside [1e-6, 5e5]; give --wc",
                        num(wc)
                    )));
                }
                (
                    LawGains::bandwidth(wc, 1.0),
                    "rule: w_c = w_o / 4, k_p = w_c^2, k_d = 2 w_c (give --wc to choose)"
                        .to_string(),
                )
            }
            (None, None) => (
                LawGains::paper(),
                "default: the paper's w0 = 4 pi, zeta = 0.7".to_string(),
            ),
        };
        let trajectory = match &self.trajectory {
            None => None,
            Some(path) => {
                let names: Vec<String> = match &plant {
                    Some(p) => vec![p.axis_name(0)],
                    None => AXES.iter().map(|a| a.to_string()).collect(),
                };
                Some(crate::inputs::read_trajectory(
                    path,
                    "--trajectory",
                    &names,
                )?)
            }
        };
        let observer = match self.observer {
            _ if paper => ObserverKind::Continuous,
            ObserverArg::Discrete => ObserverKind::Discrete,
            ObserverArg::GpiPlus => ObserverKind::GpiPlus,
            ObserverArg::Continuous => ObserverKind::Continuous,
        };
        let cfg = ClosedLoopConfig {
            scenario: match self.scenario {
                ScenarioArg::Paper => Scenario::Paper,
                ScenarioArg::Scan => Scenario::Scan,
                ScenarioArg::Circle => Scenario::Circle,
            },
            controller: match self.controller {
                ControllerArg::Geso => ControllerKind::Geso,
                ControllerArg::Pdff => ControllerKind::Pdff,
            },
            observer,
            sample_time,
            substeps: match (self.substeps, &plant) {
                (Some(n), _) => n,
                (None, Some(p)) => p.default_substeps(sample_time),
                (None, None) => geso::closed_loop::stage_substeps(observer, &params, sample_time),
            },
            order,
            bandwidth: self.bandwidth,
            clutch_time: self.clutch,
            feedforward_lead: 0.5 * sample_time,
            timing: match self.timing {
                _ if paper => geso::closed_loop::ControlTiming::Continuous,
                TimingArg::Sampled => geso::closed_loop::ControlTiming::Sampled,
                TimingArg::Continuous => geso::closed_loop::ControlTiming::Continuous,
            },
            compensation: match self.compensation {
                CompensationArg::Interval => geso::control::Compensation::Interval,
                CompensationArg::Hold => geso::control::Compensation::Hold,
            },
            initial_pose,
            observer_start: match self.observer_start {
                ObserverStartArg::Reference => geso::closed_loop::ObserverStart::Reference,
                ObserverStartArg::Measurement => geso::closed_loop::ObserverStart::Measurement,
            },
            generated_observer: !self.runtime_observer,
            law,
            observer_gains,
            params,
            settle: match self.settle {
                Some(t) => t,
                None if self.plant.is_some() || self.trajectory.is_some() => 0.0,
                None => ClosedLoopConfig::default().settle,
            },
            ..ClosedLoopConfig::default()
        };
        if let (Some(p), None) = (&plant, self.substeps) {
            if cfg.substeps > 256 {
                let (rate, cause) = p.params().stiffest();
                return Err(Failure::usage(format!(
                    "--plant {}: its stiffest rate {:.3e} 1/s needs {} RK4 substeps per sample of {} s, more than 256; the rate is {cause} (or shorten --sample-time, or give --substeps)",
                    self.plant.as_deref().unwrap_or(std::path::Path::new("")).display(),
                    rate,
                    cfg.substeps,
                    num(sample_time)
                )));
            }
        }
        let duration = match &trajectory {
            Some(t) => t.end(),
            None => cfg.scenario.trajectory().1,
        };
        if cfg.settle >= duration && cfg.settle <= 100.0 {
            return Err(Failure::usage(format!(
                "--settle {}: must be before the run's end ({} s): the summary's window would be empty",
                num(cfg.settle),
                num(duration)
            )));
        }
        let checked = geso::closed_loop::check_with(&cfg, duration, pose_limit, axes);
        checked.map_err(range_flag).map_err(|(flag, rule)| {
            let value = match flag {
                "--bandwidth" => num(cfg.bandwidth),
                "--order" => cfg.order.to_string(),
                "--sample-time" => num(cfg.sample_time),
                "--timing" => "continuous".to_string(),
                "--initial-pose" => format!("{:?}", cfg.initial_pose.unwrap_or_default()),
                "--trajectory" => format!("(ends at {} s)", num(duration)),
                "--settle" => num(cfg.settle),
                "--kp/--kd/--wc" | "--design" => String::new(),
                _ => cfg.substeps.to_string(),
            };
            Failure::usage(format!("{flag} {value}: {rule}"))
        })?;
        // the stage weighs the current loops' decay exactly at any step; the joint RK4 of
        // plant and continuous observer integrates them as ODEs, and RK4 on -1/tau goes
        // unstable beyond h = 2.79 tau
        let lag = &cfg.params.disturbances.current_lag;
        let h = cfg.sample_time / cfg.substeps as f64;
        if lag.enabled && h > 2.0 * lag.time_constant && observer == ObserverKind::Continuous {
            let need = (cfg.sample_time / (2.0 * lag.time_constant)).ceil();
            return Err(Failure::usage(format!(
                "--substeps {}: the RK4 step {:.3e} s exceeds twice the current-loop time constant ({:.3e} s); --observer continuous integrates the current loops by RK4, which goes unstable there; use --substeps >= {need}",
                cfg.substeps, h, lag.time_constant
            )));
        }
        Ok(Setup {
            law_source,
            observer_poles,
            cfg,
            plant,
            trajectory,
        })
    }
}

/// The range checks of a closed-loop run ([`geso::closed_loop::check`]) as the flag of the
/// command line and the rule.
pub fn check_loop(cfg: &ClosedLoopConfig) -> Result<(), (&'static str, String)> {
    geso::closed_loop::check(cfg).map_err(range_flag)
}

/// A range violation as the flag of the command line and the rule.
pub fn range_flag(v: geso::closed_loop::RangeViolation) -> (&'static str, String) {
    {
        let flag = match v.key {
            "order" => "--order",
            "bandwidth" => "--bandwidth",
            "sample_time" => "--sample-time",
            "substeps" => "--substeps",
            "clutch_time" => "--clutch",
            "initial_pose" => "--initial-pose",
            "timing" => "--timing",
            "duration" => "--trajectory",
            "settle" => "--settle",
            "law" => "--kp/--kd/--wc",
            "observer_gains" => "--design",
            other => other,
        };
        (flag, v.rule)
    }
}

/// The axis a scenario moves (and its figures show).
pub fn main_axis(s: Scenario) -> usize {
    match s {
        Scenario::Paper => 1,
        _ => 0,
    }
}
