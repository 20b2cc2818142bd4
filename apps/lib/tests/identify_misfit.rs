//! What the model misses, found: on records of an independent simulator
//! (`common::axis_sim`), the residual's tests ([`geso::identify::diagnose`]) detect friction
//! left out of the fit (an axis like the EMPS positioning benchmark), cogging without
//! `--ripple-period` (naming its period), a resonance under a PRBS on the command; and they
//! reject the true model at most at their stated level.

mod common;

use common::axis_sim::Sim;
use geso::identify::{identify, Identification, IdentifyError, Options};

/// An axis like the EMPS benchmark: 95.1 kg, 203.5 N s/m, 20.4 N of Coulomb friction, a
/// 1 kHz PD loop, along its designed experiment; fitted without friction.
fn emps(seed: u64) -> Result<Identification, IdentifyError> {
    let sim = Sim {
        mass: 95.1,
        damping: 203.5,
        coulomb: 20.4,
        coulomb_velocity: 1e-3,
        lag: 0.0,
        delay: 1,
        noise: 50e-9,
        sample_time: 1e-3,
        model_mass: 95.1,
        bandwidth: 10.0,
        integral: false,
        substeps: 40,
        ..Sim::default()
    };
    let reference = sim.experiment(2000.0, 0.2, 0.2, 8.0);
    let options = Options {
        coulomb_velocity: None,
        ..Options::default()
    };
    identify(&sim.run(&reference, seed), &options)
}

/// A 4.2 kg axis with 2 N of cogging over 24 mm, along its designed experiment, fitted
/// without a ripple period.
fn cogging(seed: u64) -> Result<Identification, IdentifyError> {
    let sim = Sim {
        cogging: (2.0, 0.024),
        ..Sim::default()
    };
    let reference = sim.experiment(200.0, 0.1, 0.5, 4.0);
    identify(&sim.run(&reference, seed), &Options::default())
}

/// A 4.2 kg axis whose measured 3.2 kg carry 1 kg on a spring (150 Hz, 2 % damping),
/// excited by a PRBS of +-5 N on the command along smooth moves.
fn resonance(seed: u64) -> Result<Identification, IdentifyError> {
    let sim = Sim {
        mass: 3.2,
        resonance: Some((1.0, 150.0, 0.02)),
        prbs: 5.0,
        ..Sim::default()
    };
    identify(&sim.run(&sim.moves(4.0), seed), &Options::default())
}

/// The 4.2 kg axis exactly as the model holds it (lag, delay, noise, no friction), along its
/// designed experiment.
fn true_model(seed: u64) -> Result<Identification, IdentifyError> {
    let sim = Sim::default();
    let reference = sim.experiment(200.0, 0.1, 0.5, 4.0);
    identify(&sim.run(&reference, seed), &Options::default())
}

/// The tests' verdict on one identification, printed.
fn verdict(label: &str, seed: u64, id: &Identification) -> Vec<String> {
    let d = &id.fit.diagnosis;
    println!(
        "{label} {seed}: J p {:.3}; {}",
        id.fit.j.2,
        d.tests
            .iter()
            .map(|t| format!(
                "{} p {:.2e}{}",
                t.name,
                t.p,
                t.period
                    .map(|p| format!(" at {:.2} mm", 1e3 * p))
                    .unwrap_or_default()
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    id.misfit()
}

/// Over `seeds`: how many identifications found `what`, and how many were refused (exit 1,
/// the reason printed: no plant file is written).
fn count(
    label: &str,
    seeds: std::ops::Range<u64>,
    make: fn(u64) -> Result<Identification, IdentifyError>,
    what: &str,
) -> (usize, usize) {
    let (mut found, mut refused) = (0, 0);
    for s in seeds {
        match make(s) {
            Ok(id) => found += usize::from(verdict(label, s, &id).iter().any(|f| f.contains(what))),
            Err(e) => {
                println!("{label} {s}: refused: {e}");
                refused += 1;
            }
        }
    }
    (found, refused)
}

#[test]
fn friction_left_out_is_found() {
    assert_eq!(count("emps", 0..3, emps, "velocity's sign or size"), (3, 0));
}

#[test]
fn cogging_is_found_and_its_period_named() {
    let id = cogging(0).unwrap();
    let found = verdict("cogging", 0, &id);
    // the period within 2 % (the scan's resolution: half a cycle over the travel, then
    // the residual's periodogram), the flag to three digits
    let period = id
        .fit
        .diagnosis
        .tests
        .iter()
        .find_map(|t| t.period)
        .unwrap();
    assert!((period / 0.024 - 1.0).abs() < 0.02, "{period}");
    assert!(
        found
            .iter()
            .any(|f| f.contains("periodic in position with period 24.")
                && f.contains("--ripple-period 0.024")),
        "{found:?}"
    );
    assert_eq!(
        count("cogging", 1..3, cogging, "periodic in position"),
        (2, 0)
    );
}

#[test]
fn a_resonance_is_found() {
    assert_eq!(
        count("resonance", 0..3, resonance, "follows the command"),
        (3, 0)
    );
}

#[test]
fn the_true_model_is_not_rejected() {
    for s in 0..4 {
        let id = true_model(s).unwrap();
        assert!(verdict("true", s, &id).is_empty(), "{}", id.table());
    }
}

#[test]
#[ignore = "4 x 100 records: several minutes in release"]
fn monte_carlo() {
    let n = 100;
    let friction = count("emps", 0..n, emps, "velocity's sign or size");
    let cog = count("cogging", 0..n, cogging, "periodic in position");
    let res = count("resonance", 0..n, resonance, "follows the command");
    let rejected = count("true", 0..n, true_model, "");
    println!(
        "of {n} (found, refused): friction {friction:?}, cogging {cog:?}, resonance {res:?}; the true model rejected {rejected:?}"
    );
    // found in at least 95 of those identified, none silently missed beyond that
    for (found, refused) in [friction, cog, res] {
        assert!(
            found >= 95 * (n as usize - refused) / 100,
            "{found} of {}",
            n as usize - refused
        );
    }
    assert_eq!(rejected.1, 0);
    assert!(rejected.0 <= 4, "{rejected:?}");
}
