//! `geso`: the command line of the GESO toolkit.
//!
//! * `geso design`: observer gains, poles and the bound (9) of the paper, as JSON, TOML or a
//!   table (see `geso design --help`);
//! * `geso simulate`: the closed loop of Section V with its summary, trace and figures;
//! * `geso sweep`: parameter sweeps (eps, bandwidth, order, sample time, noise);
//! * `geso bound`: every bound of a design side by side.
//! * `geso codegen`: the unrolled fixed-size observer as Rust source, or a C header and
//!   source;
//! * `geso place`: robust observer pole placement for any `(A, C)` from a file;
//! * `geso analyze`: the linear analysis of one axis (stable eps range, margins, poles,
//!   frequency responses, noise) with a Bode figure;
//! * `geso tune`: the order and bandwidth with the least predicted error under a minimum
//!   modulus margin and a range of eps that must stay stable;
//! * `geso identify`: an axis's plant file with intervals from a recorded experiment, and
//!   the experiment's reference (`--design-experiment`).
//!
//! Exit codes: 0 on success, 2 on bad input (one line on stderr naming the value and the
//! rule it breaks), 1 on any other failure, 130 when interrupted (Ctrl-C, SIGTERM).

mod commands;
mod honest;
mod inputs;
mod loop_args;
mod output;
mod plant_args;
mod report;
mod runs;
mod synthesis;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Disturbance-rejecting motion control: GESO/GPIO observer design for planar stages.
#[derive(Parser, Debug)]
#[command(name = "geso", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Design a GESO: gains, poles, bound (9), exact worst-case errors, optional ZOH design.
    Design(commands::design::DesignArgs),
    /// Every bound of a design side by side: ellipsoid, exact worst case, simulated, bound (9), tracking.
    Bound(commands::bound::BoundArgs),
    /// Generate the unrolled fixed-size discrete observer of a design as Rust or C source.
    Codegen(commands::codegen::CodegenArgs),
    /// Simulate the closed loop on the stage model: summary.json, trace.csv, Figs. 3-5.
    Simulate(commands::simulate::SimulateArgs),
    /// Sweep eps, bandwidth, order, sample time or noise in parallel: CSV, markdown, plot.
    Sweep(commands::sweep::SweepArgs),
    /// Robust observer pole placement for any (A, C) read from a JSON or TOML file.
    Place(commands::place::PlaceArgs),
    /// Linear analysis of one axis: stable eps range, margins, poles, responses, noise.
    Analyze(commands::analyze::AnalyzeArgs),
    /// The order and bandwidth with the least predicted error under robustness requirements.
    Tune(commands::tune::TuneArgs),
    /// An axis's plant file, with intervals, from a recorded (closed-loop) experiment.
    Identify(commands::identify::IdentifyArgs),
}

/// The longest error message printed, in characters (the rest is cut, with its length).
const MESSAGE_CHARS: usize = 2000;

/// Writes `text` to standard output; a closed pipe (`geso design | head`) ends the output
/// quietly instead of panicking, any other write error (a full disk) is a failure (exit 1).
pub fn print_out(text: &str) -> Result<(), Failure> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Failure {
            code: 1,
            message: format!("standard output: {e}"),
        }),
        _ => Ok(()),
    }
}

/// A failure with its exit code.
pub struct Failure {
    /// 2 for bad input, 1 otherwise.
    pub code: u8,
    /// One line.
    pub message: String,
}

impl Failure {
    /// Bad input (exit code 2).
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            code: 2,
            message: message.into(),
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                eprintln!(
                    "error: a command is required: design, bound, codegen, simulate, sweep, place, analyze, tune or identify (`geso --help` describes them)"
                );
                return ExitCode::from(2);
            }
            // clap renders several lines (usage, hints); keep the one that names the problem.
            let text = e.render().to_string();
            let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
            let mut line = lines
                .next()
                .unwrap_or("error: invalid arguments")
                .to_string();
            // "the following required arguments were not provided:" names them on the next line
            if line.ends_with(':') {
                if let Some(next) = lines.next().filter(|l| !l.starts_with("Usage:")) {
                    line.push(' ');
                    line.push_str(next);
                }
            }
            if let Some(values) = text.lines().find(|l| l.contains("possible values")) {
                line.push(' ');
                line.push_str(values.trim());
            }
            eprintln!("{}", observer_design::limits::quoted(&line, MESSAGE_CHARS));
            return ExitCode::from(2);
        }
    };
    output::remove_unfinished_on_signal();
    let result = match cli.command {
        Command::Design(args) => commands::design::run(&args),
        Command::Codegen(args) => commands::codegen::run(&args),
        Command::Bound(args) => commands::bound::run(&args),
        Command::Simulate(args) => commands::simulate::run_simulate(&args),
        Command::Sweep(args) => commands::sweep::run_sweep(&args),
        Command::Place(args) => commands::place::run(&args),
        Command::Analyze(args) => commands::analyze::run(&args),
        Command::Tune(args) => commands::tune::run(&args),
        Command::Identify(args) => commands::identify::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            // one line, whatever the user's values hold (a newline in a file name, a 60 MB
            // CSV header): control characters escaped, cut after MESSAGE_CHARS
            eprintln!(
                "error: {}",
                observer_design::limits::quoted(&f.message, MESSAGE_CHARS)
            );
            ExitCode::from(f.code)
        }
    }
}
