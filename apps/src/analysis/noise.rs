//! The RMS position error and force that white sensor noise causes in the sampled loop,
//! exactly, from the Stein equation of the closed loop.
//!
//! With `nu[k]` independent, zero mean, standard deviation `sigma`, the stationary state
//! covariance of `z[k+1] = A z[k] + b_nu nu[k]` is the solution of
//!
//! ```text
//! X = A X A^T + sigma^2 b_nu b_nu^T
//! ```
//!
//! (solved by doubling: `X = sum_k A^k Q A^kT`, each step squares `A` and doubles the terms
//! summed, until `A^(2^j)` is below `1e-18` in norm). The output `o = c z + d nu` has the
//! variance `c X c^T + d^2 sigma^2`.
//!
//! ```
//! use geso::analysis::{loop_model::AxisLoop, noise::noise_rms};
//! let cl = AxisLoop::paper(1.0, Some(50e-6)).unwrap().sampled().unwrap();
//! let n = noise_rms(&cl, 1e-9).unwrap();
//! // the loop passes the noise to the position, attenuated, and to the force
//! assert!(n.position > 0.0 && n.position < 1e-9 && n.force > 0.0);
//! ```

use super::loop_model::{ClosedLoop, LoopError};
use faer::Mat;
use serde::Serialize;

/// RMS responses to white sensor noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseRms {
    /// the noise standard deviation (m)
    pub sigma: f64,
    /// RMS true position error (m)
    pub position: f64,
    /// RMS force command (N)
    pub force: f64,
}

/// The RMS position error and force for white sensor noise of standard deviation `sigma`
/// (sampled loops only; the loop must be stable).
pub fn noise_rms(cl: &ClosedLoop, sigma: f64) -> Result<NoiseRms, LoopError> {
    if cl.sample_time.is_none() {
        return Err(LoopError::Parameter {
            name: "noise",
            value: sigma,
            rule: "white sensor noise is defined for the sampled loop only",
        });
    }
    if !(sigma.is_finite() && sigma >= 0.0) {
        return Err(LoopError::Parameter {
            name: "noise",
            value: sigma,
            rule: "must be a finite number >= 0 (m)",
        });
    }
    if !cl.is_stable() {
        return Err(LoopError::Unstable);
    }
    let n = cl.a.nrows();
    let b = Mat::from_fn(n, 1, |i, _| cl.b[(i, 3)] * sigma);
    let mut x = &b * b.transpose();
    let mut a = cl.a.clone();
    for _ in 0..64 {
        x = &x + &a * &x * a.transpose();
        a = &a * &a;
        let norm = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| a[(i, j)].abs())
            .fold(0.0, f64::max);
        if norm < 1e-18 {
            break;
        }
    }
    let variance = |row: usize| {
        let c = Mat::from_fn(1, n, |_, j| cl.c[(row, j)]);
        let v = (&c * &x * c.transpose())[(0, 0)];
        v + (cl.d[(row, 3)] * sigma).powi(2)
    };
    Ok(NoiseRms {
        sigma,
        position: variance(1).max(0.0).sqrt(),
        force: variance(2).max(0.0).sqrt(),
    })
}
