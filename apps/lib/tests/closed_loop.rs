//! Acceptance of the closed loop on the paper's scenario (issue: GESO vs PD+FF, estimates,
//! the eps claim, clutching, divergence handling).

use geso::closed_loop::{default_substeps, run, ClosedLoopConfig, Sample};
use geso::control::{Compensation, ControllerKind};
use geso::observers::ObserverKind;

fn simulate(cfg: &ClosedLoopConfig) -> (geso::closed_loop::Summary, Vec<Sample>) {
    let mut samples = Vec::new();
    let s = run(cfg, |x| samples.push(x.clone())).unwrap();
    (s, samples)
}

#[test]
fn geso_beats_pd_feedforward_by_two_orders_and_estimates_well() {
    let (geso, samples) = simulate(&ClosedLoopConfig::default());
    let (pdff, _) = simulate(&ClosedLoopConfig {
        controller: ControllerKind::Pdff,
        ..ClosedLoopConfig::default()
    });
    assert!(!geso.diverged && !pdff.diverged);
    let ratio = pdff.y.rms_error / geso.y.rms_error;
    assert!(ratio >= 100.0, "PD+FF / GESO RMS error ratio {ratio}");
    // the velocity estimate is accurate: below 1e-4 of the peak velocity (0.1 m/s)
    assert!(
        geso.y.max_velocity_error < 1e-5,
        "{}",
        geso.y.max_velocity_error
    );
    // the disturbance estimate follows the true f: its error stays below 10 % of f's range
    let settled: Vec<&Sample> = samples.iter().filter(|s| s.t >= 0.1).collect();
    let (lo, hi) = settled
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
            (a.min(s.f[1]), b.max(s.f[1]))
        });
    assert!(
        geso.y.max_disturbance_error < 0.1 * (hi - lo),
        "{} vs range {}",
        geso.y.max_disturbance_error,
        hi - lo
    );
    // and the estimate is correlated with the truth, not just small
    let mean = |f: &dyn Fn(&Sample) -> f64| {
        settled.iter().map(|s| f(s)).sum::<f64>() / settled.len() as f64
    };
    let (mf, mh) = (mean(&|s| s.f[1]), mean(&|s| s.f_hat[1]));
    let cov = mean(&|s| (s.f[1] - mf) * (s.f_hat[1] - mh));
    let var_f = mean(&|s| (s.f[1] - mf).powi(2));
    let var_h = mean(&|s| (s.f_hat[1] - mh).powi(2));
    assert!(cov / (var_f * var_h).sqrt() > 0.95);
}

#[test]
fn overestimating_the_input_gain_is_more_critical_than_underestimating_it() {
    // eps < 1: the controller assumes more gain than the plant has (overestimation).
    let rms = |eps: f64| {
        let mut cfg = ClosedLoopConfig::default();
        cfg.params.mover.input_gain_error = [eps; 3];
        simulate(&cfg).0.y.rms_error
    };
    for factor in [1.25, 2.0] {
        let (over, under) = (rms(1.0 / factor), rms(factor));
        assert!(
            over > under,
            "factor {factor}: overestimation {over} vs underestimation {under}"
        );
        assert!(under > rms(1.0));
    }
}

#[test]
fn smooth_clutching_cuts_the_initial_peaking() {
    // the mover starts 0.1 mm away from the observer's zero estimate
    let base = ClosedLoopConfig {
        initial_pose: Some([0.0, 1e-4, 0.0]),
        duration: Some(0.3),
        ..ClosedLoopConfig::default()
    };
    let peak = |cfg: &ClosedLoopConfig| {
        let (_, s) = simulate(cfg);
        s.iter()
            .filter(|x| x.t < 0.05)
            .map(|x| x.tau_r[1].abs())
            .fold(0.0, f64::max)
    };
    let without = peak(&base);
    let with = peak(&ClosedLoopConfig {
        clutch_time: 0.05,
        ..base.clone()
    });
    assert!(
        without > 5.0 * with,
        "peak force without clutch {without}, with {with}"
    );
}

#[test]
fn a_diverging_run_stops_cleanly() {
    let mut cfg = ClosedLoopConfig::default();
    cfg.params.motors.current_limit = 1e3; // the top of its range
    cfg.params.mover.input_gain_error = [0.2; 3];
    let (s, samples) = simulate(&cfg);
    assert!(s.diverged);
    assert!(s
        .message
        .as_deref()
        .unwrap_or("")
        .contains("diverged at t ="));
    assert_eq!(samples.len(), s.samples);
    assert!(samples.iter().all(|x| x
        .q
        .iter()
        .chain(&x.qd)
        .chain(&x.f_hat)
        .all(|v| v.is_finite())));
}

#[test]
fn gpi_plus_and_the_continuous_observer_also_work() {
    let (pdff, _) = simulate(&ClosedLoopConfig {
        controller: ControllerKind::Pdff,
        ..ClosedLoopConfig::default()
    });
    for kind in [ObserverKind::GpiPlus, ObserverKind::Continuous] {
        let (s, _) = simulate(&ClosedLoopConfig {
            observer: kind,
            ..ClosedLoopConfig::default()
        });
        assert!(
            pdff.y.rms_error / s.y.rms_error >= 100.0,
            "{kind:?}: {}",
            s.y.rms_error
        );
        assert!(s.y.max_velocity_error < 1e-5, "{kind:?}");
    }
    // with 0.1 um measurement noise, integral injection roughly halves the estimation errors
    let noisy = |kind| {
        let mut cfg = ClosedLoopConfig {
            observer: kind,
            ..ClosedLoopConfig::default()
        };
        cfg.params.sensor.noise = 1e-7;
        simulate(&cfg).0.y
    };
    let (plain, gpi) = (noisy(ObserverKind::Discrete), noisy(ObserverKind::GpiPlus));
    assert!(
        gpi.max_disturbance_error < 0.7 * plain.max_disturbance_error,
        "{} vs {}",
        gpi.max_disturbance_error,
        plain.max_disturbance_error
    );
    assert!(gpi.max_velocity_error < 0.7 * plain.max_velocity_error);
}

#[test]
fn the_paper_loop_runs_the_generated_observer_and_matches_the_runtime_one() {
    // the whole paper run
    let cfg = ClosedLoopConfig::default();
    let (generated, a) = simulate(&cfg);
    let (runtime, b) = simulate(&ClosedLoopConfig {
        generated_observer: false,
        ..cfg.clone()
    });
    assert!(
        generated.generated_observer,
        "the paper's design uses PaperGeso"
    );
    assert!(!runtime.generated_observer);
    // the same observer up to rounding: the position traces agree to far below the 2.44 nm
    // sensor resolution until a rounding difference flips a quantization level of the
    // encoder; from then on the two loops see measurements one step apart now and then, and
    // their positions differ by a fraction of that step
    let diff = |x: &geso::closed_loop::Sample, y: &geso::closed_loop::Sample| {
        (0..3).map(|i| (x.q[i] - y.q[i]).abs()).fold(0.0, f64::max)
    };
    let flip = a
        .iter()
        .zip(&b)
        .position(|(x, y)| x.y != y.y)
        .unwrap_or(a.len());
    let before = a[..flip]
        .iter()
        .zip(&b[..flip])
        .map(|(x, y)| diff(x, y))
        .fold(0.0, f64::max);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| diff(x, y))
        .fold(0.0, f64::max);
    let resolution = cfg.params.sensor.resolution;
    println!(
        "first flipped measurement at t = {:.4} s; difference before {before:e} m, over the run {worst:e} m",
        a.get(flip).map_or(f64::NAN, |s| s.t)
    );
    // rounding differences of the two observers accumulate through the loop's integrators;
    // before the first flip they stay under 1 % of the encoder step (1.3e-11 m over the
    // first 1.01 s)
    assert!(
        before <= 0.01 * resolution,
        "difference before the first flip {before:e} m"
    );
    assert!(
        worst <= 10.0 * resolution,
        "difference over the run {worst:e} m"
    );
    // another bandwidth is not the compiled design: the runtime observer runs
    let (other, _) = simulate(&ClosedLoopConfig {
        bandwidth: 250.0,
        duration: Some(0.01),
        ..cfg
    });
    assert!(!other.generated_observer);
}

#[test]
fn the_default_substeps_are_the_fewest_converged_ones() {
    // A second method as the reference: the same paper run with 16 RK4 substeps. The sensor
    // is made fine (1e-15 m) so that a quantization level flipped by a rounding difference
    // cannot send the runs apart; what remains is the integration error. The default is the
    // smallest substep count whose deviation stays below 1 % of the 2.44 nm encoder step,
    // for the stage's own decay-weighted RK4 (discrete observer) and for the plain joint RK4
    // of plant and continuous observer.
    let tolerance = 0.01
        * stage_model::params::StageParams::default()
            .sensor
            .resolution;
    for observer in [ObserverKind::Discrete, ObserverKind::Continuous] {
        let fine = |substeps: u32| {
            let mut cfg = ClosedLoopConfig {
                substeps,
                observer,
                ..ClosedLoopConfig::default()
            };
            cfg.params.sensor.resolution = 1e-15;
            simulate(&cfg).1
        };
        let reference = fine(16);
        let max_dev = |substeps: u32| {
            fine(substeps)
                .iter()
                .zip(&reference)
                .flat_map(|(a, b)| (0..2).map(move |k| (a.q[k] - b.q[k]).abs()))
                .fold(0.0, f64::max)
        };
        let lag = ClosedLoopConfig::default()
            .params
            .disturbances
            .current_lag
            .enabled;
        let default = default_substeps(observer, lag);
        let devs: Vec<(u32, f64)> = (1..=default.max(4)).map(|n| (n, max_dev(n))).collect();
        let shown: Vec<String> = devs.iter().map(|(n, d)| format!("{n}: {d:.2e}")).collect();
        println!(
            "{observer:?} observer: max |q - q_16| over the paper run (m), by substeps: {}; tolerance {tolerance:.2e}",
            shown.join(", ")
        );
        for &(n, d) in &devs {
            if n < default {
                assert!(
                    d >= tolerance,
                    "{n} substeps are converged too ({d:e}): lower the default"
                );
            } else if n == default {
                assert!(d < tolerance, "the default {n} is not converged: {d:e}");
            }
        }
        // the error shrinks with the step (4th order) down to the rounding floor of the
        // 15 000-sample run (about 1e-15 m)
        assert!(
            devs.windows(2).all(|w| w[1].1 <= w[0].1 || w[0].1 < 1e-14),
            "{devs:?}"
        );
    }
    assert_eq!(ClosedLoopConfig::default().substeps, 1);
}

#[test]
fn one_substep_stays_converged_with_a_current_loop_far_faster_than_the_step() {
    // tau_i = 5 us: the 100 us step is 20 time constants. The stage's weights integrate the
    // decay in closed form, so one substep is still within 1 % of the encoder step of 16
    // (fine sensor, as in the test above)
    let run_with = |substeps: u32| {
        let mut cfg = ClosedLoopConfig {
            substeps,
            ..ClosedLoopConfig::default()
        };
        cfg.params.sensor.resolution = 1e-15;
        cfg.params.disturbances.current_lag.time_constant = 5e-6;
        simulate(&cfg).1
    };
    let (one, fine) = (run_with(1), run_with(16));
    let dev = one
        .iter()
        .zip(&fine)
        .flat_map(|(a, b)| (0..2).map(move |k| (a.q[k] - b.q[k]).abs()))
        .fold(0.0, f64::max);
    println!("tau_i = 5 us: max |q_1 - q_16| = {dev:.2e} m");
    let encoder_step = stage_model::params::StageParams::default()
        .sensor
        .resolution;
    assert!(dev < 0.01 * encoder_step, "{dev:e}");
}

#[test]
fn interval_compensation_gains_over_hold_under_gain_errors() {
    // the held xi^[k] misses the disturbance the held force meets over the interval; the
    // interval average from the GESO's derivative estimates cuts the tracking error more
    // than 10x once the input gain is wrong (measured 36x-45x for eps in 0.7..1.3)
    for eps in [0.85, 1.15] {
        let rms = |compensation| {
            let mut cfg = ClosedLoopConfig {
                compensation,
                ..ClosedLoopConfig::default()
            };
            cfg.params.mover.input_gain_error = [eps; 3];
            let (s, _) = simulate(&cfg);
            assert_eq!(s.status(), geso::closed_loop::RunStatus::Ok);
            s.y.rms_error
        };
        let (hold, interval) = (rms(Compensation::Hold), rms(Compensation::Interval));
        println!("eps = {eps}: hold {hold:e} m, interval {interval:e} m");
        assert!(
            interval * 10.0 < hold,
            "eps = {eps}: {interval:e} vs {hold:e}"
        );
    }
}

#[test]
fn the_logged_disturbance_is_the_interval_average_the_held_force_meets() {
    let cfg = ClosedLoopConfig {
        duration: Some(0.05),
        ..ClosedLoopConfig::default()
    };
    let (_, samples) = simulate(&cfg);
    let p = &cfg.params.mover;
    let mass = [p.mass, p.mass, p.inertia];
    for w in samples.windows(2) {
        for a in 0..3 {
            let want = (w[1].qd[a] - w[0].qd[a]) / cfg.sample_time - w[0].tau_applied[a] / mass[a];
            assert!(
                (w[0].f[a] - want).abs() <= 1e-9 * want.abs().max(1.0),
                "t = {}: {} vs {want}",
                w[0].t,
                w[0].f[a]
            );
        }
    }
}

#[test]
fn a_slowly_growing_loop_is_reported_unstable_not_as_a_small_error() {
    // eps = 0.6: below the sampled loop's stability limit the error grows by about 1.6x
    // every 0.15 s but stays far from the current limit and from 1 m by the end of the
    // run; eps = 0.62 decays. Neither saturates.
    let status = |eps: f64| {
        let mut cfg = ClosedLoopConfig::default();
        cfg.params.mover.input_gain_error = [eps; 3];
        let (s, _) = simulate(&cfg);
        assert_eq!(s.saturated_samples, 0, "eps = {eps}");
        s.status()
    };
    assert_eq!(status(0.6), geso::closed_loop::RunStatus::Unstable);
    assert_eq!(status(0.62), geso::closed_loop::RunStatus::Ok);
}

#[test]
fn the_interval_compensated_sampled_loop_matches_the_continuous_time_loop() {
    // The continuous-time loop (law (10) and observer (7) evaluated inside every RK4 stage)
    // is a second model of what the sampled loop approximates; with interval compensation
    // the sampled loop tracks like it, within 10 % in RMS error (measured 1.8 %-2.1 % for
    // eps in 0.85..1.15), where the held estimate is 37x worse.
    for eps in [0.85, 1.15] {
        let rms = |observer, timing| {
            let mut cfg = ClosedLoopConfig {
                observer,
                timing,
                ..ClosedLoopConfig::default()
            };
            cfg.params.mover.input_gain_error = [eps; 3];
            let (s, _) = simulate(&cfg);
            assert_eq!(s.status(), geso::closed_loop::RunStatus::Ok, "eps = {eps}");
            s.y.rms_error
        };
        use geso::closed_loop::ControlTiming;
        let sampled = rms(ObserverKind::Discrete, ControlTiming::Sampled);
        let continuous = rms(ObserverKind::Continuous, ControlTiming::Continuous);
        println!("eps = {eps}: sampled (interval) {sampled:e} m, continuous-time {continuous:e} m");
        assert!(
            (sampled / continuous - 1.0).abs() < 0.1,
            "eps = {eps}: {sampled:e} vs {continuous:e}"
        );
    }
}

/// The RMS error of the axis the scenario moves (y for the paper's move, x otherwise).
fn moving_axis_rms(s: &geso::closed_loop::Summary) -> f64 {
    match s.scenario {
        geso::scenario::Scenario::Paper => s.y.rms_error,
        _ => s.x.rms_error,
    }
}

#[test]
fn every_built_in_scenario_has_the_geso_at_least_100x_better_than_pd_ff() {
    // The mover starts at rest at the reference's start and so does the observer, in every
    // scenario (the scan starts at x = -20 mm). Measured: paper 27289x, scan 3731x, circle
    // about 5e5x; before the fix the scan gave 1.03x (the mover and the observer started at
    // 0, 20 mm from the reference).
    use geso::closed_loop::RunStatus;
    use geso::scenario::Scenario;
    for scenario in [Scenario::Paper, Scenario::Scan, Scenario::Circle] {
        let summary = |controller| {
            let cfg = ClosedLoopConfig {
                scenario,
                controller,
                ..ClosedLoopConfig::default()
            };
            run(&cfg, |_| {}).unwrap()
        };
        let geso = summary(ControllerKind::Geso);
        let pdff = summary(ControllerKind::Pdff);
        for s in [&geso, &pdff] {
            assert_eq!(s.status(), RunStatus::Ok, "{scenario:?} {:?}", s.controller);
        }
        let ratio = moving_axis_rms(&pdff) / moving_axis_rms(&geso);
        eprintln!("{scenario:?}: PD+FF / GESO RMS error = {ratio:.0}x");
        assert!(ratio >= 100.0, "{scenario:?}: only {ratio:.2}x");
    }
}

#[test]
fn the_observer_starts_at_the_first_measurement_when_asked() {
    // The scan with the mover 20 mm from the reference's start: an observer started at the
    // reference's start peaks and saturates, one started at the first measurement does not.
    use geso::closed_loop::ObserverStart;
    use geso::scenario::Scenario;
    let run_from = |observer_start, observer| {
        let cfg = ClosedLoopConfig {
            scenario: Scenario::Scan,
            initial_pose: Some([0.0; 3]),
            observer_start,
            observer,
            duration: Some(0.1),
            substeps: default_substeps(observer, true),
            ..ClosedLoopConfig::default()
        };
        simulate(&cfg)
    };
    for observer in [
        ObserverKind::Discrete,
        ObserverKind::GpiPlus,
        ObserverKind::Continuous,
    ] {
        let (from_reference, _) = run_from(ObserverStart::Reference, observer);
        let (from_measurement, samples) = run_from(ObserverStart::Measurement, observer);
        assert!(
            from_reference.saturated_samples > 0,
            "{observer:?}: {from_reference:?}"
        );
        assert_eq!(from_measurement.saturated_samples, 0, "{observer:?}");
        // the first velocity estimate is the one the observer started with plus its first
        // correction, from a zero innovation up to a sensor step
        assert!(
            samples[0].qd_hat[0].abs() < 1e-3,
            "{observer:?}: {:?}",
            samples[0]
        );
    }
}
