//! Identification on closed-loop data the sampled loop records on a user's axis whose true
//! values the fit is not given: the estimates against them, their intervals' coverage over
//! noise seeds, and bad data refused.

use geso::closed_loop::ClosedLoopConfig;
use geso::control::{ControllerKind, LawGains};
use geso::identify::experiment::{self, Limits};
use geso::identify::record::{Record, SATURATION_MARGIN};
use geso::identify::{identify, Identification, IdentifyError, Options};
use geso::plant::single_axis::{AxisParams, SingleAxis};
use geso::plant::Plant;
use geso::sampled_loop::run_plant;

/// A linear-motor axis: the controller assumes 2.3 kg (the truth 2.5 kg), a current-loop lag
/// of one sample time, a one-sample sensor delay, 5 nm of noise on a 1 nm encoder, a cable
/// pull, friction and cogging.
const AXIS: &str = "name = \"x\"\nmass = 2.5\nnominal_mass = 2.3\ndamping = 10.0\nforce_limit = 80.0\nlag = 1e-4\n[sensor]\nresolution = 1e-9\nnoise = 5e-9\ndelay = true\n[disturbance]\nconstant = 0.3\ncoulomb = 0.2\n[[disturbance.ripple]]\namplitude = 0.3\nperiod = 0.008\n";

const T: f64 = 1e-4;

fn truth() -> AxisParams {
    toml::from_str(AXIS).unwrap()
}

/// The experiment of `geso identify --design-experiment` for the axis, `duration` s long.
fn reference(duration: f64) -> stage_model::tabulated::Tabulated {
    let limits = Limits {
        mass: 2.3,
        force_limit: 80.0,
        travel: 0.1,
        speed: 0.5,
        sample_time: T,
        noise: 5e-9,
        resolution: 1e-9,
        duration: Some(duration),
    };
    let exp = experiment::design(&limits).unwrap();
    geso::trajectory_file::parse(exp.to_csv("x").as_bytes(), &["x".to_string()]).unwrap()
}

/// The record of a closed-loop run: time, the applied command, the measurement, the reference.
fn record(
    reference: &stage_model::tabulated::Tabulated,
    controller: ControllerKind,
    seed: u64,
) -> Record {
    record_of(truth(), reference, controller, seed)
}

/// [`record`] of the axis `params`.
fn record_of(
    mut params: AxisParams,
    reference: &stage_model::tabulated::Tabulated,
    controller: ControllerKind,
    seed: u64,
) -> Record {
    params.sensor.seed = seed;
    let (record, flags) = saturating_record(params, reference, controller);
    assert!(flags.iter().all(|&f| f == 0.0));
    record
}

/// The record of a closed-loop run and its samples' saturation flags (1: saturated).
fn saturating_record(
    params: AxisParams,
    reference: &stage_model::tabulated::Tabulated,
    controller: ControllerKind,
) -> (Record, Vec<f64>) {
    let mut plant = SingleAxis::new(params).unwrap();
    let cfg = ClosedLoopConfig {
        controller,
        law: LawGains::paper(),
        substeps: plant.default_substeps(T),
        sample_time: T,
        settle: 0.0,
        ..ClosedLoopConfig::default()
    };
    let (mut t, mut u, mut y, mut r, mut sat) = (vec![], vec![], vec![], vec![], vec![]);
    let summary = run_plant(&mut plant, reference, &cfg, |s| {
        t.push(s.t);
        u.push(s.tau_applied[0]);
        y.push(s.y[0]);
        r.push(s.q_ref[0]);
        sat.push(if s.saturated { 1.0 } else { 0.0 });
    })
    .unwrap();
    assert_eq!(
        summary.saturated_samples,
        sat.iter().filter(|&&f| f != 0.0).count()
    );
    (Record::new(&t, u, y, Some(r)).unwrap(), sat)
}

/// A designed experiment that saturates a few samples (the axis's force limit below the
/// experiment's peak force): those rows are left out, the rest gives the axis back.
#[test]
fn saturated_samples_are_left_out_not_refused() {
    let r = reference(4.0);
    let mut params = truth();
    params.sensor.seed = 11;
    let free = record(&r, ControllerKind::Geso, 11);
    let peak = free.u.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    params.force_limit = 0.9 * peak;
    let (rec, flags) = saturating_record(params, &r, ControllerKind::Geso);
    let marked = flags.iter().filter(|&&f| f != 0.0).count();
    assert!((3..2000).contains(&marked), "{marked} saturated samples");
    let rec = rec.with_saturated(&flags, "saturated").unwrap();
    assert_eq!(rec.saturated_count(), marked);
    let id = identify(&rec, &options()).unwrap();
    let left_out = id.fit.used.iter().filter(|&&u| !u).count();
    assert!(left_out >= marked, "{left_out} rows left out");
    assert_eq!(id.saturated, marked);
    let table = id.table();
    assert!(
        table.contains(&format!("({left_out} rows,")) && table.contains("saturated or clipped"),
        "{table}"
    );
    println!("{marked} saturated samples, {left_out} rows left out\n{table}");
    check(&id, &rec, "saturated");
}

fn options() -> Options {
    Options {
        ripple: Some((0.008, 1)),
        ..Options::default()
    }
}

/// Every true value the model holds, against its estimate and interval.
fn check(id: &Identification, rec: &Record, label: &str) {
    let p = truth();
    let est = |n: &str| id.estimate(n).unwrap().clone();
    let cases = [
        ("mass", est("mass"), p.mass, 0.01),
        ("damping", est("damping"), p.damping, 0.1),
        ("lag", id.fit.lag.clone(), p.lag, 0.1),
        ("coulomb", est("coulomb"), p.disturbance.coulomb, 0.2),
        ("constant", est("constant"), p.disturbance.constant, 0.2),
        ("ripple", id.ripple[0].amplitude.clone(), 0.3, 0.1),
        ("noise", id.sensor.noise.clone(), p.sensor.noise, 0.1),
    ];
    for (name, e, truth, rel) in cases {
        assert!(
            (e.value - truth).abs() <= rel * truth,
            "{label}: {name} {e:?}, the truth {truth}"
        );
        assert!(e.holds(truth), "{label}: {name} {e:?} misses {truth}");
    }
    // the record's frequency response (the indirect method through the reference) against
    // the identified model's, at the excited lines below 500 Hz: the median ratio within 5 %
    let mut ratios: Vec<f64> = id
        .picture(rec)
        .response
        .iter()
        .filter(|p| p[0] < 500.0)
        .map(|p| (p[1] / p[3] - 1.0).abs())
        .collect();
    assert!(ratios.len() >= 5, "{label}: {} lines", ratios.len());
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    assert!(
        median < 0.05,
        "{label}: the response's median misfit {median}"
    );
    // nothing missed, and the unseen part predicted as well as the seen one
    assert!(id.misfit().is_empty(), "{label}: {}", id.table());
    let (held, seen) = id.fit.holdout.unwrap();
    assert!(
        held > 95.0 && (held - seen).abs() < 1.0,
        "{label}: {held} {seen}"
    );
    assert_eq!(id.fit.delay, 1, "{label}");
    assert_eq!(id.fit.consistent_delays, [1], "{label}: the delay decided");
    assert_eq!(id.sensor.resolution, Some(1e-9), "{label}");
    assert!(
        id.fit.j.2 > 0.001,
        "{label}: the model test rejects: {:?}",
        id.fit.j
    );
}

#[test]
fn closed_loop_data_under_both_controllers_give_the_axis_back() {
    let r = reference(4.0);
    for controller in [ControllerKind::Geso, ControllerKind::Pdff] {
        let rec = record(&r, controller, 11);
        let id = identify(&rec, &options()).unwrap();
        check(&id, &rec, &format!("{controller:?}"));
        let plant = id.to_plant("x", Some(80.0)).unwrap();
        assert_eq!(plant.sensor.delay, 1);
        let text = toml::to_string(&plant).unwrap();
        let back = SingleAxis::from_toml(&text).unwrap();
        assert_eq!(back.params(), &plant, "the written plant file reads back");
        let iv = plant.identified.unwrap();
        assert!(iv.mass[0] < 2.5 && 2.5 < iv.mass[1]);
    }
}

/// A sensor three samples late (a fieldbus between encoder and controller): found exactly,
/// written to the plant file as `delay = 3`, which reads back and simulates it.
#[test]
fn a_delay_of_several_samples_is_found_and_written() {
    let r = reference(2.0);
    let mut params = truth();
    params.sensor.delay = 3;
    let id = identify(&record_of(params, &r, ControllerKind::Geso, 5), &options()).unwrap();
    assert_eq!(id.fit.delay, 3, "{:?}", id.fit.delay_j);
    let plant = id.to_plant("x", Some(80.0)).unwrap();
    assert_eq!(plant.sensor.delay, 3);
    let text = toml::to_string(&plant).unwrap();
    assert!(text.contains("delay = 3"), "{text}");
    assert_eq!(SingleAxis::from_toml(&text).unwrap().params(), &plant);
    assert!(
        id.estimate("mass").unwrap().holds(2.5),
        "{:?}",
        id.estimate("mass")
    );
}

/// A current-loop lag of 25 samples (2.5 ms at 10 kHz), beyond the first lag grid's top: the
/// grid grows to find it and its interval is not capped; the delay stays decided.
#[test]
fn a_lag_beyond_the_first_grid_is_estimated_not_capped() {
    let r = reference(2.0);
    let mut params = truth();
    params.lag = 2.5e-3;
    // under PD+FF (the GESO's 300 rad/s observer does not keep this lag stable)
    let id = identify(&record_of(params, &r, ControllerKind::Pdff, 3), &options()).unwrap();
    let lag = &id.fit.lag;
    println!(
        "lag {lag:?}, delay {} of {:?}",
        id.fit.delay, id.fit.consistent_delays
    );
    assert!(
        lag.holds(2.5e-3) && (lag.value - 2.5e-3).abs() < 2.5e-4,
        "{lag:?}"
    );
    assert!(lag.high > 20.0 * T, "{lag:?}");
    assert_eq!(id.fit.consistent_delays, [1]);
    assert!(
        id.estimate("mass").unwrap().holds(2.5),
        "{:?}",
        id.estimate("mass")
    );
}

/// A lag beyond the longest the fit represents (0.1 s here, 1000 samples of 0.1 ms) is
/// refused naming that limit, not capped at it: a 2 kg axis in open loop whose force
/// follows the command with a 0.5 s lag, excited by three tones.
#[test]
fn a_lag_beyond_the_longest_is_refused_naming_the_limit() {
    let (m, t, tau) = (2.0, 1e-4, 0.5);
    let (mut q, mut v, mut f) = (0.0f64, 0.0f64, 0.0f64);
    let (mut ts, mut us, mut ys) = (vec![], vec![], vec![]);
    for k in 0..20000 {
        let tk = k as f64 * t;
        let u: f64 = [(3.0, 0.0, 1.0), (17.0, 1.0, 0.5), (41.0, 2.0, 0.3)]
            .iter()
            .map(|(fr, p, a)| a * (std::f64::consts::TAU * fr * tk + p).sin())
            .sum();
        ts.push(tk);
        us.push(u);
        ys.push(q);
        for _ in 0..20 {
            let h = t / 20.0;
            f += h * (u - f) / tau;
            let a = f / m;
            q += h * v + 0.5 * h * h * a;
            v += h * a;
        }
    }
    let rec = Record::new(&ts, us, ys, None).unwrap();
    let options = Options {
        coulomb_velocity: None,
        ..Options::default()
    };
    let e = identify(&rec, &options).unwrap_err();
    assert!(matches!(e, IdentifyError::NotIdentifiable(_)), "{e}");
    assert!(
        e.to_string()
            .contains("reaches 0.1 s (1000 samples), the longest the fit represents"),
        "{e}"
    );
}

/// A motor whose gain varies by 1 % over the 8 mm pitch (`disturbance.gain_ripple`): the fit
/// with `gain_harmonics` finds its amplitude and phase, and the plant file it writes holds
/// the term, which reads back.
#[test]
fn a_gain_ripple_is_found_and_written() {
    use geso::plant::single_axis::Ripple;
    let r = reference(2.0);
    let mut params = truth();
    params.disturbance.gain_ripple = vec![Ripple {
        amplitude: 0.01,
        period: 0.008,
        phase: 0.4,
    }];
    let options = Options {
        gain_harmonics: 1,
        ..options()
    };
    let id = identify(&record_of(params, &r, ControllerKind::Geso, 7), &options).unwrap();
    let g = &id.gain_ripple[0];
    eprintln!("gain ripple {g:?}, mass {:?}", id.estimate("mass"));
    assert!(g.amplitude.holds(0.01), "{g:?}");
    // the phase's sd is the amplitude's sd over the amplitude (the sine and cosine
    // coefficients' sds are about equal): within 3 of them (measured: 0.33 against 0.4,
    // 0.9 sd)
    let sd = (g.amplitude.high - g.amplitude.low) / (2.0 * 1.96) / g.amplitude.value;
    assert!((g.phase - 0.4).abs() < 3.0 * sd, "{g:?}, phase sd {sd}");
    assert!(id.estimate("mass").unwrap().holds(2.5));
    let plant = id.to_plant("x", Some(80.0)).unwrap();
    assert_eq!(plant.disturbance.gain_ripple.len(), 1);
    assert_eq!(
        plant.disturbance.gain_ripple[0].amplitude,
        g.amplitude.value
    );
    let text = toml::to_string(&plant).unwrap();
    assert!(text.contains("[[disturbance.gain_ripple]]"), "{text}");
    assert_eq!(SingleAxis::from_toml(&text).unwrap().params(), &plant);
}

/// The fast Monte Carlo: 12 noise seeds, the 95 % intervals of mass, damping and lag must
/// hold the truth in at least 9 (a binomial(12, 0.95) falls below 10 with probability
/// 0.02, below 9 with 0.002); the 100-seed version is `coverage_over_100_seeds`.
#[test]
fn the_intervals_hold_the_truth_over_seeds() {
    let r = reference(2.0);
    let (covered, runs) = coverage(&r, 1..13);
    for (name, c) in covered {
        assert!(c >= 9, "{name}: {c} of {runs}");
    }
}

fn coverage(
    r: &stage_model::tabulated::Tabulated,
    seeds: std::ops::Range<u64>,
) -> (Vec<(&'static str, usize)>, usize) {
    let p = truth();
    let mut hits = [0usize; 4];
    let runs = seeds.end - seeds.start;
    for seed in seeds {
        let id = identify(&record(r, ControllerKind::Geso, seed), &options()).unwrap();
        let values = [
            id.estimate("mass").unwrap().holds(p.mass),
            id.estimate("damping").unwrap().holds(p.damping),
            id.fit.lag.holds(p.lag),
            id.fit.delay == 1 && id.fit.consistent_delays == [1],
        ];
        for (h, v) in hits.iter_mut().zip(values) {
            *h += v as usize;
        }
    }
    let names = ["mass", "damping", "lag", "delay decided and exact"];
    (names.into_iter().zip(hits).collect(), runs as usize)
}

/// The Monte Carlo of the guide's table: `cargo test --release -p geso-lib --test identify
/// -- --ignored --nocapture`.
#[test]
#[ignore = "100 closed-loop runs of 4 s: about two minutes in release"]
fn coverage_over_100_seeds() {
    let r = reference(4.0);
    let (covered, runs) = coverage(&r, 1..101);
    for (name, c) in &covered {
        println!("{name}: the 95 % interval holds the truth in {c} of {runs} runs");
    }
    // measured: mass 92, damping 99, lag 95, the delay exact in 100 (the damping's 100 of
    // 100 with Parzen's kernel alone: the flat-top sandwich took out its 1.25x)
    for (name, c) in covered {
        if name == "delay decided and exact" {
            assert_eq!(c, runs, "{name}");
        } else {
            assert!((90..=99).contains(&c), "{name}: {c} of {runs}");
        }
    }
}

fn times(n: usize) -> Vec<f64> {
    (0..n).map(|k| k as f64 * T).collect()
}

fn wave(n: usize) -> Vec<f64> {
    (0..n).map(|k| (k as f64 * 0.01).sin()).collect()
}

#[test]
fn bad_data_is_refused_with_the_reason() {
    let n = 2000;
    let err = |t: &[f64], u: Vec<f64>, y: Vec<f64>| Record::new(t, u, y, None).unwrap_err();
    // too short
    let e = err(&times(500), wave(500), wave(500));
    assert_eq!(
        e,
        IdentifyError::TooShort {
            samples: 500,
            min: 1000
        }
    );
    // a constant input
    let e = err(&times(n), vec![1.5; n], wave(n));
    assert!(matches!(e, IdentifyError::NoExcitation(_)), "{e}");
    assert!(e.to_string().contains("the input is constant (1.5)"), "{e}");
    // time going back
    let mut t = times(n);
    t[700] = t[698];
    let e = err(&t, wave(n), wave(n));
    assert!(
        matches!(e, IdentifyError::TimeNotIncreasing { row: 702, .. }),
        "{e}"
    );
    // a gap
    let mut t = times(n);
    t.iter_mut().skip(900).for_each(|x| *x += 5.0 * T);
    let e = err(&t, wave(n), wave(n));
    assert!(matches!(e, IdentifyError::Unequal { row: 902, .. }), "{e}");
    // a clipped input: five or more samples at the extreme are left out, the rest kept
    let mut u = wave(n);
    let top = u.iter().cloned().fold(f64::MIN, f64::max);
    (300..306).for_each(|k| u[k] = top);
    let rec = Record::new(&times(n), u.clone(), wave(n), None).unwrap();
    assert_eq!(rec.saturated_count(), 6);
    let excluded: Vec<usize> = (0..n).filter(|&k| rec.excluded()[k]).collect();
    assert_eq!(excluded, (300..306 + SATURATION_MARGIN).collect::<Vec<_>>());
    // four are not a clip
    let mut u4 = wave(n);
    (300..304).for_each(|k| u4[k] = top);
    assert_eq!(
        Record::new(&times(n), u4, wave(n), None)
            .unwrap()
            .saturated_count(),
        0
    );
    // refused when too few samples remain
    (200..1500).for_each(|k| u[k] = top);
    let e = err(&times(n), u, wave(n));
    assert!(
        matches!(e, IdentifyError::Saturated { row: 202, .. }),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("1300 of 2000 samples are saturated or clipped"),
        "{e}"
    );
    // a sensor stuck while the input sweeps
    let mut y = wave(n);
    (100..900).for_each(|k| y[k] = 0.25);
    let e = err(&times(n), wave(n), y);
    assert!(matches!(e, IdentifyError::Stuck(_)), "{e}");
    // a sensor stuck everywhere
    let e = err(&times(n), wave(n), vec![0.0; n]);
    assert!(
        e.to_string().contains("the position is 0 in every sample"),
        "{e}"
    );
    // a non-finite value
    let mut y = wave(n);
    y[5] = f64::NAN;
    let e = err(&times(n), wave(n), y);
    assert!(matches!(e, IdentifyError::NotANumber { row: 7, .. }), "{e}");
}

#[test]
fn a_csv_names_its_columns_or_is_a_trace() {
    let mut csv = String::from("t,tau_applied_x,y_x,q_ref_x,saturated\n");
    for k in 0..1200 {
        let s = (k as f64 * 0.01).sin();
        csv.push_str(&format!(
            "{},{},{},{},0\n",
            k as f64 * T,
            s,
            1e-3 * s,
            1e-3 * s
        ));
    }
    let rec = Record::from_csv(&csv, None).unwrap();
    assert_eq!(rec.len(), 1200);
    assert!(rec.r.is_some());
    assert!((rec.sample_time - T).abs() < 1e-15);
    let wrong = geso::identify::record::Columns::parse("t,force,y_x").unwrap();
    let e = Record::from_csv(&csv, Some(&wrong)).unwrap_err();
    assert!(e.to_string().starts_with("no column \"force\""), "{e}");
    assert_eq!(rec.axis.as_deref(), Some("x"));
    // samples marked saturated are left out, refused only when too few remain
    let saturated = csv.replacen(",0\n", ",1\n", 3);
    let rec = Record::from_csv(&saturated, None).unwrap();
    assert_eq!(rec.saturated_count(), 3);
    let all = csv.replacen(",0\n", ",1\n", 300);
    let e = Record::from_csv(&all, None).unwrap_err();
    assert!(matches!(e, IdentifyError::Saturated { row: 2, .. }), "{e}");
    assert!(
        e.to_string()
            .contains("column \"saturated\" marks them saturated"),
        "{e}"
    );
}

/// With an exact sensor (no noise, a 1e-12 m grid) only the model's own approximations (the
/// two-sample equation, RK4 in the simulator) are left: measured, the mass 7.5e-5 and the
/// lag 1.1e-3 of their values off; the model test sees them (J rejects at this precision).
#[test]
fn an_exact_sensor_leaves_the_discretization_floor() {
    let r = reference(2.0);
    let text = AXIS
        .replace("noise = 5e-9", "noise = 0.0")
        .replace("resolution = 1e-9", "resolution = 1e-12");
    let params: AxisParams = toml::from_str(&text).unwrap();
    let axis = SingleAxis::new(params.clone()).unwrap();
    let cfg = ClosedLoopConfig {
        law: LawGains::paper(),
        substeps: axis.default_substeps(T),
        sample_time: T,
        settle: 0.0,
        ..ClosedLoopConfig::default()
    };
    let (mut t, mut u, mut y, mut rr) = (vec![], vec![], vec![], vec![]);
    let mut plant = axis.clone();
    run_plant(&mut plant, &r, &cfg, |s| {
        t.push(s.t);
        u.push(s.tau_applied[0]);
        y.push(s.y[0]);
        rr.push(s.q_ref[0]);
    })
    .unwrap();
    let id = identify(&Record::new(&t, u, y, Some(rr)).unwrap(), &options()).unwrap();
    let rel = |v: f64, truth: f64| ((v - truth) / truth).abs();
    assert!(
        rel(id.value("mass"), params.mass) < 2e-4,
        "{:?}",
        id.estimate("mass")
    );
    assert!(
        rel(id.value("damping"), params.damping) < 1e-3,
        "{:?}",
        id.estimate("damping")
    );
    assert!(rel(id.fit.lag.value, params.lag) < 1e-2, "{:?}", id.fit.lag);
    assert_eq!(id.fit.delay, 1);
}

/// A plant file that is exactly the fitted model (a 2-sample delay, a spring, a 1 % gain
/// ripple besides the friction and the cogging): how often J and the residual's tests
/// reject it over 20 noise seeds.
#[test]
#[ignore = "20 closed-loop runs of 4 s: about a minute in release"]
fn the_true_model_with_a_spring_and_a_gain_ripple_over_20_seeds() {
    use geso::plant::single_axis::Ripple;
    let r = reference(4.0);
    let mut params = truth();
    params.sensor.delay = 2;
    params.disturbance.stiffness = 50.0;
    params.disturbance.gain_ripple = vec![Ripple {
        amplitude: 0.01,
        period: 0.008,
        phase: 0.4,
    }];
    let options = Options {
        gain_harmonics: 1,
        ..options()
    };
    let (mut j_low, mut rejected) = (0, 0);
    for seed in 0..20 {
        let id = identify(
            &record_of(params.clone(), &r, ControllerKind::Geso, seed),
            &options,
        )
        .unwrap();
        println!(
            "seed {seed}: J p {:.4}, delay {} {:?}, misfit {:?}",
            id.fit.j.2,
            id.fit.delay,
            id.fit.consistent_delays,
            id.misfit()
        );
        j_low += usize::from(id.fit.j.2 < 0.01);
        rejected += usize::from(!id.misfit().is_empty());
    }
    println!("J p < 0.01 in {j_low} of 20; rejected in {rejected} of 20");
    assert!(rejected <= 2, "{rejected}");
}
