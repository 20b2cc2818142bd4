//! The Lyapunov and Stein solvers on the CTLEX/DTLEX benchmark examples against SLICOT's
//! SB03MD (references from `python3 scripts/lyapunov_benchmarks_reference.py`, stored in
//! `tests/data/lyapunov_benchmarks.json`):
//! - the error against the generator's solution at most 2x SB03MD's (or both below 1e-14);
//! - the reported forward-error estimate within two orders of magnitude of that error (or,
//!   where the error is at the rounding level of the reference itself, not below it);
//! - the separation estimate at most 1000x SB03MD's: ours is an estimate from above by
//!   inverse iteration, which on a non-normal operator finds its smallest eigenvalue rather
//!   than its smallest singular value (147x SB03MD's on CTLEX 4.1 with `r = s = 3`); the
//!   forward-error estimate does not depend on it.

use faer::Mat;
use observer_design::lyapunov::{solve_continuous_refined, solve_stein_refined};

#[derive(serde::Deserialize)]
struct Reference {
    cases: Vec<Case>,
}

#[derive(serde::Deserialize)]
struct Case {
    name: String,
    continuous: bool,
    a: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    x: Vec<Vec<f64>>,
    sb03md_sep: f64,
    sb03md_error: f64,
}

fn matrix(rows: &[Vec<f64>]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn benchmarks_match_sb03md() {
    let text = include_str!("../data/lyapunov_benchmarks.json");
    let reference: Reference = serde_json::from_str(text).unwrap();
    let mut report = String::new();
    let mut failures: Vec<String> = Vec::new();
    for case in reference.cases {
        let a = matrix(&case.a);
        // CTLEX: A^T X + X A = Y, DTLEX: A^T X A - X = Y; here the right-hand side is -Q
        let q = matrix(&case.y) * faer::Scale(-1.0);
        let x = matrix(&case.x);
        let sol = if case.continuous {
            solve_continuous_refined(a.as_ref(), q.as_ref())
        } else {
            solve_stein_refined(a.as_ref(), q.as_ref())
        }
        .unwrap();
        let error = (&sol.p - &x).norm_l2() / x.norm_l2();
        report += &format!(
            "{:22} error {:.2e} (SB03MD {:.2e})  estimate {:.2e}  sep {:.2e} (SB03MD {:.2e})  balanced residual {:.1e}\n",
            case.name, error, case.sb03md_error, sol.forward_error_estimate, sol.sep_estimate, case.sb03md_sep, sol.balanced_residual
        );
        // below 1e-14 both are at the rounding level of a condition-1e2 problem
        if error > 2.0 * case.sb03md_error.max(1e-14) {
            failures.push(format!("{}: error {error:e}", case.name));
        }
        let floor = error.max(1e-14);
        if !(sol.forward_error_estimate <= 100.0 * floor
            && sol.forward_error_estimate >= error / 100.0)
        {
            failures.push(format!(
                "{}: estimate {:e} vs error {error:e}",
                case.name, sol.forward_error_estimate
            ));
        }
        if sol.sep_estimate > 1000.0 * case.sb03md_sep {
            failures.push(format!("{}: sep {:e}", case.name, sol.sep_estimate));
        }
    }
    println!("{report}");
    assert!(failures.is_empty(), "{failures:#?}");
}
