//! End-to-end tests of `geso simulate --plant / --trajectory / --design / --kp --kd --wc`:
//! a user's axis from the example files, the design file carried into the loop, and the
//! refusals.

use std::path::{Path, PathBuf};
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

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("geso-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn example(file: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/user-axis")
        .join(file)
        .to_str()
        .unwrap()
        .to_string()
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap()
}

#[test]
fn the_example_axis_runs_from_its_plant_file_and_trajectory_csv() {
    let dir = temp("user-axis");
    let out = dir.to_str().unwrap();
    let (plant, traj) = (example("axis.toml"), example("move.csv"));
    let (code, stdout, err) = geso(&[
        "simulate",
        "--plant",
        &plant,
        "--trajectory",
        &traj,
        "--out",
        out,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("axis z"), "{stdout}");
    let v: serde_json::Value = serde_json::from_str(&read(&dir, "summary.json")).unwrap();
    assert_eq!(v["axes"][0]["name"], "z");
    assert_eq!(v["status"], "ok");
    // measured 90x over the whole run (the law at the rule's w_c = w_o / 4 = 75 rad/s): the
    // 10 % mass error, friction, cogging, vibration and the cable pull
    let ratio = v["comparison"]["pdff_over_geso"].as_f64().unwrap();
    assert!(ratio > 50.0, "{v}");
    assert_eq!(
        v["law"]["source"].as_str().unwrap().split(':').next(),
        Some("rule")
    );
    assert_eq!(v["stability"]["linear_stable"], true);
    let trace = read(&dir, "trace.csv");
    let header = trace.lines().next().unwrap();
    assert!(header.starts_with("t,q_z,q_ref_z,") && header.ends_with(",y_z,saturated"));
    // 1.2 s at 10 kHz
    assert_eq!(trace.lines().count(), 1 + 12000);
    for fig in ["fig4_geso_vs_pdff.png", "fig5_signals.png"] {
        assert!(dir.join(fig).exists(), "{fig}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn simulate_from_a_design_file_is_simulate_from_its_flags() {
    let dir = temp("sim-design");
    let stage_design = dir.join("stage.json");
    let axis_design = dir.join("axis.toml");
    // the paper's design for the stage, and one for the example axis (nominal mass 2 kg)
    for (file, flags) in [
        (
            &stage_design,
            vec!["-m", "5", "-n", "3", "-w", "300", "-t", "1e-4"],
        ),
        (
            &axis_design,
            vec!["-m", "4", "-n", "1", "-w", "400", "-b", "0.5", "-t", "2e-4"],
        ),
    ] {
        let mut args = vec!["design"];
        args.extend(flags);
        args.extend(["-o", file.to_str().unwrap()]);
        let (code, _, err) = geso(&args);
        assert_eq!(code, 0, "{err}");
    }
    let (plant, traj) = (example("axis.toml"), example("move.csv"));
    let run = |extra: &[&str], out: &Path| {
        let mut args = vec!["simulate", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let (code, stdout, err) = geso(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        let stdout = stdout.replace(out.to_str().unwrap(), "OUT");
        (stdout, read(out, "summary.json"), read(out, "trace.csv"))
    };
    let a = run(&["--scenario", "scan"], &dir.join("a"));
    let b = run(
        &[
            "--scenario",
            "scan",
            "--design",
            stage_design.to_str().unwrap(),
        ],
        &dir.join("b"),
    );
    // (not assert_eq: the traces are megabytes)
    assert!(a == b, "the stage from the flags and from the design file");
    // the file's design is the paper's, so the loop runs the generated observer
    assert!(b.0.contains("generated at compile time"), "{}", b.0);
    let c = run(
        &[
            "--plant",
            &plant,
            "--trajectory",
            &traj,
            "--order",
            "4",
            "--bandwidth",
            "400",
            "--sample-time",
            "2e-4",
        ],
        &dir.join("c"),
    );
    let d = run(
        &[
            "--plant",
            &plant,
            "--trajectory",
            &traj,
            "--design",
            axis_design.to_str().unwrap(),
        ],
        &dir.join("d"),
    );
    // the summary names where the gains came from; the runs are the same bit for bit
    assert!(
        c.2 == d.2,
        "the axis from the flags and from the design file"
    );
    assert!(d.1.contains("\"gains\": \"design file\""), "{}", d.1);
    // sweeping eps with the design file is sweeping eps with its flags
    let sweep = |extra: &[&str], out: &Path| {
        let mut args = vec![
            "sweep",
            "eps",
            "--values",
            "0.9",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let (code, _, err) = geso(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        read(out, "sweep_eps.csv")
    };
    assert_eq!(
        sweep(&[], &dir.join("e")),
        sweep(
            &["--design", stage_design.to_str().unwrap()],
            &dir.join("f")
        )
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_law_gains_come_from_kp_kd_or_a_closed_loop_bandwidth() {
    let dir = temp("law-gains");
    let run = |extra: &[&str], out: &str| {
        let out = dir.join(out);
        let mut args = vec![
            "simulate",
            "--scenario",
            "circle",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let (code, _, err) = geso(&args);
        assert_eq!(code, 0, "{args:?}: {err}");
        read(&out, "trace.csv")
    };
    let wc = run(&["--wc", "20"], "wc");
    assert!(wc == run(&["--kp", "400", "--kd", "40"], "kp"));
    assert!(wc == run(&["--kp", "400,400,400", "--kd", "40"], "kp3"));
    assert!(wc != run(&[], "paper"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_plants_trajectories_designs_and_gains_exit_2_naming_the_value() {
    let dir = temp("plant-bad");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let plant = write("p.toml", "mass = 1.0\nforce_limit = 10.0\n");
    let typo = write("t.csv", "t,zz\n0,0\n1,0.01\n");
    let back = write("b.csv", "t,q\n0,0\n0.5,0.01\n0.4,0.02\n");
    let nan = write("n.csv", "t,q\n0,0\n0.5,abc\n");
    let bad_plant = write(
        "bp.toml",
        "mass = 1.0\nforce_limit = 10.0\ndamping = -1.0\n",
    );
    let stiff = write(
        "s.toml",
        "mass = 1e-3\nforce_limit = 10.0\n[disturbance]\ncoulomb = 10.0\ncoulomb_velocity = 1e-9\n",
    );
    let design = dir.join("d.json");
    let (code, _, err) = geso(&[
        "design",
        "-m",
        "5",
        "-n",
        "1",
        "-b",
        "0.25",
        "-t",
        "1e-4",
        "-o",
        design.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let no_t = dir.join("nt.json");
    let (code, _, err) = geso(&["design", "-n", "1", "-b", "1", "-o", no_t.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--plant", &bad_plant],
            "damping = -1: must be in [0, 1e6] N s/m",
        ),
        (
            vec!["--plant", &plant, "--trajectory", &typo],
            "unknown column \"zz\"",
        ),
        (vec!["--trajectory", &typo], "unknown column \"zz\""),
        (
            vec!["--plant", &plant, "--trajectory", &back],
            "row 2: time 0.4 must be finite, >= 0 and greater than the row before",
        ),
        (
            vec!["--plant", &plant, "--trajectory", &nan],
            "row 3, column \"q\": \"abc\" is not a number",
        ),
        (vec!["--plant", &stiff], "more than 256"),
        (
            vec!["--plant", &plant, "--design", design.to_str().unwrap()],
            "input gain 0.25 of axis 0 is not 1 / nominal mass = 1 of the plant",
        ),
        (
            vec!["--plant", &plant, "--design", no_t.to_str().unwrap()],
            "has no discrete design",
        ),
        (
            vec!["--design", design.to_str().unwrap()],
            "1 axis, the plant has 3",
        ),
        (vec!["--wc=-1"], "--wc -1: must be in [1e-6, 5e5] rad/s"),
        (vec!["--kp", "1,2", "--kd", "1"], "--kp 1,2: give one value"),
        (
            vec!["--plant", &plant, "--observer", "continuous"],
            "--observer continuous: --plant",
        ),
        (
            vec!["--plant", &plant, "--initial-pose", "2"],
            "--initial-pose 2: give one number",
        ),
    ];
    for (extra, want) in cases {
        let mut args = vec!["simulate", "--out", o];
        args.extend(&extra);
        let (code, stdout, err) = geso(&args);
        assert_eq!(code, 2, "{extra:?}: {stdout} {err}");
        assert!(err.contains(want), "{extra:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(!out.exists(), "{extra:?} wrote output");
    }
    // clap's own refusals: a design file and the flags it replaces
    let (code, _, err) = geso(&[
        "simulate",
        "--design",
        design.to_str().unwrap(),
        "--order",
        "3",
        "--out",
        o,
    ]);
    assert_eq!(code, 2, "{err}");
    // sweep runs the stage only; a design file fixes the observer
    let (code, _, err) = geso(&[
        "sweep", "eps", "--values", "1", "--plant", &plant, "--out", o,
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--plant: geso sweep runs the built-in stage"),
        "{err}"
    );
    let (code, _, err) = geso(&[
        "sweep",
        "bandwidth",
        "--values",
        "100",
        "--design",
        design.to_str().unwrap(),
        "--out",
        o,
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("not bandwidth"), "{err}");
    assert!(!out.exists());
    std::fs::remove_dir_all(dir).unwrap();
}
