//! Runs a firmware ELF under `qemu-system-arm` with semihosting, in a working directory
//! where the firmware finds its input and writes its output, with a time limit.

use super::Board;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What a run printed.
#[derive(Clone, Debug)]
pub struct Run {
    /// semihosting output
    pub stdout: String,
    /// wall-clock time of the run
    pub seconds: f64,
}

/// Runs `elf` on `board` in `dir`; `extra` are more QEMU arguments (tracing). An error if
/// QEMU cannot start, exits with a non-zero status (the firmware reports failures that way)
/// or runs past `limit`.
pub fn run(
    board: Board,
    elf: &Path,
    dir: &Path,
    extra: &[&str],
    limit: Duration,
) -> Result<Run, String> {
    let start = Instant::now();
    let mut child = Command::new("qemu-system-arm")
        .args(["-cpu", board.cpu(), "-machine", board.machine()])
        .args(["-nographic", "-monitor", "none", "-serial", "none"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .args(extra)
        .arg("-kernel")
        .arg(elf)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("qemu-system-arm: {e}"))?;
    // drain the pipes while waiting, so a chatty run cannot block on a full pipe
    let mut out_pipe = child.stdout.take().expect("piped");
    let mut err_pipe = child.stderr.take().expect("piped");
    let out_reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out_pipe, &mut s).map(|_| s)
    });
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err_pipe, &mut s).map(|_| s)
    });
    let status = loop {
        if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
            break status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!(
                "{} on {} ran past {} s and was stopped",
                elf.display(),
                board.label(),
                limit.as_secs()
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = out_reader
        .join()
        .ok()
        .and_then(Result::ok)
        .unwrap_or_default();
    let stderr = err_reader
        .join()
        .ok()
        .and_then(Result::ok)
        .unwrap_or_default();
    if !status.success() {
        return Err(format!(
            "{} on {} failed ({status}): {}{}",
            elf.display(),
            board.label(),
            stdout.trim(),
            stderr.trim()
        ));
    }
    Ok(Run {
        stdout,
        seconds: start.elapsed().as_secs_f64(),
    })
}
