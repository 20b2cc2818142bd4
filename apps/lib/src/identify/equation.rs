//! The axis's equation of motion over two samples, linear in the unknowns but for the lag.
//!
//! Weighting `M q'' + D q' = f + d` with the hat function `T - |t - t_j|` over
//! `[t_(j-1), t_(j+1)]` and dividing by `T^2` gives, exactly for the inertia,
//!
//! ```text
//! M (q_(j+1) - 2 q_j + q_(j-1)) / T^2 + D (q_(j+1) - q_(j-1)) / (2 T) - d(q_j, v_j) = fbar_j(tau)
//! ```
//!
//! where `fbar_j(tau)` is the hat-weighted mean of the force on the mass: the held
//! commands `u_(j-1)`, `u_j` through the current loop's first-order lag `tau`, integrated in
//! closed form (`(u_(j-1) + u_j) / 2` without a lag). The damper's term is the trapezoid of
//! the exact weighted velocity (its error is second order in `T`, of relative size
//! `(w T)^2 / 12` at a frequency `w`). The sensor reads `y_k = q_(k - delay)`, so `q_j` is
//! taken from `y_(j + delay)`. The lumped disturbance `d` is modelled as
//! `constant - stiffness q - coulomb tanh(v / v_c) + sum_h (a_h sin(2 pi h q / p) + b_h cos(..))`,
//! and with a gain ripple the force is `fbar (1 + sum_h (g_h sin(2 pi h q / p) + c_h cos(..)))`;
//! its columns hold `fbar` at a first fit's lag (the ripple is small: the lag's own change
//! of them is of second order).

use super::record::{Record, BURN_IN};

/// What the model holds besides inertia, damping and the constant force.
#[derive(Clone, Debug, PartialEq)]
pub struct Structure {
    /// the velocity over which Coulomb friction is regularized (m/s); `None`: no friction term
    pub coulomb_velocity: Option<f64>,
    /// the spatial period of the force ripple (m) and its number of harmonics
    pub ripple: Option<(f64, usize)>,
    /// harmonics of the ripple's period in the motor's gain (`f (1 + sum_h ..)`, a Lorentz
    /// motor's force ripple proportional to the command); 0 without (needs `ripple`)
    pub gain_ripple: usize,
    /// the largest sensor delay tried (samples)
    pub max_delay: usize,
}

/// The unknowns, in the order of the regressor's columns.
pub fn parameter_names(s: &Structure) -> Vec<String> {
    let mut names: Vec<String> = ["mass", "damping", "constant", "stiffness"]
        .map(String::from)
        .to_vec();
    if s.coulomb_velocity.is_some() {
        names.push("coulomb".into());
    }
    if let Some((_, h)) = s.ripple {
        for k in 1..=h {
            names.push(format!("ripple_sin_{k}"));
            names.push(format!("ripple_cos_{k}"));
        }
        for k in 1..=s.gain_ripple {
            names.push(format!("gain_sin_{k}"));
            names.push(format!("gain_cos_{k}"));
        }
    }
    names
}

/// `fbar_j(tau)` for every sample `j` in `1..n-1` (entries 0 and n-1 are 0): the force on
/// the mass after the lag `tau`, hat-weighted over the two samples around `t_j`. The lag's
/// state starts at the first command.
pub fn mean_force(u: &[f64], sample_time: f64, tau: f64) -> Vec<f64> {
    let n = u.len();
    let mut out = vec![0.0; n];
    let t = sample_time;
    if tau <= 0.0 {
        for j in 1..n - 1 {
            out[j] = 0.5 * (u[j - 1] + u[j]);
        }
        return out;
    }
    let a = t / tau;
    let decay = (-a).exp();
    // I1 = int_0^T s e^(-s/tau) ds, I2 = int_0^T (T - s) e^(-s/tau) ds, over T^2
    let i1 = tau * tau * (-(-a).exp_m1() - a * decay) / (t * t);
    let i2 = tau * (-(-a).exp_m1()) / t - i1;
    let mut f = u[0];
    for j in 1..n - 1 {
        // the force at t_(j-1) and, after the held u_(j-1), at t_j
        let before = f;
        f = u[j - 1] + (before - u[j - 1]) * decay;
        out[j] = 0.5 * (u[j - 1] + u[j]) + (before - u[j - 1]) * i1 + (f - u[j]) * i2;
    }
    out
}

/// The rows the equation is written for: the same for every delay, so that the fits at
/// different delays answer the same moment conditions.
pub fn rows(n: usize, s: &Structure) -> std::ops::Range<usize> {
    BURN_IN..n - 3 - s.max_delay
}

/// Whether each row of [`rows`] enters the fit: not when either command it holds
/// (`u_(j-1)`, `u_j`) is excluded ([`Record::excluded`]: saturated, or just after).
pub fn used_rows(rec: &Record, s: &Structure) -> Vec<bool> {
    let excluded = rec.excluded();
    rows(rec.len(), s)
        .map(|j| !(excluded[j - 1] || excluded[j]))
        .collect()
}

/// Sets the rows that do not enter the fit to zero: each moment's sum then holds only the
/// used rows, and every statistic normalized by the number of rows (`J = R g' S^-1 g`, the
/// covariance `(G' W G)^-1 / R`) comes out as if computed over the used rows alone.
pub fn zero_unused(cols: &mut [Vec<f64>], used: &[bool]) {
    for c in cols {
        c.iter_mut()
            .zip(used)
            .filter(|(_, &u)| !u)
            .for_each(|(v, _)| *v = 0.0);
    }
}

/// The regressors at row `j` from positions `p` read `shift` samples later (`q_j = p_(j +
/// shift)`), in [`parameter_names`] order; the gain ripple's columns multiply `force`
/// (`None`: the row's acceleration, the instruments' stand-in for the force).
fn regressor_row(
    p: &[f64],
    j: usize,
    shift: usize,
    t: f64,
    s: &Structure,
    force: Option<f64>,
    out: &mut Vec<f64>,
) {
    let k = j + shift;
    let (qm, q, qp) = (p[k - 1], p[k], p[k + 1]);
    let v = (qp - qm) / (2.0 * t);
    let acc = (qp - 2.0 * q + qm) / (t * t);
    out.push(acc);
    out.push(v);
    out.push(-1.0);
    out.push(q);
    if let Some(vc) = s.coulomb_velocity {
        out.push((v / vc).tanh());
    }
    if let Some((period, harmonics)) = s.ripple {
        for h in 1..=harmonics {
            let x = std::f64::consts::TAU * h as f64 * q / period;
            out.push(-x.sin());
            out.push(-x.cos());
        }
        let f = force.unwrap_or(acc);
        for h in 1..=s.gain_ripple {
            let x = std::f64::consts::TAU * h as f64 * q / period;
            out.push(-f * x.sin());
            out.push(-f * x.cos());
        }
    }
}

/// Column-major matrices of the rows [`rows`].
#[derive(Clone, Debug)]
pub struct Columns {
    /// one vector per column
    pub cols: Vec<Vec<f64>>,
}

impl Columns {
    fn from_rows(
        rows: std::ops::Range<usize>,
        width: usize,
        mut f: impl FnMut(usize, &mut Vec<f64>),
    ) -> Self {
        let mut cols = vec![Vec::with_capacity(rows.len()); width];
        let mut row = Vec::with_capacity(width);
        for j in rows {
            row.clear();
            f(j, &mut row);
            for (c, v) in cols.iter_mut().zip(&row) {
                c.push(*v);
            }
        }
        Self { cols }
    }
}

/// The regressors for a delay (the measured positions read `delay` samples later); `force`
/// the mean force per sample ([`mean_force`]) that the gain ripple's columns multiply.
pub fn regressors(rec: &Record, s: &Structure, delay: usize, force: Option<&[f64]>) -> Columns {
    let width = parameter_names(s).len();
    Columns::from_rows(rows(rec.len(), s), width, |j, out| {
        regressor_row(
            &rec.y,
            j,
            delay,
            rec.sample_time,
            s,
            force.map(|f| f[j]),
            out,
        )
    })
}

/// How the instruments were made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Instruments {
    /// the regressors computed from the reference, with its acceleration at four
    /// neighbouring samples: uncorrelated with the sensor noise and the feedback, so
    /// consistent in closed loop
    Reference,
    /// the regressors computed from the measurements 3 samples back, with the accelerations
    /// 4, 5 and 6 samples back: consistent when
    /// the equation's error is white (open loop, or closed loop with white sensor noise)
    Lagged,
}

/// The extra lags of the reference's acceleration among the instruments.
const REFERENCE_LAGS: [isize; 4] = [-2, -1, 1, 2];
/// The lag of the measurement instruments.
const LAG: usize = 3;

/// The instruments (more than the regressors: the surplus tests the model and picks the
/// lag and the delay).
pub fn instruments(rec: &Record, s: &Structure) -> (Columns, Instruments) {
    let k = parameter_names(s).len();
    let t = rec.sample_time;
    let rows = rows(rec.len(), s);
    match &rec.r {
        Some(r) => {
            let width = k + REFERENCE_LAGS.len();
            let c = Columns::from_rows(rows, width, |j, out| {
                regressor_row(r, j, 0, t, s, None, out);
                for l in REFERENCE_LAGS {
                    let i = (j as isize + l) as usize;
                    out.push((r[i + 1] - 2.0 * r[i] + r[i - 1]) / (t * t));
                }
            });
            (c, Instruments::Reference)
        }
        None => {
            // the accelerations 4, 5 and 6 samples back: each reaches one measurement
            // further, so the instruments stay independent
            let c = Columns::from_rows(rows, k + 3, |j, out| {
                regressor_row(&rec.y, j - LAG, 0, t, s, None, out);
                let p = &rec.y;
                for i in [j - LAG - 1, j - LAG - 2, j - LAG - 3] {
                    out.push((p[i + 1] - 2.0 * p[i] + p[i - 1]) / (t * t));
                }
            });
            (c, Instruments::Lagged)
        }
    }
}
