//! The right-hand side in straight-line form for the integrator's hot path.
//!
//! [`crate::stage::Stage::rhs`] is the readable reference (per-motor force law, geometry,
//! disturbance list); [`Hot::rhs`] computes the same function with every constant
//! precomputed, the motor geometry specialized to the cross arrangement and no
//! intermediate structures. A test checks that both agree to rounding on random states.

use crate::motors::{sin_cos_near, sin_cos_near4, sin_near, AngleBase, ForceLaw};
use crate::params::StageParams;
use crate::state::{State, G};

/// The mechanical state `(x, y, phi, x', y', phi')`.
pub type Mech = nalgebra::SVector<f64, 6>;

/// Precomputed constants of the right-hand side.
#[derive(Clone, Debug)]
pub struct Hot {
    law: ForceLaw,
    wavenumber: f64,
    d: f64,
    dirs: [[f64; 2]; 4],
    eps: [f64; 3],
    damping: [f64; 3],
    cog: Option<(f64, f64)>,
    eddy: f64,
    hose_k: f64,
    hose_f: [f64; 2],
    slope_f: [f64; 2],
    inv_mass: f64,
    inv_inertia: f64,
    com: [f64; 2],
    lag_rate: Option<f64>,
}

impl Hot {
    /// Constants from the parameters (the same switches as the reference).
    pub fn new(p: &StageParams) -> Self {
        let d = &p.disturbances;
        let mis = if d.misalignment.enabled {
            d.misalignment.angle
        } else {
            0.0
        };
        let axis = [
            0.0,
            0.0,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
        ];
        Self {
            law: ForceLaw::new(p),
            wavenumber: std::f64::consts::TAU / p.motors.magnet_period,
            d: p.motors.lever_arm,
            dirs: std::array::from_fn(|m| [(axis[m] + mis).cos(), (axis[m] + mis).sin()]),
            eps: p.mover.input_gain_error,
            damping: p.mover.damping,
            cog: d
                .cogging
                .enabled
                .then_some((d.cogging.force, std::f64::consts::TAU / d.cogging.period)),
            eddy: if d.eddy_current.enabled {
                d.eddy_current.damping
            } else {
                0.0
            },
            hose_k: if d.hose.enabled {
                d.hose.stiffness
            } else {
                0.0
            },
            hose_f: if d.hose.enabled {
                d.hose.preload
            } else {
                [0.0; 2]
            },
            slope_f: if d.slope.enabled {
                d.slope.angle.map(|a| p.mover.mass * G * a.sin())
            } else {
                [0.0; 2]
            },
            inv_mass: 1.0 / p.mover.mass,
            inv_inertia: 1.0 / p.mover.inertia,
            com: p.mover.com_offset,
            lag_rate: d
                .current_lag
                .enabled
                .then_some(1.0 / d.current_lag.time_constant),
        }
    }

    /// `x' = f(t, x)` with the held current references `i_ref`, angles near `base`.
    #[inline(always)]
    pub fn rhs(&self, t: f64, x: &State, i_ref: &[f64; 8], base: &AngleBase) -> State {
        let q = Mech::from_fn(|k, _| x[k]);
        let currents: [f64; 8] = std::array::from_fn(|k| x[6 + k]);
        let dq = self.mech_rhs(t, &q, &currents, base);
        let mut dx = State::zeros();
        for k in 0..6 {
            dx[k] = dq[k];
        }
        if let Some(rate) = self.lag_rate {
            for k in 0..8 {
                dx[6 + k] = (i_ref[k] - x[6 + k]) * rate;
            }
        }
        dx
    }

    /// The current-loop rate `1 / tau_i`, `None` when the lag is off.
    pub fn lag_rate(&self) -> Option<f64> {
        self.lag_rate
    }

    /// The mechanical part `(q', q'')` of the right-hand side for the phase `currents`.
    #[inline(always)]
    pub fn mech_rhs(&self, t: f64, x: &Mech, currents: &[f64; 8], base: &AngleBase) -> Mech {
        let local = self.local(x, base);
        let thrust = self.law.thrust4(local.s1, local.c1, currents, t);
        self.acceleration(&local, x, thrust)
    }

    /// [`Hot::mech_rhs`] and the part of `q''` proportional to the current deviation `gap`
    /// (the phase currents minus `gap` give the rest): the force is affine in the phase
    /// currents, so `q''(currents) = q''(currents - gap) + b` exactly, with `b` from the thrusts
    /// of `gap` alone (no offsets, no ripple), the force geometry and the rigid body without
    /// its velocity terms. One evaluation of the angles serves both; `at_base` says that `x`
    /// is the state the base was taken at (the first stage of a sample), whose sines and
    /// cosines are then the base's own, without a series.
    #[inline(always)]
    pub fn mech_rhs_split(
        &self,
        t: f64,
        x: &Mech,
        currents: &[f64; 8],
        gap: &[f64; 8],
        base: &AngleBase,
        at_base: bool,
    ) -> (Mech, [f64; 3]) {
        let local = if at_base {
            let e = &base.entries;
            Local {
                s: e[0].1,
                c: e[0].2,
                s1: std::array::from_fn(|m| e[1 + m].1),
                c1: std::array::from_fn(|m| e[1 + m].2),
                cog: [e[5], e[6]],
            }
        } else {
            self.local(x, base)
        };
        let thrust = self.law.thrust4(local.s1, local.c1, currents, t);
        let full = self.acceleration(&local, x, thrust);
        let linear = self.law.thrust4_linear(local.s1, local.c1, gap);
        (full, self.linear_acceleration(&local, x, linear))
    }

    /// The angles of one state: yaw and electrical angles by [`sin_cos_near`] from `base`.
    #[inline(always)]
    fn local(&self, x: &Mech, base: &AngleBase) -> Local {
        let (px, py, phi) = (x[0], x[1], x[2]);
        let e = &base.entries;
        let (s, c) = sin_cos_near(phi, e[0].0, e[0].1, e[0].2);
        let d = self.d;
        // array displacements of X1, X2 (coils at (0, +-d)) and Y1, Y2 (coils at (+-d, 0))
        let sigma = [
            c * px - s * (d - py),
            c * px - s * (-d - py),
            s * (d - px) + c * py,
            s * (-d - px) + c * py,
        ];
        let theta = sigma.map(|s| self.wavenumber * s);
        let (s1, c1) = sin_cos_near4(theta, &e[1..5]);
        Local {
            s,
            c,
            s1,
            c1,
            cog: [e[5], e[6]],
        }
    }

    /// The generalized force `(Fx, Fy, Mz)` of the four thrusts at the coils, about the
    /// measured point.
    #[inline(always)]
    fn motor_force(&self, x: &Mech, thrust: [f64; 4]) -> (f64, f64, f64) {
        let (px, py) = (x[0], x[1]);
        let d = self.d;
        let coil = [[0.0, d], [0.0, -d], [d, 0.0], [-d, 0.0]];
        let (mut fx, mut fy, mut mz) = (0.0, 0.0, 0.0);
        for m in 0..4 {
            let f = thrust[m];
            let (ex, ey) = (f * self.dirs[m][0], f * self.dirs[m][1]);
            fx += ex;
            fy += ey;
            mz += (coil[m][0] - px) * ey - (coil[m][1] - py) * ex;
        }
        (fx, fy, mz)
    }

    /// `(q', q'')` for the motor thrusts `thrust`, with every other force of the model.
    #[inline(always)]
    fn acceleration(&self, local: &Local, x: &Mech, thrust: [f64; 4]) -> Mech {
        let (px, py) = (x[0], x[1]);
        let (fx, fy, mz) = self.motor_force(x, thrust);
        let e = &local.cog;
        let (vx, vy, w) = (x[3], x[4], x[5]);
        let mut tx = self.eps[0] * fx - self.damping[0] * vx - self.eddy * vx + self.hose_f[0]
            - self.hose_k * px
            + self.slope_f[0];
        let mut ty = self.eps[1] * fy - self.damping[1] * vy - self.eddy * vy + self.hose_f[1]
            - self.hose_k * py
            + self.slope_f[1];
        let tz = self.eps[2] * mz - self.damping[2] * w;
        if let Some((force, k)) = self.cog {
            tx += force * sin_near(k * px, e[0]);
            ty += force * sin_near(k * py + 1.0, e[1]);
        }
        let (ax, ay, alpha) = self.body(local, tx, ty, tz);
        let (cx, cy) = self.com_world(local);
        Mech::new(vx, vy, w, ax + cx * w * w, ay + cy * w * w, alpha)
    }

    /// The part of `q''` that the thrusts `thrust` alone cause (linear in them).
    #[inline(always)]
    fn linear_acceleration(&self, local: &Local, x: &Mech, thrust: [f64; 4]) -> [f64; 3] {
        let (fx, fy, mz) = self.motor_force(x, thrust);
        let (ax, ay, alpha) =
            self.body(local, self.eps[0] * fx, self.eps[1] * fy, self.eps[2] * mz);
        [ax, ay, alpha]
    }

    /// The centre-of-mass offset in the world frame.
    #[inline(always)]
    fn com_world(&self, local: &Local) -> (f64, f64) {
        let (s, c) = (local.s, local.c);
        (
            c * self.com[0] - s * self.com[1],
            s * self.com[0] + c * self.com[1],
        )
    }

    /// The rigid body with centre-of-mass offset (see `dynamics`) without its `phi'^2`
    /// terms: `q''` from the generalized force, linear in it.
    #[inline(always)]
    fn body(&self, local: &Local, tx: f64, ty: f64, tz: f64) -> (f64, f64, f64) {
        let (cx, cy) = self.com_world(local);
        let alpha = (tz - (cx * ty - cy * tx)) * self.inv_inertia;
        (
            tx * self.inv_mass + cy * alpha,
            ty * self.inv_mass - cx * alpha,
            alpha,
        )
    }
}

/// The sines and cosines of one state's angles.
struct Local {
    s: f64,
    c: f64,
    s1: [f64; 4],
    c1: [f64; 4],
    /// the cogging angles' base entries
    cog: [(f64, f64, f64); 2],
}
