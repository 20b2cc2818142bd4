//! A certified upper bound of `int_0^1 |p(s)| ds` for a polynomial `p`.
//!
//! The interval is cut recursively. On a piece `[c - h, c + h]` the polynomial is re-expanded
//! as `q(u) = p(c + h u) = sum_i e_i u^i`, `u` in `[-1, 1]`, and one of three things holds:
//!
//! - `|e_0| > sum_(i >= 1) |e_i|`: `q` keeps its sign, and `int |q| = |int q|` exactly;
//! - `|e_1| > sum_(i >= 2) i |e_i|`: `q` is monotone, so it has at most one root; the root is
//!   bracketed by bisection to a width `w` and the two sign-definite parts are integrated
//!   exactly. Whatever point of the bracket is used, the result is at most the true value
//!   (a piece holding a sign change integrates to less than its `|q|`) and falls short of it
//!   by at most `2 int_r^(r*) |q| <= (sum_i i |e_i|) w^2`, which is added;
//! - otherwise the piece is halved, down to a depth of [`DEPTH`] or [`NODES`] pieces in all;
//!   a piece left over gets the bound `int |q| <= sum_i |e_i| int |u|^i = sum_i 2 |e_i| /
//!   (i + 1)`.
//!
//! So the result is never below the true integral (up to the rounding of the sums, a few
//! units of the last place per piece), and exceeds it only by the last two terms, which are
//! negligible unless a piece is left over (a double root, where `q` is itself tiny). The
//! tests hold the margins `MARGIN` against the rounding of the re-expansion.
//!
//! ```
//! use observer_design::l1::abs_poly_integral;
//! // |s - 1/3| over [0, 1]: 1/18 + 2/9 = 5/18
//! let v = abs_poly_integral(&[-1.0 / 3.0, 1.0]);
//! assert!(v >= 5.0 / 18.0 * (1.0 - 1e-15) && v <= 5.0 / 18.0 * (1.0 + 1e-14));
//! ```

/// Deepest halving: pieces of `2^-DEPTH`.
const DEPTH: u32 = 40;
/// The most pieces looked at for one polynomial.
const NODES: usize = 4000;
/// Relative margin of the sign and monotonicity tests over the rounding of the
/// re-expansion (degree 18, shifts of 1/2: a few hundred units of the last place).
const MARGIN: f64 = 1e-13;
/// The most coefficients handled (the callers' series have 19).
const MAX_TERMS: usize = 32;

/// Upper bound of `int_0^1 |p(s)| ds`, `p(s) = sum_i coef[i] s^i` (see the module docs).
///
/// # Panics
///
/// If `coef` holds more than 32 coefficients.
pub fn abs_poly_integral(coef: &[f64]) -> f64 {
    assert!(coef.len() <= MAX_TERMS, "at most {MAX_TERMS} coefficients");
    // Fast path: |c_0| >= sum_{i>0} |c_i| means no sign change in [0, 1] (at most a root at
    // s = 1), so |p| = sign(c_0) p; this includes p = 0.
    let tail: f64 = coef.iter().skip(1).map(|c| c.abs()).sum();
    if coef.first().is_some_and(|c0| c0.abs() >= tail) {
        let int: f64 = coef
            .iter()
            .enumerate()
            .map(|(i, c)| c / (i + 1) as f64)
            .sum();
        return int.abs();
    }
    let k = coef.len();
    // the piece [0, 1] as q(u) = p(1/2 + u/2)
    let mut root = [0.0; MAX_TERMS];
    root[..k].copy_from_slice(coef);
    shift_and_halve(&mut root[..k], 0.5);
    let mut stack: Vec<([f64; MAX_TERMS], f64, u32)> = vec![(root, 0.5, 0)];
    let mut total = 0.0;
    let mut nodes = 0;
    while let Some((e, h, depth)) = stack.pop() {
        nodes += 1;
        let e = &e[..k];
        if let Some(v) = definite_or_monotone(e) {
            total += h * v;
        } else if depth < DEPTH && nodes + stack.len() < NODES {
            for sign in [-1.0, 1.0] {
                let mut child = [0.0; MAX_TERMS];
                child[..k].copy_from_slice(e);
                shift_and_halve(&mut child[..k], 0.5 * sign);
                stack.push((child, 0.5 * h, depth + 1));
            }
        } else {
            total += h * e
                .iter()
                .enumerate()
                .map(|(i, c)| 2.0 * c.abs() / (i + 1) as f64)
                .sum::<f64>();
        }
    }
    total
}

/// Replaces `q(u)` by `q(a + u/2)` (`a = +-1/2`: the left or right half of `[-1, 1]`, or
/// `[0, 1]` from a polynomial on it when `a = 1/2`), by synthetic division (Taylor shift)
/// and scaling.
fn shift_and_halve(e: &mut [f64], a: f64) {
    let k = e.len();
    for i in 0..k {
        for j in (i..k - 1).rev() {
            e[j] += a * e[j + 1];
        }
    }
    let mut scale = 1.0;
    for c in e.iter_mut() {
        *c *= scale;
        scale *= 0.5;
    }
}

/// `int_-1^1 |q(u)| du` when `q` is certified sign-definite or monotone on `[-1, 1]` (the
/// latter with the root's bracket added as the module docs say), else `None`.
fn definite_or_monotone(e: &[f64]) -> Option<f64> {
    let anti = |u: f64| {
        e.iter()
            .enumerate()
            .rev()
            .fold(0.0, |acc, (i, c)| acc * u + c / (i + 1) as f64)
            * u
    };
    let s1: f64 = e.iter().skip(1).map(|c| c.abs()).sum();
    let e0 = e.first().copied().unwrap_or(0.0);
    if e0.abs() - s1 > MARGIN * (e0.abs() + s1) || s1 == 0.0 {
        return Some((anti(1.0) - anti(-1.0)).abs());
    }
    let e1 = e.get(1).copied().unwrap_or(0.0);
    let d: f64 = e
        .iter()
        .enumerate()
        .skip(2)
        .map(|(i, c)| i as f64 * c.abs())
        .sum();
    if e1.abs() - d <= MARGIN * (e1.abs() + d) {
        return None;
    }
    let eval = |u: f64| e.iter().rev().fold(0.0, |acc, c| acc * u + c);
    let (left, right) = (eval(-1.0), eval(1.0));
    if left == 0.0 || right == 0.0 || (left > 0.0) == (right > 0.0) {
        // monotone without a sign change inside
        return Some((anti(1.0) - anti(-1.0)).abs());
    }
    let (mut lo, mut hi) = (-1.0_f64, 1.0_f64);
    let neg_lo = left < 0.0;
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if (eval(mid) < 0.0) == neg_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let r = 0.5 * (lo + hi);
    let slope = e1.abs() + d;
    let w = hi - lo;
    Some((anti(r) - anti(-1.0)).abs() + (anti(1.0) - anti(r)).abs() + slope * w * w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Against closed forms: lines and parabolas through roots, a double root, a polynomial
    /// with many roots in [0, 1] (a Chebyshev polynomial, whose `|T_n|` integral over
    /// `[-1, 1]` is known), never below and within 1e-13.
    #[test]
    fn never_below_closed_forms() {
        // `below`: the exact value's own rounding
        let check_with = |coef: &[f64], exact: f64, below: f64, tol: f64| {
            let v = abs_poly_integral(coef);
            assert!(v >= exact * (1.0 - below), "{coef:?}: {v} below {exact}");
            assert!(v <= exact * (1.0 + tol), "{coef:?}: {v} above {exact}");
        };
        let check = |coef: &[f64], exact: f64, tol: f64| check_with(coef, exact, 1e-15, tol);
        check(&[-1.0, 2.0], 0.5, 1e-14);
        let parabola = (0.125 - 1.0 / 24.0) + ((1.0 / 3.0 - 0.25) - (1.0 / 24.0 - 0.125));
        check(&[-0.25, 0.0, 1.0], parabola, 1e-14);
        // (s - 1/2)^2 has a double root: int = 1/12, the only case with a leftover piece
        check(&[0.25, -1.0, 1.0], 1.0 / 12.0, 1e-9);
        // T_n(2s - 1) on [0, 1], n roots inside: integrated between its known roots
        for n in [5usize, 9, 12] {
            let coef = chebyshev_on_unit(n);
            let roots: Vec<f64> = (0..n)
                .map(|k| {
                    let x = ((2 * k + 1) as f64 * std::f64::consts::PI / (2 * n) as f64).cos();
                    0.5 * (x + 1.0)
                })
                .rev()
                .collect();
            let anti = |s: f64| {
                coef.iter()
                    .enumerate()
                    .rev()
                    .fold(0.0, |acc, (i, c)| acc * s + c / (i + 1) as f64)
                    * s
            };
            let mut cuts = vec![0.0];
            cuts.extend(roots);
            cuts.push(1.0);
            let exact: f64 = cuts
                .windows(2)
                .map(|w| (anti(w[1]) - anti(w[0])).abs())
                .sum();
            // the monomial coefficients of T_12(2s-1) reach 1e7: the exact value carries
            // that cancellation too (1e7 eps)
            check_with(&coef, exact, 1e-8, 1e-8);
        }
    }

    /// A polynomial that dips below zero between grid points of width 1/32 (a narrow lobe
    /// the former grid could step over): the lobe is counted.
    #[test]
    fn a_narrow_lobe_is_counted() {
        // p(s) = (s - a)(s - b) + tiny with a, b 1e-3 apart: the negative lobe has area
        // (b - a)^3 / 6
        let (a, b) = (0.5001, 0.5011);
        let coef = [a * b, -(a + b), 1.0];
        let anti = |s: f64| a * b * s - (a + b) * s * s / 2.0 + s * s * s / 3.0;
        let exact =
            (anti(a) - anti(0.0)).abs() + (anti(b) - anti(a)).abs() + (anti(1.0) - anti(b)).abs();
        let plain = (anti(1.0) - anti(0.0)).abs();
        let v = abs_poly_integral(&coef);
        assert!(exact > plain * (1.0 + 1e-11), "the lobe matters");
        assert!(
            v >= exact * (1.0 - 1e-15) && v <= exact * (1.0 + 1e-13),
            "{v} vs {exact}"
        );
    }

    fn chebyshev_on_unit(n: usize) -> Vec<f64> {
        // T_0 = 1, T_1 = x, T_(k+1) = 2 x T_k - T_(k-1), with x = 2s - 1
        let mul_x = |p: &[f64]| -> Vec<f64> {
            let mut out = vec![0.0; p.len() + 1];
            for (i, c) in p.iter().enumerate() {
                out[i + 1] += 2.0 * c;
                out[i] -= c;
            }
            out
        };
        let (mut prev, mut cur) = (vec![1.0], vec![-1.0, 2.0]);
        for _ in 1..n {
            let mut next = mul_x(&cur);
            next.iter_mut().for_each(|c| *c *= 2.0);
            for (i, c) in prev.iter().enumerate() {
                next[i] -= c;
            }
            prev = cur;
            cur = next;
        }
        cur
    }
}
