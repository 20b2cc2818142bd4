//! The three observer implementations of the closed loop.
//!
//! * [`ObserverKind::Discrete`]: the exact ZOH current observer (7) of
//!   `observer_design::discrete`, corrected with the sampled measurement;
//! * [`ObserverKind::GpiPlus`]: GPI with integral injection (the paper's \[14\]): the
//!   observer is fed the running (trapezoidal) integral of the measured position, one more
//!   integrator in its model, all `m + 3` poles at `-w_o`, which low-passes measurement noise;
//! * [`ObserverKind::Continuous`]: the continuous-time observer (7),
//!   `eta^' = A_e eta^ + B_e tau + L (y(t) - C_e eta^)`, integrated together with the plant by
//!   the same RK4 substeps and fed the quantized position at every RK stage.

use observer_design::discrete::axis_discrete;
use observer_design::observer::DiscreteObserver;
use observer_design::placement::chain_gains;
use observer_design::PoleSet;
use serde::{Deserialize, Serialize};

/// Which observer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObserverKind {
    /// exact ZOH current observer
    Discrete,
    /// GPI with integral injection
    GpiPlus,
    /// continuous-time (7) integrated with the plant
    Continuous,
}

/// The continuous-time observer (7) for `axes` chains of dimension `n = m + 2`, state in
/// per-axis layout. Buffers are allocated once.
#[derive(Clone, Debug)]
pub struct ContinuousObserver {
    axes: usize,
    n: usize,
    gains: Vec<f64>,
    beta: Vec<f64>,
    /// the estimate
    pub x: Vec<f64>,
}

impl ContinuousObserver {
    /// Bandwidth design: all poles at `-w_o`.
    pub fn new(
        order: usize,
        w_o: f64,
        beta: &[f64],
    ) -> Result<Self, observer_design::poles::PoleError> {
        let n = order + 2;
        let l = chain_gains(&PoleSet::bandwidth(n, w_o)?);
        Ok(Self {
            axes: beta.len(),
            n,
            gains: l,
            beta: beta.to_vec(),
            x: vec![0.0; beta.len() * n],
        })
    }

    /// `d/dt eta^` into `out` for the measurement `y` and input `u`.
    pub fn derivative(&self, x: &[f64], y: [f64; 3], u: [f64; 3], out: &mut [f64]) {
        let n = self.n;
        for a in 0..self.axes {
            let xa = &x[a * n..(a + 1) * n];
            let oa = &mut out[a * n..(a + 1) * n];
            let innov = y[a] - xa[0];
            for i in 0..n {
                oa[i] = if i + 1 < n { xa[i + 1] } else { 0.0 } + self.gains[i] * innov;
            }
            oa[1] += self.beta[a] * u[a];
        }
    }

    /// Position, velocity and disturbance estimates of an axis.
    pub fn estimate(&self, axis: usize) -> (f64, f64, f64) {
        let b = axis * self.n;
        (self.x[b], self.x[b + 1], self.x[b + 2])
    }
}

/// The GPI+ observer: a discrete observer on the chain `z, q, q', xi, ...` fed the
/// trapezoidal integral of the measured position.
#[derive(Clone, Debug)]
pub struct GpiPlus {
    /// the observer on the integrated output
    pub observer: DiscreteObserver,
    z: [f64; 3],
    last_y: Option<[f64; 3]>,
    t: f64,
}

impl GpiPlus {
    /// Bandwidth design: `m + 3` poles at `-w_o` per axis.
    pub fn new(order: usize, w_o: f64, beta: &[f64], t: f64) -> Result<Self, String> {
        let poles = PoleSet::bandwidth(order + 3, w_o).map_err(|e| e.to_string())?;
        let d = axis_discrete(&poles, t).map_err(|e| e.to_string())?;
        let gains = vec![d.gains; beta.len()];
        let observer =
            DiscreteObserver::integral_injection(&gains, beta, t).map_err(|e| e.to_string())?;
        Ok(Self {
            observer,
            z: [0.0; 3],
            last_y: None,
            t,
        })
    }

    /// Correction with the new measurement `y[k]` (integrated first).
    pub fn correct(&mut self, y: [f64; 3]) {
        if let Some(prev) = self.last_y {
            for a in 0..3 {
                self.z[a] += 0.5 * self.t * (y[a] + prev[a]);
            }
        }
        self.last_y = Some(y);
        self.observer.correct(&self.z).expect("three axes");
    }
}
