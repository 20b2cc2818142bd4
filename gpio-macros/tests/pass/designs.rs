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

fn main() {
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
