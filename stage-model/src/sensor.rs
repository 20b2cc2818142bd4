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
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

/// `x.round()` (half away from zero) without the library call that baseline x86-64 makes
/// of it: truncation by integer conversion, then one step where the remainder, which is
/// exact for `|x| < 2^52`, reaches a half. Larger or non-finite `x` take `f64::round`.
#[inline]
fn round(x: f64) -> f64 {
    if !(x.abs() < 4_503_599_627_370_496.0) {
        return x.round();
    }
    let t = x as i64 as f64;
    let r = x - t;
    let rounded = if r >= 0.5 {
        t + 1.0
    } else if r <= -0.5 {
        t - 1.0
    } else {
        t
    };
    // the integer conversion drops the sign of a zero result
    rounded.copysign(x)
}

/// Sensor state.
#[derive(Clone, Debug)]
pub struct Sensor {
    resolution: f64,
    baseline: f64,
    noise: f64,
    delay: bool,
    rng: Xoshiro256PlusPlus,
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
            rng: Xoshiro256PlusPlus::seed_from_u64(p.seed),
            previous: None,
        }
    }

    fn normal(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }

    fn read(&mut self, v: f64) -> f64 {
        let noisy = if self.noise > 0.0 {
            v + self.noise * self.normal()
        } else {
            v
        };
        round(noisy / self.resolution) * self.resolution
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

#[cfg(test)]
mod tests {
    #[test]
    fn round_is_the_library_round() {
        let mut cases = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(5);
        for _ in 0..10_000 {
            let u: f64 = rng.random();
            cases.push((u - 0.5) * 1e7);
            cases.push((u - 0.5) * 10.0);
        }
        for x in cases {
            assert_eq!(super::round(x).to_bits(), x.round().to_bits(), "{x}");
        }
        assert!(super::round(f64::NAN).is_nan());
    }
}
