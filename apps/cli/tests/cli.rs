//! End-to-end tests of `geso design`: output fields, formats and bad-input handling.

use std::process::Command;

fn geso(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_geso"))
        .args(args)
        .output()
        .expect("run geso");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn json_has_the_documented_fields() {
    let (code, out, err) = geso(&[
        "design",
        "--order",
        "5",
        "--axes",
        "3",
        "--bandwidth",
        "300",
        "--sample-time",
        "1e-4",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["order"], 5);
    assert_eq!(v["axes"], 3);
    assert_eq!(v["poles"].as_array().unwrap().len(), 3);
    assert_eq!(v["poles"][0][0][0], -300.0);
    assert_eq!(v["gains"][1].as_array().unwrap().len(), 7);
    assert_eq!(v["gains"][1][0], 2100.0);
    for key in [
        "lambda_max_p",
        "lambda_min_q",
        "alpha",
        "radius_lyapunov",
        "radius_alpha",
        "radius_ultimate",
        "holds",
        "component_worst_case",
    ] {
        assert!(!v["bound"][key].is_null(), "bound.{key} missing");
    }
    assert_eq!(v["bound"]["holds"], true);
    assert_eq!(
        v["bound"]["component_worst_case"][2]
            .as_array()
            .unwrap()
            .len(),
        7
    );
    for key in ["phi", "gamma", "gains", "poles_z"] {
        assert!(!v["discrete"][key].is_null(), "discrete.{key} missing");
    }
    let z = v["discrete"]["poles_z"][0][0][0].as_f64().unwrap();
    assert!((z - (-0.03f64).exp()).abs() < 1e-15);
}

#[test]
fn poles_toml_and_table() {
    let (code, out, err) = geso(&[
        "design",
        "-m",
        "2",
        "-n",
        "1",
        "--poles",
        "-100,-120+30i,-120-30i,-150",
        "--format",
        "toml",
    ]);
    assert_eq!(code, 0, "{err}");
    let d: observer_design::Design = toml::from_str(&out).unwrap();
    assert_eq!(d.poles[0].len(), 4);
    // gains are the coefficients of (s+100)(s+150)(s^2+240 s+15300)
    assert!((d.gains[0][0] - 490.0).abs() < 1e-12);
    let (code, out, _) = geso(&["design"]);
    assert_eq!(code, 0);
    assert!(out.contains("proven ultimate radius"));
    assert!(out.contains("r_P >= r_alpha: holds"));
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let cases: &[(&[&str], &str)] = &[
        (&["design", "--order", "0"], "m >= 1"),
        (&["design", "--bandwidth", "-3"], "-3"),
        (&["design", "--bandwidth", "nan"], "NaN"),
        (
            &["design", "--poles", "-1,2,-3,-4,-5,-6,-7"],
            "real part must be < 0",
        ),
        (
            &["design", "--poles", "-1+2i,-1,-1,-1,-1,-1,-1"],
            "conjugate",
        ),
        (&["design", "--poles", "-1,-2"], "2 poles given"),
        (&["design", "--kappa", "-1"], "kappa"),
        (
            &["design", "--sample-time", "0"],
            "--sample-time 0: must be in",
        ),
        (&["design", "--input-gain", "1,2"], "one per axis"),
        (&["design", "--input-gain", "0"], "|beta| must be in"),
        (
            &["design", "--axes", "0"],
            "--axes 0: must be an integer in 1..=16",
        ),
        (&["design", "--format", "xml"], "xml"),
        (
            &["design", "--bandwidth", "10", "--poles", "-1"],
            "cannot be used with",
        ),
        (&["design", "--what"], "--what"),
    ];
    for (args, needle) in cases {
        let (code, out, err) = geso(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?} wrote to stdout");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn help_documents_units() {
    let (code, out, _) = geso(&["design", "--help"]);
    assert_eq!(code, 0);
    for unit in ["rad/s", "seconds", "1/kg"] {
        assert!(out.contains(unit), "help lacks {unit}");
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("geso-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn simulate_writes_summary_trace_and_figures() {
    let dir = temp_dir("sim");
    let (code, out, err) = geso(&[
        "simulate",
        "--scenario",
        "paper",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("GESO vs PD+FF"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for axis in ["x", "y", "phi"] {
        for key in [
            "rms_error",
            "max_error",
            "peak_force",
            "max_velocity_error",
            "max_disturbance_error",
        ] {
            assert!(v[axis][key].as_f64().is_some(), "{axis}.{key}");
        }
    }
    // one status field: `diverged` beside `status` once read false beside "saturated"
    assert_eq!(v["status"], "ok");
    assert!(v.get("diverged").is_none());
    assert!(v["comparison"]["pdff_over_geso"].as_f64().unwrap() > 100.0);
    let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    assert_eq!(trace.lines().count(), 15001);
    assert!(!trace.contains("NaN"));
    for fig in ["fig3_eps.png", "fig4_geso_vs_pdff.png", "fig5_signals.png"] {
        let bytes = std::fs::read(dir.join(fig)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{fig}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_paper_setup_peaks_and_the_clutch_removes_the_peak() {
    let dir = temp_dir("paper-setup");
    let (code, out, err) = geso(&[
        "simulate",
        "--setup",
        "paper",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("with the clutch"), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["setup"], "paper");
    // the 10 um initial estimation error peaks the force (28.6 N measured) on top of the
    // 6.1 N of the move; the clutch keeps it at the move's
    let peak = v["y"]["peak_force"].as_f64().unwrap();
    let clutched = v["clutched"]["peak_force"].as_f64().unwrap();
    assert!(peak > 20.0 && clutched < 7.0, "{peak} vs {clutched}");
    for fig in ["fig5_signals.png", "fig5_clutch.png"] {
        let bytes = std::fs::read(dir.join(fig)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{fig}");
    }
    // a continuous-time law needs the continuous-time observer
    let (code, _, err) = geso(&[
        "simulate",
        "--timing",
        "continuous",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("--timing continuous"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_writes_tables_and_rejects_bad_values_before_writing() {
    let dir = temp_dir("sweep");
    let (code, _, err) = geso(&[
        "sweep",
        "order",
        "--values",
        "2,0",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--values 0:"), "{err}");
    assert!(!dir.exists(), "nothing is written on bad input");
    let (code, out, err) = geso(&[
        "sweep",
        "bandwidth",
        "--values",
        "200,400",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("| 200 |") && out.contains("| 400 |"));
    let csv = std::fs::read_to_string(dir.join("sweep_bandwidth.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(dir.join("sweep_bandwidth.md").exists() && dir.join("sweep_bandwidth.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_bad_config_exits_2() {
    let dir = temp_dir("badcfg");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("stage.toml");
    // a partial file keeps the defaults, so only a bad value or an unknown key fails
    std::fs::write(&cfg, "[mover]\nmass = -8.0\n").unwrap();
    let (code, _, err) = geso(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("stage.toml") && err.contains("mover.mass = -8"),
        "{err}"
    );
    assert!(!dir.join("o").exists());
    std::fs::write(&cfg, "[sensor]\nbogus = 1\n").unwrap();
    let (code, _, err) = geso(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("unknown field `bogus`"), "{err}");
    let (code, _, err) = geso(&["simulate", "--sample-time", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("--sample-time 0"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The body of an insta snapshot of the tests crate (after its `---` header).
fn snapshot(name: &str) -> String {
    let text = std::fs::read_to_string(format!(
        "{}/../../tests/tests/snapshots/codegen_snapshots__{name}.snap",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let body = text.splitn(3, "---\n").nth(2).unwrap();
    body.to_string()
}

#[test]
fn codegen_writes_the_snapshot_source() {
    let dir = temp_dir("codegen");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("observer.rs");
    let paper = [
        "codegen",
        "-m",
        "5",
        "-n",
        "3",
        "-t",
        "1e-4",
        "--name",
        "PaperObserver",
    ];
    let (code, stdout, err) = geso(&[&paper[..], &["-o", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("90 multiplications"), "{stdout}");
    let golden = snapshot("paper_m5_f64");
    assert_eq!(
        std::fs::read_to_string(&out).unwrap().trim_end(),
        golden.trim_end()
    );
    let (code, f32_src, err) = geso(&[&paper[..], &["--float", "f32"]].concat());
    assert_eq!(code, 0, "{err}");
    assert_eq!(f32_src.trim_end(), snapshot("paper_m5_f32").trim_end());
    // f32 out of range: T^i for T = 1e-7 s and i = 13 cannot be written as f32 factors
    let (code, _, err) = geso(&[
        "codegen", "-m", "12", "-n", "1", "-w", "5e4", "-t", "1e-7", "--float", "f32",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("outside the normal f32 range"), "{err}");
    // bad input: nothing written, the old file stays
    let (code, _, err) = geso(&[
        "codegen",
        "-m",
        "5",
        "--name",
        "x y",
        "-t",
        "1e-4",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert_eq!(
        std::fs::read_to_string(&out).unwrap().trim_end(),
        golden.trim_end()
    );
    let (code, _, err) = geso(&["codegen", "-m", "5"]);
    assert_eq!(code, 2);
    assert!(err.contains("--sample-time is required"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bound_reports_every_bound_in_order() {
    let (code, out, err) = geso(&[
        "bound",
        "-m",
        "3",
        "-n",
        "2",
        "-p",
        "-40,-30+20i,-30-20i,-60,-80",
        "-f",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["r_p"].as_f64().unwrap() >= v["r_alpha"].as_f64().unwrap());
    for ax in v["axes"].as_array().unwrap() {
        let get = |k: &str| -> Vec<f64> {
            ax[k]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (ell, exact, sim) = (get("ellipsoid"), get("exact"), get("simulated"));
        assert_eq!(ell.len(), 5);
        for j in 0..5 {
            // certified >= exact >= simulated, and the simulation nearly attains the exact value
            assert!(ell[j] >= exact[j] * (1.0 - 1e-9), "component {j}");
            assert!(exact[j] >= sim[j] * (1.0 - 1e-9), "component {j}");
            assert!(
                sim[j] >= 0.99 * exact[j],
                "component {j}: {} vs {}",
                sim[j],
                exact[j]
            );
        }
        assert!(ax["tracking_worst_case"].as_f64().unwrap() > 0.0);
    }
    let (code, out, _) = geso(&["bound", "-m", "2", "-n", "1"]);
    assert_eq!(code, 0);
    assert!(out.contains("ellip/exact") && out.contains("tracking error of law (10)"));
    let (code, _, err) = geso(&["bound", "--kd", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("--kd 0"), "{err}");
}

#[cfg(feature = "lmi")]
#[test]
fn bound_with_lmi_adds_the_optimal_certificates() {
    let (code, out, err) = geso(&["bound", "-m", "5", "-n", "1", "-f", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let c = &v["axes"][0]["certificates"];
    let f = |k: &str| c[k].as_f64().unwrap();
    assert!((f("r_p_min") - f("r_p_identity")).abs() <= 1e-5 * f("r_p_identity"));
    assert!(f("proven_min") <= f("proven_identity"));
    assert!(f("proven_min") < 0.5 * f("proven_identity"), "{}", c);
}

#[cfg(feature = "lmi")]
#[test]
fn design_synthesize_lmi_gives_a_design_in_the_region() {
    let (code, out, err) = geso(&[
        "design",
        "--synthesize",
        "lmi",
        "--alpha-min",
        "100",
        "--disk",
        "300",
        "-t",
        "1e-4",
        "-f",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let d: observer_design::Design = serde_json::from_str(&out).unwrap();
    assert_eq!((d.order, d.axes), (5, 3));
    assert!(d.discrete.is_some());
    for p in d.poles[0].as_slice() {
        assert!(
            p.re <= -100.0 * (1.0 - 1e-6) && p.norm() <= 300.0 * (1.0 + 1e-6),
            "{p}"
        );
    }
    assert!(err.contains("certified bound"), "{err}");
    // the same synthesis straight into generated code: stdout is the code, the
    // certificate goes to stderr
    let (code, out, err) = geso(&[
        "codegen",
        "--synthesize",
        "lmi",
        "--alpha-min",
        "100",
        "-n",
        "1",
        "-t",
        "1e-4",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("pub struct StageObserver") && !out.contains("certified"));
    assert!(err.contains("certified bound"), "{err}");
    // bad region: exit 2 naming the flags, nothing on stdout
    let (code, out, err) = geso(&["design", "--synthesize", "lmi", "--alpha-min", "400"]);
    assert_eq!((code, out.as_str()), (2, ""));
    assert!(
        err.contains("--alpha-min 400: must be in [--disk / 1e3, --disk)"),
        "{err}"
    );
}

#[cfg(not(feature = "lmi"))]
#[test]
fn design_synthesize_lmi_without_the_feature_says_how_to_get_it() {
    let (code, out, err) = geso(&["design", "--synthesize", "lmi"]);
    assert_eq!((code, out.as_str()), (2, ""));
    assert!(err.contains("--features lmi"), "{err}");
}

#[test]
fn a_step_over_twice_the_current_lag_is_refused_only_for_the_joint_rk4() {
    // the stage weighs the currents' decay in closed form: a step of 20 time constants runs
    // without a word (its accuracy: `one_substep_stays_converged_with_a_current_loop_far_
    // faster_than_the_step` in closed_loop.rs)
    let dir = temp_dir("lag");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("fast_lag.toml");
    std::fs::write(
        &config,
        "[disturbances.current_lag]\ntime_constant = 5e-6\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let (code, _, err) = geso(&[
        "simulate",
        "--config",
        config.to_str().unwrap(),
        "--substeps",
        "1",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("warning"), "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(v["status"], "ok");
    // the continuous observer integrates the current loops by RK4: refused, nothing written
    let out_dir = dir.join("continuous");
    let (code, _, err) = geso(&[
        "simulate",
        "--config",
        config.to_str().unwrap(),
        "--substeps",
        "1",
        "--observer",
        "continuous",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--observer continuous") && err.contains("--substeps >= 10"),
        "{err}"
    );
    assert!(!out_dir.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// One design file from design to code: `geso design -o FILE` writes the versioned file
/// (its spec, gains, discrete data and bounds, no `null`), and `codegen`, `bound` and
/// `design` given `--design FILE` print exactly what the same flags print; a file that is
/// not versioned, of another version, edited, or given beside the flags is refused (exit 2).
#[test]
fn a_design_file_carries_the_design_to_every_command() {
    let dir = std::env::temp_dir().join(format!("geso-design-file-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let flags = [
        "-m",
        "3",
        "-n",
        "2",
        "--poles=-200,-250,-300+40i,-300-40i,-350",
        "-b",
        "0.5,2",
        "-t",
        "2e-4",
    ];
    for ext in ["json", "toml"] {
        let file = dir.join(format!("d.{ext}"));
        let f = file.to_str().unwrap();
        let mut args = vec!["design"];
        args.extend(flags);
        args.extend(["-o", f]);
        let (code, out, err) = geso(&args);
        assert_eq!((code, out), (0, format!("wrote {f}\n")), "{err}");
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            text.contains("format_version") && !text.contains("null"),
            "{text}"
        );
        for cmd in [
            vec!["codegen"],
            vec!["codegen", "--lang", "c", "--float", "f32"],
            vec!["bound"],
            vec!["design", "-f", "json"],
        ] {
            let mut from_flags = cmd.clone();
            from_flags.extend(flags);
            let mut from_file = cmd.clone();
            from_file.extend(["--design", f]);
            let (a, b) = (geso(&from_flags), geso(&from_file));
            assert_eq!(a.0, 0, "{from_flags:?}: {}", a.2);
            assert_eq!(a, b, "{cmd:?} from the flags and from {f}");
        }
    }
    let json = std::fs::read_to_string(dir.join("d.json")).unwrap();
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let cases = [
        (
            write("old.json", json.replacen("\"format_version\": 1,", "", 1)),
            "no format_version",
        ),
        (
            write(
                "v2.json",
                json.replacen("\"format_version\": 1", "\"format_version\": 2", 1),
            ),
            "format_version 2",
        ),
        (
            write(
                "edited.json",
                json.replacen(
                    "\"input_gain\": [\n    0.5",
                    "\"input_gain\": [\n    0.25",
                    1,
                ),
            ),
            "differ from the design of its spec",
        ),
        (write("junk.json", "{".into()), "not a design file"),
    ];
    for (path, needle) in &cases {
        let (code, out, err) = geso(&["codegen", "--design", path]);
        assert_eq!((code, out.as_str()), (2, ""), "{path}: {err}");
        assert!(
            err.contains(needle) && err.lines().count() == 1,
            "{path}: {err}"
        );
    }
    let (code, _, err) = geso(&["codegen", "--design", &cases[0].0, "-m", "4"]);
    assert_eq!(code, 2, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
