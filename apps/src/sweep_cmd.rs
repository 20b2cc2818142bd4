//! `geso sweep`: one parameter over a list of values, runs in parallel with a progress bar;
//! writes a CSV table, a markdown table and a plot of the tracking errors.

use crate::report::{fig_runs, AXES};
use crate::simulate_cmd::{collect, LoopArgs};
use crate::Failure;
use apps::closed_loop::ClosedLoopConfig;
use apps::scenario::Scenario;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::fmt::Write as _;

/// The parameter to sweep.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Parameter {
    /// input-gain error eps on every axis (-)
    Eps,
    /// observer bandwidth w_o (rad/s)
    Bandwidth,
    /// observer order m (-)
    Order,
    /// controller sample time (s)
    SampleTime,
    /// sensor noise standard deviation (m)
    Noise,
}

/// Arguments of `geso sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Parameter to sweep.
    #[arg(value_enum)]
    pub parameter: Parameter,
    /// Values, comma separated (units as listed for the parameter).
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    pub values: Vec<f64>,
    #[command(flatten)]
    pub common: LoopArgs,
}

fn apply(base: &ClosedLoopConfig, p: Parameter, v: f64) -> Result<ClosedLoopConfig, Failure> {
    let mut c = base.clone();
    let bad = |rule: &str| Failure::usage(format!("--values: {v} {rule}"));
    match p {
        Parameter::Eps => {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad("is not a valid eps: must be a finite number > 0"));
            }
            c.params.mover.input_gain_error = [v; 3];
        }
        Parameter::Bandwidth => {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(
                    "is not a valid bandwidth: must be a finite number > 0 (rad/s)",
                ));
            }
            c.bandwidth = v;
        }
        Parameter::Order => {
            if !((1.0..=12.0).contains(&v) && v.fract() == 0.0) {
                return Err(bad("is not a valid order: must be an integer in 1..=12"));
            }
            c.order = v as usize;
        }
        Parameter::SampleTime => {
            if !(v.is_finite() && v > 0.0 && v <= 0.01) {
                return Err(bad("is not a valid sample time: must be in (0, 0.01] s"));
            }
            c.sample_time = v;
            c.feedforward_lead = 0.5 * v;
            // keep the RK4 step at most that of the base configuration (25 us by default), so
            // that the sweep changes the controller's sample time and not the plant's accuracy
            // (and the continuous observer's joint RK4 of the 50 us current loop stays stable)
            let h = base.sample_time / base.substeps as f64;
            c.substeps = base.substeps.max(substeps_for(v, h));
        }
        Parameter::Noise => {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    "is not a valid noise level: must be a finite number >= 0 (m)",
                ));
            }
            c.params.sensor.noise = v;
        }
    }
    Ok(c)
}

/// `geso sweep`.
pub fn run_sweep(args: &SweepArgs) -> Result<(), Failure> {
    let base = args.common.config()?;
    let configs = args
        .values
        .iter()
        .map(|&v| apply(&base, args.parameter, v).map(|c| (v, c)))
        .collect::<Result<Vec<_>, _>>()?;
    let out = &args.common.out;
    std::fs::create_dir_all(out).map_err(|e| Failure {
        code: 1,
        message: format!("{}: {e}", out.display()),
    })?;
    let bar = ProgressBar::new(configs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} sweep {msg} [{bar:30}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let name = format!("{:?}", args.parameter).to_lowercase();
    bar.set_message(name.clone());
    let results: Vec<_> = configs
        .par_iter()
        .map(|(v, c)| {
            let r = collect(c);
            bar.inc(1);
            (*v, r)
        })
        .collect();
    bar.finish_and_clear();
    let axis = if base.scenario == Scenario::Paper {
        1
    } else {
        0
    };
    let an = AXES[axis];
    let mut csv = format!("{name},substeps,rms_error_{an},max_error_{an},peak_force_{an},max_velocity_error_{an},max_disturbance_error_{an},rms_error_x,rms_error_y,rms_error_phi,diverged\n");
    let mut md = format!("| {name} | RK4 substeps | RMS e_{an} | max e_{an} | peak force | max velocity error | max disturbance error | diverged |\n|---|---|---|---|---|---|---|---|\n");
    let mut runs = Vec::new();
    for ((v, r), (_, cfg)) in results.into_iter().zip(&configs) {
        let (s, samples) = r?;
        let n = cfg.substeps;
        let a = [&s.x, &s.y, &s.phi][axis];
        let _ = writeln!(
            csv,
            "{v},{n},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{}",
            a.rms_error,
            a.max_error,
            a.peak_force,
            a.max_velocity_error,
            a.max_disturbance_error,
            s.x.rms_error,
            s.y.rms_error,
            s.phi.rms_error,
            s.diverged
        );
        let _ = writeln!(
            md,
            "| {v} | {n} | {:.3e} | {:.3e} | {:.3} | {:.3e} | {:.3e} | {} |",
            a.rms_error,
            a.max_error,
            a.peak_force,
            a.max_velocity_error,
            a.max_disturbance_error,
            s.diverged
        );
        runs.push((format!("{name} = {v}"), samples));
    }
    let io = |m: String| Failure {
        code: 1,
        message: m,
    };
    let write = |file: &str, text: &str| {
        std::fs::write(out.join(file), text).map_err(|e| io(format!("{file}: {e}")))
    };
    write(&format!("sweep_{name}.csv"), &csv)?;
    write(&format!("sweep_{name}.md"), &md)?;
    fig_runs(
        &out.join(format!("sweep_{name}.png")),
        &format!("Tracking error e_{an} over {name}"),
        &runs,
        axis,
    )
    .map_err(io)?;
    crate::print_out(&format!(
        "{md}wrote {}/sweep_{name}.csv, .md, .png\n",
        out.display()
    ));
    Ok(())
}

/// The fewest RK4 substeps of `span` with a step of at most `h`. A ratio within rounding of
/// an integer counts as that integer (a plain `ceil` of `7e-4 / 2.5e-5 = 28.000000000000004`
/// would take a 29th substep, the pitfall of `DESIGN.md`'s note on fixed-step integration).
fn substeps_for(span: f64, h: f64) -> u32 {
    let r = span / h;
    let nearest = r.round();
    let n = if (r - nearest).abs() <= 1e-9 * nearest.max(1.0) {
        nearest
    } else {
        r.ceil()
    };
    n.max(1.0) as u32
}

#[cfg(test)]
mod substep_tests {
    use super::substeps_for;

    #[test]
    fn substeps_round_ratios_within_rounding_of_an_integer() {
        assert_eq!(substeps_for(0.0007000000000000001, 2.5e-5), 28);
        assert_eq!(substeps_for(3e-4, 2.5e-5), 12);
        assert_eq!(substeps_for(7e-5, 2.5e-5), 3);
        assert_eq!(substeps_for(1e-5, 2.5e-5), 1);
    }
}
