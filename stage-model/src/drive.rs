//! A plain PD positioning loop on the true state around a slow sine reference, for
//! benchmarks and profiles of the stage alone: it keeps the mover near its working point
//! (an open-loop force sequence lets position and yaw drift without bound, which changes
//! what one sample costs). Not the paper's controller (see the `apps` crate).
//!
//! ```
//! use stage_model::{drive::PdDrive, params::StageParams, stage::Stage};
//! let mut stage = Stage::new(StageParams::default()).unwrap();
//! let drive = PdDrive::new(&stage);
//! for _ in 0..10_000 {
//!     drive.step(&mut stage, 1e-4, 1).unwrap();
//! }
//! assert!((stage.pose()[0] - drive.reference(stage.time())[0]).abs() < 1e-3);
//! ```

use crate::allocation::AllocationError;
use crate::stage::Stage;

/// PD gains for a 20 Hz loop on each axis, and the reference.
#[derive(Clone, Debug)]
pub struct PdDrive {
    kp: [f64; 3],
    kd: [f64; 3],
}

impl PdDrive {
    /// Gains from the stage's mass and inertia (bandwidth 2 pi 20 rad/s, damping 0.7).
    pub fn new(stage: &Stage) -> Self {
        let m = &stage.params().mover;
        let w = std::f64::consts::TAU * 20.0;
        let mass = [m.mass, m.mass, m.inertia];
        Self {
            kp: mass.map(|m| m * w * w),
            kd: mass.map(|m| 2.0 * 0.7 * w * m),
        }
    }

    /// The reference pose at `t`: 5 mm at 1 Hz in x around (10 mm, -20 mm), yaw 1e-4 rad.
    pub fn reference(&self, t: f64) -> [f64; 3] {
        let s = (std::f64::consts::TAU * t).sin();
        [0.01 + 0.005 * s, -0.02 - 0.002 * s, 1e-4]
    }

    /// The first half of a sample: measure, the PD force on the measured pose and true
    /// velocity, and the commutation law (the current references are then held).
    pub fn command(&self, stage: &mut Stage) -> Result<(), AllocationError> {
        let r = self.reference(stage.time());
        let q = stage.measure();
        let v = stage.velocity();
        let tau = std::array::from_fn(|k| self.kp[k] * (r[k] - q[k]) - self.kd[k] * v[k]);
        stage.command(tau, q).map(|_| ())
    }

    /// One sample: [`PdDrive::command`], then `span` seconds in `substeps` RK4 steps.
    pub fn step(&self, stage: &mut Stage, span: f64, substeps: u32) -> Result<(), AllocationError> {
        self.command(stage)?;
        stage.advance(span, substeps);
        Ok(())
    }
}
