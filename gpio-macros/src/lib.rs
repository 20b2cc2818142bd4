//! `#[derive(Geso)]`: an unrolled fixed-size GESO, designed at compile time.
//!
//! The gains are computed while the crate compiles by `observer-core`, the light core of
//! `observer-design` (the same functions, so the same gains bit for bit as `geso design`,
//! without the linear-algebra stack: a fresh crate with this one dependency compiles 28
//! crates); the expansion is `codegen::derive::expand` (this crate is only the proc-macro
//! shell). The struct has one
//! field, the state `[[f64; m + 2]; axes]`; with `[[f32; m + 2]; axes]` the scaled `f32`
//! code is generated. The generated code uses only `core`.
//!
//! ```
//! use gpio_macros::Geso;
//!
//! /// The paper's stage observer: m = 5, x, y and phi, 10 kHz.
//! #[derive(Geso)]
//! #[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
//!        input_gain = [0.125, 0.125, 10.0])]
//! struct StageObserver {
//!     x: [[f64; 7]; 3],
//! }
//!
//! let mut obs = StageObserver::new([[0.0; 7]; 3]);
//! // a constant disturbance of 0.5 m/s^2 on y and no input: q_y = t^2 / 4
//! for k in 0..20_000 {
//!     let t = k as f64 * StageObserver::SAMPLE_TIME;
//!     obs.correct([0.0, 0.25 * t * t, 0.0]);
//!     obs.predict([0.0; 3]);
//! }
//! assert!((obs.disturbance(1, 0).unwrap() - 0.5).abs() < 1e-6);
//! assert_eq!(obs.disturbance(3, 0), None); // there is no fourth axis: no wrap, no panic
//! let xi = obs.disturbances();             // every axis at once, for the control law
//! ```
//!
//! Keys of `#[geso(...)]`: `order`, `axes` (default 1), `bandwidth` or `poles`
//! (`["-300", "-250+100i", "-250-100i", ...]`, or one such list per axis), `sample_time`,
//! `input_gain` (one number or one per axis), `kappa` (default 1), `fma` (default `false`;
//! `fma = true` fuses every multiply-add with `mul_add`, which needs `std` and pays off only
//! where the target's FMA instruction is enabled at compile time, such as `-C
//! target-feature=+fma` on x86-64; elsewhere `mul_add` is a slow library call), and
//! `design = "FILE"`: a design file written by `geso design -o FILE` or `geso tune -o FILE`
//! (JSON or TOML, the path relative to the crate's `Cargo.toml`; cargo rebuilds when it
//! changes), which replaces the design keys (`fma` may be added). The file's spec is
//! designed again and a file whose numbers the code is built from (poles, gains, `Phi`,
//! `Gamma`, the discrete gains) are no longer its spec's design is refused, so firmware
//! never builds from stale gains; the bounds a file holds are checked by the commands that
//! read them (`geso bound --design FILE`, ...), which need the full design. Mistakes are compile errors at the offending
//! token:
//!
//! ```compile_fail
//! use gpio_macros::Geso;
//! #[derive(Geso)]
//! #[geso(order = 0, sample_time = 1e-4, bandwidth = 300.0, input_gain = 1.0)]
//! struct Bad { x: [[f64; 2]; 1] }
//! ```

use proc_macro::TokenStream;

/// Derives the observer methods (`new`, `correct`, `predict`, `reset`, `reinit_bumpless`,
/// `position`, `velocity`, `disturbance`, `estimate`, which return `None` out of range, and
/// `positions`, `velocities`, `disturbances` for every axis) and constants (`AXES`, `ORDER`,
/// `SAMPLE_TIME`) from `#[geso(...)]`; see the crate docs.
#[proc_macro_derive(Geso, attributes(geso))]
pub fn derive_geso(input: TokenStream) -> TokenStream {
    codegen::derive::expand(input.into()).into()
}
