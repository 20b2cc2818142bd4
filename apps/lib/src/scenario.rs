//! Reference scenarios.
//!
//! * `paper`: the y-axis move of Fig. 5: 20 mm rest to rest in 0.5 s, starting at 0.2 s,
//!   1.5 s in all (peak 0.1 m/s and about 0.75 m/s^2, typical of the stage);
//! * `scan`: a 40 mm constant-velocity x scan at 0.1 m/s with 50 ms ramps;
//! * `circle`: a 10 mm radius circle at 0.05 m/s with 0.2 s ramps.

use serde::{Deserialize, Serialize};
use stage_model::trajectory::{Circle, PointToPoint, Scan, Trajectory};

/// The named scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    /// Fig. 5: a y-axis move.
    Paper,
    /// constant-velocity scan
    Scan,
    /// circle in the plane
    Circle,
}

impl Scenario {
    /// The reference trajectory and the simulated duration (s).
    pub fn trajectory(self) -> (Box<dyn Trajectory>, f64) {
        match self {
            Scenario::Paper => (
                Box::new(PointToPoint {
                    from: [0.0; 3],
                    to: [0.0, 0.02, 0.0],
                    start: 0.2,
                    duration: 0.5,
                }),
                1.5,
            ),
            Scenario::Scan => {
                let s = Scan {
                    from: [-0.02, 0.0],
                    to: [0.02, 0.0],
                    speed: 0.1,
                    ramp: 0.05,
                    start: 0.2,
                };
                let end = s.end();
                (Box::new(s), end + 0.3)
            }
            Scenario::Circle => {
                let c = Circle {
                    center: [-0.01, 0.0],
                    radius: 0.01,
                    speed: 0.05,
                    turns: 1.0,
                    ramp: 0.2,
                    start: 0.2,
                };
                let end = c.end();
                (Box::new(c), end + 0.3)
            }
        }
    }
}
