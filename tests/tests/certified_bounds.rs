//! Bound (9) and the exact worst cases against computations that share no code with the
//! implementation, over random orders, bandwidths up to 1e5 and pole spreads up to 1e6.
//!
//! * `lambda_min(P)`, `lambda_max(P)`: `P` solves `A~^T P + P A~ = -I` **exactly** in rational
//!   arithmetic (num-rational, the f64 gains taken as the exact rationals they are), and the
//!   reported values are certified by exact inertia: `P - l (1 - d) I` must be positive
//!   definite and `P - l (1 + d) I` not (signs of the pivots of an exact elimination), and
//!   the same for `lambda_max`, with `d = 1e-6`.
//! * the proven radius: `2 kappa lambda_max^(3/2) / lambda_min^(1/2)` (`||B_xi|| = 1`, `Q = I`)
//!   from the certified eigenvalues, to `3 d`.
//! * the component worst cases `kappa ||h_j||_1`: `h(t) = e^(A~ t) e_n` by nalgebra's matrix
//!   exponential (Pade, scaling and squaring) on a graded grid, `|h_j|` integrated by
//!   Simpson's rule, to 1e-4.
//!
//! The checks are functions of the reported numbers, so the suite checks itself: each
//! quantity broken on purpose (a factor of 10 in `lambda_min(P)` or in `lambda_max(P)`, the
//! level-set factor dropped from the proven radius, a worst case halved or doubled) must be
//! rejected.

use num_bigint::BigInt;
use num_complex::Complex64;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use observer_design::{Design, DesignSpec, PoleSet};
use proptest::prelude::*;

type Q = BigRational;

fn rat(x: f64) -> Q {
    Q::from_float(x).expect("finite")
}

/// The exact solution of `A^T P + P A = -I` for the companion `A = N - l e_1^T`, by exact
/// Gaussian elimination on the `n (n + 1) / 2` unknowns `P_ij`, `i <= j`.
fn exact_lyapunov(gains: &[f64]) -> Vec<Vec<Q>> {
    let n = gains.len();
    let a = |i: usize, j: usize| -> Q {
        let mut v = Q::zero();
        if j == i + 1 {
            v += Q::one();
        }
        if j == 0 {
            v -= rat(gains[i]);
        }
        v
    };
    let idx = |i: usize, j: usize| -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        i * n - i * (i + 1) / 2 + j
    };
    let m = n * (n + 1) / 2;
    let mut sys = vec![vec![Q::zero(); m + 1]; m];
    for r in 0..n {
        for c in r..n {
            let row = idx(r, c);
            // (A^T P + P A)_rc = sum_k a_kr P_kc + P_rk a_kc
            for k in 0..n {
                let akr = a(k, r);
                if !akr.is_zero() {
                    sys[row][idx(k, c)] += akr;
                }
                let akc = a(k, c);
                if !akc.is_zero() {
                    sys[row][idx(r, k)] += akc;
                }
            }
            sys[row][m] = if r == c { -Q::one() } else { Q::zero() };
        }
    }
    for col in 0..m {
        let piv = (col..m)
            .find(|&r| !sys[r][col].is_zero())
            .expect("nonsingular");
        sys.swap(col, piv);
        let p = sys[col][col].clone();
        for v in sys[col].iter_mut() {
            *v = &*v / &p;
        }
        let pivot_row = sys[col].clone();
        for (r, row) in sys.iter_mut().enumerate() {
            if r != col && !row[col].is_zero() {
                let f = row[col].clone();
                for (v, pv) in row.iter_mut().zip(&pivot_row) {
                    *v -= &f * pv;
                }
            }
        }
    }
    (0..n)
        .map(|i| (0..n).map(|j| sys[idx(i, j)][m].clone()).collect())
        .collect()
}

/// Whether the symmetric rational matrix `m` is positive definite: every pivot of the
/// exact elimination without pivoting is positive.
fn positive_definite(mut m: Vec<Vec<Q>>) -> bool {
    let n = m.len();
    for k in 0..n {
        if !m[k][k].is_positive() {
            return false;
        }
        for i in k + 1..n {
            let f = &m[i][k] / &m[k][k];
            for j in k..n {
                let v = &f * &m[k][j];
                m[i][j] -= v;
            }
        }
    }
    true
}

fn shifted(p: &[Vec<Q>], sign: i32, shift: f64) -> Vec<Vec<Q>> {
    let s = rat(shift);
    (0..p.len())
        .map(|i| {
            (0..p.len())
                .map(|j| {
                    let base = if sign > 0 {
                        p[i][j].clone()
                    } else {
                        -p[i][j].clone()
                    };
                    if i == j {
                        base - &s * Q::from_integer(BigInt::from(sign))
                    } else {
                        base
                    }
                })
                .collect()
        })
        .collect()
}

/// The independent worst cases `||h_j||_1`, `h = e^(A t) e_n`, in the coordinates
/// `S^-1 A S = w A_bar` (`S = diag(w^k)`, `w` the largest pole modulus), where the natural
/// gains' decades (up to `w^n`) do not reach the matrix exponential:
/// `||h_j||_1 = w^(j - n + 1) int |e_j^T e^(A_bar tau) e_n| dtau / w`.
fn worst_cases(gains: &[f64], alpha: f64, w: f64) -> Vec<f64> {
    let n = gains.len();
    let a = nalgebra::DMatrix::from_fn(n, n, |i, j| {
        (if j == i + 1 { 1.0 } else { 0.0 })
            - if j == 0 {
                gains[i] / w.powi(i as i32 + 1)
            } else {
                0.0
            }
    });
    let mut x = nalgebra::DVector::zeros(n);
    x[n - 1] = 1.0;
    let end = 60.0 * w / alpha + 60.0;
    let mut acc = vec![0.0; n];
    let mut t = 0.0;
    // constant step within each octave of tau, 1/400 of the octave's start (Simpson's
    // rule error ~ (rate * step)^4 for every mode still alive there)
    let mut step = 2e-3;
    while t < end {
        let octave_end = (2.0 * t).max(1.0);
        let e = (&a * (step / 2.0)).exp();
        while t < octave_end && t < end {
            let mid = &e * &x;
            let next = &e * &mid;
            for j in 0..n {
                acc[j] += step / 6.0 * (x[j].abs() + 4.0 * mid[j].abs() + next[j].abs());
            }
            x = next;
            t += step;
        }
        step = (t / 400.0).max(step);
    }
    (0..n)
        .map(|j| acc[j] * w.powi(j as i32 + 1 - n as i32) / w)
        .collect()
}

/// The checks of the module docs on a reported bound; `Err` names the first failure.
fn check(
    gains: &[f64],
    exact_p: &[Vec<Q>],
    lambda_min: f64,
    lambda_max: f64,
    radius: f64,
    kappa: f64,
    worst: &[f64],
    reference_worst: &[f64],
) -> Result<(), String> {
    let d = 1e-6;
    if !positive_definite(shifted(exact_p, 1, lambda_min * (1.0 - d)))
        || positive_definite(shifted(exact_p, 1, lambda_min * (1.0 + d)))
    {
        return Err(format!("lambda_min(P) = {lambda_min:e} is not certified"));
    }
    if !positive_definite(shifted(exact_p, -1, lambda_max * (1.0 + d)))
        || positive_definite(shifted(exact_p, -1, lambda_max * (1.0 - d)))
    {
        return Err(format!("lambda_max(P) = {lambda_max:e} is not certified"));
    }
    let proven = 2.0 * kappa * lambda_max.powf(1.5) / lambda_min.sqrt();
    if !((radius - proven).abs() <= 3.0 * d * proven) {
        return Err(format!(
            "proven radius {radius:e}, from the certified eigenvalues {proven:e}"
        ));
    }
    for (j, (w, r)) in worst.iter().zip(reference_worst).enumerate() {
        let r = kappa * r;
        if !((w - r).abs() <= 1e-4 * r) {
            return Err(format!(
                "worst case of component {j} (of {}): {w:e}, reference {r:e}",
                gains.len()
            ));
        }
    }
    Ok(())
}

/// What a design reports, the subject of [`check`].
struct Reported {
    gains: Vec<f64>,
    poles: PoleSet,
    lambda_min: f64,
    lambda_max: f64,
    radius: f64,
    radius_lyapunov: f64,
    kappa: f64,
    worst: Vec<f64>,
}

/// One axis with real poles of moduli in `[base, base * spread]` (the first at `base`).
/// Inside the design range's spread (1e6) through `Design::new`; beyond it through the same
/// building blocks `Design::new` calls (block Lyapunov solve, bound (9) from it, the scaled
/// exact worst case), which the range check would otherwise refuse.
fn reported(m: usize, base: f64, spread: f64, seed: u64, kappa: f64) -> Reported {
    let n = m + 2;
    let mut gen = observer_design::placement::Random::seeded(seed);
    let mut uniform = || gen.uniform();
    let poles: Vec<Complex64> = (0..n)
        .map(|k| {
            let r = if k == 0 {
                base
            } else {
                base * spread.powf(uniform())
            };
            Complex64::new(-r, 0.0)
        })
        .collect();
    let poles = PoleSet::new(poles).unwrap();
    if spread <= observer_design::limits::MAX_SPREAD {
        let spec = DesignSpec {
            order: m,
            axes: 1,
            bandwidth: None,
            poles: Some(vec![poles.clone()]),
            input_gain: vec![0.125],
            kappa,
            q: None,
            sample_time: None,
        };
        let d = Design::new(&spec).unwrap();
        let b = &d.bound;
        return Reported {
            gains: d.gains[0].clone(),
            poles,
            lambda_min: b.lambda_min_p,
            lambda_max: b.lambda_max_p,
            radius: b.radius_ultimate,
            radius_lyapunov: b.radius_lyapunov,
            kappa: b.kappa,
            worst: b.component_worst_case[0].clone(),
        };
    }
    let gains = observer_design::placement::chain_gains(&poles);
    let a = observer_design::model::axis_error_matrix(&gains);
    let q = faer::Mat::<f64>::identity(n, n);
    let sol =
        observer_design::lyapunov::solve_continuous_blocks(&[a.as_ref()], q.as_ref()).unwrap();
    let b =
        observer_design::bound::bound9_from_solution(&sol, q.as_ref(), 1.0, kappa, poles.alpha())
            .unwrap();
    let (worst, _) = observer_design::design::axis_worst_case(&poles, &gains, kappa).unwrap();
    Reported {
        gains,
        poles,
        lambda_min: b.lambda_min_p,
        lambda_max: b.lambda_max_p,
        radius: b.radius_ultimate,
        radius_lyapunov: b.radius_lyapunov,
        kappa,
        worst,
    }
}

/// The references of a design: the exact `P` and the independent worst cases.
fn references(r: &Reported) -> (Vec<Vec<Q>>, Vec<f64>) {
    (
        exact_lyapunov(&r.gains),
        worst_cases(&r.gains, r.poles.alpha(), r.poles.max_modulus()),
    )
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(24),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Real poles with moduli in `[base, base * spread]`, `base` up to 1e5 (the largest pole
    /// up to 1e5 x spread is kept inside the design range 1e6), spread up to 1e6; repeated
    /// poles (bandwidth designs) when `spread = 1`.
    #[test]
    fn bound_nine_and_the_worst_cases_are_certified(
        m in 1usize..=4, base_log in 0.0f64..5.0, spread_log in 0.0f64..6.0,
        bandwidth in any::<bool>(), seed in any::<u64>(), kappa in 0.5f64..4.0
    ) {
        let spread = if bandwidth { 1.0 } else { 10f64.powf(spread_log) };
        let base = 10f64.powf(base_log).min(1e6 / spread);
        let r = reported(m, base, spread, seed, kappa);
        prop_assert!(r.radius.is_finite());
        let (exact, reference) = references(&r);
        let c = check(&r.gains, &exact, r.lambda_min, r.lambda_max, r.radius, r.kappa, &r.worst, &reference);
        prop_assert!(c.is_ok(), "m = {m}, base {base:e}, spread {spread:e}: {c:?}");
    }
}

/// The suite checks itself: every quantity broken on purpose is rejected.
#[test]
fn every_broken_quantity_is_rejected() {
    for (m, base, spread) in [
        (1, 1.0, 1.0),
        (3, 300.0, 1.0),
        (2, 10.0, 1e3),
        (4, 1e5, 1.0),
        (3, 1.0, 1e4),
        (2, 1.0, 1e6),
    ] {
        let r = reported(m, base, spread, 7, 1.5);
        let (exact, reference) = references(&r);
        let g = &r.gains;
        let (lmin, lmax, k, wc) = (r.lambda_min, r.lambda_max, r.kappa, &r.worst);
        let honest = check(g, &exact, lmin, lmax, r.radius, k, wc, &reference);
        assert!(honest.is_ok(), "m = {m}: {honest:?}");
        let scaled = |f: f64, i: usize| -> Vec<f64> {
            wc.iter()
                .enumerate()
                .map(|(j, v)| if j == i { v * f } else { *v })
                .collect()
        };
        let radius_from = |lmin: f64, lmax: f64| 2.0 * k * lmax.powf(1.5) / lmin.sqrt();
        let breaks: Vec<(&str, Result<(), String>)> = vec![
            (
                "lambda_min x 10",
                check(
                    g,
                    &exact,
                    10.0 * lmin,
                    lmax,
                    radius_from(10.0 * lmin, lmax),
                    k,
                    wc,
                    &reference,
                ),
            ),
            (
                "lambda_min / 10",
                check(
                    g,
                    &exact,
                    0.1 * lmin,
                    lmax,
                    radius_from(0.1 * lmin, lmax),
                    k,
                    wc,
                    &reference,
                ),
            ),
            (
                "lambda_max x 10",
                check(
                    g,
                    &exact,
                    lmin,
                    10.0 * lmax,
                    radius_from(lmin, 10.0 * lmax),
                    k,
                    wc,
                    &reference,
                ),
            ),
            (
                "lambda_min 1e-5 off",
                check(
                    g,
                    &exact,
                    lmin * (1.0 + 1e-5),
                    lmax,
                    r.radius,
                    k,
                    wc,
                    &reference,
                ),
            ),
            (
                "level-set factor dropped",
                check(g, &exact, lmin, lmax, r.radius_lyapunov, k, wc, &reference),
            ),
            (
                "radius x 1.01",
                check(g, &exact, lmin, lmax, 1.01 * r.radius, k, wc, &reference),
            ),
            (
                "first worst case halved",
                check(
                    g,
                    &exact,
                    lmin,
                    lmax,
                    r.radius,
                    k,
                    &scaled(0.5, 0),
                    &reference,
                ),
            ),
            (
                "last worst case doubled",
                check(
                    g,
                    &exact,
                    lmin,
                    lmax,
                    r.radius,
                    k,
                    &scaled(2.0, m + 1),
                    &reference,
                ),
            ),
            (
                "a worst case 0.1 % off",
                check(
                    g,
                    &exact,
                    lmin,
                    lmax,
                    r.radius,
                    k,
                    &scaled(1.001, 1),
                    &reference,
                ),
            ),
        ];
        for (what, res) in breaks {
            assert!(res.is_err(), "m = {m}: breaking {what} was not noticed");
        }
    }
}

/// The block solver's `forward_error_estimate` against the true normwise error of `P`
/// (the exact rational solution) on bandwidth designs up to `w_o = 1e5`: within two orders
/// of magnitude (measured: 0.3x to 30x). Individual small entries of `P` are far less
/// accurate at high bandwidth (the normwise measure is dominated by the largest decades); the
/// eigenvalues bound (9) needs are certified above.
#[test]
fn the_forward_error_estimate_tracks_the_error_of_high_bandwidth_designs() {
    use num_traits::ToPrimitive;
    for m in 1..=4usize {
        for w in [1.0, 300.0, 1e5] {
            let n = m + 2;
            let poles = PoleSet::bandwidth(n, w).unwrap();
            let gains = observer_design::placement::chain_gains(&poles);
            let a = observer_design::model::axis_error_matrix(&gains);
            let q = faer::Mat::<f64>::identity(n, n);
            let sol = observer_design::lyapunov::solve_continuous_blocks(&[a.as_ref()], q.as_ref())
                .unwrap();
            let exact = exact_lyapunov(&gains);
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for i in 0..n {
                for j in 0..n {
                    let e = exact[i][j].to_f64().unwrap();
                    num += (sol.p[(i, j)] - e).powi(2);
                    den += e * e;
                }
            }
            let error = (num / den).sqrt().max(1e-15);
            let est = sol.forward_error_estimate;
            println!("m = {m}, w = {w:e}: estimate {est:.2e}, error {error:.2e}");
            assert!(
                est <= 100.0 * error && est >= error / 100.0,
                "m = {m}, w = {w:e}: estimate {est:e}, error {error:e}"
            );
        }
    }
}
