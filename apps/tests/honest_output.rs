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
