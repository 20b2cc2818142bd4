//! The Francis implicit double-shift QR iteration on an upper Hessenberg matrix, accumulating
//! the orthogonal transformations (the algorithm of LAPACK's `dlahqr`: Ahues-Tisseur
//! deflation, exceptional shifts every ten iterations without deflation, and `dlanv2`
//! standardization of the 2x2 blocks).
//!
//! On return `h` is in real Schur form: upper quasi-triangular, every 2x2 diagonal block
//! with equal diagonal entries and a complex-conjugate pair of eigenvalues (a 2x2 block with
//! real eigenvalues is split), and `z <- z Q` so that the input `H = Q T Q^T`.
//!
//! Storage is column-major (`h[i + j n]`); every update is a loop over contiguous memory
//! (columns) or over three adjacent entries per column (rows), with no bounds checks in
//! the inner loops beyond one slice per column.

/// Iterations without deflation after which an exceptional shift is used.
const EXCEPTIONAL_SHIFT_EVERY: usize = 10;

/// The Francis iteration did not deflate within `30 max(10, n)` iterations per eigenvalue.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NoConvergence;

/// Column-major square matrix access.
#[inline(always)]
fn at(n: usize, i: usize, j: usize) -> usize {
    i + j * n
}

/// Householder reflector `I - tau [1; v] [1; v]^T` mapping `(alpha, x)` to `(beta, 0)`
/// (LAPACK `dlarfg`): returns `(beta, tau)` and overwrites `x` by `v`.
#[inline]
pub(super) fn reflector(alpha: f64, x: &mut [f64]) -> (f64, f64) {
    let xnorm = norm(x);
    if xnorm == 0.0 {
        return (alpha, 0.0);
    }
    let beta = -pair_norm(alpha, xnorm).copysign(alpha);
    let tau = (beta - alpha) / beta;
    let scale = 1.0 / (alpha - beta);
    for v in x.iter_mut() {
        *v *= scale;
    }
    (beta, tau)
}

/// Squares of magnitude in this range neither overflow nor lose accuracy to underflow.
const SAFE_SQUARES: std::ops::Range<f64> = 1e-290..1e290;

/// The Euclidean norm of `x`: the plain sum of squares where it is safe, `hypot`
/// otherwise (the hot path of every reflector: `hypot` costs several times more).
#[inline]
fn norm(x: &[f64]) -> f64 {
    let sq: f64 = x.iter().map(|v| v * v).sum();
    if SAFE_SQUARES.contains(&sq) {
        sq.sqrt()
    } else {
        x.iter().fold(0.0_f64, |s, &v| s.hypot(v))
    }
}

/// `sqrt(a^2 + b^2)` without overflow or harmful underflow.
#[inline]
fn pair_norm(a: f64, b: f64) -> f64 {
    let sq = a * a + b * b;
    if SAFE_SQUARES.contains(&sq) {
        sq.sqrt()
    } else {
        a.hypot(b)
    }
}

/// `x <- c x + s y`, `y <- c y - s x` (BLAS `drot`).
#[inline]
pub(super) fn rotate(x: &mut f64, y: &mut f64, c: f64, s: f64) {
    let (a, b) = (*x, *y);
    *x = c * a + s * b;
    *y = c * b - s * a;
}

/// `sign(a, b)`: `|a|` with the sign of `b` (Fortran `SIGN`).
#[inline]
fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 {
        a.abs()
    } else {
        -a.abs()
    }
}

/// The Schur factorization of a real 2x2 matrix `[[a, b], [c, d]]` in standard form (LAPACK
/// `dlanv2`): returns `(a, b, c, d, cs, sn)` with
/// `[[a, b], [c, d]]_in = [[cs, -sn], [sn, cs]] [[a, b], [c, d]]_out [[cs, sn], [-sn, cs]]`,
/// `c_out = 0` for real eigenvalues, otherwise `a_out = d_out` and `b_out c_out < 0`.
pub(super) fn standardize_2x2(
    mut a: f64,
    mut b: f64,
    mut c: f64,
    mut d: f64,
) -> (f64, f64, f64, f64, f64, f64) {
    let eps = f64::EPSILON;
    let (mut cs, mut sn);
    if c == 0.0 {
        cs = 1.0;
        sn = 0.0;
    } else if b == 0.0 {
        // swap rows and columns
        cs = 0.0;
        sn = 1.0;
        std::mem::swap(&mut a, &mut d);
        b = -c;
        c = 0.0;
    } else if a - d == 0.0 && (b >= 0.0) != (c >= 0.0) {
        cs = 1.0;
        sn = 0.0;
    } else {
        let temp = a - d;
        let mut p = 0.5 * temp;
        let bcmax = b.abs().max(c.abs());
        let bcmis = b.abs().min(c.abs()) * sign(1.0, b) * sign(1.0, c);
        let scale = p.abs().max(bcmax);
        let mut z = (p / scale) * p + (bcmax / scale) * bcmis;
        if z >= 4.0 * eps {
            // real eigenvalues: compute a and d
            z = p + sign(scale.sqrt() * z.sqrt(), p);
            a = d + z;
            d -= (bcmax / z) * bcmis;
            let tau = c.hypot(z);
            cs = z / tau;
            sn = c / tau;
            b -= c;
            c = 0.0;
        } else {
            // complex or nearly equal real eigenvalues: make the diagonal entries equal
            let sigma = b + c;
            let tau = sigma.hypot(temp);
            cs = (0.5 * (1.0 + sigma.abs() / tau)).sqrt();
            sn = -(p / (tau * cs)) * sign(1.0, sigma);
            // [aa bb; cc dd] = [a b; c d] [cs -sn; sn cs]
            let aa = a * cs + b * sn;
            let bb = -a * sn + b * cs;
            let cc = c * cs + d * sn;
            let dd = -c * sn + d * cs;
            // [a b; c d] = [cs sn; -sn cs] [aa bb; cc dd]
            a = aa * cs + cc * sn;
            b = bb * cs + dd * sn;
            c = -aa * sn + cc * cs;
            d = -bb * sn + dd * cs;
            let temp = 0.5 * (a + d);
            a = temp;
            d = temp;
            if c != 0.0 {
                if b != 0.0 {
                    if (b >= 0.0) == (c >= 0.0) {
                        // real eigenvalues: reduce to upper triangular form
                        let sab = b.abs().sqrt();
                        let sac = c.abs().sqrt();
                        p = sign(sab * sac, c);
                        let tau = 1.0 / (b + c).abs().sqrt();
                        a = temp + p;
                        d = temp - p;
                        b -= c;
                        c = 0.0;
                        let cs1 = sab * tau;
                        let sn1 = sac * tau;
                        let t = cs * cs1 - sn * sn1;
                        sn = cs * sn1 + sn * cs1;
                        cs = t;
                    }
                } else {
                    b = -c;
                    c = 0.0;
                    let t = cs;
                    cs = -sn;
                    sn = t;
                }
            }
        }
    }
    (a, b, c, d, cs, sn)
}

/// The Francis iteration on the diagonal block `ilo..=ihi` of the upper Hessenberg `h`
/// (`n x n`, column-major; `h[ilo, ilo - 1]` must be zero, as must `h[ihi + 1, ihi]`): the
/// block becomes quasi-triangular, every transformation is applied to the whole rows and
/// columns of `h` (the full Schur form) and post-multiplied into `z` (`n x n`).
pub(crate) fn schur_range(
    h: &mut [f64],
    z: &mut [f64],
    n: usize,
    ilo: usize,
    ihi: usize,
) -> Result<(), NoConvergence> {
    // compiled again for the vector instructions this processor has (AVX2 and FMA where
    // present): the loops below vectorize four-wide instead of two
    pulp::Arch::new().dispatch(Iterate { h, z, n, ilo, ihi })
}

/// [`schur_range`]'s arguments, for `pulp`'s dispatch.
struct Iterate<'a> {
    h: &'a mut [f64],
    z: &'a mut [f64],
    n: usize,
    ilo: usize,
    ihi: usize,
}

impl pulp::WithSimd for Iterate<'_> {
    type Output = Result<(), NoConvergence>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        iterate(self.h, self.z, self.n, self.ilo, self.ihi)
    }
}

/// The body of [`schur_range`].
#[inline(always)]
fn iterate(
    h: &mut [f64],
    z: &mut [f64],
    n: usize,
    ilo: usize,
    ihi: usize,
) -> Result<(), NoConvergence> {
    debug_assert!(h.len() == n * n && z.len() == n * n && ilo <= ihi && ihi < n);
    for j in ilo..=ihi {
        for i in j + 2..=ihi {
            h[at(n, i, j)] = 0.0;
        }
    }
    let ulp = f64::EPSILON;
    let smlnum = f64::MIN_POSITIVE * (n as f64 / ulp);
    let itmax = 30 * (ihi - ilo + 1).max(10);
    let mut kdefl = 0usize;
    // i: last row of the active block (its eigenvalues not yet found)
    let mut i = ihi as isize;
    while i >= ilo as isize {
        let iu = i as usize;
        let mut l = ilo;
        let mut converged = false;
        for _ in 0..=itmax {
            // a single negligible subdiagonal entry splits the problem
            let mut k = iu;
            while k > l {
                let sub = h[at(n, k, k - 1)].abs();
                if sub <= smlnum {
                    break;
                }
                let mut tst = h[at(n, k - 1, k - 1)].abs() + h[at(n, k, k)].abs();
                if tst == 0.0 {
                    if k >= 2 {
                        tst += h[at(n, k - 1, k - 2)].abs();
                    }
                    if k + 1 < n {
                        tst += h[at(n, k + 1, k)].abs();
                    }
                }
                if sub <= ulp * tst {
                    // Ahues and Tisseur's conservative small-subdiagonal test
                    let up = h[at(n, k - 1, k)].abs();
                    let ab = sub.max(up);
                    let ba = sub.min(up);
                    let hkk = h[at(n, k, k)].abs();
                    let diff = (h[at(n, k - 1, k - 1)] - h[at(n, k, k)]).abs();
                    let aa = hkk.max(diff);
                    let bb = hkk.min(diff);
                    let s = aa + ab;
                    if ba * (ab / s) <= smlnum.max(ulp * (bb * (aa / s))) {
                        break;
                    }
                }
                k -= 1;
            }
            l = k;
            if l > 0 {
                h[at(n, l, l - 1)] = 0.0;
            }
            if l + 1 >= iu {
                converged = true;
                break;
            }
            kdefl += 1;

            // shifts: the eigenvalues of the trailing 2x2 block, or exceptional ones
            let (h11, h12, h21, h22);
            if kdefl % (2 * EXCEPTIONAL_SHIFT_EVERY) == 0 {
                let s = h[at(n, iu, iu - 1)].abs() + h[at(n, iu - 1, iu - 2)].abs();
                h11 = 0.75 * s + h[at(n, iu, iu)];
                h12 = -0.4375 * s;
                h21 = s;
                h22 = h11;
            } else if kdefl % EXCEPTIONAL_SHIFT_EVERY == 0 {
                let s = h[at(n, l + 1, l)].abs() + h[at(n, l + 2, l + 1)].abs();
                h11 = 0.75 * s + h[at(n, l, l)];
                h12 = -0.4375 * s;
                h21 = s;
                h22 = h11;
            } else {
                h11 = h[at(n, iu - 1, iu - 1)];
                h21 = h[at(n, iu, iu - 1)];
                h12 = h[at(n, iu - 1, iu)];
                h22 = h[at(n, iu, iu)];
            }
            let s = h11.abs() + h12.abs() + h21.abs() + h22.abs();
            let (rt1r, rt1i, rt2r, rt2i);
            if s == 0.0 {
                (rt1r, rt1i, rt2r, rt2i) = (0.0, 0.0, 0.0, 0.0);
            } else {
                let (h11, h12, h21, h22) = (h11 / s, h12 / s, h21 / s, h22 / s);
                let tr = (h11 + h22) / 2.0;
                let det = (h11 - tr) * (h22 - tr) - h12 * h21;
                let rtdisc = det.abs().sqrt();
                if det >= 0.0 {
                    // a complex conjugate pair
                    rt1r = tr * s;
                    rt2r = rt1r;
                    rt1i = rtdisc * s;
                    rt2i = -rt1i;
                } else {
                    // two real shifts: use the one closer to h22 twice
                    let (a, b) = (tr + rtdisc, tr - rtdisc);
                    let r = if (a - h22).abs() <= (b - h22).abs() {
                        a * s
                    } else {
                        b * s
                    };
                    rt1r = r;
                    rt2r = r;
                    rt1i = 0.0;
                    rt2i = 0.0;
                }
            }

            // two consecutive small subdiagonal entries: start the bulge there
            let mut m = iu - 2;
            let mut v = [0.0_f64; 3];
            loop {
                let h21s = h[at(n, m + 1, m)];
                let hmm = h[at(n, m, m)];
                let s = (hmm - rt2r).abs() + rt2i.abs() + h21s.abs();
                let h21s = h21s / s;
                v[0] = h21s * h[at(n, m, m + 1)] + (hmm - rt1r) * ((hmm - rt2r) / s)
                    - rt1i * (rt2i / s);
                v[1] = h21s * (hmm + h[at(n, m + 1, m + 1)] - rt1r - rt2r);
                v[2] = h21s * h[at(n, m + 2, m + 1)];
                let s = v[0].abs() + v[1].abs() + v[2].abs();
                for x in v.iter_mut() {
                    *x /= s;
                }
                if m == l {
                    break;
                }
                let h00 = h[at(n, m, m - 1)].abs() * (v[1].abs() + v[2].abs());
                let h01 = v[0].abs()
                    * (h[at(n, m - 1, m - 1)].abs() + hmm.abs() + h[at(n, m + 1, m + 1)].abs());
                if h00 <= ulp * h01 {
                    break;
                }
                m -= 1;
            }

            // the double-shift QR sweep: chase the bulge from row m to row i
            for k in m..iu {
                let nr = 3.min(iu - k + 1);
                if k > m {
                    for (r, x) in v.iter_mut().enumerate().take(nr) {
                        *x = h[at(n, k + r, k - 1)];
                    }
                }
                let (beta, t1) = reflector(v[0], &mut v[1..nr]);
                v[0] = beta;
                if k > m {
                    h[at(n, k, k - 1)] = beta;
                    h[at(n, k + 1, k - 1)] = 0.0;
                    if k + 1 < iu {
                        h[at(n, k + 2, k - 1)] = 0.0;
                    }
                } else if m > l {
                    // not h(k, k-1) = -h(k, k-1): avoids a bug when v(2), v(3) underflow
                    h[at(n, k, k - 1)] *= 1.0 - t1;
                }
                let v2 = v[1];
                let t2 = t1 * v2;
                if nr == 3 {
                    let v3 = v[2];
                    let t3 = t1 * v3;
                    // rows k..k+2, columns k..n-1
                    for j in k..n {
                        let col = &mut h[at(n, k, j)..at(n, k, j) + 3];
                        let sum = col[0] + v2 * col[1] + v3 * col[2];
                        col[0] -= sum * t1;
                        col[1] -= sum * t2;
                        col[2] -= sum * t3;
                    }
                    // columns k..k+2, rows 0..min(k+3, i)
                    let rows = (k + 4).min(iu + 1);
                    columns3(h, n, k, rows, v2, v3, t1, t2, t3);
                    columns3(z, n, k, n, v2, v3, t1, t2, t3);
                } else if nr == 2 {
                    for j in k..n {
                        let col = &mut h[at(n, k, j)..at(n, k, j) + 2];
                        let sum = col[0] + v2 * col[1];
                        col[0] -= sum * t1;
                        col[1] -= sum * t2;
                    }
                    columns2(h, n, k, iu + 1, v2, t1, t2);
                    columns2(z, n, k, n, v2, t1, t2);
                }
            }
        }
        if !converged {
            return Err(NoConvergence);
        }
        if l + 1 == iu {
            // a 2x2 block converged: standardize it
            let (a, b, c, d) = (
                h[at(n, iu - 1, iu - 1)],
                h[at(n, iu - 1, iu)],
                h[at(n, iu, iu - 1)],
                h[at(n, iu, iu)],
            );
            let (a, b, c, d, cs, sn) = standardize_2x2(a, b, c, d);
            h[at(n, iu - 1, iu - 1)] = a;
            h[at(n, iu - 1, iu)] = b;
            h[at(n, iu, iu - 1)] = c;
            h[at(n, iu, iu)] = d;
            for j in iu + 1..n {
                let (x, y) = two(h, at(n, iu - 1, j), at(n, iu, j));
                rotate(x, y, cs, sn);
            }
            for r in 0..iu - 1 {
                let (x, y) = two(h, at(n, r, iu - 1), at(n, r, iu));
                rotate(x, y, cs, sn);
            }
            for r in 0..n {
                let (x, y) = two(z, at(n, r, iu - 1), at(n, r, iu));
                rotate(x, y, cs, sn);
            }
        }
        kdefl = 0;
        i = l as isize - 1;
    }
    Ok(())
}

/// Two distinct entries of a slice, mutably (`p < q`).
#[inline]
pub(super) fn two(s: &mut [f64], p: usize, q: usize) -> (&mut f64, &mut f64) {
    let (lo, hi) = s.split_at_mut(q);
    (&mut lo[p], &mut hi[0])
}

/// Applies the 3-element reflector from the right to columns `k..k+2`, rows `0..rows`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn columns3(
    m: &mut [f64],
    n: usize,
    k: usize,
    rows: usize,
    v2: f64,
    v3: f64,
    t1: f64,
    t2: f64,
    t3: f64,
) {
    let (c0, rest) = m[k * n..(k + 3) * n].split_at_mut(n);
    let (c1, c2) = rest.split_at_mut(n);
    for ((a, b), c) in c0[..rows]
        .iter_mut()
        .zip(&mut c1[..rows])
        .zip(&mut c2[..rows])
    {
        let sum = *a + v2 * *b + v3 * *c;
        *a -= sum * t1;
        *b -= sum * t2;
        *c -= sum * t3;
    }
}

/// Applies the 2-element reflector from the right to columns `k, k+1`, rows `0..rows`.
#[inline(always)]
fn columns2(m: &mut [f64], n: usize, k: usize, rows: usize, v2: f64, t1: f64, t2: f64) {
    let (c0, c1) = m[k * n..(k + 2) * n].split_at_mut(n);
    for (a, b) in c0[..rows].iter_mut().zip(&mut c1[..rows]) {
        let sum = *a + v2 * *b;
        *a -= sum * t1;
        *b -= sum * t2;
    }
}
