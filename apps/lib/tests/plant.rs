//! The plant abstraction: the stage through `run_plant` is the stage through `run`; the
//! single axis against closed-form solutions; the loop around a user's axis.

use geso::closed_loop::{run, ClosedLoopConfig, ObserverStart, RunStatus, Sample};
use geso::control::{ControllerKind, LawGains};
use geso::observers::ObserverKind;
use geso::plant::single_axis::{PlantFileError, SingleAxis};
use geso::plant::Plant;
use geso::sampled_loop::run_plant;
use geso::scenario::Scenario;
use stage_model::stage::Stage;
use stage_model::trajectory::PointToPoint;

#[test]
fn the_stage_through_run_plant_is_the_stage_through_run_bit_for_bit() {
    for (scenario, observer) in [
        (Scenario::Paper, ObserverKind::Discrete),
        (Scenario::Scan, ObserverKind::GpiPlus),
    ] {
        let cfg = ClosedLoopConfig {
            scenario,
            observer,
            duration: Some(0.3),
            ..ClosedLoopConfig::default()
        };
        let mut a: Vec<Sample> = Vec::new();
        let summary = run(&cfg, |s| a.push(s.clone())).unwrap();
        let mut b: Vec<Sample> = Vec::new();
        let mut stage = Stage::new(cfg.params.clone()).unwrap();
        let (traj, _) = scenario.trajectory();
        let plant = run_plant(&mut stage, traj.as_ref(), &cfg, |s| b.push(s.clone())).unwrap();
        assert_eq!(a, b, "{scenario:?}");
        assert_eq!(plant.axes[0].summary, summary.x);
        assert_eq!(plant.axes[2].summary, summary.phi);
        assert_eq!(plant.axes[1].name, "y");
    }
}

fn axis(text: &str) -> SingleAxis {
    SingleAxis::from_toml(text).unwrap()
}

#[test]
fn the_single_axis_follows_the_closed_forms() {
    // M q'' + D q' = F from rest: q = (F/D) (t - (M/D) (1 - e^(-D t / M)))
    let (m, d, f) = (2.0, 3.0, 5.0);
    let mut p = axis("mass = 2.0\ndamping = 3.0\nforce_limit = 10.0");
    p.command([f, 0.0, 0.0], [0.0; 3]).unwrap();
    for _ in 0..1000 {
        p.advance(1e-3, p.default_substeps(1e-3));
    }
    let t: f64 = 1.0;
    let want = f / d * (t - m / d * (1.0 - (-d * t / m).exp()));
    assert!(
        (p.position()[0] - want).abs() < 1e-13,
        "{} vs {want}",
        p.position()[0]
    );
    // no damping, a sinusoid in time A sin(w t): q = A / (M w^2) (w t - sin w t)
    let mut p = axis(
        "mass = 2.0\nforce_limit = 10.0\n[[disturbance.sinusoid]]\namplitude = 0.7\nfrequency = 3.0",
    );
    for _ in 0..1000 {
        p.advance(1e-3, 1);
    }
    let w = std::f64::consts::TAU * 3.0;
    let want = 0.7 / (2.0 * w * w) * (w * t - (w * t).sin());
    // RK4 at h = 1 ms on w = 18.8 rad/s: (w h)^4 / 120 relative per unit time
    assert!(
        (p.position()[0] - want).abs() < 1e-10 * want.abs(),
        "{} vs {want}",
        p.position()[0]
    );
    // saturation: the command is clipped and reported
    let a = p.command([25.0, 0.0, 0.0], [0.0; 3]).unwrap();
    assert_eq!(a.force[0], 10.0);
    assert!(a.saturated);
}

#[test]
fn coulomb_friction_and_ripple_converge_with_the_substeps() {
    // no closed form: the default substeps against 16 times as many (RK4's 4th order: the
    // difference falls 16^4-fold, so it is the default's error)
    let text = "mass = 0.5\ndamping = 1.0\nforce_limit = 20.0\n\
        [disturbance]\ncoulomb = 2.0\ncoulomb_velocity = 1e-3\n\
        [[disturbance.ripple]]\namplitude = 0.5\nperiod = 0.004\n";
    let run_with = |factor: u32| {
        let mut p = axis(text);
        let n = p.default_substeps(1e-4) * factor;
        for k in 0..5000 {
            let f = 3.0 * (k as f64 * 1e-3).sin();
            p.command([f, 0.0, 0.0], [0.0; 3]).unwrap();
            p.advance(1e-4, n);
        }
        (p.position()[0], p.default_substeps(1e-4))
    };
    let ((coarse, n), (fine, _)) = (run_with(1), run_with(16));
    // stiffest rate (1 + 2 / 1e-3 + 2 pi 0.5 / 0.004) / 0.5 = 5572 1/s: 1 substep per 100 us
    assert_eq!(n, 1);
    assert!((coarse - fine).abs() < 1e-9, "{coarse} vs {fine}");
}

#[test]
fn the_loop_around_a_users_axis_rejects_its_disturbances() {
    // a 2 kg axis with damping, a constant load, Coulomb friction, a 5 Hz vibration and a
    // 20 mm ripple, a 10 % mass error, a 30 mm move in 0.3 s
    let text = "name = \"z\"\nmass = 2.0\nnominal_mass = 2.2\ndamping = 5.0\nforce_limit = 50.0\n\
        [sensor]\nresolution = 1e-8\n\
        [disturbance]\nconstant = 0.5\ncoulomb = 0.3\n\
        [[disturbance.sinusoid]]\namplitude = 0.2\nfrequency = 5.0\n\
        [[disturbance.ripple]]\namplitude = 0.1\nperiod = 0.02\n";
    let mv = PointToPoint {
        from: [0.0; 3],
        to: [0.03, 0.0, 0.0],
        start: 0.1,
        duration: 0.3,
    };
    let summary = |controller| {
        let cfg = ClosedLoopConfig {
            controller,
            duration: Some(0.8),
            law: LawGains::bandwidth(20.0, 1.0),
            ..ClosedLoopConfig::default()
        };
        let mut p = axis(text);
        run_plant(&mut p, &mv, &cfg, |_| {}).unwrap()
    };
    let (geso, pdff) = (summary(ControllerKind::Geso), summary(ControllerKind::Pdff));
    assert_eq!(geso.axes[0].name, "z");
    for s in [&geso, &pdff] {
        assert_eq!(s.status(), RunStatus::Ok, "{s:?}");
    }
    let ratio = pdff.axes[0].summary.rms_error / geso.axes[0].summary.rms_error;
    eprintln!(
        "user axis: GESO {:.3e}, PD+FF {:.3e}: {ratio:.0}x",
        geso.axes[0].summary.rms_error, pdff.axes[0].summary.rms_error
    );
    assert!(ratio >= 100.0, "{ratio}");
    // the estimate of the lumped disturbance f = q'' - u / M_nominal
    assert!(
        geso.axes[0].summary.max_disturbance_error < 0.05,
        "{geso:?}"
    );
}

#[test]
fn a_users_axis_starts_anywhere_with_the_observer_at_the_first_measurement() {
    let text = "mass = 1.0\nforce_limit = 100.0\n[disturbance]\nconstant = 1.0";
    let mv = PointToPoint {
        from: [0.0; 3],
        to: [0.01, 0.0, 0.0],
        start: 0.1,
        duration: 0.2,
    };
    let peak = |observer_start| {
        let cfg = ClosedLoopConfig {
            duration: Some(0.5),
            initial_pose: Some([0.02, 0.0, 0.0]),
            observer_start,
            ..ClosedLoopConfig::default()
        };
        let mut p = axis(text);
        run_plant(&mut p, &mv, &cfg, |_| {}).unwrap()
    };
    let (reference, measurement) = (
        peak(ObserverStart::Reference),
        peak(ObserverStart::Measurement),
    );
    // 20 mm from the observer's start: the GESO's peaking drives the 100 N actuator to its
    // limit, and the axis leaves 1 m/s
    assert_ne!(reference.status(), RunStatus::Ok, "{reference:?}");
    assert_eq!(reference.axes[0].summary.peak_force, 100.0);
    // from the first measurement the only transient is the PD pulling 20 mm back
    assert!(
        measurement.axes[0].summary.peak_force < reference.axes[0].summary.peak_force,
        "{measurement:?}"
    );
    assert_eq!(measurement.status(), RunStatus::Ok, "{measurement:?}");
}

#[test]
fn bad_plant_files_name_the_key_and_the_rule() {
    let err = |t: &str| SingleAxis::from_toml(t).unwrap_err().to_string();
    assert_eq!(
        err("mass = 0.0\nforce_limit = 1.0"),
        "mass = 0: must be in [1e-6, 1e6] kg"
    );
    assert_eq!(
        err("mass = 1.0\nforce_limit = 1.0\n[[disturbance.ripple]]\namplitude = 1.0\nperiod = 0.0"),
        "disturbance.ripple[0].period = 0: must be in [1e-6, 10] m"
    );
    assert!(err("mass = 1.0\nforce_limit = 1.0\nmas = 2.0").contains("unknown field `mas`"));
    assert!(err("mass = 1.0").contains("missing field `force_limit`"));
    assert!(matches!(
        SingleAxis::from_toml("mass = 1.0\nforce_limit = 1.0\nname = \"a b\""),
        Err(PlantFileError::Range { .. })
    ));
}
