//! timing probe
use observer_design::*;
use std::time::Instant;
fn main() {
    let l = placement::chain_gains(&PoleSet::bandwidth(7, 1.0).unwrap());
    let a = model::axis_error_matrix(&l);
    let mut b = vec![0.0; 7];
    b[6] = 1.0;
    let t = Instant::now();
    for _ in 0..10 {
        l1::impulse_l1(a.as_ref(), &b).unwrap();
    }
    println!("l1 per axis: {:?}", t.elapsed() / 10);
    let n = 400;
    let mut rng = placement::SplitMix(1);
    let g = faer::Mat::from_fn(n, n, |_, _| rng.normal());
    let s = faer::Mat::from_fn(n, n, |_, _| rng.normal());
    let gg = &g * g.transpose() * (1.0 / n as f64);
    let a = faer::Mat::from_fn(n, n, |i, j| {
        -(if i == j { 1.0 } else { 0.0 }) - gg[(i, j)] + 0.5 * (s[(i, j)] - s[(j, i)])
    });
    let t = Instant::now();
    let sc = schur::RealSchur::new(a.as_ref()).unwrap();
    println!("schur 400: {:?}", t.elapsed());
    let t = Instant::now();
    let _ =
        lyapunov::solve_continuous(a.as_ref(), faer::Mat::<f64>::identity(n, n).as_ref()).unwrap();
    println!(
        "lyap 400 total: {:?}  blocks {}",
        t.elapsed(),
        sc.blocks.len()
    );
}
