//! Random loops over every documented range of `geso analyze` (the draws the second methods
//! of the eps range and of the margins share): order 1..=12, T in [1e-7, 1e-2] s, w_o in
//! [1e-3, 1e6] rad/s with w_o T <= 10, M in [1e-6, 1e6], D in {0} u [1e-6, 1e6], lag in {0}
//! u [1e-300, 1] s, a sensor delay of 0..=8 samples, both compensations, both controllers,
//! kp in [1e-6, 1e12], kd in [1e-6, 1e6], eps in [1e-3, 1e3].

use geso::analysis::loop_model::AxisLoop;
use geso::control::{Compensation, ControllerKind};
use rand::rngs::Xoshiro256PlusPlus;
use rand::RngExt;

pub fn log_uniform(rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo.ln()..=hi.ln())).exp()
}

/// One loop drawn over every documented range (see the module docs).
pub fn random_loop(rng: &mut Xoshiro256PlusPlus) -> AxisLoop {
    let t = log_uniform(rng, 1e-7, 1e-2);
    let lag = match rng.random_range(0..8) {
        0 | 1 => None,
        2 => Some(log_uniform(rng, 1e-300, 1e-12)),
        _ => Some(log_uniform(rng, 1e-12, 1.0)),
    };
    AxisLoop {
        order: rng.random_range(1..=12),
        bandwidth: log_uniform(rng, 1e-3, (10.0 / t).min(1e6)),
        poles: None,
        mass: log_uniform(rng, 1e-6, 1e6),
        damping: if rng.random_range(0..8) == 0 {
            0.0
        } else {
            log_uniform(rng, 1e-6, 1e6)
        },
        eps: log_uniform(rng, 1e-3, 1e3),
        lag,
        // none, one sample, or up to a plant file's 8
        measurement_delay: match rng.random_range(0..4) {
            0 | 1 => 0,
            2 => 1,
            _ => rng.random_range(2..=8),
        },
        kp: log_uniform(rng, 1e-6, 1e12),
        kd: log_uniform(rng, 1e-6, 1e6),
        controller: if rng.random_range(0..4) == 0 {
            ControllerKind::Pdff
        } else {
            ControllerKind::Geso
        },
        compensation: if rng.random_range(0..2) == 0 {
            Compensation::Hold
        } else {
            Compensation::Interval
        },
        sample_time: t,
    }
}

/// A loop an engineer would build, drawn at random: order 1..=12, T in [1e-7, 1e-2] s,
/// w_o T in [1e-3, 1], the law's bandwidth w_c = k w_o with k in [0.01, 0.3] (kp = w_c^2,
/// kd = 2 zeta w_c, zeta in [0.5, 1]), M in [1e-6, 1e6], D / M in {0} u [1e-3, 10] w_c, lag
/// in {0} u [1e-3, 1] / w_o, eps in [0.2, 5]; delay, compensation and controller at random.
pub fn engineering_loop(rng: &mut Xoshiro256PlusPlus) -> AxisLoop {
    let mut axis = random_loop(rng);
    let t = axis.sample_time;
    let w_o = log_uniform(rng, 1e-3, 1.0) / t;
    let w_c = log_uniform(rng, 0.01, 0.3) * w_o;
    axis.bandwidth = w_o.min(1e6);
    axis.kp = w_c * w_c;
    axis.kd = 2.0 * rng.random_range(0.5..=1.0) * w_c;
    axis.damping = if rng.random_range(0..4) == 0 {
        0.0
    } else {
        axis.mass * log_uniform(rng, 1e-3, 10.0) * w_c
    };
    axis.lag = (rng.random_range(0..4) != 0).then(|| log_uniform(rng, 1e-3, 1.0) / w_o);
    axis.eps = log_uniform(rng, 0.2, 5.0);
    axis
}
