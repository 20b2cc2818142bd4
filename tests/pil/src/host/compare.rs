//! The comparisons of the PIL check: a target's output against the host's, byte for byte,
//! and the host's against the runtime observer of `observer-design` (`f64`: relative
//! agreement; `f32`: the first-order rounding bound of `codegen::rounding`).

use super::record::{Record, Sample};
use codegen::coefficients::{coefficients, Float};
use codegen::rounding::{rounding_bound, Magnitudes};
use observer_design::Design;

/// A block of values in a record: its name, the width of a value in bytes, and where the
/// block starts; every block holds the 21 values of a state (axis-major).
pub type Block = (&'static str, usize, usize);

/// The blocks of the Rust firmware's record ([`crate::harness`]).
pub const RUST_RECORD: [Block; 6] = [
    ("generated f64 after correct", 8, 0),
    ("generated f64 after predict", 8, 168),
    ("generated f32 after correct", 4, 336),
    ("generated f32 after predict", 4, 420),
    ("SMatrix f64 after predict", 8, 504),
    ("SMatrix f32 after predict", 4, 672),
];

/// The record of the C harness: the generated `f64` and `f32` blocks of [`RUST_RECORD`].
pub const C_RECORD_BYTES: usize = 504;

fn value(bytes: &[u8], width: usize) -> (f64, i64) {
    match width {
        8 => {
            let v = f64::from_le_bytes(bytes.try_into().expect("8 bytes"));
            (v, v.to_bits() as i64)
        }
        _ => {
            let v = f32::from_le_bytes(bytes.try_into().expect("4 bytes"));
            (v as f64, v.to_bits() as i32 as i64)
        }
    }
}

/// `None` if `got` equals `expected` byte for byte; otherwise where they first differ: the
/// sample, the block, the axis and state, both values and their distance in ulps. Records
/// are `record` bytes long and compared over their first `record` bytes of each
/// `expected_record` bytes of `expected` (the C record is a prefix of the Rust one).
pub fn first_difference(
    expected: &[u8],
    expected_record: usize,
    got: &[u8],
    record: usize,
) -> Option<String> {
    let (n_exp, n_got) = (expected.len() / expected_record, got.len() / record);
    if n_exp != n_got || got.len() % record != 0 {
        return Some(format!(
            "{n_got} records ({} bytes) where the host wrote {n_exp}",
            got.len()
        ));
    }
    for k in 0..n_exp {
        let e = &expected[k * expected_record..k * expected_record + record];
        let g = &got[k * record..(k + 1) * record];
        if e == g {
            continue;
        }
        for &(name, width, start) in RUST_RECORD.iter().filter(|b| b.2 < record) {
            for idx in 0..21 {
                let at = start + width * idx;
                let (ev, eb) = value(&e[at..at + width], width);
                let (gv, gb) = value(&g[at..at + width], width);
                if eb != gb {
                    return Some(format!(
                        "sample {k}, {name}, axis {} state {}: host {ev:e}, target {gv:e} ({} ulps apart)",
                        idx / 7,
                        idx % 7,
                        (eb - gb).unsigned_abs()
                    ));
                }
            }
        }
        return Some(format!("sample {k}: the records differ"));
    }
    None
}

/// How the host's output agrees with the runtime observer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agreement {
    /// largest `|x_generated - x_runtime| / max_k |x_runtime|` of the `f64` states, over
    /// components (both after correct and after predict)
    pub f64_relative: f64,
    /// the same for the `SMatrix` `f64` observer
    pub smatrix_f64_relative: f64,
    /// largest ratio of the `f32` error (scaled state after predict) to the bound of
    /// `codegen::rounding` for the run's magnitudes
    pub f32_bound_ratio: f64,
    /// the same for the `SMatrix` `f32` observer, measured against the same bound
    pub smatrix_f32_bound_ratio: f64,
}

/// Runs the runtime observer of `design` over `samples` beside `records` and measures the
/// agreement; an error names the first `f32` component outside its bound.
pub fn against_runtime(
    design: &Design,
    samples: &[Sample],
    records: &[Record],
) -> Result<Agreement, String> {
    if samples.len() != records.len() {
        return Err(format!(
            "{} records for {} samples",
            records.len(),
            samples.len()
        ));
    }
    let c = coefficients(design, Float::F32).map_err(|e| e.to_string())?;
    let bound = rounding_bound(&c).map_err(|e| e.to_string())?;
    let mut runtime = design.observer().map_err(|e| e.to_string())?;
    let n = 7;
    let mut mags: Vec<Magnitudes> = (0..3)
        .map(|_| Magnitudes {
            y: 0.0,
            e: 0.0,
            z: vec![0.0; n],
            u: 0.0,
        })
        .collect();
    let zero = || [[0.0_f64; 7]; 3];
    let (mut size, mut d64, mut ds64, mut e32, mut es32) = (zero(), zero(), zero(), zero(), zero());
    for (s, r) in samples.iter().zip(records) {
        for a in 0..3 {
            let m = &mut mags[a];
            m.y = m.y.max(s.y[a].abs());
            m.e = m.e.max((s.y[a] - runtime.state()[a * n]).abs());
            m.u = m.u.max(s.u[a].abs());
            for j in 0..n {
                m.z[j] = m.z[j].max((c.scale(j) * runtime.state()[a * n + j]).abs());
            }
        }
        runtime.correct(&s.y).map_err(|e| e.to_string())?;
        for a in 0..3 {
            for i in 0..n {
                let x = runtime.state()[a * n + i];
                size[a][i] = size[a][i].max(x.abs());
                d64[a][i] = d64[a][i].max((r.f64_corrected[a][i] - x).abs());
            }
        }
        runtime.predict(&s.u).map_err(|e| e.to_string())?;
        for a in 0..3 {
            for i in 0..n {
                let x = runtime.state()[a * n + i];
                let z = c.scale(i) * x;
                size[a][i] = size[a][i].max(x.abs());
                d64[a][i] = d64[a][i].max((r.f64_predicted[a][i] - x).abs());
                ds64[a][i] = ds64[a][i].max((r.smatrix_f64[a][i] - x).abs());
                e32[a][i] = e32[a][i].max((r.f32_predicted[a][i] as f64 - z).abs());
                es32[a][i] = es32[a][i].max((r.smatrix_f32[a][i] as f64 - z).abs());
            }
        }
    }
    let mut agreement = Agreement {
        f64_relative: 0.0,
        smatrix_f64_relative: 0.0,
        f32_bound_ratio: 0.0,
        smatrix_f32_bound_ratio: 0.0,
    };
    for a in 0..3 {
        // the f64 reference's own rounding is ~1e-9 of the f32 bound and not counted
        let b = bound.bound(a, &mags[a]);
        for i in 0..n {
            let scale = size[a][i].max(f64::MIN_POSITIVE);
            agreement.f64_relative = agreement.f64_relative.max(d64[a][i] / scale);
            agreement.smatrix_f64_relative = agreement.smatrix_f64_relative.max(ds64[a][i] / scale);
            agreement.f32_bound_ratio = agreement.f32_bound_ratio.max(e32[a][i] / b[i]);
            agreement.smatrix_f32_bound_ratio =
                agreement.smatrix_f32_bound_ratio.max(es32[a][i] / b[i]);
            if e32[a][i] > b[i] {
                return Err(format!(
                    "generated f32, axis {a} state {i}: error {:e} exceeds the stated rounding bound {:e}",
                    e32[a][i], b[i]
                ));
            }
        }
    }
    Ok(agreement)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_changed_bit_is_reported_where_it_is() {
        let record = crate::harness::RECORD_BYTES;
        let mut host = vec![0u8; 3 * record];
        for (i, b) in host.iter_mut().enumerate() {
            *b = (i % 251) as u8;
        }
        assert_eq!(first_difference(&host, record, &host, record), None);
        // the lowest mantissa bit of axis 1, state 2 of the f32 state after predict, sample 2
        let mut target = host.clone();
        target[2 * record + 420 + 4 * 9] ^= 1;
        let diff = first_difference(&host, record, &target, record).unwrap();
        assert!(
            diff.starts_with("sample 2, generated f32 after predict, axis 1 state 2:")
                && diff.ends_with("(1 ulps apart)"),
            "{diff}"
        );
        // the C record is a prefix of each Rust record
        let c: Vec<u8> = host
            .chunks(record)
            .flat_map(|r| r[..C_RECORD_BYTES].to_vec())
            .collect();
        assert_eq!(first_difference(&host, record, &c, C_RECORD_BYTES), None);
        let short = &c[..c.len() - C_RECORD_BYTES];
        assert!(first_difference(&host, record, short, C_RECORD_BYTES)
            .unwrap()
            .contains("2 records"));
    }
}
