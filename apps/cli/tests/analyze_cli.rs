//! `geso analyze`: the JSON contract, agreement with the library, the error contract.

mod common;

use common::geso;

#[test]
fn the_json_report_holds_the_contract_and_the_library_values() {
    let (code, out, err) = geso(&["analyze", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for lp in ["sampled", "continuous"] {
        let r = &v[lp];
        assert_eq!(r["stable"], true);
        let range = &r["eps_range"];
        assert_eq!(range["nominal_stable"], true);
        assert_eq!(range["low_is_bound"], false);
        assert_eq!(range["high_is_bound"], false);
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
    let mut axis = geso::analysis::loop_model::AxisLoop::paper(1.0, Some(50e-6)).unwrap();
    axis.damping = 2.5;
    let range = geso::analysis::eps_range::stable_range(&axis.sampled().unwrap()).unwrap();
    let json = &v["sampled"]["eps_range"];
    assert!((json["low"].as_f64().unwrap() - range.low).abs() < 1e-12);
    assert!((json["high"].as_f64().unwrap() - range.high).abs() < 1e-12);
    assert!(v["sampled"]["noise"]["position"].as_f64().unwrap() > 0.0);
    // the ripple line: 0.05 N at the 4th magnet harmonic at 0.1 m/s
    let ripple = &v["sampled"]["ripple"][0];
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
    // a 1 s current lag: unstable at eps = 1 too; the range is the unstable segment
    let (code, out, err) = geso(&["analyze", "--lag", "1", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["sampled"]["eps_range"]["nominal_stable"], false);
    let (code, out, _) = geso(&["analyze", "--lag", "1", "--format", "toml"]);
    assert_eq!(code, 0);
    assert!(out.contains("nominal_stable = false"), "{out}");
    let (_, table, _) = geso(&["analyze", "--lag", "1"]);
    assert!(
        table.contains("| stable eps range | unstable on ("),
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
    // eps from a plant file's two masses names them, not a flag never given
    let dir = common::dir("analyze-masses");
    let plant = dir.join("p.toml");
    std::fs::write(
        &plant,
        "mass = 1e6\nnominal_mass = 0.4\nforce_limit = 50.0\n",
    )
    .unwrap();
    let (code, _, err) = geso(&["analyze", "--plant", plant.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("0.4 kg / 1e6 kg): must be in [1e-3, 1e3]"),
        "{err}"
    );
    assert!(!err.contains("--eps"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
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

#[test]
fn the_tuned_design_is_the_best_of_a_sweep_around_it() {
    // The stated model made real in the simulator: a linear stage (nonlinear disturbances
    // off, ideal motor, 1e-15 m encoders) with 10 nm of encoder noise (the y axis averages
    // two encoders: 7.07 nm) and 10 mA of 100 Hz PWM current ripple (0.4388 N on y at
    // 628.3 rad/s, see `analysis.rs`), sampled at 50 kHz (so that the best bandwidth for
    // this ripple lies inside the grid, which ends at 0.3 / T). `geso tune` picks (m, w_o);
    // `geso sweep bandwidth` at that m over w_o / 2, w_o, 2 w_o must find w_o best, near
    // the predicted error.
    let dir = std::env::temp_dir().join(format!("geso-tune-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut stage = String::new();
    for d in [
        "current_offset",
        "gain_mismatch",
        "field_distortion",
        "commutation",
        "cogging",
        "eddy_current",
        "hose",
        "slope",
        "misalignment",
    ] {
        stage.push_str(&format!("[disturbances.{d}]\nenabled = false\n"));
    }
    stage.push_str(
        "[disturbances.pwm_ripple]\nenabled = true\nfrequency = 100.0\namplitude = 0.01\n",
    );
    stage
        .push_str("[motors]\nmagnet_period = 1000.0\n[sensor]\nresolution = 1e-15\nnoise = 1e-8\n");
    let config = dir.join("linear.toml");
    std::fs::write(&config, stage).unwrap();
    let (code, out, err) = geso(&[
        "tune",
        "--sample-time",
        "2e-5",
        "--damping",
        "2",
        "--noise",
        "7.0710678e-9",
        "--ripple-frequency",
        "628.3185307",
        "--ripple-force",
        "0.4388",
        "--max-order",
        "6",
        "--points",
        "15",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let best = &v["candidates"][0];
    let (m, w) = (
        best["order"].as_u64().unwrap(),
        best["bandwidth"].as_f64().unwrap(),
    );
    let predicted = best["total_rms"].as_f64().unwrap();
    let values = format!("{},{},{}", w / 2.0, w, 2.0 * w);
    let out_dir = dir.join("sweep");
    let (code, _, err) = geso(&[
        "sweep",
        "bandwidth",
        "--values",
        &values,
        "--order",
        &m.to_string(),
        "--sample-time",
        "2e-5",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(out_dir.join("sweep_bandwidth.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "rms_error_y").unwrap();
    let rms: Vec<f64> = lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    println!("tune: m = {m}, w_o = {w:.1} rad/s, predicted {predicted:.4e} m; sweep at w_o/2, w_o, 2 w_o: {rms:?}");
    assert!(w < 0.3 / 2e-5, "the optimum {w} is at the end of the grid");
    assert!(rms[1] <= rms[0].min(rms[2]), "{rms:?}");
    assert!(
        (rms[1] / predicted - 1.0).abs() < 0.1,
        "{} vs {predicted}",
        rms[1]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tune_refuses_bad_requirements_and_says_when_nothing_fits() {
    for (args, needle) in [
        (
            &["tune", "--min-modulus", "0"][..],
            "--min-modulus 0: must be in (0, 1]",
        ),
        (
            &["tune", "--eps-range", "0.5"][..],
            "give two numbers LOW,HIGH",
        ),
        (
            &["tune", "--eps-range", "2,3"][..],
            "--eps-range LOW 2: must be in [1e-3, 1]",
        ),
        (
            &["tune", "--max-order", "0"][..],
            "--max-order 0: must be an integer in 1..=12",
        ),
        (
            &["tune", "--points", "1"][..],
            "--points 1: must be an integer in 2..=50",
        ),
    ] {
        let (code, _, err) = geso(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    // valid but infeasible: no GESO keeps eps in [0.05, 20] stable with this margin
    let (code, _, err) = geso(&[
        "tune",
        "--eps-range",
        "0.05,20",
        "--max-order",
        "3",
        "--points",
        "5",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no design of order 1..=3"), "{err}");
    assert_eq!(err.lines().count(), 1);
}

#[test]
fn a_design_file_and_explicit_poles_give_the_same_loop() {
    let dir = std::env::temp_dir().join(format!("geso-analyze-design-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("paper.json");
    let (code, out, err) = geso(&["design", "--sample-time", "1e-4", "-f", "json"]);
    assert_eq!(code, 0, "{err}");
    std::fs::write(&file, out).unwrap();
    let interval = |args: &[&str]| {
        let mut all = vec!["analyze", "-f", "json"];
        all.extend_from_slice(args);
        let (code, out, err) = geso(&all);
        assert_eq!(code, 0, "{args:?}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["sampled"]["eps_range"].clone()
    };
    let plain = interval(&[]);
    // the design's y axis: 8 kg (beta = 1/8), all poles at -300, T = 1e-4
    assert_eq!(interval(&["--design", file.to_str().unwrap()]), plain);
    assert_eq!(
        interval(&["--poles=-300,-300,-300,-300,-300,-300,-300"]),
        plain
    );
    // the yaw axis of the same file has its own mass (0.1 kg m^2): another loop
    assert_ne!(
        interval(&["--design", file.to_str().unwrap(), "--axis", "2"]),
        plain
    );
    for (args, needle) in [
        (
            vec!["analyze", "--design", file.to_str().unwrap(), "--axis", "3"],
            "--axis 3: the design has 3 axes",
        ),
        (
            vec!["analyze", "--design", file.to_str().unwrap(), "-m", "3"],
            "cannot be used with",
        ),
        (vec!["analyze", "--axis", "1"], "--axis: needs --design"),
        (vec!["analyze", "--poles=-300,-300"], "2 poles for order 5"),
        (
            vec!["analyze", "--design", dir.to_str().unwrap()],
            "is not a regular file",
        ),
    ] {
        let (code, _, err) = geso(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The eps range of `geso analyze ARGS` as JSON (`sampled` or `continuous`).
fn eps_range(args: &[&str], which: &str) -> serde_json::Value {
    let mut all = vec!["analyze", "-f", "json"];
    all.extend_from_slice(args);
    let (code, out, err) = geso(&all);
    assert_eq!(code, 0, "{args:?}: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    v[which]["eps_range"].clone()
}

fn ends(r: &serde_json::Value) -> (f64, f64) {
    (r["low"].as_f64().unwrap(), r["high"].as_f64().unwrap())
}

#[test]
fn a_fast_sampled_loop_has_its_crossings_found_at_any_eps() {
    // T = 1e-7: the slow poles sit within 1e-6 of z = 1; the range once read (0, inf) here
    let base = ["-b", "1e6", "-t", "1e-7", "-w", "620127.65", "-m", "2"];
    let at_one = eps_range(&base, "sampled");
    let mut at_100 = base.to_vec();
    at_100.extend(["--eps", "100"]);
    let at_100 = eps_range(&at_100, "sampled");
    for r in [&at_one, &at_100] {
        assert_eq!(r["nominal_stable"], true, "{r}");
        assert_eq!(r["low_is_bound"], false, "{r}");
        assert_eq!(r["high_is_bound"], false, "{r}");
        let (lo, hi) = ends(r);
        assert!((3.4e-4..3.6e-4).contains(&lo), "{r}");
        assert!((376.0..376.2).contains(&hi), "{r}");
    }
    let ((l1, h1), (l2, h2)) = (ends(&at_one), ends(&at_100));
    assert!((l1 - l2).abs() <= 1e-5 * l1 && (h1 - h2).abs() <= 1e-9 * h1);
    // and the other once printed (0, inf): its upper end is located
    let r = eps_range(&["-b", "1e4", "-m", "1", "-w", "100"], "sampled");
    assert_eq!(r["high_is_bound"], false, "{r}");
    assert!((5.0e4..5.5e4).contains(&ends(&r).1), "{r}");
}

#[test]
fn a_lag_far_below_the_loops_time_scales_gives_the_lag_free_answer() {
    let free = eps_range(&["--lag", "0"], "continuous");
    let (l0, h0) = ends(&free);
    for lag in ["1e-300", "1e-100", "1e-20", "1e-13", "1e-12"] {
        for which in ["sampled", "continuous"] {
            let reference = ends(&eps_range(&["--lag", "0"], which));
            let r = eps_range(&["--lag", lag], which);
            let (l, h) = ends(&r);
            assert!(
                (l - reference.0).abs() <= 1e-6 * l && (h - reference.1).abs() <= 1e-6 * h,
                "--lag {lag} {which}: {r} against {reference:?}"
            );
        }
    }
    assert!(
        (0.60..0.61).contains(&l0) && (2.85..2.86).contains(&h0),
        "{free}"
    );
}

#[test]
fn no_table_prints_infinity() {
    for args in [
        &[
            "analyze",
            "-b",
            "1e6",
            "-t",
            "1e-7",
            "-w",
            "620127.65",
            "-m",
            "2",
        ][..],
        &["analyze", "--lag", "1"][..],
        &["analyze", "-b", "1e4", "-m", "1", "-w", "100"][..],
        &["tune", "--max-order", "2", "--points", "4"][..],
    ] {
        let (code, out, err) = geso(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert!(!out.contains("inf"), "{args:?}: {out}");
    }
}

#[test]
fn every_design_tune_ranks_is_stable_over_the_required_range_by_the_second_method() {
    // the fast loop whose first pick was once unstable inside the required range
    let (code, out, err) = geso(&[
        "tune",
        "-b",
        "1e6",
        "-t",
        "1e-7",
        "--eps-range",
        "0.8,1000",
        "-f",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let accepted: Vec<&serde_json::Value> = v["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["accepted"] == true)
        .collect();
    assert!(!accepted.is_empty());
    for c in accepted {
        let axis = geso::analysis::loop_model::AxisLoop {
            order: c["order"].as_u64().unwrap() as usize,
            bandwidth: c["bandwidth"].as_f64().unwrap(),
            mass: 1e-6,
            damping: 2.5,
            sample_time: 1e-7,
            ..geso::analysis::loop_model::AxisLoop::paper(1.0, Some(50e-6)).unwrap()
        };
        let cl = axis.sampled().unwrap();
        // the scan, denser than tune's own, across the whole required range
        let steps = 400;
        for k in 0..=steps {
            let eps = 0.8 * (1000f64 / 0.8).powf(k as f64 / steps as f64);
            assert_eq!(
                geso::analysis::eps_scan::verdict_at(&cl, eps),
                Some(true),
                "m = {} w_o = {} at eps = {eps}",
                axis.order,
                axis.bandwidth
            );
        }
    }
}

#[test]
fn tune_says_when_its_pick_lies_on_an_end_of_the_bandwidth_grid() {
    let (code, out, err) = geso(&["tune", "--max-bandwidth", "100"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("the best design lies on the grid's lower end (10 rad/s)")
            && out.contains("move it with --min-bandwidth"),
        "{out}"
    );
    let (_, json, _) = geso(&["tune", "--max-bandwidth", "100", "-f", "json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["best_on_grid_edge"], "min-bandwidth");
    assert_eq!(v["bandwidth_grid"], serde_json::json!([10.0, 100.0]));
    let (_, json, _) = geso(&["tune", "-f", "json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["best_on_grid_edge"], "inside");
    for (args, needle) in [
        (&["tune", "--min-bandwidth", "0"][..], "--min-bandwidth 0: must be in [1e-3, 1e6]"),
        (&["tune", "--max-bandwidth", "2e6"][..], "--max-bandwidth 2e6: must be in [1e-3, 1e6]"),
        (&["tune", "--max-bandwidth", "2e5"][..], "--max-bandwidth 2e5: w_o T = 20 must be <= 10"),
        (&["tune", "--min-bandwidth", "5000"][..], "--min-bandwidth 5000 must lie below the highest bandwidth tried, 3000 rad/s (0.3 / T; set --max-bandwidth)"),
    ] {
        let (code, _, err) = geso(args);
        assert_eq!(code, 2, "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
