//! Profiling aid: runs `N` controller samples of the full model (for callgrind).
use stage_model::{params::StageParams, stage::Stage};
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let mut s = Stage::new(StageParams::default()).expect("defaults");
    s.set_motion([0.01, -0.02, 1e-4], [0.1, 0.05, 0.0]);
    for k in 0..n {
        let f = (k as f64 * 1e-3).sin();
        let q = s.measure();
        s.command([5.0 * f, -3.0 * f, 0.01 * f], q)
            .expect("allocation");
        s.advance(1e-4, 2);
    }
    println!("{:?}", s.pose());
}
