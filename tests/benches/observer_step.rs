//! One observer step (`correct` + `predict`) of the paper's design (m = 5, 3 axes), in one
//! run: the generated code of `#[derive(Geso)]`, dense dynamic nalgebra matrices, and generic
//! fixed-size nalgebra matrices (see `tests::observer_step`). Each iteration runs 1000 steps
//! with changing inputs so that the state carries a dependency from step to step; divide the
//! reported time by 1000 for one step.
//!
//! Run: `cargo bench -p tests --bench observer_step`; instruction counts:
//! `scripts/callgrind-observer.sh`. `generated_fma` (`fma = true`) needs the target's FMA:
//! `RUSTFLAGS="-C target-feature=+fma" cargo bench -p tests --bench observer_step
//! --target-dir target/fma` (without it each `mul_add` is a call of libm's `fma`).

use criterion::{criterion_group, criterion_main, Criterion};
use observer_design::Design;
use std::hint::black_box;
use tests::observer_step::{
    inputs, paper_spec, DenseAllocating, DenseDynamic, DenseFaer, Generated, GeneratedFma,
    GenericFixed, Step,
};

const STEPS: usize = 1000;

fn run(o: &mut impl Step) {
    for k in 0..STEPS {
        let (y, u) = inputs(k);
        o.step(black_box(y), black_box(u));
    }
    black_box(o.state());
}

fn bench(c: &mut Criterion) {
    let design = Design::new(&paper_spec()).expect("the paper design");
    let mut group = c.benchmark_group("observer_step_x1000");
    let mut generated = Generated::new([[0.0; 7]; 3]);
    group.bench_function("generated", |b| b.iter(|| run(&mut generated)));
    let mut fused = GeneratedFma::new([[0.0; 7]; 3]);
    group.bench_function("generated_fma", |b| b.iter(|| run(&mut fused)));
    let mut fixed = GenericFixed::<7, 3>::new(&design);
    group.bench_function("nalgebra_smatrix", |b| b.iter(|| run(&mut fixed)));
    let mut dense = DenseDynamic::new(&design);
    group.bench_function("nalgebra_dmatrix", |b| b.iter(|| run(&mut dense)));
    let mut faer_dense = DenseFaer::new(&design);
    group.bench_function("faer_dense", |b| b.iter(|| run(&mut faer_dense)));
    let mut allocating = DenseAllocating::new(&design);
    group.bench_function("nalgebra_dmatrix_alloc", |b| {
        b.iter(|| run(&mut allocating))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
