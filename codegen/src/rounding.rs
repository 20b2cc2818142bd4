//! A first-order forward error bound for the generated step in a given float type.
//!
//! In the generator's coordinates `z` (see [`crate::coefficients`]) one step of an axis is
//! `e = y - z_0`, `z+_i = z_i + l_i e` (correct), `z'_i = sum_{j>=i} p_{j-i} z+_j + g_i u`
//! (predict). Over a run let `Y = max |y|`, `E = max |e|` (the innovation), `Z_j = max |z_j|`
//! and `U = max |u|`. With the standard model `fl(a op b) = (a op b)(1 + d)`, `|d| <= u`,
//! and `gamma_k = k u / (1 - k u)` (Higham, *Accuracy and Stability of Numerical
//! Algorithms*, ch. 3), counting the rounding of every printed constant and of the inputs
//! `y`, `u` as one more factor, the local errors of a step are bounded by
//!
//! * innovation: `|de| <= u (Y + E)` (rounding `y` to the float type, then the subtraction);
//! * correct: `|dc_i| <= |l_i| |de| + gamma_3 (Z_i + |l_i| E)`;
//! * predict: `|dp_i| <= gamma_(n+3) (sum_{j>=i} |p_{j-i}| (Z_j + |l_j| E) + |g_i| U)`;
//! * the whole step: `|d| <= |Phi| |dc| + |dp|`.
//!
//! Each bound is relative to the magnitude of the terms of its own row, which is what keeps
//! the result useful: the deep rows (`z_i = T^i xi^(i-2)`) are tiny. The computed sequence
//! obeys `z^_(k+1) = F(z^_k) + delta_k` with the exact step `F`, so the error
//! `e_k = z^_k - z_k` obeys `e_(k+1) = A e_k + delta_k`, `A = Phi (I - l c^T)`, and is bounded
//! componentwise by `K |d|`, `K = sum_k |A^k|`. The sum is accumulated until
//! `||A^K||_inf <= 1e-9`; the rest is bounded by `q / (1 - q) sum_(k<K) ||A^k||_inf` per
//! entry, `q = ||A^K||_inf`, and added. The result is linear in the magnitudes:
//! `|z^_i - z_i| <= u (y_i Y + e_i E + sum_j z_ij Z_j + u_i U)` with the coefficients of
//! [`AxisRounding`].

use crate::coefficients::Coefficients;
use crate::CodegenError;

/// Coefficients of the bound of one axis (multiply by `u` and the magnitudes).
#[derive(Clone, Debug, PartialEq)]
pub struct AxisRounding {
    /// coefficient of `Y = max |y|`, per component
    pub y: Vec<f64>,
    /// coefficient of `E = max |e|`, per component
    pub e: Vec<f64>,
    /// `z[i][j]`: coefficient of `Z_j = max |z_j|` in component `i`
    pub z: Vec<Vec<f64>>,
    /// coefficient of `U = max |u|`, per component
    pub u: Vec<f64>,
}

/// Magnitudes of a run of one axis, in the generator's coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Magnitudes {
    /// `max |y|`
    pub y: f64,
    /// `max |e|`
    pub e: f64,
    /// `max |z_j|`
    pub z: Vec<f64>,
    /// `max |u|`
    pub u: f64,
}

/// The rounding error bound of a generated step (see module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct RoundingBound {
    /// per axis
    pub axes: Vec<AxisRounding>,
    /// `u` of the float type
    pub unit_roundoff: f64,
}

impl RoundingBound {
    /// The bound on `|z^_i - z_i|` of `axis` for the magnitudes `m`.
    pub fn bound(&self, axis: usize, m: &Magnitudes) -> Vec<f64> {
        let r = &self.axes[axis];
        (0..r.y.len())
            .map(|i| {
                let z: f64 = r.z[i].iter().zip(&m.z).map(|(c, z)| c * z).sum();
                self.unit_roundoff * (r.y[i] * m.y + r.e[i] * m.e + z + r.u[i] * m.u)
            })
            .collect()
    }

    /// The largest coefficient of `Y` over the axes, per component: the error in units of
    /// `u max |y|` that rounding the measurement alone can cause.
    pub fn measurement_gain(&self) -> Vec<f64> {
        let n = self.axes.first().map_or(0, |a| a.y.len());
        (0..n)
            .map(|i| self.axes.iter().map(|a| a.y[i]).fold(0.0, f64::max))
            .collect()
    }
}

/// The advice the `f32` code's docs carry: how far rounding the measurement alone can move
/// the disturbance estimate `xi^` per unit of `max |y|` (the bound's `y` term of component 2
/// in natural units, `c_2 u / T^2`), and the remedy, re-centring the measurement.
pub fn recentring_advice(bound: &RoundingBound, c: &Coefficients) -> String {
    let per_unit =
        bound.measurement_gain().get(2).copied().unwrap_or(0.0) * bound.unit_roundoff / c.scale(2);
    format!(
        "Rounding y alone can move the disturbance estimate by up to {per_unit:.2e} (units of q'')\nper unit of max|y| (a worst case over the signs of the rounding errors; typical errors are\nfar smaller): keep |y| small by measuring from a working point near the motion (subtract\nit from y, add it back to the position estimate) rather than from a far origin."
    )
}

fn gamma(k: usize, u: f64) -> f64 {
    let ku = k as f64 * u;
    ku / (1.0 - ku)
}

fn norm_inf(m: &[Vec<f64>]) -> f64 {
    m.iter()
        .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

fn mat_mul(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = a.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (0..n).map(|k| a[i][k] * b[k][j]).sum())
                .collect()
        })
        .collect()
}

/// `K = sum_k |A^k|` with the tail bound (see module docs).
fn error_gain(a: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, CodegenError> {
    let n = a.len();
    let mut power: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| f64::from(u8::from(i == j))).collect())
        .collect();
    let mut sum_abs = vec![vec![0.0; n]; n];
    let mut sum_norms = 0.0;
    let mut k = 0usize;
    let q = loop {
        let norm = norm_inf(&power);
        if k > 0 && norm <= 1e-9 {
            break norm;
        }
        if k >= 1_000_000 || !norm.is_finite() {
            return Err(CodegenError::NoContraction { steps: k });
        }
        for i in 0..n {
            for j in 0..n {
                sum_abs[i][j] += power[i][j].abs();
            }
        }
        sum_norms += norm;
        power = mat_mul(a, &power);
        k += 1;
    };
    let tail = q / (1.0 - q) * sum_norms;
    for row in &mut sum_abs {
        for v in row.iter_mut() {
            *v += tail;
        }
    }
    Ok(sum_abs)
}

fn mat_vec(m: &[Vec<f64>], v: &[f64]) -> Vec<f64> {
    m.iter()
        .map(|r| r.iter().zip(v).map(|(a, b)| a * b).sum())
        .collect()
}

/// The bound for coefficients `c` (see module docs). An error if the step does not contract
/// within a million steps.
pub fn rounding_bound(c: &Coefficients) -> Result<RoundingBound, CodegenError> {
    let u = c.float.unit_roundoff();
    let n = c.n;
    let (g3, gp) = (gamma(3, u) / u, gamma(n + 3, u) / u);
    let mut axes = Vec::with_capacity(c.axes.len());
    for ax in &c.axes {
        let (l, p) = (&ax.gains, &ax.phi);
        let phi = |i: usize, j: usize| if j >= i { p[j - i] } else { 0.0 };
        let abs_phi: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| phi(i, j).abs()).collect())
            .collect();
        // A = Phi (I - l e_0^T)
        let a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let phi_l: f64 = (i..n).map(|k| p[k - i] * l[k]).sum();
                (0..n)
                    .map(|j| phi(i, j) - if j == 0 { phi_l } else { 0.0 })
                    .collect()
            })
            .collect();
        let k = error_gain(&a)?;
        let abs_l: Vec<f64> = l.iter().map(|v| v.abs()).collect();
        // local error coefficients (in units of u) per magnitude, then through K
        let phi_l = mat_vec(&abs_phi, &abs_l);
        let d_y = phi_l.clone();
        let d_e: Vec<f64> = (0..n)
            .map(|i| {
                phi_l[i] * (1.0 + g3) + gp * (i..n).map(|j| p[j - i].abs() * abs_l[j]).sum::<f64>()
            })
            .collect();
        let d_u: Vec<f64> = ax.gamma.iter().map(|g| gp * g.abs()).collect();
        let y = mat_vec(&k, &d_y);
        let e = mat_vec(&k, &d_e);
        let uu = mat_vec(&k, &d_u);
        // column j: unit Z_j
        let z_cols: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                let d: Vec<f64> = (0..n)
                    .map(|i| abs_phi[i][j] * g3 + gp * abs_phi[i][j])
                    .collect();
                mat_vec(&k, &d)
            })
            .collect();
        let z: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| z_cols[j][i]).collect())
            .collect();
        axes.push(AxisRounding { y, e, z, u: uu });
    }
    Ok(RoundingBound {
        axes,
        unit_roundoff: u,
    })
}
