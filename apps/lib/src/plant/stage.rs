//! The planar stage of `stage-model` as a [`Plant`]: axes x, y, phi; the commutation law
//! allocates the force to the four motors' phase currents, within their current limits.

use super::{Actuation, Plant};
use stage_model::stage::Stage;

/// The largest generalized force of the stage per axis: two motors push along x, two along
/// y, four give the yaw torque at the lever arm.
pub fn force_limit(stage: &Stage) -> [f64; 3] {
    let f = stage.allocator().thrust_limit();
    [2.0 * f, 2.0 * f, 4.0 * f * stage.params().motors.lever_arm]
}

impl Plant for Stage {
    fn axes(&self) -> usize {
        3
    }

    fn axis_name(&self, axis: usize) -> String {
        ["x", "y", "phi"].get(axis).unwrap_or(&"?").to_string()
    }

    fn nominal_mass(&self) -> [f64; 3] {
        let m = &self.params().mover;
        [m.mass, m.mass, m.inertia]
    }

    fn force_limit(&self) -> [f64; 3] {
        force_limit(self)
    }

    fn resolution(&self) -> [f64; 3] {
        let s = &self.params().sensor;
        [s.resolution, s.resolution, s.resolution / s.yaw_baseline]
    }

    fn set_motion(&mut self, position: [f64; 3], velocity: [f64; 3]) {
        Stage::set_motion(self, position, velocity);
    }

    fn measure(&mut self) -> [f64; 3] {
        Stage::measure(self)
    }

    fn command(&mut self, tau_r: [f64; 3], y: [f64; 3]) -> Result<Actuation, String> {
        let a = Stage::command(self, tau_r, y).map_err(|e| e.to_string())?;
        Ok(Actuation {
            force: a.achieved,
            saturated: a.saturated,
        })
    }

    fn advance(&mut self, span: f64, substeps: u32) {
        Stage::advance(self, span, substeps);
    }

    fn position(&self) -> [f64; 3] {
        self.pose()
    }

    fn velocity(&self) -> [f64; 3] {
        Stage::velocity(self)
    }

    fn start_acceleration(&self) -> Option<[f64; 3]> {
        Stage::start_acceleration(self)
    }

    fn default_substeps(&self, _sample_time: f64) -> u32 {
        1
    }
}
