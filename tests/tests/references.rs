//! Accuracy against independent references: closed forms, exact gains, a second method
//! (Kronecker solves), exact polynomial disturbances.

use faer::Mat;
use num_complex::Complex64;
use observer_design::bound::bound9;
use observer_design::lyapunov::{solve_continuous, solve_continuous_blocks, solve_stein};
use observer_design::model::{axis_error_matrix, ExtendedModel, GeneralPlant, ModelError};
use observer_design::placement::{
    chain_gains, char_poly, place_observer, place_single_output, poly_rel_error, PlacementError,
};
use observer_design::poles::{poly_mul, PoleSet};
use observer_design::{Design, DesignSpec};
use tests::{kron_solve, random_spd, random_stable, rel_diff, Rng};

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

#[test]
fn order_fifteen_chain_gains_are_exact() {
    let n = 15;
    let poles = PoleSet::new((1..=n).map(|k| Complex64::new(-(k as f64), 0.0)).collect()).unwrap();
    // exact: coefficients of prod (s + k), integers computed in u128
    let mut exact: Vec<u128> = vec![1];
    for k in 1..=n as u128 {
        let mut next = vec![0u128; exact.len() + 1];
        for (i, c) in exact.iter().enumerate() {
            next[i] += c;
            next[i + 1] += c * k;
        }
        exact = next;
    }
    let exact: Vec<f64> = exact[1..].iter().map(|&c| c as f64).collect();
    let structured = chain_gains(&poles);
    assert!(poly_rel_error(&structured, &exact) <= 1e-12);
    let a = Mat::from_fn(n, n, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
    let mut c = vec![0.0; n];
    c[0] = 1.0;
    let general = place_single_output(a.as_ref(), &c, &poles).unwrap();
    let err = poly_rel_error(&general, &exact);
    assert!(err <= 1e-12, "general route relative error {err:e}");
    // and through `place` (what `geso place` and Python's geso.place call): the closed
    // loop's eigenvalues are as ill-conditioned as Wilkinson's polynomial, so the result is
    // confirmed by its characteristic polynomial instead of being refused
    let cm = Mat::from_fn(1, n, |_, j| c[j]);
    let placed = observer_design::placement::place(a.as_ref(), cm.as_ref(), poles.as_slice())
        .expect("the exact gain is accepted");
    let gains: Vec<f64> = (0..n).map(|i| placed.gain[(i, 0)]).collect();
    assert!(poly_rel_error(&gains, &exact) <= 1e-12);
}

#[test]
fn bandwidth_gains_match_binomials_up_to_1e5() {
    for &w in &[10.0, 300.0, 1e3, 1e4, 1e5] {
        let spec = DesignSpec {
            order: 5,
            axes: 3,
            bandwidth: Some(w),
            input_gain: vec![0.125],
            ..DesignSpec::default()
        };
        let d = Design::new(&spec).unwrap();
        for axis in &d.gains {
            for (k, g) in axis.iter().enumerate() {
                let exact = binomial(7, k + 1) * w.powi(k as i32 + 1);
                assert!((g - exact).abs() <= 1e-14 * exact, "w={w} k={k}");
            }
        }
        // characteristic polynomial of the full 21x21 A_e - L C_e, computed independently
        let model = d.model().unwrap();
        let a_tilde = model.error_matrix(&d.gains);
        let got = char_poly(a_tilde.as_ref());
        let mut target = vec![1.0];
        for _ in 0..21 {
            target = poly_mul(&target, &[1.0, w]);
        }
        let err = poly_rel_error(&got, &target);
        assert!(err <= 1e-12, "w={w}: char poly relative error {err:e}");
    }
}

#[test]
fn mimo_placement_on_random_plants() {
    let mut rng = Rng::seeded(7);
    for trial in 0..10 {
        let n = 4 + trial % 4;
        let p = 2 + trial % 2;
        let a = Mat::from_fn(n, n, |_, _| rng.normal());
        let c = Mat::from_fn(p, n, |_, _| rng.normal());
        let poles: Vec<Complex64> = (0..n)
            .map(|k| Complex64::new(-1.0 - k as f64, 0.0))
            .collect();
        let poles = PoleSet::new(poles).unwrap();
        let l = place_observer(a.as_ref(), c.as_ref(), &poles).unwrap();
        let closed = &a - &l * &c;
        let err = poly_rel_error(&char_poly(closed.as_ref()), &poles.char_poly());
        assert!(err < 1e-9, "trial {trial}: {err:e}");
    }
    // the stage model itself, three outputs, through the general route
    let m = ExtendedModel::new(3, 2, vec![0.125; 3]).unwrap();
    let poles = PoleSet::new(
        (0..12)
            .map(|k| Complex64::new(-1.0 - 0.25 * k as f64, 0.0))
            .collect(),
    )
    .unwrap();
    let l = place_observer(m.a_e().as_ref(), m.c_e().as_ref(), &poles).unwrap();
    let closed = m.a_e() - &l * m.c_e();
    let err = poly_rel_error(&char_poly(closed.as_ref()), &poles.char_poly());
    assert!(err < 1e-8, "stage MIMO: {err:e}");
}

#[test]
fn unobservable_pairs_are_errors() {
    let a = faer::mat![[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0]];
    let c = faer::mat![[1.0, 0.0, 0.0]];
    let poles = PoleSet::bandwidth(3, 1.0).unwrap();
    assert!(matches!(
        place_observer(a.as_ref(), c.as_ref(), &poles),
        Err(PlacementError::Unobservable {
            unobservable: 1,
            ..
        })
    ));
    let plant = GeneralPlant::new(
        faer::mat![[0.0, 1.0], [0.0, 0.0]],
        faer::mat![[0.0], [1.0]],
        faer::mat![[1.0, 0.0]],
    )
    .unwrap();
    let ext = plant.extend(3).unwrap();
    assert_eq!(ext.a.nrows(), 5);
    // a velocity-only measurement cannot see position
    let blind = GeneralPlant::new(
        faer::mat![[0.0, 1.0], [0.0, 0.0]],
        faer::mat![[0.0], [1.0]],
        faer::mat![[0.0, 1.0]],
    )
    .unwrap();
    assert!(matches!(
        blind.extend(2),
        Err(ModelError::Unobservable { .. })
    ));
}

#[test]
fn lyapunov_and_stein_match_kronecker_solves() {
    let mut rng = Rng::seeded(11);
    for trial in 0..20 {
        let n = 2 + trial % 9;
        let a = random_stable(n, 0.5, 5.0, &mut rng);
        let q = random_spd(n, 10.0, &mut rng);
        let s = solve_continuous(a.as_ref(), q.as_ref()).unwrap();
        let r = kron_solve(a.as_ref(), q.as_ref(), false);
        assert!(rel_diff(s.p.as_ref(), r.as_ref()) < 1e-11, "n={n}");
        assert!(s.residual < 1e-14, "n={n}: residual {:e}", s.residual);
        // Stein on a Schur-stable matrix
        let phi = tests::expm((&a * 0.1).as_ref());
        let s = solve_stein(phi.as_ref(), q.as_ref()).unwrap();
        let r = kron_solve(phi.as_ref(), q.as_ref(), true);
        assert!(rel_diff(s.p.as_ref(), r.as_ref()) < 1e-10, "n={n}");
        assert!(s.residual < 1e-14, "n={n}: Stein residual {:e}", s.residual);
    }
}

#[test]
fn lyapunov_on_the_paper_structure_stays_accurate() {
    let model = ExtendedModel::new(3, 5, vec![0.125; 3]).unwrap();
    let q = Mat::<f64>::identity(21, 21);
    for &w in &[10.0, 100.0, 1e3, 1e4, 1e5] {
        let l = chain_gains(&PoleSet::bandwidth(7, w).unwrap());
        let gains = vec![l.clone(); 3];
        let a = model.error_matrix(&gains);
        let dense = solve_continuous(a.as_ref(), q.as_ref()).unwrap();
        assert!(dense.residual <= 1e-10, "w={w}: {:e}", dense.residual);
        let blk = axis_error_matrix(&l);
        let blocks =
            solve_continuous_blocks(&[blk.as_ref(); 3], Mat::<f64>::identity(21, 21).as_ref())
                .unwrap();
        assert!(blocks.residual <= 1e-10, "w={w}: {:e}", blocks.residual);
        // closed form by time scaling: P(w) = S^-1 P_z S^-1 / w with P_z for w = 1 and
        // Q_z = S^2 (S = diag(w^k)); check the (1,1) entry, the one that sets lambda_min.
        let l1 = chain_gains(&PoleSet::bandwidth(7, 1.0).unwrap());
        let a1 = axis_error_matrix(&l1);
        let s2 = Mat::from_fn(7, 7, |i, j| if i == j { w.powi(2 * i as i32) } else { 0.0 });
        let pz = kron_solve(a1.as_ref(), s2.as_ref(), false);
        let p11 = pz[(0, 0)] / w;
        let got = blocks.p[(0, 0)];
        assert!(
            (got - p11).abs() <= 1e-9 * p11,
            "w={w}: P11 {got:e} vs {p11:e}"
        );
    }
}

#[test]
fn bound_inequality_and_closed_form_for_m1_single_axis() {
    // A~ for m = 1 at poles -1: companion of (s+1)^3.
    let a = axis_error_matrix(&[3.0, 3.0, 1.0]);
    let b_xi = faer::mat![[0.0], [0.0], [1.0]];
    let q = Mat::<f64>::identity(3, 3);
    let b = bound9(a.as_ref(), b_xi.as_ref(), q.as_ref(), 2.0, 1.0).unwrap();
    let p = kron_solve(a.as_ref(), q.as_ref(), false);
    let eig = observer_design::dense::sym_eigenvalues(p.as_ref()).unwrap();
    assert!((b.lambda_max_p - eig[2]).abs() < 1e-12 * eig[2]);
    assert!((b.lambda_min_p - eig[0]).abs() < 1e-10 * eig[0]);
    assert!((b.radius_lyapunov - 2.0 * eig[2] * 2.0).abs() < 1e-12 * b.radius_lyapunov);
    assert_eq!(b.radius_alpha, 2.0);
    assert!(b.holds);
}

#[test]
fn worst_case_closed_forms() {
    // Bandwidth design: xi^(m) -> position error is 1/(s + w)^n, a positive impulse
    // response, so its L1 norm is the DC gain w^-n; the last component's is n/w.
    for &(m, w) in &[(1usize, 2.0), (3, 50.0), (5, 300.0), (8, 1e4)] {
        let n = m + 2;
        let spec = DesignSpec {
            order: m,
            axes: 1,
            bandwidth: Some(w),
            kappa: 3.0,
            input_gain: vec![1.0],
            ..DesignSpec::default()
        };
        let d = Design::new(&spec).unwrap();
        let wc = &d.bound.component_worst_case[0];
        let exact0 = 3.0 / w.powi(n as i32);
        assert!(
            (wc[0] - exact0).abs() <= 1e-11 * exact0,
            "m={m}: {} vs {exact0}",
            wc[0]
        );
        let exact_last = 3.0 * n as f64 / w;
        assert!(
            (wc[n - 1] - exact_last).abs() <= 1e-11 * exact_last,
            "m={m}"
        );
        assert!(d.bound.component_worst_case_accuracy < 1e-10);
    }
}

#[test]
fn worst_case_is_attained_by_the_aligned_bang_bang_input() {
    // Complex poles give sign-changing impulse responses; the input
    // u(t) = kappa sign h_j(T - t) drives component j to kappa ||h_j||_1 at time T.
    let poles = PoleSet::parse_list("-1,-2+5i,-2-5i,-3").unwrap();
    let l = chain_gains(&poles);
    let a = axis_error_matrix(&l);
    let n = 4;
    let spec = DesignSpec {
        order: 2,
        axes: 1,
        poles: Some(vec![poles.clone()]),
        input_gain: vec![1.0],
        ..DesignSpec::default()
    };
    let d = Design::new(&spec).unwrap();
    let h = 1e-3;
    let steps = 40_000;
    let mut b = vec![0.0; n];
    b[n - 1] = 1.0;
    let (e, g) = tests::zoh(a.as_ref(), &b, h);
    for j in 0..n {
        // impulse response h_j at the step midpoints
        let (e_half, _) = tests::zoh(a.as_ref(), &b, 0.5 * h);
        let mut x = Mat::from_fn(n, 1, |i, _| b[i]);
        x = &e_half * &x;
        let mut signs = Vec::with_capacity(steps);
        for _ in 0..steps {
            signs.push(x[(j, 0)].signum());
            x = &e * &x;
        }
        // simulate with u(t_k) = sign h_j(T - t_k)
        let mut s = vec![0.0; n];
        for k in 0..steps {
            let u = signs[steps - 1 - k];
            let next: Vec<f64> = (0..n)
                .map(|r| (0..n).map(|c| e[(r, c)] * s[c]).sum::<f64>() + g[r] * u)
                .collect();
            s = next;
        }
        let reached = s[j].abs();
        let wc = d.bound.component_worst_case[0][j];
        assert!(reached <= wc * (1.0 + 1e-9), "j={j}: {reached} > {wc}");
        assert!(
            reached >= wc * (1.0 - 2e-3),
            "j={j}: {reached} far below {wc}"
        );
    }
}

#[test]
fn discrete_observer_is_exact_on_polynomial_disturbances() {
    // xi(t) = c0 + c1 t + ... of degree m - 1 is exactly the Taylor model: with ZOH-exact
    // sampling the discrete observer converges to the true state up to rounding.
    for m in 1..=6usize {
        let spec = DesignSpec {
            order: m,
            axes: 2,
            bandwidth: Some(200.0),
            input_gain: vec![0.5, 2.0],
            sample_time: Some(1e-3),
            ..DesignSpec::default()
        };
        let d = Design::new(&spec).unwrap();
        let mut obs = d.observer().unwrap();
        let coeffs: Vec<f64> = (0..m).map(|k| 0.3 / (k + 1) as f64).collect();
        // true state: q'' = xi(t) + beta u with u = sin(t) held; integrate exactly per step
        let dd = d.discrete.as_ref().unwrap();
        let n = m + 2;
        let mut x = vec![vec![0.0; n]; 2];
        for a in 0..2 {
            // xi^(k)(0) = k! c_k
            let mut f = 1.0;
            for k in 0..m {
                x[a][2 + k] = f * coeffs[k];
                f *= (k + 1) as f64;
            }
            x[a][0] = 0.01 * (a + 1) as f64;
        }
        for k in 0..3000 {
            let y: Vec<f64> = x.iter().map(|s| s[0]).collect();
            obs.correct(&y).unwrap();
            let u = [(k as f64 * 1e-3).sin(), 0.5];
            obs.predict(&u).unwrap();
            for a in 0..2 {
                let next: Vec<f64> = (0..n)
                    .map(|i| {
                        (0..n).map(|j| dd.phi[i][j] * x[a][j]).sum::<f64>() + dd.gamma[a][i] * u[a]
                    })
                    .collect();
                x[a] = next;
            }
        }
        let y: Vec<f64> = x.iter().map(|s| s[0]).collect();
        obs.correct(&y).unwrap();
        for a in 0..2 {
            let v_err = (obs.velocity(a).unwrap() - x[a][1]).abs();
            let xi_err = (obs.disturbance(a, 0).unwrap() - x[a][2]).abs();
            assert!(
                v_err <= 1e-8 * (1.0 + x[a][1].abs()),
                "m={m} axis {a}: velocity error {v_err:e}"
            );
            assert!(
                xi_err <= 1e-7 * (1.0 + x[a][2].abs()),
                "m={m} axis {a}: xi error {xi_err:e}"
            );
        }
    }
}

#[test]
fn design_round_trips_through_json_and_toml() {
    let spec = DesignSpec {
        order: 3,
        axes: 2,
        poles: Some(vec![PoleSet::parse_list(
            "-100,-120+30i,-120-30i,-150,-200",
        )
        .unwrap()]),
        input_gain: vec![0.125, 10.0],
        kappa: 5.0,
        sample_time: Some(2e-4),
        ..DesignSpec::default()
    };
    let d = Design::new(&spec).unwrap();
    let json = serde_json::to_string(&d).unwrap();
    assert_eq!(serde_json::from_str::<Design>(&json).unwrap(), d);
    let text = toml::to_string(&d).unwrap();
    assert_eq!(toml::from_str::<Design>(&text).unwrap(), d);
    let spec_text = toml::to_string(&spec).unwrap();
    assert_eq!(toml::from_str::<DesignSpec>(&spec_text).unwrap(), spec);
}

#[test]
fn bad_input_gives_errors_not_panics() {
    let base = DesignSpec {
        order: 2,
        axes: 1,
        bandwidth: Some(10.0),
        input_gain: vec![1.0],
        ..DesignSpec::default()
    };
    let cases: Vec<DesignSpec> = vec![
        DesignSpec {
            order: 0,
            ..base.clone()
        },
        DesignSpec {
            axes: 0,
            ..base.clone()
        },
        DesignSpec {
            bandwidth: Some(f64::NAN),
            ..base.clone()
        },
        DesignSpec {
            bandwidth: Some(-1.0),
            ..base.clone()
        },
        DesignSpec {
            bandwidth: Some(f64::INFINITY),
            ..base.clone()
        },
        DesignSpec {
            bandwidth: None,
            ..base.clone()
        },
        DesignSpec {
            kappa: f64::NAN,
            ..base.clone()
        },
        DesignSpec {
            kappa: -1.0,
            ..base.clone()
        },
        DesignSpec {
            input_gain: vec![0.0],
            ..base.clone()
        },
        DesignSpec {
            input_gain: vec![f64::NAN],
            ..base.clone()
        },
        DesignSpec {
            input_gain: vec![1.0, 2.0, 3.0],
            axes: 2,
            ..base.clone()
        },
        DesignSpec {
            sample_time: Some(0.0),
            ..base.clone()
        },
        DesignSpec {
            sample_time: Some(f64::NAN),
            ..base.clone()
        },
        DesignSpec {
            q: Some(vec![vec![1.0]]),
            ..base.clone()
        },
        DesignSpec {
            q: Some(vec![vec![-1.0, 0.0, 0.0, 0.0]; 4]),
            ..base.clone()
        },
        DesignSpec {
            bandwidth: None,
            poles: Some(vec![PoleSet::bandwidth(3, 1.0).unwrap()]),
            ..base.clone()
        },
        DesignSpec {
            bandwidth: None,
            poles: Some(vec![PoleSet::bandwidth(4, 1.0).unwrap(); 2]),
            ..base.clone()
        },
    ];
    for (k, spec) in cases.iter().enumerate() {
        let r = std::panic::catch_unwind(|| Design::new(spec));
        match r {
            Ok(Err(e)) => assert!(!e.to_string().is_empty()),
            Ok(Ok(_)) => panic!("case {k} was accepted"),
            Err(_) => panic!("case {k} panicked"),
        }
    }
    // pole-set rules
    assert!(PoleSet::parse_list("-1, 1").is_err());
    assert!(PoleSet::parse_list("-1+1i, -1").is_err());
    assert!(PoleSet::new(vec![Complex64::new(f64::NAN, 0.0)]).is_err());
    assert!(PoleSet::new(vec![
        Complex64::new(-1.0, f64::INFINITY),
        Complex64::new(-1.0, f64::NEG_INFINITY)
    ])
    .is_err());
    // solver inputs
    let nan = faer::mat![[f64::NAN, 0.0], [0.0, -1.0]];
    assert!(solve_continuous(nan.as_ref(), Mat::<f64>::identity(2, 2).as_ref()).is_err());
    let unstable = faer::mat![[1.0, 0.0], [0.0, -1.0]];
    let r = solve_continuous(unstable.as_ref(), Mat::<f64>::identity(2, 2).as_ref());
    // (A unstable but no eigenvalue pair sums to zero: the equation is solvable, P indefinite)
    if let Ok(s) = r {
        let b = observer_design::bound::extreme_eigenvalues(s.p.as_ref()).unwrap();
        assert!(b.0 <= 0.0);
    }
}

#[test]
fn gpi_plus_is_exact_on_polynomial_disturbances() {
    // GPI with integral injection: the observer sees z = int q dt; the chain (z, q, q', xi,
    // ...) simulated exactly by ZOH must be estimated exactly for a polynomial xi.
    use observer_design::discrete::{axis_discrete, chain_phi};
    use observer_design::observer::DiscreteObserver;
    let (t, beta) = (1e-3, 0.5);
    for m in 1..=5usize {
        let n = m + 3;
        let d = axis_discrete(&PoleSet::bandwidth(n, 150.0).unwrap(), t).unwrap();
        let mut obs =
            DiscreteObserver::integral_injection(std::slice::from_ref(&d.gains), &[beta], t)
                .unwrap();
        let phi = chain_phi(n, t);
        let gamma = [beta * t.powi(3) / 6.0, beta * t * t / 2.0, beta * t];
        let mut x = vec![0.0; n];
        let mut f = 1.0;
        for k in 0..m {
            x[3 + k] = f * 0.2 / (k + 1) as f64; // xi^(k)(0) = k! c_k
            f *= (k + 1) as f64;
        }
        x[1] = 0.003;
        for k in 0..4000 {
            obs.correct(&[x[0]]).unwrap();
            let u = (k as f64 * 1e-3).cos();
            obs.predict(&[u]).unwrap();
            let mut next: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| phi[(i, j)] * x[j]).sum())
                .collect();
            for i in 0..3 {
                next[i] += gamma[i] * u;
            }
            x = next;
        }
        obs.correct(&[x[0]]).unwrap();
        assert!(
            (obs.position(0).unwrap() - x[1]).abs() <= 1e-9 * (1.0 + x[1].abs()),
            "m={m}"
        );
        assert!(
            (obs.velocity(0).unwrap() - x[2]).abs() <= 1e-8 * (1.0 + x[2].abs()),
            "m={m}"
        );
        assert!(
            (obs.disturbance(0, 0).unwrap() - x[3]).abs() <= 1e-7 * (1.0 + x[3].abs()),
            "m={m}"
        );
    }
}
