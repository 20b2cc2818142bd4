//! Frequency responses of the closed loop and its stability margins.
//!
//! Responses (`G(z) = C (z I - A)^-1 B + D` at `z = e^(j w T)`, or `G(s)` at `s = j w`):
//!
//! * `disturbance_to_error`: an input force disturbance `d` to the tracking error;
//! * `noise_to_position` and `noise_to_force`: sensor noise `nu` to the true position and to
//!   the force command;
//! * `reference_to_error`: a reference `q^r = e^(j w t)` (with its velocity `j w q^r` and
//!   acceleration `-w^2 q^r`, taken half a sample later by the sampled law) to the error;
//! * `loop_at_plant_input`: `L = -eps k^T (z I - A_0)^-1 b`, the loop broken at the plant
//!   input (the closed loop's characteristic polynomial is `det(z I - A_0) (1 + L)`), and
//!   the sensitivity `S = 1 / (1 + L)`.
//!
//! Margins of `L`: the gain margins are the ends of the stable `eps` range over the loop's
//! `eps` ([`super::eps_range`], exact; the frequency is that of the poles on the boundary
//! there); the phase margin `180 deg + arg L` at the gain crossover `|L| = 1` (found on a
//! logarithmic grid of 4000 points over the seven decades below the top frequency and
//! refined by bisection), the delay margin `PM / w_c` (the
//! smallest over all crossovers), and the modulus margin `1 / max |S|` (grid maximum refined
//! by golden-section search).

use super::eps_range::{stable_range, EpsRange};
use super::loop_model::{ClosedLoop, LoopError};
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;

/// The names of the responses, in the order of [`Responses::values`].
pub const RESPONSES: [&str; 5] = [
    "disturbance_to_error",
    "noise_to_position",
    "noise_to_force",
    "reference_to_error",
    "loop_at_plant_input",
];

/// Frequency responses on a grid.
#[derive(Clone, Debug, Serialize)]
pub struct Responses {
    /// frequencies (rad/s)
    pub omega: Vec<f64>,
    /// per response of [`RESPONSES`], the complex values `[re, im]` at `omega`
    pub values: Vec<Vec<[f64; 2]>>,
}

/// A margin with the frequency where it occurs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Margin {
    /// the margin (dB, degrees, seconds or the plain ratio)
    pub value: f64,
    /// rad/s
    pub omega: f64,
}

/// The stability margins of the loop at the plant input.
#[derive(Clone, Debug, Serialize)]
pub struct Margins {
    /// upper gain margin (dB): the loop gain may grow by this much (`eps` up to `high`)
    pub gain_db: Option<Margin>,
    /// lower gain margin (dB, negative): the loop gain may fall by this much
    pub gain_low_db: Option<Margin>,
    /// phase margin (degrees)
    pub phase_deg: Option<Margin>,
    /// delay margin (s): the extra delay at the plant input that destabilizes the loop
    pub delay_s: Option<Margin>,
    /// modulus margin `1 / max |S|`
    pub modulus: Margin,
}

impl ClosedLoop {
    /// `(z I - A) ^-1 B` solved at one frequency for the matrices `a`, `b`.
    fn resolvent(&self, a: &Mat<f64>, b: &Mat<f64>, omega: f64) -> Mat<Complex64> {
        let n = a.nrows();
        let z = match self.sample_time {
            Some(t) => Complex64::from_polar(1.0, omega * t),
            None => Complex64::new(0.0, omega),
        };
        let m = Mat::from_fn(n, n, |i, j| {
            let d = if i == j { z } else { Complex64::new(0.0, 0.0) };
            d - Complex64::new(a[(i, j)], 0.0)
        });
        let rhs = Mat::from_fn(n, b.ncols(), |i, j| Complex64::new(b[(i, j)], 0.0));
        m.partial_piv_lu().solve(&rhs)
    }

    /// `L(w)` at the plant input, many frequencies: the transfer reduced once
    /// ([`super::hessenberg`]), each frequency `O(n^2)`.
    pub fn loop_gain_fn(&self, eps: f64) -> impl Fn(f64) -> Complex64 + '_ {
        let n = self.a0.nrows();
        let b: Vec<f64> = (0..n).map(|i| self.b_eps[(i, 0)]).collect();
        let k: Vec<f64> = (0..n).map(|j| self.k_row[(0, j)]).collect();
        // sampled: (z I - A_0) = (z - 1) I - (A_0 - I), with z - 1 = -2 sin^2(w T / 2) + j
        // sin(w T) free of the cancellation near z = 1 (the shifted form of A_0)
        let tf = super::hessenberg::HessenbergTransfer::new(&self.a0_shift, &b, &k);
        let t = self.sample_time;
        move |omega: f64| {
            let z = match t {
                Some(t) => {
                    let half = 0.5 * omega * t;
                    Complex64::new(-2.0 * half.sin().powi(2), (omega * t).sin())
                }
                None => Complex64::new(0.0, omega),
            };
            -tf.at(z) * eps
        }
    }

    /// `L(w)` at the plant input (see the module docs).
    pub fn loop_gain(&self, eps: f64, omega: f64) -> Complex64 {
        let x = self.resolvent(&self.a0, &self.b_eps, omega);
        let n = self.a0.nrows();
        let kx: Complex64 = (0..n).map(|j| x[(j, 0)] * self.k_row[(0, j)]).sum();
        -kx * eps
    }

    /// The closed-loop transfer from input `input` to output `output` of
    /// [`super::loop_model::INPUTS`] and [`super::loop_model::OUTPUTS`] at `omega`, with the
    /// reference input weighted as in the module docs when `input` is the reference.
    fn transfer(&self, weights: &[Complex64; 5], output: usize, omega: f64) -> Complex64 {
        let n = self.a.nrows();
        let bw = Mat::from_fn(n, 1, |i, _| {
            (0..5)
                .map(|j| weights[j] * self.b[(i, j)])
                .sum::<Complex64>()
        });
        let bre = Mat::from_fn(n, 1, |i, _| bw[(i, 0)].re);
        let bim = Mat::from_fn(n, 1, |i, _| bw[(i, 0)].im);
        let (xr, xi) = (
            self.resolvent(&self.a, &bre, omega),
            self.resolvent(&self.a, &bim, omega),
        );
        let j = Complex64::new(0.0, 1.0);
        let cx: Complex64 = (0..n)
            .map(|k| self.c[(output, k)] * (xr[(k, 0)] + j * xi[(k, 0)]))
            .sum();
        let dw: Complex64 = (0..5).map(|k| weights[k] * self.d[(output, k)]).sum();
        cx + dw
    }

    /// The responses of [`RESPONSES`] at `omega` (rad/s).
    pub fn responses_at(&self, eps: f64, omega: f64) -> [Complex64; 5] {
        let one = Complex64::new(1.0, 0.0);
        let zero = Complex64::new(0.0, 0.0);
        let jw = Complex64::new(0.0, omega);
        let lead = match self.sample_time {
            Some(t) => Complex64::from_polar(1.0, 0.5 * omega * t),
            None => one,
        };
        let unit = |k: usize| {
            let mut w = [zero; 5];
            w[k] = one;
            w
        };
        [
            self.transfer(&unit(4), 0, omega),
            self.transfer(&unit(3), 1, omega),
            self.transfer(&unit(3), 2, omega),
            self.transfer(&[one, jw, jw * jw * lead, zero, zero], 0, omega),
            self.loop_gain(eps, omega),
        ]
    }

    /// The responses on `points` logarithmically spaced frequencies from `w_min` to `w_max`.
    pub fn responses(&self, eps: f64, w_min: f64, w_max: f64, points: usize) -> Responses {
        let omega = log_grid(w_min, w_max, points);
        let mut values: Vec<Vec<[f64; 2]>> = (0..5).map(|_| Vec::with_capacity(points)).collect();
        for &w in &omega {
            for (v, g) in values.iter_mut().zip(self.responses_at(eps, w)) {
                v.push([g.re, g.im]);
            }
        }
        Responses { omega, values }
    }

    /// The highest frequency of the loop: Nyquist `pi / T` (sampled) or 100x the largest
    /// pole modulus (continuous).
    pub fn top_frequency(&self) -> f64 {
        match self.sample_time {
            Some(t) => std::f64::consts::PI / t,
            None => {
                let poles = self.poles().unwrap_or_default();
                100.0 * poles.iter().map(|p| p.norm()).fold(1.0, f64::max)
            }
        }
    }

    /// The margins at the loop's `eps` (see the module docs).
    pub fn margins(&self, eps: f64) -> Result<(Margins, EpsRange), LoopError> {
        let range = stable_range(self)?;
        let boundary_omega = |e: f64| -> f64 {
            let poles = self.with_eps(e).eigenvalues().unwrap_or_default();
            let nearest = poles.iter().min_by(|a, b| {
                let da = self.boundary_distance(**a);
                let db = self.boundary_distance(**b);
                da.total_cmp(&db)
            });
            nearest.map_or(f64::NAN, |z| match self.sample_time {
                Some(t) => z.arg().abs() / t,
                None => z.im.abs(),
            })
        };
        let db = |ratio: f64| 20.0 * ratio.log10();
        let gain_db = (!range.high_is_bound).then(|| Margin {
            value: db(range.high / eps),
            omega: boundary_omega(range.high),
        });
        let gain_low_db = (!range.low_is_bound).then(|| Margin {
            value: db(range.low / eps),
            omega: boundary_omega(range.low),
        });
        let w_max = self.top_frequency() * 0.9999;
        // seven decades below the top frequency (Nyquist: 3e-3 rad/s at 10 kHz)
        let grid = log_grid(1e-7 * w_max, w_max, 4000);
        let gain = self.loop_gain_fn(eps);
        let mag = |w: f64| gain(w).norm();
        let mut phase: Option<Margin> = None;
        let mut delay: Option<Margin> = None;
        for pair in grid.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            if (mag(a) - 1.0).signum() == (mag(b) - 1.0).signum() {
                continue;
            }
            let (mut lo, mut hi) = (a, b);
            let above_lo = mag(lo) > 1.0;
            for _ in 0..60 {
                let mid = (lo * hi).sqrt();
                if (mag(mid) > 1.0) == above_lo {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let wc = (lo * hi).sqrt();
            let l = gain(wc);
            // 180 deg + arg L, wrapped to (-180, 180]
            let mut pm = 180.0 + l.arg().to_degrees();
            if pm > 180.0 {
                pm -= 360.0;
            }
            if phase.is_none_or(|p| pm.abs() < p.value.abs()) {
                phase = Some(Margin {
                    value: pm,
                    omega: wc,
                });
            }
            if pm > 0.0 {
                let d = pm.to_radians() / wc;
                if delay.is_none_or(|m| d < m.value) {
                    delay = Some(Margin {
                        value: d,
                        omega: wc,
                    });
                }
            }
        }
        let modulus = self.modulus_margin_on(eps, &grid);
        Ok((
            Margins {
                gain_db,
                gain_low_db,
                phase_deg: phase,
                delay_s: delay,
                modulus,
            },
            range,
        ))
    }

    /// The modulus margin `min |1 + L|` over the seven decades below the top frequency
    /// (`points` logarithmic grid points, the minimum refined by golden-section search).
    pub fn modulus_margin(&self, eps: f64, points: usize) -> Margin {
        let w_max = self.top_frequency() * 0.9999;
        self.modulus_margin_on(eps, &log_grid(1e-7 * w_max, w_max, points))
    }

    fn modulus_margin_on(&self, eps: f64, grid: &[f64]) -> Margin {
        let gain = self.loop_gain_fn(eps);
        let sens = |w: f64| (Complex64::new(1.0, 0.0) + gain(w)).norm();
        let (k, _) = grid.iter().enumerate().map(|(k, &w)| (k, sens(w))).fold(
            (0, f64::INFINITY),
            |m, (k, s)| if s < m.1 { (k, s) } else { m },
        );
        let (mut lo, mut hi) = (grid[k.saturating_sub(1)], grid[(k + 1).min(grid.len() - 1)]);
        let golden = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..80 {
            let m1 = hi - golden * (hi - lo);
            let m2 = lo + golden * (hi - lo);
            if sens(m1) < sens(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        let w_s = 0.5 * (lo + hi);
        Margin {
            value: sens(w_s),
            omega: w_s,
        }
    }

    /// Distance of a pole to the stability boundary.
    fn boundary_distance(&self, z: Complex64) -> f64 {
        match self.sample_time {
            Some(_) => (z.norm() - 1.0).abs(),
            None => z.re.abs(),
        }
    }
}

/// `points` frequencies from `lo` to `hi`, evenly spaced in the logarithm.
pub fn log_grid(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    let points = points.max(2);
    let (a, b) = (lo.ln(), hi.ln());
    (0..points)
        .map(|k| (a + (b - a) * k as f64 / (points - 1) as f64).exp())
        .collect()
}
