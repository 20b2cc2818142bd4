use gpio_macros::Geso;

// every mistake is reported, and the uses in main add no follow-on errors
#[derive(Geso)]
#[geso(order = 2, axes = 0, bandwidth = -5.0, sample_time = 1e-4, input_gain = [1.0, 0.0])]
#[geso(poles = ["-1", "-2", "-3", "-4"], gain = 3)]
struct Eso {
    x: [[f32; 4]; 1],
}

fn main() {
    let mut o = Eso::new([[0.0; 4]; 1]);
    o.correct([1.0]);
    o.predict([0.0]);
    let _ = o.disturbance(0, 0);
}
