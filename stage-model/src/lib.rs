//! The planar motion stage model of the paper, equation (1).
//!
//! This crate is a placeholder in the workspace layout of `DESIGN.md`: the realistic
//! Lorentz-force stage model (motors, commutation, disturbances, trajectories, sensor and
//! fixed-step integrator) arrives with its own issue. It has no content yet.
