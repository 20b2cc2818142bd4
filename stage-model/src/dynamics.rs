//! Rigid-body dynamics of the mover (3 DOF) with an optional centre-of-mass offset.
//!
//! Coordinates `q = (x, y, phi)` of the measured point `p`; the centre of mass sits at
//! `p + R(phi) c`. With the generalized force `(F, M_p)` about `p`:
//!
//! ```text
//! m (p'' + S R c phi'' - R c phi'^2) = F,     J_c phi'' = M_p - (R c) x F,    S = [[0,-1],[1,0]]
//! ```
//!
//! For `c = 0` this is `M q'' = tau` with `M = diag(m, m, J)`: together with the damping
//! `-D q'`, exactly the paper's `M q'' + D q' = eps tau` when every disturbance is off.
//!
//! ```
//! use stage_model::dynamics::RigidBody;
//! let body = RigidBody { mass: 8.0, inertia: 0.1, com_offset: [0.0, 0.0] };
//! assert_eq!(body.acceleration([8.0, 0.0, 0.1], 0.0, 0.0), [1.0, 0.0, 1.0]);
//! ```

/// Mass properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    /// kg
    pub mass: f64,
    /// kg m^2 about the centre of mass
    pub inertia: f64,
    /// m, body frame
    pub com_offset: [f64; 2],
}

impl RigidBody {
    /// `q''` for the generalized force `tau = (Fx, Fy, M_p)` at yaw `phi` and yaw rate
    /// `omega`.
    pub fn acceleration(&self, tau: [f64; 3], phi: f64, omega: f64) -> [f64; 3] {
        self.acceleration_sc(tau, phi.sin_cos(), omega)
    }

    /// [`RigidBody::acceleration`] with `(sin phi, cos phi)` given.
    #[inline]
    pub fn acceleration_sc(&self, tau: [f64; 3], (s, c): (f64, f64), omega: f64) -> [f64; 3] {
        let [bx, by] = self.com_offset;
        let (cx, cy) = (c * bx - s * by, s * bx + c * by); // R c
        let m_com = tau[2] - (cx * tau[1] - cy * tau[0]);
        let alpha = m_com / self.inertia;
        // p'' = F/m - S R c alpha + R c omega^2,  S (cx, cy) = (-cy, cx)
        let inv_m = 1.0 / self.mass;
        let ax = tau[0] * inv_m + cy * alpha + cx * omega * omega;
        let ay = tau[1] * inv_m - cx * alpha + cy * omega * omega;
        [ax, ay, alpha]
    }
}
