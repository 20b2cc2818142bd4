//! Reference trajectories smooth enough for an order-5 observer: every one gives `q^r` and
//! its derivatives up to order 7 in closed form.
//!
//! * [`PointToPoint`]: rest-to-rest along a straight line with the degree-9 smoothstep
//!   `s(u) = 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9` (derivatives 1 to 4 vanish at both
//!   ends, so `q^r` is C^4 at the joins and polynomial, hence C^inf, inside);
//! * [`Scan`]: constant-velocity scan with smoothstep velocity ramps;
//! * [`Circle`] and [`Lissajous`]: paths in the plane along a path parameter with the same
//!   smooth ramps; derivatives of `sin`/`cos` of the parameter by power-series composition;
//! * [`Chain`]: segments one after the other (each starts where and when the previous one
//!   ends), holding the last point after the end.
//!
//! ```
//! use stage_model::trajectory::{PointToPoint, Trajectory};
//! let move_y = PointToPoint { from: [0.0; 3], to: [0.0, 0.01, 0.0], start: 0.0, duration: 0.5 };
//! let r = move_y.eval(0.25);
//! assert!((r.d[0][1] - 0.005).abs() < 1e-15); // halfway
//! assert_eq!(move_y.eval(1.0).d[1], [0.0; 3]); // at rest after the end
//! ```

/// Number of derivatives provided (0..=7).
pub const ORDERS: usize = 8;

/// `d[k]` is the k-th time derivative of `(x, y, phi)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// derivatives 0..=7
    pub d: [[f64; 3]; ORDERS],
}

/// A reference trajectory.
pub trait Trajectory: Send + Sync {
    /// The reference at time `t`.
    fn eval(&self, t: f64) -> Reference;
    /// Position, velocity and acceleration at `t`: the first three entries of
    /// [`Trajectory::eval`], bit for bit, computed without the higher derivatives where a
    /// trajectory overrides it (what a tracking law needs at every sample).
    fn motion(&self, t: f64) -> [[f64; 3]; 3] {
        let r = self.eval(t);
        [r.d[0], r.d[1], r.d[2]]
    }
    /// End time.
    fn end(&self) -> f64;
}

/// Coefficients (ascending) of the degree-9 smoothstep.
const S9: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];

/// Derivatives `0..N` of the polynomial `c` (ascending, at most 12 coefficients) at `u`,
/// without allocation.
fn poly_derivs<const N: usize>(c: &[f64], u: f64) -> [f64; N] {
    let mut coef = [0.0; 12];
    let len = c.len().min(12);
    coef[..len].copy_from_slice(&c[..len]);
    let mut out = [0.0; N];
    for (k, slot) in out.iter_mut().enumerate() {
        if k >= len {
            break;
        }
        let live = &coef[..len - k];
        *slot = live.iter().rev().fold(0.0, |a, v| a * u + v);
        for i in 0..len - k - 1 {
            coef[i] = coef[i + 1] * (i + 1) as f64;
        }
    }
    out
}

/// A scalar motion profile: distance `length` at cruise speed `speed` with smoothstep ramps
/// of `ramp` seconds; derivatives 0..=7 at time `t` (from 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Profile {
    /// total distance (units of the path parameter)
    pub length: f64,
    /// cruise speed
    pub speed: f64,
    /// ramp time (s)
    pub ramp: f64,
}

impl Profile {
    /// Duration `ramp + length / speed`.
    pub fn duration(&self) -> f64 {
        self.ramp + self.length / self.speed
    }

    fn ramp_up(&self, t: f64) -> [f64; ORDERS] {
        // s(t) = V T I(t/T), I the antiderivative of S9
        let mut anti = [0.0; 11];
        for (i, c) in S9.iter().enumerate() {
            anti[i + 1] = c / (i + 1) as f64;
        }
        let u: [f64; ORDERS] = poly_derivs(&anti, t / self.ramp);
        std::array::from_fn(|k| self.speed * self.ramp * u[k] * self.ramp.powi(-(k as i32)))
    }

    /// Derivatives 0..=7 of the path parameter.
    pub fn eval(&self, t: f64) -> [f64; ORDERS] {
        let total = self.duration();
        let mut out = [0.0; ORDERS];
        if t <= 0.0 {
            return out;
        }
        if t >= total {
            out[0] = self.length;
            return out;
        }
        if t < self.ramp && t <= total - self.ramp {
            return self.ramp_up(t);
        }
        if t > total - self.ramp {
            let r = self.ramp_up(total - t);
            for k in 0..ORDERS {
                out[k] = if k == 0 {
                    self.length - r[0]
                } else if k % 2 == 1 {
                    r[k]
                } else {
                    -r[k]
                };
            }
            return out;
        }
        out[0] = 0.5 * self.speed * self.ramp + self.speed * (t - self.ramp);
        out[1] = self.speed;
        out
    }
}

/// Rest-to-rest move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointToPoint {
    /// start pose
    pub from: [f64; 3],
    /// end pose
    pub to: [f64; 3],
    /// start time (s)
    pub start: f64,
    /// duration (s)
    pub duration: f64,
}

impl PointToPoint {
    /// Derivatives `0..N` of the reference at `t`.
    #[inline]
    fn derivatives<const N: usize>(&self, t: f64) -> [[f64; 3]; N] {
        let u = ((t - self.start) / self.duration).clamp(0.0, 1.0);
        let s: [f64; N] = poly_derivs(&S9, u);
        let mut d = [[0.0; 3]; N];
        for k in 0..N {
            let scale = self.duration.powi(-(k as i32));
            for a in 0..3 {
                let delta = self.to[a] - self.from[a];
                d[k][a] = if k == 0 {
                    self.from[a] + delta * s[0]
                } else if u <= 0.0 || u >= 1.0 {
                    0.0
                } else {
                    delta * s[k] * scale
                };
            }
        }
        d
    }
}

impl Trajectory for PointToPoint {
    fn eval(&self, t: f64) -> Reference {
        Reference {
            d: self.derivatives(t),
        }
    }
    fn motion(&self, t: f64) -> [[f64; 3]; 3] {
        self.derivatives(t)
    }
    fn end(&self) -> f64 {
        self.start + self.duration
    }
}

/// Constant-velocity scan along a straight line in the plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scan {
    /// start point (x, y)
    pub from: [f64; 2],
    /// end point
    pub to: [f64; 2],
    /// cruise speed (m/s)
    pub speed: f64,
    /// ramp time (s)
    pub ramp: f64,
    /// start time (s)
    pub start: f64,
}

impl Scan {
    fn profile(&self) -> Profile {
        let l = (self.to[0] - self.from[0]).hypot(self.to[1] - self.from[1]);
        Profile {
            length: l,
            speed: self.speed,
            ramp: self.ramp,
        }
    }
}

impl Trajectory for Scan {
    fn eval(&self, t: f64) -> Reference {
        let p = self.profile();
        let s = p.eval(t - self.start);
        let (dx, dy) = (self.to[0] - self.from[0], self.to[1] - self.from[1]);
        let l = p.length.max(f64::MIN_POSITIVE);
        let mut d = [[0.0; 3]; ORDERS];
        for k in 0..ORDERS {
            d[k][0] = s[k] * dx / l + if k == 0 { self.from[0] } else { 0.0 };
            d[k][1] = s[k] * dy / l + if k == 0 { self.from[1] } else { 0.0 };
        }
        Reference { d }
    }
    fn end(&self) -> f64 {
        self.start + self.profile().duration()
    }
}

/// Taylor coefficients (`c_k = f^(k)/k!`) of `(sin u(t), cos u(t))` from those of `u`.
fn sin_cos_series(u: &[f64; ORDERS]) -> ([f64; ORDERS], [f64; ORDERS]) {
    let mut s = [0.0; ORDERS];
    let mut c = [0.0; ORDERS];
    (s[0], c[0]) = u[0].sin_cos();
    for k in 1..ORDERS {
        let (mut ss, mut cc) = (0.0, 0.0);
        for j in 1..=k {
            ss += j as f64 * u[j] * c[k - j];
            cc -= j as f64 * u[j] * s[k - j];
        }
        s[k] = ss / k as f64;
        c[k] = cc / k as f64;
    }
    (s, c)
}

fn to_series(d: &[f64; ORDERS]) -> [f64; ORDERS] {
    let mut f = 1.0;
    std::array::from_fn(|k| {
        if k > 0 {
            f *= k as f64;
        }
        d[k] / f
    })
}

fn from_series(c: &[f64; ORDERS]) -> [f64; ORDERS] {
    let mut f = 1.0;
    std::array::from_fn(|k| {
        if k > 0 {
            f *= k as f64;
        }
        c[k] * f
    })
}

/// A circle of `radius` about `center`, starting at angle 0 (the point `center + (r, 0)`),
/// travelled `turns` times at `speed` m/s with smooth ramps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// centre (m)
    pub center: [f64; 2],
    /// radius (m)
    pub radius: f64,
    /// path speed (m/s)
    pub speed: f64,
    /// number of turns
    pub turns: f64,
    /// ramp time (s)
    pub ramp: f64,
    /// start time (s)
    pub start: f64,
}

impl Circle {
    fn profile(&self) -> Profile {
        Profile {
            length: std::f64::consts::TAU * self.turns,
            speed: self.speed / self.radius,
            ramp: self.ramp,
        }
    }
}

impl Trajectory for Circle {
    fn eval(&self, t: f64) -> Reference {
        let th = to_series(&self.profile().eval(t - self.start));
        let (s, c) = sin_cos_series(&th);
        let (x, y) = (from_series(&c), from_series(&s));
        let mut d = [[0.0; 3]; ORDERS];
        for k in 0..ORDERS {
            d[k][0] = self.radius * x[k] + if k == 0 { self.center[0] } else { 0.0 };
            d[k][1] = self.radius * y[k] + if k == 0 { self.center[1] } else { 0.0 };
        }
        Reference { d }
    }
    fn end(&self) -> f64 {
        self.start + self.profile().duration()
    }
}

/// A Lissajous path `x = cx + A sin(a theta + delta)`, `y = cy + B sin(b theta)` along the
/// parameter `theta` (rad) with smooth ramps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lissajous {
    /// centre (m)
    pub center: [f64; 2],
    /// amplitudes (m)
    pub amplitude: [f64; 2],
    /// integer-like frequency ratios (a, b)
    pub ratio: [f64; 2],
    /// phase delta (rad)
    pub phase: f64,
    /// total parameter travel (rad)
    pub length: f64,
    /// parameter rate (rad/s)
    pub rate: f64,
    /// ramp time (s)
    pub ramp: f64,
    /// start time (s)
    pub start: f64,
}

impl Trajectory for Lissajous {
    fn eval(&self, t: f64) -> Reference {
        let prof = Profile {
            length: self.length,
            speed: self.rate,
            ramp: self.ramp,
        };
        let th = to_series(&prof.eval(t - self.start));
        let mut d = [[0.0; 3]; ORDERS];
        for axis in 0..2 {
            let mut u = th.map(|v| v * self.ratio[axis]);
            if axis == 0 {
                u[0] += self.phase;
            }
            let (s, _) = sin_cos_series(&u);
            let v = from_series(&s);
            for k in 0..ORDERS {
                d[k][axis] =
                    self.amplitude[axis] * v[k] + if k == 0 { self.center[axis] } else { 0.0 };
            }
        }
        Reference { d }
    }
    fn end(&self) -> f64 {
        self.start + self.ramp + self.length / self.rate
    }
}

/// Segments one after the other; each segment's own `start` is ignored and replaced by the
/// end of the previous one (the first starts at `start`). Positions add up: each segment is
/// taken relative to its own start point and offset to the end point of the previous one.
pub struct Chain {
    segments: Vec<(f64, Box<dyn Trajectory>)>,
}

impl Chain {
    /// Builds the chain from segments defined with `start = 0`.
    pub fn new(start: f64, segments: Vec<Box<dyn Trajectory>>) -> Self {
        let mut t = start;
        let mut out = Vec::with_capacity(segments.len());
        for s in segments {
            let len = s.end();
            out.push((t, s));
            t += len;
        }
        Self { segments: out }
    }
}

impl Trajectory for Chain {
    fn eval(&self, t: f64) -> Reference {
        let mut offset = [0.0; 3];
        for (k, (t0, seg)) in self.segments.iter().enumerate() {
            let start_pose = seg.eval(0.0).d[0];
            let last = k + 1 == self.segments.len();
            if t < t0 + seg.end() || last {
                let mut r = seg.eval(t - t0);
                for a in 0..3 {
                    r.d[0][a] += offset[a] - start_pose[a];
                }
                return r;
            }
            let end_pose = seg.eval(seg.end()).d[0];
            for a in 0..3 {
                offset[a] += end_pose[a] - start_pose[a];
            }
        }
        Reference {
            d: [[0.0; 3]; ORDERS],
        }
    }
    fn end(&self) -> f64 {
        self.segments
            .last()
            .map(|(t0, s)| t0 + s.end())
            .unwrap_or(0.0)
    }
}
