//! Where the modulus of a transfer function crosses a level, by a method that cannot miss a
//! crossing, and its minimum over the whole band.
//!
//! For a real single-input single-output `G(s) = c^T (s I - A)^-1 b + d` and a level
//! `gamma` (`q = gamma^2 - d^2 != 0`), `|G(j nu)| = gamma` exactly where
//! `Phi(s) = gamma^2 - G(-s) G(s)` has a zero on the imaginary axis, and the zeros of `Phi`
//! are the eigenvalues of the Hamiltonian matrix
//!
//! ```text
//! H = [ A + (d/q) b c^T      -(1/q) b b^T          ]
//!     [ (gamma^2/q) c c^T    -A^T - (d/q) c b^T    ]
//! ```
//!
//! (the realization of `Phi^-1`'s poles: `G~ G` in series, `G~(s) = G(-s)^T`). Every crossing
//! is an eigenvalue `j nu` of `H`, so taking every eigenvalue near the imaginary axis (a
//! generous tolerance: a candidate costs two evaluations) and keeping those where `|G| -
//! gamma` changes sign in a bracket around them finds every crossing where the modulus
//! passes through the level (a tangency, where it only touches, is no crossing). Each kept
//! one is located by bisection on the caller's accurate evaluation of `|G|`, to the last bit.
//!
//! The minimum of `|G(j nu)|` over `[0, inf]` follows Boyd, Balakrishnan, Bruinsma and
//! Steinbuch (the level-set iteration of SLICOT's `AB13DD`, for the minimum instead of the
//! peak): from the least value at the ends, the poles' frequencies and a coarse grid, the
//! crossings of the level just below it bound the intervals where `|G|` is smaller; their
//! midpoints give a smaller value, until no crossing is left below `(1 - 1e-12)` of the
//! value.

use faer::Mat;
use num_complex::Complex64;

/// `G(s) = c^T (s I - A)^-1 b + d`.
#[derive(Clone, Debug)]
pub struct Realization {
    /// `A` (`n x n`)
    pub a: Mat<f64>,
    /// `b`
    pub b: Vec<f64>,
    /// `c`
    pub c: Vec<f64>,
    /// `d`
    pub d: f64,
}

/// Candidate eigenvalues: `|Re| <= CANDIDATE |lambda|` (plus the rounding of `H`): generous,
/// since the eigenvalues of a non-normal `H` far below its norm carry large absolute errors,
/// and a candidate only costs a few evaluations.
const CANDIDATE: f64 = 1e-2;

impl Realization {
    /// The imaginary parts `nu >= 0` of `H`'s eigenvalues near the imaginary axis at the
    /// level `gamma`, sorted (the candidates for `|G(j nu)| = gamma`).
    pub fn candidates(&self, gamma: f64) -> Vec<f64> {
        let n = self.a.nrows();
        let q = gamma * gamma - self.d * self.d;
        if n == 0 || q == 0.0 || !q.is_finite() {
            return Vec::new();
        }
        // scale b and c to the same size (G unchanged)
        let nb = self.b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let nc = self.c.iter().map(|v| v * v).sum::<f64>().sqrt();
        let beta = if nb > 0.0 && nc > 0.0 {
            (nc / nb).sqrt()
        } else {
            1.0
        };
        let b: Vec<f64> = self.b.iter().map(|v| v * beta).collect();
        let c: Vec<f64> = self.c.iter().map(|v| v / beta).collect();
        let (dq, g2q) = (self.d / q, gamma * gamma / q);
        let h = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => self.a[(i, j)] + dq * b[i] * c[j],
            (true, false) => -b[i] * b[j - n] / q,
            (false, true) => g2q * c[i - n] * c[j],
            (false, false) => -self.a[(j - n, i - n)] - dq * c[i - n] * b[j - n],
        });
        let bal = observer_design::dense::balance(h.as_ref());
        let norm = (0..2 * n)
            .map(|j| (0..2 * n).map(|i| bal.matrix[(i, j)].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        let Ok(eig) = bal.matrix.eigenvalues() else {
            return Vec::new();
        };
        let mut nu: Vec<f64> = eig
            .iter()
            .filter(|z| z.im >= 0.0)
            .filter(|z| z.re.abs() <= CANDIDATE * z.norm() + 1e3 * f64::EPSILON * norm)
            .map(|z| z.im)
            .collect();
        nu.sort_by(f64::total_cmp);
        nu
    }

    /// `G(j nu)` from the realization (the callers evaluate by their own accurate forms;
    /// this one checks them).
    pub fn at(&self, nu: f64) -> Complex64 {
        use faer::linalg::solvers::Solve;
        let n = self.a.nrows();
        let m = Mat::from_fn(n, n, |i, j| {
            let d = if i == j {
                Complex64::new(0.0, nu)
            } else {
                Complex64::new(0.0, 0.0)
            };
            d - Complex64::new(self.a[(i, j)], 0.0)
        });
        let rhs = Mat::from_fn(n, 1, |i, _| Complex64::new(self.b[i], 0.0));
        let x = m.partial_piv_lu().solve(&rhs);
        (0..n).map(|i| x[(i, 0)] * self.c[i]).sum::<Complex64>() + self.d
    }
}

/// The frequencies `nu >= 0` where `modulus(nu) - gamma` changes sign, each located to the
/// last bit by bisection, from the candidates of [`Realization::candidates`] and the sign
/// changes between neighbouring points of `net` (increasing `(nu, modulus(nu))` pairs,
/// computed once by the caller: a second net under the eigenvalues, whose accuracy far
/// below `||H||` is limited).
pub fn crossings(
    real: &Realization,
    gamma: f64,
    modulus: &impl Fn(f64) -> f64,
    net: &[(f64, f64)],
) -> Vec<f64> {
    let cand = real.candidates(gamma);
    let mut found: Vec<f64> = Vec::new();
    for w in net.windows(2) {
        let ((a, fa), (b, fb)) = (w[0], w[1]);
        let (fa, fb) = (fa - gamma, fb - gamma);
        if fa.is_finite() && fb.is_finite() && (fa < 0.0) != (fb < 0.0) {
            found.push(bisect(a, b, fa < 0.0, |v| modulus(v) - gamma));
        }
    }
    for (i, &nu) in cand.iter().enumerate() {
        // the bracket stays between the neighbouring candidates
        let left = if i > 0 { 0.5 * (cand[i - 1] + nu) } else { 0.0 };
        let right = cand.get(i + 1).map_or(f64::INFINITY, |&r| 0.5 * (nu + r));
        for width in [1e-9, 1e-7, 1e-5, 1e-3, 3e-2] {
            let lo = (nu * (1.0 - width)).max(left).max(0.0);
            let hi = (nu * (1.0 + width) + if nu == 0.0 { width } else { 0.0 }).min(right);
            if !(lo < hi) {
                continue;
            }
            let (fl, fh) = (modulus(lo) - gamma, modulus(hi) - gamma);
            if fl == 0.0 {
                found.push(lo);
                break;
            }
            if fl.is_finite() && fh.is_finite() && (fl < 0.0) != (fh < 0.0) {
                found.push(bisect(lo, hi, fl < 0.0, |v| modulus(v) - gamma));
                break;
            }
        }
    }
    found.sort_by(f64::total_cmp);
    found.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(b.abs()));
    found
}

/// Bisection of a sign change of `f` in `[lo, hi]` (`neg_lo`: `f(lo) < 0`), geometric while
/// both ends are positive, to adjacent floating-point numbers.
pub fn bisect(mut lo: f64, mut hi: f64, neg_lo: bool, f: impl Fn(f64) -> f64) -> f64 {
    for _ in 0..2200 {
        let mid = if lo > 0.0 && hi / lo > 4.0 {
            (lo * hi).sqrt()
        } else {
            0.5 * (lo + hi)
        };
        if !(mid > lo && mid < hi) {
            break;
        }
        if (f(mid) < 0.0) == neg_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The minimum of `modulus(nu) = |G(j nu)|` over `nu` in `[0, inf]` (see the module docs):
/// `(nu, value)`, `nu = inf` when the minimum is the value at infinity `|d|`. `seeds` are
/// frequencies to look at first (the poles' frequencies), `grid` the second net of
/// [`crossings`] (also looked at; increasing).
pub fn minimum(
    real: &Realization,
    modulus: &impl Fn(f64) -> f64,
    seeds: &[f64],
    grid: &[f64],
) -> (f64, f64) {
    let mut best = (f64::INFINITY, real.d.abs());
    let net: Vec<(f64, f64)> = grid.iter().map(|&nu| (nu, modulus(nu))).collect();
    for (nu, v) in seeds
        .iter()
        .chain(std::iter::once(&0.0))
        .map(|&nu| (nu, modulus(nu)))
        .chain(net.iter().copied())
    {
        if v < best.1 {
            best = (nu, v);
        }
    }
    for _ in 0..60 {
        let level = best.1 * (1.0 - 1e-12);
        if !(level > 0.0) {
            break;
        }
        let cross = crossings(real, level, modulus, &net);
        if cross.is_empty() {
            break;
        }
        // the sublevel set lies between crossings: look at every gap's middle
        let mut improved = false;
        let mut points: Vec<f64> = cross.windows(2).map(|w| mid(w[0], w[1])).collect();
        points.push(0.5 * cross[0]);
        points.push(2.0 * cross[cross.len() - 1] + 1.0);
        for nu in points {
            let v = modulus(nu);
            if v < best.1 {
                best = (nu, v);
                improved = true;
            }
        }
        if !improved {
            break;
        }
    }
    // the level sets close in on the minimum to their resolution; golden-section search
    // between the neighbouring net points (in the logarithm) takes its value to rounding
    if best.0.is_finite() && best.0 > 0.0 {
        let below = grid
            .iter()
            .copied()
            .filter(|&g| g < best.0)
            .fold(best.0 / 1.1, f64::max);
        let above = grid
            .iter()
            .copied()
            .filter(|&g| g > best.0)
            .fold(best.0 * 1.1, f64::min);
        let f = |x: f64| modulus(x.exp());
        // between the neighbouring net points, and close around the best point itself (a
        // midpoint of the level sets may lie nearer the minimum than either net point)
        let here = best.0;
        for (lo, hi) in [(below, above), (here * (1.0 - 1e-3), here * (1.0 + 1e-3))] {
            let nu = golden_section(lo.ln(), hi.ln(), f).exp();
            let v = modulus(nu);
            if v < best.1 {
                best = (nu, v);
            }
        }
    }
    best
}

/// The minimizer of `f` on `[lo, hi]` by golden-section search, one evaluation per step,
/// until the bracket stops shrinking in floating point (at most 200 steps).
pub fn golden_section(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..200 {
        if !(hi - lo > 4.0 * f64::EPSILON * lo.abs().max(hi.abs()).max(f64::MIN_POSITIVE)) {
            break;
        }
        if f1 < f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 < f2 {
        x1
    } else {
        x2
    }
}

fn mid(a: f64, b: f64) -> f64 {
    if a > 0.0 {
        (a * b).sqrt()
    } else {
        0.5 * (a + b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `G(s) = 1 / (s + 1)`: `|G(j nu)| = 1 / sqrt(1 + nu^2)` crosses `gamma` at
    /// `nu = sqrt(1/gamma^2 - 1)`; a lightly damped resonance crosses twice near its peak.
    #[test]
    fn crossings_of_closed_forms() {
        let first = Realization {
            a: faer::mat![[-1.0]],
            b: vec![1.0],
            c: vec![1.0],
            d: 0.0,
        };
        let modulus = |nu: f64| first.at(nu).norm();
        for gamma in [0.9, 0.5, 1e-3] {
            let c = crossings(&first, gamma, &modulus, &[]);
            let exact = (1.0 / (gamma * gamma) - 1.0).sqrt();
            assert_eq!(c.len(), 1, "{gamma}: {c:?}");
            assert!((c[0] - exact).abs() <= 1e-14 * exact, "{} vs {exact}", c[0]);
        }
        // w0 = 10, zeta = 1e-3: peak 1 / (2 zeta w0^2) = 5 at nu ~ 10
        let (w0, zeta): (f64, f64) = (10.0, 1e-3);
        let res = Realization {
            a: faer::mat![[0.0, 1.0], [-w0 * w0, -2.0 * zeta * w0]],
            b: vec![0.0, 1.0],
            c: vec![1.0, 0.0],
            d: 0.0,
        };
        let modulus = |nu: f64| res.at(nu).norm();
        let c = crossings(&res, 2.0, &modulus, &[]);
        assert_eq!(c.len(), 2, "{c:?}");
        for nu in c {
            assert!((modulus(nu) - 2.0).abs() <= 1e-12, "{nu}");
        }
    }

    /// The minimum of `|1 + G|` for a resonance: a sharp dip that a grid steps over.
    #[test]
    fn the_minimum_of_a_sharp_dip() {
        // G = g s / (s^2 + 2 zeta w0 s + w0^2), g = -0.9 (2 zeta w0): G(j w0) = -0.9, so
        // |1 + G| dips to 0.1 over a width of about zeta w0 = 0.1 rad/s
        let (w0, zeta): (f64, f64) = (1e3, 1e-4);
        let res = Realization {
            a: faer::mat![[0.0, 1.0], [-w0 * w0, -2.0 * zeta * w0]],
            b: vec![0.0, 1.0],
            c: vec![0.0, -0.9 * 2.0 * zeta * w0],
            d: 1.0,
        };
        let modulus = |nu: f64| res.at(nu).norm();
        let (nu, v) = minimum(&res, &modulus, &[1.0, 10.0, 100.0], &[]);
        // reference: a dense scan around w0 refined by golden section
        let scan = (0..200_001)
            .map(|k| w0 * (1.0 - 1e-2 + 2e-2 * k as f64 / 200_000.0))
            .map(|nu| (nu, modulus(nu)))
            .fold((0.0, f64::INFINITY), |m, p| if p.1 < m.1 { p } else { m });
        assert!(v <= scan.1 * (1.0 + 1e-9), "{v} vs the scan's {}", scan.1);
        assert!((nu - scan.0).abs() <= 1e-6 * w0, "{nu} vs {}", scan.0);
        assert!((v - 0.1).abs() < 1e-3, "{v}");
    }
}
