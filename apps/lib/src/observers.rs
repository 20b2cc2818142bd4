//! The three observer implementations of the closed loop.
//!
//! * [`ObserverKind::Discrete`]: the exact ZOH current observer (7) of
//!   `observer_design::discrete`, corrected with the sampled measurement; for the paper's
//!   design (m = 5, w_o = 300 rad/s, 10 kHz, the default stage's masses) the closed loop
//!   runs the unrolled code of [`PaperGeso`], derived at compile time, and otherwise the
//!   runtime observer ([`SampledGeso`] picks);
//! * [`ObserverKind::GpiPlus`]: GPI with integral injection (the paper's \[14\]): the
//!   observer is fed the running (trapezoidal) integral of the measured position, one more
//!   integrator in its model, all `m + 3` poles at `-w_o`, which low-passes measurement noise;
//! * [`ObserverKind::Continuous`]: the continuous-time observer (7),
//!   `eta^' = A_e eta^ + B_e tau + L (y(t) - C_e eta^)`, integrated together with the plant by
//!   the same RK4 substeps and fed the quantized position at every RK stage.

use gpio_macros::Geso;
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

/// The paper's observer, generated at compile time by `#[derive(Geso)]`: m = 5, axes x, y
/// and phi, all poles at -300 rad/s, 10 kHz, `beta = 1/8 kg, 1/8 kg, 1/0.1 kg m^2` (the
/// default stage of `stage-model/params/default.toml`).
#[derive(Clone, Copy, Debug, Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct PaperGeso {
    x: [[f64; 7]; 3],
}

/// The discrete GESO of the closed loop: the generated [`PaperGeso`] when a design equals
/// its compile-time design, the runtime observer otherwise. Both have the same contract:
/// `correct(y)`, read the estimates, `predict(applied)`.
#[derive(Clone, Debug)]
pub enum SampledGeso {
    /// unrolled code derived at compile time
    Generated(PaperGeso),
    /// `observer_design::observer::DiscreteObserver`
    Runtime(DiscreteObserver),
}

impl SampledGeso {
    /// The generated observer if the design given by its current-observer gains `L_c` per
    /// axis (what `observer_design::discrete::axis_discrete` gives), input gains and sample
    /// time is the compile-time one (same order, axes, sample time, input gains and gains to
    /// 1e-12 relative) and `allow_generated`, else the runtime observer of those gains.
    pub fn for_gains(
        order: usize,
        gains: &[Vec<f64>],
        input_gain: &[f64],
        sample_time: f64,
        allow_generated: bool,
    ) -> Result<Self, observer_design::observer::ObserverError> {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(f64::MIN_POSITIVE);
        let same = order == PaperGeso::ORDER
            && gains.len() == PaperGeso::AXES
            && input_gain.len() == PaperGeso::AXES
            && close(sample_time, PaperGeso::SAMPLE_TIME)
            && input_gain
                .iter()
                .zip(PaperGeso::INPUT_GAIN)
                .all(|(a, b)| close(*a, b))
            && gains.iter().zip(PaperGeso::GAINS).all(|(la, lb)| {
                la.len() == lb.len() && la.iter().zip(lb).all(|(a, b)| close(*a, b))
            });
        Ok(if same && allow_generated {
            Self::Generated(PaperGeso::new([[0.0; 7]; 3]))
        } else {
            Self::Runtime(DiscreteObserver::new(gains, input_gain, sample_time)?)
        })
    }

    /// Restarts the observer at the position estimates `pose`, velocity and disturbance
    /// estimates zero.
    pub fn start_at(&mut self, pose: [f64; 3]) {
        match self {
            Self::Generated(g) => g.reset(pose.map(|q| {
                let mut x = [0.0; 7];
                x[0] = q;
                x
            })),
            Self::Runtime(r) => {
                let n = r.axis_dim();
                let mut x = vec![0.0; r.state().len()];
                for (a, q) in pose.iter().enumerate().take(r.axes()) {
                    x[a * n] = *q;
                }
                r.reset(&x).expect("the observer's own state length");
            }
        }
    }

    /// Whether this is the generated code.
    pub fn is_generated(&self) -> bool {
        matches!(self, Self::Generated(_))
    }

    /// Number of axes (1..=3; entries of `y` and `u` past them are ignored).
    pub fn axes(&self) -> usize {
        match self {
            Self::Generated(_) => PaperGeso::AXES,
            Self::Runtime(r) => r.axes().min(3),
        }
    }

    /// Measurement update.
    pub fn correct(&mut self, y: [f64; 3]) {
        match self {
            Self::Generated(g) => g.correct(y),
            Self::Runtime(r) => {
                let axes = r.axes().min(3);
                r.correct(&y[..axes]).expect("the observer's own axes")
            }
        }
    }

    /// Time update with the applied input.
    pub fn predict(&mut self, u: [f64; 3]) {
        match self {
            Self::Generated(g) => g.predict(u),
            Self::Runtime(r) => {
                let axes = r.axes().min(3);
                r.predict(&u[..axes]).expect("the observer's own axes")
            }
        }
    }

    /// Position, velocity and disturbance estimates of `axis`.
    pub fn estimate(&self, axis: usize) -> (f64, f64, f64) {
        (
            self.position(axis),
            self.velocity(axis),
            self.disturbance(axis, 0),
        )
    }

    /// Position estimate of `axis` (0 for an axis past the third).
    pub fn position(&self, axis: usize) -> f64 {
        match self {
            Self::Generated(g) => g.position(axis),
            Self::Runtime(r) => r.position(axis),
        }
        .unwrap_or(0.0)
    }

    /// Velocity estimate of `axis` (0 for an axis past the third).
    pub fn velocity(&self, axis: usize) -> f64 {
        match self {
            Self::Generated(g) => g.velocity(axis),
            Self::Runtime(r) => r.velocity(axis),
        }
        .unwrap_or(0.0)
    }

    /// Estimate of the `k`-th derivative of the disturbance of `axis` (0 for `k >= m`).
    pub fn disturbance(&self, axis: usize, k: usize) -> f64 {
        match self {
            Self::Generated(g) => g.disturbance(axis, k),
            Self::Runtime(r) => r.disturbance(axis, k),
        }
        .unwrap_or(0.0)
    }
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

    /// Restarts at the position estimates `pose`, velocity and disturbance estimates zero.
    pub fn start_at(&mut self, pose: [f64; 3]) {
        self.x.fill(0.0);
        for (a, q) in pose.iter().enumerate().take(self.axes) {
            self.x[a * self.n] = *q;
        }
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

    /// Estimate of the `k`-th derivative of the disturbance of `axis` (0 for `k >= m`).
    pub fn disturbance(&self, axis: usize, k: usize) -> f64 {
        if k + 2 < self.n {
            self.x[axis * self.n + 2 + k]
        } else {
            0.0
        }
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

    /// Restarts at the position estimates `pose`: the integral of the position and its
    /// estimate start at zero, as do the velocity and disturbance estimates.
    pub fn start_at(&mut self, pose: [f64; 3]) {
        let n = self.observer.axis_dim();
        let mut x = vec![0.0; self.observer.state().len()];
        for (a, q) in pose.iter().enumerate().take(self.observer.axes()) {
            x[a * n + 1] = *q;
        }
        self.observer
            .reset(&x)
            .expect("the observer's own state length");
        self.z = [0.0; 3];
        self.last_y = None;
    }

    /// Correction with the new measurement `y[k]` (integrated first).
    pub fn correct(&mut self, y: [f64; 3]) {
        if let Some(prev) = self.last_y {
            for a in 0..3 {
                self.z[a] += 0.5 * self.t * (y[a] + prev[a]);
            }
        }
        self.last_y = Some(y);
        let axes = self.observer.axes().min(3);
        self.observer
            .correct(&self.z[..axes])
            .expect("the observer's own axes");
    }

    /// Time update with the applied input.
    pub fn predict(&mut self, u: [f64; 3]) {
        let axes = self.observer.axes().min(3);
        self.observer
            .predict(&u[..axes])
            .expect("the observer's own axes");
    }
}
