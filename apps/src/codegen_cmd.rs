//! `geso codegen`: the unrolled fixed-size observer of a design as a Rust source file.

use crate::design_cmd::{design_failure, spec_from_args, SpecArgs};
use crate::Failure;
use clap::Args;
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
    /// Output file (written atomically); standard output when absent.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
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
    let generated = codegen::generate(&design, &args.name)
        .map_err(|e| Failure::usage(format!("--name: {e}")))?;
    let source = codegen::to_source(&generated).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    match &args.out {
        None => print!("{source}"),
        Some(path) => {
            // write next to the target, then rename: a failure leaves the old file intact
            let tmp = path.with_extension("rs.tmp");
            let io = |e: std::io::Error| Failure {
                code: 1,
                message: format!("{}: {e}", path.display()),
            };
            std::fs::write(&tmp, &source).map_err(io)?;
            std::fs::rename(&tmp, path).map_err(io)?;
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
