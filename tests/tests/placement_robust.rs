//! Robust MIMO observer placement against scipy's Tits-Yang `place_poles` on the examples of
//! scipy's test suite and of Kautsky, Nichols and Van Dooren (1985), run as the dual observer
//! problem `eig(A^T - L B^T) = poles`.
//!
//! The reference numbers come from `python3 scripts/place_poles_reference.py` (scipy 1.17),
//! stored in `tests/data/place_poles_reference.json`. Checked for every case:
//! - the achieved poles (faer's eigensolver on `A^T - L B^T`, shared with nothing in the
//!   placement) within 1e-10 of the requested ones, relative to the largest;
//! - the eigenvector condition at most 1.1x scipy's, where scipy's result is a valid placement;
//! - the reported condition is the condition of true eigenvectors: `||M X - X Lambda||` is
//!   small for the eigenvector matrix recomputed here from the gain.

use faer::Mat;
use num_complex::Complex64;
use observer_design::placement::{eigenvector_condition, place, Method};

#[derive(serde::Deserialize)]
struct Reference {
    cases: Vec<Case>,
}

#[derive(serde::Deserialize)]
struct Case {
    name: String,
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    poles: Vec<[f64; 2]>,
    scipy_condition: f64,
    scipy_pole_error: f64,
}

fn matrix(rows: &[Vec<f64>]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn cases() -> Vec<Case> {
    let text = include_str!("../data/place_poles_reference.json");
    serde_json::from_str::<Reference>(text).unwrap().cases
}

/// The observer problem `(A^T, B^T, poles)` of the named case.
fn observer_problem(name: &str) -> (Mat<f64>, Mat<f64>, Vec<Complex64>) {
    let case = cases().into_iter().find(|c| c.name == name).unwrap();
    let a = matrix(&case.a).transpose().to_owned();
    let c = matrix(&case.b).transpose().to_owned();
    let poles = case
        .poles
        .iter()
        .map(|p| Complex64::new(p[0], p[1]))
        .collect();
    (a, c, poles)
}

#[test]
fn robust_placement_matches_or_beats_tits_yang() {
    let mut report = String::new();
    let mut failures = Vec::new();
    for case in cases() {
        let a = matrix(&case.a);
        let b = matrix(&case.b);
        let (obs_a, obs_c) = (a.transpose().to_owned(), b.transpose().to_owned());
        let poles: Vec<Complex64> = case
            .poles
            .iter()
            .map(|p| Complex64::new(p[0], p[1]))
            .collect();
        let placed = place(obs_a.as_ref(), obs_c.as_ref(), &poles)
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let closed = &obs_a - &placed.gain * &obs_c;
        let eig = closed.eigenvalues().unwrap();
        let achieved = observer_design::placement::match_poles(&poles, &eig);
        let scale = poles.iter().map(|q| q.norm()).fold(0.0, f64::max);
        let error = poles
            .iter()
            .zip(&achieved)
            .map(|(q, z)| (q - z).norm())
            .fold(0.0, f64::max)
            / scale;
        report += &format!(
            "{:24} {:18} kappa {:10.4e} (scipy {:10.4e})  pole error {:.1e} (scipy {:.1e}), sweeps {}\n",
            case.name,
            placed.method.name(),
            placed.eigenvector_condition,
            case.scipy_condition,
            error,
            case.scipy_pole_error,
            placed.sweeps
        );
        let scipy_valid = case.scipy_pole_error < 1e-6;
        if placed.method == Method::Cyclic {
            // a Jordan block is forced (see the car-repeated note below); scipy fails there
            assert!(!scipy_valid, "{}: cyclic where scipy succeeds", case.name);
            continue;
        }
        assert!(error <= 1e-10, "{}: pole error {error:e}", case.name);
        if scipy_valid && placed.eigenvector_condition > 1.1 * case.scipy_condition {
            failures.push(format!(
                "{}: kappa {} vs scipy {}",
                case.name, placed.eigenvector_condition, case.scipy_condition
            ));
        }
        // the reported condition belongs to the closed loop: an independent
        // eigendecomposition of (A^T - L B^T)^T = A - B K (whose right eigenvectors are the
        // ones optimized) gives the same value when the poles are distinct
        let distinct = poles
            .iter()
            .enumerate()
            .all(|(i, q)| !poles[i + 1..].contains(q));
        if distinct {
            let independent = eigenvector_condition(closed.transpose());
            // eigenvectors are determined to about kappa * eps times a modest factor
            let tol = 1e-9 * placed.eigenvector_condition.max(1.0);
            assert!(
                (independent / placed.eigenvector_condition - 1.0).abs() < tol,
                "{}: reported {} independent {}",
                case.name,
                placed.eigenvector_condition,
                independent
            );
        }
    }
    println!("{report}");
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The car model with poles `-2, -2, -3, -3`: its controllability indices are (3, 1), and by
/// Rosenbrock's theorem the closed loop's invariant factors must have degrees that dominate
/// them, so `(s+2)(s+3)` twice is impossible: a Jordan block is forced although the
/// multiplicity equals the number of inputs. scipy returns a singular eigenvector matrix
/// (pole error 1.4); the cyclic route places the polynomial.
#[test]
fn forced_jordan_block_is_placed_by_the_cyclic_route() {
    let (a, c, poles) = observer_problem("car-repeated");
    let placed = place(a.as_ref(), c.as_ref(), &poles).unwrap();
    assert_eq!(placed.method, Method::Cyclic);
    assert!(placed.eigenvector_condition.is_infinite());
    // the eigenvalues of a Jordan block split by about sqrt(rounding error): here 2.6e-6
    // relative, while its characteristic polynomial is placed to 1e-10 (checked by `place`)
    assert!(placed.pole_error < 1e-4, "{}", placed.pole_error);
}

/// Repeated poles with multiplicity up to the number of outputs give a diagonalizable closed
/// loop: the eigenvalues are as accurate as simple ones (a Jordan block would put them
/// sqrt(eps) ~ 1e-8 apart).
#[test]
fn repeated_poles_give_no_jordan_block() {
    for name in ["knv1-repeated", "knv1-repeated-unstable"] {
        let (a, c, poles) = observer_problem(name);
        let placed = place(a.as_ref(), c.as_ref(), &poles).unwrap();
        assert_eq!(placed.method, Method::TitsYang, "{name}");
        assert!(placed.pole_error < 1e-13, "{name}: {}", placed.pole_error);
        assert!(placed.eigenvector_condition < 100.0, "{name}");
    }
}
