//! Generated fixed-size GESO code.
//!
//! From a [`Design`] with a sample time, [`generate`] emits the discrete current observer of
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

use observer_design::Design;
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

/// Errors of the generator.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CodegenError {
    /// The design has no discrete part.
    #[error("the design has no sample time: code is generated for the discrete observer")]
    NoSampleTime,
    /// The type name is not a Rust identifier.
    #[error("{0:?} is not a valid Rust type name")]
    BadName(String),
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
}

/// Operations of one `correct` + `predict` step of the generated code: per axis one
/// subtraction for the innovation, `n` multiply-adds for `L_c e`, the strictly upper
/// Toeplitz terms of `Phi` and the non-zero entries of `Gamma`.
pub fn op_count(design: &Design) -> Result<OpCount, CodegenError> {
    let d = design.discrete.as_ref().ok_or(CodegenError::NoSampleTime)?;
    let n = design.order + 2;
    let mut ops = OpCount::default();
    for a in 0..design.axes {
        let terms = n + n * (n - 1) / 2 + d.gamma[a].iter().filter(|g| **g != 0.0).count();
        ops.multiplications += terms;
        ops.additions += terms + 1;
    }
    Ok(ops)
}

fn lit(v: f64) -> Literal {
    Literal::f64_suffixed(v)
}

/// Generates the observer type `name` for `design` (see the crate docs).
pub fn generate(design: &Design, name: &str) -> Result<Generated, CodegenError> {
    let d = design.discrete.as_ref().ok_or(CodegenError::NoSampleTime)?;
    let ident: syn::Ident =
        syn::parse_str(name).map_err(|_| CodegenError::BadName(name.to_string()))?;
    let (axes, n) = (design.axes, design.order + 2);
    let ops = op_count(design)?;
    let xs: Vec<_> = (0..n).map(|i| format_ident!("x{}", i)).collect();
    let mut correct = Vec::new();
    let mut predict = Vec::new();
    for a in 0..axes {
        // correct: e = y - x0; x_i += L_i e
        let terms: Vec<TokenStream> = (0..n)
            .map(|i| {
                let l = lit(d.gains[a][i]);
                let x = &xs[i];
                quote! { #x + #l * e }
            })
            .collect();
        let ai = Literal::usize_unsuffixed(a);
        correct.push(quote! {
            {
                let [#(#xs),*] = self.x[#ai];
                let e = y[#ai] - x0;
                self.x[#ai] = [#(#terms),*];
            }
        });
        // predict: x_i' = sum_{j >= i} T^(j-i)/(j-i)! x_j + Gamma_i u
        let rows: Vec<TokenStream> = (0..n)
            .map(|i| {
                let mut t = {
                    let x = &xs[i];
                    quote! { #x }
                };
                for j in i + 1..n {
                    let c = lit(d.phi[i][j]);
                    let x = &xs[j];
                    t = quote! { #t + #c * #x };
                }
                let g = d.gamma[a][i];
                if g != 0.0 {
                    let g = lit(g);
                    let ai = Literal::usize_unsuffixed(a);
                    t = quote! { #t + #g * u[#ai] };
                }
                t
            })
            .collect();
        let ai = Literal::usize_unsuffixed(a);
        predict.push(quote! {
            {
                let [#(#xs),*] = self.x[#ai];
                self.x[#ai] = [#(#rows),*];
            }
        });
    }
    let t = lit(d.sample_time);
    let plural = if axes == 1 { "axis" } else { "axes" };
    let doc_lines = [
        format!(
            " GESO of order m = {} for {axes} {plural}, sample time {} s (generated by `codegen`).",
            design.order, d.sample_time
        ),
        String::new(),
        format!(
            " Operations per step (correct + predict): {} multiplications, {} additions.",
            ops.multiplications, ops.additions
        ),
        " Update order: `correct(y[k])`, compute `u[k]`, `predict(u[k])` with the applied input."
            .to_string(),
        " Accessor indices wrap around (`axis % AXES`, `k % ORDER`), so nothing can panic."
            .to_string(),
    ];
    // index expressions without `% 1` (clippy-clean for one axis or order one)
    let (axis_arg, axis_ix) = if axes == 1 {
        (quote! { _axis }, quote! { 0 })
    } else {
        (quote! { axis }, quote! { axis % Self::AXES })
    };
    let (k_arg, k_ix) = if design.order == 1 {
        (quote! { _k }, quote! { 2 })
    } else {
        (quote! { k }, quote! { 2 + k % Self::ORDER })
    };
    let (order, n, axes) = (
        Literal::usize_unsuffixed(design.order),
        Literal::usize_unsuffixed(n),
        Literal::usize_unsuffixed(axes),
    );
    let tokens = quote! {
        #(#[doc = #doc_lines])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct #ident {
            /// Extended state per axis: `q, q', xi, ..., xi^(m-1)`.
            pub x: [[f64; #n]; #axes],
        }

        impl #ident {
            /// Number of axes.
            pub const AXES: usize = #axes;
            /// Disturbance model order `m`.
            pub const ORDER: usize = #order;
            /// Sample time (s).
            pub const SAMPLE_TIME: f64 = #t;

            /// An observer starting at `initial`.
            pub const fn new(initial: [[f64; #n]; #axes]) -> Self {
                Self { x: initial }
            }

            /// Measurement update with `y[k]`.
            #[inline]
            pub fn correct(&mut self, y: [f64; #axes]) {
                #(#correct)*
            }

            /// Time update with the applied input `u[k]`.
            #[inline]
            pub fn predict(&mut self, u: [f64; #axes]) {
                #(#predict)*
            }

            /// Bumpless re-initialization.
            pub fn reset(&mut self, x: [[f64; #n]; #axes]) {
                self.x = x;
            }

            /// Position estimate of `axis`.
            pub fn position(&self, #axis_arg: usize) -> f64 {
                self.x[#axis_ix][0]
            }

            /// Velocity estimate of `axis`.
            pub fn velocity(&self, #axis_arg: usize) -> f64 {
                self.x[#axis_ix][1]
            }

            /// Estimate of `xi^(k)` of `axis` (`k < m`).
            pub fn disturbance(&self, #axis_arg: usize, #k_arg: usize) -> f64 {
                self.x[#axis_ix][#k_ix]
            }
        }
    };
    Ok(Generated { tokens, ops })
}

/// Formats generated code with prettyplease.
pub fn to_source(g: &Generated) -> Result<String, CodegenError> {
    let file: syn::File =
        syn::parse2(g.tokens.clone()).map_err(|e| CodegenError::Parse(e.to_string()))?;
    Ok(prettyplease::unparse(&file))
}
