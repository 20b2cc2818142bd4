//! The range of input-gain errors `eps` (plant gain over model gain) for which a loop is
//! stable: candidates from the eigenvalue crossing conditions of the parametrized closed
//! loop, each verdict taken from the poles themselves.
//!
//! The closed loop is `A(eps) = A_0 + eps b k^T` ([`ClosedLoop`]), rank one in `eps`.
//! Around the loop's own `e_0`, with `G(z) = k^T (z I - A(e_0))^-1 b`,
//! `det(z I - A(e_0 + delta)) = det(z I - A(e_0)) (1 - delta G(z))`: a pole sits at `z`
//! exactly when `delta = 1 / G(z)`. Stability can only change where a pole crosses the
//! boundary, so at `delta = 1 / G(z)` for `z` on the boundary where `G(z)` is real:
//!
//! * sampled, `|z| = 1`: there `1 / z` is the conjugate of `z`, and `G(z)` is real iff
//!   `G(z) = G(1 / z)`;
//! * continuous, `z = j w`: `G(z)` is real iff `G(z) = G(-z)`.
//!
//! Those `z` are finite eigenvalues of a pencil of size `2 n + 1` in `(x_1, x_2, u)`:
//! `(z I - A) x_1 = b u`, `(I - z A) x_2 = b u`, `k^T x_1 = z k^T x_2` (sampled; `(z I + A)
//! x_2 = b u`, `k^T x_1 = -k^T x_2` continuous), solved by QZ. The eigenvalues on the
//! boundary (to `1e-3` relative), mapped through `1 / G`, are **candidates** only: on a
//! badly scaled loop they are accurate to a few digits, and some are touches that change
//! nothing. The verdicts come from the poles: stability is taken at sample points between
//! the candidates (their geometric means) and on a grid of 8 points per decade, walking
//! out from the loop's `eps`; where it changes between two neighbouring sample points,
//! bisection of the stability margin (`Re delta + |delta|^2 / 2` of the eigenvalues of
//! `A - I`, built without cancellation ([`ClosedLoop::a0_shift`]): a fast sampled loop has
//! its slow poles within `1e-7` of `z = 1`; or `Re lambda`) locates the crossing to `1e-12`
//! relative.
//!
//! **The ends.**
//! * Upward, the loop is unstable for every large enough `eps`: the closed-loop
//!   characteristic polynomial is `a(z) - eps n(z)` with `deg n < deg a`, so as `eps -> inf`
//!   at least one pole leaves for infinity (sampled), and the continuous loop has relative
//!   degree at least 3 (the plant input reaches the law only through the measured position
//!   and the observer), so its root locus has asymptotes at `+-60` degrees or wider. The
//!   upper end of a stable range is always finite: beyond the last candidate the walk goes
//!   on in steps of `10^(1/8)` until the loop is unstable (up to `1e300`, else the analysis
//!   fails rather than print infinity). An unstable segment is walked the same way; one
//!   still unstable at `1e300` is reported as unstable "above" the last point
//!   ([`EpsRange::high_is_bound`]).
//! * Downward, the integrator's pole sits on the boundary at `eps = 0`, and below about
//!   `1e-6` no double-precision margin resolves it: the walk stops at [`EPS_FLOOR`], and a
//!   range reaching it is reported as "below `1e-6`" ([`EpsRange::low_is_bound`]), never as
//!   0.
//!
//! **Resolution.** A pole whose margin lies within its error bound `4 u kappa ||A(eps) -
//! I||_F` ([`BoundaryMargin`]: a backward-stable solver's rounding times the eigenvalue's
//! condition number) gives no verdict: loops whose time scales span beyond about `1e12` (a
//! pole at `1e-7` rad/s beside one at `1e6`) have their slow pole inside it. The analysis
//! refuses such a loop at its own `eps` (exit 1), and a walk that reaches such a point
//! stops there, the end reported as a bound ("below 3e-4"). A located end carries its
//! relative uncertainty (the error bound over the margin's slope).
//!
//! ```
//! use geso::analysis::{eps_range::stable_range, loop_model::AxisLoop};
//! let axis = AxisLoop::paper(1.0, Some(50e-6)).unwrap();
//! let r = stable_range(&axis.sampled().unwrap()).unwrap();
//! assert!(r.low > 0.5 && r.low < 0.7 && r.high > 2.0 && r.high < 3.0);
//! ```

use super::loop_model::{ClosedLoop, LoopError};
use faer::linalg::solvers::Solve;
use faer::Mat;
use serde::Serialize;

/// `v` to 7 significant digits, in exponent form outside `[1e-3, 1e5)`.
pub fn sig7(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else if (1e-3..1e5).contains(&a) {
        let decimals = (6 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.6e}")
    }
}

/// The smallest `eps` the analysis resolves: a range reaching it is "below `1e-6`".
pub const EPS_FLOOR: f64 = 1e-6;
/// The largest `eps` the upward walk tries before it gives up.
const EPS_CEILING: f64 = 1e300;
/// Sample points per decade of the guard grid.
const PER_DECADE: f64 = 8.0;

/// The segment of `eps` containing the loop's own `eps` on which stability is constant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpsRange {
    /// lower end: a crossing, or with `low_is_bound` the lowest `eps` the walk resolved
    pub low: f64,
    /// the segment reaches below `low`, unresolved: `low` is [`EPS_FLOOR`], or the poles
    /// no longer resolve stability below it (their margin inside its rounding)
    pub low_is_bound: bool,
    /// upper end: a crossing (always, for a stable segment: see the module docs), or with
    /// `high_is_bound` the highest `eps` the walk resolved (an unstable segment only)
    pub high: f64,
    /// the (unstable) segment reaches above `high`: the walk found it unstable up to
    /// `1e300`, or up to where the poles no longer resolve it
    pub high_is_bound: bool,
    /// relative uncertainty of a located `low`: the margin's resolution over its slope
    /// `d margin / d ln eps` there (0 for a bound)
    pub low_uncertainty: f64,
    /// relative uncertainty of a located `high` (0 for a bound)
    pub high_uncertainty: f64,
    /// the crossings found (the ends of the segment that are crossings), ascending
    pub crossings: Vec<f64>,
    /// the loop's own `eps`, inside the segment
    pub nominal: f64,
    /// whether the loop is stable at `nominal` (else `low` and `high` bound the unstable
    /// segment containing it)
    pub nominal_stable: bool,
}

impl EpsRange {
    /// The range in words: `(0.6069, 2.851)`, `(below 1e-6, 376.1)`, `unstable on (2.9,
    /// above 1e300)`.
    pub fn describe(&self) -> String {
        let end = |v: f64, bound: bool, word: &str, u: f64| {
            if bound {
                format!(
                    "{word} {}",
                    observer_design::limits::num(sig7(v).parse().unwrap_or(v))
                )
            } else if u > 5e-7 {
                format!("{} (+-{u:.1e} relative)", sig7(v))
            } else {
                sig7(v)
            }
        };
        let low = end(self.low, self.low_is_bound, "below", self.low_uncertainty);
        let high = end(
            self.high,
            self.high_is_bound,
            "above",
            self.high_uncertainty,
        );
        if self.nominal_stable {
            format!("({low}, {high})")
        } else {
            format!("unstable on ({low}, {high})")
        }
    }
}

/// The stability margin of the poles at one `eps`, with its rounding error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryMargin {
    /// the largest margin over the poles: `Re delta + |delta|^2 / 2` of the eigenvalues
    /// `delta` of `A(eps) - I` (sampled: half of `|z|^2 - 1`, accurate for poles near `z =
    /// 1`), or the largest real part (continuous); negative iff stable
    pub value: f64,
    /// the error bound of that pole's margin: `4 u kappa ||A(eps) - I||_F`, with `kappa`
    /// its condition number `||x|| ||y|| / |y^H x|` (right and left eigenvectors), or for a
    /// pole in a cluster of `k` (a defective block) at most `2 (4 u)^(1/k) ||A(eps) - I||`
    pub error: f64,
    /// stable (every pole's margin below minus its error), unstable (one pole's above its
    /// error), or `None`: no verdict at double precision
    pub verdict: Option<bool>,
}

impl ClosedLoop {
    /// `A(eps) - I` (sampled) or `A(eps)` (continuous) from [`ClosedLoop::a0_shift`], every
    /// entry finite.
    pub(crate) fn shifted_at(&self, eps: f64) -> Result<Mat<f64>, LoopError> {
        let n = self.a0.nrows();
        let m = Mat::from_fn(n, n, |i, j| {
            self.a0_shift[(i, j)] + eps * self.b_eps[(i, 0)] * self.k_row[(0, j)]
        });
        if m.col_iter().all(|c| c.iter().all(|v| v.is_finite())) {
            Ok(m)
        } else {
            Err(LoopError::Eigen)
        }
    }

    /// [`BoundaryMargin::value`] alone, from the eigenvalues without the vectors (for the
    /// bisections).
    pub fn boundary_margin_value(&self, eps: f64) -> Result<f64, LoopError> {
        let m = self.shifted_at(eps)?;
        let sampled = self.sample_time.is_some();
        Ok(m.eigenvalues()
            .map_err(|_| LoopError::Eigen)?
            .iter()
            .map(|d| {
                if sampled {
                    d.re + 0.5 * d.norm_sqr()
                } else {
                    d.re
                }
            })
            .fold(f64::NEG_INFINITY, f64::max))
    }

    /// The stability margin at `eps` ([`BoundaryMargin`]).
    pub fn boundary_margin(&self, eps: f64) -> Result<BoundaryMargin, LoopError> {
        let m = self.shifted_at(eps)?;
        let n = m.nrows();
        let evd = m.eigen().map_err(|_| LoopError::Eigen)?;
        let (x, poles) = (evd.U(), evd.S());
        // left eigenvectors: the rows of X^-1 (y_i^T x_i = 1); where X is singular (a
        // defective pole, as the sensor delay's registers at z = 0 make) from the transpose
        // instead (M^T v = lambda v: v^T M = lambda v^T), matched by the nearest eigenvalue
        let xinv = x
            .transpose()
            .partial_piv_lu()
            .solve(Mat::<num_complex::Complex64>::identity(n, n));
        let inverted = (0..n).all(|i| (0..n).all(|j| xinv[(i, j)].is_finite()));
        let transposed = if inverted {
            None
        } else {
            Some(
                m.transpose()
                    .to_owned()
                    .eigen()
                    .map_err(|_| LoopError::Eigen)?,
            )
        };
        let norm = m.norm_l2();
        let scale = 4.0 * f64::EPSILON * norm;
        let sampled = self.sample_time.is_some();
        let (mut value, mut error) = (f64::NEG_INFINITY, 0.0);
        let (mut all_stable, mut one_unstable) = (true, false);
        for i in 0..n {
            let d = poles[i];
            let margin = if sampled {
                d.re + 0.5 * d.norm_sqr()
            } else {
                d.re
            };
            let kappa = match &transposed {
                None => x.col(i).norm_l2() * xinv.col(i).norm_l2(),
                Some(evd_t) => {
                    let (v, poles_t) = (evd_t.U(), evd_t.S());
                    let j = (0..n)
                        .min_by(|&a, &b| {
                            (poles_t[a] - d).norm().total_cmp(&(poles_t[b] - d).norm())
                        })
                        .unwrap_or(i);
                    let vx: num_complex::Complex64 = (0..n).map(|r| v[(r, j)] * x[(r, i)]).sum();
                    x.col(i).norm_l2() * v.col(j).norm_l2() / vx.norm()
                }
            };
            // the sampled margin's derivative in delta is 1 + delta, |.| = |z|
            let slope = if sampled {
                (1.0 + d).norm().max(1.0)
            } else {
                1.0
            };
            // a defective pole (no independent left eigenvector): Hoelder's bound for a
            // Jordan block of the size of its cluster under a perturbation of 4 u ||M||
            let cluster = (0..n)
                .filter(|&k| (poles[k] - d).norm() <= 1e-6 * norm.max(d.norm()))
                .count()
                .max(2);
            let holder = 2.0 * (4.0 * f64::EPSILON).powf(1.0 / cluster as f64) * norm * slope;
            // a huge kappa is a nearly defective pole: the cluster bound is the sharper
            let err = if kappa.is_finite() {
                (scale * kappa * slope).min(holder)
            } else {
                holder
            };
            all_stable &= margin + err < 0.0;
            one_unstable |= margin - err > 0.0;
            if margin > value {
                value = margin;
                error = err;
            }
        }
        let verdict = if one_unstable {
            Some(false)
        } else if all_stable {
            Some(true)
        } else {
            None
        };
        Ok(BoundaryMargin {
            value,
            error,
            verdict,
        })
    }

    /// Candidate crossings from the crossing conditions (see the module docs), ascending.
    fn crossing_candidates(&self) -> Result<Vec<f64>, LoopError> {
        let n = self.a0.nrows();
        let e0 = self.eps;
        // G(z) = k^T (z I - A(e0))^-1 b: the loop crosses at eps = e0 + 1 / G(z) for z on
        // the boundary where G(z) is real, that is where G(z) = G(1 / z) (sampled) or G(s)
        // = G(-s) (continuous): the finite eigenvalues of a pencil of size 2 n + 1 in
        // (x_1, x_2, u) with (z I - A) x_1 = b u, (I - z A) x_2 = b u, k^T x_1 = z k^T x_2
        // (sampled), or (s I - A) x_1 = b u, (s I + A) x_2 = b u, k^T x_1 = -k^T x_2
        let sampled = self.sample_time.is_some();
        let a = &self.a0 + &self.b_eps * &self.k_row * faer::Scale(e0);
        let size = 2 * n + 1;
        let mut m = Mat::<f64>::zeros(size, size);
        let mut nm = Mat::<f64>::zeros(size, size);
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] = -a[(i, j)];
                if sampled {
                    nm[(n + i, n + j)] = a[(i, j)];
                } else {
                    m[(n + i, n + j)] = a[(i, j)];
                }
            }
            nm[(i, i)] = -1.0;
            if sampled {
                m[(n + i, n + i)] = 1.0;
            } else {
                nm[(n + i, n + i)] = -1.0;
            }
            m[(i, 2 * n)] = -self.b_eps[(i, 0)];
            m[(n + i, 2 * n)] = -self.b_eps[(i, 0)];
            m[(2 * n, i)] = self.k_row[(0, i)];
            if sampled {
                nm[(2 * n, n + i)] = self.k_row[(0, i)];
            } else {
                m[(2 * n, n + i)] = self.k_row[(0, i)];
            }
        }
        let evd = m.generalized_eigen(&nm).map_err(|_| LoopError::Eigen)?;
        let (alpha, beta) = (evd.S_a(), evd.S_b());
        let mut candidates = Vec::new();
        for i in 0..size {
            if beta[i].norm() == 0.0 {
                continue;
            }
            let z = alpha[i] / beta[i];
            if !(z.re.is_finite() && z.im.is_finite()) {
                continue;
            }
            // on the boundary, to a generous tolerance: candidates only
            let on_boundary = if sampled {
                (z.norm() - 1.0).abs() <= 1e-3 * (z - 1.0).norm().max(1e-9)
            } else {
                z.re.abs() <= 1e-3 * z.norm().max(1e-300)
            };
            if !on_boundary {
                continue;
            }
            let w = if sampled {
                z / z.norm()
            } else {
                num_complex::Complex64::new(0.0, z.im)
            };
            let resolvent = Mat::from_fn(n, n, |r, c| {
                let d = if r == c {
                    w
                } else {
                    num_complex::Complex64::new(0.0, 0.0)
                };
                d - a[(r, c)]
            });
            let rhs = Mat::from_fn(n, 1, |r, _| {
                num_complex::Complex64::new(self.b_eps[(r, 0)], 0.0)
            });
            let x = resolvent.partial_piv_lu().solve(&rhs);
            let g: num_complex::Complex64 = (0..n).map(|j| x[(j, 0)] * self.k_row[(0, j)]).sum();
            if !(g.re.is_finite() && g.re != 0.0) || g.im.abs() > 1e-3 * g.norm() {
                continue;
            }
            let eps = e0 + 1.0 / g.re;
            if eps.is_finite() && eps > EPS_FLOOR && eps < EPS_CEILING {
                candidates.push(eps);
            }
        }
        candidates.sort_by(f64::total_cmp);
        candidates.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
        Ok(candidates)
    }
}

/// The sample points of the walk: the floor, the loop's `eps`, the geometric means of
/// neighbouring candidates, one past the last, and the guard grid, ascending.
fn sample_points(nominal: f64, candidates: &[f64]) -> Vec<f64> {
    let top = candidates.last().map_or(nominal, |&c| c.max(nominal)) * 4.0;
    let mut points = vec![EPS_FLOOR, nominal];
    points.extend(candidates.windows(2).map(|w| (w[0] * w[1]).sqrt()));
    if let Some(&first) = candidates.first() {
        points.push((first * EPS_FLOOR).sqrt());
    }
    points.push(top);
    let decades = (top / EPS_FLOOR).log10();
    let steps = (decades * PER_DECADE).ceil() as usize;
    points.extend((0..=steps).map(|k| EPS_FLOOR * 10f64.powf(k as f64 / PER_DECADE)));
    points.retain(|&p| (EPS_FLOOR..=top).contains(&p));
    points.sort_by(f64::total_cmp);
    points.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
    points
}

/// Bisection (in `log eps`) of the stability change between `lo` and `hi`, to `1e-12`
/// relative.
fn bisect(cl: &ClosedLoop, mut lo: f64, mut hi: f64) -> Result<f64, LoopError> {
    let stable_lo = cl.boundary_margin_value(lo)? < 0.0;
    for _ in 0..200 {
        if hi / lo - 1.0 <= 1e-12 {
            break;
        }
        let mid = (lo * hi).sqrt();
        if (cl.boundary_margin_value(mid)? < 0.0) == stable_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok((lo * hi).sqrt())
}

/// The verdict at `eps`: `Some(stable)`, or `None` where a margin lies within its
/// rounding or the solver fails (entries past its range).
fn verdict(cl: &ClosedLoop, eps: f64) -> Option<bool> {
    cl.boundary_margin(eps).ok().and_then(|m| m.verdict)
}

/// One end of the segment: walks `points` (ordered away from the nominal, which is
/// `from`) until the verdict changes (then bisects), or it can no longer be taken (then
/// the end is a bound: the segment reaches at least that far).
fn walk(
    cl: &ClosedLoop,
    from: f64,
    stable: bool,
    points: impl Iterator<Item = f64>,
) -> Result<(f64, bool, f64), LoopError> {
    let mut last = from;
    for p in points {
        match verdict(cl, p) {
            Some(v) if v == stable => last = p,
            Some(_) => {
                let (lo, hi) = if p < last { (p, last) } else { (last, p) };
                let c = bisect(cl, lo, hi)?;
                return Ok((c, false, uncertainty(cl, c)));
            }
            None => return Ok((last, true, 0.0)),
        }
    }
    Ok((last, true, 0.0))
}

/// The relative uncertainty of the crossing `c`: the margin's error bound over the margin's
/// slope in `ln eps` across `c (1 +- 1e-6)`.
fn uncertainty(cl: &ClosedLoop, c: f64) -> f64 {
    let h = 1e-6;
    match (
        cl.boundary_margin(c * (1.0 - h)),
        cl.boundary_margin(c * (1.0 + h)),
    ) {
        (Ok(m0), Ok(m1)) => {
            let slope = (m1.value - m0.value).abs() / (2.0 * h);
            let u = m0.error.max(m1.error) / slope;
            if u.is_finite() {
                u.max(cl.neglected).max(1e-12)
            } else {
                1.0
            }
        }
        _ => 1.0,
    }
}

/// The stable range of `eps` around the loop's own `eps` (see the module docs).
pub fn stable_range(cl: &ClosedLoop) -> Result<EpsRange, LoopError> {
    let nominal = cl.eps;
    let Some(nominal_stable) = verdict(cl, nominal) else {
        let m = cl.boundary_margin(nominal)?;
        return Err(LoopError::Unresolved(format!(
            "at eps = {} the stability margin of the poles ({}) lies within its rounding error ({}): the loop's time scales span too far for double precision",
            sig7(nominal),
            sig7(m.value),
            sig7(m.error)
        )));
    };
    let candidates = cl.crossing_candidates()?;
    let points = sample_points(nominal, &candidates);
    let at = points
        .iter()
        .position(|&p| p == nominal)
        .ok_or(LoopError::Eigen)?;
    let (low, low_is_bound, low_uncertainty) = walk(
        cl,
        nominal,
        nominal_stable,
        points[..at].iter().rev().copied(),
    )?;
    // upward past the last sample point, on the guard grid, to the ceiling
    let step = 10f64.powf(1.0 / PER_DECADE);
    let top = *points.last().unwrap_or(&nominal);
    let beyond = std::iter::successors(Some(top * step), move |p| {
        (p * step < EPS_CEILING).then_some(p * step)
    });
    let (high, high_is_bound, high_uncertainty) = walk(
        cl,
        nominal,
        nominal_stable,
        points[at + 1..].iter().copied().chain(beyond),
    )?;
    if nominal_stable && high_is_bound {
        return Err(LoopError::Unresolved(format!(
            "the upper end of the stable eps range was not located: from eps = {} on, the stability margin of the poles lies within its rounding error (the loop's time scales span too far for double precision)",
            sig7(high)
        )));
    }
    let crossings = [(low, low_is_bound), (high, high_is_bound)]
        .iter()
        .filter(|(_, bound)| !bound)
        .map(|(e, _)| *e)
        .collect();
    Ok(EpsRange {
        low,
        low_is_bound,
        high,
        high_is_bound,
        low_uncertainty,
        high_uncertainty,
        crossings,
        nominal,
        nominal_stable,
    })
}
