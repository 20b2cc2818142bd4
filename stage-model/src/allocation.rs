//! The commutation law of Fig. 2: `tau^r = (Fx, Fy, Mz)` to four thrusts to eight phase
//! currents.
//!
//! * Minimum-norm allocation: `f = B^T (B B^T)^-1 tau^r`, `B` the 3x4 map of thrusts to the
//!   generalized force at the measured pose (nominal axes, coil lever arms).
//! * Current-limited allocation, when the minimum-norm thrusts exceed the limit
//!   `|f_k| <= K I_max`: `B` has a one-dimensional null space `n`, so every exact solution is
//!   `f_mn + t n`; if the box leaves an interval of `t`, the smallest such `f` is taken and
//!   `tau^r` is still produced exactly. Otherwise the QP
//!   `min ||B f - tau^r||^2 + rho ||f||^2` over the box is solved exactly over its `3^4`
//!   active sets (scaled to the unit box; `rho = 1e-9` only makes the minimizer unique;
//!   clarabel's interior-point solution, [`Allocator::limited_qp`], is the tests'
//!   cross-check): the closest feasible generalized force. `saturated` reports an active limit, `exact` whether `tau^r` is met.
//! * Currents: `i_k = (f_k / K) (cos theta^_k, sin theta^_k)` with the commutation angle
//!   `theta^_k` from the measured pose, the commutation offset, and yaw ignored unless
//!   compensated.
//!
//! ```
//! use stage_model::{allocation::Allocator, params::StageParams};
//! let a = Allocator::new(&StageParams::default());
//! let out = a.allocate([10.0, -5.0, 0.3], [0.0; 3]).unwrap();
//! assert!(!out.saturated);
//! assert!((out.achieved[0] - 10.0).abs() < 1e-12);
//! ```

use crate::motors::{sin_cos_near4, AngleBase, Geometry};
use crate::params::StageParams;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};
use std::cell::Cell;

/// Allocation errors.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AllocationError {
    /// Non-finite request.
    #[error("the force request {0:?} is not finite")]
    NonFinite([f64; 3]),
    /// The allocation matrix is singular at this pose.
    #[error("the motor allocation is singular at pose {0:?}")]
    Singular([f64; 3]),
    /// The QP failed.
    #[error("the current-limited allocation QP failed: {0}")]
    Qp(String),
}

/// Result of one allocation.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    /// Thrusts of X1, X2, Y1, Y2 (N).
    pub thrust: [f64; 4],
    /// Phase currents `(i_a, i_b)` per motor (A).
    pub currents: [[f64; 2]; 4],
    /// The generalized force the thrusts produce (nominal model).
    pub achieved: [f64; 3],
    /// Whether a current limit is active.
    pub saturated: bool,
    /// Whether the achieved force equals the request.
    pub exact: bool,
    /// Which motors are at their limit.
    pub at_limit: [bool; 4],
}

/// The commutation law.
#[derive(Clone, Debug)]
pub struct Allocator {
    geometry: Geometry,
    k: f64,
    limit: f64,
    offset: f64,
    /// `(sin, cos)` of the commutation offset
    offset_sc: (f64, f64),
    yaw_compensated: bool,
    /// The active set of the last current-limited QP ([`Allocator::limited`]), tried first.
    last_active_set: Cell<usize>,
}

impl Allocator {
    /// From the parameters.
    pub fn new(p: &StageParams) -> Self {
        let c = &p.disturbances.commutation;
        Self {
            geometry: Geometry::new(p),
            k: p.motors.force_constant,
            limit: p.motors.force_constant * p.motors.current_limit,
            offset: if c.enabled {
                c.offset.to_radians()
            } else {
                0.0
            },
            offset_sc: if c.enabled {
                c.offset.to_radians().sin_cos()
            } else {
                (0.0, 1.0)
            },
            yaw_compensated: !c.enabled || c.yaw_compensated,
            last_active_set: Cell::new(0),
        }
    }

    /// Thrust limit `K I_max` (N).
    pub fn thrust_limit(&self) -> f64 {
        self.limit
    }

    /// `B` at the measured pose: X motors `(1, 0, -(c_y - y))`, Y motors
    /// `(0, 1, c_x - x)` (nominal axes, force at the coil).
    pub fn matrix(&self, pose: [f64; 3]) -> Matrix3x4<f64> {
        let mut b = Matrix3x4::zeros();
        for k in 0..4 {
            let [cx, cy] = self.geometry.coil[k];
            if k < 2 {
                b[(0, k)] = 1.0;
                b[(2, k)] = -(cy - pose[1]);
            } else {
                b[(1, k)] = 1.0;
                b[(2, k)] = cx - pose[0];
            }
        }
        b
    }

    /// Minimum-norm thrusts for `tau` (no limits).
    pub fn min_norm(&self, tau: [f64; 3], pose: [f64; 3]) -> Result<[f64; 4], AllocationError> {
        let b = self.matrix(pose);
        let bbt: Matrix3<f64> = b * b.transpose();
        let inv = bbt.try_inverse().ok_or(AllocationError::Singular(pose))?;
        let f: Vector4<f64> = b.transpose() * (inv * Vector3::from(tau));
        Ok([f[0], f[1], f[2], f[3]])
    }

    /// Full commutation law: thrusts within the current limit, then phase currents.
    pub fn allocate(&self, tau: [f64; 3], pose: [f64; 3]) -> Result<Allocation, AllocationError> {
        self.allocate_with(tau, pose, None)
    }

    /// [`Allocator::allocate`] with the sines and cosines of the commutation angles taken by
    /// angle addition from `base` (the stage's [`AngleBase`]: yaw, then the four electrical
    /// angles) where the angles lie within its series range, and rotated by the commutation
    /// offset. The same currents to rounding; saves five `sin_cos` calls per sample.
    pub fn allocate_near(
        &self,
        tau: [f64; 3],
        pose: [f64; 3],
        base: &AngleBase,
    ) -> Result<Allocation, AllocationError> {
        self.allocate_with(tau, pose, Some(base))
    }

    fn allocate_with(
        &self,
        tau: [f64; 3],
        pose: [f64; 3],
        base: Option<&AngleBase>,
    ) -> Result<Allocation, AllocationError> {
        if tau.iter().chain(pose.iter()).any(|v| !v.is_finite()) {
            return Err(AllocationError::NonFinite(tau));
        }
        let mut thrust = self.min_norm(tau, pose)?;
        let mut saturated = false;
        let mut exact = true;
        if thrust.iter().any(|f| f.abs() > self.limit) {
            saturated = true;
            match self.exact_within_limits(thrust, pose) {
                Some(f) => thrust = f,
                None => {
                    thrust = self.limited_from(tau, pose, thrust)?;
                    exact = false;
                }
            }
        }
        let ach = self.matrix(pose) * Vector4::from(thrust);
        let tol = 1e-7 * self.limit;
        let at_limit = thrust.map(|f| saturated && f.abs() >= self.limit - tol);
        let p = if self.yaw_compensated {
            pose
        } else {
            [pose[0], pose[1], 0.0]
        };
        let commutation: [(f64, f64); 4] = match base {
            None => {
                let angles = self.geometry.electrical_angles(p);
                angles.map(|a| (a + self.offset).sin_cos())
            }
            Some(b) => {
                let yaw = b.sin_cos(0, p[2]);
                let angles = self.geometry.electrical_angles_with(p, yaw);
                let (s, c) = sin_cos_near4(angles, &b.entries[1..5]);
                let (so, co) = self.offset_sc;
                std::array::from_fn(|k| (s[k] * co + c[k] * so, c[k] * co - s[k] * so))
            }
        };
        let currents = std::array::from_fn(|k| {
            let (s, c) = commutation[k];
            let amp = thrust[k] / self.k;
            [amp * c, amp * s]
        });
        Ok(Allocation {
            thrust,
            currents,
            achieved: [ach[0], ach[1], ach[2]],
            saturated,
            exact,
            at_limit,
        })
    }

    /// The controller's commutation angle for motor `k` at the measured pose.
    pub fn commutation_angle(&self, k: usize, pose: [f64; 3]) -> f64 {
        let p = if self.yaw_compensated {
            pose
        } else {
            [pose[0], pose[1], 0.0]
        };
        self.geometry.electrical_angle(k, p) + self.offset
    }

    /// The smallest exact solution `f_mn + t n` inside the box, if any (see module docs).
    pub fn exact_within_limits(&self, f_mn: [f64; 4], pose: [f64; 3]) -> Option<[f64; 4]> {
        let b = self.matrix(pose);
        let n = null_vector(&b)?;
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..4 {
            if n[i].abs() < 1e-14 {
                if f_mn[i].abs() > self.limit {
                    return None;
                }
                continue;
            }
            let a = (-self.limit - f_mn[i]) / n[i];
            let c = (self.limit - f_mn[i]) / n[i];
            lo = lo.max(a.min(c));
            hi = hi.min(a.max(c));
        }
        if lo > hi {
            return None;
        }
        // f_mn is orthogonal to n, so ||f_mn + t n|| grows with |t|: take t closest to 0
        let t = 0.0_f64.clamp(lo, hi);
        Some(std::array::from_fn(|i| {
            (f_mn[i] + t * n[i]).clamp(-self.limit, self.limit)
        }))
    }

    /// The current-limited QP (see module docs), solved exactly by its active sets: the QP
    /// is strictly convex (`rho > 0`), so its minimizer is the minimizer of the reduced
    /// problem of its own active set, and it is the feasible candidate of least cost among
    /// the `3^4` sets (each bound free, at `+limit` or at `-limit`). No allocation, and
    /// cheaper than an interior-point solve ([`Allocator::limited_qp`], the cross-check in
    /// the tests), which matters in saturated runs where every sample needs it:
    /// `geso simulate --order 12 --bandwidth 1e6 --sample-time 1e-5` took 40 s with the
    /// interior-point solve and takes 6 s.
    pub fn limited(&self, tau: [f64; 3], pose: [f64; 3]) -> Result<[f64; 4], AllocationError> {
        self.limited_from(tau, pose, self.min_norm(tau, pose)?)
    }

    /// [`Allocator::limited`] given the minimum-norm thrusts `f_mn` the caller has already.
    fn limited_from(
        &self,
        tau: [f64; 3],
        pose: [f64; 3],
        f_mn: [f64; 4],
    ) -> Result<[f64; 4], AllocationError> {
        // the unit-box scaling of `limited_qp`: g = f / limit, rho = 1e-9
        let b = self.matrix(pose);
        let tau_s = Vector3::from(tau) / self.limit;
        let rho = 1e-9;
        let h = b.transpose() * b + nalgebra::Matrix4::identity() * rho;
        let c = b.transpose() * tau_s;
        let finish = |g: Vector4<f64>| -> [f64; 4] {
            std::array::from_fn(|k| (g[k] * self.limit).clamp(-self.limit, self.limit))
        };
        // first the bounds the minimum-norm thrusts exceed, then the last sample's active
        // set, then all 81: a candidate that meets the optimality conditions with a margin is
        // the minimizer (strict convexity), the one the least-cost rule picks
        let guess = (0..4).rev().fold(0, |code, k| {
            3 * code
                + match f_mn[k] {
                    f if f > self.limit => 1,
                    f if f < -self.limit => 2,
                    _ => 0,
                }
        });
        let cost = |g: &Vector4<f64>| (b * g - tau_s).norm_squared() + rho * g.norm_squared();
        let mut best: Option<(Vector4<f64>, f64, usize)> = None;
        let hint = self.last_active_set.get();
        for code in [guess, hint].into_iter().chain(0..81usize) {
            let Some(g) = active_set_candidate(&h, &c, code) else {
                continue;
            };
            if meets_kkt_strictly(&h, &c, &g, code) {
                self.last_active_set.set(code);
                return Ok(finish(g));
            }
            let j = cost(&g);
            if best.as_ref().is_none_or(|(_, bj, _)| j < *bj) {
                best = Some((g, j, code));
            }
        }
        let (g, _, code) =
            best.ok_or_else(|| AllocationError::Qp("no feasible active set".into()))?;
        self.last_active_set.set(code);
        Ok(finish(g))
    }

    /// The same QP as [`Allocator::limited`], solved by clarabel's interior-point method
    /// (the second method the tests compare with).
    pub fn limited_qp(&self, tau: [f64; 3], pose: [f64; 3]) -> Result<[f64; 4], AllocationError> {
        // variables g = f / limit in the unit box, request scaled alike
        let b = self.matrix(pose);
        let tau_s = Vector3::from(tau) / self.limit;
        let btb = b.transpose() * b;
        let rho = 1e-9;
        // P = 2 (B^T B + rho I), upper triangle in CSC
        let mut colptr = vec![0usize];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for j in 0..4 {
            for i in 0..=j {
                rowval.push(i);
                nzval.push(2.0 * (btb[(i, j)] + if i == j { rho } else { 0.0 }));
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(4, 4, colptr, rowval, nzval);
        let q: Vec<f64> = (b.transpose() * tau_s * -2.0).iter().copied().collect();
        // rows 0..4: f <= limit; rows 4..8: -f <= limit
        let a = CscMatrix::new(
            8,
            4,
            vec![0, 2, 4, 6, 8],
            vec![0, 4, 1, 5, 2, 6, 3, 7],
            vec![1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0],
        );
        let bvec = vec![1.0; 8];
        let cones = [NonnegativeConeT(8)];
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: 1e-12,
            tol_gap_rel: 1e-12,
            tol_feas: 1e-12,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &bvec, &cones, settings)
            .map_err(|e| AllocationError::Qp(format!("{e:?}")))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            s => return Err(AllocationError::Qp(format!("{s:?}"))),
        }
        let x = &solver.solution.x;
        Ok(std::array::from_fn(|k| {
            (x[k] * self.limit).clamp(-self.limit, self.limit)
        }))
    }
}

/// The unit null vector of a 3x4 matrix of rank 3 from its cofactors,
/// `n_i = (-1)^i det(B without column i)` (`B n` is the expansion of a 4x4 determinant with a
/// repeated row, so zero); `None` when `B` is rank-deficient.
fn null_vector(b: &Matrix3x4<f64>) -> Option<Vector4<f64>> {
    let minor = |skip: usize| {
        let col = |q: usize| if q < skip { q } else { q + 1 };
        Matrix3::from_fn(|r, q| b[(r, col(q))]).determinant()
    };
    let n = Vector4::new(minor(0), -minor(1), minor(2), -minor(3));
    let norm = n.norm();
    (norm > 0.0 && norm.is_finite()).then(|| n / norm)
}

/// Each bound's state in active set `code` (base 3, bound `k` in digit `k`): 0 free, 1 at
/// `+1`, 2 at `-1`.
fn active_set_states(code: usize) -> [usize; 4] {
    let mut rest = code;
    std::array::from_fn(|_| {
        let v = rest % 3;
        rest /= 3;
        v
    })
}

/// The minimizer of `g^T H g - 2 c^T g` with the bounds of active set `code` held and the
/// others free, when it lies in the unit box (`None` when not, or when its reduced system
/// is singular).
fn active_set_candidate(h: &Matrix4<f64>, c: &Vector4<f64>, code: usize) -> Option<Vector4<f64>> {
    let state = active_set_states(code);
    let mut g = Vector4::from(state.map(|st| match st {
        1 => 1.0,
        2 => -1.0,
        _ => 0.0,
    }));
    // the free variables solve H_FF g_F = c_F - H_FB g_B
    let (mut free, mut nf) = ([0usize; 4], 0);
    for k in (0..4).filter(|&k| state[k] == 0) {
        free[nf] = k;
        nf += 1;
    }
    let free = &free[..nf];
    if nf > 0 {
        let mut m = [[0.0; 5]; 4];
        for (r, &i) in free.iter().enumerate() {
            let mut rhs = c[i];
            for j in 0..4 {
                if state[j] != 0 {
                    rhs -= h[(i, j)] * g[j];
                }
            }
            for (q, &j) in free.iter().enumerate() {
                m[r][q] = h[(i, j)];
            }
            m[r][nf] = rhs;
        }
        let x = solve_small(&mut m, nf)?;
        for (r, &i) in free.iter().enumerate() {
            g[i] = x[r];
        }
    }
    g.iter().all(|v| v.abs() <= 1.0 + 1e-12).then_some(g)
}

/// Whether `g`, the candidate of active set `code`, meets the optimality conditions of the
/// box QP with a margin: free variables inside the box by `1e-9`, and every held bound's
/// multiplier (`-(H g - c)_k` at `+1`, `(H g - c)_k` at `-1`) above `1e-9` of the problem's
/// scale. Then `g` is the QP's unique minimizer; near a tie (a multiplier about zero) the
/// caller enumerates all sets instead.
fn meets_kkt_strictly(h: &Matrix4<f64>, c: &Vector4<f64>, g: &Vector4<f64>, code: usize) -> bool {
    let state = active_set_states(code);
    let grad = h * g - c;
    let scale = h.amax() + c.amax();
    let margin = 1e-9 * scale;
    (0..4).all(|k| match state[k] {
        0 => g[k].abs() < 1.0 - 1e-9,
        1 => -grad[k] > margin,
        _ => grad[k] > margin,
    })
}

/// Solves the `n x n` system in the first `n` rows of `m` (augmented with the right-hand
/// side in column `n`) by Gaussian elimination with partial pivoting; `None` if singular.
fn solve_small(m: &mut [[f64; 5]; 4], n: usize) -> Option<[f64; 4]> {
    for col in 0..n {
        let piv = (col..n).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
        if !(m[piv][col].abs() > 0.0) {
            return None;
        }
        m.swap(col, piv);
        for r in col + 1..n {
            let f = m[r][col] / m[col][col];
            for k in col..=n {
                m[r][k] -= f * m[col][k];
            }
        }
    }
    let mut x = [0.0; 4];
    for r in (0..n).rev() {
        let mut v = m[r][n];
        for k in r + 1..n {
            v -= m[r][k] * x[k];
        }
        x[r] = v / m[r][r];
    }
    Some(x)
}
