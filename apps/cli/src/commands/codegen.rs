//! `geso codegen`: the unrolled fixed-size observer of a design as Rust source, or as a C
//! header and source (`--lang c`).

use crate::commands::design::{design_failure, spec_from_args, SpecArgs, SynthesisArgs};
use crate::output::{check_file, check_not_folder, Output};
use crate::Failure;
use clap::{Args, ValueEnum};
use observer_design::Design;
use std::path::{Path, PathBuf};

/// Arguments of `geso codegen`.
#[derive(Args, Debug)]
pub struct CodegenArgs {
    #[command(flatten)]
    pub spec: SpecArgs,
    #[command(flatten)]
    pub synthesis: SynthesisArgs,
    /// Name of the generated type: a Rust/C identifier of at most 64 characters.
    #[arg(long, default_value = "StageObserver")]
    pub name: String,
    /// Language: Rust (prettyplease-formatted) or C99 (a header and a source file).
    #[arg(long, value_enum, default_value_t = Lang::Rust)]
    pub lang: Lang,
    /// Float type: f64 in natural coordinates, or f32 with the state scaled by `T^i` (the
    /// generated docs state its rounding bound).
    #[arg(long, value_enum, default_value_t = FloatArg::F64)]
    pub float: FloatArg,
    /// Output file, written through a temporary file and renamed (only a regular file is
    /// replaced; a link, device, FIFO or folder is refused). For C, `x`, `x.c` or `x.h`
    /// all write `x.h` and `x.c` (the source includes that header). Standard output when
    /// absent.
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

/// The header and source paths of `--out` for C: `DIR/x.c`, `DIR/x.h` and `DIR/x` all mean
/// `DIR/x.h` + `DIR/x.c`; any other name gets `.h` and `.c` appended (`obs.v2` ->
/// `obs.v2.h`, `obs.v2.c`).
pub fn c_paths(out: &Path) -> (PathBuf, PathBuf) {
    let base = match out.extension().and_then(|e| e.to_str()) {
        Some("c" | "h") => out.with_extension(""),
        _ => out.to_path_buf(),
    };
    let with = |ext: &str| {
        let mut s = base.clone().into_os_string();
        s.push(ext);
        PathBuf::from(s)
    };
    (with(".h"), with(".c"))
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
    if args.name.len() > 64 {
        return Err(Failure::usage(format!(
            "--name: {} characters; at most 64",
            args.name.len()
        )));
    }
    // every output path is checked before any computation or write
    match (&args.out, args.lang) {
        (Some(out), Lang::C) => {
            check_not_folder(out, "--out")?;
            let (h, c) = c_paths(out);
            check_file(&h, "--out")?;
            check_file(&c, "--out")?;
            let file = h.file_name().map(|f| f.to_string_lossy().into_owned());
            if file.is_none_or(|f| f.contains(['"', '\\']) || f.chars().any(char::is_control)) {
                return Err(Failure::usage(format!(
                    "--out {}: the header's file name must not hold quotes, backslashes or control characters (the source #includes it)",
                    out.display()
                )));
            }
        }
        (Some(out), Lang::Rust) => check_file(out, "--out")?,
        (None, _) => {}
    }
    let synthesis = args.synthesis.apply(&mut spec, args.spec.bandwidth)?;
    let design = Design::new(&spec).map_err(design_failure)?;
    if let Some(s) = &synthesis {
        // stdout (or --out) stays the code; the certificate goes to stderr
        eprint!("{}", s.report(&design, args.synthesis.component));
    }
    if args.lang == Lang::C {
        let Some(out) = &args.out else {
            let c = codegen::c::generate_c_float(&design, &args.name, args.float.into())
                .map_err(generate_failure)?;
            crate::print_out(&format!("{}\n{}", c.header, c.source))?;
            return Ok(());
        };
        let (h, src) = c_paths(out);
        let header_file = h
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let c = codegen::c::generate_c_files(&design, &args.name, args.float.into(), &header_file)
            .map_err(generate_failure)?;
        let (oh, oc) = (
            Output::reserve(&h, "--out")?,
            Output::reserve(&src, "--out")?,
        );
        let mut batch = crate::output::Batch::new();
        batch.fill(oh, c.header.as_bytes())?;
        batch.fill(oc, c.source.as_bytes())?;
        batch.commit()?;
        return crate::print_out(&format!(
            "wrote {} and {} ({} multiplications, {} additions per step)\n",
            h.display(),
            src.display(),
            c.ops.multiplications,
            c.ops.additions
        ));
    }
    let generated = codegen::generate_float(&design, &args.name, args.float.into())
        .map_err(generate_failure)?;
    let source = codegen::to_source(&generated).map_err(|e| Failure {
        code: 1,
        message: e.to_string(),
    })?;
    match &args.out {
        None => crate::print_out(&source)?,
        Some(path) => {
            Output::reserve(path, "--out")?.write(source.as_bytes())?;
            crate::print_out(&format!(
                "wrote {} ({} multiplications, {} additions per step)\n",
                path.display(),
                generated.ops.multiplications,
                generated.ops.additions
            ))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::c_paths;
    use std::path::{Path, PathBuf};

    #[test]
    fn c_paths_keep_the_folder_and_the_stem() {
        let p = |s: &str| PathBuf::from(s);
        for out in ["d/x.c", "d/x.h", "d/x"] {
            assert_eq!(c_paths(Path::new(out)), (p("d/x.h"), p("d/x.c")), "{out}");
        }
        assert_eq!(c_paths(Path::new("obs.v2")), (p("obs.v2.h"), p("obs.v2.c")));
    }
}
