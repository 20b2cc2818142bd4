//! The input the host records for the firmware and the output it reads back (the layout of
//! [`crate::harness`]).

use crate::harness::{self, Sink, Source, COEFFICIENTS, MAGIC, RECORD_BYTES, SAMPLE_BYTES};
use codegen::coefficients::{coefficients, Coefficients, Float};
use geso::closed_loop::{self, ClosedLoopConfig};
use observer_design::{Design, DesignSpec};

/// One sample of the observer's inputs: the measurement and the applied input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// measured position per axis
    pub y: [f64; 3],
    /// applied generalized force per axis
    pub u: [f64; 3],
}

/// The design every observer of the firmware implements: the paper's (m = 5, three axes,
/// `w_o = 300` rad/s, `T = 100 us`, `beta = (1/8, 1/8, 10)`), the design of `#[derive(Geso)]`
/// in `src/lib.rs`.
pub fn paper_design() -> Result<Design, String> {
    Design::new(&DesignSpec::paper()).map_err(|e| e.to_string())
}

/// The measurements and applied forces of the closed-loop run of `geso simulate --scenario
/// paper` (`geso::closed_loop::run` with the default configuration), cut to `duration`
/// seconds when given.
pub fn closed_loop_samples(duration: Option<f64>) -> Result<Vec<Sample>, String> {
    let cfg = ClosedLoopConfig {
        duration,
        ..ClosedLoopConfig::default()
    };
    let mut samples = Vec::new();
    let summary = closed_loop::run(&cfg, |s| {
        samples.push(Sample {
            y: s.y,
            u: s.tau_applied,
        })
    })
    .map_err(|e| e.to_string())?;
    if summary.diverged {
        return Err(format!(
            "the closed-loop run diverged: {:?}",
            summary.message
        ));
    }
    Ok(samples)
}

fn push_coefficients(out: &mut Vec<u8>, c: &Coefficients, float: Float) {
    let values = c.axes[0]
        .phi
        .iter()
        .chain(c.axes.iter().flat_map(|a| &a.gains))
        .chain(c.axes.iter().flat_map(|a| &a.gamma));
    for v in values {
        match float {
            Float::F64 => out.extend_from_slice(&v.to_le_bytes()),
            Float::F32 => out.extend_from_slice(&(*v as f32).to_le_bytes()),
        }
    }
}

/// The input file: the header with the generator's coefficients of `design` in `f64` and
/// `f32` (for the `SMatrix` observers), then the samples.
pub fn input_bytes(design: &Design, samples: &[Sample]) -> Result<Vec<u8>, String> {
    let mut out = MAGIC.to_vec();
    for float in [Float::F64, Float::F32] {
        let c = coefficients(design, float).map_err(|e| e.to_string())?;
        if c.n != 7 || c.axes.len() != 3 {
            return Err(format!(
                "the firmware runs m = 5 with three axes, not n = {} with {} axes",
                c.n,
                c.axes.len()
            ));
        }
        push_coefficients(&mut out, &c, float);
    }
    debug_assert_eq!(out.len(), harness::HEADER_BYTES);
    debug_assert_eq!(COEFFICIENTS * 12 + 8, harness::HEADER_BYTES);
    for s in samples {
        for v in s.y.iter().chain(&s.u) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(out)
}

struct Slice<'a>(&'a [u8]);

impl Source for Slice<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, harness::Error> {
        let n = buf.len().min(self.0.len());
        buf[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        Ok(n)
    }
}

struct Bytes(Vec<u8>);

impl Sink for Bytes {
    fn write_all(&mut self, buf: &[u8]) -> Result<(), harness::Error> {
        self.0.extend_from_slice(buf);
        Ok(())
    }
}

/// The output of the firmware's loop run on the host (the same code, compiled for x86-64).
pub fn host_output(input: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Bytes(Vec::new());
    harness::run(&mut Slice(input), &mut out).map_err(|e| e.to_string())?;
    Ok(out.0)
}

/// One output record, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// generated `f64`, after `correct`
    pub f64_corrected: [[f64; 7]; 3],
    /// generated `f64`, after `predict`
    pub f64_predicted: [[f64; 7]; 3],
    /// generated `f32` (scaled), after `correct`
    pub f32_corrected: [[f32; 7]; 3],
    /// generated `f32` (scaled), after `predict`
    pub f32_predicted: [[f32; 7]; 3],
    /// `SMatrix` `f64`, after `predict`
    pub smatrix_f64: [[f64; 7]; 3],
    /// `SMatrix` `f32` (scaled), after `predict`
    pub smatrix_f32: [[f32; 7]; 3],
}

fn states<const W: usize, T>(b: &[u8], from: impl Fn([u8; W]) -> T) -> [[T; 7]; 3] {
    std::array::from_fn(|a| {
        std::array::from_fn(|i| {
            let at = W * (7 * a + i);
            from(b[at..at + W].try_into().expect("W bytes"))
        })
    })
}

/// Parses an output file (an error if it is not a whole number of records).
pub fn parse(bytes: &[u8]) -> Result<Vec<Record>, String> {
    if bytes.len() % RECORD_BYTES != 0 {
        return Err(format!(
            "the output has {} bytes, not a multiple of the {RECORD_BYTES}-byte record",
            bytes.len()
        ));
    }
    Ok(bytes
        .chunks_exact(RECORD_BYTES)
        .map(|r| Record {
            f64_corrected: states(&r[0..168], f64::from_le_bytes),
            f64_predicted: states(&r[168..336], f64::from_le_bytes),
            f32_corrected: states(&r[336..420], f32::from_le_bytes),
            f32_predicted: states(&r[420..504], f32::from_le_bytes),
            smatrix_f64: states(&r[504..672], f64::from_le_bytes),
            smatrix_f32: states(&r[672..756], f32::from_le_bytes),
        })
        .collect())
}

/// Samples in an input of `bytes` bytes.
pub fn samples_in(input_len: usize) -> usize {
    (input_len - harness::HEADER_BYTES) / SAMPLE_BYTES
}
