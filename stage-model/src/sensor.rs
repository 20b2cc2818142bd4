//! The position sensor: optical incremental encoders with quantization (2.44 nm by default),
//! yaw from two y encoders a baseline apart, additive Gaussian noise, optional one-sample
//! delay.
//!
//! ```
//! use stage_model::{params::StageParams, sensor::Sensor};
//! let mut s = Sensor::new(&StageParams::default().sensor);
//! let m = s.measure([1.0e-6, 2.0e-6, 0.0]);
//! assert!((m[0] - 1.0e-6).abs() <= 2.44e-9 / 2.0 + 1e-18);
//! ```

use crate::params;

/// Sensor state.
#[derive(Clone, Debug)]
pub struct Sensor {
    resolution: f64,
    baseline: f64,
    noise: f64,
    delay: bool,
    rng: u64,
    previous: Option<[f64; 3]>,
}

impl Sensor {
    /// From the sensor parameters.
    pub fn new(p: &params::Sensor) -> Self {
        Self {
            resolution: p.resolution,
            baseline: p.yaw_baseline,
            noise: p.noise,
            delay: p.delay,
            rng: p.seed,
            previous: None,
        }
    }

    fn normal(&mut self) -> f64 {
        let mut next = || {
            self.rng = self.rng.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.rng;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        let (u1, u2) = (next().max(1e-300), next());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    fn read(&mut self, v: f64) -> f64 {
        let noisy = if self.noise > 0.0 {
            v + self.noise * self.normal()
        } else {
            v
        };
        (noisy / self.resolution).round() * self.resolution
    }

    /// Measures the true pose `(x, y, phi)`.
    pub fn measure(&mut self, pose: [f64; 3]) -> [f64; 3] {
        let x = self.read(pose[0]);
        let half = 0.5 * self.baseline * pose[2].sin();
        let y1 = self.read(pose[1] + half);
        let y2 = self.read(pose[1] - half);
        let phi = ((y1 - y2) / self.baseline).clamp(-1.0, 1.0).asin();
        let now = [x, 0.5 * (y1 + y2), phi];
        if self.delay {
            self.previous.replace(now).unwrap_or(now)
        } else {
            now
        }
    }
}
