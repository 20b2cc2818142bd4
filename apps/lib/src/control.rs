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
//! use geso::control::{ControllerKind, TrackingLaw};
//! let law = TrackingLaw::paper(ControllerKind::Geso, [8.0, 8.0, 0.1], [1e3; 3], 0.0);
//! // at the reference with an estimated disturbance of 0.5 m/s^2: tau = -M xi^
//! let tau = law.force(0.0, &[[0.0; 3]; 3], [0.0; 3], [0.0; 3], [0.5, 0.0, 0.0]);
//! assert_eq!(tau[0], -4.0);
//! ```

use serde::{Deserialize, Serialize};

/// Which law.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Law (10) with the GESO's disturbance estimate.
    #[default]
    Geso,
    /// PD with acceleration feed-forward (law (10) without `xi^`).
    Pdff,
}

/// How the sampled law (10) uses the disturbance estimate over the hold interval.
///
/// The force computed at `t_k` is held over `[t_k, t_k + T]`, and over that interval it meets
/// the disturbance `xi(t_k + s)`, not `xi(t_k)`. The GESO estimates `xi` and its first
/// `m - 1` derivatives, and its model (`xi^(m) = 0`) makes `xi` a polynomial of degree
/// `m - 1` over the interval, whose average is
///
/// ```text
/// (1/T) int_0^T sum_j xi^(j) s^j / j! ds = sum_{j < m} xi^(j) T^j / (j + 1)!
/// ```
///
/// ```
/// use geso::control::Compensation;
/// // xi = 1 + 2 s over an interval of 0.1 s averages 1 + 2 * 0.05
/// let xi = [1.0, 2.0, 0.0];
/// assert!((Compensation::Interval.estimate(3, 0.1, |j| xi[j]) - 1.1).abs() < 1e-15);
/// assert_eq!(Compensation::Hold.estimate(3, 0.1, |j| xi[j]), 1.0);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compensation {
    /// `xi^[k]` held over the interval (law (10) sampled as written)
    Hold,
    /// the interval average above (the default)
    #[default]
    Interval,
}

impl Compensation {
    /// The disturbance estimate law (10) subtracts, from the estimates `derivative(j)` of
    /// `xi^(j)`, `j = 0..order`, and the sample time.
    pub fn estimate(
        self,
        order: usize,
        sample_time: f64,
        derivative: impl Fn(usize) -> f64,
    ) -> f64 {
        match self {
            Self::Hold => derivative(0),
            Self::Interval => {
                // w_j = T^j / (j + 1)!
                let (mut sum, mut w) = (0.0, 1.0);
                for j in 0..order {
                    sum += w * derivative(j);
                    w *= sample_time / (j + 2) as f64;
                }
                sum
            }
        }
    }
}

/// The gains `k_p`, `k_d` of the tracking law per axis (entries past a plant's axes are
/// not used).
///
/// ```
/// use geso::control::LawGains;
/// // the ADRC literature's closed-loop bandwidth w_c: both poles at -w_c
/// let g = LawGains::bandwidth(20.0, 1.0);
/// assert_eq!((g.kp[0], g.kd[0]), (400.0, 40.0));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LawGains {
    /// `k_p` per axis (1/s^2)
    pub kp: [f64; 3],
    /// `k_d` per axis (1/s)
    pub kd: [f64; 3],
}

impl LawGains {
    /// The paper's gains: `w0 = 4 pi`, `zeta = 0.7`.
    pub fn paper() -> Self {
        Self::bandwidth(4.0 * std::f64::consts::PI, 0.7)
    }

    /// `k_p = w0^2`, `k_d = 2 zeta w0` on every axis (`zeta = 1`: the closed-loop bandwidth
    /// `w_c = w0` of the ADRC literature, both poles at `-w_c`).
    pub fn bandwidth(w0: f64, zeta: f64) -> Self {
        Self {
            kp: [w0 * w0; 3],
            kd: [2.0 * zeta * w0; 3],
        }
    }

    /// The law of `kind` with these gains.
    pub fn tracking_law(
        &self,
        kind: ControllerKind,
        mass: [f64; 3],
        limit: [f64; 3],
        clutch_time: f64,
    ) -> TrackingLaw {
        TrackingLaw {
            kind,
            kp: self.kp,
            kd: self.kd,
            mass,
            limit,
            clutch_time,
        }
    }
}

impl Default for LawGains {
    fn default() -> Self {
        Self::paper()
    }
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
        LawGains::paper().tracking_law(kind, mass, limit, clutch_time)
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
        LawGains::bandwidth(w0, zeta).tracking_law(kind, mass, limit, clutch_time)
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

#[cfg(test)]
mod tests {
    use super::Compensation;

    #[test]
    fn the_interval_estimate_is_the_exact_average_of_the_model_polynomial() {
        // xi(s) = sum_j c_j s^j / j!, degree 4 (m = 5), averaged over [0, T] by the closed
        // form of the integral of each power: T^j / (j + 1)!
        let c = [0.3, -2.0, 50.0, -4e3, 2e5];
        let t: f64 = 1e-4;
        let exact: f64 = (0..5)
            .map(|j| {
                let fact: f64 = (1..=j + 1).map(|k| k as f64).product();
                c[j] * t.powi(j as i32) / fact
            })
            .sum();
        let got = Compensation::Interval.estimate(5, t, |j| c[j]);
        assert!(
            (got - exact).abs() <= 1e-15 * exact.abs(),
            "{got} vs {exact}"
        );
        // and by Simpson's rule on the polynomial itself (a second method, exact for cubics,
        // error T^4 max|xi''''| / 2880 for the quartic term)
        let xi = |s: f64| {
            (0..5)
                .map(|j| {
                    let fact: f64 = (1..=j).map(|k| k as f64).product();
                    c[j] * s.powi(j as i32) / fact
                })
                .sum::<f64>()
        };
        let simpson = (xi(0.0) + 4.0 * xi(t / 2.0) + xi(t)) / 6.0;
        assert!((got - simpson).abs() <= 1e-12, "{got} vs {simpson}");
        // only the first `order` derivatives count
        assert_eq!(Compensation::Interval.estimate(1, t, |j| c[j]), c[0]);
    }
}
