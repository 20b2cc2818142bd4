//! A second method for the exact worst case `||h_j||_1` of the chain observer's error: the
//! impulse responses in closed form by their residues, integrated between their sign changes
//! by Gauss-Legendre quadrature.
//!
//! With distinct poles `p_i` the error `e_j` driven by `xi^(m)` has the transfer function
//! `N_j(s) / prod (s - p_i)` (`N_0 = 1`, `N_(j+1) = s N_j + l_j`), so
//! `h_j(t) = Re sum_i r_(j,i) e^(p_i t)` with `r_(j,i) = N_j(p_i) / prod_(k != i) (p_i - p_k)`.
//! The time axis is cut at a sixteenth of the fastest live mode's time scale (`1 / |p_i|` of
//! every mode not yet `1e-20` below the largest); the signs at each piece's ends and at its
//! 20 Gauss-Legendre nodes find the sign changes, each located by bisection to the last bit,
//! and every part between them, where `|h_j|` is analytic and sign-definite, is integrated by
//! the 20-point Gauss-Legendre rule (exact to rounding on a piece that short). Two sign
//! changes between neighbouring nodes are the only thing it can miss, which makes it err
//! low, never high: a value below it by more than the stated accuracy is optimistic. (With
//! the samples' ends alone it missed such a pair in 1 of 200 draws, where `geso`'s certified
//! integration had counted the lobe: 2e-10 above the reference.)
//!
//! Nothing here is shared with `observer_design::l1` (no Taylor steps, no balancing, no
//! splitting of time scales): it is a different computation of the same number.

use num_complex::Complex64;

/// The 20-point Gauss-Legendre nodes on `[-1, 1]` (positive half) and weights (Newton on
/// `P_20`, to the last bit).
const GL_NODES: [f64; 10] = [
    0.07652652113349734,
    0.22778585114164507,
    0.37370608871541955,
    0.5108670019508271,
    0.636053680726515,
    0.7463319064601508,
    0.8391169718222189,
    0.912234428251326,
    0.9639719272779138,
    0.9931285991850949,
];
const GL_WEIGHTS: [f64; 10] = [
    0.15275338713072598,
    0.14917298647260382,
    0.14209610931838215,
    0.1316886384491765,
    0.11819453196151831,
    0.10193011981724048,
    0.08327674157670474,
    0.06267204833410904,
    0.04060142980038705,
    0.017614007139152264,
];

/// The responses of one pole set: residues per component.
pub struct Responses {
    poles: Vec<Complex64>,
    residues: Vec<Vec<Complex64>>,
}

impl Responses {
    /// From distinct poles (closed under conjugation) and the chain gains placing them.
    ///
    /// # Panics
    ///
    /// If two poles coincide.
    pub fn new(poles: &[Complex64], gains: &[f64]) -> Self {
        let n = poles.len();
        let residues = (0..n)
            .map(|j| {
                (0..n)
                    .map(|i| {
                        let mut num = Complex64::new(1.0, 0.0);
                        for lk in gains.iter().take(j) {
                            num = num * poles[i] + lk;
                        }
                        let den: Complex64 = (0..n)
                            .filter(|&k| k != i)
                            .map(|k| poles[i] - poles[k])
                            .product();
                        assert!(den.norm() > 0.0, "repeated poles");
                        num / den
                    })
                    .collect()
            })
            .collect();
        Self {
            poles: poles.to_vec(),
            residues,
        }
    }

    /// `h_j(t)`.
    pub fn value(&self, j: usize, t: f64) -> f64 {
        self.poles
            .iter()
            .zip(&self.residues[j])
            .map(|(p, r)| (r * (p * t).exp()).re)
            .sum()
    }

    /// `||h_j||_1`, with the count of sign changes found.
    pub fn l1(&self, j: usize) -> (f64, usize) {
        let r = &self.residues[j];
        let sigma_min = self
            .poles
            .iter()
            .map(|p| -p.re)
            .fold(f64::INFINITY, f64::min);
        let size: f64 = r.iter().map(|c| c.norm()).sum();
        let slow: f64 = self
            .poles
            .iter()
            .zip(r)
            .filter(|(p, _)| -p.re <= sigma_min * (1.0 + 1e-12))
            .map(|(_, c)| c.norm())
            .sum::<f64>()
            .max(1e-300);
        // past this time every mode is e^-40 below what the slowest started at
        let end = (40.0 + (size / slow).ln().max(0.0)) / sigma_min;
        let mut total = Kahan::default();
        let mut roots = 0usize;
        let mut t = 0.0;
        let mut h0 = self.value(j, 0.0);
        while t < end {
            let dt = self.spacing(j, t).min(end - t);
            let t1 = t + dt;
            let h1 = self.value(j, t1);
            // the signs at the ends and at the 20 quadrature nodes between them: a lobe
            // narrower than the samples but wider than the nodes is seen too
            let (c, h) = (0.5 * (t + t1), 0.5 * dt);
            let mut points: Vec<(f64, f64)> = vec![(t, h0)];
            for x in GL_NODES.iter().rev() {
                let s = c - h * x;
                points.push((s, self.value(j, s)));
            }
            for x in GL_NODES.iter() {
                let s = c + h * x;
                points.push((s, self.value(j, s)));
            }
            points.push((t1, h1));
            let mut cuts = vec![t];
            for w in points.windows(2) {
                let ((a, fa), (b, fb)) = (w[0], w[1]);
                if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
                    cuts.push(self.bisect(j, a, b, fa < 0.0));
                    roots += 1;
                }
            }
            cuts.push(t1);
            for w in cuts.windows(2) {
                total.add(self.gauss(j, w[0], w[1]).abs());
            }
            t = t1;
            h0 = h1;
        }
        (total.sum(), roots)
    }

    /// A sixteenth of the fastest live mode's time scale at `t`.
    fn spacing(&self, j: usize, t: f64) -> f64 {
        let r = &self.residues[j];
        let size: Vec<f64> = self
            .poles
            .iter()
            .zip(r)
            .map(|(p, c)| c.norm() * (p.re * t).exp())
            .collect();
        let top = size.iter().copied().fold(0.0, f64::max);
        let fastest = self
            .poles
            .iter()
            .zip(&size)
            .filter(|(_, s)| **s >= 1e-20 * top)
            .map(|(p, _)| p.norm())
            .fold(0.0, f64::max);
        1.0 / (16.0 * fastest)
    }

    fn bisect(&self, j: usize, mut lo: f64, mut hi: f64, neg_lo: bool) -> f64 {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if (self.value(j, mid) < 0.0) == neg_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    fn gauss(&self, j: usize, a: f64, b: f64) -> f64 {
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        GL_NODES
            .iter()
            .zip(GL_WEIGHTS)
            .map(|(x, w)| w * (self.value(j, c - h * x) + self.value(j, c + h * x)))
            .sum::<f64>()
            * h
    }
}

/// Compensated summation.
#[derive(Default)]
struct Kahan {
    sum: f64,
    carry: f64,
}

impl Kahan {
    fn add(&mut self, v: f64) {
        let y = v - self.carry;
        let t = self.sum + y;
        self.carry = (t - self.sum) - y;
        self.sum = t;
    }
    fn sum(&self) -> f64 {
        self.sum
    }
}

/// A deterministic generator (splitmix64) for the random pole sets.
pub struct Draws(u64);

impl Draws {
    /// Seeded.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// `10^u`, `u` uniform in `[lo, hi)`.
    pub fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        10f64.powf(lo + (hi - lo) * self.uniform())
    }

    /// A lightly damped, wide-spread pole set of `n` poles: one slow real pole (rate
    /// `10^[-2, 0]`), lightly damped pairs (damping ratio `10^[-3, -1]`, frequency `10^[1, 6]`),
    /// and, for an odd remainder, a fast real pole (`10^[1, 6]`). Poles are kept apart by at
    /// least a tenth of their size (the residues stay well conditioned).
    pub fn pole_set(&mut self, n: usize) -> Vec<Complex64> {
        loop {
            let mut poles = vec![Complex64::new(-self.log_uniform(-2.0, 0.0), 0.0)];
            while poles.len() + 2 <= n {
                let zeta = self.log_uniform(-3.0, -1.0);
                let w = self.log_uniform(1.0, 6.0);
                let re = -zeta * w;
                let im = w * (1.0 - zeta * zeta).sqrt();
                poles.push(Complex64::new(re, im));
                poles.push(Complex64::new(re, -im));
            }
            if poles.len() < n {
                poles.push(Complex64::new(-self.log_uniform(1.0, 6.0), 0.0));
            }
            let apart = poles.iter().enumerate().all(|(i, a)| {
                poles[i + 1..]
                    .iter()
                    .all(|b| (a - b).norm() >= 0.1 * a.norm().max(b.norm()))
            });
            if apart {
                return poles;
            }
        }
    }
}
