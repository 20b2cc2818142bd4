//! The PIL protocol between the host and the firmware, and the loop that runs the observers.
//!
//! **Input** (little-endian), written by the host:
//!
//! 1. [`MAGIC`];
//! 2. the `SMatrix` coefficients in `f64` ([`COEFFICIENTS`] values: `phi`, then per axis the
//!    gains, then per axis `Gamma`), and the same in `f32` in the scaled coordinates of the
//!    `f32` code;
//! 3. per sample `k`: `y[k]` (3 values) and the applied input `u[k]` (3 values) as `f64`,
//!    [`SAMPLE_BYTES`] bytes, until the end of the file.
//!
//! **Output**, per sample ([`RECORD_BYTES`] bytes), each state as its 21 values (axis-major):
//! the generated `f64` state after `correct(y[k])` and after `predict(u[k])`, the same for the
//! generated `f32` observer (fed `y as f32`, `u as f32`), then the `SMatrix` `f64` and `f32`
//! states after `predict`. Every observer starts at zero.
//!
//! A second copy of each observer runs through its one-function step (`correct` and
//! `predict` inlined together, [`crate::generated_f64_step`] and the others); the run stops
//! with [`Error::StepMismatch`] at the first sample where a copy's state differs from the
//! first copy's in any bit.

use crate::smatrix::{Coefficients, SMatrixF32, SMatrixF32Step, SMatrixF64, SMatrixF64Step};
use crate::{PaperF32, PaperF32Step, PaperF64, PaperF64Step};

/// First bytes of an input file.
pub const MAGIC: [u8; 8] = *b"GESOPIL1";
/// Values of one coefficient set: `phi` (7) and per axis the gains and `Gamma` (2 x 3 x 7).
pub const COEFFICIENTS: usize = 7 + 2 * 3 * 7;
/// Bytes of the input header.
pub const HEADER_BYTES: usize = 8 + COEFFICIENTS * (8 + 4);
/// Bytes of one input sample.
pub const SAMPLE_BYTES: usize = 6 * 8;
/// Bytes of one output record.
pub const RECORD_BYTES: usize = 3 * 21 * 8 + 3 * 21 * 4;
/// Samples per read and write.
const CHUNK: usize = 32;

/// What can go wrong in a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Error {
    /// the host refused a read
    Read,
    /// the host refused a write
    Write,
    /// the input does not start with [`MAGIC`] and a complete header
    Header,
    /// the input ends inside a sample
    Truncated {
        /// samples read completely
        samples: u32,
    },
    /// the one-function step and the separate `correct` and `predict` differ
    StepMismatch {
        /// the sample
        sample: u32,
    },
}

impl core::fmt::Display for Error {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Error::Read => write!(f, "reading the input failed"),
            Error::Write => write!(f, "writing the output failed"),
            Error::Header => write!(f, "the input has no complete GESOPIL1 header"),
            Error::Truncated { samples } => {
                write!(f, "the input ends inside sample {samples}")
            }
            Error::StepMismatch { sample } => write!(
                f,
                "sample {sample}: the one-function step differs from correct + predict"
            ),
        }
    }
}

/// Bytes from the host.
pub trait Source {
    /// Fills `buf` as far as the input goes; returns the bytes read, fewer than `buf.len()`
    /// only at the end of the input.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Error>;
}

/// Bytes to the host.
pub trait Sink {
    /// Writes all of `buf`.
    fn write_all(&mut self, buf: &[u8]) -> Result<(), Error>;
}

fn f64_at(b: &[u8], i: usize) -> f64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[8 * i..8 * i + 8]);
    f64::from_le_bytes(w)
}

fn f32_at(b: &[u8], i: usize) -> f32 {
    let mut w = [0u8; 4];
    w.copy_from_slice(&b[4 * i..4 * i + 4]);
    f32::from_le_bytes(w)
}

fn coefficients<T>(get: impl Fn(usize) -> T) -> Coefficients<T> {
    Coefficients {
        phi: core::array::from_fn(&get),
        gains: core::array::from_fn(|a| core::array::from_fn(|i| get(7 + 7 * a + i))),
        gamma: core::array::from_fn(|a| core::array::from_fn(|i| get(28 + 7 * a + i))),
    }
}

/// Appends the 21 values of a state to `out` at `*at`.
fn put<const W: usize, T: Copy>(
    out: &mut [u8],
    at: &mut usize,
    x: &[[T; 7]; 3],
    bytes: impl Fn(T) -> [u8; W],
) {
    for row in x {
        for v in row {
            out[*at..*at + W].copy_from_slice(&bytes(*v));
            *at += W;
        }
    }
}

/// Runs every observer over the input and writes the output (see the module docs); returns
/// the number of samples.
pub fn run(input: &mut impl Source, output: &mut impl Sink) -> Result<u32, Error> {
    let mut header = [0u8; HEADER_BYTES];
    if input.read(&mut header)? != HEADER_BYTES || header[..8] != MAGIC {
        return Err(Error::Header);
    }
    let (c64, c32) = header[8..].split_at(COEFFICIENTS * 8);
    let (k64, k32) = (
        coefficients(|i| f64_at(c64, i)),
        coefficients(|i| f32_at(c32, i)),
    );
    let (mut s64, mut s32) = (SMatrixF64::new(&k64), SMatrixF32::new(&k32));
    let (mut s64_step, mut s32_step) = (SMatrixF64Step::new(&k64), SMatrixF32Step::new(&k32));
    let mut g64 = PaperF64::new([[0.0; 7]; 3]);
    let mut g32 = PaperF32::new([[0.0; 7]; 3]);
    let mut g64_step = PaperF64Step::new([[0.0; 7]; 3]);
    let mut g32_step = PaperF32Step::new([[0.0; 7]; 3]);
    let mut samples = 0u32;
    let mut buf = [0u8; CHUNK * SAMPLE_BYTES];
    let mut out = [0u8; CHUNK * RECORD_BYTES];
    loop {
        let got = input.read(&mut buf)?;
        if got % SAMPLE_BYTES != 0 {
            return Err(Error::Truncated {
                samples: samples + (got / SAMPLE_BYTES) as u32,
            });
        }
        let mut at = 0;
        for s in buf[..got].chunks_exact(SAMPLE_BYTES) {
            let y: [f64; 3] = core::array::from_fn(|a| f64_at(s, a));
            let u: [f64; 3] = core::array::from_fn(|a| f64_at(s, 3 + a));
            crate::generated_f64_correct(&mut g64, &y);
            put(&mut out, &mut at, &g64.x, f64::to_le_bytes);
            crate::generated_f64_predict(&mut g64, &u);
            put(&mut out, &mut at, &g64.x, f64::to_le_bytes);
            let (y32, u32_) = (y.map(|v| v as f32), u.map(|v| v as f32));
            crate::generated_f32_correct(&mut g32, &y32);
            put(&mut out, &mut at, &g32.x, f32::to_le_bytes);
            crate::generated_f32_predict(&mut g32, &u32_);
            put(&mut out, &mut at, &g32.x, f32::to_le_bytes);
            crate::smatrix_f64_correct(&mut s64, &y);
            crate::smatrix_f64_predict(&mut s64, &u);
            put(&mut out, &mut at, &s64.state(), f64::to_le_bytes);
            crate::smatrix_f32_correct(&mut s32, &y32);
            crate::smatrix_f32_predict(&mut s32, &u32_);
            put(&mut out, &mut at, &s32.state(), f32::to_le_bytes);
            crate::generated_f64_step(&mut g64_step, &y, &u);
            crate::generated_f32_step(&mut g32_step, &y32, &u32_);
            crate::smatrix_f64_step(&mut s64_step, &y, &u);
            crate::smatrix_f32_step(&mut s32_step, &y32, &u32_);
            let same64 = |a: &[[f64; 7]; 3], b: &[[f64; 7]; 3]| {
                a.iter()
                    .flatten()
                    .zip(b.iter().flatten())
                    .all(|(p, q)| p.to_bits() == q.to_bits())
            };
            let same32 = |a: &[[f32; 7]; 3], b: &[[f32; 7]; 3]| {
                a.iter()
                    .flatten()
                    .zip(b.iter().flatten())
                    .all(|(p, q)| p.to_bits() == q.to_bits())
            };
            if !(same64(&g64_step.x, &g64.x)
                && same32(&g32_step.x, &g32.x)
                && same64(&s64_step.state(), &s64.state())
                && same32(&s32_step.state(), &s32.state()))
            {
                return Err(Error::StepMismatch { sample: samples });
            }
            samples += 1;
        }
        output.write_all(&out[..at])?;
        if got < buf.len() {
            return Ok(samples);
        }
    }
}
