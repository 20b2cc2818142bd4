//! The engineer's own axis through every command: one plant file (`examples/linear-motor`)
//! read by `analyze`, `tune` and `simulate`, every value with its source, the design file of
//! `tune -o` carried on, and one definition of stable.

mod common;
use common::{dir, geso};
use std::path::Path;

fn example(file: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/linear-motor")
        .join(file)
        .to_str()
        .unwrap()
        .to_string()
}

fn json(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = geso(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn analyze_takes_every_plant_value_from_the_file_and_says_so() {
    let plant = example("lm.toml");
    let from_file = json(&[
        "analyze", "--plant", &plant, "--speed", "0.1875", "-t", "5e-4", "-f", "json",
    ]);
    let a = &from_file["axis"];
    assert_eq!(a["mass"], 2.5);
    assert_eq!(a["damping"], 10.0);
    assert_eq!(a["lag"], 1e-4);
    assert_eq!(a["measurement_delay"], 1);
    assert_eq!(a["plant"], "x");
    for key in ["mass", "damping", "lag", "delay", "noise", "eps"] {
        let source = a["sources"][key]["source"].as_str().unwrap();
        assert!(
            source.starts_with("plant file") || source.starts_with("M / mass of the plant file"),
            "{key}: {source}"
        );
    }
    let law = a["sources"]["law"]["source"].as_str().unwrap();
    assert!(law.starts_with("rule: w_c = w_o / 4"), "{law}");
    // w_o = 300 by default: w_c = 75
    assert_eq!(a["kp"], 75.0 * 75.0);
    assert_eq!(a["kd"], 150.0);
    // the cogging at 0.1875 m/s over its 8 mm pitch
    let w = std::f64::consts::TAU * 0.1875 / 0.008;
    let r = &from_file["sampled"]["ripple"][0];
    assert!((r["omega"].as_f64().unwrap() - w).abs() < 1e-9 * w);
    // second method: the same axis typed by hand
    let typed = json(&[
        "analyze",
        "--mass",
        "2.5",
        "--damping",
        "10",
        "--lag",
        "1e-4",
        "--delay",
        "--noise",
        "5e-9",
        "--ripple-frequency",
        &format!("{w:.17e}"),
        "--ripple-force",
        "0.3",
        "--wc",
        "75",
        "-t",
        "5e-4",
        "-f",
        "json",
    ]);
    for (x, y) in [
        (
            &from_file["sampled"]["eps_range"],
            &typed["sampled"]["eps_range"],
        ),
        (
            &from_file["sampled"]["margins"],
            &typed["sampled"]["margins"],
        ),
        (&from_file["sampled"]["noise"], &typed["sampled"]["noise"]),
        (
            &from_file["sampled"]["ripple"][0]["error_amplitude"],
            &typed["sampled"]["ripple"][0]["error_amplitude"],
        ),
    ] {
        assert_eq!(x, y);
    }
    // without a plant file the stage's values are named as the paper's
    let stage = json(&["analyze", "-f", "json"]);
    let lag = stage["axis"]["sources"]["lag"]["source"].as_str().unwrap();
    assert!(lag.starts_with("default: the paper's stage"), "{lag}");
}

#[test]
fn a_position_ripple_needs_a_speed_and_the_worst_speed_bounds_every_speed() {
    let plant = example("lm.toml");
    let (code, _, err) = geso(&["analyze", "--plant", &plant, "-t", "5e-4"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--speed V") && err.contains("--trajectory FILE"),
        "{err}"
    );
    let worst = json(&[
        "analyze",
        "--plant",
        &plant,
        "--trajectory",
        &example("move.csv"),
        "-t",
        "5e-4",
        "-f",
        "json",
    ]);
    let bound = worst["sampled"]["ripple"][0]["error_amplitude"]
        .as_f64()
        .unwrap();
    let top = worst["sampled"]["ripple"][0]["omega"].as_f64().unwrap();
    assert!(top <= std::f64::consts::TAU * 0.1875 / 0.008 * (1.0 + 1e-12));
    // second method: at 12 constant speeds up to the move's fastest, 0.1875 m/s
    for k in 1..=12 {
        let v = 0.1875 * k as f64 / 12.0;
        let at = json(&[
            "analyze",
            "--plant",
            &plant,
            "--speed",
            &format!("{v:e}"),
            "-t",
            "5e-4",
            "-f",
            "json",
        ]);
        let e = at["sampled"]["ripple"][0]["error_amplitude"]
            .as_f64()
            .unwrap();
        assert!(e <= bound * (1.0 + 1e-9), "{v} m/s: {e} > {bound}");
    }
    // the move's own error in the linear loop is reported
    assert!(worst["sampled"]["move_error"]["rms"].as_f64().unwrap() > 0.0);
}

#[test]
fn tune_writes_one_design_file_that_simulate_and_analyze_read_and_predicts_the_run() {
    let d = dir("own-axis-tune");
    let design = d.join("design.json");
    let out = d.join("run");
    let (plant, traj) = (example("lm.toml"), example("move.csv"));
    let (code, stdout, err) = geso(&[
        "tune",
        "--plant",
        &plant,
        "--trajectory",
        &traj,
        "-t",
        "5e-4",
        "-o",
        design.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&design).unwrap()).unwrap();
    assert_eq!(file["plant"], "x");
    assert_eq!(file["spec"]["sample_time"], 5e-4);
    assert_eq!(file["input_gain"][0], 1.0 / 2.5);
    let (kp, kd) = (
        file["law"]["kp"][0].as_f64().unwrap(),
        file["law"]["kd"][0].as_f64().unwrap(),
    );
    // the command it prints simulates the pick, with no value typed twice
    let line = stdout
        .lines()
        .skip_while(|l| !l.starts_with("simulate it:"))
        .nth(1)
        .unwrap()
        .trim()
        .to_string();
    let argv: Vec<&str> = line.split(' ').collect();
    assert_eq!(argv[..2], ["geso", "simulate"]);
    assert!(
        line.ends_with(&format!("--design {}", design.display())),
        "{line}"
    );
    let mut args = argv[1..].to_vec();
    args.extend(["--out", out.to_str().unwrap()]);
    let (code, _, err) = geso(&args);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["law"]["source"], "design file");
    assert_eq!(summary["law"]["kp"][0].as_f64().unwrap(), kp);
    assert_eq!(summary["law"]["kd"][0].as_f64().unwrap(), kd);
    assert_eq!(summary["status"], "ok");
    assert_eq!(summary["stability"]["linear_stable"], true);
    // the prediction beside the simulated error: measured 0.951 (the worst-speed ripple is
    // a bound); within 20 %
    let simulated = summary["axes"][0]["rms_error"].as_f64().unwrap();
    let t = json(&[
        "tune",
        "--plant",
        &plant,
        "--trajectory",
        &traj,
        "-t",
        "5e-4",
        "-f",
        "json",
    ]);
    let predicted = t["predicted_move_rms_error"].as_f64().unwrap();
    assert!(
        (simulated / predicted - 1.0).abs() < 0.2,
        "{simulated} vs {predicted}"
    );
    assert_eq!(t["simulated_rms_error"].as_f64().unwrap(), simulated);
    // analyze reads the same file: its law, its sample time, its mass
    let a = json(&[
        "analyze",
        "--plant",
        &plant,
        "--design",
        design.to_str().unwrap(),
        "--trajectory",
        &traj,
        "-f",
        "json",
    ]);
    assert_eq!(a["axis"]["kp"].as_f64().unwrap(), kp);
    assert_eq!(a["axis"]["sources"]["law"]["source"], "design file");
    assert_eq!(a["axis"]["sample_time"], 5e-4);
    assert_eq!(
        a["sampled"]["predicted_rms_error"].as_f64().unwrap(),
        predicted
    );
    // and codegen
    let (code, _, err) = geso(&[
        "codegen",
        "--design",
        design.to_str().unwrap(),
        "--lang",
        "c",
        "--out",
        d.join("obs").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    std::fs::remove_dir_all(d).unwrap();
}

/// A plant file of mass `m` with a one-sample delay and a lag, at rest.
fn plant_file(d: &Path, m: f64, lag: f64) -> String {
    let p = d.join(format!("p-{m}-{lag}.toml"));
    std::fs::write(
        &p,
        format!(
            "name = \"q\"\nmass = {m}\nforce_limit = 1e6\nlag = {lag}\n[sensor]\ndelay = true\nnoise = 1e-8\n"
        ),
    )
    .unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn simulate_and_analyze_share_one_definition_of_stable() {
    // loops on both sides of the boundary: the law's bandwidth raised until the delay and
    // the lag destabilize it; analyze's verdict and simulate's status agree, and the
    // simulated error of an unstable loop does grow (the second method)
    let d = dir("own-axis-stable");
    let mut seen = [false; 2];
    for (m, lag, wc) in [
        (2.5, 1e-4, 75.0),
        (2.5, 1e-4, 900.0),
        (0.5, 2e-4, 40.0),
        (0.5, 2e-4, 1500.0),
        (10.0, 0.0, 2500.0),
        (10.0, 0.0, 100.0),
    ] {
        let plant = plant_file(&d, m, lag);
        let wc = format!("{wc}");
        let a = json(&[
            "analyze", "--plant", &plant, "--wc", &wc, "-t", "5e-4", "-w", "300", "-f", "json",
        ]);
        let stable = a["sampled"]["stable"].as_bool().unwrap();
        let out = d.join(format!("run-{m}-{wc}"));
        let (code, _, err) = geso(&[
            "simulate",
            "--plant",
            &plant,
            "--wc",
            &wc,
            "--sample-time",
            "5e-4",
            "--bandwidth",
            "300",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(code == 0 || code == 1, "{err}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["stability"]["linear_stable"], stable, "{m} {lag} {wc}");
        let status = s["status"].as_str().unwrap();
        let max = s["axes"][0]["max_error_whole_run"].as_f64().unwrap();
        eprintln!("{m} {lag} {wc}: stable {stable}, {status}, max {max:.3e}");
        if stable {
            assert_eq!(status, "ok", "{m} {lag} {wc}: {s}");
            assert!(max < 1e-3, "{m} {lag} {wc}: {max}");
        } else {
            // the run stops when the error leaves the loop's range, or it has grown
            assert!(status == "unstable" || status == "diverged", "{status}");
            assert!(
                status == "diverged" || max > 1e-3,
                "{m} {lag} {wc}: an unstable loop whose error stays {max}"
            );
        }
        seen[stable as usize] = true;
    }
    assert_eq!(seen, [true, true]);
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn the_status_follows_the_linear_verdict() {
    use geso::closed_loop::RunStatus;
    use geso::control::ControllerKind;
    use geso::sampled_loop::PlantSummary;
    let s = |growing, linear| PlantSummary {
        controller: ControllerKind::Geso,
        axes: Vec::new(),
        diverged: false,
        message: None,
        samples: 100,
        saturated_samples: 0,
        growing,
        linear_stable: linear,
    };
    assert_eq!(s(true, Some(true)).status(), RunStatus::Ok);
    assert_eq!(s(false, Some(false)).status(), RunStatus::Unstable);
    assert_eq!(s(true, None).status(), RunStatus::Unstable);
    assert_eq!(s(false, None).status(), RunStatus::Ok);
}

#[test]
fn a_move_too_long_to_predict_for_every_design_is_refused_up_front() {
    // 20 s at 1e-5 s: 2e6 samples for each of 600 designs
    let d = dir("own-axis-long");
    let traj = d.join("long.csv");
    std::fs::write(&traj, "t,x\n0,0\n10,0.01\n20,0.01\n").unwrap();
    let (code, _, err) = geso(&[
        "tune",
        "--plant",
        &example("lm.toml"),
        "--trajectory",
        traj.to_str().unwrap(),
        "-t",
        "1e-5",
        "--max-order",
        "12",
        "--points",
        "50",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("beyond the prediction budget"), "{err}");
    std::fs::remove_dir_all(d).unwrap();
}
