use gpio_macros::Geso;

// m + 2 = 7 states per axis, not 6
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4, input_gain = 0.125)]
struct Short {
    x: [[f64; 6]; 3],
}

// not a fixed-size array of floats
#[derive(Geso)]
#[geso(order = 1, bandwidth = 300.0, sample_time = 1e-4, input_gain = 1.0)]
struct Dynamic {
    x: Vec<f64>,
}

fn main() {}
