//! The runtime discrete GESO: any order, any number of axes, no allocation per sample.
//!
//! The update order is the current-observer contract of [`crate::discrete`]:
//! [`DiscreteObserver::correct`] with `y[k]`, compute the control from the estimate, then
//! [`DiscreteObserver::predict`] with the *applied* (saturated) input `u[k]`.
//!
//! ```
//! use observer_design::{Design, DesignSpec};
//! let spec = DesignSpec { order: 2, axes: 1, bandwidth: Some(200.0), sample_time: Some(1e-3),
//!                         input_gain: vec![1.0], ..DesignSpec::default() };
//! let design = Design::new(&spec).unwrap();
//! let mut obs = design.observer().unwrap();
//! // The plant q'' = 1 (a constant disturbance of 1 and no input), sampled exactly.
//! for k in 0..2000 {
//!     let t = k as f64 * 1e-3;
//!     obs.correct(&[0.5 * t * t]).unwrap();
//!     obs.predict(&[0.0]).unwrap();
//! }
//! obs.correct(&[0.5 * 2.0 * 2.0]).unwrap();
//! assert!((obs.velocity(0).unwrap() - 2.0).abs() < 1e-6);
//! assert!((obs.disturbance(0, 0).unwrap() - 1.0).abs() < 1e-6);
//! assert_eq!(obs.disturbance(0, 2), None); // m = 2: xi and xi' only
//! ```

/// Errors of the runtime observer.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ObserverError {
    /// A slice has the wrong length.
    #[error("{what} has {got} entries, the observer has {expected} axes")]
    Dimension {
        /// which argument
        what: &'static str,
        /// expected length
        expected: usize,
        /// given length
        got: usize,
    },
    /// The gains, input gains and sample time do not describe an observer.
    #[error("cannot build an observer: {detail}")]
    Invalid {
        /// what is wrong
        detail: String,
    },
    /// The design has no discrete part.
    #[error("the design has no sample time: give one to get a discrete observer")]
    NoSampleTime,
    /// The initial state has the wrong length.
    #[error("the initial estimate has {got} entries, expected axes * (m + 2) = {expected}")]
    InitialState {
        /// expected
        expected: usize,
        /// given
        got: usize,
    },
}

/// A discrete-time GESO in current-observer form. Storage is per axis: `x[a * n + i]` is
/// `eta_{i+1}` of axis `a` (`n = m + 2`).
///
/// Per sample: `correct(y[k])`, read the estimates, then `predict(u[k])` with the input
/// actually applied. Nothing is allocated after construction.
///
/// ```
/// use observer_design::discrete::axis_discrete;
/// use observer_design::observer::DiscreteObserver;
/// use observer_design::PoleSet;
/// // m = 1 (a constant disturbance), poles at -50 rad/s, 1 kHz, beta = 1 (a 1 kg mass)
/// let poles = PoleSet::bandwidth(3, 50.0).unwrap();
/// let l_c = axis_discrete(&poles, 1e-3).unwrap().gains;
/// let mut obs = DiscreteObserver::new(&[l_c], &[1.0], 1e-3).unwrap();
/// // the mass at rest under an unknown 2 N force: q = t^2, measured exactly
/// for k in 0..1000 {
///     let t = k as f64 * 1e-3;
///     obs.correct(&[t * t]).unwrap();
///     obs.predict(&[0.0]).unwrap();
/// }
/// assert!((obs.disturbance(0, 0).unwrap() - 2.0).abs() < 1e-6);
/// assert_eq!(obs.disturbance(0, 1), None); // m = 1: no derivative estimate
/// assert!(obs.correct(&[0.0, 0.0]).is_err()); // one axis, not two
/// ```
#[derive(Clone, Debug)]
pub struct DiscreteObserver {
    axes: usize,
    n: usize,
    /// `T^k / k!`, `k = 0..n`.
    phi: Vec<f64>,
    /// ZOH input column per axis, flattened (`beta_a T^(j-i+1)/(j-i+1)!` for the input state
    /// `j`).
    gamma: Vec<f64>,
    /// index of the position in each axis' state (0, or 1 with integral injection)
    offset: usize,
    /// `L_c` per axis, flattened.
    gains: Vec<f64>,
    x: Vec<f64>,
    scratch: Vec<f64>,
}

impl DiscreteObserver {
    /// Builds an observer from per-axis current gains `L_c` (`m + 2` each), input gains and
    /// the sample time; the estimate starts at zero.
    pub fn new(gains: &[Vec<f64>], input_gain: &[f64], t: f64) -> Result<Self, ObserverError> {
        Self::build(gains, input_gain, t, 0)
    }

    /// GPI with integral injection (GPI+, the paper's reference \[14\]): the measured output
    /// is the running integral `z = int y dt` of the position, the model gets one more
    /// integrator in front (`z, q, q', xi, ...`, `m + 3` states per axis, the input acting on
    /// `q'`), and `gains` (`m + 3` per axis) are designed for that chain. Feed `correct` with
    /// `z[k]`; the accessors read position, velocity and disturbance as usual.
    pub fn integral_injection(
        gains: &[Vec<f64>],
        input_gain: &[f64],
        t: f64,
    ) -> Result<Self, ObserverError> {
        Self::build(gains, input_gain, t, 1)
    }

    fn build(
        gains: &[Vec<f64>],
        input_gain: &[f64],
        t: f64,
        offset: usize,
    ) -> Result<Self, ObserverError> {
        let invalid = |detail: String| Err(ObserverError::Invalid { detail });
        let axes = gains.len();
        if axes == 0 {
            return invalid("no axes".into());
        }
        let n = gains[0].len();
        if n < 3 + offset || gains.iter().any(|g| g.len() != n) {
            return invalid(format!(
                "every axis needs the same number (>= 3) of gains, got {:?}",
                gains.iter().map(Vec::len).collect::<Vec<_>>()
            ));
        }
        if input_gain.len() != axes {
            return invalid(format!("{} input gains for {axes} axes", input_gain.len()));
        }
        if !(t.is_finite() && t > 0.0) {
            return invalid(format!("sample time {t} must be a finite number > 0"));
        }
        if gains
            .iter()
            .flatten()
            .chain(input_gain)
            .any(|v| !v.is_finite())
        {
            return invalid("gains must be finite".into());
        }
        let mut phi = vec![1.0; n];
        for k in 1..n {
            phi[k] = phi[k - 1] * t / k as f64;
        }
        Ok(Self {
            axes,
            n,
            phi,
            gamma: input_gain
                .iter()
                .flat_map(|b| {
                    // the input drives state `offset + 1`: entry i gets b T^(j-i+1)/(j-i+1)!
                    let j = offset + 1;
                    (0..n).map(move |i| {
                        if i > j {
                            return 0.0;
                        }
                        let p = j - i + 1;
                        b * (1..=p).fold(1.0, |acc, k| acc * t / k as f64)
                    })
                })
                .collect(),
            offset,
            gains: gains.iter().flatten().copied().collect(),
            x: vec![0.0; axes * n],
            scratch: vec![0.0; n],
        })
    }

    /// Number of axes.
    pub fn axes(&self) -> usize {
        self.axes
    }
    /// Extended dimension per axis, `m + 2`.
    pub fn axis_dim(&self) -> usize {
        self.n
    }

    /// Measurement update with `y[k]`: `eta^ = eta- + L_c (y - C eta-)`.
    pub fn correct(&mut self, y: &[f64]) -> Result<(), ObserverError> {
        self.check(y, "y")?;
        let n = self.n;
        for a in 0..self.axes {
            let x = &mut self.x[a * n..(a + 1) * n];
            let innov = y[a] - x[0];
            for (xi, li) in x.iter_mut().zip(&self.gains[a * n..(a + 1) * n]) {
                *xi += li * innov;
            }
        }
        Ok(())
    }

    /// Time update with the applied input `u[k]`: `eta- = Phi eta^ + Gamma u`.
    pub fn predict(&mut self, u: &[f64]) -> Result<(), ObserverError> {
        self.check(u, "u")?;
        let n = self.n;
        for a in 0..self.axes {
            let x = &mut self.x[a * n..(a + 1) * n];
            for i in 0..n {
                let mut s = 0.0;
                for j in i..n {
                    s += self.phi[j - i] * x[j];
                }
                self.scratch[i] = s;
            }
            x.copy_from_slice(&self.scratch);
            for (xi, g) in x.iter_mut().zip(&self.gamma[a * n..(a + 1) * n]) {
                *xi += g * u[a];
            }
        }
        Ok(())
    }

    fn check(&self, v: &[f64], what: &'static str) -> Result<(), ObserverError> {
        if v.len() != self.axes {
            return Err(ObserverError::Dimension {
                what,
                expected: self.axes,
                got: v.len(),
            });
        }
        Ok(())
    }

    /// Replaces the estimate (bumpless re-initialization), in per-axis layout.
    pub fn reset(&mut self, estimate: &[f64]) -> Result<(), ObserverError> {
        if estimate.len() != self.x.len() {
            return Err(ObserverError::InitialState {
                expected: self.x.len(),
                got: estimate.len(),
            });
        }
        self.x.copy_from_slice(estimate);
        Ok(())
    }

    /// The whole estimate, per-axis layout.
    pub fn state(&self) -> &[f64] {
        &self.x
    }
    /// Component `i` of an axis' chain (`q, q', xi, ...`); `None` out of range.
    fn component(&self, axis: usize, i: usize) -> Option<f64> {
        let at = self.offset.checked_add(i).filter(|at| *at < self.n)?;
        (axis < self.axes).then(|| self.x[axis * self.n + at])
    }
    /// Position estimate of an axis; `None` when `axis` is not one.
    pub fn position(&self, axis: usize) -> Option<f64> {
        self.component(axis, 0)
    }
    /// Velocity estimate of an axis; `None` when `axis` is not one.
    pub fn velocity(&self, axis: usize) -> Option<f64> {
        self.component(axis, 1)
    }
    /// Estimate of `xi^(k)` of an axis (`k = 0` is the disturbance itself); `None` unless
    /// `k < m` and `axis` is one.
    pub fn disturbance(&self, axis: usize, k: usize) -> Option<f64> {
        self.component(axis, k.checked_add(2)?)
    }
}
