//! The observer-based tracking law (10) and its baseline.
//!
//! ```text
//! tau^r = M (v - c(t) xi^),   v = q''^r - k_d (q'^ - q'^r) - k_p (q^ - q^r)        (10)
//! ```
//!
//! with `k_p = w0^2`, `k_d = 2 zeta w0` per axis (the paper: `w0 = 4 pi`, `zeta = 0.7`), the
//! observer's position, velocity and disturbance estimates, and `M` the nominal mass matrix.
//! `c(t)` is the smooth clutch of the disturbance compensation (a degree-5 smoothstep from 0
//! to 1 over `clutch_time`, or 1 when the clutch is off), which cuts the initial peaking of
//! the high-gain observer out of the control signal. The baseline (PD with acceleration
//! feed-forward, Fig. 4) is the same law without `xi^`. The command is saturated per axis;
//! the caller feeds the *applied* force to the observer.
//!
//! ```
//! use apps::control::{ControllerKind, TrackingLaw};
//! let law = TrackingLaw::paper(ControllerKind::Geso, [8.0, 8.0, 0.1], [1e3; 3], 0.0);
//! // at the reference with an estimated disturbance of 0.5 m/s^2: tau = -M xi^
//! let tau = law.force(0.0, &[[0.0; 3]; 3], [0.0; 3], [0.0; 3], [0.5, 0.0, 0.0]);
//! assert_eq!(tau[0], -4.0);
//! ```

use serde::{Deserialize, Serialize};

/// Which law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Law (10) with the GESO's disturbance estimate.
    Geso,
    /// PD with acceleration feed-forward (law (10) without `xi^`).
    Pdff,
}

/// The tracking law with its gains.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackingLaw {
    /// which law
    pub kind: ControllerKind,
    /// `k_p` per axis (1/s^2)
    pub kp: [f64; 3],
    /// `k_d` per axis (1/s)
    pub kd: [f64; 3],
    /// nominal `M` diagonal (kg, kg, kg m^2)
    pub mass: [f64; 3],
    /// saturation of `tau^r` per axis (N, N, N m)
    pub limit: [f64; 3],
    /// clutch time (s), 0 = off
    pub clutch_time: f64,
}

impl TrackingLaw {
    /// The paper's gains: `w0 = 4 pi`, `zeta = 0.7`.
    pub fn paper(kind: ControllerKind, mass: [f64; 3], limit: [f64; 3], clutch_time: f64) -> Self {
        Self::with_bandwidth(
            kind,
            4.0 * std::f64::consts::PI,
            0.7,
            mass,
            limit,
            clutch_time,
        )
    }

    /// Gains `k_p = w0^2`, `k_d = 2 zeta w0` on every axis.
    pub fn with_bandwidth(
        kind: ControllerKind,
        w0: f64,
        zeta: f64,
        mass: [f64; 3],
        limit: [f64; 3],
        clutch_time: f64,
    ) -> Self {
        Self {
            kind,
            kp: [w0 * w0; 3],
            kd: [2.0 * zeta * w0; 3],
            mass,
            limit,
            clutch_time,
        }
    }

    /// Clutch factor `c(t)`.
    pub fn clutch(&self, t: f64) -> f64 {
        if self.clutch_time <= 0.0 {
            return 1.0;
        }
        let u = (t / self.clutch_time).clamp(0.0, 1.0);
        u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
    }

    /// `tau^r` (saturated) from the reference `r = [q^r, q'^r, q''^r]` and the estimates.
    pub fn force(
        &self,
        t: f64,
        r: &[[f64; 3]; 3],
        position: [f64; 3],
        velocity: [f64; 3],
        xi: [f64; 3],
    ) -> [f64; 3] {
        let c = match self.kind {
            ControllerKind::Geso => self.clutch(t),
            ControllerKind::Pdff => 0.0,
        };
        std::array::from_fn(|a| {
            let v = r[2][a]
                - self.kd[a] * (velocity[a] - r[1][a])
                - self.kp[a] * (position[a] - r[0][a]);
            (self.mass[a] * (v - c * xi[a])).clamp(-self.limit[a], self.limit[a])
        })
    }
}
