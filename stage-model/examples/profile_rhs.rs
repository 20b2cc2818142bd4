//! Profiling aid: runs `N` controller samples of the full model at the default single RK4
//! substep, held near its working point by [`stage_model::drive::PdDrive`] (for callgrind:
//! `valgrind --tool=callgrind target/release/examples/profile_rhs 20000`).
use stage_model::{drive::PdDrive, params::StageParams, stage::Stage};
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let mut s = Stage::new(StageParams::default()).expect("defaults");
    s.set_motion([0.01, -0.02, 1e-4], [0.0; 3]);
    let drive = PdDrive::new(&s);
    for _ in 0..n {
        drive.step(&mut s, 1e-4, 1).expect("allocation");
    }
    println!("{:?}", s.pose());
}
