//! `geso simulate`: the paper's closed loop with its figures and summary.

use crate::report::{fig4, fig5, fig_runs, write_trace, AXES};
use crate::Failure;
use apps::closed_loop::{run, ClosedLoopConfig, Sample, Summary};
use apps::control::ControllerKind;
use apps::scenario::Scenario;
use clap::{Args, ValueEnum};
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

/// Options shared by `simulate` and `sweep`.
#[derive(Args, Debug, Clone)]
pub struct LoopArgs {
    /// Reference scenario.
    #[arg(long, value_enum, default_value_t = ScenarioArg::Paper)]
    pub scenario: ScenarioArg,
    /// Stage parameter file (TOML, units as in stage-model/params/default.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Control law.
    #[arg(long, value_enum, default_value_t = ControllerArg::Geso)]
    pub controller: ControllerArg,
    /// Observer: exact ZOH current observer, GPI with integral injection, or the
    /// continuous-time observer (7) integrated with the plant.
    #[arg(long, value_enum, default_value_t = ObserverArg::Discrete)]
    pub observer: ObserverArg,
    /// Observer bandwidth w_o in rad/s.
    #[arg(long, default_value_t = 300.0, allow_hyphen_values = true)]
    pub bandwidth: f64,
    /// Observer order m (>= 1).
    #[arg(long, default_value_t = 5)]
    pub order: usize,
    /// Controller sample time in seconds.
    #[arg(long, default_value_t = 1e-4, allow_hyphen_values = true)]
    pub sample_time: f64,
    /// RK4 substeps per sample (>= 1).
    #[arg(long, default_value_t = 4)]
    pub substeps: u32,
    /// Smooth-clutch time of the disturbance compensation in seconds (0 = off).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub clutch: f64,
    /// True initial pose "x,y,phi" (m, m, rad); the observer starts from zero, so a
    /// non-zero pose shows the initial peaking that --clutch removes.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub initial_pose: Option<Vec<f64>>,
    /// Run the runtime observer even where the compile-time generated one (the paper's
    /// design, `apps::observers::PaperGeso`) applies.
    #[arg(long)]
    pub runtime_observer: bool,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

impl LoopArgs {
    /// Validated configuration (errors name the flag; nothing is written before this).
    pub fn config(&self) -> Result<ClosedLoopConfig, Failure> {
        let params = match &self.config {
            None => StageParams::default(),
            Some(p) => StageParams::from_file(p)
                .map_err(|e| Failure::usage(format!("--config {}: {e}", p.display())))?,
        };
        if !(self.bandwidth.is_finite() && self.bandwidth > 0.0) {
            return Err(Failure::usage(format!(
                "--bandwidth {}: must be a finite number > 0 (rad/s)",
                self.bandwidth
            )));
        }
        if self.order == 0 {
            return Err(Failure::usage(
                "--order 0: the disturbance model needs m >= 1",
            ));
        }
        if !(self.sample_time.is_finite() && self.sample_time > 0.0 && self.sample_time <= 0.01) {
            return Err(Failure::usage(format!(
                "--sample-time {}: must be in (0, 0.01] s",
                self.sample_time
            )));
        }
        if self.substeps == 0 {
            return Err(Failure::usage(
                "--substeps 0: needs at least one RK4 step per sample",
            ));
        }
        let lag = &params.disturbances.current_lag;
        let h = self.sample_time / self.substeps as f64;
        if lag.enabled && h > 2.0 * lag.time_constant {
            let need = (self.sample_time / (2.0 * lag.time_constant)).ceil();
            if self.observer == ObserverArg::Continuous {
                // the joint RK4 of plant and continuous observer integrates the current
                // loops too, and RK4 on -1/tau goes unstable beyond h = 2.79 tau
                return Err(Failure::usage(format!(
                    "--substeps {}: the RK4 step {:.3e} s exceeds twice the current-loop time constant ({:.3e} s); --observer continuous integrates the current loops by RK4, which goes unstable there; use --substeps >= {need}",
                    self.substeps, h, lag.time_constant
                )));
            }
            // otherwise the currents are exact (closed form): not a stability limit, but
            // RK4 samples the force of their exponential transients too coarsely
            eprintln!(
                "warning: --substeps {}: the RK4 step {:.3e} s exceeds twice the current-loop time constant ({:.3e} s); the currents are exact, but RK4 under-resolves the force of their transients. --substeps >= {need} resolves them",
                self.substeps, h, lag.time_constant
            );
        }
        let initial_pose = match &self.initial_pose {
            None => [0.0; 3],
            Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite() && x.abs() <= 0.05) => {
                [v[0], v[1], v[2]]
            }
            Some(v) => {
                return Err(Failure::usage(format!(
                "--initial-pose {v:?}: give three finite numbers x,y,phi within +-0.05 (m, m, rad)"
            )))
            }
        };
        if !(self.clutch.is_finite() && self.clutch >= 0.0) {
            return Err(Failure::usage(format!(
                "--clutch {}: must be a finite number >= 0 (s)",
                self.clutch
            )));
        }
        Ok(ClosedLoopConfig {
            scenario: match self.scenario {
                ScenarioArg::Paper => Scenario::Paper,
                ScenarioArg::Scan => Scenario::Scan,
                ScenarioArg::Circle => Scenario::Circle,
            },
            controller: match self.controller {
                ControllerArg::Geso => ControllerKind::Geso,
                ControllerArg::Pdff => ControllerKind::Pdff,
            },
            observer: match self.observer {
                ObserverArg::Discrete => apps::observers::ObserverKind::Discrete,
                ObserverArg::GpiPlus => apps::observers::ObserverKind::GpiPlus,
                ObserverArg::Continuous => apps::observers::ObserverKind::Continuous,
            },
            sample_time: self.sample_time,
            substeps: self.substeps,
            order: self.order,
            bandwidth: self.bandwidth,
            clutch_time: self.clutch,
            feedforward_lead: 0.5 * self.sample_time,
            initial_pose,
            generated_observer: !self.runtime_observer,
            params,
            ..ClosedLoopConfig::default()
        })
    }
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

fn main_axis(s: Scenario) -> usize {
    match s {
        Scenario::Paper => 1,
        _ => 0,
    }
}

/// `geso simulate`.
pub fn run_simulate(args: &SimulateArgs) -> Result<(), Failure> {
    let cfg = args.common.config()?;
    let out = &args.common.out;
    std::fs::create_dir_all(out).map_err(|e| Failure {
        code: 1,
        message: format!("{}: {e}", out.display()),
    })?;
    let io = |m: String| Failure {
        code: 1,
        message: m,
    };
    let (summary, samples) = collect(&cfg)?;
    let axis = main_axis(cfg.scenario);
    write_trace(&out.join("trace.csv"), &samples).map_err(io)?;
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
    let ratio = axis_of(ps).rms_error / axis_of(gs).rms_error;
    fig5(
        &out.join("fig5_signals.png"),
        &samples,
        axis,
        &format!(
            "{:?} scenario, {:?} controller: axis {name}",
            cfg.scenario, cfg.controller
        ),
    )
    .map_err(io)?;
    fig4(&out.join("fig4_geso_vs_pdff.png"), geso, pdff, axis).map_err(io)?;
    // Fig. 3: input-gain error eps on every axis
    let eps_values = [0.7, 0.85, 1.0, 1.15, 1.3];
    let mut runs = Vec::new();
    let mut eps_table = Vec::new();
    for eps in eps_values {
        let mut c = cfg.clone();
        c.controller = ControllerKind::Geso;
        c.params.mover.input_gain_error = [eps; 3];
        let (s, tr) = collect(&c)?;
        eps_table.push(serde_json::json!({ "eps": eps, "rms_error": axis_of(&s).rms_error, "max_error": axis_of(&s).max_error, "diverged": s.diverged }));
        runs.push((format!("eps = {eps}"), tr));
    }
    fig_runs(
        &out.join("fig3_eps.png"),
        &format!("Tracking error e_{name} for input-gain errors eps (GESO)"),
        &runs,
        axis,
    )
    .map_err(io)?;
    let json = serde_json::json!({
        "scenario": summary.scenario,
        "controller": summary.controller,
        "x": summary.x, "y": summary.y, "phi": summary.phi,
        "diverged": summary.diverged,
        "message": summary.message,
        "samples": summary.samples,
        "saturated_samples": summary.saturated_samples,
        "comparison": {
            "axis": name,
            "geso_rms_error": axis_of(gs).rms_error,
            "pdff_rms_error": axis_of(ps).rms_error,
            "pdff_over_geso": ratio,
        },
        "eps_sweep": eps_table,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| io(e.to_string()))?;
    std::fs::write(out.join("summary.json"), text).map_err(|e| io(format!("summary.json: {e}")))?;
    let s = axis_of(&summary);
    crate::print_out(&format!("{:?} scenario, {:?} controller, axis {name}: RMS error {:.3e}, max {:.3e}, peak force {:.3}, max velocity error {:.3e}, max disturbance error {:.3e}\n", cfg.scenario, cfg.controller, s.rms_error, s.max_error, s.peak_force, s.max_velocity_error, s.max_disturbance_error));
    crate::print_out(&format!(
        "observer: {}\n",
        if summary.generated_observer {
            "generated at compile time (apps::observers::PaperGeso)"
        } else {
            "runtime"
        }
    ));
    crate::print_out(&format!(
        "GESO vs PD+FF RMS error on {name}: {:.3e} vs {:.3e} ({ratio:.0}x)\n",
        axis_of(gs).rms_error,
        axis_of(ps).rms_error
    ));
    crate::print_out(&format!(
        "wrote {}/summary.json, trace.csv, fig3_eps.png, fig4_geso_vs_pdff.png, fig5_signals.png\n",
        out.display()
    ));
    if summary.diverged {
        return Err(Failure {
            code: 1,
            message: summary.message.unwrap_or_else(|| "the run diverged".into()),
        });
    }
    Ok(())
}
