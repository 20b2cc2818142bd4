//! Generated fixed-size GESO code.
//!
//! From a design with a sample time ([`Source`]: `observer_design::Design` or the
//! derive's [`SampledDesign`]), [`generate`] emits the discrete current observer of
//! `observer_design::discrete` as a `proc_macro2::TokenStream`: a `Copy` struct holding
//! `[[f64; m + 2]; axes]`, with `correct(y)` and `predict(u)` fully unrolled and only the
//! non-zero terms of `Phi` (upper-triangular Toeplitz), `Gamma` and `L_c`. The generated code
//! depends on no crate, allocates nothing, cannot panic, and is `no_std`. [`to_source`]
//! formats it with prettyplease; the source starts with its operation count.
//!
//! Update order (the contract of `observer_design::discrete`): `correct(y[k])`, compute the
//! control from the estimate, `predict(u[k])` with the *applied* input.
//!
//! ```
//! use observer_design::{Design, DesignSpec};
//! let d = Design::new(&DesignSpec { order: 1, axes: 1, bandwidth: Some(100.0),
//!                                   input_gain: vec![1.0], sample_time: Some(1e-3),
//!                                   ..DesignSpec::default() }).unwrap();
//! let g = codegen::generate(&d, "Eso").unwrap();
//! let src = codegen::to_source(&g).unwrap();
//! assert!(src.contains("pub struct Eso"));
//! assert_eq!(g.ops.multiplications, 3 + 3 + 2); // L_c e, Phi x, Gamma u
//! ```

pub mod c;
pub mod coefficients;
pub mod derive;
pub mod rounding;
pub mod rust;

pub use coefficients::Float;
pub use rounding::RoundingBound;
pub use rust::generate_float;

pub use observer_core::sampled::SampledDesign;
use proc_macro2::TokenStream;
use std::borrow::Cow;

/// What the generators read: a design with a sample time. [`SampledDesign`] (the derive's
/// path, `observer-core` only) and, with the default feature `design`,
/// `observer_design::Design` (its discrete part, the same numbers bit for bit).
pub trait Source {
    /// The sampled design, or [`CodegenError::NoSampleTime`].
    fn to_sampled(&self) -> Result<Cow<'_, SampledDesign>, CodegenError>;
}

impl Source for SampledDesign {
    fn to_sampled(&self) -> Result<Cow<'_, SampledDesign>, CodegenError> {
        Ok(Cow::Borrowed(self))
    }
}

#[cfg(feature = "design")]
impl Source for observer_design::Design {
    fn to_sampled(&self) -> Result<Cow<'_, SampledDesign>, CodegenError> {
        self.sampled_design()
            .map(Cow::Owned)
            .ok_or(CodegenError::NoSampleTime)
    }
}

/// Errors of the generator.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CodegenError {
    /// The design has no discrete part.
    #[error("the design has no sample time: code is generated for the discrete observer")]
    NoSampleTime,
    /// The type name is not a Rust identifier.
    #[error("{0:?} is not a valid Rust type name")]
    BadName(String),
    /// A constant of the scaled `f32` code is not a normal `f32`.
    #[error("the {what} is {value:e}, outside the normal f32 range: use f64")]
    F32Range {
        /// which constant
        what: String,
        /// its value
        value: f64,
    },
    /// The discrete error dynamics do not contract (no rounding bound).
    #[error("the discrete error dynamics do not contract within {steps} steps")]
    NoContraction {
        /// steps tried
        steps: usize,
    },
    /// The generated tokens do not parse (a generator bug).
    #[error("the generated code does not parse: {0}")]
    Parse(String),
}

/// Floating-point operations of one `correct` + `predict` step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    /// multiplications (each fused with an addition where the hardware can)
    pub multiplications: usize,
    /// additions and subtractions
    pub additions: usize,
}

/// Generated code with its operation count.
#[derive(Clone, Debug)]
pub struct Generated {
    /// the tokens (a struct and its impl)
    pub tokens: TokenStream,
    /// operations per step
    pub ops: OpCount,
    /// rounding error bound of the step in the generated float type
    pub rounding: RoundingBound,
}

/// Operations of one `correct` + `predict` step of the generated `f64` code (see
/// [`coefficients::Coefficients::ops`]).
pub fn op_count(design: &(impl Source + ?Sized)) -> Result<OpCount, CodegenError> {
    Ok(coefficients::coefficients(&*design.to_sampled()?, Float::F64)?.ops())
}

/// Generates the `f64` observer type `name` for `design` (see the crate docs).
pub fn generate(design: &(impl Source + ?Sized), name: &str) -> Result<Generated, CodegenError> {
    rust::generate_float(design, name, Float::F64)
}

/// Formats generated code with prettyplease (default feature `pretty`).
#[cfg(feature = "pretty")]
pub fn to_source(g: &Generated) -> Result<String, CodegenError> {
    let file: syn::File =
        syn::parse2(g.tokens.clone()).map_err(|e| CodegenError::Parse(e.to_string()))?;
    Ok(prettyplease::unparse(&file))
}
