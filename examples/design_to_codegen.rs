//! From a spec to generated code: design the observer of a single axis (m = 5, poles at
//! -300 rad/s, 10 kHz, beta = 1 / 2 kg), write its versioned design file, read it back, and
//! generate the unrolled Rust and C code with the operation count of a step.
//!
//! `cargo run -p geso-examples --example design_to_codegen`

use observer_design::design_file::{DesignFile, FileFormat};
use observer_design::{Design, DesignSpec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    run().map(|_| ())
}

/// Runs the example; the operation count of a step (multiplications, additions).
pub fn run() -> Result<(usize, usize), Box<dyn std::error::Error>> {
    let spec = DesignSpec {
        order: 5,
        axes: 1,
        bandwidth: Some(300.0),
        input_gain: vec![0.5],
        sample_time: Some(1e-4),
        ..DesignSpec::default()
    };
    let design = Design::new(&spec)?;
    let discrete = design.discrete.as_ref().expect("a sample time was given");
    println!("continuous gains L: {:?}", design.gains[0]);
    println!("current-observer gains L_c: {:?}", discrete.gains[0]);
    println!(
        "bound (9) with kappa_m = 1: ultimate radius {:.3e}; exact worst case of xi: {:.3e} m/s^2",
        design.bound.radius_ultimate, design.bound.component_worst_case[0][2]
    );

    // the design file: what `geso design -o FILE` writes and every command reads back
    let text = DesignFile::new(&spec)?.to_text(FileFormat::Json)?;
    let path =
        std::env::temp_dir().join(format!("geso-example-design-{}.json", std::process::id()));
    std::fs::write(&path, &text)?;
    let back = DesignFile::parse(&std::fs::read_to_string(&path)?, FileFormat::Json)?;
    assert_eq!(back.design.gains, design.gains);
    println!(
        "wrote and read back {} ({} bytes)",
        path.display(),
        text.len()
    );

    // the generated code: what `#[derive(Geso)]` expands to, and the C of `geso codegen`
    let rust = codegen::generate(&back.design, "AxisObserver")?;
    let source = codegen::to_source(&rust)?;
    println!(
        "Rust: {} lines, {} multiplications and {} additions per step",
        source.lines().count(),
        rust.ops.multiplications,
        rust.ops.additions
    );
    for line in source.lines().filter(|l| l.contains("pub fn ")).take(6) {
        println!("  {}", line.trim());
    }
    let c = codegen::c::generate_c(&back.design, "AxisObserver")?;
    println!(
        "C: {}.h ({} lines) and {}.c ({} lines), prefix {}_",
        c.prefix,
        c.header.lines().count(),
        c.prefix,
        c.source.lines().count(),
        c.prefix
    );
    std::fs::remove_file(&path)?;
    Ok((rust.ops.multiplications, rust.ops.additions))
}
