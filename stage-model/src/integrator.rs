//! Fixed-step classical Runge-Kutta (RK4) over a fixed-size state, with an integer number of
//! substeps per controller sample and the input held (ZOH). The substep count is an integer
//! given by the caller, never derived from a float ratio, so every sample takes exactly the
//! same steps. No allocation per step.
//!
//! ```
//! use nalgebra::SVector;
//! use stage_model::integrator::rk4;
//! // x' = -x over one unit of time in 100 steps: e^-1 to 1e-10.
//! let mut x = SVector::<f64, 1>::new(1.0);
//! rk4(|_, x| -x, 0.0, &mut x, 1.0, 100);
//! assert!((x[0] - (-1.0f64).exp()).abs() < 1e-10);
//! ```

use nalgebra::SVector;

/// Advances `x` from `t0` over `span` in `steps` equal RK4 steps of `f(t, x)`; returns the
/// final time.
pub fn rk4<const N: usize>(
    f: impl Fn(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t0: f64,
    x: &mut SVector<f64, N>,
    span: f64,
    steps: u32,
) -> f64 {
    let steps = steps.max(1);
    let h = span / steps as f64;
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        let k1 = f(t, x);
        let k2 = f(t + 0.5 * h, &(*x + k1 * (0.5 * h)));
        let k3 = f(t + 0.5 * h, &(*x + k2 * (0.5 * h)));
        let k4 = f(t + h, &(*x + k3 * h));
        *x += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
    }
    t0 + span
}

/// Quadrature weights on the nodes `(0, 1/2, 1)` of an RK4 step for a forcing that decays as
/// `e^(-lambda sigma)` over the step (`sigma = s / h`, `lambda = h / tau`):
///
/// ```text
/// int_0^1 e^(-lambda sigma) p(sigma) dsigma           = w_v . (p(0), p(1/2), p(1))
/// int_0^1 (1 - sigma) e^(-lambda sigma) p(sigma) dsigma = w_q . (p(0), p(1/2), p(1))
/// ```
///
/// exactly for every quadratic `p` (Filon-type quadrature: the exponential is integrated in
/// closed form, only the slowly varying factor `p` is interpolated). `w_v` weighs the
/// velocity update `h int a`, `w_q` the position update `h^2 int (1 - sigma) a`. At
/// `lambda = 0` they are RK4's own weights, `(1/6, 2/3, 1/6)` and `(1/6, 1/3, 0)`.
///
/// The moments `I_j = int_0^1 sigma^j e^(-lambda sigma)` come from their power series for
/// `lambda < 2` (no cancellation) and from the recursion `I_j = (j I_(j-1) - e^-lambda) /
/// lambda` above (it amplifies rounding by at most `3! / lambda^3 < 1`).
///
/// ```
/// use stage_model::integrator::decay_weights;
/// let (wv, wq) = decay_weights(0.0);
/// assert!((wv[0] - 1.0 / 6.0).abs() < 1e-15 && (wv[1] - 2.0 / 3.0).abs() < 1e-15);
/// assert!((wq[1] - 1.0 / 3.0).abs() < 1e-15 && wq[2].abs() < 1e-15);
/// // the constant p = 1 is integrated exactly: (1 - e^-2) / 2
/// let (wv, _) = decay_weights(2.0);
/// assert!((wv.iter().sum::<f64>() - (1.0 - (-2.0f64).exp()) / 2.0).abs() < 1e-16);
/// ```
pub fn decay_weights(lambda: f64) -> ([f64; 3], [f64; 3]) {
    let moments: [f64; 4] = if lambda < 2.0 {
        // I_j = sum_k (-lambda)^k / (k! (j + k + 1)); 30 terms reach 2^30 / 30! ~ 4e-24
        std::array::from_fn(|j| {
            let (mut term, mut sum) = (1.0, 0.0);
            for k in 0..30 {
                sum += term / (j + k + 1) as f64;
                term *= -lambda / (k + 1) as f64;
            }
            sum
        })
    } else {
        let tail = (-lambda).exp();
        let mut m = [(1.0 - tail) / lambda, 0.0, 0.0, 0.0];
        for j in 1..4 {
            m[j] = (j as f64 * m[j - 1] - tail) / lambda;
        }
        m
    };
    let weights = |mu: [f64; 3]| {
        [
            mu[0] - 3.0 * mu[1] + 2.0 * mu[2],
            4.0 * (mu[1] - mu[2]),
            2.0 * mu[2] - mu[1],
        ]
    };
    let [i0, i1, i2, i3] = moments;
    (weights([i0, i1, i2]), weights([i0 - i1, i1 - i2, i2 - i3]))
}

#[cfg(test)]
mod tests {
    use super::decay_weights;

    /// `int_0^1 w(sigma) dsigma` by 5-point Gauss-Legendre on 100 panels (for these
    /// integrands at lambda <= 50 the truncation is below 1e-20; a second method,
    /// independent of the moments).
    fn gauss(w: impl Fn(f64) -> f64) -> f64 {
        const X: [f64; 5] = [
            -0.906_179_845_938_664,
            -0.538_469_310_105_683_1,
            0.0,
            0.538_469_310_105_683_1,
            0.906_179_845_938_664,
        ];
        const W: [f64; 5] = [
            0.236_926_885_056_189_1,
            0.478_628_670_499_366_5,
            0.568_888_888_888_888_9,
            0.478_628_670_499_366_5,
            0.236_926_885_056_189_1,
        ];
        let n = 100;
        let h = 1.0 / n as f64;
        (0..n)
            .map(|i| {
                let mid = (i as f64 + 0.5) * h;
                (0..5).map(|k| W[k] * w(mid + 0.5 * h * X[k])).sum::<f64>() * 0.5 * h
            })
            .sum()
    }

    #[test]
    fn the_weights_integrate_decaying_quadratics_exactly() {
        // both sides of the switch from the series to the recursion at lambda = 2
        for lambda in [0.0, 1e-6, 0.3, 1.0, 1.999, 2.0, 2.001, 5.0, 20.0, 50.0] {
            let (wv, wq) = decay_weights(lambda);
            for p in 0..3 {
                let poly = |s: f64| s.powi(p);
                let nodes = [poly(0.0), poly(0.5), poly(1.0)];
                let v = gauss(|s| (-lambda * s).exp() * poly(s));
                let q = gauss(|s| (1.0 - s) * (-lambda * s).exp() * poly(s));
                let got_v: f64 = (0..3).map(|i| wv[i] * nodes[i]).sum();
                let got_q: f64 = (0..3).map(|i| wq[i] * nodes[i]).sum();
                assert!(
                    (got_v - v).abs() <= 1e-15,
                    "lambda {lambda}, p = s^{p}: {got_v} vs {v}"
                );
                assert!(
                    (got_q - q).abs() <= 1e-15,
                    "lambda {lambda}, p = s^{p}: {got_q} vs {q}"
                );
            }
        }
    }

    #[test]
    fn large_decay_rates_stay_finite_and_positive_in_total() {
        // tau_i far below the step: the forcing is an impulse of weight 1 / lambda at 0
        for lambda in [1e3, 1e6, 1e12] {
            let (wv, wq) = decay_weights(lambda);
            let total: f64 = wv.iter().sum();
            assert!(wv.iter().chain(&wq).all(|w| w.is_finite()));
            assert!(
                (total * lambda - 1.0).abs() < 1e-9,
                "lambda {lambda}: {total}"
            );
        }
    }
}
