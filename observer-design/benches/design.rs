//! Criterion benchmarks of the design crate.
//!
//! * `design/paper`: the full paper-sized design (m = 5, 3 axes, w_o = 300 rad/s): gains,
//!   block Lyapunov solve, bound (9), exact worst cases; and the same with the ZOH design
//!   at T = 100 us (Stein solve, discrete worst cases).
//! * `lyapunov/n`: the dense Bartels-Stewart solve of `A^T P + P A = -Q` for random stable
//!   `A` of size 21, 100 and 400 (balancing, Schur, triangular solve, residual).
//!
//! Run: `cargo bench -p observer-design --bench design`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use faer::Mat;
use observer_design::lyapunov::solve_continuous;
use observer_design::{Design, DesignSpec};
use std::hint::black_box;

fn paper_spec(sample_time: Option<f64>) -> DesignSpec {
    DesignSpec {
        sample_time,
        ..DesignSpec::paper()
    }
}

/// A random stable matrix `-(I + G G^T / n) + S`, `S` skew: eigenvalues in the left half plane.
fn random_stable(n: usize, seed: u64) -> Mat<f64> {
    let mut rng = observer_design::placement::Random::seeded(seed);
    let g = Mat::from_fn(n, n, |_, _| rng.normal());
    let s = Mat::from_fn(n, n, |_, _| rng.normal());
    let gg = &g * g.transpose() * (1.0 / n as f64);
    Mat::from_fn(n, n, |i, j| {
        -(if i == j { 1.0 } else { 0.0 }) - gg[(i, j)] + 0.5 * (s[(i, j)] - s[(j, i)])
    })
}

fn bench_design(c: &mut Criterion) {
    let mut group = c.benchmark_group("design");
    let cont = paper_spec(None);
    group.bench_function("paper_continuous", |b| {
        b.iter(|| Design::new(black_box(&cont)).unwrap())
    });
    let disc = paper_spec(Some(1e-4));
    group.bench_function("paper_with_zoh", |b| {
        b.iter(|| Design::new(black_box(&disc)).unwrap())
    });
    group.finish();
}

fn bench_lyapunov(c: &mut Criterion) {
    let mut group = c.benchmark_group("lyapunov");
    group.sample_size(10);
    for &n in &[21usize, 100, 400] {
        let a = random_stable(n, 42);
        let q = Mat::<f64>::identity(n, n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| solve_continuous(black_box(a.as_ref()), black_box(q.as_ref())).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench_design, bench_lyapunov);
criterion_main!(benches);
