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
        let est = o.estimate(a).unwrap();
        for i in 0..7 {
            let (r, g) = (est[i] as f64, values[a * 7 + i]);
            assert!(
                (r - g).abs() <= 4.0 * f32::EPSILON as f64 * r.abs(),
                "axis {a} state {i}: Rust {r} vs C {g}"
            );
        }
    }
}

#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
struct Paper64 {
    x: [[f64; 7]; 3],
}

/// The C API at parity with the Rust one, called from C++ (`g++ -std=c++17 -Wall -Wextra
/// -Werror`, the generated source compiled as C99 by gcc and linked in: without the
/// `extern "C"` guards this does not link): the constants, `reset`, `reinit_bumpless`, the
/// accessors and their refusal of out-of-range indices, against the derived Rust observer.
#[test]
fn generated_c_is_at_parity_with_rust_and_links_from_cpp() {
    let design = Design::new(&snapshot_designs()[0].2).unwrap();
    let c = codegen::c::generate_c_float(&design, "PaperObserver", Float::F64).unwrap();
    let dir = std::env::temp_dir().join(format!("geso-cpp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("paper_observer.h"), &c.header).unwrap();
    std::fs::write(dir.join("paper_observer.c"), &c.source).unwrap();
    let steps = 3000;
    let harness = format!(
        r#"#include <cmath>
#include <cstdio>
#include "paper_observer.h"
int main() {{
    paper_observer_t o;
    double start[PAPER_OBSERVER_AXES][PAPER_OBSERVER_DIM] = {{}};
    start[1][0] = 0.01;
    start[2][2] = 0.5;
    paper_observer_init(&o, start);
    for (int k = 0; k < {steps}; ++k) {{
        double y[3], u[3];
        for (int a = 0; a < 3; ++a) {{
            y[a] = 1e-3 * std::sin(1e-3 * k * (a + 1));
            u[a] = std::cos(0.37 * k + a);
        }}
        paper_observer_correct(&o, y);
        if (k == {steps} / 2) {{
            const double jump[3] = {{0.02, -0.01, 0.003}};
            paper_observer_reinit_bumpless(&o, jump);
        }}
        paper_observer_predict(&o, u);
    }}
    double v = -7.0, est[PAPER_OBSERVER_DIM];
    for (int a = 0; a < PAPER_OBSERVER_AXES; ++a) {{
        paper_observer_position(&o, a, &v); std::printf("%.17g\n", v);
        paper_observer_velocity(&o, a, &v); std::printf("%.17g\n", v);
        for (int k = 0; k < PAPER_OBSERVER_ORDER; ++k) {{
            paper_observer_disturbance(&o, a, k, &v); std::printf("%.17g\n", v);
        }}
        paper_observer_estimate(&o, a, est); std::printf("%.17g\n", est[6]);
    }}
    v = -7.0;
    int bad = paper_observer_position(&o, 3, &v) + paper_observer_velocity(&o, -1, &v)
        + paper_observer_disturbance(&o, 0, 5, &v) + paper_observer_disturbance(&o, 0, -1, &v)
        + paper_observer_estimate(&o, 3, est);
    std::printf("%d %.17g\n", bad, v);
    std::printf("%.17g %d %d %d\n", PAPER_OBSERVER_SAMPLE_TIME, PAPER_OBSERVER_AXES,
                PAPER_OBSERVER_ORDER, PAPER_OBSERVER_DIM);
    for (int a = 0; a < 3; ++a) {{
        std::printf("%.17g", paper_observer_input_gain[a]);
        for (int i = 0; i < 7; ++i) std::printf(" %.17g", paper_observer_gains[a][i]);
        std::printf("\n");
    }}
    paper_observer_reset(&o, start);
    paper_observer_velocity(&o, 1, &v); std::printf("%.17g\n", v);
    return 0;
}}
"#
    );
    std::fs::write(dir.join("main.cpp"), harness).unwrap();
    let run = |cmd: &mut Command| {
        let out = cmd
            .current_dir(&dir)
            .output()
            .expect("gcc and g++ are installed (see .ci/run)");
        assert!(
            out.status.success(),
            "{cmd:?}:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(Command::new("gcc").args([
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-O2",
        "-c",
        "paper_observer.c",
    ]));
    run(Command::new("g++").args([
        "-std=c++17",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-O2",
        "main.cpp",
        "paper_observer.o",
        "-o",
        "parity",
    ]));
    let out = Command::new(dir.join("parity")).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let _ = std::fs::remove_dir_all(&dir);
    let mut lines = text.lines();
    // the same run in Rust
    let mut start = [[0.0; 7]; 3];
    start[1][0] = 0.01;
    start[2][2] = 0.5;
    let mut o = Paper64::new(start);
    for k in 0..steps {
        let y: [f64; 3] = std::array::from_fn(|a| 1e-3 * (1e-3 * k as f64 * (a + 1) as f64).sin());
        let u: [f64; 3] = std::array::from_fn(|a| (0.37 * k as f64 + a as f64).cos());
        o.correct(y);
        if k == steps / 2 {
            o.reinit_bumpless([0.02, -0.01, 0.003]);
        }
        o.predict(u);
    }
    let mut next = || -> f64 { lines.next().unwrap().parse().unwrap() };
    let close = |c: f64, r: f64| (c - r).abs() <= 1e-12 * r.abs().max(1e-300);
    for a in 0..3 {
        assert!(close(next(), o.position(a).unwrap()), "position {a}");
        assert!(close(next(), o.velocity(a).unwrap()), "velocity {a}");
        for k in 0..5 {
            assert!(
                close(next(), o.disturbance(a, k).unwrap()),
                "xi^({k}) of axis {a}"
            );
        }
        assert!(close(next(), o.estimate(a).unwrap()[6]), "estimate {a}");
    }
    let rest: Vec<String> = lines.map(str::to_string).collect();
    // five refusals (-1 each), and `out` untouched
    assert_eq!(rest[0], "-5 -7", "out-of-range accessors");
    assert_eq!(rest[1], "0.0001 3 5 7");
    for a in 0..3 {
        let row: Vec<f64> = rest[2 + a].split(' ').map(|v| v.parse().unwrap()).collect();
        assert_eq!(row[0], Paper64::INPUT_GAIN[a]);
        assert_eq!(&row[1..], &Paper64::GAINS[a][..], "gains of axis {a}");
    }
    assert_eq!(rest[5], "0", "reset to the start state");
}
