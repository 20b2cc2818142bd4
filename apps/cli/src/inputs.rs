//! The user's input files every command reads the same way: the plant file and the
//! trajectory file, checked (a regular file, within its size) and parsed, errors naming the
//! flag and the file (exit 2).

use crate::Failure;
use geso::plant::single_axis::SingleAxis;
use stage_model::tabulated::Tabulated;
use std::path::Path;

/// The largest trajectory file (bytes): about 1e6 rows of seven numbers.
pub const MAX_TRAJECTORY_BYTES: u64 = 64 << 20;

/// The plant file at `path` (see `geso::plant::single_axis`), read and validated.
pub fn read_plant(path: &Path, flag: &str) -> Result<SingleAxis, Failure> {
    crate::output::check_input(path, flag)?;
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::usage(format!("{flag} {}: {e}", path.display())))?;
    SingleAxis::from_toml(&text)
        .map_err(|e| Failure::usage(format!("{flag} {}: {e}", path.display())))
}

/// The trajectory file at `path` for axes named `names` (see `geso::trajectory_file`).
pub fn read_trajectory(path: &Path, flag: &str, names: &[String]) -> Result<Tabulated, Failure> {
    crate::output::check_input_sized(path, flag, MAX_TRAJECTORY_BYTES)?;
    let file = std::fs::File::open(path)
        .map_err(|e| Failure::usage(format!("{flag} {}: {e}", path.display())))?;
    geso::trajectory_file::parse(std::io::BufReader::new(file), names)
        .map_err(|e| Failure::usage(format!("{flag} {}: {e}", path.display())))
}
