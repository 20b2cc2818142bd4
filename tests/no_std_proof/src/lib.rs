//! Proof that the generated observer code needs only `core`: this crate is `#![no_std]`,
//! derives the paper's observer in `f64` and `f32`, and runs the disturbance-compensated
//! control step of (10) on top of it. It builds on the host as part of the workspace; any
//! use of `std` in the generated code would fail to compile here.

#![no_std]

use gpio_macros::Geso;

/// The paper's observer: m = 5, axes x, y, phi, 10 kHz, `f64`.
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct StageObserver {
    x: [[f64; 7]; 3],
}

/// The same design in `f32` with the scaled state (for an FPU without doubles).
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct StageObserverF32 {
    x: [[f32; 7]; 3],
}

/// One controller sample of law (10) without saturation: `correct(y)`, the force
/// `tau = M (q''^r + kd (q'^r - q'^) + kp (q^r - q^) - xi^)`, `predict(tau)`.
pub fn control_step(
    obs: &mut StageObserver,
    y: [f64; 3],
    reference: [[f64; 3]; 3],
    gains: (f64, f64),
) -> [f64; 3] {
    const MASS: [f64; 3] = [8.0, 8.0, 0.1];
    obs.correct(y);
    let (kp, kd) = gains;
    let (q_hat, qd_hat, xi_hat) = (obs.positions(), obs.velocities(), obs.disturbances());
    let mut tau = [0.0; 3];
    for a in 0..3 {
        let [q, qd, qdd] = reference[a];
        tau[a] = MASS[a] * (qdd + kd * (qd - qd_hat[a]) + kp * (q - q_hat[a]) - xi_hat[a]);
    }
    obs.predict(tau);
    tau
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compensates_a_constant_force() {
        // plant q'' = tau / M + f with f = 0.2 m/s^2 on y, exact ZOH integration
        let mut obs = StageObserver::new([[0.0; 7]; 3]);
        let (mut q, mut qd) = ([0.0_f64; 3], [0.0_f64; 3]);
        let t = StageObserver::SAMPLE_TIME;
        let w = 4.0 * core::f64::consts::PI;
        for _ in 0..20_000 {
            let tau = control_step(&mut obs, q, [[0.0; 3]; 3], (w * w, 1.4 * w));
            for a in 0..3 {
                let m = [8.0, 8.0, 0.1][a];
                let acc = tau[a] / m + if a == 1 { 0.2 } else { 0.0 };
                q[a] += qd[a] * t + 0.5 * acc * t * t;
                qd[a] += acc * t;
            }
        }
        assert!((obs.disturbance(1, 0).unwrap() - 0.2).abs() < 1e-9);
        assert!(q[1].abs() < 1e-9, "{}", q[1]);
        let mut small = StageObserverF32::new([[0.0; 7]; 3]);
        small.correct([0.0; 3]);
        small.predict([0.0; 3]);
        assert_eq!(small.position(0), Some(0.0));
        assert_eq!(small.position(3), None);
    }
}
