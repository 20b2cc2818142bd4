//! The stage model against independent references: closed-form LTI solutions, RK4's order,
//! ripple periods, the allocation QP against exhaustive active-set enumeration, the energy
//! balance, and the disturbance-free plant equation.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use stage_model::allocation::Allocator;
use stage_model::motors::{ForceLaw, Geometry};
use stage_model::params::StageParams;
use stage_model::stage::Stage;
use stage_model::trajectory::{Chain, Circle, Lissajous, PointToPoint, Scan, Trajectory, ORDERS};

/// Disturbance-free stage whose magnets are so long that the held commutation never drifts:
/// the plant is LTI, `m x'' + d x' = K i`.
fn lti_params(lag: bool) -> StageParams {
    let mut p = StageParams::default().without_disturbances();
    p.motors.magnet_period = 1e9; // an ideal motor (the top of the range)
    p.disturbances.current_lag.enabled = lag;
    p
}

#[test]
fn rk4_matches_the_exact_solution_of_the_lti_plant() {
    // One axis at a time (a translation in x keeps the X motors' lever arms, a pure rotation
    // keeps every arm): m x'' + d x' = F with the force held over 1 s at 10 kHz, 4 substeps.
    for axis in 0..3 {
        let p = lti_params(false);
        let mass = [p.mover.mass, p.mover.mass, p.mover.inertia][axis];
        let damp = p.mover.damping[axis];
        let mut stage = Stage::new(p).unwrap();
        let mut v0 = [0.0; 3];
        v0[axis] = [0.01, -0.02, 0.001][axis];
        stage.set_motion([0.0; 3], v0);
        let mut tau = [0.0; 3];
        tau[axis] = [3.0, -2.0, 0.05][axis];
        stage.command(tau, [0.0; 3]).unwrap();
        for _ in 0..10_000 {
            stage.advance(1e-4, 4);
        }
        let t = stage.time();
        let a = damp / mass;
        let vinf = tau[axis] / damp;
        let v = vinf + (v0[axis] - vinf) * (-a * t).exp();
        let x = vinf * t + (v0[axis] - vinf) * (1.0 - (-a * t).exp()) / a;
        let (q, w) = (stage.pose(), stage.velocity());
        assert!(
            (q[axis] - x).abs() <= 1e-12 * x.abs(),
            "axis {axis}: {} vs {x}",
            q[axis]
        );
        assert!(
            (w[axis] - v).abs() <= 1e-12 * v.abs(),
            "axis {axis}: {} vs {v}",
            w[axis]
        );
        for other in (0..3).filter(|&o| o != axis) {
            assert!(q[other].abs() < 1e-15 && w[other].abs() < 1e-15);
        }
    }
}

#[test]
fn rk4_converges_with_fourth_order() {
    // With the current lag on (tau_c = 50 us) the plant is a stiffer LTI system; compare
    // 4, 8 and 16 substeps per 100 us sample with a 1024-substep reference.
    // The command alternates every sample so that the current transient never settles.
    let run = |substeps: u32| {
        let mut s = Stage::new(lti_params(true)).unwrap();
        for k in 0..20 {
            let f = if k % 2 == 0 { 5.0 } else { -3.0 };
            s.command([f, 0.0, 0.0], [0.0; 3]).unwrap();
            s.advance(1e-4, substeps);
        }
        s.velocity()[0]
    };
    let reference = run(1024);
    let e: Vec<f64> = [4, 8, 16]
        .iter()
        .map(|&n| (run(n) - reference).abs())
        .collect();
    let order1 = (e[0] / e[1]).log2();
    let order2 = (e[1] / e[2]).log2();
    assert!(
        order1 > 3.7 && order1 < 4.5,
        "observed order {order1} ({e:?})"
    );
    assert!(
        order2 > 3.7 && order2 < 4.5,
        "observed order {order2} ({e:?})"
    );
}

/// Thrust ripple of motor X1 at position x for a 10 N request with ideal commutation.
fn ripple(p: &StageParams, x: f64) -> f64 {
    let g = Geometry::new(p);
    let law = ForceLaw::new(p);
    let theta = g.electrical_angle(0, [x, 0.0, 0.0]);
    let i = 10.0 / p.motors.force_constant;
    law.thrust(0, theta, [i * theta.cos(), i * theta.sin()], 0.0) - 10.0
}

#[test]
fn ripple_harmonics_have_period_tau_p_over_k() {
    let base = StageParams::default().without_disturbances();
    let tau_p = base.motors.magnet_period;
    for k in [1usize, 2, 4] {
        let mut p = base.clone();
        match k {
            1 => p.disturbances.current_offset.enabled = true,
            2 => p.disturbances.gain_mismatch.enabled = true,
            _ => p.disturbances.field_distortion.enabled = true,
        }
        let period = tau_p / k as f64;
        let mut amp = 0.0_f64;
        for s in 0..200 {
            let x = 0.0123 + s as f64 * 1e-4;
            let r = ripple(&p, x);
            amp = amp.max(r.abs());
            assert!((r - ripple(&p, x + period)).abs() < 1e-12, "k={k}");
        }
        assert!(amp > 1e-3, "harmonic {k} has no ripple");
        // not periodic with half the period: the ripple really is harmonic k
        let worst = (0..200)
            .map(|s| {
                let x = 0.0123 + s as f64 * 1e-4;
                (ripple(&p, x) - ripple(&p, x + period / 2.0)).abs()
            })
            .fold(0.0, f64::max);
        assert!(worst > 0.5 * amp, "k={k}");
    }
}

#[test]
fn ripple_frequency_scales_with_velocity() {
    let mut p = StageParams::default().without_disturbances();
    p.disturbances.field_distortion.enabled = true;
    let tau_p = p.motors.magnet_period;
    for v in [0.05, 0.1, 0.2] {
        // along x = v t the 4th harmonic repeats every tau_p / (4 v) seconds
        let t_period = tau_p / (4.0 * v);
        for s in 0..50 {
            let t = s as f64 * 1e-3;
            let a = ripple(&p, v * t);
            let b = ripple(&p, v * (t + t_period));
            assert!((a - b).abs() < 1e-12);
        }
    }
}

/// Exhaustive reference for the box-constrained least squares: every variable free, at its
/// lower or at its upper bound (3^4 patterns); the best feasible stationary point.
fn brute_force(b: &nalgebra::Matrix3x4<f64>, tau: [f64; 3], limit: f64) -> [f64; 4] {
    let mut best = ([0.0; 4], f64::INFINITY);
    let rho = 1e-9 / (limit * limit); // the allocator's rho on the unit-box scaling
    for code in 0..81usize {
        let mut c = code;
        let pattern: [usize; 4] = std::array::from_fn(|_| {
            let v = c % 3;
            c /= 3;
            v
        });
        let free: Vec<usize> = (0..4).filter(|&k| pattern[k] == 0).collect();
        let mut f = [0.0; 4];
        for k in 0..4 {
            f[k] = match pattern[k] {
                1 => -limit,
                2 => limit,
                _ => 0.0,
            };
        }
        if !free.is_empty() {
            // minimize ||B f - tau||^2 + rho ||f||^2 over the free variables
            let fixed = b * nalgebra::Vector4::from(f);
            let r = nalgebra::Vector3::from(tau) - fixed;
            let bf = nalgebra::DMatrix::from_fn(3, free.len(), |i, j| b[(i, free[j])]);
            let lhs =
                bf.transpose() * &bf + nalgebra::DMatrix::identity(free.len(), free.len()) * rho;
            let rhs = bf.transpose() * nalgebra::DVector::from_column_slice(r.as_slice());
            let Some(sol) = lhs.lu().solve(&rhs) else {
                continue;
            };
            for (j, &k) in free.iter().enumerate() {
                f[k] = sol[j];
            }
        }
        if f.iter().any(|v| v.abs() > limit * (1.0 + 1e-12)) {
            continue;
        }
        let fv = nalgebra::Vector4::from(f);
        let cost = (b * fv - nalgebra::Vector3::from(tau)).norm_squared() + rho * fv.norm_squared();
        if cost < best.1 {
            best = (f, cost);
        }
    }
    best.0
}

#[test]
fn allocation_is_exact_unconstrained_and_optimal_when_limited() {
    let p = StageParams::default();
    let a = Allocator::new(&p);
    let limit = a.thrust_limit();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut rnd = || rng.random_range(-1.0..1.0);
    let (mut saturated, mut exhausted) = (0, 0);
    for trial in 0..200 {
        let pose = [0.05 * rnd(), 0.05 * rnd(), 0.01 * rnd()];
        let scale = if trial % 2 == 0 { 50.0 } else { 600.0 };
        let tau = [scale * rnd(), scale * rnd(), 0.1 * scale * rnd()];
        let out = a.allocate(tau, pose).unwrap();
        assert!(out.thrust.iter().all(|f| f.abs() <= limit * (1.0 + 1e-9)));
        if out.exact {
            for k in 0..3 {
                assert!(
                    (out.achieved[k] - tau[k]).abs() <= 1e-10 * (1.0 + tau[k].abs()),
                    "trial {trial}"
                );
            }
        } else {
            // the closest feasible force: compare the achieved force with the exhaustive
            // active-set reference (the force is unique; thrusts may differ along null(B))
            exhausted += 1;
            let b = a.matrix(pose);
            let reference = b * nalgebra::Vector4::from(brute_force(&b, tau, limit));
            let miss =
                |f: [f64; 3]| (nalgebra::Vector3::from(f) - nalgebra::Vector3::from(tau)).norm();
            let (got, best) = (
                miss(out.achieved),
                (reference - nalgebra::Vector3::from(tau)).norm(),
            );
            assert!(
                got <= best * (1.0 + 1e-6) + 1e-9 * limit,
                "trial {trial}: miss {got} vs best {best}"
            );
            // and with clarabel's interior-point solution of the same QP (a second method)
            let qp = b * nalgebra::Vector4::from(a.limited_qp(tau, pose).unwrap());
            for k in 0..3 {
                assert!(
                    (out.achieved[k] - reference[k]).abs() <= 1e-5 * limit,
                    "trial {trial}"
                );
                assert!(
                    (out.achieved[k] - qp[k]).abs() <= 1e-6 * limit,
                    "trial {trial}: {} vs clarabel {}",
                    out.achieved[k],
                    qp[k]
                );
            }
            assert!(out.saturated && out.at_limit.iter().any(|&x| x));
        }
        if out.saturated {
            saturated += 1;
        }
        // currents reproduce the thrusts at the commutation angle
        for k in 0..4 {
            let [ia, ib] = out.currents[k];
            assert!((ia.hypot(ib) * p.motors.force_constant - out.thrust[k].abs()).abs() < 1e-9);
        }
    }
    // the sample exercises both limited branches
    assert!(
        saturated > exhausted && exhausted > 5,
        "{saturated} {exhausted}"
    );
}

#[test]
fn energy_balance_with_damping_only() {
    let mut p = StageParams::default().without_disturbances();
    p.mover.com_offset = [0.01, -0.02]; // nonlinear coupling through the offset
    let (m, j, c, dmp) = (
        p.mover.mass,
        p.mover.inertia,
        p.mover.com_offset,
        p.mover.damping,
    );
    let mut stage = Stage::new(p).unwrap();
    stage.set_motion([0.0, 0.0, 0.1], [0.05, -0.03, 2.0]);
    let energy = |s: &Stage| {
        let (q, v) = (s.pose(), s.velocity());
        let (sn, cs) = q[2].sin_cos();
        let rc = [cs * c[0] - sn * c[1], sn * c[0] + cs * c[1]];
        let vc = [v[0] - v[2] * rc[1], v[1] + v[2] * rc[0]];
        0.5 * m * (vc[0] * vc[0] + vc[1] * vc[1]) + 0.5 * j * v[2] * v[2]
    };
    let power = |s: &Stage| {
        let v = s.velocity();
        (0..3).map(|k| dmp[k] * v[k] * v[k]).sum::<f64>()
    };
    let e0 = energy(&stage);
    // dissipated energy by Simpson's rule on the sample grid
    let h = 1e-4;
    let mut dissipated = 0.0;
    let mut prev = power(&stage);
    for _ in 0..5000 {
        let mid = {
            let mut s = stage.clone();
            s.advance(h / 2.0, 8);
            power(&s)
        };
        stage.advance(h, 16);
        let now = power(&stage);
        dissipated += h / 6.0 * (prev + 4.0 * mid + now);
        prev = now;
    }
    let e1 = energy(&stage);
    assert!(e1 < 0.9 * e0);
    assert!(
        ((e0 - e1) - dissipated).abs() <= 1e-9 * e0,
        "{e0} {e1} {dissipated}"
    );
}

#[test]
fn without_disturbances_the_plant_is_m_q_dd_plus_d_q_d_eq_eps_tau() {
    let mut p = StageParams::default().without_disturbances();
    p.mover.input_gain_error = [1.2, 0.8, 1.1];
    let (m, j, d, eps) = (
        p.mover.mass,
        p.mover.inertia,
        p.mover.damping,
        p.mover.input_gain_error,
    );
    let mut stage = Stage::new(p).unwrap();
    for k in 0..20 {
        let f = k as f64;
        let pose = [
            0.01 * (f * 0.7).sin(),
            0.02 * (f * 1.3).cos(),
            0.002 * (f * 0.4).sin(),
        ];
        let vel = [
            0.1 * (f * 0.2).cos(),
            -0.05 * f.sin(),
            0.3 * (f * 0.9).sin(),
        ];
        let tau = [
            10.0 * (f * 0.5).sin(),
            -7.0 * (f * 1.1).cos(),
            0.4 * (f * 0.3).sin(),
        ];
        stage.set_motion(pose, vel);
        stage.command(tau, pose).unwrap();
        let acc = stage.acceleration();
        let mass = [m, m, j];
        for a in 0..3 {
            let lhs = mass[a] * acc[a] + d[a] * vel[a];
            assert!(
                (lhs - eps[a] * tau[a]).abs() <= 1e-12 * (1.0 + tau[a].abs()),
                "k={k} axis {a}: {lhs} vs {}",
                eps[a] * tau[a]
            );
        }
    }
}

fn check_derivatives(traj: &dyn Trajectory, t0: f64, t1: f64) {
    let h = 1e-6;
    let n = 40;
    for s in 1..n {
        let t = t0 + (t1 - t0) * s as f64 / n as f64;
        let (a, b) = (traj.eval(t - h), traj.eval(t + h));
        let mid = traj.eval(t);
        // the cheap position-velocity-acceleration path is the full one's, bit for bit
        assert_eq!(traj.motion(t), [mid.d[0], mid.d[1], mid.d[2]], "t={t}");
        for k in 0..4 {
            for axis in 0..3 {
                let fd = (b.d[k][axis] - a.d[k][axis]) / (2.0 * h);
                let want = mid.d[k + 1][axis];
                let scale = want.abs().max(mid.d[k][axis].abs() / (t1 - t0)).max(1e-12);
                assert!(
                    (fd - want).abs() <= 1e-5 * scale,
                    "t={t} k={k} axis={axis}: {fd} vs {want}"
                );
            }
        }
    }
    let _ = ORDERS;
}

#[test]
fn trajectories_have_consistent_derivatives_and_join_smoothly() {
    let p2p = PointToPoint {
        from: [0.0; 3],
        to: [0.02, 0.01, 0.001],
        start: 0.1,
        duration: 0.4,
    };
    check_derivatives(&p2p, 0.1, 0.5);
    let scan = Scan {
        from: [0.0, 0.0],
        to: [0.03, 0.01],
        speed: 0.1,
        ramp: 0.05,
        start: 0.0,
    };
    check_derivatives(&scan, 0.0, scan.end());
    assert!((scan.eval(0.2).d[1][0].hypot(scan.eval(0.2).d[1][1]) - 0.1).abs() < 1e-12);
    let circle = Circle {
        center: [0.0, 0.0],
        radius: 0.01,
        speed: 0.05,
        turns: 1.0,
        ramp: 0.1,
        start: 0.0,
    };
    check_derivatives(&circle, 0.0, circle.end());
    let end = circle.eval(circle.end() + 1.0).d[0];
    assert!((end[0] - 0.01).abs() < 1e-12 && end[1].abs() < 1e-12);
    let liss = Lissajous {
        center: [0.0, 0.0],
        amplitude: [0.01, 0.005],
        ratio: [1.0, 2.0],
        phase: 0.5,
        length: 12.0,
        rate: 10.0,
        ramp: 0.2,
        start: 0.0,
    };
    check_derivatives(&liss, 0.0, liss.end());
    let chain = Chain::new(
        0.0,
        vec![
            Box::new(PointToPoint {
                from: [0.0; 3],
                to: [0.0, 0.01, 0.0],
                start: 0.0,
                duration: 0.3,
            }),
            Box::new(Scan {
                from: [0.0, 0.0],
                to: [0.02, 0.0],
                speed: 0.1,
                ramp: 0.05,
                start: 0.0,
            }),
        ],
    );
    check_derivatives(&chain, 0.0, chain.end());
    // the join at t = 0.3: position continuous, at rest
    let (a, b) = (chain.eval(0.3 - 1e-9), chain.eval(0.3 + 1e-9));
    for axis in 0..3 {
        assert!((a.d[0][axis] - b.d[0][axis]).abs() < 1e-9);
    }
    assert!(
        (chain.eval(10.0).d[0][0] - 0.02).abs() < 1e-12
            && (chain.eval(10.0).d[0][1] - 0.01).abs() < 1e-12
    );
}

#[test]
fn sensor_quantizes_and_measures_yaw() {
    let mut p = StageParams::default();
    p.sensor.resolution = 1e-6;
    let mut s = stage_model::sensor::Sensor::new(&p.sensor);
    let m = s.measure([1.2345e-3, -2.0004e-3, 1e-3]);
    assert!((m[0] - 1.235e-3).abs() < 1e-15);
    assert!((m[2] - 1e-3).abs() <= 1e-6 / p.sensor.yaw_baseline);
    p.sensor.delay = true;
    let mut d = stage_model::sensor::Sensor::new(&p.sensor);
    let first = d.measure([1e-3, 0.0, 0.0]);
    let second = d.measure([2e-3, 0.0, 0.0]);
    assert_eq!(first, second);
}

#[test]
fn fast_right_hand_side_equals_the_reference() {
    let mut p = StageParams::default();
    p.disturbances.pwm_ripple.enabled = true;
    p.mover.com_offset = [0.003, -0.002];
    p.mover.input_gain_error = [1.1, 0.9, 1.05];
    let mut stage = Stage::new(p).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut rnd = || rng.random_range(-1.0..1.0);
    for trial in 0..200 {
        let pose = [0.05 * rnd(), 0.05 * rnd(), 0.01 * rnd()];
        stage.set_motion(pose, [0.2 * rnd(), 0.2 * rnd(), rnd()]);
        stage
            .command([20.0 * rnd(), 20.0 * rnd(), rnd()], pose)
            .unwrap();
        if trial % 2 == 0 {
            stage.advance(1e-4, 4); // fresh angle base, then a nearby state
        }
        let x = *stage.state();
        let t = stage.time() + 3e-5;
        let (a, b) = (stage.rhs(t, &x), stage.rhs_fast(t, &x));
        for k in 0..14 {
            let scale = a[k].abs().max(1e-9 * a.norm());
            assert!(
                (a[k] - b[k]).abs() <= 1e-12 * scale.max(1e-300),
                "trial {trial} entry {k}: {} vs {}",
                a[k],
                b[k]
            );
        }
    }
}

/// `advance` takes the held current loop from its exact solution and RK4 only for the
/// mechanics. Against a fine RK4 over all 14 states (4096 substeps, a second method) it is
/// at least as accurate as the plain 14-state RK4 with the same 4 substeps, and its currents
/// are exact.
#[test]
fn exact_current_lag_beats_rk4_on_the_currents() {
    use stage_model::integrator::rk4;
    let p = StageParams::default();
    let tau_i = p.disturbances.current_lag.time_constant;
    let mut stage = Stage::new(p).unwrap();
    stage.set_motion([0.01, -0.02, 1e-4], [0.1, 0.05, 0.01]);
    stage
        .command([20.0, -10.0, 0.5], [0.01, -0.02, 1e-4])
        .unwrap();
    stage.refresh_angle_base();
    let (x0, t0) = (*stage.state(), stage.time());
    let integrate = |steps: u32| {
        let mut x = x0;
        rk4(|t, x| stage.rhs_fast(t, x), t0, &mut x, 1e-4, steps);
        x
    };
    let (fine, coarse) = (integrate(4096), integrate(4));
    let i_ref: Vec<f64> = {
        let mut s = stage.clone();
        s.set_state(x0, t0);
        // the references are the lag's target: after 100 time constants the currents sit there
        s.advance(100.0 * tau_i, 64);
        (6..14).map(|k| s.state()[k]).collect()
    };
    let mut s = stage.clone();
    s.set_state(x0, t0);
    s.advance(1e-4, 4);
    let ours = *s.state();
    for k in 0..8 {
        let exact = i_ref[k] + (x0[6 + k] - i_ref[k]) * (-1e-4 / tau_i).exp();
        assert!(
            (ours[6 + k] - exact).abs() <= 1e-13 * exact.abs().max(1.0),
            "current {k}: {} vs exact {exact}",
            ours[6 + k]
        );
        assert!((fine[6 + k] - exact).abs() <= 1e-11 * exact.abs().max(1.0));
    }
    let err =
        |x: &stage_model::stage::State| (0..6).map(|k| (x[k] - fine[k]).abs()).fold(0.0, f64::max);
    assert!(
        err(&ours) <= err(&coarse) * 1.01 + 1e-18,
        "mechanics: ours {:e}, 14-state RK4 {:e}",
        err(&ours),
        err(&coarse)
    );
}

/// The decay-weighted RK4 of `advance` against a second method: the plain RK4 over all 14
/// states (currents included) with 64 steps per sample, over 0.2 s of a PD-held run with
/// every default disturbance and the 50 us current lag (fine sensor, so that no
/// quantization level flips between the runs). One substep per 100 us sample stays under
/// 1 % of the 2.44 nm encoder step (measured 1.3e-13 m); plain RK4 with 2 substeps, the
/// earlier default, is 300x further off (4.0e-11 m), and the decay-weighted steps converge
/// at 4th order (2 and 4 substeps: 7.7e-15 and 5.1e-16 m).
#[test]
fn one_decay_weighted_substep_matches_a_fine_rk4() {
    use stage_model::{drive::PdDrive, integrator::rk4};
    let mut p = StageParams::default();
    let encoder_step = p.sensor.resolution;
    p.sensor.resolution = 1e-15;
    let mut start = Stage::new(p).unwrap();
    start.set_motion([0.01, -0.02, 1e-4], [0.0; 3]);
    let drive = PdDrive::new(&start);
    let mut fine = start.clone();
    let mut plain = start.clone();
    let mut ours = [start.clone(), start.clone(), start];
    let plain_rk4 = |s: &mut Stage, steps: u32| {
        drive.command(s).unwrap();
        s.refresh_angle_base();
        let (mut x, t0) = (*s.state(), s.time());
        rk4(|t, x| s.rhs_fast(t, x), t0, &mut x, 1e-4, steps);
        s.set_state(x, t0 + 1e-4);
    };
    let mut dev = [0.0_f64; 3];
    let mut plain_dev = 0.0_f64;
    for _ in 0..2000 {
        plain_rk4(&mut fine, 64);
        plain_rk4(&mut plain, 2);
        for (j, s) in ours.iter_mut().enumerate() {
            drive.step(s, 1e-4, 1 << j).unwrap();
        }
        for k in 0..3 {
            let q = fine.pose()[k];
            plain_dev = plain_dev.max((plain.pose()[k] - q).abs());
            for j in 0..3 {
                dev[j] = dev[j].max((ours[j].pose()[k] - q).abs());
            }
        }
    }
    println!(
        "max |q - q_fine| (m): decay-weighted with 1, 2, 4 substeps {:.2e}, {:.2e}, {:.2e}; plain RK4 with 2 substeps {plain_dev:.2e}",
        dev[0], dev[1], dev[2]
    );
    assert!(dev[0] <= 0.01 * encoder_step, "{dev:?}");
    assert!(plain_dev >= 100.0 * dev[0], "{plain_dev:e} vs {dev:?}");
    // 4th order: halving the step divides the error by about 16
    assert!(dev[1] <= dev[0] / 8.0 && dev[2] <= dev[1] / 8.0, "{dev:?}");
}
