//! The linear loop model and its eps range against the simulator and independent checks.

use geso::analysis::eps_range::stable_range;
use geso::analysis::loop_model::AxisLoop;
use geso::closed_loop::{run, ClosedLoopConfig, RunStatus};
use geso::control::Compensation;
use stage_model::params::StageParams;

/// The paper's y axis as the simulator sees it with every nonlinear disturbance off.
fn linear_stage(eps: f64, lag: bool) -> ClosedLoopConfig {
    linear_stage_with(eps, lag, false)
}

/// [`linear_stage`], the sensor one sample late when `delay`.
fn linear_stage_with(eps: f64, lag: bool, delay: bool) -> ClosedLoopConfig {
    let mut params = StageParams::default().without_disturbances();
    params.disturbances.current_lag.enabled = lag;
    params.sensor.resolution = 1e-15;
    params.sensor.delay = delay;
    params.mover.input_gain_error = [eps; 3];
    // an ideal motor (the parameter file's range: beyond 1 m of magnet period there are no
    // commutation effects): the commutation held over a sample while the mover moves scales
    // the force by cos(2 pi v s / period), 1 - 7e-7 at the paper's speed and 32 mm period,
    // a nonlinearity the linear model leaves out (it moves the RMS error by 3.7e-6 relative)
    params.motors.magnet_period = 1e3;
    ClosedLoopConfig {
        params,
        ..ClosedLoopConfig::default()
    }
}

/// A plant file's axis (2 kg, the controller assuming 1.8, 5 N s/m, a 0.1 ms current lag,
/// a 1e-12 m sensor, no disturbance) with its sensor `delay` samples late, a 20 mm move:
/// the sampled run's tracking error against the linear model's (its chain of `delay`
/// registers), sample by sample.
#[test]
fn the_linear_model_reproduces_a_users_axis_for_every_sensor_delay() {
    use geso::plant::single_axis::SingleAxis;
    use geso::sampled_loop::{linear_loop, run_plant};
    use stage_model::trajectory::{PointToPoint, Trajectory};
    let mv = PointToPoint {
        from: [0.0; 3],
        to: [0.02, 0.0, 0.0],
        start: 0.05,
        duration: 0.3,
    };
    let mut last_rms = 0.0;
    for delay in 0..=8 {
        let text = format!(
            "mass = 2.0\nnominal_mass = 1.8\ndamping = 5.0\nforce_limit = 1e6\nlag = 1e-4\n[sensor]\nresolution = 1e-12\ndelay = {delay}\n"
        );
        let mut axis = SingleAxis::from_toml(&text).unwrap();
        let params = axis.params().clone();
        // RK4 at 32 steps per sample (the lag is one sample): its error on the 20 mm move,
        // (h / lag)^4 / 2880 of the lag's transient, stays below 1e-13 m
        let cfg = ClosedLoopConfig {
            duration: Some(0.5),
            substeps: 32,
            ..ClosedLoopConfig::default()
        };
        let mut sim = Vec::new();
        run_plant(&mut axis, &mv, &cfg, |s| {
            sim.push((s.t, s.q[0] - s.q_ref[0]))
        })
        .unwrap();
        let model = linear_loop(&params, &cfg, None, cfg.controller);
        assert_eq!(model.measurement_delay, delay);
        let inputs: Vec<[f64; 5]> = sim
            .iter()
            .map(|&(t, _)| {
                let r = mv.motion(t);
                let ff = mv.motion(t + cfg.feedforward_lead)[2][0];
                [r[0][0], r[1][0], ff, 0.0, 0.0]
            })
            .collect();
        let lin = model.sampled().unwrap().simulate(&inputs);
        let rms = |e: &dyn Fn(usize) -> f64| {
            (sim.iter()
                .enumerate()
                .map(|(k, _)| e(k).powi(2))
                .sum::<f64>()
                / sim.len() as f64)
                .sqrt()
        };
        let (rms_sim, rms_lin) = (rms(&|k| sim[k].1), rms(&|k| lin[k][0]));
        let worst = rms(&|k| sim[k].1 - lin[k][0]);
        println!(
            "delay {delay}: RMS error simulator {rms_sim:.6e} m, linear model {rms_lin:.6e} m, RMS difference {worst:.1e} m"
        );
        // the difference is the sensor's rounding to 1e-12 m (RMS 2.9e-13 m, fed back
        // through the loop; measured 8.7e-14 m at delay 0, 5.4e-13 m at 7) and RK4's: one
        // step of the sensor plus 1e-6 of the error (the stage's bound) holds it (8 samples:
        // 3.1e-11 m, 5.6e-7 of the error, the loop's least damped mode ringing longer)
        assert!(
            worst <= 1e-12 + 1e-6 * rms_sim,
            "delay {delay}: {worst:e} vs {rms_sim:e}"
        );
        // each sample of delay costs tracking: the error grows with it
        assert!(rms_sim > last_rms, "delay {delay}");
        last_rms = rms_sim;
    }
}

#[test]
fn the_linear_model_reproduces_the_simulator() {
    // With every nonlinear disturbance off (the damping stays), an ideal motor and a
    // 1e-15 m sensor, the simulator's y axis is the linear loop: its tracking error over the
    // paper run equals the linear model's, sample by sample, up to the 5e-16 m quantization
    // and the RK4 error
    for (eps, lag, delay) in [
        (1.0, false, false),
        (0.85, true, false),
        (1.3, true, false),
        (0.85, true, true),
    ] {
        let cfg = linear_stage_with(eps, lag, delay);
        let mut sim = Vec::new();
        run(&cfg, |s| sim.push((s.t, s.q[1] - s.q_ref[1]))).unwrap();
        let mut axis = AxisLoop::paper(eps, None).unwrap();
        axis.damping = cfg.params.mover.damping[1];
        axis.lag = lag.then_some(cfg.params.disturbances.current_lag.time_constant);
        axis.measurement_delay = usize::from(delay);
        let model = axis.sampled().unwrap();
        let (traj, _) = cfg.scenario.trajectory();
        let inputs: Vec<[f64; 5]> = sim
            .iter()
            .map(|&(t, _)| {
                let r = traj.motion(t);
                let ff = traj.motion(t + cfg.feedforward_lead)[2];
                [r[0][1], r[1][1], ff[1], 0.0, 0.0]
            })
            .collect();
        let lin = model.simulate(&inputs);
        let rms = |e: &mut dyn Iterator<Item = f64>| {
            let v: Vec<f64> = e.collect();
            (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
        };
        let window = |k: usize| sim[k].0 >= cfg.settle;
        let rms_sim = rms(&mut (0..sim.len()).filter(|&k| window(k)).map(|k| sim[k].1));
        let rms_lin = rms(&mut (0..sim.len()).filter(|&k| window(k)).map(|k| lin[k][0]));
        let worst = (0..sim.len())
            .map(|k| (sim[k].1 - lin[k][0]).abs())
            .fold(0.0, f64::max);
        println!(
            "eps {eps}, lag {lag}, delay {delay}: RMS e_y simulator {rms_sim:.6e} m, linear model {rms_lin:.6e} m (relative {:.1e}), worst sample {worst:.1e} m",
            (rms_sim - rms_lin).abs() / rms_sim
        );
        assert!((rms_sim - rms_lin).abs() <= 1e-6 * rms_sim);
    }
}

#[test]
fn the_eps_range_matches_a_fine_scan_of_the_spectral_radius() {
    // a second method: the spectral radius of A(eps) on a grid of 2000 points in [0.3, 4],
    // whose sign changes bracket the crossings the Kronecker method finds
    for lag in [None, Some(50e-6)] {
        for comp in [Compensation::Hold, Compensation::Interval] {
            let mut axis = AxisLoop::paper(1.0, lag).unwrap();
            axis.compensation = comp;
            let cl = axis.sampled().unwrap();
            let r = stable_range(&cl).unwrap();
            let radius = |eps: f64| {
                cl.with_eps(eps)
                    .eigenvalues()
                    .unwrap()
                    .iter()
                    .map(|z| z.norm())
                    .fold(0.0, f64::max)
            };
            check_scan(
                r.low,
                r.high,
                radius,
                1.0,
                &format!("sampled, lag {lag:?}, {comp:?}"),
            );
            if comp == Compensation::Hold {
                // the continuous-time loop: largest real part against 0
                let cl = axis.continuous().unwrap();
                let r = stable_range(&cl).unwrap();
                let abscissa = |eps: f64| {
                    cl.with_eps(eps)
                        .eigenvalues()
                        .unwrap()
                        .iter()
                        .map(|z| z.re)
                        .fold(f64::NEG_INFINITY, f64::max)
                };
                check_scan(
                    r.low,
                    r.high,
                    abscissa,
                    0.0,
                    &format!("continuous, lag {lag:?}"),
                );
            }
        }
    }
}

/// `margin(eps) < edge` is stability; its sign changes on a grid of 2000 points in [0.3, 4]
/// bracket the crossings, and `(low, high)` must be the two of them, sharp to 1e-9.
fn check_scan(low: f64, high: f64, margin: impl Fn(f64) -> f64, edge: f64, what: &str) {
    let stable = |eps: f64| margin(eps) < edge;
    let grid: Vec<f64> = (0..=2000).map(|i| 0.3 + 3.7 * i as f64 / 2000.0).collect();
    let scan: Vec<(f64, f64)> = grid
        .windows(2)
        .filter(|w| stable(w[0]) != stable(w[1]))
        .map(|w| (w[0], w[1]))
        .collect();
    println!("{what}: ({low:.6}, {high:.6}); scan brackets {scan:?}");
    assert_eq!(scan.len(), 2, "{what}: {scan:?}");
    assert!(scan[0].0 <= low && low <= scan[0].1, "{what}");
    assert!(scan[1].0 <= high && high <= scan[1].1, "{what}");
    assert!(
        stable(low * (1.0 + 1e-9)) && !stable(low * (1.0 - 1e-9)),
        "{what}"
    );
    assert!(
        stable(high * (1.0 - 1e-9)) && !stable(high * (1.0 + 1e-9)),
        "{what}"
    );
}

#[test]
fn the_simulator_confirms_the_eps_range() {
    // the realistic stage (every disturbance, quantized encoders): just inside the lower end
    // of the interval the run converges, just outside it grows (or saturates)
    let axis = AxisLoop::paper(1.0, Some(50e-6)).unwrap();
    let r = stable_range(&axis.sampled().unwrap()).unwrap();
    let status = |eps: f64| {
        let mut cfg = ClosedLoopConfig::default();
        cfg.params.mover.input_gain_error = [1.0, eps, 1.0];
        cfg.duration = Some(3.0);
        run(&cfg, |_| {}).unwrap().status()
    };
    let (inside, outside) = (status(r.low * 1.05), status(r.low * 0.95));
    println!(
        "eps range ({:.4}, {:.4}); at 1.05 low {inside:?}, at 0.95 low {outside:?}",
        r.low, r.high
    );
    assert_eq!(inside, RunStatus::Ok);
    assert_ne!(outside, RunStatus::Ok);
}

#[test]
fn the_margins_agree_with_the_eps_range_and_the_characteristic_polynomial() {
    for lag in [None, Some(50e-6)] {
        let axis = AxisLoop::paper(1.0, lag).unwrap();
        for cl in [axis.sampled().unwrap(), axis.continuous().unwrap()] {
            let (m, range) = cl.margins(1.0).unwrap();
            println!("lag {lag:?}, sampled {}: {m:?}", cl.sample_time.is_some());
            // at the gain margin's frequency L is real and negative, of modulus 1 / margin
            for g in [m.gain_db.unwrap(), m.gain_low_db.unwrap()] {
                let l = cl.loop_gain(1.0, g.omega);
                let ratio = 10f64.powf(g.value / 20.0);
                assert!((l.norm() * ratio - 1.0).abs() < 1e-6, "{l} {ratio}");
                assert!(l.re < 0.0 && l.im.abs() < 1e-6 * l.norm(), "{l}");
            }
            assert!((10f64.powf(m.gain_db.unwrap().value / 20.0) - range.high).abs() < 1e-12);
            // 1 + L = det(zI - A) / det(zI - A_0), a second formula for the loop gain
            let w = 37.0;
            let z = match cl.sample_time {
                Some(t) => num_complex::Complex64::from_polar(1.0, w * t),
                None => num_complex::Complex64::new(0.0, w),
            };
            let det = |a: &faer::Mat<f64>| {
                a.eigenvalues()
                    .unwrap()
                    .iter()
                    .fold(num_complex::Complex64::new(1.0, 0.0), |p, lam| {
                        p * (z - lam)
                    })
            };
            let ratio = det(&cl.a) / det(&cl.a0);
            let one_plus_l = 1.0 + cl.loop_gain(1.0, w);
            assert!(
                (ratio - one_plus_l).norm() < 1e-6 * one_plus_l.norm(),
                "{ratio} vs {one_plus_l}"
            );
            let pm = m.phase_deg.unwrap();
            assert!(pm.value > 0.0 && m.modulus.value > 0.0 && m.modulus.value < 1.0);
            assert!((cl.loop_gain(1.0, pm.omega).norm() - 1.0).abs() < 1e-9);
        }
    }
}

#[test]
fn the_predicted_noise_response_matches_the_simulator() {
    // white sensor noise of 10 nm on the linear stage: the difference between runs with and
    // without the noise is the loop's noise response, whose RMS over 3 s (30 000 samples)
    // the Stein equation predicts. The x axis: its encoder reads the noise as it is (y is
    // the mean of two encoders, whose noise is sigma / sqrt 2)
    let sigma = 1e-8;
    let trace = |noise: f64| {
        let mut cfg = linear_stage(1.0, true);
        cfg.params.sensor.noise = noise;
        cfg.duration = Some(3.0);
        let mut v = Vec::new();
        run(&cfg, |s| v.push((s.q[0], s.tau_r[0]))).unwrap();
        v
    };
    let (quiet, noisy) = (trace(0.0), trace(sigma));
    let rms = |f: &dyn Fn(usize) -> f64| {
        let n = quiet.len();
        ((0..n).map(|k| f(k).powi(2)).sum::<f64>() / n as f64).sqrt()
    };
    let position = rms(&|k| noisy[k].0 - quiet[k].0);
    let force = rms(&|k| noisy[k].1 - quiet[k].1);
    let cfg = linear_stage(1.0, true);
    let mut axis =
        AxisLoop::paper(1.0, Some(cfg.params.disturbances.current_lag.time_constant)).unwrap();
    axis.damping = cfg.params.mover.damping[0];
    let predicted = geso::analysis::noise::noise_rms(&axis.sampled().unwrap(), sigma).unwrap();
    println!(
        "RMS from 10 nm sensor noise: position {position:.4e} m (predicted {:.4e}), force {force:.4e} N (predicted {:.4e})",
        predicted.position, predicted.force
    );
    assert!((position / predicted.position - 1.0).abs() < 0.1);
    assert!((force / predicted.force - 1.0).abs() < 0.1);
}

#[test]
fn the_predicted_ripple_error_matches_the_simulator() {
    // A sinusoidal force on y: PWM current ripple of 10 mA at 100 Hz on the linear stage
    // (ideal motor, so every electrical angle stays near 0 and motor k's thrust gains
    // K a sin(w t + k)); the Y motors (k = 2, 3) push y with K a (sin(w t + 2) + sin(w t + 3)).
    // The steady error amplitude at rest after the move, from a least-squares fit of a
    // constant and the sinusoid over 0.9-1.5 s, against the exact sampled response.
    let (freq, amp) = (100.0, 0.01);
    let mut cfg = linear_stage(1.0, true);
    cfg.params.disturbances.pwm_ripple.enabled = true;
    cfg.params.disturbances.pwm_ripple.frequency = freq;
    cfg.params.disturbances.pwm_ripple.amplitude = amp;
    let mut samples = Vec::new();
    run(&cfg, |s| samples.push((s.t, s.q[1] - s.q_ref[1]))).unwrap();
    let w = std::f64::consts::TAU * freq;
    // normal equations of e = c0 + a cos(w t) + b sin(w t)
    let mut n = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for &(t, e) in samples.iter().filter(|s| s.0 >= 0.9) {
        let f = [1.0, (w * t).cos(), (w * t).sin()];
        for i in 0..3 {
            r[i] += f[i] * e;
            for j in 0..3 {
                n[i][j] += f[i] * f[j];
            }
        }
    }
    let m = nalgebra::Matrix3::from_fn(|i, j| n[i][j]);
    let x = m.lu().solve(&nalgebra::Vector3::from(r)).unwrap();
    let measured = x[1].hypot(x[2]);
    let k = cfg.params.motors.force_constant;
    let j = num_complex::Complex64::new(0.0, 1.0);
    let force = -j
        * k
        * amp
        * (num_complex::Complex64::from_polar(1.0, 2.0)
            + num_complex::Complex64::from_polar(1.0, 3.0));
    let mut axis =
        AxisLoop::paper(1.0, Some(cfg.params.disturbances.current_lag.time_constant)).unwrap();
    axis.damping = cfg.params.mover.damping[1];
    let predicted = (axis.sinusoidal_disturbance(w).unwrap() * force).norm();
    println!(
        "ripple {:.3} N at {w:.1} rad/s: error amplitude {measured:.4e} m simulated, {predicted:.4e} m predicted",
        force.norm()
    );
    assert!((measured / predicted - 1.0).abs() < 0.05);
}

#[test]
fn debug_tune() {
    use geso::analysis::tune::{tune, TuneSpec};
    let t0 = std::time::Instant::now();
    let spec = TuneSpec::new(AxisLoop::paper(1.0, Some(50e-6)).unwrap());
    let c = tune(&spec);
    println!("{} designs in {:?}", c.len(), t0.elapsed());
    for x in c.iter().take(8) {
        println!(
            "{} {:.1} {:?} {:?} {:?} {:?}",
            x.order, x.bandwidth, x.total_rms, x.modulus, x.eps_range, x.reason
        );
    }
}
