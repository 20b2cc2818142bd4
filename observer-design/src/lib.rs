//! # observer-design
//!
//! Design mathematics of generalized extended state observers (GESO, also called GPIO) for
//! the disturbance-rejecting tracking controller of a planar motion stage (Treichel et al.,
//! Section IV): the extended model (6), observer gains by pole placement, the Lyapunov and
//! Stein equations, the estimation-error bound (9) with what it really proves, the exact
//! worst case per error component, and the exact ZOH discretization with a runtime discrete
//! observer.
//!
//! | module | concept |
//! |---|---|
//! | [`model`] | extended model (6), general plants with matched disturbance, observability |
//! | [`poles`] | pole sets, parsing, characteristic polynomials |
//! | [`placement`] | pole placement: structured chain, single-output Hessenberg, MIMO |
//! | [`lyapunov`] | Bartels-Stewart for `A^T P + P A = -Q` and `Phi^T P Phi - P = -Q` |
//! | [`bound`] | bound (9): `r_P`, `r_alpha`, the proven radius |
//! | [`limits`] | the documented range of every design input, checked up front |
//! | [`l1`] | exact worst-case error per component (impulse-response L1 norms) |
//! | [`bang_bang`] | the simulated worst case: the bang-bang input aligned with the impulse response |
//! | [`tracking`] | the closed-loop tracking-error worst case of law (10) with the observer errors |
//! | [`ellipsoid`] | invariant-ellipsoid ultimate bounds per component, decay-rate line search |
//! | `lmi` (feature `lmi`) | LMIs by SDP on clarabel: min-trace Lyapunov, the ellipsoid LMI |
//! | [`discrete`] | ZOH, current-observer gains, discrete bounds |
//! | [`overflow`] | radii beyond `f64`: `null` in files, their `log10` beside them |
//! | [`observer`] | the runtime discrete observer (no allocation per sample) |
//! | [`design`] | [`DesignSpec`] to [`Design`] (serde) |
//! | [`schur`], [`dense`], [`householder`], [`search`] | numerical building blocks |
//!
//! ```
//! use observer_design::{Design, DesignSpec};
//! // The paper's observer: m = 5, three axes (x, y, phi), 8 kg mover, all poles at -300 rad/s.
//! let spec = DesignSpec { order: 5, axes: 3, bandwidth: Some(300.0),
//!                         input_gain: vec![1.0 / 8.0, 1.0 / 8.0, 10.0], kappa: 1.0,
//!                         sample_time: Some(1e-4), ..DesignSpec::default() };
//! let design = Design::new(&spec).unwrap();
//! println!("proven radius {:e}", design.bound.radius_ultimate);
//! assert!(design.bound.component_worst_case[1][2] < design.bound.radius_ultimate);
//! ```

#![cfg_attr(docsrs, feature(doc_cfg))]
pub mod bang_bang;
pub mod bound;
pub mod dense;
pub mod design;
pub mod design_file;
pub mod discrete;
pub mod ellipsoid;
pub mod l1;
#[cfg(feature = "lmi")]
#[cfg_attr(docsrs, doc(cfg(feature = "lmi")))]
pub mod lmi;
pub mod lyapunov;
pub mod model;
pub mod observer;
pub mod overflow;
pub mod placement;
pub mod sampled_l1;
pub mod schur;
pub mod search;
pub mod tracking;

// the light core (pole sets, ranges, reflectors), shared with `#[derive(Geso)]`
pub use observer_core::{householder, limits, poles};

pub use design::{Design, DesignError, DesignSpec};
pub use observer::DiscreteObserver;
pub use poles::PoleSet;
