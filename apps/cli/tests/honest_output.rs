//! Honest output: numbers in exponent form in every table and file, one-line errors
//! whatever the user's values hold, `wrote FILE` on stdout, design files read strictly.

mod common;

use common::geso;

fn dir(name: &str) -> std::path::PathBuf {
    common::dir(&format!("honest-{name}"))
}

/// The longest run of digits in `text`.
fn longest_digit_run(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

#[test]
fn extreme_values_print_in_exponent_form_in_every_table_and_file() {
    let d = dir("digits");
    let system = d.join("sys.json");
    std::fs::write(&system, r#"{"a": [[0, 1], [-2, -3]], "c": [[1, 0]]}"#).unwrap();
    let system = system.to_str().unwrap();
    for args in [
        &["design", "-k", "1e-300"][..],
        &[
            "design", "-w", "1e6", "-m", "12", "-t", "1e-7", "-f", "toml",
        ][..],
        &[
            "design", "-w", "1e6", "-m", "12", "-t", "1e-7", "-f", "json",
        ][..],
        &["place", "--system", system, "--poles=-1e150,-1e150"][..],
        &[
            "place",
            "--system",
            system,
            "--poles=-1e150,-1e150",
            "-f",
            "toml",
        ][..],
        &["analyze", "--lag", "1e-100"][..],
        &["analyze", "--lag", "1e-100", "-f", "toml"][..],
        &["bound", "-k", "1e-300"][..],
    ] {
        let (code, out, err) = geso(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        // 17 significant digits are the most a shortest round-trip f64 needs, JSON's writer
        // adds up to 5 leading zeros (0.000013999999999999968) before it turns to exponents;
        // the runs once reached 300
        let run = longest_digit_run(&out);
        assert!(run <= 22, "{args:?}: a run of {run} digits in\n{out}");
    }
    // the TOML design file reads back
    let (_, toml_text, _) = geso(&[
        "design", "-w", "1e6", "-m", "12", "-t", "1e-7", "-f", "toml",
    ]);
    let file = d.join("d.toml");
    std::fs::write(&file, toml_text).unwrap();
    let (code, _, err) = geso(&["codegen", "--design", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn an_error_is_one_line_whatever_the_users_value_holds() {
    let d = dir("oneline");
    let bad = d.join("no\nsuch\ndir").join("x.json");
    let (code, out, err) = geso(&["design", "-o", bad.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(out.is_empty());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("no\\nsuch\\ndir"), "{err}");
    // a huge value is cut, with its length
    let long = "9".repeat(100_000);
    let (code, _, err) = geso(&["design", "-w", &long]);
    assert_eq!(code, 2);
    assert_eq!(err.lines().count(), 1);
    assert!(err.len() < 3000, "{} bytes", err.len());
}

#[test]
fn the_files_written_are_named_on_stdout_and_stderr_stays_empty() {
    let d = dir("wrote");
    let file = d.join("paper.json");
    let (code, out, err) = geso(&["design", "-t", "1e-4", "-o", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out, format!("wrote {}\n", file.display()));
    assert!(err.is_empty(), "{err}");
    let rs = d.join("obs.rs");
    let (code, out, err) = geso(&[
        "codegen",
        "--design",
        file.to_str().unwrap(),
        "-o",
        rs.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with(&format!("wrote {}", rs.display())), "{out}");
    assert!(err.is_empty(), "{err}");
}

#[test]
fn design_files_with_a_key_twice_or_an_unknown_key_are_refused_by_name() {
    let d = dir("keys");
    let (_, json, _) = geso(&["design", "-t", "1e-4", "-f", "json"]);
    for (edit, needle) in [
        (
            json.replacen(
                "\"format_version\": 1,",
                "\"format_version\": 2, \"format_version\": 1,",
                1,
            ),
            "key `format_version`: given twice",
        ),
        (
            json.replacen(
                "\"format_version\": 1,",
                "\"format_version\": 1, \"gain\": [1],",
                1,
            ),
            "key `gain`: not a key of a design file (did you mean `gains`?)",
        ),
    ] {
        assert_ne!(edit, json);
        let file = d.join("edited.json");
        std::fs::write(&file, edit).unwrap();
        let (code, _, err) = geso(&["analyze", "--design", file.to_str().unwrap()]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(needle), "{err}");
    }
}

#[test]
fn trajectory_velocities_and_accelerations_and_wc_are_range_checked() {
    let d = dir("ranges");
    let csv = d.join("move.csv");
    std::fs::write(&csv, "t,y,y_vel\n0,0,0\n0.1,0.001,1e300\n0.2,0.002,0\n").unwrap();
    let (code, _, err) = geso(&[
        "simulate",
        "--trajectory",
        csv.to_str().unwrap(),
        "--out",
        d.join("o").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("velocity 1e300 must be finite and in [-100, 100]"),
        "{err}"
    );
    for (wc, ok) in [
        ("5e5", true),
        ("1e-6", true),
        ("1e6", false),
        ("1e-300", false),
    ] {
        let (code, _, err) = geso(&[
            "simulate",
            "--wc",
            wc,
            "--sample-time",
            "1e-3",
            "--out",
            d.join("w").to_str().unwrap(),
        ]);
        if ok {
            assert_ne!(code, 2, "--wc {wc}: {err}");
        } else {
            assert_eq!(code, 2, "--wc {wc}");
            assert!(err.contains("must be in [1e-6, 5e5] rad/s"), "{err}");
        }
    }
}

#[test]
fn no_flag_is_silently_ignored_and_every_column_name_is_unique() {
    let d = dir("flags");
    let (code, _, err) = geso(&[
        "simulate",
        "--setup",
        "paper",
        "--compensation",
        "hold",
        "--out",
        d.join("o").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--compensation hold: has no effect with --setup paper"),
        "{err}"
    );
    let (code, out, err) = geso(&["analyze", "--delay"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("note: the continuous-time loop has no --delay"),
        "{out}"
    );
    let (code, _, err) = geso(&[
        "sweep",
        "eps",
        "--values",
        "1",
        "--sample-time",
        "1e-3",
        "--out",
        d.join("s").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(d.join("s").join("sweep_eps.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let mut unique = header.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), header.len(), "{header:?}");
}

/// Every file of `folder` (hidden ones too) with its bytes, by name.
fn folder_contents(folder: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(folder)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn an_interrupted_simulation_removes_its_unfinished_files_and_keeps_earlier_results() {
    let d = dir("signal");
    let out = d.join("out");
    let out_s = out.to_str().unwrap();
    let (code, _, err) = geso(&["simulate", "--scenario", "scan", "--out", out_s]);
    assert_eq!(code, 0, "{err}");
    let before = folder_contents(&out);
    for signal in ["-INT", "-TERM"] {
        let child = std::process::Command::new(env!("CARGO_BIN_EXE_geso"))
            .args(["simulate", "--sample-time", "5e-6", "--out", out_s])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // wait until the run is under way: its temporary trace holds rows
        let started = std::time::Instant::now();
        loop {
            let growing = std::fs::read_dir(&out).unwrap().any(|e| {
                let e = e.unwrap();
                let name = e.file_name().to_string_lossy().into_owned();
                name.starts_with(".trace.geso-") && e.metadata().unwrap().len() > 100_000
            });
            if growing {
                break;
            }
            assert!(
                started.elapsed().as_secs() < 60,
                "the run did not start writing its trace"
            );
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let status = std::process::Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let result = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(130), "{signal}: {stderr}");
        assert!(stderr.contains("interrupted"), "{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        let after = folder_contents(&out);
        assert!(
            before == after,
            "{signal}: the folder changed: {:?}",
            after.iter().map(|(n, _)| n).collect::<Vec<_>>()
        );
    }
}

/// The largest `|q - q_ref|` of column `axis` over the trace rows with `t >= from`.
fn trace_max_error(trace: &str, axis: &str, from: f64) -> f64 {
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (q, r) = (col(&format!("q_{axis}")), col(&format!("q_ref_{axis}")));
    lines
        .map(|l| {
            l.split(',')
                .map(|f| f.parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .filter(|row| row[0] >= from)
        .map(|row| (row[q] - row[r]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_summary_window_is_named_and_defaults_to_the_whole_run_for_a_users_trajectory() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/user-axis");
    let (plant, traj) = (format!("{root}/axis.toml"), format!("{root}/move.csv"));
    // (extra flags, axis, the window's start, the line's words)
    let user = ["--plant", plant.as_str(), "--trajectory", traj.as_str()];
    let with_settle = [&user[..], &["--settle", "0.5"]].concat();
    let cases: [(&[&str], &str, f64, &str); 3] = [
        (&user, "z", 0.0, "(over the whole run)"),
        (&with_settle, "z", 0.5, "(over t >= 0.5 s; whole run: max "),
        (
            &["--scenario", "scan"],
            "x",
            0.1,
            "(over t >= 0.1 s; whole run: max ",
        ),
    ];
    for (extra, axis, from, words) in cases {
        let d = dir("window");
        let mut args = vec!["simulate", "--out", d.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (code, stdout, err) = geso(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        assert!(stdout.contains(words), "{extra:?}: {stdout}");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(v["window"]["from"].as_f64(), Some(from), "{extra:?}");
        let a = if v["axes"].is_array() {
            v["axes"][0].clone()
        } else {
            v[axis].clone()
        };
        let trace = std::fs::read_to_string(d.join("trace.csv")).unwrap();
        // the trace prints ten digits of q and q_ref (|q| <= 0.05 m here): the summary's
        // maxima agree with the trace's to 1e-9 relative and 1e-10 m
        for (key, start) in [("max_error", from), ("max_error_whole_run", 0.0)] {
            let summary = a[key].as_f64().unwrap();
            let from_trace = trace_max_error(&trace, axis, start);
            assert!(
                (summary - from_trace).abs() <= 1e-9 * summary + 1e-10,
                "{extra:?} {key}: summary {summary:e}, trace {from_trace:e}"
            );
        }
    }
}
