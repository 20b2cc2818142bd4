//! The exact worst case of `geso design` (`observer_design::design::axis_worst_case`, the
//! impulse responses' L1 norms) against the second method of `tests::impulse_reference`
//! (residues, sign changes, Gauss-Legendre): never below it by more than its stated accuracy,
//! and not above it by more either (the reference errs low only by sign changes closer than
//! its samples, so a value above it by more than the accuracy means a loose bound).
//!
//! The fast sample runs here; the full draws (200 random pole sets) with
//! `cargo test --release -p tests --test impulse_l1_reference -- --ignored --nocapture`
//! (`scripts/l1-reference.sh`).

use num_complex::Complex64;
use observer_design::design::axis_worst_case;
use observer_design::placement::chain_gains;
use observer_design::PoleSet;
use tests::impulse_reference::{Draws, Responses};

/// Compares every component of one pole set; returns the worst `(value - reference) /
/// reference` on each side, relative to the stated accuracy, and the sign changes seen.
fn compare(poles: &[Complex64], label: &str) -> (f64, f64, usize) {
    let set = PoleSet::new(poles.to_vec()).unwrap();
    let gains = chain_gains(&set);
    let (values, accuracy) = axis_worst_case(&set, &gains, 1.0).unwrap();
    let reference = Responses::new(set.as_slice(), &gains);
    let (mut low, mut high, mut changes) = (0.0_f64, 0.0_f64, 0);
    for (j, v) in values.iter().enumerate() {
        let (r, roots) = reference.l1(j);
        changes += roots;
        let rel = (v - r) / r;
        // the reference's own rounding: a compensated sum, the residues to a few ulps
        let own = 1e-13;
        assert!(
            rel >= -(accuracy + own),
            "{label}, component {}: {v:e} below the reference {r:e} by {:.2e}, beyond the stated accuracy {accuracy:.2e} ({roots} sign changes)",
            j + 1,
            -rel
        );
        assert!(
            rel <= accuracy + own,
            "{label}, component {}: {v:e} above the reference {r:e} by {rel:.2e}, beyond the stated accuracy {accuracy:.2e} ({roots} sign changes)",
            j + 1,
        );
        low = low.max(-rel / accuracy);
        high = high.max(rel / accuracy);
    }
    (low, high, changes)
}

fn parse(list: &str) -> Vec<Complex64> {
    PoleSet::parse_list(list).unwrap().as_slice().to_vec()
}

/// The pole sets where the former doubling steps stepped over short lobes: components with
/// hundreds to thousands of sign changes, 6.7e-8 to 1.27e-6 below the exact value.
#[test]
fn the_reported_cases_are_never_optimistic() {
    for list in [
        "-0.1,-0.5+100i,-0.5-100i,-2+50i,-2-50i",
        "-0.1,-0.5+100i,-0.5-100i",
        "-0.01,-1+1e3i,-1-1e3i",
        "-1,-1e3+9.9e5i,-1e3-9.9e5i",
    ] {
        let (_, _, changes) = compare(&parse(list), list);
        assert!(changes > 100, "{list}: {changes} sign changes");
    }
}

/// A fast sample of the random draws (the better damped third, to keep the debug-profile
/// test short; the full draws are the ignored test below).
#[test]
fn random_lightly_damped_pole_sets_fast_sample() {
    let mut draws = Draws::new(7);
    let mut done = 0;
    while done < 12 {
        let n = 3 + done % 3;
        let poles = draws.pole_set(n);
        let damped = poles
            .iter()
            .filter(|p| p.im != 0.0)
            .all(|p| -p.re >= 1e-2 * p.norm());
        if damped {
            compare(&poles, &format!("{poles:?}"));
            done += 1;
        }
    }
}

/// 200 random lightly damped, wide-spread pole sets (3 to 5 poles, damping ratios 1e-3 to
/// 0.1, frequencies 10 to 1e6 rad/s, a slow pole of 0.01 to 1): prints the worst deficit and
/// excess relative to the stated accuracy.
#[test]
#[ignore = "the full draws: about 10 minutes in release (scripts/l1-reference.sh)"]
fn random_lightly_damped_pole_sets_full_draws() {
    let mut draws = Draws::new(2026);
    let (mut low, mut high, mut changes) = (0.0_f64, 0.0_f64, 0);
    for k in 0..200 {
        let poles = draws.pole_set(3 + k % 3);
        let (l, h, c) = compare(&poles, &format!("draw {k}: {poles:?}"));
        low = low.max(l);
        high = high.max(h);
        changes += c;
    }
    println!(
        "200 pole sets, {changes} sign changes: worst deficit {low:.3} and worst excess {high:.3} of the stated accuracy"
    );
}
