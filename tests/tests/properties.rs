//! Property-based tests of the stability bounds (proptest).
//!
//! Over random orders m in 1..=8, 1 to 3 axes, random stable pole sets (real poles and
//! complex pairs, spread over up to two decades) and random Q > 0:
//! * the characteristic polynomial of every axis' A~ is the requested one;
//! * the Lyapunov residual, recomputed here, is small, and the block and dense solvers agree
//!   on lambda_max(P) (the exact rational certificates of lambda_min(P), lambda_max(P), the
//!   proven radius and the worst cases are in `certified_bounds.rs`);
//! * 2 lambda_max(P) / lambda_min(Q) >= 1 / alpha;
//! * a simulation of the error dynamics under random bounded inputs stays, once the initial
//!   transient is accounted for, below the exact worst case per component and inside the
//!   proven radius.

use faer::Mat;
use num_complex::Complex64;
use observer_design::dense::sym_eigenvalues;
use observer_design::model::axis_error_matrix;
use observer_design::placement::{char_poly, place_single_output, poly_rel_error};
use observer_design::{Design, DesignSpec, PoleSet};
use proptest::prelude::*;
use tests::{random_spd, zoh, Rng};

/// A random stable pole set of size `n` with moduli in `[base, base * spread]`.
fn pole_set(n: usize, base: f64, spread: f64, seed: u64) -> PoleSet {
    let mut rng = Rng::seeded(seed);
    let mut poles = Vec::with_capacity(n);
    while poles.len() < n {
        let r = base * spread.powf(rng.uniform());
        if poles.len() + 2 <= n && rng.uniform() < 0.5 {
            // complex pair with damping ratio in [0.2, 1)
            let zeta = 0.2 + 0.8 * rng.uniform();
            let (re, im) = (-zeta * r, r * (1.0 - zeta * zeta).sqrt());
            poles.push(Complex64::new(re, im));
            poles.push(Complex64::new(re, -im));
        } else {
            poles.push(Complex64::new(-r, 0.0));
        }
    }
    PoleSet::new(poles).unwrap()
}

fn spec(
    m: usize,
    axes: usize,
    base: f64,
    spread: f64,
    seed: u64,
    q_cond: f64,
) -> (DesignSpec, Vec<PoleSet>) {
    let poles: Vec<PoleSet> = (0..axes)
        .map(|a| pole_set(m + 2, base, spread, seed + a as u64))
        .collect();
    let dim = axes * (m + 2);
    let mut rng = Rng::seeded(seed ^ 0xabc);
    let q = random_spd(dim, q_cond, &mut rng);
    let q_rows = (0..dim)
        .map(|i| (0..dim).map(|j| q[(i, j)]).collect())
        .collect();
    (
        DesignSpec {
            order: m,
            axes,
            bandwidth: None,
            poles: Some(poles.clone()),
            input_gain: vec![0.125],
            kappa: 1.0 + 4.0 * rng.uniform(),
            q: Some(q_rows),
            sample_time: None,
        },
        poles,
    )
}

proptest! {
    // 48 cases per property by default; PROPTEST_CASES=N runs more
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48),
        ..ProptestConfig::default()
    })]

    #[test]
    fn closed_loop_polynomial_is_the_requested_one(
        m in 1usize..=8, axes in 1usize..=3, base in 0.1f64..1e4, spread in 1.0f64..100.0, seed in any::<u64>()
    ) {
        let (s, poles) = spec(m, axes, base, spread, seed, 10.0);
        let d = Design::new(&s).unwrap();
        for (a, p) in poles.iter().enumerate() {
            let target = p.char_poly();
            // independent: characteristic polynomial of the companion matrix A~_a, scaled by
            // the pole modulus so that the coefficients are of order one
            let w = p.max_modulus();
            let mut wp = 1.0;
            let scaled: Vec<f64> = d.gains[a].iter().map(|g| { wp *= w; g / wp }).collect();
            let got = char_poly(axis_error_matrix(&scaled).as_ref());
            let want = p.char_poly_scaled(w);
            let err = poly_rel_error(&got, &want);
            prop_assert!(err < 1e-9, "axis {a}: scaled char poly error {err:e}");
            // the general (Hessenberg) route reproduces the structured gains
            let n = m + 2;
            let chain = Mat::from_fn(n, n, |i, j| if j == i + 1 { w } else { 0.0 });
            let mut c = vec![0.0; n];
            c[0] = 1.0;
            let general = place_single_output(chain.as_ref(), &c, p).unwrap();
            // in scaled coordinates the chain is w N: gains l_k / w^(k-1)
            let mut wk = 1.0;
            let structured: Vec<f64> = target[1..].iter().map(|t| { let v = t / wk; wk *= w; v }).collect();
            let gerr = poly_rel_error(&general, &structured);
            prop_assert!(gerr < 1e-9, "axis {a}: general route error {gerr:e}");
        }
    }

    #[test]
    fn lyapunov_solution_is_accurate_and_positive(
        m in 1usize..=8, axes in 1usize..=3, base in 0.1f64..1e4, spread in 1.0f64..100.0,
        seed in any::<u64>(), q_cond in 1.0f64..1e3
    ) {
        let (s, _) = spec(m, axes, base, spread, seed, q_cond);
        let d = Design::new(&s).unwrap();
        let b = &d.bound;
        // 2 lambda_max(P) / lambda_min(Q) >= 1 / alpha (the inequality after (9)): fails if
        // lambda_max(P) comes out too small
        prop_assert!(2.0 * b.lambda_max_p / b.lambda_min_q >= (1.0 - 1e-12) / b.alpha);
        // the dense general solver (Schur-based, a second method) on the same equation: its
        // residual recomputed here, normwise, and its largest eigenvalue equal to the block
        // solver's (exact rational references for Q = I: tests/tests/certified_bounds.rs)
        let model = d.model().unwrap();
        let a_tilde = model.error_matrix(&d.gains);
        let dim = model.state_dim();
        let q = Mat::from_fn(dim, dim, |i, j| s.q.as_ref().unwrap()[i][j]);
        let dense = observer_design::lyapunov::solve_continuous(a_tilde.as_ref(), q.as_ref()).unwrap();
        let r = a_tilde.transpose() * &dense.p + &dense.p * &a_tilde + &q;
        let scale = 2.0 * a_tilde.norm_l2() * dense.p.norm_l2() + q.norm_l2();
        prop_assert!(r.norm_l2() <= 1e-12 * scale, "residual {:e}", r.norm_l2() / scale);
        let eig = sym_eigenvalues(dense.p.as_ref()).unwrap();
        prop_assert!((eig[eig.len() - 1] - b.lambda_max_p).abs() <= 1e-8 * b.lambda_max_p);
    }

    #[test]
    fn simulated_errors_respect_the_bounds(
        m in 1usize..=6, axes in 1usize..=3, spread in 1.0f64..20.0, seed in any::<u64>(),
        switch in 0.05f64..2.0
    ) {
        // Simulate in time units of the fastest pole (base = 1 keeps the step count small);
        // the bounds are scale-covariant and the design is checked at other scales above.
        let (s, _) = spec(m, axes, 1.0 / spread, spread, seed, 5.0);
        let d = Design::new(&s).unwrap();
        let kappa = s.kappa;
        let n = m + 2;
        let mut rng = Rng::seeded(seed ^ 0x51);
        let h = 0.02;
        let alpha = d.bound.alpha;
        let steps = ((40.0 / alpha) / h) as usize;
        let mut b = vec![0.0; n];
        b[n - 1] = 1.0;
        let zohs: Vec<_> = (0..axes).map(|a| zoh(axis_error_matrix(&d.gains[a]).as_ref(), &b, h)).collect();
        let mut x: Vec<Vec<f64>> = (0..axes).map(|_| (0..n).map(|_| 10.0 * rng.normal()).collect()).collect();
        let mut hom = x.clone();
        // bang-bang inputs with random switching, |u|_2 <= kappa over the axes
        let mut u = vec![0.0; axes];
        let mut next_switch = 0;
        let settle = steps / 2;
        let mut worst_excess = f64::NEG_INFINITY;
        for k in 0..steps {
            if k >= next_switch {
                for ua in u.iter_mut() {
                    *ua = if rng.uniform() < 0.5 { -1.0 } else { 1.0 } * kappa / (axes as f64).sqrt();
                }
                next_switch = k + 1 + (switch / h * rng.uniform() * 2.0) as usize;
            }
            for a in 0..axes {
                let (e, g) = &zohs[a];
                let nx: Vec<f64> = (0..n).map(|r| (0..n).map(|c| e[(r, c)] * x[a][c]).sum::<f64>() + g[r] * u[a]).collect();
                let nh: Vec<f64> = (0..n).map(|r| (0..n).map(|c| e[(r, c)] * hom[a][c]).sum::<f64>()).collect();
                x[a] = nx;
                hom[a] = nh;
            }
            if k >= settle {
                let mut norm2 = 0.0;
                let mut hom2 = 0.0;
                for a in 0..axes {
                    for j in 0..n {
                        let wc = d.bound.component_worst_case[a][j];
                        let excess = x[a][j].abs() - (wc * (1.0 + 1e-9) + hom[a][j].abs() + 1e-14);
                        worst_excess = worst_excess.max(excess);
                        prop_assert!(excess <= 0.0, "axis {a} comp {j}: |e| = {} > wc {} + hom {}", x[a][j].abs(), wc, hom[a][j].abs());
                        norm2 += x[a][j] * x[a][j];
                        hom2 += hom[a][j] * hom[a][j];
                    }
                }
                prop_assert!(norm2.sqrt() <= d.bound.radius_ultimate + hom2.sqrt());
            }
        }
        prop_assert!(worst_excess.is_finite());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, failure_persistence: None, ..ProptestConfig::default() })]

    /// Every design inside the documented ranges (`observer_design::limits`) that
    /// `Design::new` accepts is finite everywhere and reads back from JSON and from TOML as
    /// the same value, bit for bit.
    #[test]
    fn designs_inside_the_ranges_round_trip_through_json_and_toml(
        order in 1usize..=12,
        axes in 1usize..=4,
        log_w in -3.0f64..6.0,
        log_k in -3.0f64..12.0,
        log_wt in -2.3f64..1.0,
        sampled in any::<bool>(),
    ) {
        let w = 10f64.powf(log_w);
        let t = 10f64.powf(log_wt) / w;
        let spec = observer_design::DesignSpec {
            order,
            axes,
            bandwidth: Some(w),
            input_gain: vec![0.125],
            kappa: 10f64.powf(log_k),
            sample_time: (sampled && (1e-7..=1e-2).contains(&t)).then_some(t),
            ..observer_design::DesignSpec::default()
        };
        // numerically infeasible requests are errors; only bound (9)'s radii may exceed
        // f64 (null in the file), and their log10 is finite and right
        if let Ok(d) = observer_design::Design::new(&spec) {
            let mut logs = vec![(d.bound.radius_ultimate, d.bound.radius_ultimate_log10)];
            if let Some(dd) = &d.discrete {
                logs.push((dd.bound.radius_ultimate, dd.bound.radius_ultimate_log10));
            }
            for (r, l) in logs {
                prop_assert!(l.is_finite());
                if r.is_finite() && r > 1e-300 {
                    prop_assert!((r.log10() - l).abs() <= 1e-9 * l.abs().max(1.0), "{r:e} vs 10^{l}");
                } else {
                    prop_assert!(l > 300.0, "{r:e} vs 10^{l}");
                }
            }
            let json = serde_json::to_string(&d).unwrap();
            let nulls = json.matches("null").count();
            let radii = json.matches("\"radius_lyapunov\":null").count()
                + json.matches("\"radius_ultimate\":null").count();
            prop_assert_eq!(nulls, radii, "{}", json);
            let back: observer_design::Design = serde_json::from_str(&json).unwrap();
            prop_assert_eq!(&back, &d);
            let text = toml::to_string(&d).unwrap();
            let back: observer_design::Design = toml::from_str(&text).unwrap();
            prop_assert_eq!(&back, &d);
        }
    }
}

/// The design the round-trip property found: its discrete proven radius exceeds f64 (r_d
/// alone overflowed before it was taken as a hypot); it is `null` in JSON, left out in TOML,
/// and reads back as infinity, with its decimal logarithm beside it.
#[test]
fn a_radius_beyond_f64_round_trips_with_its_logarithm() {
    let spec = observer_design::DesignSpec {
        order: 12,
        axes: 1,
        bandwidth: Some(152_200.0),
        input_gain: vec![0.125],
        sample_time: Some(6.57e-6),
        ..observer_design::DesignSpec::default()
    };
    let d = observer_design::Design::new(&spec).unwrap();
    let db = &d.discrete.as_ref().unwrap().bound;
    assert!(db.radius_lyapunov.is_finite(), "{:e}", db.radius_lyapunov);
    assert!(db.radius_ultimate.is_infinite());
    assert!(db.radius_ultimate_log10 > 308.25 && db.radius_ultimate_log10 < 400.0);
    let json = serde_json::to_string(&d).unwrap();
    assert!(json.contains("\"radius_ultimate\":null"));
    assert_eq!(
        serde_json::from_str::<observer_design::Design>(&json).unwrap(),
        d
    );
    let text = toml::to_string(&d).unwrap();
    assert_eq!(toml::from_str::<observer_design::Design>(&text).unwrap(), d);
}
