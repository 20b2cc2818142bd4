//! # stage-model
//!
//! A realistic model of the Lorentz-force planar motion stage of the paper (equation (1),
//! `M q'' + D q' = eps tau^r + d(q, q')`), built from physics so that a controller faces the
//! paper's challenges: position-dependent force ripple whose frequency scales with the
//! velocity, commutation errors (including the yaw-induced one), cross-coupling, springs,
//! slope, current-loop lag and quantized measurements.
//!
//! | module | concept |
//! |---|---|
//! | [`params`] | one TOML parameter file with units (defaults shipped), validation |
//! | [`dynamics`] | 3-DOF rigid mover with centre-of-mass offset |
//! | [`motors`] | the four two-phase linear motors: geometry, electrical angles, force law |
//! | [`allocation`] | the commutation law: minimum-norm and current-limited (exact active-set QP; clarabel cross-check) |
//! | [`stage`] | the whole plant, its right-hand side and the sampled-data stepping API |
//! | [`state`] | the 14-entry state vector and the constants the stage and its hot path share |
//! | [`hot`] | the same right-hand side in straight-line form for the integrator |
//! | [`integrator`] | fixed-step RK4 with integer substeps |
//! | [`sensor`] | quantization, yaw from two encoders, noise, delay |
//! | [`trajectory`] | point-to-point, scans, circles, Lissajous paths, chains |
//! | [`tabulated`] | a reference from a table of samples (a trajectory file): Hermite and spline interpolation |
//! | [`drive`] | a PD positioning loop for benchmarks and profiles of the stage alone |
//!
//! ```
//! use stage_model::{params::StageParams, stage::Stage, trajectory::{PointToPoint, Trajectory}};
//! let mut stage = Stage::new(StageParams::default()).unwrap();
//! let r = PointToPoint { from: [0.0; 3], to: [0.0, 0.01, 0.0], start: 0.0, duration: 0.5 };
//! for k in 0..5000 {
//!     let t = k as f64 * 1e-4;
//!     let q = stage.measure();
//!     let a = r.eval(t).d[2];
//!     stage.command([8.0 * a[0], 8.0 * a[1], 0.1 * a[2]], q).unwrap(); // feedforward only
//!     stage.advance(1e-4, 1);
//! }
//! // feedforward alone gets close; the disturbances leave a millimetre-scale error
//! assert!((stage.pose()[1] - 0.01).abs() < 5e-3);
//! ```

pub mod allocation;
pub mod drive;
pub mod dynamics;
pub mod hot;
pub mod integrator;
pub mod motors;
pub mod params;
pub mod sensor;
pub mod stage;
pub mod state;
pub mod tabulated;
pub mod trajectory;
