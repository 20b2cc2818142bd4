//! The generated C99 observer compiles with `gcc -std=c99 -Wall -Wextra -Werror` and
//! matches the runtime observer. gcc is part of this project's machine image (`.ci/run`
//! installs it where missing); without it this test fails rather than pass silently.

use codegen::Float;
use gpio_macros::Geso;
use observer_design::Design;
use std::process::Command;
use tests::snapshot_designs;

/// Compiles the generated C of the paper design in `float` with a harness that runs
/// `steps` steps and prints the estimate; returns the 21 printed values.
fn run_c(design: &Design, float: Float, steps: usize) -> Vec<f64> {
    let c = codegen::c::generate_c_float(design, "PaperObserver", float).unwrap();
    let ct = match float {
        Float::F64 => "double",
        Float::F32 => "float",
    };
    let dir = std::env::temp_dir().join(format!(
        "geso-c-{}-{}",
        std::process::id(),
        float.rust_name()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("{}.h", c.prefix)), &c.header).unwrap();
    std::fs::write(dir.join(format!("{}.c", c.prefix)), &c.source).unwrap();
    let harness = format!(
        r#"#include <stdio.h>
#include <math.h>
#include "{p}.h"
int main(void) {{
    {p}_t o;
    const {ct} zero[3][7] = {{{{0}}}};
    {ct} y[3], u[3], est[7];
    int k, a, i;
    {p}_init(&o, zero);
    for (k = 0; k < {steps}; ++k) {{
        for (a = 0; a < 3; ++a) {{
            y[a] = ({ct})(1e-3 * sin(1e-4 * k * (a + 1)));
            u[a] = ({ct})cos(0.37 * k + a);
        }}
        {p}_correct(&o, y);
        {p}_predict(&o, u);
    }}
    for (a = 0; a < 3; ++a) {{
        {p}_estimate(&o, a, est);
        for (i = 0; i < 7; ++i) {{
            printf("%.17g\n", (double)est[i]);
        }}
    }}
    return 0;
}}
"#,
        p = c.prefix
    );
    std::fs::write(dir.join("main.c"), harness).unwrap();
    let exe = dir.join("observer_test");
    let out = Command::new("gcc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o"])
        .arg(&exe)
        .arg(dir.join("main.c"))
        .arg(dir.join(format!("{}.c", c.prefix)))
        .arg("-lm")
        .current_dir(&dir)
        .output()
        .expect("gcc is installed (see .ci/run)");
    assert!(
        out.status.success(),
        "gcc failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().unwrap();
    assert!(run.status.success());
    let values: Vec<f64> = String::from_utf8_lossy(&run.stdout)
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(values.len(), 21);
    let _ = std::fs::remove_dir_all(&dir);
    values
}

fn signals(k: usize) -> ([f64; 3], [f64; 3]) {
    (
        std::array::from_fn(|a| 1e-3 * (1e-4 * k as f64 * (a + 1) as f64).sin()),
        std::array::from_fn(|a| (0.37 * k as f64 + a as f64).cos()),
    )
}

#[test]
fn generated_c_compiles_cleanly_and_matches_the_runtime_observer() {
    let (_, _, spec) = snapshot_designs().remove(0);
    let design = Design::new(&spec).unwrap();
    let steps = 20_000;
    let values = run_c(&design, Float::F64, steps);
    let mut obs = design.observer().unwrap();
    for k in 0..steps {
        let (y, u) = signals(k);
        obs.correct(&y).unwrap();
        obs.predict(&u).unwrap();
    }
    for a in 0..3 {
        for i in 0..7 {
            let (r, g) = (obs.state()[a * 7 + i], values[a * 7 + i]);
            assert!(
                (r - g).abs() <= 1e-9 * r.abs().max(1e-12),
                "axis {a} state {i}: {r} vs {g}"
            );
        }
    }
}

#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
struct Paper32 {
    x: [[f32; 7]; 3],
}

/// The C `float` code and the Rust `f32` code are the same operations on the same
/// constants: their estimates agree to a few f32 ulps (gcc may order nothing differently
/// without -ffast-math; the slack covers the printing round trip).
#[test]
fn generated_c_float_matches_the_rust_f32_code() {
    let design = Design::new(&snapshot_designs()[0].2).unwrap();
    let steps = 20_000;
    let values = run_c(&design, Float::F32, steps);
    let mut o = Paper32::new([[0.0; 7]; 3]);
    for k in 0..steps {
        let (y, u) = signals(k);
        o.correct(y.map(|v| v as f32));
        o.predict(u.map(|v| v as f32));
    }
    for a in 0..3 {
        let est = o.estimate(a);
        for i in 0..7 {
            let (r, g) = (est[i] as f64, values[a * 7 + i]);
            assert!(
                (r - g).abs() <= 4.0 * f32::EPSILON as f64 * r.abs(),
                "axis {a} state {i}: Rust {r} vs C {g}"
            );
        }
    }
}
