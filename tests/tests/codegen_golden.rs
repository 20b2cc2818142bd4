//! The generated observer code: golden files (glam/wrenfold style, explicit update command)
//! and equality with the runtime observer of observer-design.

#[allow(dead_code, missing_docs)]
mod paper {
    include!("../golden/paper_m5.rs");
}
#[allow(dead_code, missing_docs)]
mod eso {
    include!("../golden/eso_m1.rs");
}

use observer_design::Design;
use tests::{golden_designs, golden_source, Rng};

#[test]
fn golden_files_are_current() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for (file, name, spec) in golden_designs() {
        let on_disk = std::fs::read_to_string(root.join(file)).unwrap();
        assert!(
            on_disk == golden_source(&spec, name),
            "tests/{file} is out of date: run `cargo run -p tests --example update_golden` and review the diff"
        );
    }
}

#[test]
fn generated_code_equals_the_runtime_observer() {
    let (_, _, spec) = golden_designs().remove(0);
    let design = Design::new(&spec).unwrap();
    let mut runtime = design.observer().unwrap();
    let mut generated = paper::PaperObserver::new([[0.0; 7]; 3]);
    assert_eq!(paper::PaperObserver::AXES, 3);
    assert_eq!(paper::PaperObserver::ORDER, 5);
    let mut rng = Rng(99);
    // error relative to each component's largest magnitude over the run
    let mut scale = [[0.0_f64; 7]; 3];
    let mut diff = [[0.0_f64; 7]; 3];
    for k in 0..100_000 {
        let t = k as f64 * 1e-4;
        let y: [f64; 3] =
            std::array::from_fn(|a| 1e-3 * (t * (a + 1) as f64).sin() + 1e-8 * rng.normal());
        let u: [f64; 3] = std::array::from_fn(|_| rng.normal());
        runtime.correct(&y).unwrap();
        generated.correct(y);
        runtime.predict(&u).unwrap();
        generated.predict(u);
        for a in 0..3 {
            for i in 0..7 {
                let r = runtime.state()[a * 7 + i];
                let g = generated.x[a][i];
                scale[a][i] = scale[a][i].max(r.abs());
                diff[a][i] = diff[a][i].max((r - g).abs());
            }
        }
    }
    let worst = (0..3)
        .flat_map(|a| (0..7).map(move |i| (a, i)))
        .map(|(a, i)| diff[a][i] / scale[a][i])
        .fold(0.0, f64::max);
    println!("generated vs runtime, largest relative difference over 1e5 steps: {worst:e}");
    assert!(worst <= 1e-12, "largest relative difference {worst:e}");
    assert_eq!(generated.velocity(1), runtime.velocity(1));
    // the small design too
    let (_, _, spec) = golden_designs().remove(1);
    let mut runtime = Design::new(&spec).unwrap().observer().unwrap();
    let mut small = eso::Eso::new([[0.0; 3]; 1]);
    for k in 0..1000 {
        let y = [(k as f64 * 1e-3).cos()];
        runtime.correct(&y).unwrap();
        small.correct(y);
        runtime.predict(&[0.5]).unwrap();
        small.predict([0.5]);
    }
    assert!(
        (small.disturbance(0, 0) - runtime.disturbance(0, 0)).abs()
            <= 1e-12 * runtime.disturbance(0, 0).abs().max(1.0)
    );
}
