use gpio_macros::Geso;

// the file is named relative to the crate's Cargo.toml; this one does not exist
#[derive(Geso)]
#[geso(design = "no/such/design.json")]
struct Missing {
    x: [[f64; 7]; 3],
}

// a design file gives the whole spec: other design keys are an error
#[derive(Geso)]
#[geso(design = "design.json", order = 5, bandwidth = 300.0)]
struct Both {
    x: [[f64; 7]; 3],
}

// not a string: reported there, and nothing else is reported missing
#[derive(Geso)]
#[geso(design = 5)]
struct NotAPath {
    x: [[f64; 7]; 3],
}

fn main() {}
