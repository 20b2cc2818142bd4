//! One design file from design to firmware: the derive reads the file `geso design -o`
//! writes (`#[geso(design = "...")]`, relative to this crate's `Cargo.toml`), and the code it
//! generates is the code of the same design given as keys.
//!
//! The files in `tests/data` were written with
//! `geso design -t 1e-4 -o tests/data/paper_design.json` and
//! `geso design -m 2 -n 1 --poles "-100,-120+30i,-120-30i,-150" -b 2.5 -t 1e-3 -o
//! tests/data/eso_m2_poles.toml`; the derive refuses a file whose gains are no longer its
//! spec's design (after a change of the numerics: write them again with those commands).

use gpio_macros::Geso;

#[derive(Geso)]
#[geso(design = "data/paper_design.json")]
struct FromJson {
    x: [[f64; 7]; 3],
}

#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
struct FromKeys {
    x: [[f64; 7]; 3],
}

#[derive(Geso)]
#[geso(design = "data/paper_design.json", fma = true)]
struct FromJsonF32 {
    x: [[f32; 7]; 3],
}

#[derive(Geso)]
#[geso(design = "data/eso_m2_poles.toml")]
struct FromToml([[f64; 4]; 1]);

#[derive(Geso)]
#[geso(order = 2, poles = ["-100", "-120+30i", "-120-30i", "-150"], input_gain = 2.5,
       sample_time = 1e-3)]
struct FromTomlKeys([[f64; 4]; 1]);

/// The design file `geso tune --plant lm.toml --trajectory move.csv --sample-time 5e-4 -o
/// design.json` wrote in `examples/linear-motor` (it carries the law and the plant's name
/// beside the observer).
#[derive(Geso)]
#[geso(design = "../examples/linear-motor/design.json")]
struct LinearMotor([[f64; 3]; 1]);

#[derive(Geso)]
#[geso(
    order = 1,
    bandwidth = 255.68371817041543,
    input_gain = 0.4,
    sample_time = 5e-4
)]
struct LinearMotorKeys([[f64; 3]; 1]);

#[test]
fn the_derive_reads_the_design_file_tune_writes() {
    assert_eq!(LinearMotor::GAINS, LinearMotorKeys::GAINS);
    assert_eq!(LinearMotor::INPUT_GAIN, [0.4]);
    assert_eq!(LinearMotor::SAMPLE_TIME, 5e-4);
    let (mut a, mut b) = (
        LinearMotor::new([[0.0; 3]]),
        LinearMotorKeys::new([[0.0; 3]]),
    );
    for k in 0..200 {
        let y = [1e-3 * (k as f64 * 1e-2).sin()];
        a.correct(y);
        b.correct(y);
        a.predict([0.3]);
        b.predict([0.3]);
    }
    assert_eq!(a.0, b.0);
}

#[test]
fn the_derive_from_a_design_file_is_the_derive_from_its_keys() {
    assert_eq!(FromJson::GAINS, FromKeys::GAINS);
    assert_eq!(FromJson::INPUT_GAIN, FromKeys::INPUT_GAIN);
    assert_eq!(FromJson::SAMPLE_TIME, FromKeys::SAMPLE_TIME);
    assert_eq!(FromToml::GAINS, FromTomlKeys::GAINS);
    assert_eq!(FromToml::INPUT_GAIN, [2.5]);
    // the same steps, bit for bit
    let (mut a, mut b) = (FromJson::new([[0.0; 7]; 3]), FromKeys::new([[0.0; 7]; 3]));
    let (mut c, mut d) = (FromToml::new([[0.0; 4]]), FromTomlKeys::new([[0.0; 4]]));
    for k in 0..500 {
        let y = [1e-3 * (k as f64 * 1e-2).sin(); 3];
        a.correct(y);
        b.correct(y);
        a.predict([0.5; 3]);
        b.predict([0.5; 3]);
        c.correct([y[0]]);
        d.correct([y[0]]);
        c.predict([0.1]);
        d.predict([0.1]);
    }
    assert_eq!(a.x, b.x);
    assert_eq!(c.0, d.0);
    let mut f = FromJsonF32::new([[0.0; 7]; 3]);
    f.correct([1e-3; 3]);
    assert!(f.position(0).unwrap() > 0.0);
}
