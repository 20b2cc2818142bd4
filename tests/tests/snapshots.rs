//! Snapshots of the paper design's numbers (rounded), so that any change in numerical
//! behaviour shows up in review. Update with `INSTA_UPDATE=always cargo test -p tests --test
//! snapshots` (or `cargo insta review`) after checking the diff.

use observer_design::{Design, DesignSpec};
use std::fmt::Write as _;

fn sig(x: f64, digits: usize) -> String {
    format!("{:.*e}", digits - 1, x)
}

#[test]
fn paper_design_summary() {
    let spec = DesignSpec {
        order: 5,
        axes: 3,
        bandwidth: Some(300.0),
        input_gain: vec![0.125, 0.125, 10.0],
        kappa: 1.0,
        sample_time: Some(1e-4),
        ..DesignSpec::default()
    };
    let d = Design::new(&spec).unwrap();
    let b = &d.bound;
    let dd = d.discrete.as_ref().unwrap();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "gains: {:?}",
        d.gains[0].iter().map(|g| sig(*g, 12)).collect::<Vec<_>>()
    );
    let _ = writeln!(
        s,
        "worst case: {:?}",
        b.component_worst_case[0]
            .iter()
            .map(|g| sig(*g, 8))
            .collect::<Vec<_>>()
    );
    let _ = writeln!(
        s,
        "lambda_max_p {} lambda_min_p {}",
        sig(b.lambda_max_p, 8),
        sig(b.lambda_min_p, 8)
    );
    let _ = writeln!(
        s,
        "r_P {} r_alpha {} proven {}",
        sig(b.radius_lyapunov, 8),
        sig(b.radius_alpha, 8),
        sig(b.radius_ultimate, 8)
    );
    let _ = writeln!(
        s,
        "lyapunov residual below 1e{}",
        b.lyapunov.residual.log10().ceil()
    );
    let _ = writeln!(
        s,
        "discrete gains: {:?}",
        dd.gains[0].iter().map(|g| sig(*g, 10)).collect::<Vec<_>>()
    );
    let _ = writeln!(
        s,
        "discrete worst case: {:?}",
        dd.bound.component_worst_case[0]
            .iter()
            .map(|g| sig(*g, 6))
            .collect::<Vec<_>>()
    );
    let _ = writeln!(
        s,
        "stein lambda_max_p {} lambda_min_p {} proven {}",
        sig(dd.bound.lambda_max_p, 6),
        sig(dd.bound.lambda_min_p, 6),
        sig(dd.bound.radius_ultimate, 6)
    );
    let _ = writeln!(
        s,
        "stein residual below 1e{}",
        dd.bound.stein.residual.log10().ceil()
    );
    insta::assert_snapshot!(s);
}
