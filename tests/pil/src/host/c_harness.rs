//! The generated C in the same kind of harness: `codegen::c` writes the paper observer in
//! `double` and `float`, and `arm-none-eabi-gcc -std=c99 -Wall -Wextra -Werror -O2` compiles
//! it with `c/main.c` (the protocol of [`crate::harness`], over newlib's semihosting stdio),
//! `c/startup.c` and `c/link.ld` for a board (`-mcpu=cortex-m4 -mfpu=fpv4-sp-d16
//! -mfloat-abi=hard`, or `-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard`).

use super::{work_dir, Board};
use codegen::c::generate_c_float;
use codegen::coefficients::Float;
use observer_design::Design;
use std::path::PathBuf;
use std::process::Command;

const MAIN: &str = include_str!("c/main.c");
const STARTUP: &str = include_str!("c/startup.c");
const LINK: &str = include_str!("c/link.ld");

/// Writes the C sources for `board` under `target/pil/c-<cpu>/` and builds
/// `pil-c-<cpu>.elf`; returns its path.
pub fn build(design: &Design, board: Board) -> Result<PathBuf, String> {
    let dir = work_dir().join(format!("c-{}", board.cpu()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let write = |name: &str, text: &str| {
        std::fs::write(dir.join(name), text).map_err(|e| format!("{name}: {e}"))
    };
    let mut sources = vec!["startup.c".to_string(), "main.c".to_string()];
    for (name, float) in [("PaperF64", Float::F64), ("PaperF32", Float::F32)] {
        let c = generate_c_float(design, name, float).map_err(|e| e.to_string())?;
        write(&format!("{}.h", c.prefix), &c.header)?;
        write(&format!("{}.c", c.prefix), &c.source)?;
        sources.push(format!("{}.c", c.prefix));
    }
    write("main.c", MAIN)?;
    write("startup.c", STARTUP)?;
    write("link.ld", LINK)?;
    let elf = work_dir().join(format!("pil-c-{}.elf", board.cpu()));
    let out = Command::new("arm-none-eabi-gcc")
        .current_dir(&dir)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-mthumb"])
        .arg(format!("-mcpu={}", board.cpu()))
        .args(board.gcc_fpu())
        .args(["--specs=rdimon.specs", "-nostartfiles", "-T", "link.ld"])
        .args(&sources)
        .arg("-o")
        .arg(&elf)
        .output()
        .map_err(|e| format!("arm-none-eabi-gcc: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "arm-none-eabi-gcc for {} failed:\n{}",
            board.label(),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(elf)
}
