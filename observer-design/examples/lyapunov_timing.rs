//! Median wall-clock time of the dense Lyapunov solve for n = 21, 100, 400, on the same
//! random stable matrices as `scripts/scipy_lyapunov.py` builds (same formula; the random
//! numbers differ, the spectra are alike). Used by `scripts/compare-lyapunov.sh`.
//!
//! Run: `cargo run --release -p observer-design --example lyapunov_timing`

use faer::Mat;
use observer_design::lyapunov::solve_continuous;
use observer_design::placement::SplitMix;
use std::time::{Duration, Instant};

fn main() {
    for &n in &[21usize, 100, 400] {
        let mut rng = SplitMix(42);
        let g = Mat::from_fn(n, n, |_, _| rng.normal());
        let s = Mat::from_fn(n, n, |_, _| rng.normal());
        let gg = &g * g.transpose() * (1.0 / n as f64);
        let a = Mat::from_fn(n, n, |i, j| {
            -(if i == j { 1.0 } else { 0.0 }) - gg[(i, j)] + 0.5 * (s[(i, j)] - s[(j, i)])
        });
        let q = Mat::<f64>::identity(n, n);
        let mut times = Vec::new();
        let start = Instant::now();
        let mut residual = 0.0;
        while times.len() < 5 || (start.elapsed() < Duration::from_secs(3) && times.len() < 2000) {
            let t = Instant::now();
            let sol = solve_continuous(a.as_ref(), q.as_ref()).expect("stable matrix");
            times.push(t.elapsed().as_secs_f64());
            residual = sol.residual;
        }
        times.sort_by(f64::total_cmp);
        println!("{n} {:.4} {:.2e}", times[times.len() / 2] * 1e3, residual);
    }
}
