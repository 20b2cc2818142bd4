use gpio_macros::Geso;

#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwith = 300.0, sample_time = 1e-4, input_gain = 0.125)]
struct StageObserver {
    x: [[f64; 7]; 3],
}

fn main() {}
