//! The margins of `geso analyze` (`ClosedLoop::margins`: every crossing of `|L| = 1` as an
//! eigenvalue of a Hamiltonian matrix, the peak of `|S|` by the level-set iteration, over the
//! whole band) against a second method: the loop gain by nalgebra's complex LU of the shifted
//! resolvent `(z - 1) I - (A_0 - I)` (no Hessenberg reduction, no Cayley transform) on a
//! logarithmic grid from `1e-12` of the top frequency to the top (Nyquist itself for the
//! sampled loop), each sign change of `|L| - 1` bisected and the grid's least `|1 + L|`
//! refined by golden-section search. On random loops over every documented range (the draws
//! of `eps_methods`), the sampled and the continuous loop of each:
//!
//! - every crossing the grid finds is among the exact ones (to 1e-9 in frequency), and every
//!   exact one is a crossing (`|L| = 1` to 1e-8 by the second evaluation), each tolerance
//!   on top of the two evaluations' own disagreement there (the loop's conditioning: up to
//!   1.2e-7 of `|L|` on these draws);
//! - the phase margin is the grid's, or smaller where the exact method found crossings the
//!   grid stepped over;
//! - the modulus margin is never above the grid's least value (1e-9), and the second
//!   evaluation gives the same value at its frequency (1e-9): the minimum is attained there.
//!
//! `cargo test -p geso-lib --test margin_methods` runs 30 loops; the full 300 with
//! `-- --ignored --nocapture` (`scripts/margin-sweep.sh`).

mod common;

use common::loops::{engineering_loop, random_loop};
use geso::analysis::loop_model::ClosedLoop;
use geso::analysis::response::log_grid;
use nalgebra::{Complex, DMatrix, DVector};
use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;

/// `L(omega)` by a full complex LU of the shifted resolvent.
fn loop_gain(cl: &ClosedLoop, eps: f64, omega: f64) -> Complex<f64> {
    let n = cl.a0.nrows();
    let delta = match cl.sample_time {
        Some(t) => {
            let half = 0.5 * omega * t;
            Complex::new(-2.0 * half.sin().powi(2), (omega * t).sin())
        }
        None => Complex::new(0.0, omega),
    };
    let m = DMatrix::from_fn(n, n, |i, j| {
        let d = if i == j {
            delta
        } else {
            Complex::new(0.0, 0.0)
        };
        d - Complex::new(cl.a0_shift[(i, j)], 0.0)
    });
    let b = DVector::from_fn(n, |i, _| Complex::new(cl.b_eps[(i, 0)], 0.0));
    let Some(x) = m.lu().solve(&b) else {
        return Complex::new(f64::INFINITY, 0.0);
    };
    let kx: Complex<f64> = (0..n).map(|j| x[j] * cl.k_row[(0, j)]).sum();
    -kx * eps
}

#[derive(Default)]
struct Tally {
    loops: usize,
    checked: usize,
    refused: usize,
    crossings: usize,
    beyond_grid: usize,
    failures: Vec<String>,
}

fn check(cl: &ClosedLoop, eps: f64, points: usize, label: &str, t: &mut Tally) {
    t.loops += 1;
    let Ok((m, _)) = cl.margins(eps) else {
        t.refused += 1;
        return;
    };
    t.checked += 1;
    let top = match cl.sample_time {
        Some(s) => std::f64::consts::PI / s,
        None => cl.top_frequency(),
    };
    let grid = log_grid(1e-12 * top, top, points);
    let mag = |w: f64| loop_gain(cl, eps, w).norm();
    let mut fail = |what: String| t.failures.push(format!("{label}: {what}"));
    // the grid's crossings, bisected
    let mut scan = Vec::new();
    for w in grid.windows(2) {
        let (fa, fb) = (mag(w[0]) - 1.0, mag(w[1]) - 1.0);
        if fa.is_finite() && fb.is_finite() && (fa < 0.0) != (fb < 0.0) {
            scan.push(geso::analysis::level_set::bisect(
                w[0],
                w[1],
                fa < 0.0,
                |v| mag(v) - 1.0,
            ));
        }
    }
    // the exact ones: all of them, as margins finds them
    let exact = cl.crossovers(eps).unwrap();
    t.crossings += exact.len();
    // the two evaluations' own disagreement at w, relative to |L|: the loop's conditioning,
    // which no method beats (measured up to 1.2e-7 on these draws); the tolerances sit on
    // top of it
    let library = cl.loop_gain_fn(eps);
    let noise_l = |w: f64| {
        let l = loop_gain(cl, eps, w);
        (library(w) - num_complex::Complex64::new(l.re, l.im)).norm() / l.norm()
    };
    for &w in &scan {
        let tol = 1e-9 + 40.0 * noise_l(w);
        if !exact.iter().any(|&e| (e - w).abs() <= tol * w) {
            fail(format!(
                "the grid's crossing at {w:e} rad/s is not among {exact:?}"
            ));
        }
    }
    for &w in &exact {
        let v = mag(w);
        if (v - 1.0).abs() > 1e-8 + 4.0 * noise_l(w) {
            fail(format!("a crossing at {w:e} rad/s where |L| = {v}"));
        }
        let tol = 1e-9 + 40.0 * noise_l(w);
        if !scan.iter().any(|&s| (s - w).abs() <= tol * w) {
            t.beyond_grid += 1;
        }
    }
    let pm_of = |w: f64| {
        let l = loop_gain(cl, eps, w);
        let mut pm = 180.0 + l.arg().to_degrees();
        if pm > 180.0 {
            pm -= 360.0;
        }
        pm
    };
    let scan_pm = scan
        .iter()
        .map(|&w| pm_of(w))
        .fold(None, |a: Option<f64>, p| {
            Some(a.map_or(p, |a| if p.abs() < a.abs() { p } else { a }))
        });
    match (m.phase_deg, scan_pm) {
        (None, Some(p)) => fail(format!("no phase margin, the grid's is {p}")),
        (Some(p), Some(s)) if p.value.abs() > s.abs() + 1e-7 * s.abs().max(1.0) => {
            fail(format!("phase margin {} above the grid's {s}", p.value))
        }
        (Some(p), _) if (pm_of(p.omega) - p.value).abs() > 1e-7 * p.value.abs().max(1.0) => {
            fail(format!(
                "phase margin {} but {} at its frequency",
                p.value,
                pm_of(p.omega)
            ))
        }
        _ => {}
    }
    // the modulus margin
    let sens = |w: f64| (1.0 + loop_gain(cl, eps, w)).norm();
    let (k, _) = grid.iter().enumerate().map(|(k, &w)| (k, sens(w))).fold(
        (0, f64::INFINITY),
        |m, (k, s)| if s < m.1 { (k, s) } else { m },
    );
    let (mut lo, mut hi) = (grid[k.saturating_sub(1)], grid[(k + 1).min(grid.len() - 1)]);
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (m1, m2) = (hi - golden * (hi - lo), lo + golden * (hi - lo));
        if sens(m1) < sens(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let w_grid = 0.5 * (lo + hi);
    let grid_min = sens(w_grid).min(sens(grid[k]));
    let mm = m.modulus;
    // the two evaluations' own disagreement there: the loop's conditioning, which no
    // method beats (measured up to 1.6e-8 of |1 + L| beside a 12-fold observer pole far
    // below Nyquist); 1e-9 on top of it
    let gain = cl.loop_gain_fn(eps);
    let noise = |w: f64| {
        (gain(w) - {
            let l = loop_gain(cl, eps, w);
            num_complex::Complex64::new(l.re, l.im)
        })
        .norm()
            / sens(w)
    };
    let tol = 1e-9 + 4.0 * noise(mm.omega).max(noise(w_grid));
    if mm.value > grid_min * (1.0 + tol) {
        fail(format!(
            "modulus margin {} above the grid's {grid_min}",
            mm.value
        ));
    }
    let at = sens(mm.omega);
    if (at - mm.value).abs() > tol * mm.value.max(1e-300) {
        fail(format!(
            "modulus margin {} but |1 + L| = {at} at its frequency {:e}",
            mm.value, mm.omega
        ));
    }
}

fn sweep(loops: usize, seed: u64, points: usize) -> Tally {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut t = Tally::default();
    for i in 0..loops {
        let axis = if i % 2 == 0 {
            random_loop(&mut rng)
        } else {
            engineering_loop(&mut rng)
        };
        for (cl, kind) in [
            (axis.sampled(), "sampled"),
            (axis.continuous(), "continuous"),
        ] {
            match cl {
                Ok(cl) => check(&cl, axis.eps, points, &format!("{kind} {axis:?}"), &mut t),
                Err(_) => {
                    t.loops += 1;
                    t.refused += 1;
                }
            }
        }
    }
    t
}

fn report(t: &Tally) {
    println!(
        "| loops (sampled + continuous) | checked | refused | crossings | crossings the grid stepped over | disagreements |\n|---|---|---|---|---|---|\n| {} | {} | {} | {} | {} | {} |",
        t.loops,
        t.checked,
        t.refused,
        t.crossings,
        t.beyond_grid,
        t.failures.len()
    );
    for f in &t.failures {
        println!("DISAGREE {f}");
    }
}

#[test]
fn the_margins_agree_with_a_dense_grid_on_random_loops() {
    let t = sweep(15, 2026, 3000);
    report(&t);
    assert!(t.failures.is_empty(), "{} disagreements", t.failures.len());
    assert!(
        t.checked * 2 >= t.loops,
        "{} of {} checked",
        t.checked,
        t.loops
    );
}

/// The loop: at T = 1e-6 the crossover (0.13 rad/s) lies below the former search
/// floor of 1e-7 of Nyquist; the margins are those analyze gives at T = 1e-4.
#[test]
fn a_crossover_far_below_nyquist_is_found() {
    use geso::analysis::loop_model::AxisLoop;
    let axis = |t: f64| AxisLoop {
        order: 3,
        bandwidth: 0.05,
        poles: None,
        mass: 8.0,
        damping: 0.0,
        eps: 1.0,
        lag: None,
        measurement_delay: 0,
        kp: 1e-4,
        kd: 0.02,
        controller: geso::control::ControllerKind::Geso,
        compensation: geso::control::Compensation::Interval,
        sample_time: t,
    };
    let (fast, _) = axis(1e-6).sampled().unwrap().margins(1.0).unwrap();
    let (slow, _) = axis(1e-4).sampled().unwrap().margins(1.0).unwrap();
    let (pf, ps) = (fast.phase_deg.unwrap(), slow.phase_deg.unwrap());
    assert!((pf.value - 26.105).abs() < 1e-3, "{pf:?}");
    assert!((pf.value - ps.value).abs() < 1e-3, "{pf:?} vs {ps:?}");
    assert!(
        (fast.modulus.value - 0.4422).abs() < 1e-4,
        "{:?}",
        fast.modulus
    );
}

#[test]
#[ignore = "the full sweep: scripts/margin-sweep.sh"]
fn full_sweep_of_300_random_loops() {
    let t = sweep(150, 25, 20000);
    report(&t);
    assert!(t.failures.is_empty(), "{} disagreements", t.failures.len());
}

/// The sensor delay's registers make a defective pole at z = 0: the verdict of the eps range
/// no longer drowns in an infinite rounding error (`geso analyze --mass 3 --damping 6 --lag
/// 2e-4 --delay 2 -m 2 -w 10 --wc 2.5` exited 1 with "rounding error (inf)"; delay 1 or 3
/// was fine).
#[test]
fn a_defective_pole_leaves_the_verdict_and_the_margins() {
    use geso::analysis::eps_range::stable_range;
    use geso::analysis::loop_model::AxisLoop;
    for delay in 1..=3 {
        let axis = AxisLoop {
            order: 2,
            bandwidth: 10.0,
            poles: None,
            mass: 3.0,
            damping: 6.0,
            eps: 1.0,
            lag: Some(2e-4),
            measurement_delay: delay,
            kp: 6.25,
            kd: 5.0,
            controller: geso::control::ControllerKind::Geso,
            compensation: geso::control::Compensation::Interval,
            sample_time: 1e-4,
        };
        let cl = axis.sampled().unwrap();
        let range = stable_range(&cl).unwrap();
        assert!(range.nominal_stable, "delay {delay}");
        assert!(
            range.low > 0.2 && range.high < 5.0,
            "delay {delay}: {range:?}"
        );
        let (m, _) = cl.margins(1.0).unwrap();
        assert!(m.phase_deg.unwrap().value > 40.0, "delay {delay}: {m:?}");
    }
}
