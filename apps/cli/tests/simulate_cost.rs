//! `geso simulate`'s cost stays bounded: the trace is streamed (and thinned on request), a
//! command's runs share one RK4 budget, refused before anything is written. The CPU times
//! themselves are measured by `scripts/cost-table.sh`, never asserted here.

mod common;

use common::geso;

fn dir(name: &str) -> std::path::PathBuf {
    common::dir(&format!("cost-{name}"))
}

#[test]
fn trace_every_keeps_every_nth_row_of_the_full_trace_and_the_same_summary() {
    let (full, thin) = (dir("full"), dir("thin"));
    let run = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--scenario",
            "scan",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let (code, _, err) = geso(&args);
        assert_eq!(code, 0, "{err}");
    };
    run(&full, &[]);
    run(&thin, &["--trace-every", "7"]);
    let rows = |d: &std::path::Path| std::fs::read_to_string(d.join("trace.csv")).unwrap();
    let (a, b) = (rows(&full), rows(&thin));
    let a: Vec<&str> = a.lines().collect();
    let b: Vec<&str> = b.lines().collect();
    assert_eq!(a[0], b[0], "the same header");
    let expected: Vec<&str> = a[1..].iter().step_by(7).copied().collect();
    assert_eq!(b[1..], expected[..], "every 7th sample, from the first");
    assert!(a.len() > 1000);
    let summary = |d: &std::path::Path| std::fs::read_to_string(d.join("summary.json")).unwrap();
    assert_eq!(
        summary(&full),
        summary(&thin),
        "the summary comes from every sample"
    );
}

#[test]
fn the_trace_time_column_resolves_the_sample_time() {
    let d = dir("time");
    let (code, _, err) = geso(&[
        "simulate",
        "--sample-time",
        "5e-6",
        "--trace-every",
        "1000",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(d.join("trace.csv")).unwrap();
    let times: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    for w in times.windows(2) {
        let step = w[1] - w[0];
        assert!((step - 5e-3).abs() < 1e-9, "rows {step} s apart, not 5e-3");
    }
}

#[test]
fn a_command_beyond_the_rk4_budget_is_refused_before_anything_is_written() {
    for (args, rule) in [
        (&["simulate", "--sample-time", "3e-6"][..], "6 runs"),
        (
            &["simulate", "--setup", "paper", "--sample-time", "4e-6"][..],
            "7 runs",
        ),
        (
            &[
                "sweep",
                "eps",
                "--values",
                "0.5,0.6,0.7,0.8,0.9,1,1.1,1.2,1.3,1.4,1.5,1.6,1.7,1.8,1.9,2",
                "--sample-time",
                "5e-6",
            ][..],
            "16 runs",
        ),
    ] {
        let d = dir("budget");
        let out = d.join("out");
        let mut all = args.to_vec();
        all.extend_from_slice(&["--out", out.to_str().unwrap()]);
        let (code, stdout, err) = geso(&all);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(rule) && err.contains("2.52e6"), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(stdout.is_empty());
        assert!(!out.exists(), "{args:?} created its output folder");
    }
    // the edges of the documented ranges run
    let d = dir("edge");
    for bad in ["0", "1000001", "-1"] {
        let (code, _, err) = geso(&[
            "simulate",
            "--trace-every",
            bad,
            "--out",
            d.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("--trace-every"), "{err}");
    }
}
