//! The complete stage: mover, motors with their force law, current loops, external
//! disturbances, sensor, and the sampled-data stepping API.
//!
//! State (14 entries, fixed size): `(x, y, phi, x', y', phi', i_X1a, i_X1b, ..., i_Y2b)`.
//! The current references from the commutation law are held over a controller sample; the
//! phase currents follow them with the first-order current-loop lag (or instantly when the
//! lag is off). The generalized force is
//!
//! ```text
//! tau = eps (x) tau_motors(q, i, t) + tau_ext(q, q') - D q'
//! tau_ext = cogging + eddy-current damping + hose spring and preload + slope
//! ```
//!
//! ```
//! use stage_model::{params::StageParams, stage::Stage};
//! let mut stage = Stage::new(StageParams::default()).unwrap();
//! stage.command([8.0, 0.0, 0.0], [0.0; 3]).unwrap();  // 8 N on the 8 kg mover
//! stage.advance(1e-3, 4);
//! assert!(stage.velocity()[0] > 0.0);
//! ```

use crate::allocation::{Allocation, AllocationError, Allocator};
use crate::dynamics::RigidBody;
use crate::hot::{Hot, Mech};
use crate::integrator::decay_weights;
use crate::motors::{AngleBase, ForceLaw, Geometry};
use crate::params::{ParamError, StageParams};
use crate::sensor::Sensor;

pub use crate::state::{State, G};

/// `e^(-h / (2 tau_i))` and the [`decay_weights`] `(w_v, w_q)` of one substep length.
type DecayWeights = (f64, [f64; 3], [f64; 3]);

/// Breakdown of the generalized force at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forces {
    /// `eps (x) tau_motors`.
    pub motors: [f64; 3],
    /// Cogging, eddy currents, hose, slope.
    pub external: [f64; 3],
    /// `-D q'`.
    pub damping: [f64; 3],
}

impl Forces {
    /// The total generalized force.
    pub fn total(&self) -> [f64; 3] {
        std::array::from_fn(|k| self.motors[k] + self.external[k] + self.damping[k])
    }
}

/// The simulated stage.
#[derive(Clone, Debug)]
pub struct Stage {
    params: StageParams,
    body: RigidBody,
    geometry: Geometry,
    law: ForceLaw,
    allocator: Allocator,
    sensor: Sensor,
    /// force directions with the misalignment, per motor
    directions: [[f64; 2]; 4],
    /// reference angles of the current sample (see [`AngleBase`])
    base: AngleBase,
    /// the straight-line right-hand side used by the integrator
    hot: Hot,
    state: State,
    t: f64,
    i_ref: [f64; 8],
    /// `q''` at the start of the last [`Stage::advance`]
    start_acceleration: Option<[f64; 3]>,
    /// `h / tau_i` of the last substeps with `e^(-h / (2 tau_i))` and [`decay_weights`]
    decay: Option<(f64, DecayWeights)>,
}

impl Stage {
    /// Builds the stage at rest at the home pose.
    pub fn new(params: StageParams) -> Result<Self, ParamError> {
        params.validate()?;
        let m = &params.mover;
        Ok(Self {
            body: RigidBody {
                mass: m.mass,
                inertia: m.inertia,
                com_offset: m.com_offset,
            },
            geometry: Geometry::new(&params),
            law: ForceLaw::new(&params),
            allocator: Allocator::new(&params),
            sensor: Sensor::new(&params.sensor),
            directions: {
                let g = Geometry::new(&params);
                let d = &params.disturbances.misalignment;
                let mis = if d.enabled { d.angle } else { 0.0 };
                std::array::from_fn(|k| g.direction(k, mis))
            },
            base: AngleBase::new([0.0; 7]),
            hot: Hot::new(&params),
            state: State::zeros(),
            t: 0.0,
            i_ref: [0.0; 8],
            start_acceleration: None,
            decay: None,
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &StageParams {
        &self.params
    }
    /// The commutation law.
    pub fn allocator(&self) -> &Allocator {
        &self.allocator
    }
    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// The full state.
    pub fn state(&self) -> &State {
        &self.state
    }
    /// True pose `(x, y, phi)`.
    pub fn pose(&self) -> [f64; 3] {
        [self.state[0], self.state[1], self.state[2]]
    }
    /// True velocity.
    pub fn velocity(&self) -> [f64; 3] {
        [self.state[3], self.state[4], self.state[5]]
    }

    /// Replaces the whole state and the time (for integrators that advance the stage together
    /// with other dynamics, see [`Stage::refresh_angle_base`]).
    pub fn set_state(&mut self, x: State, t: f64) {
        self.state = x;
        self.t = t;
    }

    /// Re-centres the angle base of [`Stage::rhs_fast`] on the current state; call once per
    /// sample before integrating with `rhs_fast` directly.
    pub fn refresh_angle_base(&mut self) {
        let angles = self.base_angles();
        self.base.move_to(angles);
    }

    /// Sets pose and velocity (currents keep their values).
    pub fn set_motion(&mut self, pose: [f64; 3], velocity: [f64; 3]) {
        for k in 0..3 {
            self.state[k] = pose[k];
            self.state[3 + k] = velocity[k];
        }
    }

    /// Applies the commutation law for `tau_r` at the measured pose and holds the resulting
    /// current references until the next command.
    pub fn command(
        &mut self,
        tau_r: [f64; 3],
        measured: [f64; 3],
    ) -> Result<Allocation, AllocationError> {
        let a = self.allocator.allocate_near(tau_r, measured, &self.base)?;
        self.set_current_references(std::array::from_fn(|k| a.currents[k / 2][k % 2]));
        Ok(a)
    }

    /// Holds explicit phase-current references (A).
    pub fn set_current_references(&mut self, i_ref: [f64; 8]) {
        self.i_ref = i_ref;
        if !self.params.disturbances.current_lag.enabled {
            for k in 0..8 {
                self.state[6 + k] = i_ref[k];
            }
        }
    }

    /// The generalized force at time `t` and state `x`.
    pub fn forces(&self, t: f64, x: &State) -> Forces {
        let pose = [x[0], x[1], x[2]];
        let vel = [x[3], x[4], x[5]];
        let p = &self.params;
        let d = &p.disturbances;
        let yaw = self.base.sin_cos(0, pose[2]);
        let theta = self.geometry.electrical_angles_with(pose, yaw);
        let thrust: [f64; 4] = std::array::from_fn(|m| {
            let sc = self.base.sin_cos(1 + m, theta[m]);
            self.law.thrust_sc(m, sc, [x[6 + 2 * m], x[7 + 2 * m]], t)
        });
        let tau_m = self
            .geometry
            .generalized_force_with(thrust, pose, &self.directions);
        let eps = p.mover.input_gain_error;
        let mut ext = [0.0; 3];
        if d.cogging.enabled {
            let w = std::f64::consts::TAU / d.cogging.period;
            ext[0] += d.cogging.force * self.base.sin_cos(5, w * pose[0]).0;
            ext[1] += d.cogging.force * self.base.sin_cos(6, w * pose[1] + 1.0).0;
        }
        if d.eddy_current.enabled {
            ext[0] -= d.eddy_current.damping * vel[0];
            ext[1] -= d.eddy_current.damping * vel[1];
        }
        if d.hose.enabled {
            ext[0] += d.hose.preload[0] - d.hose.stiffness * pose[0];
            ext[1] += d.hose.preload[1] - d.hose.stiffness * pose[1];
        }
        if d.slope.enabled {
            ext[0] += p.mover.mass * G * d.slope.angle[0].sin();
            ext[1] += p.mover.mass * G * d.slope.angle[1].sin();
        }
        Forces {
            motors: std::array::from_fn(|k| eps[k] * tau_m[k]),
            external: ext,
            damping: std::array::from_fn(|k| -p.mover.damping[k] * vel[k]),
        }
    }

    /// The straight-line right-hand side the integrator uses (equal to [`Stage::rhs`] to
    /// rounding).
    pub fn rhs_fast(&self, t: f64, x: &State) -> State {
        self.hot.rhs(t, x, &self.i_ref, &self.base)
    }

    /// Right-hand side `x' = f(t, x)` with the held current references (the readable
    /// reference implementation).
    pub fn rhs(&self, t: f64, x: &State) -> State {
        let tau = self.forces(t, x).total();
        let acc = self
            .body
            .acceleration_sc(tau, self.base.sin_cos(0, x[2]), x[5]);
        let mut dx = State::zeros();
        for k in 0..3 {
            dx[k] = x[3 + k];
            dx[3 + k] = acc[k];
        }
        let lag = &self.params.disturbances.current_lag;
        if lag.enabled {
            let rate = 1.0 / lag.time_constant;
            for k in 0..8 {
                dx[6 + k] = (self.i_ref[k] - x[6 + k]) * rate;
            }
        }
        dx
    }

    /// The angles of the [`AngleBase`] at the current pose.
    fn base_angles(&self) -> [f64; 7] {
        let pose = self.pose();
        let theta = self
            .geometry
            .electrical_angles_with(pose, self.base.sin_cos(0, pose[2]));
        let w = std::f64::consts::TAU / self.params.disturbances.cogging.period;
        [
            pose[2],
            theta[0],
            theta[1],
            theta[2],
            theta[3],
            w * pose[0],
            w * pose[1] + 1.0,
        ]
    }

    /// The acceleration `q''` now.
    pub fn acceleration(&self) -> [f64; 3] {
        let q = Mech::from_fn(|k, _| self.state[k]);
        let currents: [f64; 8] = std::array::from_fn(|k| self.state[6 + k]);
        let dq = self.hot.mech_rhs(self.t, &q, &currents, &self.base);
        [dq[3], dq[4], dq[5]]
    }

    /// `q''` at the start of the last [`Stage::advance`] (its first RK4 stage: the
    /// [`Stage::acceleration`] of the state and references it started from, up to rounding),
    /// `None` before the first one. Saves the closed loop one right-hand side per sample.
    pub fn start_acceleration(&self) -> Option<[f64; 3]> {
        self.start_acceleration
    }

    /// Integrates over `span` seconds in `substeps` RK4 steps with the references held.
    ///
    /// The RK4 steps integrate the mechanical state (6 entries); the phase currents of the
    /// held first-order current loop are linear and decoupled, so they are taken from their
    /// exact solution `i(t0 + s) = i_ref + (i0 - i_ref) e^(-s / tau_i)` at every RK stage
    /// (one `exp` per call). Nothing is allocated.
    ///
    /// With the lag on, the force is affine in the currents, so the acceleration is
    /// `q'' = a(q, q', s) = a_ref(q, q') + e^(-s / tau_i) b(q)` exactly, with `b` the
    /// acceleration of the current deviation `i0 - i_ref` ([`Hot::mech_rhs_split`]). The
    /// stages are RK4's; the update weighs the smooth part `a_ref` with RK4's weights and the
    /// decaying part with [`decay_weights`], which integrate `e^(-s / tau_i)` times a quadratic
    /// in closed form. Plain RK4 samples the exponential at the stage times and misses its
    /// integral by 0.5 % at one step of `2 tau_i` (Simpson's rule on `e^-x` over `[0, 2]`);
    /// with the exact weights one step per 100 us sample is converged. With the lag off (or
    /// `tau_i` long) the weights are RK4's.
    pub fn advance(&mut self, span: f64, substeps: u32) {
        self.refresh_angle_base();
        let steps = substeps.max(1);
        let h = span / steps as f64;
        let (hot, base) = (&self.hot, &self.base);
        let i_ref = self.i_ref;
        let mut q = Mech::from_fn(|k, _| self.state[k]);
        let mut start = None;
        match hot.lag_rate() {
            None => {
                // the currents follow their references at once: they stay as they are
                let i: [f64; 8] = std::array::from_fn(|k| self.state[6 + k]);
                for k in 0..steps {
                    let t = self.t + k as f64 * h;
                    let k1 = hot.mech_rhs(t, &q, &i, base);
                    let k2 = hot.mech_rhs(t + 0.5 * h, &(q + k1 * (0.5 * h)), &i, base);
                    let k3 = hot.mech_rhs(t + 0.5 * h, &(q + k2 * (0.5 * h)), &i, base);
                    let k4 = hot.mech_rhs(t + h, &(q + k3 * h), &i, base);
                    q += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
                    start.get_or_insert([k1[3], k1[4], k1[5]]);
                }
            }
            Some(rate) => {
                let lambda = h * rate;
                let (half, wv, wq) = match self.decay {
                    Some((l, weights)) if l == lambda => weights,
                    _ => {
                        let (wv, wq) = decay_weights(lambda);
                        let weights = ((-0.5 * lambda).exp(), wv, wq);
                        self.decay = Some((lambda, weights));
                        weights
                    }
                };
                // the held first-order lag in closed form: i(t0 + s) = i_ref + gap e^(-s/tau),
                // gap the deviation at the start of each substep
                let mut gap: [f64; 8] = std::array::from_fn(|k| self.state[6 + k] - i_ref[k]);
                let at = |g: &[f64; 8], e: f64| -> [f64; 8] {
                    std::array::from_fn(|k| i_ref[k] + g[k] * e)
                };
                for k in 0..steps {
                    let t = self.t + k as f64 * h;
                    let (i_half, i_1) = (at(&gap, half), at(&gap, half * half));
                    let i_0 = at(&gap, 1.0);
                    // at k = 0 the base was taken at this very state
                    let (k1, b1) = hot.mech_rhs_split(t, &q, &i_0, &gap, base, k == 0);
                    let x2 = q + k1 * (0.5 * h);
                    let (k2, b2) = hot.mech_rhs_split(t + 0.5 * h, &x2, &i_half, &gap, base, false);
                    let x3 = q + k2 * (0.5 * h);
                    let (k3, b3) = hot.mech_rhs_split(t + 0.5 * h, &x3, &i_half, &gap, base, false);
                    let x4 = q + k3 * h;
                    let (k4, b4) = hot.mech_rhs_split(t + h, &x4, &i_1, &gap, base, false);
                    for j in 0..3 {
                        // the smooth part a_ref at the stages, and the decaying part's b
                        let a = [
                            k1[3 + j] - b1[j],
                            k2[3 + j] - half * b2[j],
                            k3[3 + j] - half * b3[j],
                            k4[3 + j] - half * half * b4[j],
                        ];
                        let b = [b1[j], 0.5 * (b2[j] + b3[j]), b4[j]];
                        let decaying_v = wv[0] * b[0] + wv[1] * b[1] + wv[2] * b[2];
                        let decaying_q = wq[0] * b[0] + wq[1] * b[1] + wq[2] * b[2];
                        let v0 = q[3 + j];
                        q[j] += h * v0 + h * h * ((a[0] + a[1] + a[2]) / 6.0 + decaying_q);
                        q[3 + j] += h * ((a[0] + (a[1] + a[2]) * 2.0 + a[3]) / 6.0 + decaying_v);
                    }
                    start.get_or_insert([k1[3], k1[4], k1[5]]);
                    gap = gap.map(|g| g * (half * half));
                }
                for k in 0..8 {
                    self.state[6 + k] = i_ref[k] + gap[k];
                }
            }
        }
        for k in 0..6 {
            self.state[k] = q[k];
        }
        self.start_acceleration = start;
        self.t += span;
    }

    /// Reads the sensor (quantization, noise, delay).
    pub fn measure(&mut self) -> [f64; 3] {
        let pose = self.pose();
        self.sensor.measure(pose)
    }
}
