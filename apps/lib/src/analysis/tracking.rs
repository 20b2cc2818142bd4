//! The tracking error of a move predicted by the linear sampled loop: the loop
//! ([`ClosedLoop`], sampled) driven by the reference's position and velocity at the samples
//! and its acceleration at mid-interval (what the sampled law's feed-forward takes), from
//! rest at the reference's start (the loop has no position spring, so only
//! `q_ref - q_ref(0)` matters).
//!
//! This is the error the lag, the delay, the damping and the input-gain error `eps` cause
//! along the move; sensor noise and the forces of [`super::forcing`] add to it in power,
//! as they are uncorrelated with it.
//!
//! ```
//! use geso::analysis::{loop_model::AxisLoop, tracking::move_error};
//! use stage_model::trajectory::Trajectory;
//! // at rest: no error
//! struct Rest;
//! impl Trajectory for Rest {
//!     fn eval(&self, _t: f64) -> stage_model::trajectory::Reference {
//!         stage_model::trajectory::Reference { d: [[0.0; 3]; stage_model::trajectory::ORDERS] }
//!     }
//!     fn end(&self) -> f64 { 0.1 }
//! }
//! let cl = AxisLoop::paper(1.0, None).unwrap().sampled().unwrap();
//! assert_eq!(move_error(&cl, &Rest, 0).unwrap().rms, 0.0);
//! ```

use super::loop_model::{ClosedLoop, LoopError};
use serde::Serialize;
use stage_model::trajectory::Trajectory;

/// The predicted error of a move.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MoveError {
    /// RMS of `q - q_ref` at the samples (m)
    pub rms: f64,
    /// largest `|q - q_ref|` at the samples (m)
    pub max: f64,
    /// samples
    pub samples: usize,
}

/// The most samples a prediction runs (as a run of `geso simulate`).
pub const MAX_SAMPLES: usize = 6_000_000;

/// The move's error on axis `axis` of `traj` (its entry of `(x, y, phi)`) in the sampled
/// loop `cl`, over the samples `k T <= traj.end()`.
pub fn move_error(
    cl: &ClosedLoop,
    traj: &dyn Trajectory,
    axis: usize,
) -> Result<MoveError, LoopError> {
    let Some(t) = cl.sample_time else {
        return Err(LoopError::Parameter {
            name: "loop",
            value: 0.0,
            rule: "the move's prediction needs the sampled loop",
        });
    };
    let steps = (traj.end() / t).floor();
    if !(steps.is_finite() && steps >= 0.0 && steps < MAX_SAMPLES as f64) {
        return Err(LoopError::Parameter {
            name: "samples",
            value: steps,
            rule: "a move's prediction takes at most 6e6 samples",
        });
    }
    let n = cl.a.nrows();
    let a: Vec<f64> = (0..n * n).map(|k| cl.a[(k / n, k % n)]).collect();
    let b: Vec<[f64; 3]> = (0..n)
        .map(|i| [cl.b[(i, 0)], cl.b[(i, 1)], cl.b[(i, 2)]])
        .collect();
    let c: Vec<f64> = (0..n).map(|j| cl.c[(0, j)]).collect();
    let dd = [cl.d[(0, 0)], cl.d[(0, 1)], cl.d[(0, 2)]];
    let start = traj.eval(0.0).d[0][axis];
    let mut z = vec![0.0; n];
    let mut next = vec![0.0; n];
    let (mut sum, mut max) = (0.0f64, 0.0f64);
    let samples = steps as usize + 1;
    for k in 0..samples {
        let tk = k as f64 * t;
        let r = traj.eval(tk);
        let w = [
            r.d[0][axis] - start,
            r.d[1][axis],
            traj.eval(tk + 0.5 * t).d[2][axis],
        ];
        let e: f64 = c.iter().zip(&z).map(|(c, z)| c * z).sum::<f64>()
            + dd[0] * w[0]
            + dd[1] * w[1]
            + dd[2] * w[2];
        sum += e * e;
        max = max.max(e.abs());
        for i in 0..n {
            let row = &a[i * n..(i + 1) * n];
            next[i] = row.iter().zip(&z).map(|(a, z)| a * z).sum::<f64>()
                + b[i][0] * w[0]
                + b[i][1] * w[1]
                + b[i][2] * w[2];
        }
        std::mem::swap(&mut z, &mut next);
        if !e.is_finite() {
            break;
        }
    }
    Ok(MoveError {
        rms: (sum / samples as f64).sqrt(),
        max,
        samples,
    })
}
