//! The generated C99 observer compiles with `gcc -std=c99 -Wall -Wextra -Werror` and
//! matches the runtime observer. gcc is part of this project's machine image (`.ci/run`
//! installs it where missing); without it this test fails rather than pass silently.

use observer_design::Design;
use std::process::Command;
use tests::golden_designs;

#[test]
fn generated_c_compiles_cleanly_and_matches_the_runtime_observer() {
    let (_, _, spec) = golden_designs().remove(0);
    let design = Design::new(&spec).unwrap();
    let c = codegen::c::generate_c(&design, "PaperObserver").unwrap();
    let dir = std::env::temp_dir().join(format!("geso-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("{}.h", c.prefix)), &c.header).unwrap();
    std::fs::write(dir.join(format!("{}.c", c.prefix)), &c.source).unwrap();
    let steps = 20_000;
    let harness = format!(
        r#"#include <stdio.h>
#include <math.h>
#include "{p}.h"
int main(void) {{
    {p}_t o;
    const double zero[3][7] = {{{{0}}}};
    double y[3], u[3];
    int k, a, i;
    {p}_init(&o, zero);
    for (k = 0; k < {steps}; ++k) {{
        for (a = 0; a < 3; ++a) {{
            y[a] = 1e-3 * sin(1e-4 * k * (a + 1));
            u[a] = cos(0.37 * k + a);
        }}
        {p}_correct(&o, y);
        {p}_predict(&o, u);
    }}
    for (a = 0; a < 3; ++a) {{
        for (i = 0; i < 7; ++i) {{
            printf("%.17g\n", o.x[a][i]);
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
    let mut obs = design.observer().unwrap();
    for k in 0..steps {
        let y: Vec<f64> = (0..3)
            .map(|a| 1e-3 * (1e-4 * k as f64 * (a + 1) as f64).sin())
            .collect();
        let u: Vec<f64> = (0..3).map(|a| (0.37 * k as f64 + a as f64).cos()).collect();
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
    let _ = std::fs::remove_dir_all(&dir);
}
