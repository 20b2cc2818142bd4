//! One module per `geso` command: its arguments (clap) and its `run`.

pub mod analyze;
pub mod bound;
pub mod codegen;
pub mod design;
pub mod identify;
pub mod identify_trace;
pub mod place;
pub mod simulate;
pub mod sweep;
pub mod tune;
