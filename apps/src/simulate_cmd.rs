//! `geso simulate`: the paper's closed loop with its figures and summary.

use crate::output::{reserve_in, Output};
use crate::report::{fig4, fig5, fig_runs, write_trace, AXES, PLOT_POINTS};
use crate::Failure;
use apps::closed_loop::{run, ClosedLoopConfig, RunStatus, Sample, Summary};
use apps::control::ControllerKind;
use apps::observers::ObserverKind;
use apps::scenario::Scenario;
use clap::{Args, ValueEnum};
use observer_design::limits::num;
use stage_model::params::StageParams;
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
    /// and the README).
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
    /// steps (duration / T times --substeps), so T >= 2.5e-6 s in the paper scenario (1.5 s)
    /// with the default single substep.
    #[arg(long, default_value_t = 1e-4, allow_hyphen_values = true)]
    pub sample_time: f64,
    /// RK4 substeps per sample, in 1..=256; the default is the fewest whose positions stay
    /// within 1 % of the encoder step of a 16-substep run over the paper scenario: 1, or 2
    /// with --observer continuous and the current lag on.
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
    /// design, `apps::observers::PaperGeso`) applies.
    #[arg(long)]
    pub runtime_observer: bool,
    /// Output folder, created if missing (links to a folder are followed); the files in it
    /// are replaced only if they are regular files.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

impl LoopArgs {
    /// Validated configuration (errors name the flag; nothing is written before this).
    pub fn config(&self) -> Result<ClosedLoopConfig, Failure> {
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
        if paper {
            params.sensor.resolution = IDEAL_RESOLUTION;
            params.sensor.noise = 0.0;
            params.sensor.delay = false;
            params.disturbances.current_lag.enabled = false;
        }
        let initial_pose = match &self.initial_pose {
            None if paper => Some(PAPER_SETUP_INITIAL_POSE),
            None => None,
            Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite() && x.abs() <= 0.05) => {
                Some([v[0], v[1], v[2]])
            }
            Some(v) => {
                let shown = if v.len() == 3 {
                    v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(",")
                } else {
                    format!("({} numbers)", v.len())
                };
                return Err(Failure::usage(format!(
                    "--initial-pose {shown}: give three numbers x,y,phi, each in [-0.05, 0.05] (m, m, rad)"
                )));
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
            sample_time: self.sample_time,
            substeps: self.substeps.unwrap_or_else(|| {
                apps::closed_loop::default_substeps(
                    observer,
                    params.disturbances.current_lag.enabled,
                )
            }),
            order: self.order,
            bandwidth: self.bandwidth,
            clutch_time: self.clutch,
            feedforward_lead: 0.5 * self.sample_time,
            timing: match self.timing {
                _ if paper => apps::closed_loop::ControlTiming::Continuous,
                TimingArg::Sampled => apps::closed_loop::ControlTiming::Sampled,
                TimingArg::Continuous => apps::closed_loop::ControlTiming::Continuous,
            },
            compensation: match self.compensation {
                CompensationArg::Interval => apps::control::Compensation::Interval,
                CompensationArg::Hold => apps::control::Compensation::Hold,
            },
            initial_pose,
            observer_start: match self.observer_start {
                ObserverStartArg::Reference => apps::closed_loop::ObserverStart::Reference,
                ObserverStartArg::Measurement => apps::closed_loop::ObserverStart::Measurement,
            },
            generated_observer: !self.runtime_observer,
            params,
            ..ClosedLoopConfig::default()
        };
        check_loop(&cfg).map_err(|(flag, rule)| {
            let value = match flag {
                "--bandwidth" => num(cfg.bandwidth),
                "--order" => cfg.order.to_string(),
                "--sample-time" => num(cfg.sample_time),
                "--timing" => "continuous".to_string(),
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
        Ok(cfg)
    }
}

/// The range checks of a closed-loop run ([`apps::closed_loop::check`]) as the flag of the
/// command line and the rule.
pub fn check_loop(cfg: &ClosedLoopConfig) -> Result<(), (&'static str, String)> {
    apps::closed_loop::check(cfg).map_err(|v| {
        let flag = match v.key {
            "order" => "--order",
            "bandwidth" => "--bandwidth",
            "sample_time" => "--sample-time",
            "substeps" => "--substeps",
            "clutch_time" => "--clutch",
            "initial_pose" => "--initial-pose",
            "timing" => "--timing",
            other => other,
        };
        (flag, v.rule)
    })
}

/// Arguments of `geso simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub common: LoopArgs,
}

/// Runs one configuration and collects its samples.
pub fn collect(cfg: &ClosedLoopConfig) -> Result<(Summary, Vec<Sample>), Failure> {
    let mut samples = Vec::new();
    let summary = run(cfg, |s| samples.push(s.clone())).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    Ok((summary, samples))
}

/// Runs one configuration and keeps only the tracking error of `axis`, at most about
/// [`PLOT_POINTS`] points of it (what a figure of several runs draws): a sweep's memory does
/// not grow with its sample count.
pub fn collect_error(
    cfg: &ClosedLoopConfig,
    axis: usize,
) -> Result<(Summary, Vec<(f64, f64)>), Failure> {
    let duration = cfg.duration.unwrap_or_else(|| cfg.scenario.trajectory().1);
    let expected = (duration / cfg.sample_time).ceil() as usize + 1;
    let every = expected.div_ceil(PLOT_POINTS).max(1);
    let mut points = Vec::with_capacity(PLOT_POINTS + 1);
    let mut k = 0usize;
    let summary = run(cfg, |s| {
        if k % every == 0 {
            points.push((s.t, s.q[axis] - s.q_ref[axis]));
        }
        k += 1;
    })
    .map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    Ok((summary, points))
}

/// The axis a scenario moves (and its figures show).
pub fn main_axis(s: Scenario) -> usize {
    match s {
        Scenario::Paper => 1,
        _ => 0,
    }
}

/// The files `geso simulate` writes into `--out`.
const FILES: [&str; 5] = [
    "trace.csv",
    "summary.json",
    "fig5_signals.png",
    "fig4_geso_vs_pdff.png",
    "fig3_eps.png",
];

/// The extra figure of `--setup paper`: Fig. 5's run with the smooth clutch.
const CLUTCH_FIGURE: &str = "fig5_clutch.png";

/// The clutch time of that run when `--clutch` is not given (s).
pub const PAPER_SETUP_CLUTCH: f64 = 0.05;

/// Draws a figure into its reserved file; a figure whose data cannot be plotted is skipped
/// with a message on stderr (its temporary file is removed).
pub fn figure(
    out: Output,
    draw: impl FnOnce(&std::path::Path) -> Result<Option<String>, String>,
) -> Result<(), Failure> {
    let io = |message: String| Failure { code: 1, message };
    match draw(out.tmp_path()).map_err(io)? {
        None => out.commit(),
        Some(reason) => {
            eprintln!("warning: {} not drawn: {reason}", out.target().display());
            Ok(())
        }
    }
}

/// `a / b` in words for people: "5531x" or "0.42x".
pub fn ratio_text(r: f64) -> String {
    if !r.is_finite() {
        "n/a".into()
    } else if r >= 10.0 {
        format!("{r:.0}x")
    } else {
        format!("{r:.3}x")
    }
}

/// `geso simulate`.
pub fn run_simulate(args: &SimulateArgs) -> Result<(), Failure> {
    let cfg = args.common.config()?;
    let out = &args.common.out;
    let paper_setup = args.common.setup == SetupArg::Paper;
    let mut names: Vec<String> = FILES.iter().map(|f| f.to_string()).collect();
    if paper_setup {
        names.push(CLUTCH_FIGURE.into());
    }
    let mut files = reserve_in(out, &names, "--out")?.into_iter();
    let mut next = || files.next().expect("one reservation per file");
    let (trace, summary_file, f5, f4, f3) = (next(), next(), next(), next(), next());
    let f5_clutch = paper_setup.then(&mut next);
    let io = |m: String| Failure {
        code: 1,
        message: m,
    };
    let (summary, samples) = collect(&cfg)?;
    let axis = main_axis(cfg.scenario);
    write_trace(trace.tmp_path(), &samples).map_err(io)?;
    trace.commit()?;
    // the other controller for Fig. 4, the same gains
    let other = ClosedLoopConfig {
        controller: match cfg.controller {
            ControllerKind::Geso => ControllerKind::Pdff,
            ControllerKind::Pdff => ControllerKind::Geso,
        },
        ..cfg.clone()
    };
    let (other_summary, other_samples) = collect(&other)?;
    let (geso, pdff, gs, ps) = match cfg.controller {
        ControllerKind::Geso => (&samples, &other_samples, &summary, &other_summary),
        ControllerKind::Pdff => (&other_samples, &samples, &other_summary, &summary),
    };
    let name = AXES[axis];
    let axis_of = |s: &Summary| match axis {
        0 => s.x.clone(),
        1 => s.y.clone(),
        _ => s.phi.clone(),
    };
    let compared = gs.status() == RunStatus::Ok && ps.status() == RunStatus::Ok;
    let ratio = axis_of(ps).rms_error / axis_of(gs).rms_error;
    figure(f5, |p| {
        fig5(
            p,
            &samples,
            axis,
            &format!(
                "{:?} scenario, {:?} controller: axis {name}",
                cfg.scenario, cfg.controller
            ),
        )
    })?;
    figure(f4, |p| fig4(p, geso, pdff, axis))?;
    // the paper set-up's peaking run again with the smooth clutch, beside Fig. 5
    let clutch_time = if cfg.clutch_time > 0.0 {
        cfg.clutch_time
    } else {
        PAPER_SETUP_CLUTCH
    };
    let clutch_summary = match f5_clutch {
        Some(file) => {
            let clutched = ClosedLoopConfig {
                clutch_time,
                ..cfg.clone()
            };
            let (cs, c_samples) = collect(&clutched)?;
            figure(file, |p| {
                fig5(
                    p,
                    &c_samples,
                    axis,
                    &format!(
                        "{:?} scenario, {:?} controller, clutch {clutch_time} s: axis {name}",
                        cfg.scenario, cfg.controller
                    ),
                )
            })?;
            Some(cs)
        }
        None => None,
    };
    // Fig. 3: input-gain error eps on every axis
    let eps_values = [0.7, 0.85, 1.0, 1.15, 1.3];
    let mut runs = Vec::new();
    let mut eps_table = Vec::new();
    for eps in eps_values {
        let mut c = cfg.clone();
        c.controller = ControllerKind::Geso;
        c.params.mover.input_gain_error = [eps; 3];
        let (s, tr) = collect_error(&c, axis)?;
        let st = s.status();
        let metric = |v: f64| (st != RunStatus::Diverged).then_some(v);
        eps_table.push(serde_json::json!({ "eps": eps, "status": st, "rms_error": metric(axis_of(&s).rms_error), "max_error": metric(axis_of(&s).max_error), "diverged": s.diverged }));
        runs.push((format!("eps = {eps}"), tr));
    }
    figure(f3, |p| {
        fig_runs(
            p,
            &format!("Tracking error e_{name} for input-gain errors eps (GESO)"),
            &runs,
            axis,
        )
    })?;
    let json = serde_json::json!({
        "scenario": summary.scenario,
        "controller": summary.controller,
        "status": summary.status(),
        "x": summary.x, "y": summary.y, "phi": summary.phi,
        "diverged": summary.diverged,
        "message": summary.message,
        "samples": summary.samples,
        "saturated_samples": summary.saturated_samples,
        "comparison": {
            "axis": name,
            "geso_status": gs.status(),
            "pdff_status": ps.status(),
            "geso_rms_error": axis_of(gs).rms_error,
            "pdff_rms_error": axis_of(ps).rms_error,
            "pdff_over_geso": if compared && ratio.is_finite() { Some(ratio) } else { None },
        },
        "eps_sweep": eps_table,
        "setup": if paper_setup { "paper" } else { "realistic" },
        "clutched": clutch_summary.as_ref().map(|c| serde_json::json!({
            "clutch_time": clutch_time,
            "status": c.status(),
            "peak_force": axis_of(c).peak_force,
            "rms_error": axis_of(c).rms_error,
        })),
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| io(e.to_string()))?;
    crate::honest::check_json(
        &json,
        "summary.json",
        &[
            "message",
            "pdff_over_geso",
            "rms_error",
            "max_error",
            "clutched",
        ],
    )?;
    summary_file.write(text.as_bytes())?;
    let s = axis_of(&summary);
    let status = match summary.status() {
        RunStatus::Ok => String::new(),
        st => format!(" [{st:?}: not a tracking result]").to_lowercase(),
    };
    crate::print_out(&format!("{:?} scenario, {:?} controller, axis {name}: RMS error {:.3e}, max {:.3e}, peak force {:.3}, max velocity error {:.3e}, max disturbance error {:.3e}{status}\n", cfg.scenario, cfg.controller, s.rms_error, s.max_error, s.peak_force, s.max_velocity_error, s.max_disturbance_error))?;
    crate::print_out(&format!(
        "observer: {}\n",
        if summary.generated_observer {
            "generated at compile time (apps::observers::PaperGeso)"
        } else {
            "runtime"
        }
    ))?;
    crate::print_out(&format!(
        "GESO vs PD+FF RMS error on {name}: {:.3e} vs {:.3e} ({})\n",
        axis_of(gs).rms_error,
        axis_of(ps).rms_error,
        if compared {
            ratio_text(ratio)
        } else {
            format!(
                "not compared: GESO {:?}, PD+FF {:?}",
                gs.status(),
                ps.status()
            )
            .to_lowercase()
        }
    ))?;
    if let Some(c) = &clutch_summary {
        crate::print_out(&format!(
            "with the clutch ({clutch_time} s): peak force {:.3} (without: {:.3}), RMS error {:.3e}\n",
            axis_of(c).peak_force,
            s.peak_force,
            axis_of(c).rms_error
        ))?;
    }
    crate::print_out(&format!(
        "wrote {}/summary.json, trace.csv, fig3_eps.png, fig4_geso_vs_pdff.png, fig5_signals.png{}\n",
        out.display(),
        if paper_setup { ", fig5_clutch.png" } else { "" }
    ))?;
    if summary.diverged {
        return Err(Failure {
            code: 1,
            message: summary.message.unwrap_or_else(|| "the run diverged".into()),
        });
    }
    Ok(())
}
