//! Aggressive early deflation (Braman, Byers and Mathias; LAPACK `dlaqr3`).
//!
//! The trailing `nw x nw` window `W` of the active block is reduced to Schur form
//! `W = V T V^T`. Seen through `V`, the single subdiagonal entry `s` left of the window
//! becomes a spike `s V[0, :]` in the column before it; an eigenvalue of `T` whose spike
//! entry is negligible (below `eps` times its size) is deflated, the others are moved to
//! the top of `T` by swaps. When something deflated, the undeflated part is returned to
//! Hessenberg form and the similarity is applied to the rest of `H` and to `Z` by matrix
//! products. The undeflated eigenvalues are the shifts of the next sweep.

use super::francis::{reflector, schur_range};
use super::swap::move_up;
use super::window::{apply_far, copy_block, eigenvalues, write_block};
use faer::MatRef;

/// What one deflation window found.
pub(super) struct Deflation {
    /// Eigenvalues deflated at the bottom of the active block.
    pub deflated: usize,
    /// The undeflated eigenvalues of the window `(re, im)`, bottom last: shifts.
    pub shifts: Vec<(f64, f64)>,
}

/// Runs aggressive early deflation on the window `kbot + 1 - nw..=kbot` of the active block
/// `ktop..=kbot` of the upper Hessenberg `h` (`n x n`, column-major).
pub(super) fn deflate(
    h: &mut [f64],
    z: &mut [f64],
    n: usize,
    ktop: usize,
    kbot: usize,
    nw: usize,
) -> Deflation {
    let nw = nw.min(kbot - ktop + 1).max(1);
    let kwtop = kbot + 1 - nw;
    let ulp = f64::EPSILON;
    let smlnum = f64::MIN_POSITIVE * (n as f64 / ulp);
    let s = if kwtop == ktop {
        0.0
    } else {
        h[kwtop + (kwtop - 1) * n]
    };
    if nw == 1 {
        let d = h[kwtop + kwtop * n];
        if s.abs() <= smlnum.max(ulp * d.abs()) {
            if kwtop > ktop {
                h[kwtop + (kwtop - 1) * n] = 0.0;
            }
            return Deflation {
                deflated: 1,
                shifts: Vec::new(),
            };
        }
        return Deflation {
            deflated: 0,
            shifts: vec![(d, 0.0)],
        };
    }
    // the window's Schur form T = V^T W V
    let (mut t, mut v) = copy_block(h, n, kwtop, nw);
    if schur_range(&mut t, &mut v, nw, 0, nw - 1).is_err() {
        // a rare failure of the small QR: no deflation, the window's diagonal as shifts
        let shifts = (kwtop..=kbot).map(|i| (h[i + i * n], 0.0)).collect();
        return Deflation {
            deflated: 0,
            shifts,
        };
    }
    // deflation test from the bottom; undeflatable blocks move to the top (position ilst)
    let mut ns = nw;
    let mut ilst = 0usize;
    while ilst < ns {
        let two = ns >= 2 && t[(ns - 1) + (ns - 2) * nw] != 0.0;
        if !two {
            let tv = t[(ns - 1) + (ns - 1) * nw];
            let size = if tv == 0.0 { s.abs() } else { tv.abs() };
            if (s * v[(ns - 1) * nw]).abs() <= smlnum.max(ulp * size) {
                ns -= 1;
            } else {
                move_up(&mut t, &mut v, nw, ns - 1, ilst);
                ilst += 1;
            }
        } else {
            let a = t[(ns - 1) + (ns - 1) * nw].abs();
            let size = a + t[(ns - 1) + (ns - 2) * nw].abs().sqrt()
                * t[(ns - 2) + (ns - 1) * nw].abs().sqrt();
            let size = if size == 0.0 { s.abs() } else { size };
            let spike = (s * v[(ns - 1) * nw])
                .abs()
                .max((s * v[(ns - 2) * nw]).abs());
            if spike <= smlnum.max(ulp * size) {
                ns -= 2;
            } else {
                move_up(&mut t, &mut v, nw, ns - 2, ilst);
                ilst += 2;
            }
        }
    }
    let s = if ns == 0 { 0.0 } else { s };
    let shifts = eigenvalues(&t, nw, ns);
    if ns < nw || s == 0.0 {
        if ns > 1 && s != 0.0 {
            // reflect the spike back to a multiple of e1, then back to Hessenberg form
            let mut x: Vec<f64> = (0..ns).map(|j| v[j * nw]).collect();
            let (_, tau) = reflector(x[0], &mut x[1..]);
            x[0] = 1.0;
            for j in 0..nw {
                for i in j + 2..nw {
                    t[i + j * nw] = 0.0;
                }
            }
            reflect_left(&mut t, nw, 0, 0, nw, &x, tau);
            reflect_right(&mut t, nw, 0, nw, 0, &x, tau);
            reflect_right(&mut v, nw, 0, nw, 0, &x, tau);
            hessenberg_leading(&mut t, &mut v, nw, ns);
        }
        if kwtop > ktop {
            h[kwtop + (kwtop - 1) * n] = s * v[0];
        }
        write_block(h, n, kwtop, &t, nw);
        if kwtop > ktop {
            for i in kwtop + 1..=kbot {
                h[i + (kwtop - 1) * n] = 0.0;
            }
        }
        let vm = MatRef::from_column_major_slice(&v, nw, nw);
        apply_far(h, z, n, kwtop, kbot + 1, vm, &mut faer::Mat::zeros(0, 0));
    }
    Deflation {
        deflated: nw - ns,
        shifts,
    }
}

/// `t[r..r+len, c0..c1] <- (I - tau u u^T) t[..]` (`t` column-major with `m` rows).
fn reflect_left(t: &mut [f64], m: usize, r: usize, c0: usize, c1: usize, u: &[f64], tau: f64) {
    for j in c0..c1 {
        let col = &mut t[r + j * m..r + j * m + u.len()];
        let s = tau * col.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        for (x, ui) in col.iter_mut().zip(u) {
            *x -= s * ui;
        }
    }
}

/// `t[r0..r1, c..c+len] <- t[..] (I - tau u u^T)` (`t` column-major with `m` rows).
fn reflect_right(t: &mut [f64], m: usize, r0: usize, r1: usize, c: usize, u: &[f64], tau: f64) {
    let mut s = vec![0.0; r1 - r0];
    for (d, ui) in u.iter().enumerate() {
        let col = &t[(c + d) * m + r0..(c + d) * m + r1];
        for (acc, x) in s.iter_mut().zip(col) {
            *acc += x * ui;
        }
    }
    for (d, ui) in u.iter().enumerate() {
        let col = &mut t[(c + d) * m + r0..(c + d) * m + r1];
        for (x, acc) in col.iter_mut().zip(&s) {
            *x -= tau * acc * ui;
        }
    }
}

/// Householder reduction of columns `0..ns-2` of `t` (`m x m`) to Hessenberg form, the
/// left reflectors applied to all `m` columns, the right ones to all rows and to `v`.
fn hessenberg_leading(t: &mut [f64], v: &mut [f64], m: usize, ns: usize) {
    for c in 0..ns.saturating_sub(2) {
        let mut x: Vec<f64> = (c + 1..ns).map(|i| t[i + c * m]).collect();
        let (beta, tau) = reflector(x[0], &mut x[1..]);
        x[0] = 1.0;
        t[(c + 1) + c * m] = beta;
        for i in c + 2..ns {
            t[i + c * m] = 0.0;
        }
        if tau == 0.0 {
            continue;
        }
        reflect_left(t, m, c + 1, c + 1, m, &x, tau);
        reflect_right(t, m, 0, m, c + 1, &x, tau);
        reflect_right(v, m, 0, m, c + 1, &x, tau);
    }
}
