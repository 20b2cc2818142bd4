//! `geso place --system FILE`: robust observer pole placement for any `(A, C)`.
//!
//! The system file is JSON (`.json`) or TOML (any other name) with `a` (`n x n`) and `c`
//! (`p x n`) as row-major nested arrays and, unless `--poles` is given, `poles` as a string in
//! the syntax of `--poles` (`"-1, -2, -3+4i, -3-4i"`) or as an array of such strings,
//! numbers and `[re, im]` pairs (the form `geso place -f json` writes):
//!
//! ```toml
//! a = [[0.0, 1.0], [0.0, 0.0]]
//! c = [[1.0, 0.0]]
//! poles = "-10, -20"
//! ```
//!
//! The output is the gain `l` (`eig(A - L C)` = poles), the poles achieved (faer's
//! eigensolver on `A - L C`), their relative error, the eigenvector condition number and the
//! method ([`observer_design::placement::place`]).

use crate::Failure;
use clap::{Args, ValueEnum};
use faer::Mat;
use num_complex::Complex64;
use observer_design::limits::num;
use observer_design::placement::{place, PlacementError};
use observer_design::poles::{format_pole, PoleSet};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Largest state dimension `geso place` accepts (a Tits-Yang sweep costs `O(n^4)`).
pub const MAX_STATES: usize = 64;
/// Every nonzero entry of `a`, `c` and every pole has a magnitude in
/// `[1/MAX_MAGNITUDE, MAX_MAGNITUDE]`, so products of a few entries stay in f64.
pub const MAX_MAGNITUDE: f64 = 1e150;

/// Output formats of `geso place`.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum PlaceFormat {
    /// a table for people
    Table,
    /// JSON
    Json,
    /// TOML
    Toml,
}

/// Arguments of `geso place`.
#[derive(Args, Debug)]
pub struct PlaceArgs {
    /// The system file: JSON (`.json`) or TOML with `a` (n x n, n in 1..=64) and `c`
    /// (p x n, p in 1..=n) as row-major nested arrays of finite numbers (each 0 or of
    /// magnitude in [1e-150, 1e150]), and optionally `poles`; at most 1 MiB.
    #[arg(long, value_name = "FILE")]
    pub system: PathBuf,
    /// Observer poles, n of them, as in `geso design --poles` (stable, conjugate pairs);
    /// overrides `poles` of the file.
    #[arg(long, allow_hyphen_values = true)]
    pub poles: Option<String>,
    /// Output format.
    #[arg(long, short = 'f', value_enum, default_value_t = PlaceFormat::Table)]
    pub format: PlaceFormat,
}

/// The poles in a system file: one string in the `--poles` syntax, or a list of numbers,
/// strings (`"-2+1i"`) or `[re, im]` pairs (what `geso place -f json` writes).
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum PoleText {
    Text(String),
    List(Vec<PoleItem>),
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum PoleItem {
    Number(f64),
    Text(String),
    /// `[re, im]`, as `geso place -f json` writes its poles
    Pair([f64; 2]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SystemFile {
    a: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    #[serde(default)]
    poles: Option<PoleText>,
}

/// What `geso place -f json|toml` writes.
#[derive(Debug, Serialize)]
pub struct PlaceOutput {
    /// the route taken: single-output, free-eigenvectors, tits-yang or cyclic
    pub method: &'static str,
    /// Tits-Yang sweeps (0 for the other routes)
    pub sweeps: usize,
    /// `L` (`n x p`), row-major
    pub l: Vec<Vec<f64>>,
    /// the requested poles as `[re, im]`
    pub poles: Vec<[f64; 2]>,
    /// the eigenvalues of `A - L C` matched to the requested poles, as `[re, im]`
    pub achieved_poles: Vec<[f64; 2]>,
    /// `max |achieved - requested| / max |requested|`
    pub pole_error: f64,
    /// 2-norm condition number of the closed-loop eigenvectors; absent when the closed loop
    /// has a Jordan block (the pole multiplicity exceeds what the outputs allow)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eigenvector_condition: Option<f64>,
}

fn bad(message: String) -> Failure {
    Failure::usage(message)
}

fn matrix(
    rows: &[Vec<f64>],
    name: &str,
    cols: Option<usize>,
    file: &str,
) -> Result<Mat<f64>, Failure> {
    let Some(first) = rows.first() else {
        return Err(bad(format!("--system {file}: `{name}` is empty")));
    };
    let width = cols.unwrap_or(first.len());
    if width == 0 {
        return Err(bad(format!("--system {file}: `{name}` has empty rows")));
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != width {
            return Err(bad(format!(
                "--system {file}: row {i} of `{name}` has {} entries; it must have {width}",
                row.len()
            )));
        }
        for (j, v) in row.iter().enumerate() {
            if !(v.is_finite()
                && (*v == 0.0 || (v.abs() >= 1.0 / MAX_MAGNITUDE && v.abs() <= MAX_MAGNITUDE)))
            {
                return Err(bad(format!(
                    "--system {file}: `{name}[{i}][{j}]` = {}: entries must be 0 or of magnitude in [1e-150, 1e150]",
                    num(*v)
                )));
            }
        }
    }
    Ok(Mat::from_fn(rows.len(), width, |i, j| rows[i][j]))
}

/// serde's message for a `poles` of none of the accepted forms, in the user's words.
fn pole_words(message: &str) -> String {
    message.replace(
        "data did not match any variant of untagged enum PoleText",
        "`poles` must be a string like \"-1, -2+1i, -2-1i\" or a list of numbers, such strings or [re, im] pairs",
    )
}

fn parse_poles(text: &PoleText, file: &str) -> Result<PoleSet, Failure> {
    let joined = match text {
        PoleText::Text(t) => t.clone(),
        PoleText::List(items) => items
            .iter()
            .map(|i| match i {
                PoleItem::Number(v) => format!("{v:e}"),
                PoleItem::Text(t) => t.clone(),
                PoleItem::Pair([re, im]) => {
                    format!("{re:e}{}{:e}i", if *im < 0.0 { "-" } else { "+" }, im.abs())
                }
            })
            .collect::<Vec<_>>()
            .join(","),
    };
    PoleSet::parse_list(&joined).map_err(|e| bad(format!("--system {file}: `poles`: {e}")))
}

/// Runs `geso place`.
pub fn run(args: &PlaceArgs) -> Result<(), Failure> {
    let file = args.system.display().to_string();
    crate::output::check_input(&args.system, "--system")?;
    let text = std::fs::read_to_string(&args.system)
        .map_err(|e| bad(format!("--system {file}: cannot be read: {e}")))?;
    let is_json = args
        .system
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let sys: SystemFile = if is_json {
        serde_json::from_str(&text)
            .map_err(|e| bad(format!("--system {file}: {}", pole_words(&e.to_string()))))?
    } else {
        toml::from_str(&text).map_err(|e| {
            bad(format!(
                "--system {file}: {}",
                pole_words(&one_line(&e.to_string()))
            ))
        })?
    };
    let n = sys.a.len();
    if n > MAX_STATES {
        return Err(bad(format!(
            "--system {file}: `a` has {n} rows; at most {MAX_STATES} states are accepted"
        )));
    }
    let a = matrix(&sys.a, "a", Some(n), &file)?;
    if sys.c.len() > n {
        return Err(bad(format!(
            "--system {file}: `c` has {} rows; at most n = {n} outputs are accepted",
            sys.c.len()
        )));
    }
    let c = matrix(&sys.c, "c", Some(n), &file)?;
    let poles = match (&args.poles, &sys.poles) {
        (Some(flag), _) => {
            PoleSet::parse_list(flag).map_err(|e| bad(format!("--poles {flag}: {e}")))?
        }
        (None, Some(p)) => parse_poles(p, &file)?,
        (None, None) => {
            return Err(bad(format!(
                "--system {file}: no `poles` in the file and no --poles given"
            )))
        }
    };
    for q in poles.as_slice() {
        if !(q.norm() >= 1.0 / MAX_MAGNITUDE && q.norm() <= MAX_MAGNITUDE) {
            return Err(bad(format!(
                "pole {}: its modulus must be in [1e-150, 1e150]",
                format_pole(*q)
            )));
        }
    }
    if poles.len() != n {
        return Err(bad(format!(
            "{} poles given for a state of dimension {n} (`a` is {n} x {n})",
            poles.len()
        )));
    }
    let placed = place(a.as_ref(), c.as_ref(), poles.as_slice()).map_err(|e| match e {
        PlacementError::Inaccurate { .. } => Failure {
            code: 1,
            message: format!("the poles cannot be placed reliably: {e}"),
        },
        other => bad(format!("--system {file}: {other}")),
    })?;
    let pair = |z: &Complex64| [z.re, z.im];
    let out = PlaceOutput {
        method: placed.method.name(),
        sweeps: placed.sweeps,
        l: (0..n)
            .map(|i| (0..c.nrows()).map(|j| placed.gain[(i, j)]).collect())
            .collect(),
        poles: poles.as_slice().iter().map(pair).collect(),
        achieved_poles: placed.achieved_poles.iter().map(pair).collect(),
        pole_error: placed.pole_error,
        eigenvector_condition: Some(placed.eigenvector_condition).filter(|k| k.is_finite()),
    };
    let text = match args.format {
        PlaceFormat::Json => {
            let value = serde_json::to_value(&out).map_err(|e| Failure {
                code: 1,
                message: e.to_string(),
            })?;
            crate::honest::check_json(&value, "the placement", &[])?;
            let mut t = serde_json::to_string_pretty(&value).unwrap_or_default();
            t.push('\n');
            t
        }
        PlaceFormat::Toml => toml::to_string(&out)
            .map(|t| observer_design::limits::toml_exponent_form(&t))
            .map_err(|e| Failure {
                code: 1,
                message: format!("the placement cannot be written as TOML: {e}"),
            })?,
        PlaceFormat::Table => table(&out),
    };
    crate::print_out(&text)
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn table(out: &PlaceOutput) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "method                 {} ({} sweeps)",
        out.method, out.sweeps
    );
    let _ = match out.eigenvector_condition {
        Some(k) => writeln!(t, "eigenvector condition  {k:.4e}"),
        None => writeln!(
            t,
            "eigenvector condition  infinite: the closed loop has a Jordan block"
        ),
    };
    let _ = writeln!(t, "pole error (relative)  {:.2e}", out.pole_error);
    let _ = writeln!(
        t,
        "\n{:>4}  {:>24}  {:>24}",
        "k", "requested pole", "achieved pole"
    );
    for (k, (q, z)) in out.poles.iter().zip(&out.achieved_poles).enumerate() {
        let _ = writeln!(
            t,
            "{k:>4}  {:>24}  {:>24}",
            format_pole(Complex64::new(q[0], q[1])),
            format_pole(Complex64::new(z[0], z[1]))
        );
    }
    let p = out.l.first().map_or(0, Vec::len);
    let _ = writeln!(t, "\ngain L ({} x {p}), eig(A - L C) = poles:", out.l.len());
    for row in &out.l {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:>16.9e}")).collect();
        let _ = writeln!(t, "  {}", cells.join(" "));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pole_lists_join_numbers_and_text() {
        let list = PoleText::List(vec![
            PoleItem::Number(-1.0),
            PoleItem::Text("-2+1i".into()),
            PoleItem::Text("-2-1i".into()),
        ]);
        let Ok(p) = parse_poles(&list, "f") else {
            panic!("the list should parse")
        };
        assert_eq!(p.len(), 3);
        assert_eq!(p.as_slice()[0], Complex64::new(-1.0, 0.0));
    }
}
