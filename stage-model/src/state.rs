//! The stage's state vector and the constants the stage and its hot path share.
//!
//! State (14 entries, fixed size): `(x, y, phi, x', y', phi', i_X1a, i_X1b, ..., i_Y2b)`.

use nalgebra::SVector;

/// The 14-dimensional state.
pub type State = SVector<f64, 14>;

/// Gravity (m/s^2), for the slope force.
pub const G: f64 = 9.80665;
