//! A simulator of its own for the identification's tests, independent of geso's plant and
//! loop: its own integrator (RK4 over the held command), controller (PD or PID with
//! acceleration feed-forward, an optional PRBS on the command), noise and quantization;
//! and physics the identification's model may or may not hold: Coulomb friction, cogging
//! (a force periodic in position), a resonance (a second mass on a spring behind the
//! measured one).

#![allow(dead_code)]

use geso::identify::record::Record;

/// The axis and its loop.
#[derive(Clone, Debug)]
pub struct Sim {
    /// the measured (motor) mass (kg)
    pub mass: f64,
    /// viscous damping (N s/m)
    pub damping: f64,
    /// Coulomb friction (N), regularized over `coulomb_velocity`
    pub coulomb: f64,
    /// m/s
    pub coulomb_velocity: f64,
    /// cogging amplitude (N) and period (m)
    pub cogging: (f64, f64),
    /// a load mass (kg) on a spring behind the motor mass, its resonance (Hz) and damping
    /// ratio; `None`: rigid
    pub resonance: Option<(f64, f64, f64)>,
    /// the current loop's first-order lag (s)
    pub lag: f64,
    /// the sensor delay (samples)
    pub delay: usize,
    /// the sensor noise (m, standard deviation) and grid (m)
    pub noise: f64,
    /// m
    pub resolution: f64,
    /// s
    pub sample_time: f64,
    /// the mass the controller assumes (kg)
    pub model_mass: f64,
    /// the loop's bandwidth (Hz) and whether it integrates
    pub bandwidth: f64,
    /// PID when true, else PD
    pub integral: bool,
    /// the PRBS added to the command (N), 0 for none
    pub prbs: f64,
    /// RK4 substeps per sample
    pub substeps: usize,
}

impl Default for Sim {
    fn default() -> Self {
        Self {
            mass: 4.2,
            damping: 12.0,
            coulomb: 0.0,
            coulomb_velocity: 1e-3,
            cogging: (0.0, 0.024),
            resonance: None,
            lag: 2e-4,
            delay: 2,
            noise: 20e-9,
            resolution: 1e-9,
            sample_time: 2.5e-4,
            model_mass: 4.2 / 1.07,
            bandwidth: 15.0,
            integral: true,
            prbs: 0.0,
            substeps: 16,
        }
    }
}

/// xorshift64* with Box-Muller: the simulator's own random numbers.
pub struct Rng(pub u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_mul(0xD1B5_4A32_D192_ED03) | 1)
    }
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let (a, b) = (self.next().max(1e-300), self.next());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// Back-and-forth cycloidal moves of 20 mm, 0.4 s each way, with rests: `[q, v, a]` at `t`.
pub fn moves(t: f64) -> [f64; 3] {
    let (stroke, dur) = (0.02, 0.4);
    let phase = t % 1.0;
    let (start, sign, s) = if phase < dur {
        (0.0, 1.0, phase)
    } else if phase < 0.5 {
        return [stroke, 0.0, 0.0];
    } else if phase < 0.5 + dur {
        (stroke, -1.0, phase - 0.5)
    } else {
        return [0.0, 0.0, 0.0];
    };
    let w = std::f64::consts::TAU / dur;
    let x = s / dur - (w * s).sin() / std::f64::consts::TAU;
    let v = (1.0 - (w * s).cos()) / dur;
    let a = w * (w * s).sin() / dur;
    [
        start + sign * stroke * x,
        sign * stroke * v,
        sign * stroke * a,
    ]
}

impl Sim {
    /// The record of one closed-loop run along `reference` (`[q, v, a]` per sample).
    pub fn run(&self, reference: &[[f64; 3]], seed: u64) -> Record {
        let mut rng = Rng::new(seed);
        let t_s = self.sample_time;
        let wc = std::f64::consts::TAU * self.bandwidth;
        let (kp, kd) = (wc * wc, 2.0 * wc);
        let ki = if self.integral {
            wc * wc * wc / 10.0
        } else {
            0.0
        };
        // motor position, velocity, load position, velocity, force after the lag
        let mut x = [0.0f64; 5];
        let mut seen = vec![0.0; self.delay + 1];
        let (mut integral, mut last_y) = (0.0, 0.0);
        let (mut ts, mut us, mut ys, mut rs) = (vec![], vec![], vec![], vec![]);
        let mut bit = 1.0;
        let (m2, k, c) = match self.resonance {
            Some((load, hz, zeta)) => {
                let w = std::f64::consts::TAU * hz;
                let mu = self.mass * load / (self.mass + load);
                (load, w * w * mu, 2.0 * zeta * w * mu)
            }
            None => (1.0, 0.0, 0.0),
        };
        let rigid = self.resonance.is_none();
        for (n, &[r, r_vel, r_acc]) in reference.iter().enumerate() {
            seen.rotate_right(1);
            seen[0] = x[0];
            let y = ((seen[self.delay] + self.noise * rng.normal()) / self.resolution).round()
                * self.resolution;
            let e = r - y;
            integral += e * t_s;
            let v_meas = if n == 0 { 0.0 } else { (y - last_y) / t_s };
            last_y = y;
            if rng.next() < 0.5 {
                bit = -bit;
            }
            let u = self.model_mass * (r_acc + kp * e + kd * (r_vel - v_meas) + ki * integral)
                + self.prbs * bit;
            ts.push(n as f64 * t_s);
            us.push(u);
            ys.push(y);
            rs.push(r);
            let rhs = |x: &[f64; 5]| -> [f64; 5] {
                let (q, v, q2, v2, f) = (x[0], x[1], x[2], x[3], x[4]);
                let spring = if rigid {
                    0.0
                } else {
                    k * (q2 - q) + c * (v2 - v)
                };
                let force =
                    f - self.damping * v - self.coulomb * (v / self.coulomb_velocity).tanh()
                        + self.cogging.0 * (std::f64::consts::TAU * q / self.cogging.1).sin()
                        + spring;
                [
                    v,
                    force / self.mass,
                    v2,
                    if rigid { 0.0 } else { -spring / m2 },
                    if self.lag > 0.0 {
                        (u - f) / self.lag
                    } else {
                        0.0
                    },
                ]
            };
            if self.lag == 0.0 {
                x[4] = u;
            }
            let h = t_s / self.substeps as f64;
            for _ in 0..self.substeps {
                let add = |a: &[f64; 5], b: &[f64; 5], s: f64| {
                    let mut o = *a;
                    o.iter_mut().zip(b).for_each(|(o, b)| *o += s * b);
                    o
                };
                let k1 = rhs(&x);
                let k2 = rhs(&add(&x, &k1, 0.5 * h));
                let k3 = rhs(&add(&x, &k2, 0.5 * h));
                let k4 = rhs(&add(&x, &k3, h));
                for i in 0..5 {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            if rigid {
                x[2] = x[0];
                x[3] = x[1];
            }
        }
        Record::new(&ts, us, ys, Some(rs)).unwrap()
    }

    /// The reference of `geso identify --design-experiment` for this axis (the mass the
    /// controller assumes, `force_limit`, `travel`, `speed`), `duration` s long.
    pub fn experiment(
        &self,
        force_limit: f64,
        travel: f64,
        speed: f64,
        duration: f64,
    ) -> Vec<[f64; 3]> {
        let limits = geso::identify::experiment::Limits {
            mass: self.model_mass,
            force_limit,
            travel,
            speed,
            sample_time: self.sample_time,
            noise: self.noise,
            resolution: self.resolution,
            duration: Some(duration),
        };
        geso::identify::experiment::design(&limits).unwrap().motion
    }

    /// The cycloidal moves ([`moves`]) over `duration` s.
    pub fn moves(&self, duration: f64) -> Vec<[f64; 3]> {
        let n = (duration / self.sample_time) as usize;
        (0..n).map(|k| moves(k as f64 * self.sample_time)).collect()
    }
}
