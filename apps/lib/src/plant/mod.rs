//! The plant the sampled closed loop drives: anything that takes a held generalized force
//! over a sample, is measured at the samples and reports its true motion.
//!
//! Two implementations ship: the planar stage of `stage-model` (x, y, phi; its commutation
//! law turns the force into phase currents, [`stage`]) and a user's own axis
//! `M q'' + D q' = u + d(t, q, q')` with configurable disturbances and a sensor, read from a
//! plant file ([`single_axis`]). A plant has one to three axes: the entries of the
//! trajectories' `(x, y, phi)` it follows, in order. Entries of the `[f64; 3]` arrays past
//! [`Plant::axes`] are zero and ignored.
//!
//! ```
//! use geso::plant::{single_axis::SingleAxis, Plant};
//! let mut axis = SingleAxis::from_toml("mass = 2.0\ndamping = 1.0\nforce_limit = 10.0").unwrap();
//! let y = axis.measure();
//! let applied = axis.command([4.0, 0.0, 0.0], y).unwrap();
//! assert_eq!(applied.force[0], 4.0);
//! axis.advance(0.01, 4);
//! // from rest, q' = (F / D) (1 - e^(-D t / M)) ~ 1.995e-2 m/s after 10 ms
//! assert!((axis.velocity()[0] - 4.0 * (1.0 - (-0.005f64).exp())).abs() < 1e-12);
//! ```

pub mod identified;
pub mod single_axis;
pub mod stage;

/// The force a plant applied for a command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuation {
    /// the generalized force the actuators produce (what the observer is fed)
    pub force: [f64; 3],
    /// whether a force or current limit was active
    pub saturated: bool,
}

/// A plant of one to three axes driven by a held generalized force.
pub trait Plant {
    /// Number of axes, 1..=3.
    fn axes(&self) -> usize;
    /// The name of an axis (for tables and plots).
    fn axis_name(&self, axis: usize) -> String;
    /// The mass (or inertia) per axis the controller and the observer assume:
    /// `beta = 1 / nominal_mass`.
    fn nominal_mass(&self) -> [f64; 3];
    /// The largest generalized force per axis the law may command (it saturates there).
    fn force_limit(&self) -> [f64; 3];
    /// The sensor's step per axis (the floor of the growth test of
    /// [`crate::closed_loop::RunStatus::Unstable`]); a positive number.
    fn resolution(&self) -> [f64; 3];
    /// Puts the plant at rest-or-moving `q`, `q'` (time and actuators unchanged).
    fn set_motion(&mut self, position: [f64; 3], velocity: [f64; 3]);
    /// The measurement now.
    fn measure(&mut self) -> [f64; 3];
    /// Commands the force `tau_r` (held until the next command) at the measured position
    /// `y`; the applied force, or why it cannot be applied (the run stops).
    fn command(&mut self, tau_r: [f64; 3], y: [f64; 3]) -> Result<Actuation, String>;
    /// Advances `span` seconds in `substeps` integration steps with the command held.
    fn advance(&mut self, span: f64, substeps: u32);
    /// The true position.
    fn position(&self) -> [f64; 3];
    /// The true velocity.
    fn velocity(&self) -> [f64; 3];
    /// `q''` at the start of the last [`Plant::advance`], `None` before the first.
    fn start_acceleration(&self) -> Option<[f64; 3]>;
    /// The fewest integration steps per sample of `sample_time` that are converged.
    fn default_substeps(&self, sample_time: f64) -> u32;
}
