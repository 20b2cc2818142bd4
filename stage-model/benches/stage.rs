//! Speed of the full stage model (every default disturbance on, current lag included).
//!
//! * `stage/sample_10khz_1_substeps`: one 100 us controller sample with the closed loop's
//!   default single RK4 substep (4 right-hand sides): sensor, a PD force
//!   ([`stage_model::drive::PdDrive`], which keeps the mover near its working point), the
//!   commutation law and the substep. Simulated seconds per wall-clock second = 1e-4 s /
//!   (time per sample);
//! * `stage/sample_10khz_2_substeps`, `..._4_substeps`: the same with 2 and 4 substeps;
//! * `stage/command`: the commutation law alone (allocation, current references);
//! * `stage/advance_4_substeps`: the four RK4 substeps alone;
//! * `stage/rhs`: one evaluation of the readable reference right-hand side;
//! * `stage/rhs_fast`: one evaluation of the straight-line one the integrator uses.
//!
//! Run: `cargo bench -p stage-model --bench stage`.

use criterion::{criterion_group, criterion_main, Criterion};
use stage_model::drive::PdDrive;
use stage_model::params::StageParams;
use stage_model::stage::Stage;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("stage");
    let mut stage = Stage::new(StageParams::default()).expect("default parameters");
    stage.set_motion([0.01, -0.02, 1e-4], [0.0; 3]);
    let drive = PdDrive::new(&stage);
    for substeps in [1, 2, 4] {
        group.bench_function(format!("sample_10khz_{substeps}_substeps"), |b| {
            b.iter(|| {
                drive
                    .step(&mut stage, black_box(1e-4), substeps)
                    .expect("allocation")
            })
        });
    }
    let mut k = 0u64;
    group.bench_function("command", |b| {
        b.iter(|| {
            k += 1;
            let f = (k as f64 * 1e-3).sin();
            stage
                .command(
                    black_box([5.0 * f, -3.0 * f, 0.01 * f]),
                    [0.01, -0.02, 1e-4],
                )
                .expect("allocation")
        })
    });
    // from the same state every time (a free-running stage would speed up without bound)
    stage.set_motion([0.01, -0.02, 1e-4], [0.1, 0.05, 0.0]);
    let (x0, t0) = (*stage.state(), stage.time());
    group.bench_function("advance_4_substeps", |b| {
        b.iter(|| {
            stage.set_state(x0, t0);
            stage.advance(black_box(1e-4), 4)
        })
    });
    stage.set_state(x0, t0);
    stage.advance(1e-4, 4);
    let x = *stage.state();
    group.bench_function("rhs", |b| {
        b.iter(|| stage.rhs(black_box(0.1), black_box(&x)))
    });
    group.bench_function("rhs_fast", |b| {
        b.iter(|| stage.rhs_fast(black_box(0.1), black_box(&x)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
