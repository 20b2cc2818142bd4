//! End-to-end tests of `geso place --system FILE`: the gain places the poles (checked with
//! nalgebra's eigensolver, which shares no code with the placement), the formats, and the
//! error contract (exit 2 for malformed or unobservable input, exit 1 for an infeasible
//! request, nothing on stdout then).

use std::path::PathBuf;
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

fn file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("geso-place-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Kautsky-Nichols-Van Dooren example 1, as the observer problem (A^T, B^T).
const KNV1: &str = r#"
a = [[1.380, -0.5814, 1.067, 0.0480], [-0.2077, -4.290, 4.273, 4.273],
     [6.715, 0.0, -6.654, 1.343], [-5.676, 0.6750, 5.893, -2.104]]
c = [[0.0, 1.136, 0.0, -3.146], [5.679, 1.136, 0.0, 0.0]]
poles = "-0.2, -0.5, -5.0566, -8.6659"
"#;

#[test]
fn the_gain_places_the_poles() {
    let sys = file("knv1.toml", KNV1);
    let (code, out, err) = geso(&["place", "--system", sys.to_str().unwrap(), "-f", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["method"], "tits-yang");
    let l: Vec<Vec<f64>> = serde_json::from_value(v["l"].clone()).unwrap();
    let text: toml::Table = toml::from_str(KNV1).unwrap();
    let rows = |key: &str| -> Vec<Vec<f64>> { text[key].clone().try_into().unwrap() };
    let (a, c) = (rows("a"), rows("c"));
    let closed = nalgebra::DMatrix::from_fn(4, 4, |i, j| {
        a[i][j] - (0..2).map(|k| l[i][k] * c[k][j]).sum::<f64>()
    });
    let mut eig: Vec<f64> = closed.complex_eigenvalues().iter().map(|z| z.re).collect();
    eig.sort_by(f64::total_cmp);
    for (got, want) in eig.iter().zip([-8.6659, -5.0566, -0.5, -0.2]) {
        assert!((got - want).abs() < 1e-12 * 8.7, "{got} vs {want}");
    }
    // scipy 1.17's Tits-Yang reaches 2.5266 on this example
    let kappa = v["eigenvector_condition"].as_f64().unwrap();
    assert!(kappa < 1.1 * 2.5266, "{kappa}");
    assert!(v["pole_error"].as_f64().unwrap() < 1e-12);
    // table and TOML carry the same method; --poles overrides the file
    let (code, table, _) = geso(&["place", "--system", sys.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(
        table.contains("tits-yang") && table.contains("gain L (4 x 2)"),
        "{table}"
    );
    let (code, out, _) = geso(&[
        "place",
        "--system",
        sys.to_str().unwrap(),
        "--poles",
        "-1,-1,-2,-2",
        "-f",
        "toml",
    ]);
    assert_eq!(code, 0);
    let t: toml::Table = toml::from_str(&out).unwrap();
    assert_eq!(t["method"].as_str(), Some("tits-yang"));
    assert!(
        t["pole_error"].as_float().unwrap() < 1e-12,
        "no Jordan block: {out}"
    );
}

#[test]
fn json_systems_and_forced_jordan_blocks() {
    // one output, a double pole: the unique gain has a Jordan block (condition omitted)
    let sys = file(
        "chain.json",
        r#"{"a": [[0, 1], [0, 0]], "c": [[1, 0]], "poles": ["-3", -3]}"#,
    );
    let (code, out, err) = geso(&["place", "--system", sys.to_str().unwrap(), "-f", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["method"], "single-output");
    assert!(v.get("eigenvector_condition").is_none(), "{out}");
    let l: Vec<Vec<f64>> = serde_json::from_value(v["l"].clone()).unwrap();
    assert_eq!(l, vec![vec![6.0], vec![9.0]]);
}

#[test]
fn bad_systems_exit_2_infeasible_ones_exit_1() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "ragged.toml",
            "a = [[0, 1], [0]]\nc = [[1, 0]]\npoles = \"-1,-2\"",
            "row 1 of `a`",
        ),
        (
            "nan.json",
            r#"{"a": [[0, 1], [0, 0]], "c": [[1, 0]], "poles": "-1,-2", "x": 1}"#,
            "unknown field",
        ),
        (
            "count.toml",
            "a = [[0, 1], [0, 0]]\nc = [[1, 0]]\npoles = \"-1\"",
            "1 poles given",
        ),
        (
            "unstable.toml",
            "a = [[0, 1], [0, 0]]\nc = [[1, 0]]\npoles = \"1, -2\"",
            "not stable",
        ),
        (
            "blind.toml",
            "a = [[0, 1], [0, 0]]\nc = [[0, 1]]\npoles = \"-1,-2\"",
            "not observable",
        ),
        (
            "huge.toml",
            "a = [[0, 1e200], [0, 0]]\nc = [[1, 0]]\npoles = \"-1,-2\"",
            "a[0][1]",
        ),
        (
            "wide.toml",
            "a = [[0, 1], [0, 0]]\nc = [[1, 0, 0]]\npoles = \"-1,-2\"",
            "row 0 of `c`",
        ),
        (
            "nopoles.toml",
            "a = [[0, 1], [0, 0]]\nc = [[1, 0]]",
            "no `poles`",
        ),
        ("syntax.json", "{\"a\": [[0, 1], [0, 0]], ", "EOF"),
    ];
    for (name, text, needle) in cases {
        let sys = file(name, text);
        let (code, out, err) = geso(&["place", "--system", sys.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(out.is_empty(), "{name}");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
    }
    // a folder is not a system file
    let dir = std::env::temp_dir();
    let (code, _, err) = geso(&["place", "--system", dir.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    // 64 states, two outputs, 64 real poles: scipy's Tits-Yang reaches condition 1.3e18
    // here; the request is valid but cannot be carried out reliably (exit 1, one line)
    let n = 64;
    let mut rng = 0x1234_5678_u64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let a: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| next()).collect()).collect();
    let c: Vec<Vec<f64>> = (0..2).map(|_| (0..n).map(|_| next()).collect()).collect();
    let poles: Vec<String> = (0..n)
        .map(|k| format!("{}", -1.0 - 0.5 * k as f64))
        .collect();
    let text = serde_json::json!({"a": a, "c": c, "poles": poles.join(",")}).to_string();
    let sys = file("ill.json", &text);
    let (code, out, err) = geso(&["place", "--system", sys.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(out.is_empty());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("numerically unreliable"), "{err}");
}
