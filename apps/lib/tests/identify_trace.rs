//! `eps` from a running GESO's disturbance estimate on an axis with a sensor delay and a
//! current lag: the linear-motor example at 2 kHz (one sample late, a 0.1 ms lag), its
//! observer given the true mass (eps = 1), along the identification experiment. With the
//! delay and the lag in the fit, the 95 % interval holds eps = 1 in about 95 % of seeds;
//! without them it reads a lower eps.

use geso::closed_loop::ClosedLoopConfig;
use geso::control::{ControllerKind, LawGains};
use geso::identify::experiment::{self, Limits};
use geso::identify::trace::{estimate_eps, AxisTrace, Dynamics};
use geso::plant::single_axis::{AxisParams, SingleAxis};
use geso::plant::Plant;
use geso::sampled_loop::run_plant;

const T: f64 = 5e-4;

fn linear_motor() -> AxisParams {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/linear-motor/lm.toml"),
    )
    .unwrap();
    toml::from_str(&text).unwrap()
}

fn trace(seed: u64) -> AxisTrace {
    let mut params = linear_motor();
    params.sensor.seed = seed;
    let limits = Limits {
        mass: params.mass,
        force_limit: params.force_limit,
        travel: 0.1,
        speed: 0.5,
        sample_time: T,
        noise: params.sensor.noise,
        resolution: params.sensor.resolution,
        duration: Some(4.0),
    };
    let exp = experiment::design(&limits).unwrap();
    let reference =
        geso::trajectory_file::parse(exp.to_csv("x").as_bytes(), &["x".to_string()]).unwrap();
    let mut plant = SingleAxis::new(params).unwrap();
    let cfg = ClosedLoopConfig {
        controller: ControllerKind::Geso,
        law: LawGains::paper(),
        substeps: plant.default_substeps(T),
        sample_time: T,
        settle: 0.0,
        ..ClosedLoopConfig::default()
    };
    let (mut u, mut f_hat, mut y, mut r) = (vec![], vec![], vec![], vec![]);
    let summary = run_plant(&mut plant, &reference, &cfg, |s| {
        u.push(s.tau_r[0]);
        f_hat.push(s.f_hat[0]);
        y.push(s.y[0]);
        r.push(s.q_ref[0]);
    })
    .unwrap();
    assert_eq!(summary.saturated_samples, 0);
    AxisTrace {
        sample_time: T,
        u,
        f_hat,
        y: Some(y),
        velocity: None,
        r: Some(r),
    }
}

/// How many of `seeds` hold eps = 1 with the axis's dynamics and without them.
fn coverage(seeds: std::ops::Range<u64>) -> (usize, usize) {
    let p = linear_motor();
    let beta = 1.0 / p.mass;
    let dynamics = Dynamics {
        delay: p.sensor.delay as usize,
        lag: p.lag,
        ..Dynamics::default()
    };
    let (mut with, mut without) = (0, 0);
    for seed in seeds {
        let tr = trace(seed);
        let e = estimate_eps(&tr, beta, dynamics, 0.95).unwrap();
        let bare = estimate_eps(
            &tr,
            beta,
            Dynamics {
                window: 0.0,
                ..Dynamics::default()
            },
            0.95,
        )
        .unwrap();
        println!(
            "seed {seed}: eps {:.5} [{:.5}, {:.5}]; without the delay, the lag and the window {:.5} [{:.5}, {:.5}]",
            e.eps.value, e.eps.low, e.eps.high, bare.eps.value, bare.eps.low, bare.eps.high
        );
        with += usize::from(e.eps.holds(1.0));
        without += usize::from(bare.eps.holds(1.0));
    }
    (with, without)
}

#[test]
fn the_delay_and_the_lag_in_the_fit_give_eps_back() {
    let (with, without) = coverage(0..6);
    assert!(with >= 5, "{with} of 6");
    assert_eq!(without, 0);
}

#[test]
#[ignore = "40 closed-loop runs of 4 s: about a minute in release"]
fn coverage_over_40_seeds() {
    let (with, without) = coverage(0..40);
    println!("eps = 1 inside the 95 % interval: {with} of 40 with the dynamics, {without} without");
    assert!((34..=40).contains(&with), "{with}");
}
