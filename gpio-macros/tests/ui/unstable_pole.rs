use gpio_macros::Geso;

#[derive(Geso)]
#[geso(order = 1, poles = ["-300", "250", "-200"], sample_time = 1e-4, input_gain = 1.0)]
struct Eso {
    x: [[f64; 3]; 1],
}

fn main() {}
