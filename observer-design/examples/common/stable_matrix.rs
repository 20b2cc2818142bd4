//! The random stable test matrix of the Lyapunov timing examples: `A = -I - G G^T / n +
//! (S - S^T) / 2` with `G`, `S` standard normal (seed 42), the formula
//! `scripts/scipy_lyapunov.py` uses.

use faer::Mat;
use observer_design::placement::Random;

/// The `n x n` test matrix.
pub fn stable_matrix(n: usize) -> Mat<f64> {
    let mut rng = Random::seeded(42);
    let g = Mat::from_fn(n, n, |_, _| rng.normal());
    let s = Mat::from_fn(n, n, |_, _| rng.normal());
    let gg = &g * g.transpose() * (1.0 / n as f64);
    Mat::from_fn(n, n, |i, j| {
        -(if i == j { 1.0 } else { 0.0 }) - gg[(i, j)] + 0.5 * (s[(i, j)] - s[(j, i)])
    })
}
