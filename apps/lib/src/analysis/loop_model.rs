//! The exact linear model of one axis of the closed loop, sampled and continuous.
//!
//! **Plant.** `M q'' + D q' = eps F + d`, with `F` the force of the current loops: `F = u`
//! without the current lag, `tau_i F' = u - F` with it (the commutation of an ideal stage
//! turns the phase currents' first-order lag into a first-order lag of the force). `u` is
//! the force command, held over each sample (ZOH), `d` an input disturbance force (held
//! too). The lag state is kept as `eps F`, so that `eps` enters the model only through the
//! plant's input column. The sampled plant is the exact ZOH discretization
//! `x_p[k+1] = A_p x_p[k] + eps b_u u[k] + b_d d[k]` (matrix exponential of the augmented
//! matrix).
//!
//! **Observer.** The current-form discrete GESO of [`observer_design::discrete`], order `m`,
//! `n = m + 2` states, model gain `1 / M`: `eta^ = (I - L_c C) eta- + L_c y`,
//! `eta-[k+1] = Phi eta^ + Gamma u`, with `y = q + nu` (`nu` the sensor noise).
//!
//! **Law (10)** with the configured compensation `c` (hold: `xi^`; interval: the interval
//! average `sum_j xi^(j) T^j / (j+1)!`; PD+FF: none):
//! `u = M (q''^r_ff + k_p (q^r - q^) + k_d (q'^r - q'^) - c . eta^)`.
//!
//! Eliminating `y`, `eta^` and `u` gives the closed loop
//!
//! ```text
//! z[k+1] = A z[k] + B w[k],  z = (x_p, eta-),  w = (q^r, q'^r, q''^r_ff, nu, d)
//! A(eps) = A_0 + eps b k^T       (b the plant's input column, k^T u's row: rank one)
//! ```
//!
//! with outputs the tracking error `e = q - q^r`, the position `q` and the force `u`.
//!
//! With `measurement_delay = d` the sensor's value is `d` samples old (`y[k] = q[k-d]`, a
//! chain of `d` registers in the plant state), as a plant file's `sensor.delay` makes it
//! (the stage's `sensor.delay` is one sample).
//!
//! **The continuous-time loop of the paper** is the same with observer (7),
//! `eta^' = A_e eta^ + B_e u + L (y - eta^_1)` (the continuous gains of the same poles), law
//! (10) evaluated continuously (compensation `xi^`), and the plant without the hold (and
//! without the measurement delay, which is a sampled-data notion).
//!
//! ```
//! use geso::analysis::loop_model::AxisLoop;
//! let axis = AxisLoop::paper(1.0, None).unwrap();
//! let sampled = axis.sampled().unwrap();
//! // plant (q, q') and the 7 observer states
//! assert_eq!(sampled.a.nrows(), 9);
//! assert!(sampled.spectral_radius() < 1.0);
//! ```

use crate::control::{Compensation, ControllerKind};
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64;
use observer_design::discrete::{axis_discrete, DiscretizeError};
use observer_design::placement::chain_gains;
use observer_design::PoleSet;

/// Errors of the loop model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LoopError {
    /// A parameter out of its range.
    #[error("{name} = {value}: {rule}")]
    Parameter {
        /// the parameter
        name: &'static str,
        /// its value
        value: f64,
        /// the rule it breaks
        rule: &'static str,
    },
    /// The observer design failed.
    #[error("observer design: {0}")]
    Design(String),
    /// An eigenvalue computation failed.
    #[error("the eigenvalues of the closed loop did not converge")]
    Eigen,
    /// A valid question the analysis could not answer to its stated accuracy.
    #[error("{0}")]
    Unresolved(String),
    /// The loop is unstable where a stationary quantity was asked for.
    #[error("the closed loop is unstable: no stationary response exists")]
    Unstable,
}

impl From<DiscretizeError> for LoopError {
    fn from(e: DiscretizeError) -> Self {
        Self::Design(e.to_string())
    }
}

/// A current lag of at most this fraction of the loop's shortest time scale is left out of
/// the model ([`AxisLoop::modelled_lag`]).
pub const NEGLIGIBLE_LAG: f64 = 1e-7;

/// The longest sensor delay the loop models (samples): a plant file's `sensor.delay` range.
pub const MAX_MEASUREMENT_DELAY: usize = 8;

/// One axis of the loop: plant, observer design and law.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisLoop {
    /// observer order m (the model has `m + 2` states)
    pub order: usize,
    /// observer bandwidth `w_o` (rad/s): all poles at `-w_o` (unless `poles` is given)
    pub bandwidth: f64,
    /// explicit observer poles (`m + 2`, stable, conjugate pairs), replacing the bandwidth
    pub poles: Option<PoleSet>,
    /// nominal mass `M` of the model and the law (kg or kg m^2)
    pub mass: f64,
    /// plant damping `D` (N s/m)
    pub damping: f64,
    /// plant input gain over the model's, `eps`
    pub eps: f64,
    /// current-loop time constant `tau_i` (s), `None` = no lag
    pub lag: Option<f64>,
    /// the samples the sensor delivers the position late (`y[k] = q[k-d]`; sampled loop
    /// only), 0..=[`MAX_MEASUREMENT_DELAY`]
    pub measurement_delay: usize,
    /// `k_p` (1/s^2)
    pub kp: f64,
    /// `k_d` (1/s)
    pub kd: f64,
    /// law (10) or PD+FF
    pub controller: ControllerKind,
    /// the disturbance estimate the sampled law subtracts
    pub compensation: Compensation,
    /// sample time `T` (s)
    pub sample_time: f64,
}

/// A linear time-invariant closed loop `z' = A z + B w` (continuous) or `z[k+1] = A z[k] + B
/// w[k]` (sampled), with outputs `o = C z + D w`.
///
/// Inputs `w`, in order: [`INPUTS`]; outputs `o`: [`OUTPUTS`]. The eps-dependence is kept:
/// `A = A_0 + eps b k^T`.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// `A` at the model's `eps`
    pub a: Mat<f64>,
    /// input matrix
    pub b: Mat<f64>,
    /// output matrix
    pub c: Mat<f64>,
    /// feed-through
    pub d: Mat<f64>,
    /// `A` without the plant input (`eps = 0`)
    pub a0: Mat<f64>,
    /// `A_0 - I` for the sampled loop, built without the cancellation of forming it from
    /// `A_0` (the shifted form `z = 1 + delta` keeps the slow poles of a fast sampled loop
    /// accurate: `|z| < 1` iff `Re delta + |delta|^2 / 2 < 0`); `A_0` itself for the
    /// continuous loop
    pub a0_shift: Mat<f64>,
    /// the model's `eps`, at which `a` is taken
    pub eps: f64,
    /// the relative size of what the model leaves out: `tau_i / t_min` of a neglected lag
    /// ([`AxisLoop::modelled_lag`]), else 0; the answers carry it in their uncertainty
    pub neglected: f64,
    /// the plant's input column per unit `eps` (`n x 1`)
    pub b_eps: Mat<f64>,
    /// the force command's row in the state (`1 x n`), `u = k^T z + ...`
    pub k_row: Mat<f64>,
    /// `Some(T)` for the sampled loop, `None` for the continuous one
    pub sample_time: Option<f64>,
    /// the balancing: the state is `z = diag(scale) z_b` with `z_b` the model's own
    /// coordinates (plant `(q, q', [eps F])`, then the observer's)
    pub scale: Vec<f64>,
}

/// The exogenous inputs of [`ClosedLoop`]: reference position, velocity and acceleration
/// (the sampled law takes its acceleration at mid-interval), sensor noise, input
/// disturbance force.
pub const INPUTS: [&str; 5] = ["q_ref", "qd_ref", "qdd_ref", "noise", "disturbance"];
/// The outputs of [`ClosedLoop`]: tracking error `q - q^r`, position `q`, force command `u`.
pub const OUTPUTS: [&str; 3] = ["error", "position", "force"];

impl AxisLoop {
    /// The paper's y axis: m = 5, `w_o = 300` rad/s, 10 kHz, `M = 8` kg, `D = 2` N s/m (the
    /// default stage's lumped damping), `k_p = (4 pi)^2`, `k_d = 2 (0.7) (4 pi)`, interval
    /// compensation; `eps` and the current lag as given.
    pub fn paper(eps: f64, lag: Option<f64>) -> Result<Self, LoopError> {
        let w0 = 4.0 * std::f64::consts::PI;
        let axis = Self {
            order: 5,
            bandwidth: 300.0,
            poles: None,
            mass: 8.0,
            damping: 2.0,
            eps,
            lag,
            measurement_delay: 0,
            kp: w0 * w0,
            kd: 2.0 * 0.7 * w0,
            controller: ControllerKind::Geso,
            compensation: Compensation::Interval,
            sample_time: 1e-4,
        };
        axis.check()?;
        Ok(axis)
    }

    /// Checks every parameter against its range.
    pub fn check(&self) -> Result<(), LoopError> {
        let bad = |name, value: f64, rule| Err(LoopError::Parameter { name, value, rule });
        if !(1..=12).contains(&self.order) {
            return bad("order", self.order as f64, "must be an integer in 1..=12");
        }
        let positive = [
            ("bandwidth", self.bandwidth, "must be in (0, 1e6] rad/s"),
            ("mass", self.mass, "must be a finite number > 0"),
            ("sample_time", self.sample_time, "must be in [1e-7, 1e-2] s"),
            ("kp", self.kp, "must be a finite number > 0"),
            ("kd", self.kd, "must be a finite number > 0"),
        ];
        for (name, value, rule) in positive {
            if !(value.is_finite() && value > 0.0) {
                return bad(name, value, rule);
            }
        }
        if self.bandwidth > 1e6 {
            return bad("bandwidth", self.bandwidth, "must be in (0, 1e6] rad/s");
        }
        if !(1e-7..=1e-2).contains(&self.sample_time) {
            return bad("sample_time", self.sample_time, "must be in [1e-7, 1e-2] s");
        }
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return bad("damping", self.damping, "must be a finite number >= 0");
        }
        if !(self.eps.is_finite() && self.eps > 0.0) {
            return bad("eps", self.eps, "must be a finite number > 0");
        }
        if let Some(tau) = self.lag {
            if !(tau.is_finite() && tau > 0.0 && tau <= 1.0) {
                return bad("lag", tau, "must be in (0, 1] s");
            }
        }
        if self.measurement_delay > MAX_MEASUREMENT_DELAY {
            return bad(
                "measurement_delay",
                self.measurement_delay as f64,
                "must be in 0..=8 samples",
            );
        }
        Ok(())
    }

    /// The observer's poles: `poles`, or all `m + 2` at `-w_o`.
    fn observer_poles(&self) -> Result<PoleSet, LoopError> {
        let n = self.order + 2;
        match &self.poles {
            Some(p) if p.len() != n => Err(LoopError::Parameter {
                name: "poles",
                value: p.len() as f64,
                rule: "must be m + 2 poles",
            }),
            Some(p) => Ok(p.clone()),
            None => Ok(PoleSet::bandwidth(n, self.bandwidth).map_err(DiscretizeError::from)?),
        }
    }

    /// Number of plant states: `(q, q')`, plus `eps F` with the lag.
    fn plant_states(&self) -> usize {
        2 + usize::from(self.modelled_lag().is_some())
    }

    /// The loop's shortest time scale (s): the least of the sample time, `1 / max|s_i|` of
    /// the observer poles, `1 / sqrt(k_p)`, `1 / k_d` and `M / D`.
    pub fn shortest_time_scale(&self) -> f64 {
        let fastest_pole = match &self.poles {
            Some(p) => p.as_slice().iter().map(|s| s.norm()).fold(0.0, f64::max),
            None => self.bandwidth,
        };
        [
            self.sample_time,
            1.0 / fastest_pole,
            1.0 / self.kp.sqrt(),
            1.0 / self.kd,
            self.mass / self.damping,
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min)
    }

    /// The current lag the model keeps: `None` without one, and `None` when `tau_i` is at
    /// most [`NEGLIGIBLE_LAG`] times [`AxisLoop::shortest_time_scale`]. Such a lag changes
    /// the loop by about `tau_i / t_min` relative (a singular perturbation), below what any
    /// answer resolves, while its pole at `-1 / tau_i` (down to `-1e300`) would swamp the
    /// eigenvalues of the rest: the answers are the lag-free ones, continuously.
    pub fn modelled_lag(&self) -> Option<f64> {
        self.lag
            .filter(|&tau| tau > NEGLIGIBLE_LAG * self.shortest_time_scale())
    }

    /// The continuous plant `x_p' = A x_p + eps b_u u + b_d d`.
    fn plant(&self) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
        let np = self.plant_states();
        let mut a = Mat::<f64>::zeros(np, np);
        let mut bu = Mat::<f64>::zeros(np, 1);
        let mut bd = Mat::<f64>::zeros(np, 1);
        a[(0, 1)] = 1.0;
        a[(1, 1)] = -self.damping / self.mass;
        bd[(1, 0)] = 1.0 / self.mass;
        match self.modelled_lag() {
            None => bu[(1, 0)] = 1.0 / self.mass,
            Some(tau) => {
                a[(1, 2)] = 1.0 / self.mass;
                a[(2, 2)] = -1.0 / tau;
                bu[(2, 0)] = 1.0 / tau;
            }
        }
        (a, bu, bd)
    }

    /// The weights `c` of law (10) on the observer state (zero for PD+FF).
    fn compensation_row(&self, n: usize, continuous: bool) -> Vec<f64> {
        let mut c = vec![0.0; n];
        if self.controller == ControllerKind::Pdff {
            return c;
        }
        let comp = if continuous {
            Compensation::Hold
        } else {
            self.compensation
        };
        let mut unit = vec![0.0; self.order];
        for j in 0..self.order {
            unit.iter_mut().for_each(|u| *u = 0.0);
            unit[j] = 1.0;
            c[2 + j] = comp.estimate(self.order, self.sample_time, |i| unit[i]);
        }
        c
    }

    /// The sampled closed loop (see the module docs).
    pub fn sampled(&self) -> Result<ClosedLoop, LoopError> {
        self.check()?;
        let t = self.sample_time;
        let n = self.order + 2;
        let poles = self.observer_poles()?;
        let lc = axis_discrete(&poles, t)?.gains;
        let (ap, bu, bd) = self.plant();
        let (phi_p_shift, gam_u, gam_d) = zoh(&ap, &bu, &bd, t);
        // the measured state: q, or with the delay the last of the registers holding
        // q[k-1], .., q[k-d]
        let delay = self.measurement_delay;
        let np = ap.nrows() + delay;
        let meas = if delay > 0 { np - 1 } else { 0 };
        // observer: Phi, Gamma of the chain with model gain 1 / M
        let phi = observer_design::discrete::chain_phi(n, t);
        let mut gamma = vec![0.0; n];
        gamma[0] = t * t / 2.0 / self.mass;
        gamma[1] = t / self.mass;
        let c = self.compensation_row(n, false);
        // u = M (ff + kp r0 + kd r1) - K eta^,  K = M (kp e1 + kd e2 + c)
        let mut kvec = c.iter().map(|ci| self.mass * ci).collect::<Vec<_>>();
        kvec[0] += self.mass * self.kp;
        kvec[1] += self.mass * self.kd;
        // eta^ = (I - L C) eta- + L (q + nu):  u = ku_p . x_p + ku_o . eta- + M (...) - K L nu
        let kl: f64 = kvec.iter().zip(&lc).map(|(k, l)| k * l).sum();
        let ku_o: Vec<f64> = (0..n)
            .map(|j| -(kvec[j] - if j == 0 { kl } else { 0.0 }))
            .collect();
        let nz = np + n;
        // u = k_row z + g w
        let mut k_row = Mat::<f64>::zeros(1, nz);
        k_row[(0, meas)] = -kl;
        for j in 0..n {
            k_row[(0, np + j)] = ku_o[j];
        }
        let g = [
            self.mass * self.kp,
            self.mass * self.kd,
            self.mass,
            -kl,
            0.0,
        ];
        // eta^ = H z + h w,  H = [L C_p, I - L C],  h = L nu
        let mut hmat = Mat::<f64>::zeros(n, nz);
        for i in 0..n {
            hmat[(i, meas)] = lc[i];
            for j in 0..n {
                let lcij = if j == 0 { lc[i] } else { 0.0 };
                hmat[(i, np + j)] = if i == j { 1.0 } else { 0.0 } - lcij;
            }
        }
        // A_0 - I, entry by entry without the cancellation: the plant's e^(A T) - I from
        // its own series, the observer's Phi H - [0 I] = Phi (H - [0 I]) + (Phi - I) [0 I]
        // with Phi - I strictly upper triangular
        let mut shift = Mat::<f64>::zeros(nz, nz);
        let mut b = Mat::<f64>::zeros(nz, INPUTS.len());
        let mut b_eps = Mat::<f64>::zeros(nz, 1);
        for i in 0..phi_p_shift.nrows() {
            for j in 0..phi_p_shift.nrows() {
                shift[(i, j)] = phi_p_shift[(i, j)];
            }
            b_eps[(i, 0)] = gam_u[(i, 0)];
            b[(i, 4)] = gam_d[(i, 0)];
        }
        for r in 0..delay {
            // register_0[k+1] = q[k], register_r[k+1] = register_(r-1)[k]
            let row = ap.nrows() + r;
            shift[(row, if r == 0 { 0 } else { row - 1 })] = 1.0;
            shift[(row, row)] = -1.0;
        }
        // eta-[k+1] = Phi (H z + h w) + Gamma (k_row z + g w)
        for i in 0..n {
            for j in 0..nz {
                let mut s_shift = gamma[i] * k_row[(0, j)];
                for l in 0..n {
                    let unit = if j == np + l { 1.0 } else { 0.0 };
                    let phi_shift = if l == i { 0.0 } else { phi[(i, l)] };
                    s_shift += phi[(i, l)] * (hmat[(l, j)] - unit) + phi_shift * unit;
                }
                shift[(np + i, j)] = s_shift;
            }
            let phil: f64 = (0..n).map(|l| phi[(i, l)] * lc[l]).sum();
            for (w, gw) in g.iter().enumerate() {
                b[(np + i, w)] = gamma[i] * gw;
            }
            b[(np + i, 3)] += phil;
        }
        let a0 = Mat::from_fn(nz, nz, |i, j| shift[(i, j)] + f64::from(u8::from(i == j)));
        Ok(self.assemble(a0, shift, b, b_eps, k_row, &g, Some(t)))
    }

    /// The continuous-time loop of the paper (see the module docs).
    pub fn continuous(&self) -> Result<ClosedLoop, LoopError> {
        self.check()?;
        let n = self.order + 2;
        let poles = self.observer_poles()?;
        let l = chain_gains(&poles);
        let (ap, bu, bd) = self.plant();
        let np = ap.nrows();
        let c = self.compensation_row(n, true);
        let mut kvec = c.iter().map(|ci| self.mass * ci).collect::<Vec<_>>();
        kvec[0] += self.mass * self.kp;
        kvec[1] += self.mass * self.kd;
        let nz = np + n;
        // u = -K eta^ + M (kp r0 + kd r1 + r2)
        let mut k_row = Mat::<f64>::zeros(1, nz);
        for j in 0..n {
            k_row[(0, np + j)] = -kvec[j];
        }
        let g = [
            self.mass * self.kp,
            self.mass * self.kd,
            self.mass,
            0.0,
            0.0,
        ];
        let mut a0 = Mat::<f64>::zeros(nz, nz);
        let mut b = Mat::<f64>::zeros(nz, INPUTS.len());
        let mut b_eps = Mat::<f64>::zeros(nz, 1);
        for i in 0..np {
            for j in 0..np {
                a0[(i, j)] = ap[(i, j)];
            }
            b_eps[(i, 0)] = bu[(i, 0)];
            b[(i, 4)] = bd[(i, 0)];
        }
        // eta^' = N eta^ + B_e u + L (q + nu - eta^_1)
        for i in 0..n {
            let r = np + i;
            if i + 1 < n {
                a0[(r, r + 1)] += 1.0;
            }
            a0[(r, np)] -= l[i];
            a0[(r, 0)] += l[i];
            b[(r, 3)] += l[i];
            if i == 1 {
                for j in 0..nz {
                    a0[(r, j)] += k_row[(0, j)] / self.mass;
                }
                for (w, gw) in g.iter().enumerate() {
                    b[(r, w)] += gw / self.mass;
                }
            }
        }
        let shift = a0.clone();
        Ok(self.assemble(a0, shift, b, b_eps, k_row, &g, None))
    }
}

impl AxisLoop {
    /// The loop at the model's `eps` from its `eps = 0` part: the plant's input column
    /// `b_eps` times the force `u = k_row z + g w` added to the state and input matrices.
    #[allow(clippy::too_many_arguments)]
    fn assemble(
        &self,
        a0: Mat<f64>,
        a0_shift: Mat<f64>,
        mut b: Mat<f64>,
        b_eps: Mat<f64>,
        k_row: Mat<f64>,
        g: &[f64; 5],
        sample_time: Option<f64>,
    ) -> ClosedLoop {
        let nz = a0.nrows();
        let a = Mat::from_fn(nz, nz, |i, j| {
            a0[(i, j)] + self.eps * b_eps[(i, 0)] * k_row[(0, j)]
        });
        for i in 0..nz {
            for (w, gw) in g.iter().enumerate() {
                b[(i, w)] += self.eps * b_eps[(i, 0)] * gw;
            }
        }
        ClosedLoop {
            c: outputs(nz, &k_row),
            d: feedthrough(g),
            a,
            b,
            a0,
            a0_shift,
            eps: self.eps,
            neglected: match (self.lag, self.modelled_lag()) {
                (Some(tau), None) => tau / self.shortest_time_scale(),
                _ => 0.0,
            },
            b_eps,
            k_row,
            sample_time,
            scale: Vec::new(),
        }
        .balanced()
    }
}

impl AxisLoop {
    /// The steady tracking error at the samples of the sampled loop for a sinusoidal input
    /// force `d(t) = Re(e^(j w t))` (N), not held: the complex amplitude `E` with
    /// `e[k] = Re(E e^(j w k T))`.
    ///
    /// Exact for the continuous sinusoid: the plant's sampled input is
    /// `int_0^T e^(A (T - s)) b_d e^(j w s) ds` (from the exponential of the plant augmented
    /// with the oscillator `w' = [[0, -w], [w, 0]] w`), and the closed loop responds to it at
    /// `z = e^(j w T)`. The observer does not see `d` but through the position.
    pub fn sinusoidal_disturbance(&self, omega: f64) -> Result<Complex64, LoopError> {
        self.sinusoidal_disturbance_in(&self.sampled()?, omega)
    }

    /// [`AxisLoop::sinusoidal_disturbance`] in `cl`, this loop's [`AxisLoop::sampled`]
    /// built already.
    pub fn sinusoidal_disturbance_in(
        &self,
        cl: &ClosedLoop,
        omega: f64,
    ) -> Result<Complex64, LoopError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(LoopError::Parameter {
                name: "omega",
                value: omega,
                rule: "must be a finite frequency > 0 (rad/s)",
            });
        }
        let t = self.sample_time;
        let (ap, _, bd) = self.plant();
        let np = ap.nrows();
        let mut m = Mat::<f64>::zeros(np + 2, np + 2);
        for i in 0..np {
            for j in 0..np {
                m[(i, j)] = ap[(i, j)] * t;
            }
            m[(i, np)] = bd[(i, 0)] * t;
        }
        m[(np, np + 1)] = -omega * t;
        m[(np + 1, np)] = omega * t;
        let e = expm(&m);
        // columns for w(0) = (1, 0): cos, and (0, 1): -sin; e^(j w s) = cos + j sin
        let n = cl.a.nrows();
        let g = Mat::from_fn(n, 1, |i, _| {
            if i < np {
                Complex64::new(e[(i, np)], -e[(i, np + 1)]) / cl.scale[i]
            } else {
                Complex64::new(0.0, 0.0)
            }
        });
        let z = Complex64::from_polar(1.0, omega * t);
        let lhs = Mat::from_fn(n, n, |i, j| {
            let d = if i == j { z } else { Complex64::new(0.0, 0.0) };
            d - Complex64::new(cl.a[(i, j)], 0.0)
        });
        let x = lhs.partial_piv_lu().solve(&g);
        Ok((0..n).map(|j| x[(j, 0)] * cl.c[(0, j)]).sum())
    }
}

/// `C`: the error `q - q^r`, the position `q`, the force `u = k^T z + g w`.
fn outputs(nz: usize, k_row: &Mat<f64>) -> Mat<f64> {
    let mut c = Mat::<f64>::zeros(OUTPUTS.len(), nz);
    c[(0, 0)] = 1.0;
    c[(1, 0)] = 1.0;
    for j in 0..nz {
        c[(2, j)] = k_row[(0, j)];
    }
    c
}

/// `D`: `-q^r` in the error, `g` in the force.
fn feedthrough(g: &[f64; 5]) -> Mat<f64> {
    let mut d = Mat::<f64>::zeros(OUTPUTS.len(), INPUTS.len());
    d[(0, 0)] = -1.0;
    for (w, gw) in g.iter().enumerate() {
        d[(2, w)] = *gw;
    }
    d
}

/// Exact ZOH of `x' = A x + b_u u + b_d d` over `t`: `(e^(A t) - I, int e^(A s) b_u, int
/// e^(A s) b_d)`, from the exponential of the augmented matrix `[[A, b_u, b_d], [0, 0, 0]]
/// t` (its part minus the identity, [`expm_minus_identity`]).
fn zoh(a: &Mat<f64>, bu: &Mat<f64>, bd: &Mat<f64>, t: f64) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    let n = a.nrows();
    let mut m = Mat::<f64>::zeros(n + 2, n + 2);
    for i in 0..n {
        for j in 0..n {
            m[(i, j)] = a[(i, j)] * t;
        }
        m[(i, n)] = bu[(i, 0)] * t;
        m[(i, n + 1)] = bd[(i, 0)] * t;
    }
    let e = expm_minus_identity(&m);
    (
        Mat::from_fn(n, n, |i, j| e[(i, j)]),
        Mat::from_fn(n, 1, |i, _| e[(i, n)]),
        Mat::from_fn(n, 1, |i, _| e[(i, n + 1)]),
    )
}

/// `e^M` by scaling and squaring with a Taylor series: `M / 2^s` has 1-norm at most 1/2, and
/// 20 terms leave a truncation below `0.5^21 / 21! < 1e-25` relative. For the small, mildly
/// scaled plant matrices here (`||A T||` up to about 100).
pub fn expm(m: &Mat<f64>) -> Mat<f64> {
    expm_minus_identity(m) + Mat::<f64>::identity(m.nrows(), m.nrows())
}

/// `e^M - I` without the cancellation of forming it from `e^M`: the Taylor series without
/// its first term on `X = M / 2^s` (1-norm at most 1/2, 20 terms), then `s` doublings
/// `E <- 2 E + E^2` (as `e^(2X) - I = (E + I)^2 - I`).
pub fn expm_minus_identity(m: &Mat<f64>) -> Mat<f64> {
    let n = m.nrows();
    let norm = (0..n)
        .map(|j| (0..n).map(|i| m[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let s = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let scale = 0.5f64.powi(s);
    let x = Mat::from_fn(n, n, |i, j| m[(i, j)] * scale);
    let mut term = Mat::<f64>::identity(n, n);
    let mut sum = Mat::<f64>::zeros(n, n);
    for k in 1..=20 {
        term = &term * &x * faer::Scale(1.0 / k as f64);
        sum += &term;
    }
    for _ in 0..s {
        sum = &sum * &sum + &sum * faer::Scale(2.0);
    }
    sum
}

impl ClosedLoop {
    /// The same loop in balanced coordinates `z = D z_b`: `D` the power-of-two diagonal that
    /// balances `A` (exact in floating point, see `observer_design::dense::balance`). The
    /// observer's states span many orders of magnitude (`xi^(j)` scales as `w_o^j`: 2e17
    /// for the paper's design), and unbalanced, rounding alone moves the eigenvalues of the
    /// loop by thousands of rad/s; the transfer functions are unchanged.
    fn balanced(self) -> Self {
        let bal = observer_design::dense::balance(self.a.as_ref());
        let d = &bal.scale;
        let n = d.len();
        let similar = |m: &Mat<f64>| Mat::from_fn(n, n, |i, j| m[(i, j)] * d[j] / d[i]);
        Self {
            a0: similar(&self.a0),
            a0_shift: similar(&self.a0_shift),
            eps: self.eps,
            neglected: self.neglected,
            a: bal.matrix,
            b: Mat::from_fn(n, self.b.ncols(), |i, j| self.b[(i, j)] / d[i]),
            b_eps: Mat::from_fn(n, 1, |i, _| self.b_eps[(i, 0)] / d[i]),
            c: Mat::from_fn(self.c.nrows(), n, |i, j| self.c[(i, j)] * d[j]),
            k_row: Mat::from_fn(1, n, |_, j| self.k_row[(0, j)] * d[j]),
            d: self.d,
            sample_time: self.sample_time,
            scale: d.clone(),
        }
    }

    /// The closed loop at another `eps` (plant gain over model gain).
    pub fn with_eps(&self, eps: f64) -> Mat<f64> {
        let n = self.a0.nrows();
        Mat::from_fn(n, n, |i, j| {
            self.a0[(i, j)] + eps * self.b_eps[(i, 0)] * self.k_row[(0, j)]
        })
    }

    /// Closed-loop poles: eigenvalues of `A` (`z` for the sampled loop, `s` for the
    /// continuous one).
    pub fn poles(&self) -> Result<Vec<Complex64>, LoopError> {
        self.a.eigenvalues().map_err(|_| LoopError::Eigen)
    }

    /// The stability margin of the poles: spectral radius (sampled) or the largest real part
    /// (continuous).
    pub fn spectral_radius(&self) -> f64 {
        self.poles()
            .map(|p| {
                p.iter()
                    .map(|z| match self.sample_time {
                        Some(_) => z.norm(),
                        None => z.re,
                    })
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .unwrap_or(f64::NAN)
    }

    /// Whether the loop is stable (all poles inside the unit circle, or in the open left
    /// half-plane).
    pub fn is_stable(&self) -> bool {
        let r = self.spectral_radius();
        match self.sample_time {
            Some(_) => r < 1.0,
            None => r < 0.0,
        }
    }

    /// Simulates the sampled loop from rest: the outputs for the inputs `w[k]` (one row of
    /// [`INPUTS`] per sample).
    pub fn simulate(&self, inputs: &[[f64; 5]]) -> Vec<[f64; 3]> {
        let n = self.a.nrows();
        let mut z = vec![0.0; n];
        let mut next = vec![0.0; n];
        inputs
            .iter()
            .map(|w| {
                let o = std::array::from_fn(|r| {
                    (0..n).map(|j| self.c[(r, j)] * z[j]).sum::<f64>()
                        + (0..5).map(|j| self.d[(r, j)] * w[j]).sum::<f64>()
                });
                for i in 0..n {
                    next[i] = (0..n).map(|j| self.a[(i, j)] * z[j]).sum::<f64>()
                        + (0..5).map(|j| self.b[(i, j)] * w[j]).sum::<f64>();
                }
                std::mem::swap(&mut z, &mut next);
                o
            })
            .collect()
    }
}
