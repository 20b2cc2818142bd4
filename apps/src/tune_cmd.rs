//! `geso tune`: the order and bandwidth that minimize the predicted RMS tracking error
//! under the stated noise and ripple, subject to a minimum modulus margin and a range of
//! eps that must stay stable (`geso::analysis::tune`).

use crate::analyze_cmd::{range_check, PlantArgs};
use crate::Failure;
use clap::{Args, ValueEnum};
use geso::analysis::tune::{tune, Candidate, TuneSpec};
use observer_design::limits::num;
use serde::Serialize;

/// Output formats.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum TuneFormat {
    /// A table of the best designs.
    Table,
    /// JSON: the requirements and every design tried, best first.
    Json,
}

/// `geso tune` arguments.
#[derive(Args, Debug)]
pub struct TuneArgs {
    #[command(flatten)]
    pub plant: PlantArgs,
    /// The smallest modulus margin 1 / max|S| accepted, in (0, 1].
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    pub min_modulus: f64,
    /// The range of eps (plant gain over model gain) that must stay stable, LOW,HIGH with
    /// LOW in [1e-3, 1] and HIGH in [1, 1e3].
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.8,1.25",
        allow_hyphen_values = true
    )]
    pub eps_range: Vec<f64>,
    /// The highest order tried, in 1..=12 (every order from 1).
    #[arg(long, default_value_t = 8, allow_hyphen_values = true)]
    pub max_order: usize,
    /// The bandwidths tried: this many, in 2..=50, logarithmically spaced from
    /// --min-bandwidth to --max-bandwidth.
    #[arg(long, default_value_t = 25, allow_hyphen_values = true)]
    pub points: usize,
    /// The lowest bandwidth tried (rad/s), in [1e-3, 1e6]; default 10.
    #[arg(long, allow_hyphen_values = true)]
    pub min_bandwidth: Option<f64>,
    /// The highest bandwidth tried (rad/s), in [1e-3, 1e6] with w_o T <= 10 and above
    /// --min-bandwidth; default 0.3 / T (at most 1e6).
    #[arg(long, allow_hyphen_values = true)]
    pub max_bandwidth: Option<f64>,
    /// Rows of the table, in 1..=1000.
    #[arg(long, default_value_t = 10, allow_hyphen_values = true)]
    pub top: usize,
    /// Output format.
    #[arg(long, short = 'f', value_enum, default_value_t = TuneFormat::Table)]
    pub format: TuneFormat,
}

/// The report of `geso tune`.
#[derive(Debug, Serialize)]
struct TuneReport {
    noise: f64,
    ripple_frequency: f64,
    ripple_force: f64,
    min_modulus: f64,
    eps_range: [f64; 2],
    /// the bandwidth grid's ends (rad/s)
    bandwidth_grid: [f64; 2],
    /// where the best design lies on an end of the grid: `"min-bandwidth"` or
    /// `"max-bandwidth"` (the optimum may lie beyond it: move that end), else `"inside"`
    best_on_grid_edge: &'static str,
    /// every design, accepted ones first by predicted RMS error
    candidates: Vec<Candidate>,
}

/// `geso tune`.
pub fn run(args: &TuneArgs) -> Result<(), Failure> {
    let p = &args.plant;
    let base = p.axis(5, 300f64.min(0.3 / p.sample_time), 1.0)?;
    range_check("--min-modulus", args.min_modulus, 0.0, 1.0, true, "(0, 1]")?;
    let [lo, hi] = match args.eps_range[..] {
        [lo, hi] => [lo, hi],
        _ => {
            return Err(Failure::usage(format!(
                "--eps-range: give two numbers LOW,HIGH ({} given)",
                args.eps_range.len()
            )))
        }
    };
    range_check("--eps-range LOW", lo, 1e-3, 1.0, false, "[1e-3, 1]")?;
    range_check("--eps-range HIGH", hi, 1.0, 1e3, false, "[1, 1e3]")?;
    if !(1..=12).contains(&args.max_order) {
        return Err(Failure::usage(format!(
            "--max-order {}: must be an integer in 1..=12",
            args.max_order
        )));
    }
    if !(2..=50).contains(&args.points) {
        return Err(Failure::usage(format!(
            "--points {}: must be an integer in 2..=50",
            args.points
        )));
    }
    if !(1..=1000).contains(&args.top) {
        return Err(Failure::usage(format!(
            "--top {}: must be an integer in 1..=1000",
            args.top
        )));
    }
    let bottom = args.min_bandwidth.unwrap_or(10.0);
    // 0.3 / T to 12 digits (3000, not 2999.9999999999995)
    let top = args.max_bandwidth.unwrap_or_else(|| {
        format!("{:.11e}", (0.3 / p.sample_time).min(1e6))
            .parse()
            .unwrap_or(1e6)
    });
    range_check("--min-bandwidth", bottom, 1e-3, 1e6, false, "[1e-3, 1e6]")?;
    range_check("--max-bandwidth", top, 1e-3, 1e6, false, "[1e-3, 1e6]")?;
    if top * p.sample_time > 10.0 {
        return Err(Failure::usage(format!(
            "--max-bandwidth {}: w_o T = {} must be <= 10",
            num(top),
            num(top * p.sample_time)
        )));
    }
    if bottom >= top {
        return Err(Failure::usage(format!(
            "--min-bandwidth {} must lie below the highest bandwidth tried, {} rad/s{}",
            num(bottom),
            num(top),
            if args.max_bandwidth.is_none() {
                " (0.3 / T; set --max-bandwidth)"
            } else {
                ""
            }
        )));
    }
    let spec = TuneSpec {
        orders: (1..=args.max_order).collect(),
        bandwidths: (0..args.points)
            .map(|k| bottom * (top / bottom).powf(k as f64 / (args.points - 1) as f64))
            .collect(),
        noise: p.noise,
        ripple: (p.ripple_frequency, p.ripple_force),
        min_modulus: args.min_modulus,
        eps: (lo, hi),
        ..TuneSpec::new(base)
    };
    let candidates = tune(&spec);
    if !candidates.first().is_some_and(|c| c.accepted) {
        return Err(Failure {
            code: 1,
            message: format!(
                "no design of order 1..={} and bandwidth {}..{} rad/s is stable for eps in [{}, {}] with a modulus margin of at least {}",
                args.max_order,
                num(bottom),
                num(top),
                num(lo),
                num(hi),
                num(args.min_modulus)
            ),
        });
    }
    let report = TuneReport {
        noise: p.noise,
        ripple_frequency: p.ripple_frequency,
        ripple_force: p.ripple_force,
        min_modulus: args.min_modulus,
        eps_range: [lo, hi],
        bandwidth_grid: [bottom, top],
        best_on_grid_edge: {
            let w = candidates[0].bandwidth;
            if w == spec.bandwidths[0] {
                "min-bandwidth"
            } else if w == spec.bandwidths[spec.bandwidths.len() - 1] {
                "max-bandwidth"
            } else {
                "inside"
            }
        },
        candidates,
    };
    let text = match args.format {
        TuneFormat::Json => {
            let value = serde_json::to_value(&report).map_err(|e| Failure {
                code: 1,
                message: e.to_string(),
            })?;
            format!(
                "{}\n",
                serde_json::to_string_pretty(&value).map_err(|e| Failure {
                    code: 1,
                    message: e.to_string(),
                })?
            )
        }
        TuneFormat::Table => table(&report, args.top),
    };
    crate::print_out(&text)
}

fn table(r: &TuneReport, top: usize) -> String {
    let mut s = format!(
        "requirements: eps in [{}, {}] stable, modulus margin >= {}; predicted RMS error from {} m of white sensor noise and {} N at {:.4} rad/s\n\n",
        num(r.eps_range[0]),
        num(r.eps_range[1]),
        num(r.min_modulus),
        num(r.noise),
        num(r.ripple_force),
        r.ripple_frequency
    );
    s.push_str("| rank | m | w_o (rad/s) | predicted RMS error | from noise | ripple amplitude | modulus margin | stable eps |\n|---|---|---|---|---|---|---|---|\n");
    for (k, c) in r
        .candidates
        .iter()
        .filter(|c| c.accepted)
        .take(top)
        .enumerate()
    {
        let range = c.eps_range.as_ref().map_or("-".into(), |r| r.describe());
        s.push_str(&format!(
            "| {} | {} | {:.1} | {:.4e} m | {:.4e} m | {:.4e} m | {:.3} | {range} |\n",
            k + 1,
            c.order,
            c.bandwidth,
            c.total_rms.unwrap_or(f64::NAN),
            c.noise_rms.unwrap_or(f64::NAN),
            c.ripple_amplitude.unwrap_or(f64::NAN),
            c.modulus.unwrap_or(f64::NAN),
        ));
    }
    match r.best_on_grid_edge {
        "inside" => {}
        edge => s.push_str(&format!(
            "\nnote: the best design lies on the grid's {} end ({} rad/s): the optimum may lie beyond it; move it with --{edge}\n",
            if edge == "min-bandwidth" { "lower" } else { "upper" },
            num(if edge == "min-bandwidth" { r.bandwidth_grid[0] } else { r.bandwidth_grid[1] }),
        )),
    }
    let rejected = r.candidates.iter().filter(|c| !c.accepted).count();
    s.push_str(&format!(
        "\n{} designs tried, {rejected} rejected (`--format json` lists them with the reason)\n",
        r.candidates.len()
    ));
    s
}
