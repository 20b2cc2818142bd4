use gpio_macros::Geso;

const TS: f64 = 1e-4;

// a derive cannot read `TS`: the error is at `TS`, and `sample_time` is not also "missing"
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = TS, input_gain = 1.0 / 8.0)]
struct StageObserver {
    x: [[f64; 7]; 3],
}

fn main() {
    let _ = TS;
}
