use gpio_macros::Geso;

#[derive(Geso)]
#[geso(order = 1, bandwidth = 100.0, sample_time = 1e-3, input_gain = 1.0, fma = 1)]
struct Eso {
    x: [[f64; 3]; 1],
}

fn main() {}
