//! The control loop as firmware writes it: the observer derived at compile time from the
//! design file `user-axis/design.json` (f32, no allocation, `no_std`-ready), law (10) with the
//! interval-average compensation, and a fixed-rate loop. The "hardware" here is the
//! simulated axis of `user-axis/axis.toml`; on a controller the two calls marked below read
//! the encoder and write the current command.
//!
//! `cargo run --release -p geso-examples --example firmware_loop`

use geso::plant::single_axis::SingleAxis;
use geso::plant::Plant;
use gpio_macros::Geso;
use stage_model::trajectory::{PointToPoint, Trajectory};

/// The axis observer: m = 5, poles at -300 rad/s, 10 kHz, beta = 1 / 2 kg, from the file.
#[derive(Geso)]
#[geso(design = "user-axis/design.json")]
struct AxisObserver {
    x: [[f32; 7]; 1],
}

/// Law (10) for one axis: `u = M (q''^r - k_d (q'^ - q'^r) - k_p (q^ - q^r) - xi^)`.
struct Law {
    mass: f32,
    kp: f32,
    kd: f32,
    limit: f32,
}

impl Law {
    fn force(&self, r: [f32; 3], q: f32, qd: f32, xi: f32) -> f32 {
        let v = r[2] - self.kd * (qd - r[1]) - self.kp * (q - r[0]);
        (self.mass * (v - xi)).clamp(-self.limit, self.limit)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    run().map(|_| ())
}

/// Runs the example; the peak tracking error after the first 50 ms (m).
pub fn run() -> Result<f64, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(geso_examples::data_dir().join("axis.toml"))?;
    let mut hardware = SingleAxis::from_toml(&text)?;
    let substeps = hardware.default_substeps(f64::from(AxisObserver::SAMPLE_TIME));
    let reference = PointToPoint {
        from: [0.0; 3],
        to: [0.01, 0.0, 0.0],
        start: 0.05,
        duration: 0.2,
    };
    let w0 = 4.0 * std::f32::consts::PI;
    let law = Law {
        mass: 1.0 / AxisObserver::INPUT_GAIN[0],
        kp: w0 * w0,
        kd: 2.0 * 0.7 * w0,
        limit: 60.0,
    };
    let ts = AxisObserver::SAMPLE_TIME;
    let mut observer = AxisObserver::new([[0.0; 7]; 1]);
    let mut worst = 0.0_f64;
    let steps = 4000;
    for k in 0..steps {
        let t = k as f64 * f64::from(ts);
        // --- the encoder read of the interrupt handler
        let y = hardware.measure()[0] as f32;
        observer.correct([y]);
        let (q, qd) = (
            observer.position(0).unwrap_or(0.0),
            observer.velocity(0).unwrap_or(0.0),
        );
        // the disturbance averaged over the coming hold interval: xi + xi' T/2 + xi'' T^2/6
        let mut xi = 0.0;
        let mut w = 1.0;
        for j in 0..AxisObserver::ORDER {
            xi += w * observer.disturbance(0, j).unwrap_or(0.0);
            w *= ts / (j + 2) as f32;
        }
        let m = reference.motion(t);
        let ff = reference.motion(t + 0.5 * f64::from(ts))[2][0];
        let r = [m[0][0] as f32, m[1][0] as f32, ff as f32];
        let u = law.force(r, q, qd, xi);
        // --- the current command of the interrupt handler
        let applied = hardware.command([f64::from(u), 0.0, 0.0], [f64::from(y), 0.0, 0.0])?;
        observer.predict([applied.force[0] as f32]);
        hardware.advance(f64::from(ts), substeps);
        if t >= 0.05 {
            worst = worst.max((hardware.position()[0] - m[0][0]).abs());
        }
    }
    println!(
        "{steps} samples at {:.0} kHz: peak tracking error {worst:.3e} m with the f32 observer",
        1e-3 / f64::from(ts)
    );
    Ok(worst)
}
