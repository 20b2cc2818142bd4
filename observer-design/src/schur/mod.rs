//! The real Schur form `A = U T U^T` (`U` orthogonal, `T` upper quasi-triangular with 1x1
//! and 2x2 diagonal blocks), the basis of the Bartels-Stewart solvers.
//!
//! Two steps: faer's blocked Householder reduction to Hessenberg form `A = Q H Q^T`, then
//! the QR iteration (faer 0.24 keeps its own real Schur routine crate-private), in the
//! organisation of LAPACK's `dhseqr`:
//!
//! | module | what it does | LAPACK |
//! |---|---|---|
//! | `multishift` | the driver: deflation window, then a sweep with its shifts | `dlaqr0` |
//! | `aed` | aggressive early deflation on a trailing window | `dlaqr3` |
//! | `sweep` | a chain of small bulges chased together, level-3 updates | `dlaqr5` |
//! | `francis` | double-shift iteration for small blocks and the windows | `dlahqr` |
//! | `swap` | reordering adjacent diagonal blocks | `dlaexc`, `dtrexc` |
//! | `window` | a window's similarity applied to the rest by matrix products | |
//!
//! Matrices below 75 rows go to `francis` whole. The inner loops are compiled for the
//! processor's vector instructions at run time (`pulp`, faer's SIMD layer). The block
//! structure of `T` is then made explicit. Defective matrices (repeated poles, Jordan
//! blocks) are fine here: nothing goes through eigenvectors.
//!
//! ```
//! use observer_design::schur::RealSchur;
//! let a = faer::mat![[0.0, 1.0], [-2.0, -3.0]];
//! let s = RealSchur::new(a.as_ref()).unwrap();
//! let back = &s.u * &s.t * s.u.transpose();
//! assert!((&back - &a).norm_max() < 1e-14);
//! ```

mod aed;
mod francis;
mod multishift;
mod swap;
mod sweep;
mod window;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::evd::hessenberg::{hessenberg_in_place, hessenberg_in_place_scratch};
use faer::linalg::householder::{
    apply_block_householder_sequence_on_the_right_in_place_scratch,
    apply_block_householder_sequence_on_the_right_in_place_with_conj,
};
use faer::{Conj, Mat, MatRef, Par};

/// A real Schur decomposition with its diagonal block partition.
#[derive(Clone, Debug)]
pub struct RealSchur {
    /// Orthogonal factor `U`.
    pub u: Mat<f64>,
    /// Quasi-triangular factor `T`.
    pub t: Mat<f64>,
    /// Diagonal blocks as `(start, size)`, `size` 1 or 2.
    pub blocks: Vec<(usize, usize)>,
}

/// The Schur iteration did not converge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the real Schur (QR) iteration did not converge for a {n}x{n} matrix")]
pub struct SchurError {
    /// Matrix dimension.
    pub n: usize,
}

impl RealSchur {
    /// Computes the real Schur form of the square matrix `a`.
    pub fn new(a: MatRef<'_, f64>) -> Result<Self, SchurError> {
        let n = a.nrows();
        let (h, q) = hessenberg(a);
        let mut hv: Vec<f64> = (0..n * n).map(|k| h[(k % n, k / n)]).collect();
        let mut zv: Vec<f64> = (0..n * n).map(|k| q[(k % n, k / n)]).collect();
        multishift::schur_in_place(&mut hv, &mut zv, n).map_err(|_| SchurError { n })?;
        let u = Mat::from_fn(n, n, |i, j| zv[i + j * n]);
        let mut t = Mat::from_fn(n, n, |i, j| if i > j + 1 { 0.0 } else { hv[i + j * n] });
        // Make the block structure explicit: a subdiagonal entry is either kept (2x2 block)
        // or zeroed when negligible against its diagonal neighbours.
        for i in 0..n.saturating_sub(1) {
            let s = t[(i + 1, i)];
            let local = t[(i, i)].abs() + t[(i + 1, i + 1)].abs();
            if s.abs() <= f64::EPSILON * local || s == 0.0 {
                t[(i + 1, i)] = 0.0;
            }
        }
        let mut blocks = Vec::with_capacity(n);
        let mut i = 0;
        while i < n {
            if i + 1 < n && t[(i + 1, i)] != 0.0 {
                if i + 2 < n && t[(i + 2, i + 1)] != 0.0 {
                    // Two consecutive subdiagonal entries: not a proper quasi-triangular form.
                    return Err(SchurError { n });
                }
                blocks.push((i, 2));
                i += 2;
            } else {
                blocks.push((i, 1));
                i += 1;
            }
        }
        Ok(Self { u, t, blocks })
    }
}

/// `A = Q H Q^T` with `H` upper Hessenberg (faer's blocked Householder reduction).
fn hessenberg(a: MatRef<'_, f64>) -> (Mat<f64>, Mat<f64>) {
    let n = a.nrows();
    let mut h = a.to_owned();
    let mut q = Mat::<f64>::identity(n, n);
    if n <= 2 {
        return (h, q);
    }
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n - 1, n - 1);
    let mut householder = Mat::<f64>::zeros(bs, n - 1);
    let par = Par::Seq;
    let mut mem = MemBuffer::new(StackReq::any_of(&[
        hessenberg_in_place_scratch::<f64>(n, bs, par, Default::default()),
        apply_block_householder_sequence_on_the_right_in_place_scratch::<f64>(n - 1, bs, n - 1),
    ]));
    let stack = MemStack::new(&mut mem);
    hessenberg_in_place(
        h.as_mut(),
        householder.as_mut(),
        par,
        stack,
        Default::default(),
    );
    apply_block_householder_sequence_on_the_right_in_place_with_conj(
        h.as_ref().submatrix(1, 0, n - 1, n - 1),
        householder.as_ref(),
        Conj::No,
        q.as_mut().submatrix_mut(1, 1, n - 1, n - 1),
        par,
        stack,
    );
    for j in 0..n {
        for i in j + 2..n {
            h[(i, j)] = 0.0;
        }
    }
    (h, q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schur_of_a_jordan_block_and_a_rotation() {
        // Defective (Jordan) block plus a complex pair.
        let a = faer::mat![
            [-1.0, 1.0, 0.0, 0.0],
            [0.0, -1.0, 1.0, 0.0],
            [0.0, 0.0, -1.0, 0.0],
            [0.5, 0.0, 0.0, -2.0]
        ];
        let s = RealSchur::new(a.as_ref()).unwrap();
        let back = &s.u * &s.t * s.u.transpose();
        assert!((&back - &a).norm_max() < 1e-13);
        let ortho = s.u.transpose() * &s.u - Mat::<f64>::identity(4, 4);
        assert!(ortho.norm_max() < 1e-14);
        assert_eq!(s.blocks.iter().map(|b| b.1).sum::<usize>(), 4);
    }

    /// Checks `A = U T U^T`, `U^T U = I`, the quasi-triangular standard form (2x2 blocks
    /// with equal diagonal entries and a complex pair) and the eigenvalues against faer's
    /// eigensolver (a different algorithm: multishift QR with aggressive early deflation).
    fn check(a: &Mat<f64>) {
        let n = a.nrows();
        let s = RealSchur::new(a.as_ref()).unwrap();
        let scale = a.norm_l2().max(f64::MIN_POSITIVE);
        let back = &s.u * &s.t * s.u.transpose();
        let eps = f64::EPSILON * n.max(1) as f64;
        assert!(
            (&back - a).norm_l2() <= 10.0 * eps * scale,
            "n = {n}: reconstruction"
        );
        let ortho = s.u.transpose() * &s.u - Mat::<f64>::identity(n, n);
        assert!(ortho.norm_l2() <= 10.0 * eps, "n = {n}: orthogonality");
        let mut ours = Vec::new();
        for &(k, size) in &s.blocks {
            for i in k + size..n {
                assert_eq!(s.t[(i, k)], 0.0, "n = {n}: below the blocks");
            }
            if size == 2 {
                let (a, b, c, d) = (
                    s.t[(k, k)],
                    s.t[(k, k + 1)],
                    s.t[(k + 1, k)],
                    s.t[(k + 1, k + 1)],
                );
                assert!(a == d && b * c < 0.0, "n = {n}: 2x2 block not standard");
                let im = (b.abs()).sqrt() * (c.abs()).sqrt();
                ours.push((a, im));
                ours.push((a, -im));
            } else {
                ours.push((s.t[(k, k)], 0.0));
            }
        }
        let mut theirs: Vec<(f64, f64)> = a
            .eigenvalues()
            .unwrap()
            .iter()
            .map(|z| (z.re, z.im))
            .collect();
        let key = |v: &(f64, f64)| (v.0, v.1);
        ours.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        theirs.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
        for (o, t) in ours.iter().zip(&theirs) {
            // simple, well-separated eigenvalues in these cases: backward-stable accuracy
            let d = ((o.0 - t.0).powi(2) + (o.1 - t.1).powi(2)).sqrt();
            assert!(d <= 1e-9 * scale, "n = {n}: eigenvalue {o:?} vs {t:?}");
        }
    }

    #[test]
    fn random_matrices_of_several_sizes() {
        let mut rng = crate::placement::Random::seeded(7);
        for n in [1usize, 2, 3, 4, 5, 8, 17, 40, 75, 120] {
            let a = Mat::from_fn(n, n, |_, _| rng.normal());
            check(&a);
            // stable, strongly non-normal (the Lyapunov test matrices)
            let g = Mat::from_fn(n, n, |_, _| rng.normal());
            let s = Mat::from_fn(n, n, |_, _| rng.normal());
            let gg = &g * g.transpose() * (1.0 / n as f64);
            let b = Mat::from_fn(n, n, |i, j| {
                -(if i == j { 1.0 } else { 0.0 }) - gg[(i, j)] + 0.5 * (s[(i, j)] - s[(j, i)])
            });
            check(&b);
        }
    }

    #[test]
    fn structured_matrices() {
        // zero, identity, already triangular, a rotation, a companion matrix (the form of a
        // GESO error matrix) and a matrix whose 2x2 blocks have real eigenvalues
        check(&Mat::<f64>::zeros(5, 5));
        check(&Mat::<f64>::identity(6, 6));
        check(&Mat::from_fn(7, 7, |i, j| {
            if i <= j {
                (i + 2 * j + 1) as f64
            } else {
                0.0
            }
        }));
        check(&faer::mat![[0.0, 1.0], [-1.0, 0.0]]);
        check(&faer::mat![[1.0, 4.0], [1.0, 1.0]]);
        let coeffs = [-6.0, -11.0, -6.0, 2.0, -3.0];
        let n = coeffs.len();
        check(&Mat::from_fn(n, n, |i, j| {
            if i == 0 {
                coeffs[j]
            } else if i == j + 1 {
                1.0
            } else {
                0.0
            }
        }));
    }

    #[test]
    fn multishift_sizes_and_structures() {
        // from n = 75 on the multishift driver runs (deflation windows, bulge chains,
        // block swaps); a second method checks the eigenvalues (faer's QR)
        let mut rng = crate::placement::Random::seeded(11);
        for n in [75usize, 76, 99, 151, 230] {
            check(&Mat::from_fn(n, n, |_, _| rng.normal()));
            // symmetric: every eigenvalue real, so the windows deflate 1x1 blocks only
            let g = Mat::from_fn(n, n, |_, _| rng.normal());
            check(&Mat::from_fn(n, n, |i, j| g[(i, j)] + g[(j, i)]));
            // skew plus a small diagonal: complex pairs only (2x2 swaps everywhere)
            check(&Mat::from_fn(n, n, |i, j| {
                g[(i, j)] - g[(j, i)] + if i == j { 1e-3 * i as f64 } else { 0.0 }
            }));
        }
        // block diagonal: exact zero couplings split the active block early
        let n = 160;
        let d = Mat::from_fn(n, n, |_, _| rng.normal());
        check(&Mat::from_fn(n, n, |i, j| {
            if i / 40 == j / 40 {
                d[(i, j)]
            } else {
                0.0
            }
        }));
        // widely scaled: the tests are relative
        let a = Mat::from_fn(120, 120, |_, _| rng.normal());
        for scale in [1e-150, 1e150] {
            check(&Mat::from_fn(120, 120, |i, j| scale * a[(i, j)]));
        }
    }

    #[test]
    fn large_defective_and_companion_matrices() {
        // defective and terribly conditioned eigenvalues (a Jordan block of 120, the
        // companion matrix of (s + 1)^100, the GESO error matrix's form): only the
        // backward-stable properties can be checked, and must hold
        let jordan = jordan_block(120);
        let n = 100;
        let mut binom = vec![1.0_f64; n + 1];
        for k in 1..=n {
            binom[k] = binom[k - 1] * (n + 1 - k) as f64 / k as f64;
        }
        // scaled so that the coefficients stay representable: (s + 1)^n -> companion of
        // the monic polynomial with coefficients binom[k]
        let companion = Mat::from_fn(n, n, |i, j| {
            if i == 0 {
                -binom[j + 1] / 1e20
            } else if i == j + 1 {
                1.0
            } else {
                0.0
            }
        });
        for a in [jordan, companion] {
            let n = a.nrows();
            let s = RealSchur::new(a.as_ref()).unwrap();
            let back = &s.u * &s.t * s.u.transpose();
            let scale = a.norm_l2();
            assert!((&back - &a).norm_l2() <= 10.0 * f64::EPSILON * n as f64 * scale);
            let ortho = s.u.transpose() * &s.u - Mat::<f64>::identity(n, n);
            assert!(ortho.norm_l2() <= 10.0 * f64::EPSILON * n as f64);
            assert_eq!(s.blocks.iter().map(|b| b.1).sum::<usize>(), n);
        }
    }

    #[test]
    fn random_draws_across_sizes_and_families() {
        // 24 draws: size in 2..=260, one of four families, every property of `check`
        let mut rng = crate::placement::Random::seeded(2026);
        for draw in 0..24 {
            let n = 2 + (rng.uniform() * 259.0) as usize;
            let g = Mat::from_fn(n, n, |_, _| rng.normal());
            let a = match draw % 4 {
                0 => g,
                1 => Mat::from_fn(n, n, |i, j| g[(i, j)] + g[(j, i)]),
                2 => Mat::from_fn(n, n, |i, j| {
                    // stable and strongly non-normal: upper part much larger
                    if i > j {
                        0.01 * g[(i, j)]
                    } else {
                        g[(i, j)] * if i == j { 1.0 } else { 10.0 }
                    }
                }),
                _ => Mat::from_fn(n, n, |i, j| {
                    // upper Hessenberg with some exact zero subdiagonal entries
                    if i > j + 1 || (i == j + 1 && i % 17 == 0) {
                        0.0
                    } else {
                        g[(i, j)]
                    }
                }),
            };
            check(&a);
        }
    }

    /// The `n x n` Jordan block of eigenvalue -1.
    fn jordan_block(n: usize) -> Mat<f64> {
        Mat::from_fn(n, n, |i, j| {
            if i == j {
                -1.0
            } else if j == i + 1 {
                1.0
            } else {
                0.0
            }
        })
    }

    #[test]
    fn a_jordan_block_of_size_twenty() {
        // defective: the eigenvalues are only determined to eps^(1/20), but the Schur form
        // itself is backward stable
        let a = jordan_block(20);
        let s = RealSchur::new(a.as_ref()).unwrap();
        let back = &s.u * &s.t * s.u.transpose();
        assert!((&back - &a).norm_l2() < 1e-13);
    }
}
