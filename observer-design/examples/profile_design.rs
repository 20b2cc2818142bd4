//! Profiling aid: the paper design with its ZOH part, `N` times (default 300).
//! `perf record target/release/examples/profile_design 300`.
use observer_design::{Design, DesignSpec};
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300);
    let spec = DesignSpec {
        order: 5,
        axes: 3,
        bandwidth: Some(300.0),
        input_gain: vec![0.125, 0.125, 10.0],
        sample_time: Some(1e-4),
        ..DesignSpec::default()
    };
    let mut acc = 0.0;
    for _ in 0..n {
        acc += Design::new(&spec).unwrap().bound.radius_ultimate;
    }
    println!("{acc:e}");
}
