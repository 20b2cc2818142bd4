//! Speed of the full closed loop (stage model with every default disturbance, commutation
//! law, discrete GESO m = 5, law (10) with interval compensation) at 10 kHz with the default
//! 2 RK4 substeps.
//!
//! `closed_loop/paper_1s`: 1 simulated second (10 000 samples, plus the observer gains at
//! start-up) of the paper scenario; simulated seconds per wall-clock second = 1 s / (reported
//! time).
//!
//! Run: `cargo bench -p geso-lib --bench closed_loop`.

use criterion::{criterion_group, criterion_main, Criterion};
use geso::closed_loop::{run, ClosedLoopConfig};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let cfg = ClosedLoopConfig {
        duration: Some(1.0),
        ..ClosedLoopConfig::default()
    };
    let mut group = c.benchmark_group("closed_loop");
    group.sample_size(10);
    group.bench_function("paper_1s", |b| {
        b.iter(|| {
            run(black_box(&cfg), |s| {
                black_box(s);
            })
            .expect("runs")
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
