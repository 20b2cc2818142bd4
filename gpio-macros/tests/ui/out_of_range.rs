use gpio_macros::Geso;

// the bandwidth and the sample time are inside their ranges, but alpha T = 1e-10 is below
// the 1e-9 the discrete worst cases allow: reported at `sample_time`
#[derive(Geso)]
#[geso(order = 2, bandwidth = 1e-3, sample_time = 1e-7, input_gain = 1.0)]
struct Eso {
    x: [[f64; 4]; 1],
}

#[derive(Geso)]
#[geso(order = 13, bandwidth = 300.0, sample_time = 1e-4, input_gain = 1.0)]
struct TooHigh {
    x: [[f64; 15]; 1],
}

// w_o T = 3000: the discrete poles e^(-w_o T) underflow towards 0 (max |s| T must be <= 10)
#[derive(Geso)]
#[geso(order = 1, bandwidth = 3e5, sample_time = 1e-2, input_gain = 1.0)]
struct SampledTooSlowly {
    x: [[f64; 3]; 1],
}

fn main() {}
