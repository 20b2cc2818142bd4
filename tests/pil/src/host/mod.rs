//! The host side of the PIL check: the tools it needs, the two boards, the firmware build,
//! QEMU runs ([`qemu`]), the recorded input and the parsed output ([`record`]), the
//! comparison with the host ([`compare`]), the generated C in the same kind of harness
//! ([`c_harness`]) and the cost table ([`cost`]).
//!
//! Every function returns a one-line `Err` naming what is missing or what failed; a missing
//! tool is an error, never a skip.

pub mod c_harness;
pub mod compare;
pub mod cost;
pub mod qemu;
pub mod record;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The Rust target of both boards.
pub const TARGET: &str = "thumbv7em-none-eabihf";

/// An emulated MPS2 board.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Board {
    /// AN386: Cortex-M4 with the single-precision FPU (FPv4-SP)
    M4f,
    /// AN500: Cortex-M7 with the double-precision FPU (FPv5-D16)
    M7,
}

impl Board {
    /// Both boards.
    pub const ALL: [Board; 2] = [Board::M4f, Board::M7];

    /// QEMU's `-machine`.
    pub fn machine(self) -> &'static str {
        match self {
            Board::M4f => "mps2-an386",
            Board::M7 => "mps2-an500",
        }
    }

    /// QEMU's `-cpu`, rustc's `target-cpu` and gcc's `-mcpu`.
    pub fn cpu(self) -> &'static str {
        match self {
            Board::M4f => "cortex-m4",
            Board::M7 => "cortex-m7",
        }
    }

    /// For tables and messages.
    pub fn label(self) -> &'static str {
        match self {
            Board::M4f => "Cortex-M4F (mps2-an386)",
            Board::M7 => "Cortex-M7 (mps2-an500)",
        }
    }

    /// gcc's FPU flags (hard-float ABI).
    pub fn gcc_fpu(self) -> [&'static str; 2] {
        match self {
            Board::M4f => ["-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
            Board::M7 => ["-mfpu=fpv5-d16", "-mfloat-abi=hard"],
        }
    }

    /// The clock the cost table budgets for (Hz): a 168 MHz STM32F4-class part, a 400 MHz
    /// STM32H7-class part.
    pub fn clock(self) -> f64 {
        match self {
            Board::M4f => 168e6,
            Board::M7 => 400e6,
        }
    }
}

/// The workspace root (two levels above this crate).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Where the PIL builds and runs keep their files: `target/pil` of the workspace, a target
/// directory of its own (the firmware build runs while `cargo test` holds `target`).
pub fn work_dir() -> PathBuf {
    workspace_root().join("target/pil")
}

/// Checks that `tool` runs (`tool --version`); the error says how to install it.
pub fn require(tool: &str, install: &str) -> Result<(), String> {
    match Command::new(tool).arg("--version").output() {
        Ok(o) if o.status.success() => Ok(()),
        _ => Err(format!(
            "{tool} is needed for the processor-in-the-loop check and does not run: {install} (.ci/run does)"
        )),
    }
}

/// Checks every tool the PIL check needs: QEMU, the ARM cross toolchain with newlib, and
/// the Rust target.
pub fn require_all() -> Result<(), String> {
    require(
        "qemu-system-arm",
        "install it with `apt-get install qemu-system-arm`",
    )?;
    require(
        "arm-none-eabi-gcc",
        "install it with `apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi`",
    )?;
    require(
        "arm-none-eabi-objdump",
        "install it with `apt-get install binutils-arm-none-eabi`",
    )?;
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let libdir = Command::new(&rustc)
        .args(["--print", "target-libdir", "--target", TARGET])
        .output()
        .map_err(|e| format!("{rustc}: {e}"))?;
    let dir = PathBuf::from(String::from_utf8_lossy(&libdir.stdout).trim());
    let has_core = std::fs::read_dir(&dir).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with("libcore-"))
    });
    if !has_core {
        return Err(format!(
            "the Rust target {TARGET} is not installed: `rustup target add {TARGET}` (.ci/run does)"
        ));
    }
    let newlib = Command::new("arm-none-eabi-gcc")
        .args(["--specs=rdimon.specs", "-print-file-name=librdimon.a"])
        .output()
        .map_err(|e| format!("arm-none-eabi-gcc: {e}"))?;
    if !Path::new(String::from_utf8_lossy(&newlib.stdout).trim()).is_absolute() {
        return Err("newlib's semihosting library librdimon.a is missing: `apt-get install libnewlib-arm-none-eabi` (.ci/run does)".into());
    }
    Ok(())
}

/// Builds the firmware (`cargo build --release --bin pil --target thumbv7em-none-eabihf`)
/// with `rustc -C target-cpu=<cpu>` (`None`: the target's default, a generic ARMv7E-M with
/// FPv4-SP) and copies the ELF to `target/pil/pil-<tag>.elf`.
pub fn build_firmware(cpu: Option<&str>, tag: &str) -> Result<PathBuf, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let dir = work_dir();
    let flags = cpu.map(|c| format!("-Ctarget-cpu={c}")).unwrap_or_default();
    let out = Command::new(&cargo)
        .current_dir(workspace_root())
        .args([
            "build",
            "--release",
            "-p",
            "pil",
            "--bin",
            "pil",
            "--target",
            TARGET,
        ])
        .arg("--target-dir")
        .arg(&dir)
        .env("CARGO_ENCODED_RUSTFLAGS", &flags)
        .env_remove("RUSTFLAGS")
        .output()
        .map_err(|e| format!("{cargo}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "building the firmware ({flags}) failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let elf = dir.join(format!("pil-{tag}.elf"));
    std::fs::copy(dir.join(TARGET).join("release/pil"), &elf)
        .map_err(|e| format!("{}: {e}", elf.display()))?;
    Ok(elf)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_missing_tool_is_an_error_naming_it() {
        let e =
            super::require("geso-no-such-tool", "install it with `apt-get install x`").unwrap_err();
        assert!(
            e.starts_with("geso-no-such-tool is needed") && e.contains("apt-get install x"),
            "{e}"
        );
    }
}
