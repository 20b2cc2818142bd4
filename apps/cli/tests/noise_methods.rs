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
        // none, one sample, or up to a plant file's 8
        measurement_delay: match rng.random_range(0..4) {
            0 | 1 => 0,
            2 => 1,
            _ => rng.random_range(2..=8),
        },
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

/// `geso analyze`'s predicted RMS position error from white sensor noise against `geso
/// simulate` on a user's axis with that noise and nothing else (a plant file: mass,
/// damping, a 1e-12 m encoder, no disturbance), at rest, for `loops` random loops: order
/// 1..=6, `T` in [5e-5, 2e-4] s, `w_o T` in [0.05, 0.3], `w_c / w_o` in [0.1, 0.3], mass in
/// [0.1, 100] kg. Each run lasts `5e5 T` s (25 to 100 s), so that the simulated RMS, over
/// at least 600 correlation times of the loop, is within about 3 % of its mean. The worst
/// ratio of simulated to predicted is returned.
fn noise_against_simulate(loops: usize, samples: f64) -> f64 {
    let dir = std::env::temp_dir().join(format!("geso-noise-sim-{loops}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let geso = |args: &[String]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_geso"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2026);
    let mut worst: f64 = 1.0;
    let sigma = 1e-8;
    for k in 0..loops {
        let t = log_uniform(&mut rng, 5e-5, 2e-4);
        let w_o = log_uniform(&mut rng, 0.05, 0.3) / t;
        let w_c = log_uniform(&mut rng, 0.1, 0.3) * w_o;
        let mass = log_uniform(&mut rng, 0.1, 100.0);
        let damping = mass * w_c * log_uniform(&mut rng, 1e-3, 0.3);
        let order = rng.random_range(1..=6usize);
        let (kp, kd) = (w_c * w_c, 2.0 * 0.7 * w_c);
        let duration = samples * t;
        let plant = dir.join(format!("axis{k}.toml"));
        std::fs::write(
            &plant,
            format!(
                "name = \"q\"\nmass = {mass:e}\ndamping = {damping:e}\nforce_limit = 1e9\n[sensor]\nresolution = 1e-12\nnoise = {sigma:e}\nseed = {k}\n"
            ),
        )
        .unwrap();
        let rest = dir.join("rest.csv");
        std::fs::write(&rest, format!("t,q\n0,0\n{duration:e},0\n")).unwrap();
        let num = |v: f64| format!("{v:e}");
        let (t_s, w_s, kp_s, kd_s) = (num(t), num(w_o), num(kp), num(kd));
        let m_s = order.to_string();
        let out = dir.join(format!("out{k}"));
        // the loop, as both commands take it
        let the_loop = [
            "--order",
            m_s.as_str(),
            "--bandwidth",
            &w_s,
            "--sample-time",
            &t_s,
            "--kp",
            &kp_s,
            "--kd",
            &kd_s,
        ];
        let with_loop = |head: &[&str], tail: &[&str]| {
            let mut v: Vec<&str> = head.to_vec();
            v.extend_from_slice(&the_loop);
            v.extend_from_slice(tail);
            geso(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>())
        };
        with_loop(
            &[
                "simulate",
                "--plant",
                plant.to_str().unwrap(),
                "--trajectory",
                rest.to_str().unwrap(),
            ],
            &["--trace-every", "1000000", "--out", out.to_str().unwrap()],
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["status"], "ok", "loop {k}: {summary}");
        let simulated = summary["axes"][0]["rms_error"].as_f64().unwrap();
        let (mass_s, damping_s, sigma_s) = (num(mass), num(damping), num(sigma));
        let report: serde_json::Value = serde_json::from_str(&with_loop(
            &["analyze"],
            &[
                "--mass",
                &mass_s,
                "--damping",
                &damping_s,
                "--lag",
                "0",
                "--noise",
                &sigma_s,
                "--format",
                "json",
            ],
        ))
        .unwrap();
        let predicted = report["sampled"]["noise"]["position"].as_f64().unwrap();
        let ratio = simulated / predicted;
        println!(
            "loop {k}: m {order}, T {t:.3e} s, w_o {w_o:.1}, w_c {w_c:.1}, mass {mass:.3}: simulated {simulated:.4e} m, predicted {predicted:.4e} m, ratio {ratio:.4}"
        );
        if (ratio - 1.0).abs() > (worst - 1.0).abs() {
            worst = ratio;
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    worst
}

#[test]
fn the_noise_prediction_matches_geso_simulate_on_random_axes() {
    // three loops of 2e5 samples in the workspace tests (about 1.5 % of RMS noise each)
    let worst = noise_against_simulate(3, 2e5);
    assert!((worst - 1.0).abs() < 0.1, "worst ratio {worst}");
}

#[test]
#[ignore = "20 loops of 5e5 samples, about a minute: scripts/noise-vs-simulate.sh"]
fn the_noise_prediction_matches_geso_simulate_on_twenty_random_axes() {
    let worst = noise_against_simulate(20, 5e5);
    println!("worst simulated / predicted over 20 loops: {worst:.4}");
    assert!((worst - 1.0).abs() < 0.1, "worst ratio {worst}");
}
