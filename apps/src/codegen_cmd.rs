//! `geso codegen`: the unrolled fixed-size observer of a design as a Rust source file.

use crate::design_cmd::{design_failure, spec_from_args, SpecArgs, SynthesisArgs};
use crate::Failure;
use clap::{Args, ValueEnum};
use observer_design::Design;
use std::path::PathBuf;

/// Arguments of `geso codegen`.
#[derive(Args, Debug)]
pub struct CodegenArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    #[command(flatten)]
    pub synthesis: SynthesisArgs,
    /// Name of the generated type.
    #[arg(long, default_value = "StageObserver")]
    pub name: String,
    /// Language: Rust (prettyplease-formatted) or C99 (a header and a source file).
    #[arg(long, value_enum, default_value_t = Lang::Rust)]
    pub lang: Lang,
    /// Float type: f64 in natural coordinates, or f32 with the state scaled by `T^i` (the
    /// generated docs state its rounding bound).
    #[arg(long, value_enum, default_value_t = FloatArg::F64)]
    pub float: FloatArg,
    /// Output file (written atomically); for C the path without extension gets `.h` and
    /// `.c`. Standard output when absent.
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
}

/// Float types.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum FloatArg {
    /// f64 (C: double)
    F64,
    /// f32 (C: float), scaled state
    F32,
}

impl From<FloatArg> for codegen::Float {
    fn from(f: FloatArg) -> Self {
        match f {
            FloatArg::F64 => codegen::Float::F64,
            FloatArg::F32 => codegen::Float::F32,
        }
    }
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

fn generate_failure(e: codegen::CodegenError) -> Failure {
    match e {
        codegen::CodegenError::BadName(_) => Failure::usage(format!("--name: {e}")),
        codegen::CodegenError::F32Range { .. } => Failure::usage(format!("--float f32: {e}")),
        _ => Failure::usage(e.to_string()),
    }
}

/// `geso codegen`.
pub fn run(args: &CodegenArgs) -> Result<(), Failure> {
    let mut spec = spec_from_args(&args.spec)?;
    if spec.sample_time.is_none() {
        return Err(Failure::usage(
            "--sample-time is required: code is generated for the discrete observer",
        ));
    }
    let synthesis = args.synthesis.apply(&mut spec, args.spec.bandwidth)?;
    let design = Design::new(&spec).map_err(design_failure)?;
    if let Some(s) = &synthesis {
        // stdout (or --out) stays the code; the certificate goes to stderr
        eprint!("{}", s.report(&design, args.synthesis.component));
    }
    if args.lang == Lang::C {
        let c = codegen::c::generate_c_float(&design, &args.name, args.float.into())
            .map_err(generate_failure)?;
        match &args.out {
            None => crate::print_out(&format!("{}\n{}", c.header, c.source)),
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
    let generated = codegen::generate_float(&design, &args.name, args.float.into())
        .map_err(generate_failure)?;
    let source = codegen::to_source(&generated).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    match &args.out {
        None => crate::print_out(&source),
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
