//! A reference given as a table of samples (a trajectory from a file), interpolated by
//! piecewise polynomials that take every column given at its word.
//!
//! Rows are times `t_0 < t_1 < ... < t_n`; each of the three axes (x, y, phi) has positions
//! and optionally velocities and accelerations at those times. On each interval
//! `[t_i, t_i+1]` the reference is the polynomial that matches the given columns at both
//! ends:
//!
//! | columns given | interpolant | smoothness | exact for |
//! |---|---|---|---|
//! | position, velocity, acceleration | quintic Hermite | C2 | quintics |
//! | position, velocity | cubic Hermite | C1 (`q''` jumps at rows) | cubics |
//! | position only | the cubic spline with zero velocity at the first and last row | C2 | cubics at rest at both ends |
//!
//! The rule for positions alone: a table's reference rests before its first row and after
//! its last (it holds those positions), so the spline is clamped to zero velocity there and
//! the reference is C1 across the ends and C2 inside. The spline *interpolates* the
//! positions: it passes through every row and does not smooth measurement noise (its
//! acceleration is the second divided difference of the rows, so noise of size `e` at a
//! spacing `h` shows as `~ 6 e / h^2`); give the velocity and acceleration columns where they
//! are known. Derivatives above the interpolant's degree are zero.
//!
//! ```
//! use stage_model::tabulated::{AxisTable, Tabulated};
//! use stage_model::trajectory::Trajectory;
//! // q = t^3 on [0, 1], positions and velocities at three rows: the cubic Hermite is exact
//! let t = vec![0.0, 0.4, 1.0];
//! let x = AxisTable {
//!     position: t.iter().map(|t| t * t * t).collect(),
//!     velocity: Some(t.iter().map(|t| 3.0 * t * t).collect()),
//!     acceleration: None,
//! };
//! let table = Tabulated::new(t, [Some(x), None, None]).unwrap();
//! let m = table.motion(0.7);
//! assert!((m[0][0] - 0.343).abs() < 1e-15 && (m[2][0] - 4.2).abs() < 1e-13);
//! assert_eq!(m[0][1], 0.0); // an axis not given stays at 0
//! assert_eq!(table.motion(2.0)[0][0], 1.0); // at rest at the last row after the end
//! ```

use crate::trajectory::{Reference, Trajectory, ORDERS};

/// A number as messages print it: exponent form outside `[1e-3, 1e5)` (`1e300`, not 301
/// digits).
fn show(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e5).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The most rows a table may have.
pub const MAX_ROWS: usize = 1_000_000;

/// The largest position (m or rad) a table may hold: the closed loop stops beyond 1.
pub const MAX_POSITION: f64 = 1.0;
/// The largest velocity a table may give (m/s or rad/s): 200x a fast stage's 0.5 m/s.
pub const MAX_VELOCITY: f64 = 100.0;
/// The largest acceleration a table may give (m/s^2 or rad/s^2): 1000x a stage's 10 m/s^2.
pub const MAX_ACCELERATION: f64 = 1e4;

/// The columns of one axis, one entry per row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AxisTable {
    /// positions (m, or rad for phi)
    pub position: Vec<f64>,
    /// velocities, if known
    pub velocity: Option<Vec<f64>>,
    /// accelerations, if known (only with velocities)
    pub acceleration: Option<Vec<f64>>,
}

/// Why a table cannot be a reference.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TableError {
    /// too few or too many rows
    #[error("{rows} rows: a table needs 2..={MAX_ROWS} rows")]
    Rows {
        /// rows given
        rows: usize,
    },
    /// times not finite, negative or not increasing
    #[error("row {row}: time {} must be finite, >= 0 and greater than the row before", show(*.time))]
    Time {
        /// the row (0-based)
        row: usize,
        /// its time
        time: f64,
    },
    /// a column of another length than the times
    #[error("axis {axis}: {column} has {got} entries for {rows} rows")]
    Length {
        /// 0, 1, 2 for x, y, phi
        axis: usize,
        /// which column
        column: &'static str,
        /// entries given
        got: usize,
        /// rows
        rows: usize,
    },
    /// a value not finite or out of range
    #[error("axis {axis}, row {row}: {column} {} must be finite{limit}", show(*.value))]
    Value {
        /// 0, 1, 2 for x, y, phi
        axis: usize,
        /// the row
        row: usize,
        /// which column
        column: &'static str,
        /// the value
        value: f64,
        /// the range, if the column has one
        limit: &'static str,
    },
    /// accelerations without velocities
    #[error("axis {axis}: an acceleration column needs the velocity column")]
    AccelerationWithoutVelocity {
        /// 0, 1, 2 for x, y, phi
        axis: usize,
    },
    /// no axis at all
    #[error("the table gives no axis")]
    NoAxis,
}

/// A tabulated reference (see the module docs for the interpolation rules).
#[derive(Clone, Debug)]
pub struct Tabulated {
    t: Vec<f64>,
    /// per axis, per interval, the ascending coefficients in `s = t - t_i` (at most degree 5)
    coefficients: [Vec<[f64; 6]>; 3],
    /// per axis, the first and last positions (held before and after the table)
    ends: [[f64; 2]; 3],
}

impl Tabulated {
    /// Interpolates the rows at times `t` (an axis given as `None` stays at 0).
    pub fn new(t: Vec<f64>, axes: [Option<AxisTable>; 3]) -> Result<Self, TableError> {
        let rows = t.len();
        if !(2..=MAX_ROWS).contains(&rows) {
            return Err(TableError::Rows { rows });
        }
        for (row, &time) in t.iter().enumerate() {
            let after = row == 0 || time > t[row - 1];
            if !(time.is_finite() && time >= 0.0 && after) {
                return Err(TableError::Time { row, time });
            }
        }
        if axes.iter().all(Option::is_none) {
            return Err(TableError::NoAxis);
        }
        let mut coefficients: [Vec<[f64; 6]>; 3] = Default::default();
        let mut ends = [[0.0; 2]; 3];
        for (axis, table) in axes.iter().enumerate() {
            let Some(table) = table else {
                coefficients[axis] = vec![[0.0; 6]; rows - 1];
                continue;
            };
            check(axis, table, rows)?;
            let p = &table.position;
            ends[axis] = [p[0], p[rows - 1]];
            let v = match &table.velocity {
                Some(v) => v.clone(),
                None => clamped_spline_slopes(&t, p),
            };
            coefficients[axis] = (0..rows - 1)
                .map(|i| {
                    let h = t[i + 1] - t[i];
                    match &table.acceleration {
                        Some(a) => quintic(h, [p[i], v[i], a[i]], [p[i + 1], v[i + 1], a[i + 1]]),
                        None => cubic(h, [p[i], v[i]], [p[i + 1], v[i + 1]]),
                    }
                })
                .collect();
        }
        Ok(Self {
            t,
            coefficients,
            ends,
        })
    }

    /// The times of the rows.
    pub fn times(&self) -> &[f64] {
        &self.t
    }
}

fn check(axis: usize, table: &AxisTable, rows: usize) -> Result<(), TableError> {
    let columns = [
        ("position", Some(&table.position)),
        ("velocity", table.velocity.as_ref()),
        ("acceleration", table.acceleration.as_ref()),
    ];
    if table.acceleration.is_some() && table.velocity.is_none() {
        return Err(TableError::AccelerationWithoutVelocity { axis });
    }
    for (column, values) in columns {
        let Some(values) = values else { continue };
        if values.len() != rows {
            return Err(TableError::Length {
                axis,
                column,
                got: values.len(),
                rows,
            });
        }
        let (bound, limit) = match column {
            "position" => (MAX_POSITION, " and in [-1, 1]"),
            "velocity" => (MAX_VELOCITY, " and in [-100, 100]"),
            _ => (MAX_ACCELERATION, " and in [-1e4, 1e4]"),
        };
        for (row, &value) in values.iter().enumerate() {
            if !value.is_finite() || value.abs() > bound {
                return Err(TableError::Value {
                    axis,
                    row,
                    column,
                    value,
                    limit,
                });
            }
        }
    }
    Ok(())
}

/// The slopes of the C2 cubic spline through `(t_i, p_i)` with zero slope at both ends:
/// for the interior rows `h_i v_(i-1) + 2 (h_(i-1) + h_i) v_i + h_(i-1) v_(i+1) =
/// 3 (h_i d_(i-1) + h_(i-1) d_i)`, `d_i` the divided differences; the system is strictly
/// diagonally dominant and is solved by the Thomas algorithm without pivoting.
fn clamped_spline_slopes(t: &[f64], p: &[f64]) -> Vec<f64> {
    let n = t.len();
    let mut v = vec![0.0; n];
    if n < 3 {
        return v;
    }
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<f64> = (0..n - 1).map(|i| (p[i + 1] - p[i]) / h[i]).collect();
    // unknowns v_1..v_(n-2); forward sweep
    let m = n - 2;
    let mut c_prime = vec![0.0; m];
    let mut r_prime = vec![0.0; m];
    for k in 0..m {
        let i = k + 1;
        let (sub, diag, sup) = (h[i], 2.0 * (h[i - 1] + h[i]), h[i - 1]);
        let rhs = 3.0 * (h[i] * d[i - 1] + h[i - 1] * d[i]);
        let (c_prev, r_prev) = if k == 0 {
            (0.0, 0.0)
        } else {
            (c_prime[k - 1], r_prime[k - 1])
        };
        let sub = if k == 0 { 0.0 } else { sub };
        let denom = diag - sub * c_prev;
        c_prime[k] = if k + 1 < m { sup / denom } else { 0.0 };
        r_prime[k] = (rhs - sub * r_prev) / denom;
    }
    for k in (0..m).rev() {
        let next = if k + 1 < m { v[k + 2] } else { 0.0 };
        v[k + 1] = r_prime[k] - c_prime[k] * next;
    }
    v
}

/// The cubic on `[0, h]` with values and slopes `a` at 0 and `b` at `h`.
fn cubic(h: f64, a: [f64; 2], b: [f64; 2]) -> [f64; 6] {
    let d = (b[0] - a[0]) / h;
    [
        a[0],
        a[1],
        (3.0 * d - 2.0 * a[1] - b[1]) / h,
        (a[1] + b[1] - 2.0 * d) / (h * h),
        0.0,
        0.0,
    ]
}

/// The quintic on `[0, h]` with value, slope and second derivative `a` at 0 and `b` at `h`.
fn quintic(h: f64, a: [f64; 3], b: [f64; 3]) -> [f64; 6] {
    let c2 = 0.5 * a[2];
    // what the degree-2 part leaves to the degree 3..5 terms at s = h
    let dp = b[0] - (a[0] + a[1] * h + c2 * h * h);
    let dv = (b[1] - (a[1] + 2.0 * c2 * h)) * h;
    let da = (b[2] - a[2]) * h * h;
    let h3 = h * h * h;
    [
        a[0],
        a[1],
        c2,
        (10.0 * dp - 4.0 * dv + 0.5 * da) / h3,
        (-15.0 * dp + 7.0 * dv - da) / (h3 * h),
        (6.0 * dp - 3.0 * dv + 0.5 * da) / (h3 * h * h),
    ]
}

impl Tabulated {
    /// The interval holding `t` and `s = t - t_i`, or `None` before the first row or after
    /// the last (at rest there).
    fn locate(&self, t: f64) -> Option<(usize, f64)> {
        let n = self.t.len();
        if !(t >= self.t[0] && t <= self.t[n - 1]) {
            return None;
        }
        let i = self.t.partition_point(|ti| *ti <= t).clamp(1, n - 1) - 1;
        Some((i, t - self.t[i]))
    }

    fn derivatives<const N: usize>(&self, t: f64) -> [[f64; 3]; N] {
        let mut out = [[0.0; 3]; N];
        match self.locate(t) {
            None => {
                let end = usize::from(t > self.t[0]);
                for a in 0..3 {
                    out[0][a] = self.ends[a][end];
                }
            }
            Some((i, s)) => {
                for a in 0..3 {
                    let c = self.coefficients[a][i];
                    // derivative k of sum_j c_j s^j: sum_j c_j j!/(j-k)! s^(j-k)
                    for (k, row) in out.iter_mut().enumerate().take(6) {
                        let mut acc = 0.0;
                        for j in (k..6).rev() {
                            let falling: f64 = ((j - k + 1)..=j).map(|f| f as f64).product();
                            acc = acc * s + c[j] * falling;
                        }
                        row[a] = acc;
                    }
                }
            }
        }
        out
    }
}

impl Trajectory for Tabulated {
    fn eval(&self, t: f64) -> Reference {
        Reference {
            d: self.derivatives::<ORDERS>(t),
        }
    }

    fn motion(&self, t: f64) -> [[f64; 3]; 3] {
        self.derivatives::<3>(t)
    }

    fn end(&self) -> f64 {
        self.t[self.t.len() - 1]
    }
}
