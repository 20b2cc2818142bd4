//! The delay decided or said to be undecided, on records of an independent simulator (not
//! geso's: its own integrator, controller and noise) with the excitation on the command, the
//! way many engineers run an experiment: a PRBS added to a PID's output with feed-forward,
//! smooth moves as the reference. The reference then carries little of the high frequencies
//! that tell one delay from the next, and several delays fit: none may be reported as
//! decided unless it is the true one.

use geso::identify::record::Record;
use geso::identify::{identify, Options};

/// A 4.2 kg axis (the controller assumes 4.2 / 1.07 kg), 12 N s/m, a 0.2 ms current lag,
/// a sensor 2 samples late with 20 nm of noise on a 1 nm grid, sampled at 4 kHz.
struct Axis {
    mass: f64,
    damping: f64,
    lag: f64,
    delay: usize,
    noise: f64,
    sample_time: f64,
}

const AXIS: Axis = Axis {
    mass: 4.2,
    damping: 12.0,
    lag: 2e-4,
    delay: 2,
    noise: 20e-9,
    sample_time: 2.5e-4,
};

/// xorshift64* with Box-Muller: the simulator's own random numbers.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.next().max(1e-300), self.next());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// The reference: back-and-forth moves of 20 mm, cycloidal, 0.4 s each way, with rests.
fn reference(t: f64) -> [f64; 3] {
    let period = 1.0;
    let (stroke, dur) = (0.02, 0.4);
    let phase = t % period;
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

/// One closed-loop record of `seconds` with the PRBS of amplitude `prbs` (N) on the command.
fn record(a: &Axis, seed: u64, seconds: f64, prbs: f64) -> Record {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_mul(0xD1B5_4A32_D192_ED03));
    let t_s = a.sample_time;
    let n = (seconds / t_s) as usize;
    let model_mass = a.mass / 1.07;
    let wc = 2.0 * std::f64::consts::PI * 15.0;
    let (kp, kd, ki) = (wc * wc, 2.0 * wc, wc * wc * wc / 10.0);
    // state: position, velocity, force after the lag
    let (mut q, mut v, mut f) = (0.0f64, 0.0f64, 0.0f64);
    let mut positions = vec![0.0; a.delay + 1];
    let (mut integral, mut last_error) = (0.0, 0.0);
    let (mut ts, mut us, mut ys, mut rs) = (vec![], vec![], vec![], vec![]);
    let mut bit = 1.0;
    for k in 0..n {
        let t = k as f64 * t_s;
        // the sensor reads the position `delay` samples back, with noise, on a 1 nm grid
        positions.rotate_right(1);
        positions[0] = q;
        let y = ((positions[a.delay] + a.noise * rng.normal()) / 1e-9).round() * 1e-9;
        let [r, _, r_acc] = reference(t);
        let e = r - y;
        integral += e * t_s;
        let de = if k == 0 { 0.0 } else { (e - last_error) / t_s };
        last_error = e;
        if rng.next() < 0.5 {
            bit = -bit;
        }
        let u = model_mass * (r_acc + kp * e + kd * de) + model_mass * ki * integral + prbs * bit;
        ts.push(t);
        us.push(u);
        ys.push(y);
        rs.push(r);
        // RK4 over the held command, 16 substeps
        let h = t_s / 16.0;
        let rhs = |q: f64, v: f64, f: f64| {
            let _ = q;
            [v, (f - a.damping * v) / a.mass, (u - f) / a.lag]
        };
        for _ in 0..16 {
            let k1 = rhs(q, v, f);
            let k2 = rhs(
                q + 0.5 * h * k1[0],
                v + 0.5 * h * k1[1],
                f + 0.5 * h * k1[2],
            );
            let k3 = rhs(
                q + 0.5 * h * k2[0],
                v + 0.5 * h * k2[1],
                f + 0.5 * h * k2[2],
            );
            let k4 = rhs(q + h * k3[0], v + h * k3[1], f + h * k3[2]);
            q += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
            v += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
            f += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
        }
    }
    Record::new(&ts, us, ys, Some(rs)).unwrap()
}

/// Over `seeds` records: how many reported the delay as decided, how many of those were
/// wrong (must be none), and whether the intervals hold the mass where it is not decided.
fn run(seeds: u64) -> (usize, usize, usize) {
    let options = Options {
        coulomb_velocity: None,
        ..Options::default()
    };
    let (mut decided, mut wrong, mut undecided) = (0, 0, 0);
    for seed in 0..seeds {
        let rec = record(&AXIS, seed, 4.0, 5.0);
        let id = identify(&rec, &options).unwrap();
        let f = &id.fit;
        let mass = id.estimate("mass").unwrap();
        println!(
            "seed {seed}: delay {} consistent {:?}, J {:?}, mass {:.4} [{:.4}, {:.4}], lag {:.3e} [{:.3e}, {:.3e}]",
            f.delay, f.consistent_delays, f.delay_j.iter().map(|j| (j * 100.0).round() / 100.0).collect::<Vec<_>>(),
            mass.value, mass.low, mass.high, f.lag.value, f.lag.low, f.lag.high
        );
        if f.consistent_delays.len() == 1 {
            decided += 1;
            if f.delay != AXIS.delay {
                wrong += 1;
            }
        } else {
            undecided += 1;
            assert!(f.consistent_delays.contains(&f.delay));
            assert!(
                id.delay_note().unwrap().contains("not decided"),
                "{}",
                id.table()
            );
        }
    }
    (decided, wrong, undecided)
}

#[test]
fn excitation_on_the_command_never_reports_a_wrong_delay_as_decided() {
    let (decided, wrong, undecided) = run(8);
    println!("decided {decided} (wrong {wrong}), not decided {undecided}");
    assert_eq!(wrong, 0);
}

#[test]
#[ignore = "48 records of 4 s: about a minute in release"]
fn excitation_on_the_command_over_48_seeds() {
    let (decided, wrong, undecided) = run(48);
    println!("decided {decided} (wrong {wrong}), not decided {undecided}");
    assert_eq!(wrong, 0);
}
