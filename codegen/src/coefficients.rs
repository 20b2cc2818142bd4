//! The numbers the generators print: per axis the current gains `L_c`, the strictly upper
//! Toeplitz part of `Phi` and the non-zero entries of `Gamma`, in the coordinates of the
//! chosen float type.
//!
//! * `f64`: the natural coordinates `x = (q, q', xi, ..., xi^(m-1))` of the runtime observer.
//! * `f32`: the scaled coordinates `z_i = T^i x_i`, all in units of position. There
//!   `Phi` becomes the constant Toeplitz matrix `1/(j-i)!` (no `T^k` that underflows at high
//!   order), the gains become `T^i L_i` (of order `(w_o T)^i`, not `w_o^i`, which overflows
//!   `f32` at high bandwidth) and the input column `beta T^2 (1/2, 1)`. Every printed
//!   constant and every scale factor is checked to be a normal `f32`.

use crate::CodegenError;
use crate::Source;

/// Floating-point type of the generated code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Float {
    /// `f64` in natural coordinates
    #[default]
    F64,
    /// `f32` in scaled coordinates `z_i = T^i x_i`
    F32,
}

impl Float {
    /// The Rust (and Rust-literal suffix) name.
    pub fn rust_name(self) -> &'static str {
        match self {
            Float::F64 => "f64",
            Float::F32 => "f32",
        }
    }

    /// Unit roundoff `u` (half the machine epsilon).
    pub fn unit_roundoff(self) -> f64 {
        match self {
            Float::F64 => f64::EPSILON / 2.0,
            Float::F32 => f32::EPSILON as f64 / 2.0,
        }
    }
}

/// Coefficients of one axis.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisCoefficients {
    /// current gains, `n` entries
    pub gains: Vec<f64>,
    /// `phi[k]` multiplies `x_{i+k}` in row `i` (`phi[0] = 1`), `n` entries
    pub phi: Vec<f64>,
    /// input column, `n` entries (zero entries are skipped)
    pub gamma: Vec<f64>,
}

/// Coefficients of a design in the coordinates of `float`.
#[derive(Clone, Debug, PartialEq)]
pub struct Coefficients {
    /// the float type
    pub float: Float,
    /// states per axis, `m + 2`
    pub n: usize,
    /// per axis
    pub axes: Vec<AxisCoefficients>,
    /// `z_i = scale_parts[i][0] * scale_parts[i][1] * x_i`: the scale in two factors, each
    /// a normal `f32` even where the product is not (`T^i` underflows `f32` for
    /// `T = 1e-5`, `i >= 8`)
    pub scale_parts: Vec<[f64; 2]>,
    /// the same split of the inverse scale, `x_i = inv_scale_parts[i][0] * inv_scale_parts[i][1] * z_i`
    pub inv_scale_parts: Vec<[f64; 2]>,
}

impl Coefficients {
    /// `z_i = scale(i) * x_i` (in `f64`).
    pub fn scale(&self, i: usize) -> f64 {
        self.scale_parts[i][0] * self.scale_parts[i][1]
    }

    /// `x_i = inv_scale(i) * z_i` (in `f64`).
    pub fn inv_scale(&self, i: usize) -> f64 {
        self.inv_scale_parts[i][0] * self.inv_scale_parts[i][1]
    }

    /// Operations of one `correct` + `predict` step: per axis one subtraction for the
    /// innovation, `n` multiply-adds for `L_c e`, the strictly upper Toeplitz terms of `Phi`
    /// and the non-zero entries of `Gamma`; a coefficient equal to one costs an addition only.
    pub fn ops(&self) -> crate::OpCount {
        let mut ops = crate::OpCount::default();
        for ax in &self.axes {
            let phi_terms = (1..self.n).map(|k| (self.n - k, ax.phi[k]));
            let mut terms = self.n; // L_c e
            let mut unit = 0;
            for (count, c) in phi_terms {
                terms += count;
                if c == 1.0 {
                    unit += count;
                }
            }
            terms += ax.gamma.iter().filter(|g| **g != 0.0).count();
            ops.multiplications += terms - unit;
            ops.additions += terms + 1;
        }
        ops
    }
}

fn check_f32(what: &str, v: f64) -> Result<(), CodegenError> {
    let a = v.abs();
    if v != 0.0 && !(a >= f32::MIN_POSITIVE as f64 && a <= f32::MAX as f64) {
        return Err(CodegenError::F32Range {
            what: what.to_string(),
            value: v,
        });
    }
    Ok(())
}

/// The coefficients of `design` for `float` (see module docs).
pub fn coefficients(
    design: &(impl Source + ?Sized),
    float: Float,
) -> Result<Coefficients, CodegenError> {
    let design = &*design.to_sampled()?;
    let n = design.order + 2;
    let t = design.sample_time;
    let split = |h: f64| -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| match float {
                Float::F64 => [1.0, 1.0],
                Float::F32 => [h.powi((i - i / 2) as i32), h.powi((i / 2) as i32)],
            })
            .collect()
    };
    let (scale_parts, inv_scale_parts) = (split(t), split(1.0 / t));
    let scale: Vec<f64> = scale_parts.iter().map(|[a, b]| a * b).collect();
    // Phi in scaled coordinates: T^i * T^(j-i)/(j-i)! * T^-j = 1/(j-i)!
    let phi: Vec<f64> = match float {
        Float::F64 => (0..n).map(|k| design.phi[0][k]).collect(),
        Float::F32 => {
            let mut f = vec![1.0; n];
            for k in 1..n {
                f[k] = f[k - 1] / k as f64;
            }
            f
        }
    };
    let axes: Vec<AxisCoefficients> = (0..design.axes)
        .map(|a| AxisCoefficients {
            gains: (0..n)
                .map(|i| scale[i] * design.discrete_gains[a][i])
                .collect(),
            phi: phi.clone(),
            gamma: (0..n).map(|i| scale[i] * design.gamma[a][i]).collect(),
        })
        .collect();
    if float == Float::F32 {
        for (i, (s, r)) in scale_parts.iter().zip(&inv_scale_parts).enumerate() {
            for part in s {
                check_f32(&format!("scale factor T^{i} (as two factors)"), *part)?;
            }
            for part in r {
                check_f32(&format!("scale factor T^-{i} (as two factors)"), *part)?;
            }
        }
        for (a, c) in axes.iter().enumerate() {
            for i in 0..n {
                check_f32(&format!("scaled gain T^{i} L_{i} of axis {a}"), c.gains[i])?;
                check_f32(
                    &format!("scaled input gain of axis {a}, state {i}"),
                    c.gamma[i],
                )?;
            }
        }
    }
    Ok(Coefficients {
        float,
        n,
        axes,
        scale_parts,
        inv_scale_parts,
    })
}
