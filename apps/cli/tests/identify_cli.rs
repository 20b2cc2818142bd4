//! End-to-end: `geso identify --design-experiment` from the engineer's guesses, `geso
//! simulate` along it on the linear-motor example (the "real" axis, whose values the
//! identification is not given), `geso identify` of the trace into a plant file, `geso tune`
//! on that file (its eps range from the identified mass), and the tuned design simulated on
//! the real axis beside tune's prediction; and the refusals.

mod common;

use common::{dir as temp, geso};
use std::path::Path;

fn plant() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/linear-motor/lm.toml")
        .to_str()
        .unwrap()
        .to_string()
}

#[test]
fn experiment_simulate_identify_simulate() {
    let dir = temp("identify-e2e");
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    // the engineer's guesses: 2.3 kg (the axis has 2.5), the drive's 80 N
    let (code, out, err) = geso(&[
        "identify",
        "--design-experiment",
        "--mass",
        "2.3",
        "--force-limit",
        "80",
        "--duration",
        "2",
        "-o",
        &p("exp.csv"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("the sensor noise alone leaves the mass"),
        "{out}"
    );
    let (code, _, err) = geso(&[
        "simulate",
        "--plant",
        &plant(),
        "--trajectory",
        &p("exp.csv"),
        "--out",
        &p("run"),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = geso(&[
        "identify",
        "--data",
        &p("run/trace.csv"),
        "--ripple-period",
        "0.008",
        "--harmonics",
        "1",
        "--force-limit",
        "80",
        "-o",
        &p("identified.toml"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("the reference as instrument"), "{out}");
    assert!(out.contains("verdict: the model is not rejected"), "{out}");
    let text = std::fs::read_to_string(dir.join("identified.toml")).unwrap();
    let file: toml::Value = toml::from_str(&text).unwrap();
    // lm.toml: 2.5 kg, 10 N s/m, lag 1e-4 s, one-sample delay
    let mass = file["mass"].as_float().unwrap();
    assert!((mass - 2.5).abs() < 0.025, "{mass}");
    let lag = file["lag"].as_float().unwrap();
    assert!((lag - 1e-4).abs() < 1e-5, "{lag}");
    assert_eq!(file["sensor"]["delay"].as_integer(), Some(1));
    let interval = file["identified"]["mass"].as_array().unwrap();
    assert!(interval[0].as_float().unwrap() < 2.5 && 2.5 < interval[1].as_float().unwrap());
    let (code, _, err) = geso(&[
        "simulate",
        "--plant",
        &p("identified.toml"),
        "--trajectory",
        &p("exp.csv"),
        "--out",
        &p("run2"),
    ]);
    assert_eq!(code, 0, "the identified plant file runs: {err}");
    // tune on the identified file: the eps range from its mass interval, said so
    let traj = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/linear-motor/move.csv")
        .to_str()
        .unwrap()
        .to_string();
    let (code, out, err) = geso(&[
        "tune",
        "--plant",
        &p("identified.toml"),
        "--trajectory",
        &traj,
        "-t",
        "5e-4",
        "--max-order",
        "3",
        "--points",
        "10",
        "-f",
        "json",
        "-o",
        &p("design.json"),
    ]);
    assert_eq!(code, 0, "{err}");
    let t: serde_json::Value = serde_json::from_str(&out).unwrap();
    let source = t["sources"]["eps_range"]["source"].as_str().unwrap();
    assert!(source.contains("identified.mass"), "{source}");
    let range = [
        interval[0].as_float().unwrap(),
        interval[1].as_float().unwrap(),
    ];
    let expected = geso::analysis::tune::identified_eps_range(mass, mass, range, 0.0);
    assert_eq!(t["eps_range"][0].as_f64().unwrap(), expected[0]);
    assert_eq!(t["eps_range"][1].as_f64().unwrap(), expected[1]);
    assert!(expected[0] < 1.0 && 1.0 < expected[1] && expected[1] < 1.1);
    let predicted = t["predicted_move_rms_error"].as_f64().unwrap();
    // a gain ripple in the file widens the range by its 1 +- sum |g|
    let mut rippled = std::fs::read_to_string(dir.join("identified.toml")).unwrap();
    rippled.push_str("\n[[disturbance.gain_ripple]]\namplitude = 0.003\nperiod = 0.016\n\n[[disturbance.gain_ripple]]\namplitude = -0.001\nperiod = 0.008\n");
    std::fs::write(dir.join("rippled.toml"), rippled).unwrap();
    let (code, out, err) = geso(&[
        "tune",
        "--plant",
        &p("rippled.toml"),
        "--max-order",
        "2",
        "--points",
        "4",
        "--speed",
        "0.1",
        "-f",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let t: serde_json::Value = serde_json::from_str(&out).unwrap();
    let source = t["sources"]["eps_range"]["source"].as_str().unwrap();
    assert!(
        source.contains("times 1 +- 0.004 for the gain ripple"),
        "{source}"
    );
    let expected = geso::analysis::tune::identified_eps_range(mass, mass, range, 0.004);
    assert_eq!(t["eps_range"][0].as_f64().unwrap(), expected[0]);
    assert_eq!(t["eps_range"][1].as_f64().unwrap(), expected[1]);
    // --eps-range given wins
    let (code, out, err) = geso(&[
        "tune",
        "--plant",
        &p("identified.toml"),
        "--max-order",
        "2",
        "--points",
        "4",
        "--eps-range",
        "0.7,1.4",
        "--speed",
        "0.1",
        "-f",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let given: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(given["sources"]["eps_range"]["source"], "flag --eps-range");
    assert_eq!(given["eps_range"][1].as_f64().unwrap(), 1.4);
    // the tuned design on the real axis, along the move: within 20 % of tune's prediction;
    // the axis's controller now assumes the identified mass (the design's input gain)
    let real = std::fs::read_to_string(plant()).unwrap().replacen(
        "\nmass = ",
        &format!("\nnominal_mass = {mass:?}\nmass = "),
        1,
    );
    std::fs::write(dir.join("real.toml"), real).unwrap();
    let (code, _, err) = geso(&[
        "simulate",
        "--plant",
        &p("real.toml"),
        "--design",
        &p("design.json"),
        "--trajectory",
        &traj,
        "--out",
        &p("run3"),
    ]);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run3/summary.json")).unwrap())
            .unwrap();
    let simulated = summary["axes"][0]["rms_error"].as_f64().unwrap();
    eprintln!(
        "the real axis: simulated / predicted = {}",
        simulated / predicted
    );
    assert!(
        (simulated / predicted - 1.0).abs() < 0.2,
        "simulated {simulated} vs predicted {predicted}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_requests_exit_2_naming_the_value() {
    let dir = temp("identify-bad");
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    std::fs::write(dir.join("short.csv"), "t,u,y\n0,1,0\n1e-4,2,1e-9\n").unwrap();
    let (code, _, err) = geso(&["identify", "--data", &p("short.csv")]);
    assert_eq!(code, 2);
    assert!(
        err.contains("2 samples: an identification needs at least 1000"),
        "{err}"
    );
    let (code, _, err) = geso(&["identify", "--data", &p("short.csv"), "--confidence", "1.5"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--confidence: confidence = 1.5: must be in [0.5, 0.999]"),
        "{err}"
    );
    let (code, _, err) = geso(&["identify", "--data", &p("short.csv"), "--columns", "t,u"]);
    assert_eq!(code, 2);
    assert!(err.contains("give 3 or 4 column names"), "{err}");
    let (code, _, err) = geso(&["identify", "--data", &p("missing.csv")]);
    assert_eq!(code, 2);
    assert!(err.contains("--data"), "{err}");
    // a folder as the output is not replaced
    std::fs::create_dir_all(dir.join("folder.toml")).unwrap();
    let (code, _, err) = geso(&[
        "identify",
        "--data",
        &p("short.csv"),
        "--force-limit",
        "80",
        "-o",
        &p("folder.toml"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is a folder"), "{err}");
    assert!(dir.join("folder.toml").is_dir());
    // a plant file needs the drive's force limit: the record's peak is only a lower bound
    let (code, _, err) = geso(&["identify", "--data", &p("short.csv"), "-o", &p("a.toml")]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--force-limit: the plant file (--out) needs the drive's force limit"),
        "{err}"
    );
    assert!(!dir.join("a.toml").exists());
    let (code, _, err) = geso(&["identify", "--design-experiment", "-o", &p("e.csv")]);
    assert_eq!(code, 2);
    assert!(
        err.contains("give --mass M (kg) and --force-limit F (N), or --plant FILE"),
        "{err}"
    );
    let (code, _, err) = geso(&[
        "identify",
        "--design-experiment",
        "--mass",
        "2",
        "--force-limit",
        "50",
        "--travel",
        "5",
        "-o",
        &p("e.csv"),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--travel: travel = 5: must be in (0, 2] m"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A record's values beyond its ranges, a duplicated column, and an input gain at the
/// edge of the doubles: exit 2 with one line naming the value, never a non-finite or
/// 300-digit number.
#[test]
fn hostile_records_exit_2_in_exponent_form() {
    let dir = temp("identify-hostile");
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let rows = |force: f64, time0: f64| -> String {
        let mut s = String::from("t,u,y\n");
        for k in 0..1200 {
            let u = if k == 600 {
                force
            } else {
                (k as f64 * 0.1).sin()
            };
            s.push_str(&format!(
                "{},{u},{}\n",
                time0 + k as f64 * 1e-4,
                1e-6 * k as f64
            ));
        }
        s
    };
    std::fs::write(dir.join("huge.csv"), rows(1e150, 0.0)).unwrap();
    let (code, _, err) = geso(&["identify", "--data", &p("huge.csv")]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("row 602, column \"u\": 1e150 is outside [-1e9, 1e9] N"),
        "{err}"
    );
    std::fs::write(dir.join("late.csv"), rows(1.0, 1e300)).unwrap();
    let (code, _, err) = geso(&["identify", "--data", &p("late.csv")]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is outside [-1e9, 1e9] s"), "{err}");
    assert!(err.len() < 200, "{err}");
    std::fs::write(dir.join("twice.csv"), "t,u,y,u\n0,1,0,2\n").unwrap();
    let (code, _, err) = geso(&["identify", "--data", &p("twice.csv")]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the header names the column \"u\" 2 times (fields 2, 4)"),
        "{err}"
    );
    // an experiment: the axis may not be named t, and it stays within what simulate runs
    let experiment = |extra: &[&str]| {
        let out = p("e.csv");
        let mut args = vec![
            "identify",
            "--design-experiment",
            "--mass",
            "2",
            "--force-limit",
            "50",
            "-o",
            &out,
        ];
        args.extend_from_slice(extra);
        geso(&args)
    };
    let (code, _, err) = experiment(&["--name", "t"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not t (the time column"), "{err}");
    let (code, _, err) = experiment(&["--duration", "61"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("at most 6e5 samples"), "{err}");
    assert!(!dir.join("e.csv").exists());
    std::fs::write(dir.join("ok.csv"), rows(1.0, 0.0)).unwrap();
    // an option of another mode is refused, not ignored
    for (args, needle) in [
        (
            vec!["--data", "ok.csv", "--input-gain", "-5"],
            "--input-gain: goes with --trace (this is --data",
        ),
        (
            vec!["--data", "ok.csv", "--travel", "-5"],
            "--travel: goes with --design-experiment",
        ),
        (
            vec!["--trace", "ok.csv", "--columns", "t,u,y", "-o", "x.toml"],
            "--out: goes with --data or --design-experiment (this is --trace",
        ),
    ] {
        let args: Vec<String> = std::iter::once("identify".to_string())
            .chain(args.iter().map(|a| {
                if a.ends_with(".csv") || a.ends_with(".toml") {
                    p(a)
                } else {
                    a.to_string()
                }
            }))
            .collect();
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = geso(&refs);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert!(!dir.join("x.toml").exists());
    for gain in ["5e-324", "1e-300", "1e7"] {
        let (code, _, err) = geso(&[
            "identify",
            "--trace",
            &p("ok.csv"),
            "--columns",
            "t,u,y",
            "--input-gain",
            gain,
        ]);
        assert_eq!(code, 2, "{gain}: {err}");
        assert!(
            err.contains(&format!("--input-gain {gain}: must be in [1e-6, 1e6]")),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs each command, each expected to succeed.
fn all_succeed(steps: &[&[&str]]) {
    for args in steps {
        let (code, _, err) = geso(args);
        assert_eq!(code, 0, "{args:?}: {err}");
    }
}

/// `geso identify --design-experiment --plant PLANT` (with `options`, into DIR/exp.csv) and
/// `geso simulate` of the plant along it (its `--sample-time` as given, into DIR/run).
fn record_experiment(dir: &Path, plant: &str, options: &[&str]) {
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let (exp, run) = (p("exp.csv"), p("run"));
    let mut design = vec![
        "identify",
        "--design-experiment",
        "--plant",
        plant,
        "-o",
        &exp,
    ];
    design.extend(options);
    let mut simulate = vec![
        "simulate",
        "--plant",
        plant,
        "--trajectory",
        &exp,
        "--out",
        &run,
    ];
    if let Some(k) = options.iter().position(|o| *o == "--sample-time") {
        simulate.extend(&options[k..k + 2]);
    }
    all_succeed(&[&design, &simulate]);
}

/// The documented flow on a plant whose axis is not named `x`: the experiment's column is
/// the plant's axis, the trace's axis names the identified file's, and the identified file
/// is tuned along a move and simulated with the tuned design.
#[test]
fn the_documented_flow_runs_on_a_plant_not_named_x() {
    let dir = temp("identify-named");
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let carriage = std::fs::read_to_string(plant()).unwrap().replacen(
        "name = \"x\"",
        "name = \"carriage\"",
        1,
    );
    std::fs::write(dir.join("carriage.toml"), carriage).unwrap();
    record_experiment(&dir, &p("carriage.toml"), &["--duration", "2"]);
    let header = std::fs::read_to_string(dir.join("exp.csv")).unwrap();
    assert!(
        header.contains("\nt,carriage,carriage_vel,carriage_acc\n"),
        "{}",
        &header[..200]
    );
    // the force limit from the plant file, the name from the trace
    let (code, out, err) = geso(&[
        "identify",
        "--data",
        &p("run/trace.csv"),
        "--ripple-period",
        "0.008",
        "--harmonics",
        "1",
        "--plant",
        &p("carriage.toml"),
        "-o",
        &p("identified.toml"),
        "--figures",
        &p("fig"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("wrote fit.png, residual_position.png, residual_velocity.png, spectrum.png, response.png, fit.json in"),
        "{out}"
    );
    for f in [
        "fit.png",
        "residual_position.png",
        "residual_velocity.png",
        "spectrum.png",
        "response.png",
    ] {
        let bytes = std::fs::read(dir.join("fig").join(f)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000, "{f}");
    }
    let pic: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("fig/fit.json")).unwrap()).unwrap();
    assert!(pic["by_position"].as_array().unwrap().len() > 50);
    let file: toml::Value =
        toml::from_str(&std::fs::read_to_string(dir.join("identified.toml")).unwrap()).unwrap();
    assert_eq!(file["name"].as_str(), Some("carriage"));
    assert_eq!(file["force_limit"].as_float(), Some(80.0));
    let moves = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/linear-motor/move.csv"),
    )
    .unwrap()
    .replace("t,x,x_vel,x_acc", "t,carriage,carriage_vel,carriage_acc");
    std::fs::write(dir.join("move.csv"), moves).unwrap();
    let steps: [&[&str]; 2] = [
        &[
            "tune",
            "--plant",
            &p("identified.toml"),
            "--trajectory",
            &p("move.csv"),
            "-t",
            "5e-4",
            "--max-order",
            "2",
            "--points",
            "4",
            "-o",
            &p("design.json"),
        ],
        &[
            "simulate",
            "--plant",
            &p("identified.toml"),
            "--design",
            &p("design.json"),
            "--trajectory",
            &p("move.csv"),
            "--out",
            &p("run2"),
        ],
    ];
    all_succeed(&steps);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A plant file whose identification its data reject is refused by `analyze` and `tune`
/// (exit 1, naming the flag), and analysed with `--accept-rejected`, which the sources say.
#[test]
fn a_rejected_identification_is_refused_unless_accepted() {
    let dir = temp("identify-rejected");
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let mut text = std::fs::read_to_string(plant()).unwrap();
    text.push_str("\n[identified]\nmethod = \"test\"\nconfidence = 0.95\nsamples = 40000\nsample_time = 1e-4\nmass = [2.45, 2.55]\nmodel_test_p = 0.002\n");
    std::fs::write(dir.join("rejected.toml"), &text).unwrap();
    for command in ["analyze", "tune"] {
        let args = [
            command,
            "--plant",
            &p("rejected.toml"),
            "--speed",
            "0.1",
            "-t",
            "5e-4",
        ];
        let (code, _, err) = geso(&args);
        assert_eq!(code, 1, "{command}: {err}");
        assert!(
            err.contains("the model test rejects it (identified.model_test_p = 0.002 < 0.01)")
                && err.contains("--accept-rejected"),
            "{command}: {err}"
        );
        let mut accepted = args.to_vec();
        accepted.extend(["--accept-rejected", "--max-order", "2", "--points", "4"]);
        if command == "analyze" {
            accepted.truncate(args.len() + 1);
        }
        let (code, out, err) = geso(&accepted);
        assert_eq!(code, 0, "{command}: {err}");
        assert!(
            out.contains("rejected by its data, accepted (flag --accept-rejected"),
            "{command}: {out}"
        );
    }
    // not rejected: no flag needed
    let fine = text.replace("model_test_p = 0.002", "model_test_p = 0.3");
    std::fs::write(dir.join("fine.toml"), fine).unwrap();
    let (code, _, err) = geso(&[
        "analyze",
        "--plant",
        &p("fine.toml"),
        "--speed",
        "0.1",
        "-t",
        "5e-4",
    ]);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `geso tune` warns, with the ratio and the cause, when its simulation of the pick is more
/// than twice its prediction (here the move saturates a 4 N drive); a plant file whose
/// substeps run out names the term that sets them (a lag of 3.6e-12 s, not the damping).
#[test]
fn tune_warns_and_messages_name_the_real_cause() {
    let dir = temp("identify-told");
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let lm = std::fs::read_to_string(plant()).unwrap();
    let weak = lm.replacen("force_limit = 80.0", "force_limit = 4.0", 1);
    assert_ne!(weak, lm);
    std::fs::write(dir.join("weak.toml"), weak).unwrap();
    let traj = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/linear-motor/move.csv")
        .to_str()
        .unwrap()
        .to_string();
    let args = [
        "tune",
        "--plant",
        &p("weak.toml"),
        "--trajectory",
        &traj,
        "-t",
        "5e-4",
        "--max-order",
        "2",
        "--points",
        "4",
    ];
    let (code, out, err) = geso(&args);
    assert_eq!(code, 0, "{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("warning: the pick's simulated RMS error is"))
        .unwrap_or_else(|| panic!("{out}"));
    let ratio: f64 = line.split_whitespace().nth(7).unwrap().parse().unwrap();
    assert!(
        ratio > 2.0 && line.contains("the run saturated in"),
        "{line}"
    );
    let mut json = args.to_vec();
    json.extend(["-f", "json"]);
    let (code, out, err) = geso(&json);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["warnings"].as_array().unwrap().len(), 1, "{out}");
    assert!(
        err.contains("warning: the pick's simulated RMS error is"),
        "{err}"
    );
    // an identified noise of 0 on a plant without forces: the move's own error ranks them
    let quiet: String = lm
        .replacen("noise = 5e-9", "noise = 0.0", 1)
        .split("[[disturbance.ripple]]")
        .next()
        .unwrap()
        .to_string();
    std::fs::write(dir.join("quiet.toml"), quiet).unwrap();
    let (code, _, err) = geso(&[
        "tune",
        "--plant",
        &p("quiet.toml"),
        "--trajectory",
        &traj,
        "-t",
        "5e-4",
        "--max-order",
        "2",
        "--points",
        "4",
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = geso(&[
        "tune",
        "--plant",
        &p("quiet.toml"),
        "--speed",
        "0.1",
        "-t",
        "5e-4",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("no sensor noise, no disturbance force and no move"),
        "{err}"
    );
    // the substeps' cause
    let short = lm.replacen("lag = 1e-4", "lag = 3.6e-12", 1);
    assert_ne!(short, lm);
    std::fs::write(dir.join("short.toml"), short).unwrap();
    let (code, _, err) = geso(&[
        "simulate",
        "--plant",
        &p("short.toml"),
        "--trajectory",
        &traj,
        "--out",
        &p("run"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("the rate is the current loop's 1 / lag"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--trace` on the linear-motor axis at 2 kHz (one sample late, a 0.1 ms lag), its
/// observer given the true mass: with --plant the fit holds the file's delay and lag and
/// its interval holds eps = 1, which the report says it used.
#[test]
fn trace_takes_the_delay_and_the_lag_from_the_plant_file() {
    let dir = temp("identify-trace-lm");
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    record_experiment(
        &dir,
        &plant(),
        &["--sample-time", "5e-4", "--duration", "4"],
    );
    let (code, out, err) = geso(&[
        "identify",
        "--trace",
        &p("run/trace.csv"),
        "--plant",
        &plant(),
    ]);
    assert_eq!(code, 0, "{err}");
    let [eps, lo, hi] = eps_row(&out, "x").unwrap_or_else(|| panic!("{out}"));
    eprintln!("lm at 2 kHz: eps {eps} in [{lo}, {hi}]");
    assert!(lo <= 1.0 && 1.0 <= hi && (eps - 1.0).abs() < 0.01, "{out}");
    assert!(
        out.contains("delay 1 samples (--plant") && out.contains("lag 1e-4 s (--plant"),
        "{out}"
    );
    let (code, _, err) = geso(&[
        "identify",
        "--trace",
        &p("run/trace.csv"),
        "--plant",
        &plant(),
        "--delay",
        "9",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--delay 9: must be in 0..=8 samples"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The eps of the row of `axis` in `geso identify --trace`'s table, with its interval.
fn eps_row(out: &str, axis: &str) -> Option<[f64; 3]> {
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with(&format!("{axis} ")) && l.contains('['))?;
    let nums: Vec<f64> = line
        .split(|c: char| c.is_whitespace() || c == '[' || c == ']' || c == ',')
        .filter_map(|w| w.parse().ok())
        .collect();
    Some([nums[0], nums[1], nums[2]])
}

#[test]
fn trace_recovers_the_input_gain_error_of_the_stage() {
    // the built-in stage with its disturbances (ripple, commutation, cogging, lag, hose,
    // slope; quantization), 2 nm of sensor noise and every motor's gain 1.3 times the model's
    let dir = temp("identify-trace");
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let stage = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../stage-model/params/default.toml"),
    )
    .unwrap()
    .replace(
        "input_gain_error = [1.0, 1.0, 1.0]",
        "input_gain_error = [1.3, 1.3, 1.3]",
    )
    .replace("noise = 0.0 ", "noise = 2e-9 ");
    assert!(stage.contains("[1.3, 1.3, 1.3]") && stage.contains("2e-9"));
    std::fs::write(dir.join("stage.toml"), &stage).unwrap();
    let (code, _, err) = geso(&["simulate", "--config", &p("stage.toml"), "--out", &p("run")]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = geso(&[
        "identify",
        "--trace",
        &p("run/trace.csv"),
        "--config",
        &p("stage.toml"),
    ]);
    assert_eq!(code, 0, "{err}");
    let [eps, lo, hi] = eps_row(&out, "y").unwrap_or_else(|| panic!("{out}"));
    assert!((eps / 1.3 - 1.0).abs() < 0.02, "{out}");
    // the paper's move is along y: x and phi hold still and are refused, not guessed
    assert!(out.contains("x      not estimated: no excitation"), "{out}");
    assert!(eps_row(&out, "phi").is_none(), "{out}");
    // the second method: least squares of the true acceleration on the command and the same
    // rest terms (the stage's ripple, commutation and cogging make the gain the observer
    // sees differ from 1.3 a little): inside the interval
    let text = std::fs::read_to_string(dir.join("run/trace.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (iu, ia, iv, iq) = (col("tau_r_y"), col("qdd_y"), col("qd_y"), col("q_y"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
        .collect();
    let x: Vec<[f64; 4]> = rows[200..]
        .iter()
        .map(|r| [r[iu] / 8.0, 1.0, r[iv], r[iq]])
        .collect();
    let target: Vec<f64> = rows[200..].iter().map(|r| r[ia]).collect();
    let xtx = nalgebra::Matrix4::from_fn(|i, j| x.iter().map(|r| r[i] * r[j]).sum::<f64>());
    let xty = nalgebra::Vector4::from_fn(|i, _| x.iter().zip(&target).map(|(r, t)| r[i] * t).sum());
    let effective = xtx.lu().solve(&xty).unwrap()[0];
    eprintln!("trace: eps {eps} in [{lo}, {hi}]; the true acceleration's gain {effective}");
    assert!(lo < effective && effective < hi, "{effective} vs {out}");
    // a firmware log of the same axis, its columns named, the model's mass given
    let mut log = String::from("# a firmware log\ntime,cmd,dist,pos,ref\n");
    let h = |n: &str| col(n);
    for r in &rows {
        log.push_str(&format!(
            "{},{},{},{},{}\n",
            r[h("t")],
            r[h("tau_r_y")],
            r[h("f_hat_y")],
            r[h("y_y")],
            r[h("q_ref_y")]
        ));
    }
    std::fs::write(dir.join("log.csv"), log).unwrap();
    let (code, out, err) = geso(&[
        "identify",
        "--trace",
        &p("log.csv"),
        "--columns",
        "time,cmd,dist,pos,ref",
        "--axis",
        "y",
        "--mass",
        "8",
    ]);
    assert_eq!(code, 0, "{err}");
    let [from_log, ..] = eps_row(&out, "y").unwrap_or_else(|| panic!("{out}"));
    // the log's velocity is the position's difference, not the observer's estimate
    assert!(
        (from_log - eps).abs() < 0.3 * (hi - lo),
        "{from_log} vs {eps}"
    );
    // refusals: one gain for three axes; no axis estimated is exit 1
    let (code, _, err) = geso(&["identify", "--trace", &p("run/trace.csv"), "--mass", "8"]);
    assert_eq!(code, 2);
    assert!(err.contains("choose one with --axis"), "{err}");
    let (code, _, err) = geso(&["identify", "--trace", &p("run/trace.csv"), "--axis", "x"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no axis's eps could be estimated"), "{err}");
    let (code, _, err) = geso(&["identify", "--trace", &p("run/trace.csv"), "--axis", "z"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--axis \"z\": the trace has the axes x, y, phi"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
