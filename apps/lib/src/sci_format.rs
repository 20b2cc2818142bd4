//! Fast exponent-form number formatting for the trace CSV: ten significant digits, byte for
//! byte what `format!("{v:.9e}")` writes, at about a third of its cost.
//!
//! A trace of a long run holds tens of millions of numbers, and the standard formatter's
//! exact decimal expansion (Grisu with a Dragon fallback) was a quarter of a simulation's
//! time. Here `|v| 10^(9-e)` is formed in floating point (one rounding where the power of
//! ten is exact, a few ulps beyond), and its nearest integer is taken when it lies more than
//! `1e-3` from a rounding boundary, far beyond that error; every other value (a near-tie,
//! zero, a subnormal, a huge or non-finite value) goes to the standard formatter. The
//! integration test `sci_format` compares the two on millions of values.
//!
//! ```
//! let mut out = Vec::new();
//! geso::sci_format::push_sci9(&mut out, -4.405871732e-2);
//! assert_eq!(out, b"-4.405871732e-2");
//! ```

/// The powers of ten that are exact in `f64`.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Appends `v` formatted as `format!("{v:.9e}")` does.
pub fn push_sci9(out: &mut Vec<u8>, v: f64) {
    if !fast(out, v) {
        use std::io::Write;
        write!(out, "{v:.9e}").expect("writing to a Vec cannot fail");
    }
}

/// `a 10^p`, exactly rounded where `10^|p|` is exact.
fn scaled(a: f64, p: i32) -> f64 {
    match p {
        0..=22 => a * POW10[p as usize],
        -22..=-1 => a / POW10[(-p) as usize],
        _ => a * 10f64.powi(p),
    }
}

/// The fast path; `false` (nothing written) where it cannot be sure of the digits.
fn fast(out: &mut Vec<u8>, v: f64) -> bool {
    let a = v.abs();
    if !(1e-280..=1e280).contains(&a) {
        return false;
    }
    // floor(log10 a) is floor(b log10 2) or one more, b the binary exponent
    let b = ((a.to_bits() >> 52) & 0x7ff) as i32 - 1023;
    let mut e = (b * 78_913) >> 18;
    let mut x = scaled(a, 9 - e);
    if x >= 1e10 {
        e += 1;
        x = scaled(a, 9 - e);
    }
    if !(1e9..1e10).contains(&x) || ((x - x.floor()) - 0.5).abs() < 1e-3 {
        return false;
    }
    let mut digits = x.round() as u64;
    if digits == 10_000_000_000 {
        digits = 1_000_000_000;
        e += 1;
    }
    if v < 0.0 {
        out.push(b'-');
    }
    let mut text = [0u8; 10];
    for slot in text.iter_mut().rev() {
        *slot = b'0' + (digits % 10) as u8;
        digits /= 10;
    }
    out.push(text[0]);
    out.push(b'.');
    out.extend_from_slice(&text[1..]);
    out.push(b'e');
    if e < 0 {
        out.push(b'-');
    }
    let mut exp = [0u8; 3];
    let mut n = e.unsigned_abs();
    let mut len = 0;
    loop {
        exp[len] = b'0' + (n % 10) as u8;
        n /= 10;
        len += 1;
        if n == 0 {
            break;
        }
    }
    out.extend(exp[..len].iter().rev());
    true
}
