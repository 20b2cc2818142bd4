//! The four linear motors X1, X2, Y1, Y2 in the cross arrangement of the paper's Fig. 1, and
//! the force each produces from its two phase currents.
//!
//! Geometry (world frame, stator-fixed coils): X1 and X2 push along x with their coils at
//! `(0, +d)` and `(0, -d)`; Y1 and Y2 push along y with coils at `(+d, 0)` and `(-d, 0)`,
//! `d` the lever arm. Each magnet array is fixed to the mover at the point that lies over its
//! coil at the home pose. The array's displacement along its axis, seen from the coil, is
//!
//! ```text
//! sigma_k = u_k . r_k - u_k . R(-phi) (c_k - p)       (X1: x cos phi - (d - y) sin phi)
//! ```
//!
//! so x, y and phi all enter the electrical angle `theta_k = 2 pi sigma_k / tau_p`.
//!
//! Thrust of motor k with phase currents `(i_a, i_b)`:
//! `F = K [ i_a (cos theta + h3 cos 3 theta) + i_b (sin theta - h3 sin 3 theta) ]`
//! (`h3` the field distortion), after the amplifier imperfections: offsets
//! (`+ o (cos psi_k, sin psi_k)`, a 1st harmonic of amplitude `K o`), gain and phase
//! mismatch of phase b (2nd harmonic proportional to the command) and PWM ripple. With ideal
//! currents `I (cos theta^, sin theta^)` this gives `F = K I cos(theta - theta^)` plus
//! `K I h3 cos 4 theta`: the commutation error `theta - theta^` scales the thrust by its
//! cosine. The force acts at the coil, along the coil axis (turned by the misalignment
//! angle), so the torque arm changes with the position: cross-coupling.
//!
//! ```
//! use stage_model::{motors::Geometry, params::StageParams};
//! let p = StageParams::default();
//! let g = Geometry::new(&p);
//! // At the home pose every electrical angle is zero.
//! assert_eq!(g.electrical_angle(0, [0.0, 0.0, 0.0]), 0.0);
//! ```

use crate::params::StageParams;
use std::f64::consts::TAU;

/// Motor names in storage order.
pub const NAMES: [&str; 4] = ["X1", "X2", "Y1", "Y2"];

/// Static motor geometry.
#[derive(Clone, Debug)]
pub struct Geometry {
    /// force axis angle of each motor (0 for X, pi/2 for Y)
    pub axis: [f64; 4],
    /// coil location (world, m)
    pub coil: [[f64; 2]; 4],
    /// magnet period (m)
    pub period: f64,
    /// `2 pi / period` (rad/m)
    wavenumber: f64,
}

impl Geometry {
    /// Geometry from the parameters.
    pub fn new(p: &StageParams) -> Self {
        let d = p.motors.lever_arm;
        Self {
            axis: [
                0.0,
                0.0,
                std::f64::consts::FRAC_PI_2,
                std::f64::consts::FRAC_PI_2,
            ],
            coil: [[0.0, d], [0.0, -d], [d, 0.0], [-d, 0.0]],
            period: p.motors.magnet_period,
            wavenumber: TAU / p.motors.magnet_period,
        }
    }

    /// Displacement `sigma_k` of magnet array `k` along its axis for the pose `(x, y, phi)`.
    pub fn displacement(&self, k: usize, pose: [f64; 3]) -> f64 {
        let (ux, uy) = (self.axis[k].cos(), self.axis[k].sin());
        let [cx, cy] = self.coil[k];
        let (dx, dy) = (cx - pose[0], cy - pose[1]);
        let (s, c) = pose[2].sin_cos();
        // R(-phi) (dx, dy) = (c dx + s dy, -s dx + c dy)
        let rx = c * dx + s * dy;
        let ry = -s * dx + c * dy;
        (ux * cx + uy * cy) - (ux * rx + uy * ry)
    }

    /// Electrical angle `theta_k = 2 pi sigma_k / tau_p` from the true pose.
    pub fn electrical_angle(&self, k: usize, pose: [f64; 3]) -> f64 {
        TAU * self.displacement(k, pose) / self.period
    }

    /// All four electrical angles with one `sin_cos` of the yaw (the hot path of the
    /// right-hand side; same formula as [`Geometry::displacement`]).
    pub fn electrical_angles(&self, pose: [f64; 3]) -> [f64; 4] {
        self.electrical_angles_with(pose, pose[2].sin_cos())
    }

    /// [`Geometry::electrical_angles`] with `(sin phi, cos phi)` given.
    #[inline]
    pub fn electrical_angles_with(&self, pose: [f64; 3], (s, c): (f64, f64)) -> [f64; 4] {
        let scale = self.wavenumber;
        std::array::from_fn(|k| {
            let (ux, uy) = if k < 2 { (1.0, 0.0) } else { (0.0, 1.0) };
            let [cx, cy] = self.coil[k];
            let (dx, dy) = (cx - pose[0], cy - pose[1]);
            let rx = c * dx + s * dy;
            let ry = -s * dx + c * dy;
            scale * ((ux * cx + uy * cy) - (ux * rx + uy * ry))
        })
    }

    /// Unit force direction (world) of motor `k`, turned by `misalignment` rad.
    pub fn direction(&self, k: usize, misalignment: f64) -> [f64; 2] {
        let a = self.axis[k] + misalignment;
        [a.cos(), a.sin()]
    }

    /// Generalized force `(Fx, Fy, Mz)` about the measured point of the pose from the four
    /// thrusts, each along its (misaligned) axis at its coil.
    pub fn generalized_force(
        &self,
        thrust: [f64; 4],
        pose: [f64; 3],
        misalignment: f64,
    ) -> [f64; 3] {
        let dirs = std::array::from_fn(|k| self.direction(k, misalignment));
        self.generalized_force_with(thrust, pose, &dirs)
    }

    /// [`Geometry::generalized_force`] with precomputed force directions.
    pub fn generalized_force_with(
        &self,
        thrust: [f64; 4],
        pose: [f64; 3],
        dirs: &[[f64; 2]; 4],
    ) -> [f64; 3] {
        let mut tau = [0.0; 3];
        for k in 0..4 {
            let [ex, ey] = dirs[k];
            let (fx, fy) = (thrust[k] * ex, thrust[k] * ey);
            let [cx, cy] = self.coil[k];
            tau[0] += fx;
            tau[1] += fy;
            tau[2] += (cx - pose[0]) * fy - (cy - pose[1]) * fx;
        }
        tau
    }
}

/// `(sin a, cos a)` from `(sin a0, cos a0)` by the angle-addition formula, with the
/// increment's sine and cosine from their Taylor series when `|a - a0| <= 0.02` (truncation
/// below `0.02^8 / 8! = 6e-19`, i.e. exact to rounding); `sin_cos` otherwise.
#[inline(always)]
pub fn sin_cos_near(a: f64, a0: f64, s0: f64, c0: f64) -> (f64, f64) {
    let d = a - a0;
    if d.abs() > 0.02 {
        return a.sin_cos();
    }
    let (sd, cd) = sin_cos_series(d);
    (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
}

/// `(sin d, cos d)` for `|d| <= 0.02` from their Taylor series to `d^7` and `d^8`, in Horner
/// form with the reciprocals as constants (no division).
#[inline(always)]
fn sin_cos_series(d: f64) -> (f64, f64) {
    const S3: f64 = 1.0 / 6.0;
    const S5: f64 = 1.0 / 20.0;
    const S7: f64 = 1.0 / 42.0;
    const C2: f64 = 0.5;
    const C4: f64 = 1.0 / 12.0;
    const C6: f64 = 1.0 / 30.0;
    const C8: f64 = 1.0 / 56.0;
    let d2 = d * d;
    let sd = d * (1.0 - d2 * S3 * (1.0 - d2 * S5 * (1.0 - d2 * S7)));
    let cd = 1.0 - d2 * C2 * (1.0 - d2 * C4 * (1.0 - d2 * C6 * (1.0 - d2 * C8)));
    (sd, cd)
}

/// The sine part of [`sin_cos_near`] with the base `(a0, sin a0, cos a0)`.
#[inline(always)]
pub fn sin_near(a: f64, (a0, s0, c0): (f64, f64, f64)) -> f64 {
    sin_cos_near(a, a0, s0, c0).0
}

/// [`sin_cos_near`] of four angles at once, written lane by lane without branches so that
/// the compiler can vectorize it; if any increment exceeds the series range, every lane
/// falls back to [`sin_cos_near`].
#[inline(always)]
pub fn sin_cos_near4(a: [f64; 4], base: &[(f64, f64, f64)]) -> ([f64; 4], [f64; 4]) {
    let d: [f64; 4] = std::array::from_fn(|m| a[m] - base[m].0);
    if d.iter().any(|d| !(d.abs() <= 0.02)) {
        let sc: [(f64, f64); 4] =
            std::array::from_fn(|m| sin_cos_near(a[m], base[m].0, base[m].1, base[m].2));
        return (sc.map(|p| p.0), sc.map(|p| p.1));
    }
    let mut s = [0.0; 4];
    let mut c = [0.0; 4];
    for m in 0..4 {
        let (sd, cd) = sin_cos_series(d[m]);
        s[m] = base[m].1 * cd + base[m].2 * sd;
        c[m] = base[m].2 * cd - base[m].1 * sd;
    }
    (s, c)
}

/// Reference angles of one controller sample with their sines and cosines, so that the
/// right-hand side evaluates every angle by [`sin_cos_near`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AngleBase {
    /// `(angle, sin, cos)` of yaw, the four electrical angles and the two cogging angles.
    pub entries: [(f64, f64, f64); 7],
    /// samples since the sines and cosines were last taken from `sin_cos` itself
    pub chained: u32,
}

impl AngleBase {
    /// Records `angles` (yaw, theta_1..4, cogging x, cogging y).
    pub fn new(angles: [f64; 7]) -> Self {
        Self {
            entries: angles.map(|a| {
                let (s, c) = a.sin_cos();
                (a, s, c)
            }),
            chained: 0,
        }
    }

    /// Moves the base to the next sample's `angles`, in place: each entry by
    /// [`sin_cos_near`] from this one (the angles move little in a sample), re-anchored on
    /// `sin_cos` every [`Self::ANCHOR`] samples so that the rounding of the chained angle
    /// additions (a few ulps per sample) cannot accumulate beyond about `1e-14`.
    pub fn move_to(&mut self, angles: [f64; 7]) {
        if self.chained >= Self::ANCHOR {
            *self = Self::new(angles);
            return;
        }
        let e = &mut self.entries;
        let theta = [angles[1], angles[2], angles[3], angles[4]];
        let (s, c) = sin_cos_near4(theta, &e[1..5]);
        for k in [0, 5, 6] {
            let (s, c) = sin_cos_near(angles[k], e[k].0, e[k].1, e[k].2);
            e[k] = (angles[k], s, c);
        }
        for m in 0..4 {
            e[1 + m] = (theta[m], s[m], c[m]);
        }
        self.chained += 1;
    }

    /// Samples between two re-anchorings of [`AngleBase::move_to`].
    pub const ANCHOR: u32 = 64;

    /// `(sin, cos)` of `a`, near entry `k`.
    #[inline]
    pub fn sin_cos(&self, k: usize, a: f64) -> (f64, f64) {
        let (a0, s0, c0) = self.entries[k];
        sin_cos_near(a, a0, s0, c0)
    }
}

/// Per-motor force law with the amplifier and field imperfections of the parameters.
#[derive(Clone, Debug)]
pub struct ForceLaw {
    k: f64,
    h3: f64,
    offset: [[f64; 2]; 4],
    gain_b: f64,
    /// `sin, cos` of the phase error of phase b
    phase_b: (f64, f64),
    pwm: Option<(f64, f64)>,
}

impl ForceLaw {
    /// Force law from the parameters (switches respected).
    pub fn new(p: &StageParams) -> Self {
        let d = &p.disturbances;
        let k = p.motors.force_constant;
        let o = if d.current_offset.enabled {
            d.current_offset.force / k
        } else {
            0.0
        };
        let mut offset = [[0.0; 2]; 4];
        for (m, off) in offset.iter_mut().enumerate() {
            let psi = m as f64 * std::f64::consts::FRAC_PI_3;
            *off = [o * psi.cos(), o * psi.sin()];
        }
        Self {
            k,
            h3: if d.field_distortion.enabled {
                d.field_distortion.third_harmonic
            } else {
                0.0
            },
            offset,
            gain_b: if d.gain_mismatch.enabled {
                d.gain_mismatch.gain
            } else {
                0.0
            },
            phase_b: if d.gain_mismatch.enabled {
                d.gain_mismatch.phase.sin_cos()
            } else {
                (0.0, 1.0)
            },
            pwm: d
                .pwm_ripple
                .enabled
                .then_some((TAU * d.pwm_ripple.frequency, d.pwm_ripple.amplitude)),
        }
    }

    /// Thrust of motor `m` at electrical angle `theta` with loop currents `(i_a, i_b)` at
    /// time `t`.
    pub fn thrust(&self, m: usize, theta: f64, i: [f64; 2], t: f64) -> f64 {
        self.thrust_sc(m, theta.sin_cos(), i, t)
    }

    /// The thrusts of all four motors from `sin`, `cos` of their electrical angles and the
    /// eight phase currents, lane by lane (the same arithmetic as [`ForceLaw::thrust_sc`]).
    #[inline(always)]
    pub fn thrust4(&self, s1: [f64; 4], c1: [f64; 4], currents: &[f64; 8], t: f64) -> [f64; 4] {
        let (sp, cp) = self.phase_b;
        let mut f = [0.0; 4];
        for m in 0..4 {
            let (i0, i1) = (currents[2 * m], currents[2 * m + 1]);
            let mut ia = i0 + self.offset[m][0];
            let mut ib = (1.0 + self.gain_b) * (i1 * cp + i0 * sp) + self.offset[m][1];
            if let Some((w, a)) = self.pwm {
                let r = a * (w * t + m as f64).sin();
                ia += r;
                ib += r;
            }
            let (s, c) = (s1[m], c1[m]);
            let (s3, c3) = (s * (3.0 - 4.0 * s * s), c * (4.0 * c * c - 3.0));
            f[m] = self.k * (ia * (c + self.h3 * c3) + ib * (s - self.h3 * s3));
        }
        f
    }

    /// The part of [`ForceLaw::thrust4`] that is linear in the phase currents (no offsets, no
    /// ripple): `thrust4(c + g) = thrust4(c) + thrust4_linear(g)` up to rounding.
    #[inline(always)]
    pub fn thrust4_linear(&self, s1: [f64; 4], c1: [f64; 4], currents: &[f64; 8]) -> [f64; 4] {
        let (sp, cp) = self.phase_b;
        let mut f = [0.0; 4];
        for m in 0..4 {
            let (i0, i1) = (currents[2 * m], currents[2 * m + 1]);
            let ib = (1.0 + self.gain_b) * (i1 * cp + i0 * sp);
            let (s, c) = (s1[m], c1[m]);
            let (s3, c3) = (s * (3.0 - 4.0 * s * s), c * (4.0 * c * c - 3.0));
            f[m] = self.k * (i0 * (c + self.h3 * c3) + ib * (s - self.h3 * s3));
        }
        f
    }

    /// [`ForceLaw::thrust`] with `(sin theta, cos theta)` given.
    #[inline]
    pub fn thrust_sc(&self, m: usize, (s1, c1): (f64, f64), i: [f64; 2], t: f64) -> f64 {
        let (sp, cp) = self.phase_b;
        let mut ia = i[0] + self.offset[m][0];
        let mut ib = (1.0 + self.gain_b) * (i[1] * cp + i[0] * sp) + self.offset[m][1];
        if let Some((w, a)) = self.pwm {
            let r = a * (w * t + m as f64).sin();
            ia += r;
            ib += r;
        }
        // triple-angle formulas
        let (s3, c3) = (s1 * (3.0 - 4.0 * s1 * s1), c1 * (4.0 * c1 * c1 - 3.0));
        self.k * (ia * (c1 + self.h3 * c3) + ib * (s1 - self.h3 * s3))
    }
}
