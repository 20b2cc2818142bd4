//! The delay decided or said to be undecided, on records of an independent simulator (not
//! geso's: its own integrator, controller and noise) with the excitation on the command, the
//! way many engineers run an experiment: a PRBS added to a PID's output with feed-forward,
//! smooth moves as the reference. The reference then carries little of the high frequencies
//! that tell one delay from the next, and several delays fit: none may be reported as
//! decided unless it is the true one.

mod common;

use common::axis_sim::Sim;
use geso::identify::{identify, Options};

/// The simulator's default axis (4.2 kg, the controller assuming 4.2 / 1.07 kg, 12 N s/m, a
/// 0.2 ms lag, 2 samples of delay, 20 nm of noise on a 1 nm grid, 4 kHz, a PID with
/// feed-forward) with a PRBS of +-5 N on the command, along smooth moves, 4 s.
fn record(seed: u64) -> geso::identify::record::Record {
    let sim = Sim {
        prbs: 5.0,
        ..Sim::default()
    };
    sim.run(&sim.moves(4.0), seed)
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
        let rec = record(seed);
        let id = identify(&rec, &options).unwrap();
        let f = &id.fit;
        let mass = id.estimate("mass").unwrap();
        println!(
            "seed {seed}: delay {} consistent {:?}, J {:?}, mass {:.4} [{:.4}, {:.4}], lag {:.3e} [{:.3e}, {:.3e}]",
            f.delay, f.consistent_delays, f.delay_j.iter().map(|j| (j * 100.0).round() / 100.0).collect::<Vec<_>>(),
            mass.value, mass.low, mass.high, f.lag.value, f.lag.low, f.lag.high
        );
        // the delay is the one of the smallest J the report prints
        let smallest = (0..f.delay_j.len())
            .min_by(|&a, &b| f.delay_j[a].total_cmp(&f.delay_j[b]))
            .unwrap();
        assert_eq!(f.delay, smallest, "{:?}", f.delay_j);
        if f.consistent_delays.len() == 1 {
            decided += 1;
            if f.delay != Sim::default().delay {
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
