use gpio_macros::Geso;

/// Explicit per-axis poles, a tuple struct, f32.
#[derive(Geso)]
#[geso(order = 2, axes = 2, sample_time = 1e-3, input_gain = [2.0, 0.5],
       poles = [["-40", "-30+10i", "-30-10i", "-50"], ["-60", "-60", "-60", "-60"]])]
struct TwoAxes([[f32; 4]; 2]);

/// One axis, integer literals accepted for numbers.
#[derive(Geso)]
#[geso(order = 1, bandwidth = 100, sample_time = 1e-3, input_gain = 1, kappa = 2)]
struct Eso {
    state: [[f64; 3]; 1],
}

/// Fused multiply-adds (`mul_add`, std).
#[derive(Geso)]
#[geso(order = 2, bandwidth = 100.0, sample_time = 1e-3, input_gain = 1.0, fma = true)]
struct Fused {
    x: [[f32; 4]; 1],
}

/// Constant expressions of literals.
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 2.0 * 150.0, sample_time = 1.0 / 10_000.0,
       input_gain = [1.0 / 8.0, 1.0 / 8.0, -(-10.0)])]
struct Expressions {
    x: [[f64; 7]; 3],
}

fn main() {
    assert_eq!(Expressions::INPUT_GAIN, [0.125, 0.125, 10.0]);
    assert_eq!(Expressions::SAMPLE_TIME, 1e-4);
    let _ = Expressions::new([[0.0; 7]; 3]);
    let mut f = Fused::new([[0.0; 4]]);
    f.correct([1.0]);
    f.predict([0.5]);
    assert!(f.position(0).unwrap() > 0.0);
    let mut a = TwoAxes::new([[0.0; 4]; 2]);
    a.correct([1.0, 2.0]);
    a.predict([0.0, 0.0]);
    a.reinit_bumpless([1.0, 2.0]);
    assert_eq!(TwoAxes::AXES, 2);
    let mut e = Eso::new([[0.0; 3]]);
    e.correct([1.0]);
    e.predict([0.0]);
    assert!(e.position(0).unwrap() > 0.0 && e.estimate(0).map(|x| x[0]) == e.position(0));
    assert_eq!(Eso::ORDER, 1);
}
