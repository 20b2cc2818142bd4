//! Median wall-clock time of the dense Lyapunov solve for n = 21, 100, 400, on the same
//! random stable matrices as `scripts/scipy_lyapunov.py` builds (same formula; the random
//! numbers differ, the spectra are alike). Used by `scripts/compare-lyapunov.sh`.
//!
//! Run: `cargo run --release -p observer-design --example lyapunov_timing`

#[path = "common/stable_matrix.rs"]
mod stable_matrix;

use faer::Mat;
use observer_design::lyapunov::solve_continuous;
use stable_matrix::stable_matrix;
use std::time::{Duration, Instant};

fn main() {
    for &n in &[21usize, 100, 400] {
        let a = stable_matrix(n);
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
