use gpio_macros::Geso;

// the bandwidth is inside its range, but at this sample time the discrete worst cases
// would sum about 1 / (alpha T) = 1e4 samples: reported at `sample_time`
#[derive(Geso)]
#[geso(order = 2, bandwidth = 1.0, sample_time = 1e-4, input_gain = 1.0)]
struct Eso {
    x: [[f64; 4]; 1],
}

#[derive(Geso)]
#[geso(order = 13, bandwidth = 300.0, sample_time = 1e-4, input_gain = 1.0)]
struct TooHigh {
    x: [[f64; 15]; 1],
}

fn main() {}
