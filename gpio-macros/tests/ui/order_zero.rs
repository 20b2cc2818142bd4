use gpio_macros::Geso;

#[derive(Geso)]
#[geso(order = 0, bandwidth = 300.0, sample_time = 1e-4, input_gain = 1.0)]
struct Eso {
    x: [[f64; 2]; 1],
}

fn main() {}
