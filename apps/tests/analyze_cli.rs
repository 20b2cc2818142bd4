//! `geso analyze`: the JSON contract, agreement with the library, the error contract.

use std::process::Command;

fn geso(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_geso"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn the_json_report_holds_the_contract_and_the_library_values() {
    let (code, out, err) = geso(&["analyze", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for lp in ["sampled", "continuous"] {
        let r = &v[lp];
        assert_eq!(r["stable"], true);
        let interval = r["eps_interval"].as_array().unwrap();
        assert_eq!(interval.len(), 2);
        for key in ["gain_db", "phase_deg", "delay_s", "modulus"] {
            let m = &r["margins"][key];
            assert!(
                m["value"].is_f64() && m["omega"].as_f64().unwrap() > 0.0,
                "{lp} {key}"
            );
        }
        assert!(!r["closed_loop_poles"].as_array().unwrap().is_empty());
        let fr = &r["frequency_response"];
        let n = fr["omega"].as_array().unwrap().len();
        assert_eq!(fr["values"].as_array().unwrap().len(), 5);
        assert_eq!(fr["values"][0].as_array().unwrap().len(), n);
    }
    // the library's numbers for the same loop (the defaults: the paper's y axis, D = 2.5)
    let mut axis = apps::analysis::loop_model::AxisLoop::paper(1.0, Some(50e-6)).unwrap();
    axis.damping = 2.5;
    let range = apps::analysis::eps_range::stable_range(&axis.sampled().unwrap()).unwrap();
    let interval = &v["sampled"]["eps_interval"];
    assert!((interval[0].as_f64().unwrap() - range.low).abs() < 1e-12);
    assert!((interval[1].as_f64().unwrap() - range.high).abs() < 1e-12);
    assert!(v["sampled"]["noise"]["position"].as_f64().unwrap() > 0.0);
    // the ripple line: 0.05 N at the 4th magnet harmonic at 0.1 m/s
    let ripple = &v["sampled"]["ripple"];
    let w = ripple["omega"].as_f64().unwrap();
    assert!((w - std::f64::consts::TAU * 4.0 * 0.1 / 0.032).abs() < 1e-9);
    let amplitude = axis.sinusoidal_disturbance(w).unwrap().norm() * 0.05;
    assert!((ripple["error_amplitude"].as_f64().unwrap() - amplitude).abs() <= 1e-12 * amplitude);
    // TOML carries the same report
    let (code, out, _) = geso(&["analyze", "--format", "toml"]);
    assert_eq!(code, 0);
    let t: toml::Value = toml::from_str(&out).unwrap();
    assert!(
        t["sampled"]["margins"]["modulus"]["value"]
            .as_float()
            .unwrap()
            > 0.0
    );
}

#[test]
fn an_unstable_eps_is_reported_not_hidden() {
    let (code, out, err) = geso(&["analyze", "--eps", "0.5", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["sampled"]["stable"], false);
    assert!(v["sampled"]["noise"].is_null());
    let (_, table, _) = geso(&["analyze", "--eps", "0.5"]);
    assert!(
        table.contains("NO: the margins below describe an unstable loop"),
        "{table}"
    );
}

#[test]
fn bad_input_names_the_value_and_the_rule() {
    for (args, needle) in [
        (
            &["analyze", "--eps", "0"][..],
            "--eps 0: must be in [1e-3, 1e3]",
        ),
        (
            &["analyze", "--lag", "-1"][..],
            "--lag -1: must be in [0, 1]",
        ),
        (
            &["analyze", "--order", "13"][..],
            "--order 13: must be an integer in 1..=12",
        ),
        (
            &["analyze", "--bandwidth", "2e5"][..],
            "w_o T = 20 must be <= 10",
        ),
        (
            &["analyze", "--kp", "0"][..],
            "--kp 0: must be in (0, 1e12]",
        ),
        (&["analyze", "--noise", "nan"][..], "--noise NaN"),
        (
            &["analyze", "--ripple-frequency", "0"][..],
            "--ripple-frequency 0: must be in [1e-3, 1e6] rad/s",
        ),
    ] {
        let (code, out, err) = geso(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(out.is_empty());
    }
}

#[test]
fn the_bode_figure_is_written_safely() {
    let dir = std::env::temp_dir().join(format!("geso-analyze-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (code, _, err) = geso(&["analyze", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let png = std::fs::read(dir.join("bode.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // a file where the folder should be: refused before anything is computed
    let file = dir.join("plain");
    std::fs::write(&file, "keep").unwrap();
    let (code, _, err) = geso(&["analyze", "--out", file.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    let _ = std::fs::remove_dir_all(&dir);
}
