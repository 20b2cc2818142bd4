//! One small-bulge multishift QR sweep (the idea of LAPACK's `dlaqr5`): a chain of 3x3
//! bulges, one per pair of shifts, chased down the active block together.
//!
//! The reflectors act on a window of the matrix at a time: inside the window every
//! transformation is applied at once (level-1 work on memory that stays in cache) and
//! accumulated into an orthogonal `U`; the rows right of the window, the columns above it
//! and `Z` are then updated by three matrix products with `U` (level-3 work). This is what
//! makes the sweep fast on a processor whose caches cannot hold `H` and `Z`: the plain
//! double-shift sweep touches every cache line of both for each of its reflectors.
//!
//! Bulges are kept [`SPACING`] steps apart, so the reflectors of different bulges act on
//! disjoint rows and columns and may be applied in any order within a round.

use super::francis::reflector;
use super::window::apply_far;
use faer::{Mat, MatRef};

/// Steps between consecutive bulges of the chain.
const SPACING: usize = 4;

/// A shift pair `(re1, im1, re2, im2)`: a complex-conjugate pair or two real shifts.
pub(super) type ShiftPair = (f64, f64, f64, f64);

/// First column of `(H - s1 I)(H - s2 I)`, scaled, from the leading 3x3 block at `k`
/// (LAPACK `dlaqr1`).
#[inline(always)]
fn bulge_vector(h: &[f64], n: usize, k: usize, s: ShiftPair) -> [f64; 3] {
    let at = |i: usize, j: usize| h[(k + i) + (k + j) * n];
    let (sr1, si1, sr2, si2) = s;
    let scale = (at(0, 0) - sr2).abs() + si2.abs() + at(1, 0).abs() + at(2, 0).abs();
    if scale == 0.0 {
        return [0.0; 3];
    }
    let h21s = at(1, 0) / scale;
    let h31s = at(2, 0) / scale;
    [
        (at(0, 0) - sr1) * ((at(0, 0) - sr2) / scale) - si1 * (si2 / scale)
            + at(0, 1) * h21s
            + at(0, 2) * h31s,
        h21s * (at(0, 0) + at(1, 1) - sr1 - sr2) + at(1, 2) * h31s,
        h31s * (at(0, 0) + at(2, 2) - sr1 - sr2) + h21s * at(2, 1),
    ]
}

/// Chases one bulge per shift pair through the active block `ktop..=kbot` of the upper
/// Hessenberg `h` (`n x n`, column-major; at least 3 rows), updating the whole rows and
/// columns of `h` and post-multiplying `z`.
pub(super) fn sweep(
    h: &mut [f64],
    z: &mut [f64],
    n: usize,
    ktop: usize,
    kbot: usize,
    shifts: &[ShiftPair],
) {
    // compiled again for the processor's vector instructions, as `francis::schur_range`
    pulp::Arch::new().dispatch(Sweep {
        h,
        z,
        n,
        ktop,
        kbot,
        shifts,
    })
}

/// [`sweep`]'s arguments, for `pulp`'s dispatch.
struct Sweep<'a> {
    h: &'a mut [f64],
    z: &'a mut [f64],
    n: usize,
    ktop: usize,
    kbot: usize,
    shifts: &'a [ShiftPair],
}

impl pulp::WithSimd for Sweep<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        chase(self.h, self.z, self.n, self.ktop, self.kbot, self.shifts)
    }
}

/// The body of [`sweep`].
#[inline(always)]
fn chase(h: &mut [f64], z: &mut [f64], n: usize, ktop: usize, kbot: usize, shifts: &[ShiftPair]) {
    debug_assert!(kbot >= ktop + 2 && !shifts.is_empty());
    let nb = shifts.len();
    // next step of each bulge: NOT_STARTED, a row index, or DONE
    let mut pos = vec![NOT_STARTED; nb];
    let rounds = (SPACING * nb / 4).max(16);
    let mut tmp = Mat::<f64>::zeros(0, 0);
    while pos[nb - 1] != DONE {
        // the window of this pass: from the trailing bulge (ktop while one is waiting to
        // start) to `rounds` steps past the leading one
        let waiting = pos.contains(&NOT_STARTED);
        let trailing = pos
            .iter()
            .copied()
            .filter(|&k| k != DONE)
            .min()
            .unwrap_or(ktop);
        let leading = pos
            .iter()
            .copied()
            .filter(|&k| k != DONE && k != NOT_STARTED)
            .max()
            .unwrap_or(ktop);
        let p = if waiting {
            ktop
        } else {
            trailing.saturating_sub(1).max(ktop)
        };
        let q = (leading + rounds + 3).min(kbot) + 1;
        let w = q - p;
        let mut u = Accumulated::identity(w);
        loop {
            let mut moved = false;
            for b in 0..nb {
                let k = match pos[b] {
                    DONE => continue,
                    NOT_STARTED => ktop,
                    k => k,
                };
                // the bulge ahead must stay SPACING steps ahead
                if b > 0
                    && pos[b - 1] != DONE
                    && (pos[b - 1] == NOT_STARTED || pos[b - 1] < k + SPACING)
                {
                    continue;
                }
                // every row and column the step touches must lie in the window
                if (k + 3).min(kbot) >= q {
                    continue;
                }
                step(h, n, ktop, kbot, p, q, k, shifts[b], &mut u);
                pos[b] = if k + 1 == kbot { DONE } else { k + 1 };
                moved = true;
            }
            if !moved {
                break;
            }
        }
        apply_far(
            h,
            z,
            n,
            p,
            q,
            MatRef::from_column_major_slice(&u.u, w, w),
            &mut tmp,
        );
    }
}

/// `sweep`'s marks for a bulge not yet introduced and one that has left the block.
const NOT_STARTED: usize = usize::MAX - 1;
const DONE: usize = usize::MAX;

/// One step of a bulge at step `k`: the reflector acting on rows and columns `k..k+nr`,
/// applied inside the window `p..q` and accumulated into `u`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn step(
    h: &mut [f64],
    n: usize,
    ktop: usize,
    kbot: usize,
    p: usize,
    q: usize,
    k: usize,
    shift: ShiftPair,
    u: &mut Accumulated,
) {
    let nr = 3.min(kbot - k + 1);
    let mut v = [0.0_f64; 3];
    if k == ktop {
        v = bulge_vector(h, n, k, shift);
        if nr < 3 {
            v[2] = 0.0;
        }
    } else {
        for (r, x) in v.iter_mut().enumerate().take(nr) {
            *x = h[(k + r) + (k - 1) * n];
        }
    }
    let (beta, t1) = reflector(v[0], &mut v[1..nr]);
    if k > ktop {
        h[k + (k - 1) * n] = beta;
        h[(k + 1) + (k - 1) * n] = 0.0;
        if nr == 3 {
            h[(k + 2) + (k - 1) * n] = 0.0;
        }
    }
    if t1 == 0.0 {
        return;
    }
    let v2 = v[1];
    let v3 = if nr == 3 { v[2] } else { 0.0 };
    let (t2, t3) = (t1 * v2, t1 * v3);
    // left: rows k..k+nr, columns k..q
    for j in k..q {
        let col = &mut h[k + j * n..k + j * n + nr];
        let sum = col[0] + v2 * col[1] + if nr == 3 { v3 * col[2] } else { 0.0 };
        col[0] -= sum * t1;
        col[1] -= sum * t2;
        if nr == 3 {
            col[2] -= sum * t3;
        }
    }
    // right: columns k..k+nr, rows p..min(k+4, kbot+1)
    let rows = (k + 4).min(kbot + 1);
    right(h, n, k, p, rows, nr, v2, v3, t1);
    // accumulate: U <- U P on columns k-p..
    u.apply(k - p, nr, v2, v3, t1);
}

/// The product `U` of a pass's reflectors (`w x w`, column-major), with the range of rows
/// `lo[j]..hi[j]` outside which column `j` is still zero: a reflector only touches the
/// union of its columns' ranges (about half of `U` is zero in a pass).
struct Accumulated {
    u: Vec<f64>,
    w: usize,
    lo: Vec<usize>,
    hi: Vec<usize>,
}

impl Accumulated {
    fn identity(w: usize) -> Self {
        let mut u = vec![0.0; w * w];
        for i in 0..w {
            u[i + i * w] = 1.0;
        }
        Self {
            u,
            w,
            lo: (0..w).collect(),
            hi: (1..=w).collect(),
        }
    }

    /// `U[:, c..c+nr] <- U[:, c..c+nr] P`.
    #[inline(always)]
    fn apply(&mut self, c: usize, nr: usize, v2: f64, v3: f64, t1: f64) {
        let r0 = self.lo[c..c + nr].iter().copied().min().unwrap_or(0);
        let r1 = self.hi[c..c + nr].iter().copied().max().unwrap_or(self.w);
        right(&mut self.u, self.w, c, r0, r1, nr, v2, v3, t1);
        self.lo[c..c + nr].fill(r0);
        self.hi[c..c + nr].fill(r1);
    }
}

/// `H[p..rows, k..k+nr] <- H[p..rows, k..k+nr] P`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn right(
    h: &mut [f64],
    n: usize,
    k: usize,
    p: usize,
    rows: usize,
    nr: usize,
    v2: f64,
    v3: f64,
    t1: f64,
) {
    let (t2, t3) = (t1 * v2, t1 * v3);
    let (c0, rest) = h[k * n..(k + nr) * n].split_at_mut(n);
    let (c1, c2) = rest.split_at_mut(n);
    if nr == 3 {
        for ((a, b), c) in c0[p..rows]
            .iter_mut()
            .zip(&mut c1[p..rows])
            .zip(&mut c2[p..rows])
        {
            let sum = *a + v2 * *b + v3 * *c;
            *a -= sum * t1;
            *b -= sum * t2;
            *c -= sum * t3;
        }
    } else {
        for (a, b) in c0[p..rows].iter_mut().zip(&mut c1[p..rows]) {
            let sum = *a + v2 * *b;
            *a -= sum * t1;
            *b -= sum * t2;
        }
    }
}
