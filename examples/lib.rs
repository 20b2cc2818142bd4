//! Worked examples of the geso toolkit, each a runnable program:
//!
//! | example | what it shows | run |
//! |---|---|---|
//! | `design_to_codegen` | a design from a spec, its versioned design file, and the generated Rust and C code with its operation count | `cargo run -p geso-examples --example design_to_codegen` |
//! | `user_axis_loop` | a user's own axis from a plant file and a trajectory CSV in closed loop, GESO against PD+FF, from Rust | `cargo run --release -p geso-examples --example user_axis_loop` |
//! | `firmware_loop` | the control loop as firmware writes it: the derived `f32` observer read from a design file, law (10), a fixed-rate loop without allocation | `cargo run --release -p geso-examples --example firmware_loop` |
//!
//! The data of the examples are in `user-axis/`: the plant file `axis.toml`, the trajectory
//! `move.csv`, and the design file `design.json` (written by
//! `geso design -m 5 -n 1 -w 300 -b 0.5 -t 1e-4 -o examples/user-axis/design.json`; the
//! derive refuses it if the numerics change, and the command writes it again).

/// The folder of the examples' data files.
pub fn data_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("user-axis")
}
