//! The noise predictions of `geso analyze` and `geso tune` (`analysis::noise`): exactly
//! proportional to sigma, the shifted Stein solve against the frequency-domain integral,
//! and both against a simulation of the loop with white noise.

use geso::analysis::loop_model::{AxisLoop, ClosedLoop};
use geso::analysis::noise::{noise_integral, noise_rms, stein_noise_variances};
use geso::control::{Compensation, ControllerKind};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

fn log_uniform(rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo.ln()..=hi.ln())).exp()
}

/// A sampled loop an engineer would build (as in `eps_methods.rs`), with w_o T in
/// [lo, hi].
fn engineering_loop(rng: &mut Xoshiro256PlusPlus, wt: (f64, f64)) -> AxisLoop {
    let t = log_uniform(rng, 1e-7, 1e-2);
    let w_o = log_uniform(rng, wt.0, wt.1) / t;
    let w_c = log_uniform(rng, 0.01, 0.3) * w_o;
    let mass = log_uniform(rng, 1e-6, 1e6);
    AxisLoop {
        order: rng.random_range(1..=8),
        bandwidth: w_o.min(1e6),
        poles: None,
        mass,
        damping: mass * log_uniform(rng, 1e-3, 1.0) * w_c,
        eps: log_uniform(rng, 0.8, 1.25),
        lag: (rng.random_range(0..2) == 0).then(|| log_uniform(rng, 1e-3, 1.0) / w_o),
        measurement_delay: rng.random_range(0..2) == 0,
        kp: w_c * w_c,
        kd: 2.0 * 0.7 * w_c,
        controller: ControllerKind::Geso,
        compensation: if rng.random_range(0..2) == 0 {
            Compensation::Hold
        } else {
            Compensation::Interval
        },
        sample_time: t,
    }
}

#[test]
fn the_noise_prediction_is_exactly_proportional_to_sigma() {
    // the fast loop whose prediction once read 0.0, 6.25e-10, 1.52e-8, 1.38e-8 m for
    // sigma = 1e-9 .. 1e-6
    let axis = AxisLoop {
        order: 2,
        bandwidth: 620127.65,
        mass: 1e-6,
        damping: 2.5,
        sample_time: 1e-7,
        ..AxisLoop::paper(1.0, Some(50e-6)).unwrap()
    };
    let cl = axis.sampled().unwrap();
    let unit = noise_rms(&cl, 1.0).unwrap();
    assert!(unit.position > 0.0 && unit.force > 0.0);
    for sigma in [1e-9, 1e-8, 1e-7, 1e-6] {
        let n = noise_rms(&cl, sigma).unwrap();
        assert_eq!(n.position, unit.position * sigma);
        assert_eq!(n.force, unit.force * sigma);
    }
    // the integral, against a brute-force trapezoid on 2e5 points in log theta
    let v = noise_integral(&cl).unwrap();
    let n = cl.a.nrows();
    let h = |theta: f64| {
        let z = num_complex::Complex64::from_polar(1.0, theta);
        let m = faer::Mat::from_fn(n, n, |i, j| {
            let d = if i == j {
                z
            } else {
                num_complex::Complex64::new(0.0, 0.0)
            };
            d - cl.a[(i, j)]
        });
        let rhs = faer::Mat::from_fn(n, 1, |i, _| num_complex::Complex64::new(cl.b[(i, 3)], 0.0));
        let x = faer::linalg::solvers::Solve::solve(&m.partial_piv_lu(), &rhs);
        (0..n)
            .map(|j| x[(j, 0)] * cl.c[(1, j)])
            .sum::<num_complex::Complex64>()
            .norm_sqr()
    };
    let (a, b, points) = ((1e-14f64).ln(), std::f64::consts::PI.ln(), 200_000);
    let du = (b - a) / points as f64;
    let trapezoid: f64 = (0..=points)
        .map(|k| {
            let u = a + k as f64 * du;
            let w = if k == 0 || k == points { 0.5 } else { 1.0 };
            w * h(u.exp()) * u.exp() * du
        })
        .sum::<f64>()
        / std::f64::consts::PI;
    assert!(
        (v[0] - trapezoid).abs() <= 1e-3 * trapezoid,
        "integral {} trapezoid {trapezoid}",
        v[0]
    );
}

#[test]
fn the_noise_integral_agrees_with_the_shifted_stein_solve_on_random_loops() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut compared = 0;
    for _ in 0..60 {
        let axis = engineering_loop(&mut rng, (1e-3, 1.0));
        let Ok(cl) = axis.sampled() else { continue };
        if !cl.is_stable() {
            continue;
        }
        let Ok((stein, err)) = stein_noise_variances(&cl) else {
            continue;
        };
        if err > 1e-8 {
            continue;
        }
        let integral = noise_integral(&cl).unwrap();
        for k in 0..2 {
            assert!(
                (stein[k] - integral[k]).abs() <= 1e-5 * stein[k],
                "{axis:?}: output {k}: Stein {} integral {}",
                stein[k],
                integral[k]
            );
        }
        compared += 1;
    }
    assert!(compared >= 30, "only {compared} loops compared");
}

/// The RMS position of the loop simulated with unit white sensor noise, after a
/// settling time.
fn simulated_rms(cl: &ClosedLoop, samples: usize, seed: u64) -> f64 {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let inputs: Vec<[f64; 5]> = (0..samples)
        .map(|_| [0.0, 0.0, 0.0, rng.sample(StandardNormal), 0.0])
        .collect();
    let out = cl.simulate(&inputs);
    let settle = samples / 10;
    let sum: f64 = out[settle..].iter().map(|o| o[1] * o[1]).sum();
    (sum / (samples - settle) as f64).sqrt()
}

#[test]
fn the_noise_prediction_matches_a_simulation_of_the_loop_on_random_loops() {
    // loops whose slowest pole decays within 100 samples (1 - |z| >= 1e-2), so that 1e5
    // samples hold about 1000 correlation times: the simulated RMS is then within a few
    // percent of its expectation
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(12);
    let mut compared = 0;
    let mut worst: f64 = 0.0;
    for k in 0..400 {
        if compared == 20 {
            break;
        }
        let axis = engineering_loop(&mut rng, (0.05, 1.0));
        let Ok(cl) = axis.sampled() else { continue };
        if !(cl.spectral_radius() <= 0.99) {
            continue;
        }
        let predicted = noise_rms(&cl, 1.0).unwrap().position;
        let simulated = simulated_rms(&cl, 100_000, k);
        let ratio = simulated / predicted;
        worst = worst.max((ratio - 1.0).abs());
        assert!(
            (ratio - 1.0).abs() <= 0.1,
            "{axis:?}: simulated {simulated} predicted {predicted}"
        );
        compared += 1;
    }
    println!("{compared} loops, worst |simulated / predicted - 1| = {worst:.4}");
    assert_eq!(compared, 20);
}
