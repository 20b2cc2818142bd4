//! The trace's fast number formatter against the standard one, byte for byte.

use geso::sci_format::push_sci9;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{Rng, RngExt, SeedableRng};

fn check(v: f64) {
    let mut out = Vec::new();
    push_sci9(&mut out, v);
    assert_eq!(
        String::from_utf8(out).unwrap(),
        format!("{v:.9e}"),
        "bits {:#x}",
        v.to_bits()
    );
}

#[test]
fn fast_formatting_equals_the_standard_formatter() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    // log-uniform over the whole range, both signs
    for _ in 0..1_000_000 {
        let v: f64 = 10f64.powf(rng.random_range(-320.0..308.0))
            * if rng.random::<bool>() { 1.0 } else { -1.0 };
        check(v);
    }
    // every bit pattern (NaN, infinities, subnormals included)
    for _ in 0..1_000_000 {
        check(f64::from_bits(rng.next_u64()));
    }
    // near rounding boundaries: decimal ties and carries
    for _ in 0..200_000 {
        let digits = rng.random_range(1_000_000_000u64..10_000_000_000);
        let e = rng.random_range(-30..30);
        let tie = (digits as f64 + 0.5) * 10f64.powi(e - 9);
        for v in [
            tie,
            tie.next_up(),
            tie.next_down(),
            9.9999999995 * 10f64.powi(e),
        ] {
            check(v);
            check(-v);
        }
    }
    for v in [
        0.0,
        -0.0,
        1.0,
        9.9999999995,
        1e-280,
        1e280,
        f64::MAX,
        f64::MIN_POSITIVE,
    ] {
        check(v);
    }
}
