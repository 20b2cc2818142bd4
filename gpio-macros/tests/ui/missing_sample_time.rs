use gpio_macros::Geso;

#[derive(Geso)]
#[geso(order = 2, bandwidth = 300.0, input_gain = 1.0)]
struct Eso {
    x: [[f64; 4]; 1],
}

fn main() {}
