//! The SDP path (feature `lmi`, clarabel with OpenBLAS) against the Lyapunov solver:
//! the minimum-trace `P` of `A^T P + P A + Q <= 0` is the Lyapunov solution, and the SDP
//! optimum of the invariant-ellipsoid LMI at a fixed decay rate is the Lyapunov-equation
//! `X` of `observer_design::ellipsoid`. Every SDP solution's LMI is checked with faer's
//! eigenvalues, independently of the solver. Run: `cargo test -p observer-design --features lmi`.
#![cfg(feature = "lmi")]

use faer::Mat;
use observer_design::dense::sym_eigenvalues;
use observer_design::ellipsoid::ellipsoid_x;
use observer_design::lmi::min_trace_lyapunov;
use observer_design::lmi::sdp::{sym_basis, sym_from, Sdp, SymAffine};
use observer_design::lyapunov::solve_continuous;
use observer_design::model::axis_error_matrix;
use observer_design::placement::chain_gains;
use observer_design::PoleSet;

/// Uniform in [-1, 1) from the seeded generator.
fn rng(gen: &mut rand::rngs::Xoshiro256PlusPlus) -> f64 {
    use rand::RngExt;
    gen.random_range(-1.0..1.0)
}

/// Largest entry difference relative to the largest entry of `b`.
fn rel(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    (a - b).norm_max() / b.norm_max()
}

fn eig_max(m: &Mat<f64>) -> f64 {
    sym_eigenvalues(m.as_ref())
        .unwrap()
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn min_trace_lmi_solution_is_the_lyapunov_solution() {
    let mut seed = <rand::rngs::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(7);
    for n in 2..=6 {
        // stable: -2 I + a small random part
        let a = Mat::from_fn(n, n, |i, j| {
            0.4 * rng(&mut seed) - if i == j { 2.0 } else { 0.0 }
        });
        let q = Mat::<f64>::identity(n, n);
        let p_sdp = min_trace_lyapunov(a.as_ref(), q.as_ref()).unwrap();
        let p = solve_continuous(a.as_ref(), q.as_ref()).unwrap().p;
        let d = rel(&p_sdp, &p);
        println!("n = {n}: SDP vs Bartels-Stewart {d:.1e}");
        assert!(d <= 1e-6, "n = {n}: SDP vs Bartels-Stewart {d:e}");
        // the LMI holds (to the solver's tolerance), checked independently
        let lmi = a.transpose() * &p_sdp + &p_sdp * &a + &q;
        assert!(
            eig_max(&lmi) <= 1e-6,
            "n = {n}: LMI violated by {:e}",
            eig_max(&lmi)
        );
    }
}

#[test]
fn ellipsoid_lmi_by_sdp_matches_the_lyapunov_equation() {
    for m in [1usize, 3, 5] {
        let n = m + 2;
        let poles = PoleSet::bandwidth(n, 1.0).unwrap(); // the scaled problem
        let a = axis_error_matrix(&chain_gains(&poles));
        let alpha = 0.6; // inside (0, 2 min |Re s|) = (0, 2)
        let x_lyap = ellipsoid_x(&a, alpha).unwrap();
        let mut bbt = Mat::<f64>::zeros(n, n);
        bbt[(n - 1, n - 1)] = 1.0 / alpha;
        let basis = sym_basis(n);
        // -(A X + X A^T + alpha X) - b b^T / alpha >= 0
        let lmi = SymAffine {
            constant: -&bbt,
            terms: basis
                .iter()
                .map(|e| -(&a * e + e * a.transpose() + e * faer::Scale(alpha)))
                .collect(),
        };
        for j in [0, n - 1] {
            let cost: Vec<f64> = basis.iter().map(|e| e[(j, j)]).collect();
            let sol = Sdp {
                cost,
                lmis: vec![lmi.clone()],
            }
            .solve()
            .unwrap();
            let x = sym_from(&sol.x, n);
            let d = (x[(j, j)] - x_lyap[(j, j)]).abs() / x_lyap[(j, j)];
            println!(
                "m = {m}, X_{j}{j}: SDP vs Lyapunov {d:.1e} ({} iterations)",
                sol.iterations
            );
            assert!(
                d <= 1e-5,
                "m = {m}, X_{j}{j}: SDP {} vs Lyapunov {}",
                x[(j, j)],
                x_lyap[(j, j)]
            );
            let viol = eig_max(&(-lmi.eval(&sol.x)));
            assert!(
                viol <= 1e-6 * bbt.norm_max(),
                "m = {m}: LMI violated by {viol:e}"
            );
        }
        // the Lyapunov X meets the LMI with equality: A X + X A^T + alpha X = -b b^T / alpha
        let res = &a * &x_lyap + &x_lyap * a.transpose() + &x_lyap * faer::Scale(alpha) + &bbt;
        assert!(res.norm_max() <= 1e-12 * x_lyap.norm_max().max(1.0));
    }
}

#[test]
fn synthesized_gains_meet_the_region_and_their_certificate() {
    use observer_design::design::axis_worst_case;
    use observer_design::ellipsoid::axis_ellipsoid;
    use observer_design::lmi::synthesis::synthesize;
    // up to the paper's m = 5 (the Jordan-coordinate start and the re-centring rounds of
    // the synthesis module make these solvable; the chain's own coordinates were not)
    let mut solved = 0;
    for (m, component, alpha_min) in [
        (1usize, 2usize, 100.0),
        (2, 2, 100.0),
        (3, 2, 100.0),
        (4, 1, 100.0),
        (5, 2, 100.0),
    ] {
        let r_max = 300.0;
        let s = synthesize(m, alpha_min, r_max, component, 1.0).unwrap();
        for p in s.poles.as_slice() {
            assert!(p.re <= -alpha_min * (1.0 - 1e-6), "m = {m}: pole {p}");
            assert!(p.norm() <= r_max * (1.0 + 1e-6), "m = {m}: pole {p}");
        }
        // the certificate dominates the best ellipsoid and the exact worst case of the gains
        let ell = axis_ellipsoid(&s.poles, &s.gains, 1.0).unwrap().component[component];
        let (exact, _) = axis_worst_case(&s.poles, &s.gains, 1.0).unwrap();
        assert!(exact[component] <= ell * (1.0 + 1e-9), "m = {m}");
        assert!(
            (ell - s.bound).abs() <= 1e-9 * ell,
            "m = {m}: {ell:e} vs {:e}",
            s.bound
        );
        // a solved SDP satisfies its LMIs (faer's eigenvalues) and certifies a bound that the
        // Lyapunov-optimal ellipsoid of the same gains can only improve
        if s.sdp_status == "Solved" {
            solved += 1;
            assert!(
                s.lmi_min_relative_eigenvalue >= -1e-6,
                "m = {m}: {:e}",
                s.lmi_min_relative_eigenvalue
            );
            assert!(
                s.bound <= s.sdp_bound * (1.0 + 1e-5),
                "m = {m}: {:e} vs SDP {:e}",
                s.bound,
                s.sdp_bound
            );
        }
        // the synthesized poles give the same design through the foundation's pole placement
        let placed = chain_gains(&s.poles);
        for (a, b) in placed.iter().zip(&s.gains) {
            assert!((a - b).abs() <= 1e-8 * b.abs(), "m = {m}: {a:e} vs {b:e}");
        }
        // against the bandwidth design at the disk's edge (inside the region too)
        let bw = PoleSet::bandwidth(m + 2, r_max).unwrap();
        let (bw_exact, _) = axis_worst_case(&bw, &chain_gains(&bw), 1.0).unwrap();
        println!(
            "m = {m}, component {component}, alpha_min {alpha_min}: certified {:.3e} (SDP {:.3e}, {}, LMI eig {:.1e}), exact {:.3e}; bandwidth design at -{r_max}: exact {:.3e} ({} SDPs)",
            s.bound, s.sdp_bound, s.sdp_status, s.lmi_min_relative_eigenvalue, exact[component], bw_exact[component], s.sdp_solves
        );
    }
    // the LMI checks above must have run at least once
    assert!(solved >= 1, "no synthesis SDP reached Solved")
}

#[test]
fn optimal_certificates_of_bound_9() {
    use observer_design::design::axis_worst_case;
    use observer_design::lmi::certificate::axis_certificates;
    for m in 1..=5usize {
        let poles = PoleSet::bandwidth(m + 2, 300.0).unwrap();
        let gains = chain_gains(&poles);
        let c = axis_certificates(&poles, &gains).unwrap();
        println!(
            "m = {m}: r_P: SDP {:.4e}, Q = I {:.4e}; proven radius: best {:.4e}, Q = I {:.4e} ({} SDPs)",
            c.min_r_p.r_p, c.identity.r_p, c.min_proven.proven_radius, c.identity.proven_radius, c.sdp_solves
        );
        // P is monotone in Q: the SDP's min r_P is Q = I's, up to the solver's tolerance
        let d = (c.min_r_p.r_p - c.identity.r_p).abs() / c.identity.r_p;
        assert!(d <= 1e-5, "m = {m}: {d:e}");
        // the search never does worse than Q = I on the proven radius
        assert!(c.min_proven.proven_radius <= c.identity.proven_radius * (1.0 + 1e-12));
        // r_P >= r_alpha = |B_xi| kappa / alpha (= 1 in scaled units)
        assert!(c.min_proven.r_p >= 1.0 - 1e-6, "m = {m}");
        // the proven radius bounds every scaled component's exact worst case
        let (exact, _) = axis_worst_case(&poles, &gains, 1.0).unwrap();
        let n = m + 2;
        for j in 0..n {
            let exact_bar = exact[j] / 300f64.powi(j as i32 - n as i32);
            assert!(exact_bar <= c.min_proven.proven_radius, "m = {m}, j = {j}");
        }
    }
}
