//! Independent reference computations for the integration tests: a matrix exponential by
//! scaling and squaring, Lyapunov and Stein solutions by dense Kronecker systems (a second
//! method, `O(n^6)`, only for small `n`), random stable matrices, and an exact ZOH simulator
//! of the error dynamics, and the exact worst case by the responses' residues
//! (`impulse_reference`).

pub mod impulse_reference;
pub mod observer_step;

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef};

/// `e^A` by scaling and squaring with a degree-20 Taylor polynomial (`||A/2^s|| <= 1/4`).
pub fn expm(a: MatRef<'_, f64>) -> Mat<f64> {
    let n = a.nrows();
    let norm = a.norm_l2();
    let mut s = 0;
    while norm / 2f64.powi(s) > 0.25 {
        s += 1;
    }
    let scale = 2f64.powi(-s);
    let b = Mat::from_fn(n, n, |i, j| a[(i, j)] * scale);
    let mut e = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    for k in 1..=20 {
        term = (&b * &term) * (1.0 / k as f64);
        e += &term;
    }
    for _ in 0..s {
        e = &e * &e;
    }
    e
}

/// Solves `A^T P + P A = -Q` (or `A^T P A - P = -Q` with `stein`) through the
/// `n^2 x n^2` Kronecker system with partial-pivoting LU.
pub fn kron_solve(a: MatRef<'_, f64>, q: MatRef<'_, f64>, stein: bool) -> Mat<f64> {
    let n = a.nrows();
    let nn = n * n;
    // vec(A^T P) = (I (x) A^T) vec P ; vec(P A) = (A^T (x) I) vec P ; vec(A^T P A) = (A^T (x) A^T) vec P
    let k = Mat::from_fn(nn, nn, |r, c| {
        let (i, j) = (r % n, r / n); // row index of vec: P_ij at i + j n
        let (k, l) = (c % n, c / n);
        if stein {
            a[(k, i)] * a[(l, j)] - if r == c { 1.0 } else { 0.0 }
        } else {
            (if l == j { a[(k, i)] } else { 0.0 }) + if k == i { a[(l, j)] } else { 0.0 }
        }
    });
    let rhs = Mat::from_fn(nn, 1, |r, _| -q[(r % n, r / n)]);
    let x = k.partial_piv_lu().solve(&rhs);
    Mat::from_fn(n, n, |i, j| x[(i + j * n, 0)])
}

/// The seeded, reproducible generator of the workspace (rand's Xoshiro256++).
pub use observer_design::placement::Random as Rng;

/// A random Hurwitz matrix `A = V diag-ish(blocks) V^-1` with eigenvalue real parts in
/// `[-hi, -lo]` and a well-conditioned `V` (`V = I + 0.3 G / sqrt(n)`).
pub fn random_stable(n: usize, lo: f64, hi: f64, rng: &mut Rng) -> Mat<f64> {
    let mut d = Mat::<f64>::zeros(n, n);
    let mut i = 0;
    while i < n {
        let re = -(lo + (hi - lo) * rng.uniform());
        if i + 1 < n && rng.uniform() < 0.5 {
            let im = (hi - lo) * rng.uniform();
            d[(i, i)] = re;
            d[(i + 1, i + 1)] = re;
            d[(i, i + 1)] = im;
            d[(i + 1, i)] = -im;
            i += 2;
        } else {
            d[(i, i)] = re;
            i += 1;
        }
    }
    let g = Mat::from_fn(n, n, |i, j| {
        (if i == j { 1.0 } else { 0.0 }) + 0.3 * rng.normal() / (n as f64).sqrt()
    });
    let ginv = g.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
    &g * &d * &ginv
}

/// A random symmetric positive definite matrix with eigenvalues in `[1, cond]`.
pub fn random_spd(n: usize, cond: f64, rng: &mut Rng) -> Mat<f64> {
    let g = Mat::from_fn(n, n, |_, _| rng.normal());
    let qr = g.qr();
    let q = qr.compute_Q();
    let d: Vec<f64> = (0..n)
        .map(|i| cond.powf(i as f64 / (n.max(2) - 1) as f64))
        .collect();
    let mut out = Mat::from_fn(n, n, |i, j| {
        (0..n).map(|k| q[(i, k)] * d[k] * q[(j, k)]).sum::<f64>()
    });
    // exact symmetry
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (out[(i, j)] + out[(j, i)]);
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
    out
}

/// Exact ZOH step data of `x' = A x + b u`: `(e^(A h), int_0^h e^(A s) b ds)` from the
/// exponential of the augmented matrix `[[A, b], [0, 0]]`.
pub fn zoh(a: MatRef<'_, f64>, b: &[f64], h: f64) -> (Mat<f64>, Vec<f64>) {
    let n = a.nrows();
    let aug = Mat::from_fn(n + 1, n + 1, |i, j| {
        if i < n && j < n {
            a[(i, j)] * h
        } else if i < n && j == n {
            b[i] * h
        } else {
            0.0
        }
    });
    let e = expm(aug.as_ref());
    (
        Mat::from_fn(n, n, |i, j| e[(i, j)]),
        (0..n).map(|i| e[(i, n)]).collect(),
    )
}

/// Largest relative difference `max |a - b| / max |b|` of two matrices.
pub fn rel_diff(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let d = a.to_owned() - b;
    d.norm_max() / b.norm_max()
}

/// The designs whose generated code is pinned by insta snapshots
/// (`tests/tests/snapshots/codegen_snapshots__*.snap`): (snapshot name, type name, spec).
/// The derived observers of `tests/tests/codegen_equivalence.rs` use the same designs.
/// Update the snapshots with `INSTA_UPDATE=always cargo test -p tests --test
/// codegen_snapshots` (or `cargo insta review`) and review the diff.
pub fn snapshot_designs() -> Vec<(&'static str, &'static str, observer_design::DesignSpec)> {
    use observer_design::DesignSpec;
    vec![
        ("paper_m5", "PaperObserver", DesignSpec::paper()),
        (
            "eso_m1",
            "Eso",
            DesignSpec {
                order: 1,
                axes: 1,
                bandwidth: Some(100.0),
                input_gain: vec![1.0],
                sample_time: Some(1e-3),
                ..DesignSpec::default()
            },
        ),
    ]
}

/// The generator's formatted output for a design.
pub fn generated_source(
    spec: &observer_design::DesignSpec,
    name: &str,
    float: codegen::Float,
) -> String {
    let design = observer_design::Design::new(spec).expect("valid snapshot design");
    let g = codegen::generate_float(&design, name, float).expect("generates");
    codegen::to_source(&g).expect("formats")
}
