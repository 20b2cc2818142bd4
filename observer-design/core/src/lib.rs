//! # observer-core
//!
//! The light core of `observer-design`: everything `#[derive(Geso)]` runs while a user's
//! firmware compiles, with no linear-algebra stack (its dependencies are `num-complex`,
//! `serde`, `serde_json`, `toml`'s parser, `thiserror` and `strsim`). `observer-design`
//! re-exports these modules and computes its designs with the same functions, so the gains a
//! derive generates are bit for bit the gains `geso design` prints.
//!
//! | module | concept |
//! |---|---|
//! | [`poles`] | pole sets, parsing, characteristic polynomials |
//! | [`limits`] | the documented range of every design input |
//! | [`spec`] | what to design ([`spec::DesignSpec`]) and its range check |
//! | [`placement`] | the chain's gains, single-output Hessenberg placement |
//! | [`discrete`] | exact ZOH of the chain, current-observer gains |
//! | [`sampled`] | the numbers generated code is built from ([`sampled::SampledDesign`]) |
//! | [`design_file`] | reading design files: version, keys, the stored gains checked |
//! | [`dense`], [`householder`] | a small row-major matrix, balancing, reflectors |
//!
//! ```
//! use observer_core::{sampled::SampledDesign, spec::DesignSpec};
//! let d = SampledDesign::new(&DesignSpec::paper()).unwrap();
//! assert_eq!((d.order, d.axes, d.discrete_gains[0].len()), (5, 3, 7));
//! ```

pub mod dense;
pub mod design_file;
pub mod discrete;
pub mod householder;
pub mod limits;
pub mod placement;
pub mod poles;
pub mod sampled;
pub mod spec;
