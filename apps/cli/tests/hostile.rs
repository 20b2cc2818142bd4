//! Hostile input: every subcommand against values outside and at the edges of its documented
//! ranges, broken stage files, and unusable `--out` paths. Each case asserts the error
//! contract of the guide (`docs/guide/errors-and-ranges.md`):
//!
//! * exit 0, 1 or 2, never a signal, a panic or a hang (a run is killed after 60 s, far
//!   above the few seconds any case needs: a hang guard, not a speed test);
//! * exit 2 (bad input): exactly one line on stderr, and nothing written;
//! * exit 1 (valid but impossible): one `error:` line on stderr;
//! * no `NaN`, `inf` or `null` in anything printed or written.

use proptest::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

struct Outcome {
    code: i32,
    stdout: String,
    stderr: String,
}

fn scratch(tag: &str) -> PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("geso-hostile-{}-{tag}-{k}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `geso args` in `dir`, killed after 60 s.
fn geso_in(dir: &Path, args: &[&str]) -> Outcome {
    let mut child = Command::new(env!("CARGO_BIN_EXE_geso"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run geso");
    let (mut out, mut err) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).ok();
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err, &mut s).ok();
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("geso {args:?} did not finish within 60 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code: status.code().unwrap_or(-1),
        stdout: t_out.join().unwrap(),
        stderr: t_err.join().unwrap(),
    }
}

/// Every file under `dir` with its contents.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let meta = std::fs::symlink_metadata(&p).unwrap();
            if meta.is_dir() {
                m.insert(p.clone(), Vec::new());
                stack.push(p);
            } else if meta.is_file() {
                let bytes = std::fs::read(&p).unwrap();
                m.insert(p, bytes);
            } else {
                m.insert(p, b"(special)".to_vec());
            }
        }
    }
    m
}

fn dishonest(text: &str) -> Option<String> {
    let lower = text.to_ascii_lowercase();
    for word in lower.split(|c: char| !c.is_ascii_alphanumeric()) {
        if matches!(word, "nan" | "inf" | "infinity" | "null") {
            return Some(word.to_string());
        }
    }
    None
}

/// Runs one case and checks the contract; `expect` is the exit code when it is known.
fn check(dir: &Path, args: &[&str], expect: Option<i32>) -> Outcome {
    let before = snapshot(dir);
    let o = geso_in(dir, args);
    let after = snapshot(dir);
    assert!(
        matches!(o.code, 0..=2),
        "geso {args:?}: exit {} (a signal or abort)\n{}",
        o.code,
        o.stderr
    );
    if let Some(e) = expect {
        assert_eq!(o.code, e, "geso {args:?}\nstderr: {}", o.stderr);
    }
    assert!(
        !o.stderr.contains("panicked"),
        "geso {args:?}: {}",
        o.stderr
    );
    let lines: Vec<&str> = o.stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    match o.code {
        2 => {
            assert_eq!(lines.len(), 1, "geso {args:?}: {:?}", o.stderr);
            assert!(
                lines[0].starts_with("error: "),
                "geso {args:?}: {}",
                lines[0]
            );
            assert!(
                lines[0].len() < 600,
                "geso {args:?}: a long line: {}",
                lines[0]
            );
            assert_eq!(before, after, "geso {args:?} exited 2 but wrote files");
        }
        1 => {
            let errors = lines.iter().filter(|l| l.starts_with("error: ")).count();
            assert_eq!(errors, 1, "geso {args:?}: {:?}", o.stderr);
        }
        _ => {}
    }
    // every file a `wrote` line names exists (a skipped figure is not named)
    for line in o.stdout.lines().filter(|l| l.starts_with("wrote ")) {
        let list = line["wrote ".len()..].split(" (").next().unwrap_or("");
        let mut items = list.split(", ").flat_map(|i| i.split(" and "));
        let Some(first) = items.next() else { continue };
        let first = dir.join(first);
        assert!(
            first.exists(),
            "geso {args:?}: {line}: no {}",
            first.display()
        );
        let folder = first.parent().unwrap_or(dir);
        let stem = first
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        for item in items {
            // `.md`, `.png` stand for the first file's stem with that extension
            // a name is in the first file's folder, a path is the command's
            let path = if item.starts_with('.') {
                folder.join(format!("{stem}{item}"))
            } else if item.contains('/') {
                dir.join(item)
            } else {
                folder.join(item)
            };
            assert!(
                path.exists(),
                "geso {args:?}: {line}: no {}",
                path.display()
            );
        }
    }
    // bound (9)'s radii are documented as null when they exceed f64
    let documented_null = |l: &str| {
        l.contains("null")
            && [
                "\"radius_lyapunov\"",
                "\"radius_ultimate\"",
                "\"r_p\"",
                "\"proven_radius\"",
            ]
            .iter()
            .any(|k| l.contains(k))
    };
    let printed: String = o
        .stdout
        .lines()
        .filter(|l| !documented_null(l))
        .collect::<Vec<_>>()
        .join("\n");
    if let Some(w) = dishonest(&printed) {
        panic!("geso {args:?} printed {w}:\n{}", o.stdout);
    }
    for (p, bytes) in &after {
        if before.get(p) != Some(bytes) {
            let text = String::from_utf8_lossy(bytes);
            if p.extension().is_some_and(|e| e != "png") {
                if let Some(w) = dishonest(&text) {
                    // summary.json documents null for "message" and the metrics of a
                    // diverged run
                    let documented = p.ends_with("summary.json")
                        && text.lines().all(|l| {
                            !l.contains("null")
                                || [
                                    "\"message\"",
                                    "\"pdff_over_geso\"",
                                    "\"rms_error\"",
                                    "\"max_error\"",
                                ]
                                .iter()
                                .any(|k| l.contains(k))
                        });
                    assert!(documented, "geso {args:?} wrote {w} into {}", p.display());
                }
            }
        }
    }
    o
}

#[test]
fn the_listed_cases_follow_the_contract() {
    let dir = scratch("listed");
    let cases: &[(&[&str], i32)] = &[
        (&["design", "--sample-time", "1e-12"], 2),
        (&["codegen", "--sample-time", "1e-12"], 2),
        (&["bound", "--kd", "1e6"], 2),
        (&["place", "--system", "/dev/zero"], 2),
        (&["place", "--system", "missing.toml"], 2),
        (&["place", "--system", "."], 2),
        (&["place"], 2),
        (&["design", "--axes", "1000000"], 2),
        (&["design", "--axes", "1000"], 2),
        (&["simulate", "--sample-time", "1e-7"], 2),
        (&["simulate", "--substeps", "10000"], 2),
        (&["bound", "--bandwidth", "1e5"], 2),
        (&["bound", "--order", "30"], 2),
        (&["sweep", "noise", "--values", "1e6"], 2),
        (&["design", "--order", "30"], 2),
        (&["design", "--kappa", "1e308"], 2),
        (&["bound", "--kappa", "0"], 2),
        (&["simulate", "--bandwidth", "1e308"], 2),
        (&["simulate", "--order", "30"], 2),
        (&["design", "--alpha-min=-5"], 2),
        (
            &[
                "design", "-m", "10", "-n", "1", "-b", "1", "-w", "1e10", "-f", "json",
            ],
            2,
        ),
        (
            &[
                "design",
                "-m",
                "1",
                "-n",
                "1",
                "-b",
                "1",
                "--poles=-1,-5e4,-5e4",
            ],
            0,
        ),
        // spread 2e6, beyond the 1e6 of the design range
        (
            &["design", "-m", "1", "-n", "1", "--poles=-0.5,-1e6,-1e6"],
            2,
        ),
        // alpha T = 1e-4: refused once (the worst-case sums ran sample by sample), now valid
        (&["design", "--bandwidth", "1", "-t", "1e-4"], 0),
        (&["design", "--poles=-1,-2,-3,-4,-5,-6,-7", "-t", "1e-4"], 0),
        (&["design", "--bandwidth", "1e-3", "-t", "1e-7"], 2),
        (&["design", "--sample-time", "nan"], 2),
        (&["design", "--bandwidth", "-inf"], 2),
        (&["design", "--input-gain", "0"], 2),
        (&["design", "--input-gain", "1e300"], 2),
        (&["design", "--poles", "-1+i"], 2),
        (&["sweep", "eps", "--values", "0"], 2),
        (&["sweep", "order", "--values", "1.5"], 2),
        (&["sweep", "bandwidth", "--values", "1e6"], 2),
        (&["sweep", "sample-time", "--values", "1e-8"], 2),
        (
            &[
                "sweep",
                "eps",
                "--values",
                "1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1,1",
            ],
            2,
        ),
        (&["simulate", "--clutch", "1e308"], 2),
        (&["simulate", "--initial-pose", "1,0,0"], 2),
        (&["simulate", "--config", "missing.toml"], 2),
        (&["codegen", "-t", "1e-4", "--name", "9bad"], 2),
        (&[], 2),
        (&["design", "--order", "-1"], 2),
        (&["simulate", "--substeps", "-3"], 2),
        (&["design", "--poles="], 2),
        (&["simulate", "--config", "/dev/zero"], 2),
        (&["codegen", "-t", "1e-4", "--out", ""], 2),
        (&["simulate", "--out", ""], 2),
    ];
    for (args, code) in cases {
        let o = check(&dir, args, Some(*code));
        // numbers are printed in exponent form, never as hundreds of digits
        assert!(
            !o.stderr.contains("00000000000"),
            "geso {args:?}: {}",
            o.stderr
        );
    }
}

#[test]
fn designs_at_the_edges_of_the_ranges_succeed_or_explain() {
    let dir = scratch("edges");
    let cases: &[&[&str]] = &[
        &["design", "-m", "1", "-n", "1"],
        &["design", "-m", "12", "-n", "16", "-w", "1e6"],
        &["design", "-m", "12", "-n", "1", "-w", "1e-3"],
        &["design", "-m", "12", "-n", "1", "-k", "1e12", "-f", "json"],
        &["design", "-m", "5", "-n", "1", "-w", "1e6", "-t", "1e-5"],
        &["design", "-m", "12", "-n", "1", "-w", "50", "-t", "1e-4"],
        // slow discrete worst-case sums: alpha T = 2e-4, 1e-4 and the limit 1e-9
        &["design", "-m", "12", "-n", "3", "-w", "2", "-t", "1e-4"],
        &["design", "-m", "5", "-n", "3", "-w", "2", "-t", "1e-4"],
        &["design", "-m", "5", "-n", "1", "-w", "1", "-t", "1e-4"],
        &["design", "-m", "12", "-n", "1", "-w", "1e-2", "-t", "1e-7"],
        &["design", "-m", "12", "-n", "1", "-w", "2e3", "-t", "1e-7"],
        &[
            "design",
            "-m",
            "5",
            "-n",
            "1",
            "--poles=-0.2+199.9i,-0.2-199.9i,-0.2+199.9i,-0.2-199.9i,-0.2+199.9i,-0.2-199.9i,-0.2",
            "-t",
            "1e-3",
        ],
        &["design", "-m", "12", "-n", "1", "-w", "1e6", "-t", "1e-5"],
        &["design", "-m", "5", "-n", "1", "-w", "1e3", "-t", "1e-2"],
        &["design", "-m", "5", "-n", "1", "-w", "5e4", "-t", "1e-7"],
        &["design", "-m", "12", "-n", "1", "-w", "5e4", "-t", "1e-7"],
        &[
            "design",
            "-m",
            "5",
            "-n",
            "1",
            "--poles=-1,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3",
        ],
        &[
            "design",
            "-m",
            "12",
            "-n",
            "1",
            "--poles=-1,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3,-1e3",
        ],
        &[
            "design",
            "-m",
            "3",
            "-n",
            "1",
            "--poles=-1,-1+999i,-1-999i,-5,-5",
        ],
        &["bound", "-m", "12", "-n", "1", "-w", "8e3"],
        &[
            "bound", "-m", "5", "-n", "1", "--kp", "1e8", "--kd", "1e4", "-w", "1e6",
        ],
        // spread 1e6 (the spread-5e4 example is a listed case above, exit 0): refused once,
        // now designed in milliseconds
        &[
            "design",
            "-m",
            "3",
            "-n",
            "1",
            "-b",
            "1",
            "--poles",
            "-1e-3,-1e-1,-10,-1e3,-1e2",
        ],
        // spread 1e6 with a 13-fold pole: the exact worst case may run out of steps (exit 1)
        &[
            "design",
            "-m",
            "12",
            "-n",
            "1",
            "--poles=-1,-1e6,-1e6,-1e6,-1e6,-1e6,-1e6,-1e6,-1e6,-1e6,-1e6,-1e6,-1e6,-1e6",
        ],
        &["codegen", "-m", "12", "-n", "16", "-w", "1e6", "-t", "1e-5"],
        &[
            "codegen", "-m", "5", "-t", "1e-4", "--float", "f32", "--lang", "c",
        ],
    ];
    for args in cases {
        let o = check(&dir, args, None);
        assert_ne!(
            o.code, 2,
            "geso {args:?} is inside the ranges: {}",
            o.stderr
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// Designs over (and beyond) the whole design space: inside the ranges exit 0 or 1,
    /// outside exit 2, and always the contract.
    #[test]
    fn generated_designs_follow_the_contract(
        order in 0usize..15,
        axes in 0usize..20,
        log_w in -4.0f64..7.0,
        log_t in -8.0f64..-1.0,
        with_t in any::<bool>(),
        log_k in -2.0f64..13.0,
    ) {
        let dir = scratch("prop");
        let (w, t, k) = (10f64.powf(log_w), 10f64.powf(log_t), 10f64.powf(log_k));
        let mut args: Vec<String> = ["design", "-m", &order.to_string(), "-n", &axes.to_string(),
            "-w", &format!("{w:e}"), "-k", &format!("{k:e}"), "-f", "json"]
            .iter().map(|s| s.to_string()).collect();
        if with_t {
            args.extend(["-t".to_string(), format!("{t:e}")]);
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = check(&dir, &refs, None);
        let inside = (1..=12).contains(&order) && (1..=16).contains(&axes)
            && (1e-3..=1e6).contains(&w) && k <= 1e12
            && (!with_t || ((1e-7..=1e-2).contains(&t) && w * t <= 10.0 * (1.0 + 1e-12) && w * t >= 1e-9 * (1.0 - 1e-12)));
        prop_assert_eq!(o.code == 2, !inside, "geso {:?}: {}", refs, o.stderr);
        if o.code == 0 {
            let v: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
            prop_assert_eq!(v["order"].as_u64(), Some(order as u64));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// [`check`] for owned arguments of a request that is `inside` its documented ranges or not:
/// one outside exits 2; then the scratch folder `dir` is removed.
fn check_in_range(dir: &Path, args: &[String], inside: bool) {
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = check(dir, &refs, None);
    assert!(
        inside || o.code == 2,
        "geso {refs:?} is outside the ranges, exit {}: {}",
        o.code,
        o.stderr
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// Stage files that break a rule: each exits 2 before anything is written.
#[test]
fn broken_stage_files_are_rejected_before_anything_is_written() {
    let mut files: Vec<String> = vec![
        "[mover]\nmass = 1e-308\n".into(),
        "[mover]\nmass = 1e308\n".into(),
        "[mover]\nmass = nan\n".into(),
        "[mover]\nmass = inf\n".into(),
        "[mover]\nmass = -8\n".into(),
        "[mover]\nmass = \"heavy\"\n".into(),
        "[mover]\ncom_offset = [1e6, 1e6]\n".into(),
        "[mover]\ncom_offset = [0.0]\n".into(),
        "[mover]\ndamping = [1, 2, 3, 4]\n".into(),
        "[mover]\ninput_gain_error = [0, 1, 1]\n".into(),
        "[disturbances.current_offset]\nforce = 1e300\n".into(),
        "[disturbances.slope]\nangle = [1e-5, 1e-5, 1e-5]\n".into(),
        "[disturbances.misalignment]\nangle = 1e3\n".into(),
        "[disturbances.current_lag]\ntime_constant = 0\n".into(),
        "[disturbances.pwm_ripple]\nfrequency = 1e12\n".into(),
        "[sensor]\nresolution = 0\n".into(),
        "[sensor]\nseed = -1\n".into(),
        "[sensor]\nbogus = 1\n".into(),
        "[mover\nmass = 8\n".into(),
        "mass = 8\n".into(),
        "[[mover]]\nmass = 8\n".into(),
        "\u{0}\u{1}binary".into(),
    ];
    // every numeric key just outside both ends of its range
    for r in stage_model::params::RANGES {
        let (section, key) = r.name.rsplit_once('.').unwrap();
        let default = stage_model::params::DEFAULT_TOML;
        let is_array = default.lines().any(|l| {
            l.starts_with(&format!("{key} = [")) && default.contains(&format!("[{section}]"))
        });
        for v in [
            r.min - 1e-3 * r.min.abs().max(1.0),
            r.max + 1e-3 * r.max.abs().max(1.0),
        ] {
            let value = if is_array {
                let len = if section == "mover" && key != "com_offset" {
                    3
                } else {
                    2
                };
                format!("[{}]", vec![format!("{v:e}"); len].join(", "))
            } else {
                format!("{v:e}")
            };
            files.push(format!("[{section}]\n{key} = {value}\n"));
        }
    }
    let dir = scratch("stage");
    for (i, text) in files.iter().enumerate() {
        let f = dir.join(format!("stage{i}.toml"));
        std::fs::write(&f, text).unwrap();
        let f = f.to_string_lossy().into_owned();
        let o = check(&dir, &["simulate", "--config", &f, "--out", "run"], Some(2));
        assert!(!dir.join("run").exists(), "{text:?}: {}", o.stderr);
    }
    // a FIFO or a folder as --config would block or fail late: refused up front
    let fifo = dir.join("fifo.toml");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let o = check(&dir, &["simulate", "--config", "fifo.toml"], Some(2));
    assert!(o.stderr.contains("not a regular file"), "{}", o.stderr);
    check(&dir, &["simulate", "--config", "."], Some(2));
}

/// The stage at both ends of every key's range runs without a panic and never logs a
/// non-finite sample: it finishes (exit 0 territory) or stops with a message.
#[test]
fn stage_files_at_the_edges_of_the_ranges_run_or_stop_cleanly() {
    use geso::closed_loop::{run, ClosedLoopConfig};
    for r in stage_model::params::RANGES {
        for v in [r.min, r.max] {
            let (section, key) = r.name.rsplit_once('.').unwrap();
            let default = stage_model::params::StageParams::default();
            let mut table: toml::Table =
                toml::from_str(&toml::to_string(&default).unwrap()).unwrap();
            let mut t = &mut table;
            for part in section.split('.') {
                t = t.get_mut(part).unwrap().as_table_mut().unwrap();
            }
            let value = match t.get(key).unwrap() {
                toml::Value::Array(a) => toml::Value::Array(vec![toml::Value::Float(v); a.len()]),
                _ => toml::Value::Float(v),
            };
            t.insert(key.to_string(), value);
            let params =
                stage_model::params::StageParams::from_toml_str(&toml::to_string(&table).unwrap())
                    .unwrap_or_else(|e| panic!("{} = {v}: {e}", r.name));
            let cfg = ClosedLoopConfig {
                params,
                duration: Some(0.3),
                ..ClosedLoopConfig::default()
            };
            let mut finite = true;
            let result = run(&cfg, |s| {
                finite &=
                    s.q.iter()
                        .chain(&s.f_hat)
                        .chain(&s.tau_applied)
                        .all(|x| x.is_finite());
            });
            assert!(finite, "{} = {v}: a non-finite sample was logged", r.name);
            if let Ok(s) = result {
                assert!(
                    s.x.rms_error.is_finite() && s.y.rms_error.is_finite(),
                    "{} = {v}",
                    r.name
                );
                assert!(!s.diverged || s.message.is_some(), "{} = {v}", r.name);
            }
        }
    }
}

#[test]
fn out_paths_that_are_not_regular_files_are_refused() {
    let dir = scratch("out");
    let base = ["codegen", "-n", "1", "-t", "1e-4", "--out"];
    let with = |p: &str| {
        let mut v = base.to_vec();
        v.push(p);
        v.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let run = |args: Vec<String>, code: i32| {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        check(&dir, &refs, Some(code))
    };
    // a FIFO, a symlink, a folder, a trailing slash, a missing folder: exit 2, untouched
    assert!(Command::new("mkfifo")
        .arg(dir.join("fifo.rs"))
        .status()
        .unwrap()
        .success());
    std::fs::write(dir.join("real.rs"), "keep me").unwrap();
    std::os::unix::fs::symlink("real.rs", dir.join("link.rs")).unwrap();
    std::fs::create_dir(dir.join("folder")).unwrap();
    for p in [
        "fifo.rs",
        "link.rs",
        "folder",
        "folder/",
        "nowhere/x.rs",
        "x.rs/",
    ] {
        run(with(p), 2);
    }
    // for C, the header or the source at a FIFO or link; a folder
    assert!(Command::new("mkfifo")
        .arg(dir.join("pipe.h"))
        .status()
        .unwrap()
        .success());
    std::os::unix::fs::symlink("real.rs", dir.join("cl.c")).unwrap();
    for p in [
        "pipe",
        "pipe.c",
        "cl",
        "cl.h",
        "folder",
        "folder/",
        "nowhere/x.c",
    ] {
        let mut c = with(p);
        c.extend(["--lang".to_string(), "c".to_string()]);
        run(c, 2);
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("real.rs")).unwrap(),
        "keep me"
    );
    // the user's obs.tmp survives a write of obs.rs, and no temporary file is left
    std::fs::write(dir.join("obs.tmp"), "mine").unwrap();
    run(with("obs.rs"), 0);
    assert_eq!(
        std::fs::read_to_string(dir.join("obs.tmp")).unwrap(),
        "mine"
    );
    assert!(std::fs::read_to_string(dir.join("obs.rs"))
        .unwrap()
        .contains("struct StageObserver"));
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".geso-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // simulate and sweep: --out naming a file is bad input
    std::fs::write(dir.join("file"), "x").unwrap();
    check(&dir, &["simulate", "--out", "file"], Some(2));
    check(
        &dir,
        &["sweep", "eps", "--values", "1", "--out", "file"],
        Some(2),
    );
    check(&dir, &["simulate", "--out", "file/sub"], Some(2));
    // a FIFO where a figure goes: refused before the run
    std::fs::create_dir(dir.join("run")).unwrap();
    assert!(Command::new("mkfifo")
        .arg(dir.join("run/fig3_eps.png"))
        .status()
        .unwrap()
        .success());
    check(&dir, &["simulate", "--out", "run"], Some(2));
}

#[test]
fn c_sources_include_the_header_they_were_written_with() {
    let dir = scratch("c");
    std::fs::create_dir(dir.join("d")).unwrap();
    for out in ["d/x.c", "d/x.h", "d/x", "d/obs.v2", "plain"] {
        for name in ["StageObserver", "Axis"] {
            check(
                &dir,
                &[
                    "codegen", "-n", "1", "-t", "1e-4", "--lang", "c", "--name", name, "--out", out,
                ],
                Some(0),
            );
            let base = out.trim_end_matches(".c").trim_end_matches(".h");
            let (h, c) = (dir.join(format!("{base}.h")), dir.join(format!("{base}.c")));
            let src = std::fs::read_to_string(&c).unwrap();
            let header = h.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                src.contains(&format!("#include \"{header}\"")),
                "{out} {name}"
            );
            assert!(h.is_file());
            let status = Command::new("gcc")
                .args(["-std=c99", "-Wall", "-Werror", "-fsyntax-only"])
                .arg(&c)
                .status()
                .expect("gcc (the tests need it; .ci/run installs it)");
            assert!(status.success(), "{out} {name} does not compile");
        }
    }
}

#[test]
fn runs_that_diverge_or_saturate_are_marked_as_such() {
    let dir = scratch("status");
    check(
        &dir,
        &["sweep", "eps", "--values", "0.5,1", "--out", "s"],
        Some(0),
    );
    let md = std::fs::read_to_string(dir.join("s/sweep_eps.md")).unwrap();
    let row = |v: &str| {
        md.lines()
            .find(|l| l.starts_with(&format!("| {v} |")))
            .unwrap()
            .to_string()
    };
    assert!(row("0.5").contains("| saturated |"), "{md}");
    assert!(row("1").contains("| ok |"), "{md}");
    let csv = std::fs::read_to_string(dir.join("s/sweep_eps.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().contains(",saturated,"), "{csv}");
}

#[test]
fn the_readme_and_the_help_state_the_ranges() {
    let readme = include_str!("../../../docs/guide/errors-and-ranges.md");
    for r in stage_model::params::RANGES {
        let row = format!("| `{}` | {} |", r.name, r.rule);
        assert!(
            readme.contains(&row),
            "the guide's ranges lack the row {row}"
        );
    }
    let dir = scratch("help");
    let cases: &[(&str, &[&str])] = &[
        (
            "design",
            &[
                "1..=12",
                "1..=16",
                "[1e-3, 1e6]",
                "(0, 1e12]",
                "[1e-7, 1e-2]",
                "1e-9",
                "<= 1e6",
            ],
        ),
        ("codegen", &["1..=12", "[1e-7, 1e-2]", "64 characters"]),
        ("bound", &["1..=12", "(0, 1e8]", "(0, 1e4]"]),
        (
            "simulate",
            &[
                "1..=12",
                "1..=256",
                "[0, 10]",
                "[-0.05, 0.05]",
                "6e5",
                "2.52e6",
                "1..=1000000",
            ],
        ),
        ("sweep", &["1 to 16", "[0.1, 10]", "[0, 1e-3]"]),
        ("place", &["1..=64", "1..=n", "[1e-150, 1e150]", "1 MiB"]),
        (
            "analyze",
            &[
                "1..=12",
                "[1e-3, 1e6]",
                "[1e-7, 1e-2]",
                "[1e-6, 1e6]",
                "[0, 1e6]",
                "[1e-3, 1e3]",
                "[0, 1]",
                "(0, 1e12]",
                "(0, 1e6]",
                "[0, 1e-3]",
                "[0, 1e6]",
            ],
        ),
        (
            "tune",
            &[
                "(0, 1]",
                "[1e-3, 1]",
                "[1, 1e3]",
                "1..=12",
                "2..=50",
                "1..=1000",
            ],
        ),
    ];
    for (cmd, needles) in cases {
        let o = geso_in(&dir, &[cmd, "--help"]);
        assert_eq!(o.code, 0);
        for n in *needles {
            assert!(o.stdout.contains(n), "geso {cmd} --help does not state {n}");
        }
    }
}

#[test]
fn a_diverged_sweep_row_has_no_error_numbers() {
    // the 1000 A current limit lets the eps = 0.2 loop run away (|q| > 1 m)
    let dir = scratch("diverged");
    std::fs::write(
        dir.join("strong.toml"),
        "[motors]\ncurrent_limit = 1000.0\n",
    )
    .unwrap();
    let args = [
        "sweep",
        "eps",
        "--values",
        "0.2,1",
        "--config",
        "strong.toml",
        "--out",
        "s",
    ];
    check(&dir, &args, Some(0));
    let md = std::fs::read_to_string(dir.join("s/sweep_eps.md")).unwrap();
    assert!(
        md.contains("| 0.2 | 1 | diverged | - | - | - | - | - |"),
        "{md}"
    );
    let csv = std::fs::read_to_string(dir.join("s/sweep_eps.csv")).unwrap();
    assert!(csv.contains("\n0.2,1,diverged,,,,,,,,,"), "{csv}");
}

#[test]
fn a_full_disk_on_stdout_is_an_error_and_a_closed_pipe_is_not() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_geso"))
        .args(["design", "-f", "json"])
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("No space left"), "{err}");
    // a reader that stops early: no panic, exit 0
    let mut child = Command::new(env!("CARGO_BIN_EXE_geso"))
        .args(["design", "-m", "12", "-n", "16"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn the_library_refuses_out_of_range_runs_before_running() {
    use geso::closed_loop::{run, ClosedLoopConfig, SimError};
    let base = ClosedLoopConfig::default;
    let cases = [
        (
            "sample_time",
            ClosedLoopConfig {
                sample_time: 1e-9,
                ..base()
            },
        ),
        (
            "sample_time",
            ClosedLoopConfig {
                sample_time: f64::NAN,
                ..base()
            },
        ),
        (
            "bandwidth",
            ClosedLoopConfig {
                bandwidth: 1e308,
                ..base()
            },
        ),
        (
            "order",
            ClosedLoopConfig {
                order: 30,
                ..base()
            },
        ),
        (
            "substeps",
            ClosedLoopConfig {
                substeps: 100_000,
                ..base()
            },
        ),
        (
            "duration",
            ClosedLoopConfig {
                duration: Some(-1.0),
                ..base()
            },
        ),
        (
            "duration",
            ClosedLoopConfig {
                duration: Some(1e9),
                ..base()
            },
        ),
        (
            "clutch_time",
            ClosedLoopConfig {
                clutch_time: f64::INFINITY,
                ..base()
            },
        ),
        (
            "initial_pose",
            ClosedLoopConfig {
                initial_pose: Some([1.0, 0.0, 0.0]),
                ..base()
            },
        ),
        (
            "feedforward_lead",
            ClosedLoopConfig {
                feedforward_lead: 1.0,
                ..base()
            },
        ),
    ];
    for (key, cfg) in cases {
        let mut called = false;
        match run(&cfg, |_| called = true) {
            Err(SimError::Range(v)) => assert_eq!(v.key, key, "{v}"),
            other => panic!("{key}: {other:?}"),
        }
        assert!(!called, "{key}: a sample was simulated");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, failure_persistence: None, ..ProptestConfig::default() })]

    /// `geso analyze` over (and beyond) its ranges: outside exit 2 before anything is
    /// written, inside a verdict or a one-line refusal (exit 0 or 1), always the contract.
    #[test]
    fn generated_analyses_follow_the_contract(
        order in 0usize..15,
        log_w in -4.0f64..7.0,
        log_t in -8.0f64..-1.0,
        log_mass in -7.0f64..7.0,
        log_eps in -4.0f64..4.0,
        lag_kind in 0usize..3,
        log_lag in -9.0f64..0.5,
        delay in any::<bool>(),
        pdff in any::<bool>(),
    ) {
        let dir = scratch("prop-analyze");
        let (w, t, mass, eps) = (10f64.powf(log_w), 10f64.powf(log_t), 10f64.powf(log_mass), 10f64.powf(log_eps));
        let lag = match lag_kind { 0 => 0.0, _ => 10f64.powf(log_lag) };
        let mut args: Vec<String> = ["analyze", "-m", &order.to_string(), "-w", &format!("{w:e}"),
            "-t", &format!("{t:e}"), "--mass", &format!("{mass:e}"), "--eps", &format!("{eps:e}"),
            "--lag", &format!("{lag:e}"), "--controller", if pdff { "pdff" } else { "geso" }]
            .iter().map(|s| s.to_string()).collect();
        if delay {
            args.push("--delay".into());
        }
        let inside = (1..=12).contains(&order) && (1e-3..=1e6).contains(&w)
            && (1e-7..=1e-2).contains(&t) && w * t <= 10.0 * (1.0 + 1e-12)
            && (1e-6..=1e6).contains(&mass) && (1e-3..=1e3).contains(&eps) && lag <= 1.0;
        check_in_range(&dir, &args, inside);
    }

    /// `geso place` on generated systems: a shape, count or range that breaks a rule exits
    /// 2 before anything is written; any other pair is placed or refused on one line.
    #[test]
    fn generated_placements_follow_the_contract(
        n in 1usize..7,
        extra_rows in 0usize..3,
        entries in proptest::collection::vec(-3.0f64..3.0, 120),
        zeros in proptest::collection::vec(any::<bool>(), 120),
        log_scale in -3.0f64..3.0,
        pole_count_offset in 0usize..3,
        unstable in any::<bool>(),
        complex in any::<bool>(),
    ) {
        let dir = scratch("prop-place");
        let p = 1 + (n + extra_rows).saturating_sub(2).min(n + 1);
        let scale = 10f64.powf(log_scale);
        let mut k = 0;
        let mut next = || { k += 1; if zeros[k % 120] { 0.0 } else { entries[k % 120] * scale } };
        let a: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| next()).collect()).collect();
        let c: Vec<Vec<f64>> = (0..p).map(|_| (0..n).map(|_| next()).collect()).collect();
        let count = n + pole_count_offset - 1.min(pole_count_offset);
        let mut poles: Vec<String> = (0..count).map(|i| format!("{}", -1.0 - i as f64)).collect();
        if complex && count >= 2 {
            poles[0] = "-2+3i".into();
            poles[1] = "-2-3i".into();
        }
        if unstable && count >= 1 {
            poles[count - 1] = "0.5".into();
        }
        let file = dir.join("sys.json");
        std::fs::write(&file, serde_json::json!({"a": a, "c": c, "poles": poles.join(",")}).to_string()).unwrap();
        let o = check(&dir, &["place", "--system", "sys.json"], None);
        if p > n || count != n {
            prop_assert_eq!(o.code, 2, "p {} n {} count {}: {}", p, n, count, o.stderr);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// `geso tune` over generated requirements: outside the ranges exit 2, inside a ranking
    /// or a one-line "no design" (exit 1).
    #[test]
    fn generated_tunings_follow_the_contract(
        max_order in 0usize..4,
        points in 1usize..5,
        log_low in -4.0f64..0.5,
        log_high in -0.5f64..4.0,
        modulus in -0.5f64..1.5,
        log_t in -8.0f64..-1.0,
    ) {
        let dir = scratch("prop-tune");
        let (low, high, t) = (10f64.powf(log_low), 10f64.powf(log_high), 10f64.powf(log_t));
        let args: Vec<String> = ["tune", "--max-order", &max_order.to_string(), "--points",
            &points.to_string(), "--eps-range", &format!("{low:e},{high:e}"),
            "--min-modulus", &format!("{modulus}"), "--sample-time", &format!("{t:e}")]
            .iter().map(|s| s.to_string()).collect();
        let inside = (1..=12).contains(&max_order) && (2..=50).contains(&points)
            && (1e-3..=1.0).contains(&low) && (1.0..=1e3).contains(&high)
            && modulus > 0.0 && modulus <= 1.0 && (1e-7..=1e-2).contains(&t);
        check_in_range(&dir, &args, inside);
    }

    /// Design files with one generated defect (a key dropped, doubled or renamed, a value of
    /// the wrong type or out of range, an unknown key) read by `geso codegen --design`: exit
    /// 2 naming the problem before anything is written, or (a harmless change) exit 0.
    #[test]
    fn generated_design_file_defects_follow_the_contract(
        defect in 0usize..6,
        which in 0usize..64,
        value in prop_oneof![Just("\"x\"".to_string()), Just("-1".to_string()),
            Just("1e400".to_string()), Just("[]".to_string()), Just("null".to_string()),
            Just("{}".to_string())],
    ) {
        let dir = scratch("prop-design-file");
        let o = geso_in(&dir, &["design", "-m", "2", "-n", "1", "-t", "1e-4", "-f", "json", "-o", "d.json"]);
        prop_assert_eq!(o.code, 0, "{}", o.stderr);
        let text = std::fs::read_to_string(dir.join("d.json")).unwrap();
        // the top-level keys, in order, with the line each starts on
        let lines: Vec<&str> = text.lines().collect();
        let top: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].starts_with("  \"")).collect();
        let at = top[which % top.len()];
        let key = lines[at].trim().split('"').nth(1).unwrap().to_string();
        let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        match defect {
            // an unknown top-level key
            0 => out.insert(1, "  \"unknown_key\": 1,".into()),
            // a key given twice
            1 => out.insert(1, format!("  \"{key}\": {value},")),
            // a key renamed
            2 => out[at] = out[at].replacen(&format!("\"{key}\""), &format!("\"{key}x\""), 1),
            // a value replaced (on a one-line entry)
            3 if out[at].trim_end().ends_with(',') && !out[at].trim_end().ends_with("[,")
                && !out[at].contains('{') && !out[at].contains('[') => {
                out[at] = format!("  \"{key}\": {value},");
            }
            // the file cut in the middle
            4 => out.truncate(at.max(1)),
            _ => {}
        }
        std::fs::write(dir.join("d.json"), out.join("\n")).unwrap();
        let o = check(&dir, &["codegen", "--design", "d.json", "-o", "obs.rs"], None);
        if defect <= 2 || defect == 4 {
            prop_assert_eq!(o.code, 2, "defect {} on {}: {}", defect, key, o.stderr);
        }
        if o.code == 2 {
            prop_assert!(!dir.join("obs.rs").exists());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
