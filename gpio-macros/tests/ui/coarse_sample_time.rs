// w_o T = 3 is accepted (up to 10) with a warning at `sample_time`; denied here to pin it.
#![deny(deprecated)]
use gpio_macros::Geso;

#[derive(Geso)]
#[geso(order = 2, axes = 1, bandwidth = 300.0, sample_time = 1e-2, input_gain = 1.0)]
struct Coarse {
    x: [[f64; 4]; 1],
}

fn main() {}
