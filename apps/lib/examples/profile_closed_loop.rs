//! Profiling aid: one closed-loop run of the paper scenario (for callgrind):
//! `valgrind --tool=callgrind target/release/examples/profile_closed_loop 1.0`.
use geso::closed_loop::{run, ClosedLoopConfig};
fn main() {
    let duration: f64 = std::env::args()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(1.0);
    let cfg = ClosedLoopConfig {
        duration: Some(duration),
        ..ClosedLoopConfig::default()
    };
    let mut n = 0usize;
    let s = run(&cfg, |_| n += 1).expect("runs");
    println!("{n} samples, RMS e_y {:e}", s.y.rms_error);
}
