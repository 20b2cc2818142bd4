//! The real Schur step of the Lyapunov solver against nalgebra's Schur (the one it used
//! before), and the whole dense solve, at n = 400 on the matrices of `lyapunov_timing`: the
//! best of 15 alternating runs each (ms). Used by the "Against LAPACK" paragraph of docs/results.md.
//!
//! Run: `cargo run --release -p observer-design --example schur_timing`

#[path = "common/stable_matrix.rs"]
mod stable_matrix;

use faer::Mat;
use observer_design::lyapunov::solve_continuous;
use observer_design::schur::RealSchur;
use stable_matrix::stable_matrix;
use std::time::Instant;

fn main() {
    let n = 400;
    let a = stable_matrix(n);
    let q = Mat::<f64>::identity(n, n);
    let best = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        f();
        t.elapsed().as_secs_f64() * 1e3
    };
    let (mut ours, mut theirs, mut whole) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for _ in 0..15 {
        ours = ours.min(best(&mut || {
            std::hint::black_box(RealSchur::new(a.as_ref()).expect("converges"));
        }));
        let m = nalgebra::DMatrix::from_fn(n, n, |i, j| a[(i, j)]);
        theirs = theirs.min(best(&mut || {
            std::hint::black_box(nalgebra::linalg::Schur::try_new(
                m.clone(),
                f64::EPSILON,
                100 * n,
            ));
        }));
        whole = whole.min(best(&mut || {
            std::hint::black_box(solve_continuous(a.as_ref(), q.as_ref()).expect("stable"));
        }));
    }
    println!("n = {n}: Schur (faer Hessenberg + multishift QR) {ours:.1} ms, nalgebra Schur {theirs:.1} ms, whole Lyapunov solve {whole:.1} ms");
}
