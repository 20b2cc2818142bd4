//! The stable range of `eps` by the crossing conditions (`eps_range::stable_range`) against
//! the second method, a dense scan of the poles with nalgebra's solver
//! (`eps_scan::scan_range`), on random loops drawn log-uniformly over every documented
//! range of `geso analyze`: order 1..=12, T in [1e-7, 1e-2] s, w_o in [1e-3, 1e6] rad/s
//! with w_o T <= 10, M in [1e-6, 1e6], D in {0} u [1e-6, 1e6], lag in {0} u [1e-300, 1] s,
//! a sensor delay of 0..=8 samples, both compensations, both controllers, kp in [1e-6, 1e12],
//! kd in [1e-6, 1e6], eps in [1e-3, 1e3]; the sampled and the continuous loop of each.
//!
//! `cargo test -p geso-lib --test eps_methods` runs 40 loops; the full sweep of 400 is
//! `scripts/eps-sweep.sh` (an ignored test printing its table).

mod common;

use common::loops::{engineering_loop, random_loop};
use geso::analysis::eps_range::{stable_range, EpsRange};
use geso::analysis::eps_scan::{scan_range, verdict_at, ScanRange};
use geso::analysis::loop_model::{AxisLoop, ClosedLoop};
use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;

/// The two ends agree to this relative difference: both bisect a margin computed by
/// backward-stable eigenvalue solvers to 1e-12; the crossing itself moves by the solvers'
/// rounding over the margin's slope, measured below 1e-7 on these loops.
const AGREE: f64 = 1e-6;

/// `b` within `a`'s stated relative uncertainty `u` (twice it, and at least [`AGREE`]).
fn close(a: f64, b: f64, u: f64) -> bool {
    (a - b).abs() <= (AGREE + 2.0 * u) * a.abs().max(b.abs())
}

/// `None` when the two agree, else what differs. Each method claims stability constant
/// from the loop's `eps` to each of its ends; an end is a located change or a bound (as
/// far as the method resolved). They contradict each other where one's located change
/// lies inside the other's claimed segment by more than the stated uncertainty, or where
/// both locate an end and the two differ by more than it.
fn disagreement(
    cl: &ClosedLoop,
    r: &EpsRange,
    s: &ScanRange,
    islands: &mut usize,
) -> Option<String> {
    let tol = |u: f64| AGREE + 2.0 * u;
    // a change of r's inside the scan's segment: the scan's grid may have stepped over an
    // island; the scan's own verdicts on either side of it settle it
    let mut confirmed = |c: f64, u: f64, toward_nominal: f64| {
        // the change lies within c (1 +- u): some width up to 4 u (at least 1e-6) shows it
        let widest = (4.0 * u).max(1e-6);
        let ok = (0..=12).map(|k| widest * 0.5f64.powi(k)).any(|w| {
            let (near, far) = (
                c * (1.0 + w * toward_nominal),
                c * (1.0 - w * toward_nominal),
            );
            verdict_at(cl, near) == Some(r.nominal_stable)
                && verdict_at(cl, far) == Some(!r.nominal_stable)
        });
        *islands += usize::from(ok);
        ok
    };
    let low_ok = match (r.low_is_bound, s.low_is_bound) {
        (false, false) => {
            close(r.low, s.low, r.low_uncertainty)
                || (r.low > s.low && confirmed(r.low, r.low_uncertainty, 1.0))
        }
        // the scan claims no change down to s.low: r's change must not lie above it
        (false, true) => {
            r.low <= s.low * (1.0 + tol(r.low_uncertainty))
                || confirmed(r.low, r.low_uncertainty, 1.0)
        }
        (true, false) => s.low <= r.low * (1.0 + AGREE),
        (true, true) => true,
    };
    let high_ok = match (r.high_is_bound, s.high_is_bound) {
        (false, false) => {
            close(r.high, s.high, r.high_uncertainty)
                || (r.high < s.high && confirmed(r.high, r.high_uncertainty, -1.0))
        }
        (false, true) => {
            r.high >= s.high * (1.0 - tol(r.high_uncertainty))
                || confirmed(r.high, r.high_uncertainty, -1.0)
        }
        (true, false) => s.high >= r.high * (1.0 - AGREE),
        (true, true) => true,
    };
    let ok = r.nominal_stable == s.nominal_stable && low_ok && high_ok;
    (!ok).then(|| format!("crossing conditions {r:?}\n  scan {s:?}"))
}

/// Outcome counts of a sweep.
#[derive(Default, Debug)]
struct Tally {
    loops: usize,
    agree: usize,
    refused: usize,
    stable: usize,
    floor: usize,
    located: usize,
    scan_refused: usize,
    islands: usize,
    failures: Vec<String>,
}

fn check(axis: &AxisLoop, cl: &ClosedLoop, label: &str, tally: &mut Tally) {
    tally.loops += 1;
    match (stable_range(cl), scan_range(cl, 40.0, 1e300)) {
        (Ok(r), Ok(s)) => match disagreement(cl, &r, &s, &mut tally.islands) {
            None => {
                tally.agree += 1;
                tally.stable += usize::from(r.nominal_stable);
                tally.floor += usize::from(r.low_is_bound);
                tally.located += usize::from(
                    !r.low_is_bound && !s.low_is_bound && !r.high_is_bound && !s.high_is_bound,
                );
            }
            Some(d) => tally.failures.push(format!("{label} {axis:?}\n  {d}")),
        },
        (Err(e), _) => {
            // a refusal is an answer ("right or refused"), counted and shown
            tally.refused += 1;
            eprintln!("refused ({label}): {e}: {axis:?}");
        }
        (Ok(_), Err(geso::analysis::loop_model::LoopError::Unresolved(_))) => {
            tally.agree += 1;
            tally.scan_refused += 1;
        }
        (Ok(r), Err(e)) => tally.failures.push(format!(
            "{label} {axis:?}\n  scan failed: {e}; crossing conditions {r:?}"
        )),
    }
}

fn sweep(loops: usize, seed: u64, draw: fn(&mut Xoshiro256PlusPlus) -> AxisLoop) -> Tally {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut tally = Tally::default();
    for _ in 0..loops {
        let axis = draw(&mut rng);
        match axis.sampled() {
            Ok(cl) => check(&axis, &cl, "sampled", &mut tally),
            Err(e) => {
                tally.loops += 1;
                tally.refused += 1;
                eprintln!("loop refused: {e}: {axis:?}");
            }
        }
        match axis.continuous() {
            Ok(cl) => check(&axis, &cl, "continuous", &mut tally),
            Err(e) => {
                tally.loops += 1;
                tally.refused += 1;
                eprintln!("loop refused: {e}: {axis:?}");
            }
        }
    }
    tally
}

fn report(t: &Tally) {
    println!(
        "| loops (sampled + continuous) | agree | disagree | refused | scan refused | stable at their eps | low end a bound | both ends located by both | islands the grid stepped over, confirmed |\n|---|---|---|---|---|---|---|---|---|\n| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
        t.loops,
        t.agree,
        t.failures.len(),
        t.refused,
        t.scan_refused,
        t.stable,
        t.floor,
        t.located,
        t.islands
    );
    for f in &t.failures {
        println!("DISAGREE {f}");
    }
}

#[test]
fn the_crossing_conditions_agree_with_a_scan_of_the_poles_on_random_loops() {
    let t = sweep(40, 2026, random_loop);
    report(&t);
    assert!(t.failures.is_empty(), "{} disagreements", t.failures.len());
    assert!(
        t.refused * 4 <= t.loops,
        "{} of {} refused",
        t.refused,
        t.loops
    );
}

#[test]
fn the_crossing_conditions_agree_with_a_scan_on_random_engineering_loops() {
    let t = sweep(40, 2027, engineering_loop);
    report(&t);
    assert!(t.failures.is_empty(), "{} disagreements", t.failures.len());
    assert!(
        t.refused * 20 <= t.loops,
        "{} of {} refused",
        t.refused,
        t.loops
    );
    assert!(
        t.stable * 2 >= t.loops,
        "only {} of {} stable",
        t.stable,
        t.loops
    );
}

#[test]
#[ignore = "the full sweep: scripts/eps-sweep.sh"]
fn full_sweep_of_400_random_loops_over_the_documented_ranges() {
    let t = sweep(400, 25, random_loop);
    report(&t);
    assert!(t.failures.is_empty(), "{} disagreements", t.failures.len());
}

#[test]
#[ignore = "the full sweep: scripts/eps-sweep.sh"]
fn full_sweep_of_400_random_engineering_loops() {
    let t = sweep(400, 26, engineering_loop);
    report(&t);
    assert!(t.failures.is_empty(), "{} disagreements", t.failures.len());
}

#[test]
fn the_shifted_exponential_keeps_its_digits_near_the_identity() {
    use geso::analysis::loop_model::expm_minus_identity;
    // 1 x 1: exp_m1 is the closed form; the shifted form is what keeps a pole at z = 1 -
    // 1e-12 from cancelling. Relative to exp_m1 the error may reach about |x| u: the
    // condition number of exp at x (the doublings double it s = log2(2 |x|) times)
    for x in [-1e-12, 3e-9, -2e-5, 0.3, -4.0, 60.0] {
        let e = expm_minus_identity(&faer::Mat::from_fn(1, 1, |_, _| x))[(0, 0)];
        let tol = 4.0 * f64::EPSILON * x.abs().max(1.0) * x.exp_m1().abs();
        assert!((e - x.exp_m1()).abs() <= tol, "{x}: {e}");
    }
    // a Jordan block [[a, 1], [0, a]] t: e^(a t) - 1 on the diagonal, t e^(a t) above
    let (a, t) = (-3e-8, 2e-3);
    let e = expm_minus_identity(&faer::Mat::from_fn(2, 2, |i, j| match (i, j) {
        (0, 0) | (1, 1) => a * t,
        (0, 1) => t,
        _ => 0.0,
    }));
    assert!((e[(0, 0)] - (a * t).exp_m1()).abs() <= 1e-15 * (a * t).abs());
    assert!((e[(0, 1)] - t * (a * t).exp()).abs() <= 1e-15 * t);
    assert_eq!(e[(1, 0)], 0.0);
}

#[test]
fn the_loop_gain_is_the_cayley_realizations() {
    // L(w) by the LU of the shifted resolvent (margins, responses) against the Cayley
    // realization on the imaginary axis the margins' Hamiltonian is built from (a different
    // matrix, A_c = F (2 I + F)^-1, and a different solve), over eight decades below the
    // top frequency, wherever 1e-8 <= |L| <= 1e8 (the JSON frequency response's range)
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    for i in 0..40 {
        let axis = if i % 2 == 0 {
            engineering_loop(&mut rng)
        } else {
            random_loop(&mut rng)
        };
        for cl in [axis.sampled(), axis.continuous()] {
            let Ok(cl) = cl else { continue };
            let Ok(real) = cl.loop_realization(axis.eps) else {
                continue;
            };
            let gain = cl.loop_gain_fn(axis.eps);
            let top = cl.top_frequency();
            for k in 0..50 {
                let w = top * 10f64.powf(-8.0 * k as f64 / 49.0) * 0.999;
                let nu = match cl.sample_time {
                    Some(t) => (0.5 * w * t).tan(),
                    None => w,
                };
                let (a, b) = (gain(w), real.at(nu));
                if !(1e-8..=1e8).contains(&b.norm()) {
                    continue;
                }
                // both carry the rounding of their matrices over the conditioning of
                // (z - 1) I - F near its integrator's pole: measured up to 1.1e-6 (order 10
                // at w T = 3e-8, in the real part of an L that is nearly imaginary there),
                // 1e-14 where the margins are read
                assert!(
                    (a - b).norm() <= 1e-5 * b.norm(),
                    "{axis:?} at {w}: {a} against {b}"
                );
            }
        }
    }
}
