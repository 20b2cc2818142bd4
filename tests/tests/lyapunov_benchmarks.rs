//! The Lyapunov and Stein solvers on the CTLEX/DTLEX benchmark examples against SLICOT's
//! SB03MD (references from `python3 scripts/lyapunov_benchmarks_reference.py`, stored in
//! `tests/data/lyapunov_benchmarks.json`):
//! - the error against the generator's solution at most 2x SB03MD's (or both below 1e-14);
//! - the reported forward-error estimate within two orders of magnitude of that error (or,
//!   where the error is at the rounding level of the reference itself, not below it);
//! - the separation estimate between the true separation of the balanced operator (its
//!   smallest singular value, from an SVD of the Kronecker matrix: a second method) and
//!   1.5x it, and at most 10x SB03MD's (SB03MD estimates a 1-norm, which can be below the
//!   Frobenius-norm separation; measured 1.9x-5.7x).

use faer::Mat;
use observer_design::dense::balance;
use observer_design::lyapunov::{solve_continuous_refined, solve_stein_refined};

/// The separation `sigma_min` of `Y -> B^T Y + Y B` (Stein: `B^T Y B - Y`) for the balanced
/// `B`, from the singular values of its `n^2 x n^2` Kronecker matrix (column-major `vec`),
/// with the SVD's absolute accuracy `n^2 eps sigma_max`.
fn true_separation(a: &Mat<f64>, continuous: bool) -> (f64, f64) {
    let b = balance(a.as_ref()).matrix;
    let n = b.nrows();
    let k = Mat::from_fn(n * n, n * n, |r, c| {
        let (i, j, p, l) = (r % n, r / n, c % n, c / n);
        let delta = |x: usize, y: usize| if x == y { 1.0 } else { 0.0 };
        if continuous {
            delta(j, l) * b[(p, i)] + b[(l, j)] * delta(i, p)
        } else {
            b[(l, j)] * b[(p, i)] - delta(i, p) * delta(j, l)
        }
    });
    let s = k.singular_values().expect("SVD converges");
    let max = s.iter().copied().fold(0.0, f64::max);
    let min = s.iter().copied().fold(f64::INFINITY, f64::min);
    (min, (n * n) as f64 * f64::EPSILON * max)
}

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
        let (sep, svd_error) = true_separation(&a, case.continuous);
        report += &format!(
            "{:22} error {:.2e} (SB03MD {:.2e})  estimate {:.2e}  sep {:.2e} (true {:.2e} +- {:.0e}, SB03MD {:.2e})  balanced residual {:.1e}\n",
            case.name, error, case.sb03md_error, sol.forward_error_estimate, sol.sep_estimate, sep, svd_error, case.sb03md_sep, sol.balanced_residual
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
        // the power method gives a lower bound on ||L^-1||, so an upper bound on sep, up to
        // the accuracy of the SVD itself
        if !(sol.sep_estimate >= sep - svd_error && sol.sep_estimate <= 1.5 * sep + svd_error) {
            failures.push(format!(
                "{}: sep {:e}, true {sep:e}",
                case.name, sol.sep_estimate
            ));
        }
        if sol.sep_estimate > 10.0 * case.sb03md_sep {
            failures.push(format!(
                "{}: sep {:e} vs SB03MD",
                case.name, sol.sep_estimate
            ));
        }
    }
    println!("{report}");
    assert!(failures.is_empty(), "{failures:#?}");
}
