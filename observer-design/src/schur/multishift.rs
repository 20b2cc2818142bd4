//! The multishift QR algorithm with aggressive early deflation (LAPACK `dlaqr0`): each
//! iteration runs [`aed::deflate`] on a trailing window, and unless that deflated enough
//! (more than [`NIBBLE`] percent of the window), a [`sweep::sweep`] with the window's
//! undeflated eigenvalues as shifts. Active blocks smaller than [`NMIN`] go to the
//! double-shift iteration of `francis`.
//!
//! The shift count and window size follow LAPACK's `iparmq`: at n = 400, 44 shifts (22
//! bulges) and a 44-row window.

use super::aed;
use super::francis::{schur_range, standardize_2x2, NoConvergence};
use super::sweep::{sweep, ShiftPair};
use super::window::{copy_block, eigenvalues};

/// Below this size (of the matrix, or of an active block) the double-shift iteration is
/// used (LAPACK's value; measured here with the vector kernels: n = 60 0.9 ms either way,
/// n = 100 2.7 ms double-shift against 2.1 ms multishift, n = 150 8.6 against 4.8).
pub(super) const NMIN: usize = 75;
/// A sweep is skipped when the deflation window deflated more than this percentage.
const NIBBLE: usize = 14;
/// Iterations without deflation after which the window grows.
const KEXNW: usize = 5;
/// Iterations without deflation after which exceptional shifts are used.
const KEXSH: usize = 6;

/// Number of simultaneous shifts for an active block of `nh` rows (`iparmq`, `ISPEC = 15`).
fn shift_count(nh: usize) -> usize {
    let ns = if nh >= 590 {
        64
    } else if nh >= 150 {
        let log2 = (nh as f64).log2().round() as usize;
        10.max(nh / log2)
    } else if nh >= 60 {
        10
    } else if nh >= 30 {
        4
    } else {
        2
    };
    let ns = if nh >= 3000 { 128 } else { ns };
    (ns - ns % 2).max(2)
}

/// Deflation window for an active block of `nh` rows (`iparmq`, `ISPEC = 13`).
fn window_size(nh: usize) -> usize {
    let ns = shift_count(nh);
    if nh <= 500 {
        ns
    } else {
        3 * ns / 2
    }
}

/// Reduces the upper Hessenberg `h` (`n x n`, column-major) to real Schur form and
/// post-multiplies `z` by the transformations.
pub(super) fn schur_in_place(h: &mut [f64], z: &mut [f64], n: usize) -> Result<(), NoConvergence> {
    if n == 0 {
        return Ok(());
    }
    for j in 0..n {
        for i in j + 2..n {
            h[i + j * n] = 0.0;
        }
    }
    if n < NMIN {
        return schur_range(h, z, n, 0, n - 1);
    }
    let ulp = f64::EPSILON;
    let smlnum = f64::MIN_POSITIVE * (n as f64 / ulp);
    let nwmax = ((n - 1) / 3).max(2);
    let nsmax = {
        let s = ((n - 3) / 6).max(2);
        s - s % 2
    };
    let nwr = window_size(n).clamp(2, nwmax);
    let nsr = {
        let s = shift_count(n).min(nsmax).min(n - 1).max(2);
        s - s % 2
    };
    let itmax = 30 * n.max(10);
    let mut ndfl = 1usize;
    let mut nw = nwr;
    let mut kbot = n as isize - 1;
    let mut its = 0usize;
    while kbot >= 0 {
        its += 1;
        if its > itmax {
            return Err(NoConvergence);
        }
        let kb = kbot as usize;
        let ktop = split(h, n, kb, smlnum, ulp);
        let nh = kb - ktop + 1;
        if nh < NMIN {
            super::window::schur_block(h, z, n, ktop, kb)?;
            kbot = ktop as isize - 1;
            ndfl = 1;
            continue;
        }
        // the window: larger after KEXNW iterations without deflation
        let nwupbd = nh.min(nwmax);
        nw = if ndfl < KEXNW {
            nwupbd.min(nwr)
        } else {
            nwupbd.min(2 * nw)
        };
        if nw < nwmax {
            if nw + 1 >= nh {
                nw = nh;
            } else {
                let kwtop = kb + 1 - nw;
                if kwtop >= 2
                    && h[kwtop + (kwtop - 1) * n].abs() > h[(kwtop - 1) + (kwtop - 2) * n].abs()
                {
                    nw += 1;
                }
            }
        }
        let found = aed::deflate(h, z, n, ktop, kb, nw);
        let ld = found.deflated;
        if ld >= nh {
            kbot = ktop as isize - 1;
            ndfl = 1;
            continue;
        }
        let kb = kb - ld;
        kbot = kb as isize;
        let sweep_needed = ld == 0 || (100 * ld <= nw * NIBBLE && kb + 1 - ktop > NMIN.min(nwmax));
        if sweep_needed && kb >= ktop + 2 {
            let ns = nsr.min((kb - ktop).max(2));
            let ns = (ns - ns % 2).max(2);
            let pairs = if ndfl % KEXSH == 0 {
                exceptional_shifts(h, n, ktop, kb, ns)
            } else {
                let mut shifts = found.shifts;
                if shifts.len() <= ns / 2 {
                    shifts = trailing_eigenvalues(h, n, ktop, kb, ns);
                }
                pair_up(&shifts, ns, h[kb + kb * n])
            };
            if !pairs.is_empty() {
                sweep(h, z, n, ktop, kb, &pairs);
            }
        }
        ndfl = if ld > 0 { 1 } else { ndfl + 1 };
    }
    Ok(())
}

/// Sets negligible subdiagonal entries of rows `..=kbot` to zero (the Ahues-Tisseur test
/// of `francis`) and returns the first row of the active block ending at `kbot`.
fn split(h: &mut [f64], n: usize, kbot: usize, smlnum: f64, ulp: f64) -> usize {
    let mut k = kbot;
    while k > 0 {
        let sub = h[k + (k - 1) * n].abs();
        if sub == 0.0 {
            return k;
        }
        let hkk = h[k + k * n].abs();
        let hk1 = h[(k - 1) + (k - 1) * n].abs();
        let mut tst = hk1 + hkk;
        if tst == 0.0 {
            if k >= 2 {
                tst += h[(k - 1) + (k - 2) * n].abs();
            }
            if k + 1 < n {
                tst += h[(k + 1) + k * n].abs();
            }
        }
        let negligible = sub <= smlnum || {
            sub <= ulp * tst && {
                let up = h[(k - 1) + k * n].abs();
                let (ab, ba) = (sub.max(up), sub.min(up));
                let diff = (h[(k - 1) + (k - 1) * n] - h[k + k * n]).abs();
                let (aa, bb) = (hkk.max(diff), hkk.min(diff));
                let s = aa + ab;
                ba * (ab / s) <= smlnum.max(ulp * (bb * (aa / s)))
            }
        };
        if negligible {
            h[k + (k - 1) * n] = 0.0;
            return k;
        }
        k -= 1;
    }
    0
}

/// The eigenvalues of a 2x2 block in `standardize_2x2`'s output form.
fn pair_eigenvalues(a: f64, b: f64, c: f64, d: f64) -> [(f64, f64); 2] {
    let (a, b, c, d, _, _) = standardize_2x2(a, b, c, d);
    if c == 0.0 {
        [(a, 0.0), (d, 0.0)]
    } else {
        let im = b.abs().sqrt() * c.abs().sqrt();
        [(a, im), (a, -im)]
    }
}

/// `dlaqr0`'s exceptional shifts, from the trailing subdiagonal entries.
fn exceptional_shifts(h: &[f64], n: usize, ktop: usize, kbot: usize, ns: usize) -> Vec<ShiftPair> {
    let at = |i: usize, j: usize| h[i + j * n];
    let ks = kbot + 1 - ns.min(kbot + 1 - ktop);
    let mut pairs = Vec::new();
    let mut i = kbot;
    while i >= (ks + 1).max(ktop + 2) {
        let ss = at(i, i - 1).abs() + at(i - 1, i - 2).abs();
        let aa = 0.75 * ss + at(i, i);
        let [e1, e2] = pair_eigenvalues(aa, ss, -0.4375 * ss, aa);
        pairs.push((e1.0, e1.1, e2.0, e2.1));
        if i < 2 {
            break;
        }
        i -= 2;
    }
    if pairs.is_empty() {
        let d = at(kbot, kbot);
        pairs.push((d, 0.0, d, 0.0));
    }
    pairs
}

/// The eigenvalues of the trailing `ns x ns` block, as shifts (a copy is reduced).
fn trailing_eigenvalues(
    h: &[f64],
    n: usize,
    ktop: usize,
    kbot: usize,
    ns: usize,
) -> Vec<(f64, f64)> {
    let ns = ns.min(kbot + 1 - ktop);
    let ks = kbot + 1 - ns;
    let (mut t, mut v) = copy_block(h, n, ks, ns);
    if schur_range(&mut t, &mut v, ns, 0, ns - 1).is_err() {
        let [e1, e2] = pair_eigenvalues(
            h[(kbot - 1) + (kbot - 1) * n],
            h[(kbot - 1) + kbot * n],
            h[kbot + (kbot - 1) * n],
            h[kbot + kbot * n],
        );
        return vec![e1, e2];
    }
    eigenvalues(&t, ns, ns)
}

/// Up to `ns / 2` shift pairs from the bottom of `shifts` (conjugate pairs kept together,
/// real shifts paired); two real shifts alone become the one closer to `hkk`, twice.
fn pair_up(shifts: &[(f64, f64)], ns: usize, hkk: f64) -> Vec<ShiftPair> {
    let mut complex = Vec::new();
    let mut real = Vec::new();
    let mut i = shifts.len();
    while i > 0 && complex.len() * 2 + real.len() < ns {
        let (re, im) = shifts[i - 1];
        if im != 0.0 && i >= 2 && shifts[i - 2].1 == -im {
            complex.push((re, -im, re, im));
            i -= 2;
        } else if im == 0.0 {
            real.push(re);
            i -= 1;
        } else {
            i -= 1;
        }
    }
    if real.len() % 2 == 1 {
        real.pop();
    }
    if complex.is_empty() && real.len() == 2 {
        let r = if (real[0] - hkk).abs() < (real[1] - hkk).abs() {
            real[0]
        } else {
            real[1]
        };
        return vec![(r, 0.0, r, 0.0)];
    }
    let mut pairs: Vec<ShiftPair> = complex;
    pairs.extend(real.chunks(2).map(|r| (r[0], 0.0, r[1], 0.0)));
    pairs
}
