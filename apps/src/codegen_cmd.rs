//! `geso codegen`: the unrolled fixed-size observer of a design as a Rust source file.

use crate::design_cmd::{design_failure, spec_from_args, SpecArgs};
use crate::Failure;
use clap::{Args, ValueEnum};
use observer_design::Design;
use std::path::PathBuf;

/// Arguments of `geso codegen`.
#[derive(Args, Debug)]
pub struct CodegenArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    /// Name of the generated type.
    #[arg(long, default_value = "StageObserver")]
    pub name: String,
    /// Language: Rust (prettyplease-formatted) or C99 (a header and a source file).
    #[arg(long, value_enum, default_value_t = Lang::Rust)]
    pub lang: Lang,
    /// Output file (written atomically); for C the path without extension gets `.h` and
    /// `.c`. Standard output when absent.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
}

/// Output languages.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Lang {
    /// Rust
    Rust,
    /// C99
    C,
}

fn write_atomic(path: &std::path::Path, text: &str) -> Result<(), Failure> {
    // write next to the target, then rename: a failure leaves the old file intact
    let tmp = path.with_extension("tmp");
    let io = |e: std::io::Error| Failure {
        code: 1,
        message: format!("{}: {e}", path.display()),
    };
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// `geso codegen`.
pub fn run(args: &CodegenArgs) -> Result<(), Failure> {
    let spec = spec_from_args(&args.spec)?;
    if spec.sample_time.is_none() {
        return Err(Failure::usage(
            "--sample-time is required: code is generated for the discrete observer",
        ));
    }
    let design = Design::new(&spec).map_err(design_failure)?;
    if args.lang == Lang::C {
        let c = codegen::c::generate_c(&design, &args.name)
            .map_err(|e| Failure::usage(format!("--name: {e}")))?;
        match &args.out {
            None => print!("{}\n{}", c.header, c.source),
            Some(path) => {
                let (h, src) = (path.with_extension("h"), path.with_extension("c"));
                write_atomic(&h, &c.header)?;
                write_atomic(&src, &c.source)?;
                eprintln!(
                    "wrote {} and {} ({} multiplications, {} additions per step)",
                    h.display(),
                    src.display(),
                    c.ops.multiplications,
                    c.ops.additions
                );
            }
        }
        return Ok(());
    }
    let generated = codegen::generate(&design, &args.name)
        .map_err(|e| Failure::usage(format!("--name: {e}")))?;
    let source = codegen::to_source(&generated).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    match &args.out {
        None => print!("{source}"),
        Some(path) => {
            write_atomic(path, &source)?;
            eprintln!(
                "wrote {} ({} multiplications, {} additions per step)",
                path.display(),
                generated.ops.multiplications,
                generated.ops.additions
            );
        }
    }
    Ok(())
}
