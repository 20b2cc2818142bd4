//! Profiling aid: the paper design with its ZOH part, `N` times (default 300).
//! `perf record target/release/examples/profile_design 300`.
use observer_design::{Design, DesignSpec};
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300);
    let spec = DesignSpec::paper();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += Design::new(&spec).unwrap().bound.radius_ultimate;
    }
    println!("{acc:e}");
}
