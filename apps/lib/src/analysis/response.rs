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
//! there); the phase margin `180 deg + arg L` at the gain crossover `|L| = 1`, the delay
//! margin `PM / w_c` (the smallest over all crossovers), and the modulus margin `1 / max |S|`,
//! all over the whole band (`[0, Nyquist]`, or `[0, inf)` for the continuous loop) by a
//! method that cannot miss a crossing or a peak ([`super::level_set`]: the loop as a
//! realization on the imaginary axis, [`ClosedLoop::loop_realization`], the Cayley transform
//! of the sampled loop; every crossing an eigenvalue of a Hamiltonian matrix, located by
//! bisection on the loop gain's shifted evaluation; the peak of `|S|` by the level-set
//! iteration).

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
    /// `z - 1` at `omega` without the cancellation of forming `e^(j w T) - 1` (`-2 sin^2(w T /
    /// 2) + j sin(w T)`), or `j omega` for the continuous loop.
    fn shift_at(&self, omega: f64) -> Complex64 {
        match self.sample_time {
            Some(t) => {
                let half = 0.5 * omega * t;
                Complex64::new(-2.0 * half.sin().powi(2), (omega * t).sin())
            }
            None => Complex64::new(0.0, omega),
        }
    }

    /// `(z I - A)^-1 B` at one frequency in the shifted form `((z - 1) I - (A - I))^-1 B`
    /// (sampled; `(j w I - A)^-1 B` continuous), `a_shift` being `A - I` (or `A`) built without
    /// cancellation: the slow poles of a fast sampled loop keep their digits.
    fn resolvent(&self, a_shift: &Mat<f64>, b: &Mat<f64>, omega: f64) -> Mat<Complex64> {
        let n = a_shift.nrows();
        let delta = self.shift_at(omega);
        let m = Mat::from_fn(n, n, |i, j| {
            let d = if i == j {
                delta
            } else {
                Complex64::new(0.0, 0.0)
            };
            d - Complex64::new(a_shift[(i, j)], 0.0)
        });
        let rhs = Mat::from_fn(n, b.ncols(), |i, j| Complex64::new(b[(i, j)], 0.0));
        m.partial_piv_lu().solve(&rhs)
    }

    /// `A - I` (sampled) or `A` (continuous) at the model's `eps`, without cancellation.
    fn a_shift(&self) -> Mat<f64> {
        let n = self.a0.nrows();
        Mat::from_fn(n, n, |i, j| {
            self.a0_shift[(i, j)] + self.eps * self.b_eps[(i, 0)] * self.k_row[(0, j)]
        })
    }

    /// `L(w)` at the plant input as a function of `w`: `-eps k^T ((z - 1) I - (A_0 - I))^-1
    /// b` by an LU factorization with partial pivoting at each frequency (componentwise
    /// accurate on the loop's graded matrices, where an orthogonal reduction to Hessenberg
    /// form lost up to 7e-5 of `|L|`).
    pub fn loop_gain_fn(&self, eps: f64) -> impl Fn(f64) -> Complex64 + '_ {
        move |omega: f64| {
            let x = self.resolvent(&self.a0_shift, &self.b_eps, omega);
            let n = self.a0.nrows();
            let kx: Complex64 = (0..n).map(|j| x[(j, 0)] * self.k_row[(0, j)]).sum();
            -kx * eps
        }
    }

    /// `L(w)` at the plant input (see the module docs), in the shifted form of
    /// [`ClosedLoop::loop_gain_fn`].
    pub fn loop_gain(&self, eps: f64, omega: f64) -> Complex64 {
        self.loop_gain_fn(eps)(omega)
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
        let a_shift = self.a_shift();
        let (xr, xi) = (
            self.resolvent(&a_shift, &bre, omega),
            self.resolvent(&a_shift, &bim, omega),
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
        let gain = self.loop_gain_fn(eps);
        let real = self.loop_realization(eps)?;
        let net = self.frequency_net(eps);
        let mut phase: Option<Margin> = None;
        let mut delay: Option<Margin> = None;
        for wc in self.crossovers_of(eps, &real, &net) {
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
            if pm > 0.0 && wc > 0.0 {
                let d = pm.to_radians() / wc;
                if delay.is_none_or(|m| d < m.value) {
                    delay = Some(Margin {
                        value: d,
                        omega: wc,
                    });
                }
            }
        }
        let modulus = self.modulus_margin_of(eps, &real, &net);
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

    /// The modulus margin `min |1 + L|` over the whole band `[0, Nyquist]` (sampled) or
    /// `[0, inf)` (continuous), by the level-set iteration of [`super::level_set::minimum`],
    /// its frequency then located where the slope of `|1 + L|^2` changes sign.
    pub fn modulus_margin(&self, eps: f64) -> Result<Margin, LoopError> {
        let real = self.loop_realization(eps)?;
        Ok(self.modulus_margin_of(eps, &real, &self.frequency_net(eps)))
    }

    /// Every gain crossover `|L(omega)| = 1` over the whole band, increasing (see
    /// [`super::level_set`]).
    pub fn crossovers(&self, eps: f64) -> Result<Vec<f64>, LoopError> {
        let real = self.loop_realization(eps)?;
        Ok(self.crossovers_of(eps, &real, &self.frequency_net(eps)))
    }

    fn crossovers_of(
        &self,
        eps: f64,
        real: &super::level_set::Realization,
        net: &[f64],
    ) -> Vec<f64> {
        let gain = self.loop_gain_fn(eps);
        let modulus_at = |nu: f64| gain(self.omega_of(nu)).norm();
        let values: Vec<(f64, f64)> = net.iter().map(|&nu| (nu, modulus_at(nu))).collect();
        super::level_set::crossings(real, 1.0, &modulus_at, &values)
            .into_iter()
            .map(|nu| self.omega_of(nu))
            .collect()
    }

    /// The second net under the Hamiltonian's eigenvalues (whose accuracy far below `||H||`
    /// is limited, worst beside a repeated pole): 300 points `nu`, evenly spaced in the
    /// logarithm of the frequency from `1e-12` of the top frequency to the top, and around
    /// every pole of the open and the closed loop at `eps` (mapped as
    /// [`ClosedLoop::loop_realization`] maps the loop), its frequency `Im s` and `Im s + k
    /// |Re s|` for `k` in `{-3, -1, -0.3, 0, 0.3, 1, 3}`: a sharp peak of `|L|` or dip of `|1 + L|` lies within a
    /// few of its pole's damping widths of it.
    fn frequency_net(&self, eps: f64) -> Vec<f64> {
        let top = self.top_frequency();
        let to_nu = |w: f64| match self.sample_time {
            Some(t) => (0.5 * w * t).tan(),
            None => w,
        };
        let mut net: Vec<f64> = log_grid(1e-12 * top, top, 300)
            .into_iter()
            .map(to_nu)
            .collect();
        let n = self.a0.nrows();
        let closed = Mat::from_fn(n, n, |i, j| {
            self.a0_shift[(i, j)] + eps * self.b_eps[(i, 0)] * self.k_row[(0, j)]
        });
        for m in [&self.a0_shift, &closed] {
            for p in m.eigenvalues().unwrap_or_default() {
                // p is z - 1 (sampled) or s: s = (z - 1) / (z + 1)
                let s = match self.sample_time {
                    Some(_) => p / (p + 2.0),
                    None => p,
                };
                let (im, re) = (s.im.abs(), s.re.abs());
                for k in [-3.0, -1.0, -0.3, 0.0, 0.3, 1.0, 3.0] {
                    net.push(im + k * re);
                }
                net.push(s.norm());
            }
        }
        net.retain(|nu| nu.is_finite() && *nu > 0.0);
        net.sort_by(f64::total_cmp);
        net.dedup();
        net
    }

    fn modulus_margin_of(
        &self,
        eps: f64,
        real: &super::level_set::Realization,
        net: &[f64],
    ) -> Margin {
        let gain = self.loop_gain_fn(eps);
        let sens = |nu: f64| (Complex64::new(1.0, 0.0) + gain(self.omega_of(nu))).norm();
        let mut one_plus = real.clone();
        one_plus.d += 1.0;
        // seeds: the open loop's pole frequencies and a coarse grid between them
        let eig = real.a.eigenvalues().unwrap_or_default();
        let mut seeds: Vec<f64> = eig
            .iter()
            .flat_map(|z| [z.im.abs(), z.norm()])
            .filter(|v| v.is_finite() && *v > 0.0)
            .collect();
        let lo = seeds.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = seeds.iter().copied().fold(0.0, f64::max);
        if lo.is_finite() && hi > 0.0 {
            seeds.extend(log_grid(lo * 1e-3, hi * 1e3, 64));
        }
        let (nu, value) = super::level_set::minimum(&one_plus, &sens, &seeds, net);
        let nu = if nu.is_finite() && nu > 0.0 {
            self.polish_minimum(eps, nu)
        } else {
            nu
        };
        let omega = if nu.is_finite() {
            self.omega_of(nu)
        } else {
            self.top_frequency()
        };
        Margin {
            value: sens(nu).min(value),
            omega,
        }
    }

    /// The frequency of a minimum of `|1 + L|` near `nu`, to the last bits: the sign change
    /// of `d |1 + L|^2 / d nu` by bisection, in a bracket grown around `nu` (a flat minimum
    /// keeps the first).
    fn polish_minimum(&self, eps: f64, nu: f64) -> f64 {
        let gain = self.loop_gain_fn(eps);
        let sq = |v: f64| (Complex64::new(1.0, 0.0) + gain(self.omega_of(v))).norm_sqr();
        // the slope by a central difference at a relative step of 1e-7 (the sign is all
        // that matters away from the minimum; near it the bracket is already tight)
        let slope = |v: f64| {
            let h = 1e-7 * v;
            sq(v + h) - sq(v - h)
        };
        for width in [1e-6, 1e-4, 1e-2] {
            let (lo, hi) = (nu * (1.0 - width), nu * (1.0 + width));
            let (fl, fh) = (slope(lo), slope(hi));
            if fl < 0.0 && fh > 0.0 {
                let found = super::level_set::bisect(lo, hi, true, slope);
                return if sq(found) <= sq(nu) { found } else { nu };
            }
        }
        nu
    }

    /// The loop gain as a continuous-time realization on the imaginary axis, `L(omega) =
    /// G(j nu)` with [`ClosedLoop::omega_of`]: the continuous loop as it is; the sampled loop
    /// through the Cayley transform `s = (z - 1) / (z + 1)`, which maps the unit circle onto
    /// the imaginary axis (`nu = tan(omega T / 2)`). With `F = A_0 - I` (built without
    /// cancellation) and `G = 2 I + F`: `A_c = F G^-1`, `b_c = b`, `c_c^T = -2 eps k^T
    /// G^-2`, `d_c = eps k^T G^-1 b`.
    pub fn loop_realization(&self, eps: f64) -> Result<super::level_set::Realization, LoopError> {
        let n = self.a0.nrows();
        let b: Vec<f64> = (0..n).map(|i| self.b_eps[(i, 0)]).collect();
        let k: Vec<f64> = (0..n).map(|j| self.k_row[(0, j)]).collect();
        let f = &self.a0_shift;
        if self.sample_time.is_none() {
            return Ok(super::level_set::Realization {
                a: f.clone(),
                b,
                c: k.iter().map(|v| -eps * v).collect(),
                d: 0.0,
            });
        }
        let g = Mat::from_fn(n, n, |i, j| f[(i, j)] + if i == j { 2.0 } else { 0.0 });
        let g_inv = g.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
        if !(0..n).all(|i| (0..n).all(|j| g_inv[(i, j)].is_finite())) {
            // a pole of the open loop at z = -1: the transform does not exist
            return Err(LoopError::Unresolved(
                "the open loop has a pole at z = -1 (the Nyquist frequency): its margins are not defined".into(),
            ));
        }
        let a = f * &g_inv;
        let kg: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|i| k[i] * g_inv[(i, j)]).sum())
            .collect();
        let kgg: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|i| kg[i] * g_inv[(i, j)]).sum())
            .collect();
        Ok(super::level_set::Realization {
            a,
            c: kgg.iter().map(|v| -2.0 * eps * v).collect(),
            d: eps * (0..n).map(|i| kg[i] * b[i]).sum::<f64>(),
            b,
        })
    }

    /// The frequency (rad/s) of the point `j nu` of [`ClosedLoop::loop_realization`]:
    /// `(2 / T) atan(nu)` (sampled; `nu = inf` is Nyquist) or `nu`.
    pub fn omega_of(&self, nu: f64) -> f64 {
        match self.sample_time {
            Some(t) => 2.0 / t * nu.atan(),
            None => nu,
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
