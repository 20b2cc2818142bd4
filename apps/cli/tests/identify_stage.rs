//! `geso identify` on data `geso simulate` records on the realistic stage (the y axis of the
//! 3-DOF Lorentz-force stage: force ripple, commutation, cogging, current lag, PWM ripple,
//! a hose, a slope, quantization, noise and a one-sample delay), closed loop under the GESO
//! and under PD+FF, against the truth of the stage file.
//!
//! The truth: lag `current_lag.time_constant`, the delay; the mass `M / g` and the damping
//! `D / g`, `D = mover.damping[1] + eddy_current.damping`. The identification sees the axis
//! through its command, so every coefficient in newtons comes out over `g`, the stage's
//! thrust per commanded force averaged over the magnet period: the motors' gain varies over
//! the period (the phase-b mismatch's 2nd harmonic, the field's 4th: +-0.5 %), which the fit
//! models (`--gain-harmonics 4`), and its average is `g` (the phase-b mismatch adds 0.5 %,
//! the commutation offset takes 0.06 %). `g` is computed here by a second method: the stage
//! model's motor force in steady state (the currents at their references) over the period.

mod common;

use common::{dir as temp, geso};
use stage_model::params::StageParams;
use stage_model::stage::Stage;
use std::path::{Path, PathBuf};

/// The stage file: the built-in stage with its disturbances, the PWM ripple on, 2 nm of
/// sensor noise from `seed` on the 2.44 nm encoder, one sample of delay.
fn stage_file(seed: u64) -> String {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../stage-model/params/default.toml"),
    )
    .unwrap();
    let mut out = String::new();
    let mut section = String::new();
    for line in text.lines() {
        if line.starts_with('[') {
            section = line
                .split(']')
                .next()
                .unwrap()
                .trim_start_matches('[')
                .into();
        }
        let key = line.split('=').next().unwrap().trim();
        let line = match (section.as_str(), key) {
            ("disturbances.pwm_ripple", "enabled") => "enabled = true".to_string(),
            ("sensor", "noise") => "noise = 2e-9".to_string(),
            ("sensor", "delay") => "delay = true".to_string(),
            ("sensor", "seed") => format!("seed = {seed}"),
            _ => line.to_string(),
        };
        out.push_str(&line);
        out.push('\n');
    }
    out
}

/// `g`: the stage's thrust along y per commanded force, in steady state (the currents at
/// their references, the amplifiers' own offset force taken out), averaged over one magnet
/// period of y (256 poses): the gain that the identification's constant term stands for once
/// its ripple over the period is modelled (`--gain-harmonics`).
fn thrust_gain(stage: &str) -> f64 {
    let params = StageParams::from_toml_str(stage).unwrap();
    let period = params.motors.magnet_period;
    let mut s = Stage::new(params).unwrap();
    let n = 256;
    let tau = [0.0, 10.0, 0.0];
    let mut sum = 0.0;
    for k in 0..n {
        let pose = [0.0, period * k as f64 / n as f64, 0.0];
        s.set_motion(pose, [0.0; 3]);
        s.refresh_angle_base();
        let a = s.command(tau, pose).unwrap();
        let mut x = *s.state();
        for m in 0..8 {
            x[6 + m] = 0.0;
        }
        let offset = s.forces(0.0, &x).motors[1];
        for m in 0..8 {
            x[6 + m] = a.currents[m / 2][m % 2];
        }
        sum += (s.forces(0.0, &x).motors[1] - offset) / tau[1];
    }
    sum / n as f64
}

/// One identification: the experiment on the stage's y axis under `controller`, the
/// identified plant file, and `g`.
struct Run {
    plant: toml::Value,
    gain: f64,
    report: String,
}

fn experiment(dir: &Path) -> PathBuf {
    let exp = dir.join("exp.csv");
    if !exp.exists() {
        let (code, _, err) = geso(&[
            "identify",
            "--design-experiment",
            "--mass",
            "8",
            "--force-limit",
            "100",
            "--travel",
            "0.04",
            "--speed",
            "0.2",
            "--name",
            "y",
            "--duration",
            "6",
            "-o",
            exp.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    exp
}

fn run(dir: &Path, seed: u64, controller: &str) -> Run {
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let stage = stage_file(seed);
    std::fs::write(dir.join("stage.toml"), &stage).unwrap();
    let exp = experiment(dir);
    let (code, _, err) = geso(&[
        "simulate",
        "--config",
        &p("stage.toml"),
        "--trajectory",
        exp.to_str().unwrap(),
        "--controller",
        controller,
        "--out",
        &p("run"),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, report, err) = geso(&[
        "identify",
        "--data",
        &p("run/trace.csv"),
        "--axis",
        "y",
        "--ripple-period",
        "0.032",
        "--harmonics",
        "2",
        "--gain-harmonics",
        "4",
        "--force-limit",
        "100",
        "-o",
        &p("plant.toml"),
    ]);
    assert_eq!(code, 0, "{err}");
    let plant: toml::Value =
        toml::from_str(&std::fs::read_to_string(dir.join("plant.toml")).unwrap()).unwrap();
    let gain = thrust_gain(&stage);
    Run {
        plant,
        gain,
        report,
    }
}

/// The truth of the default stage's y axis: mass, damping (mover + eddy currents), lag (the
/// first two in newtons per unit of motion: the identification finds them over `g`).
const MASS: f64 = 8.0;
const DAMPING: f64 = 2.0 + 0.5;
const LAG: f64 = 50e-6;

fn interval(v: &toml::Value, key: &str) -> [f64; 2] {
    let a = v["identified"][key].as_array().unwrap();
    [a[0].as_float().unwrap(), a[1].as_float().unwrap()]
}

/// Whether each truth (mass `M / g`, damping `D / g`, lag) lies inside its interval.
fn covered(r: &Run) -> [bool; 3] {
    let inside = |key: &str, truth: f64| {
        let [lo, hi] = interval(&r.plant, key);
        lo <= truth && truth <= hi
    };
    [
        inside("mass", MASS / r.gain),
        inside("damping", DAMPING / r.gain),
        inside("lag", LAG),
    ]
}

#[test]
fn the_stage_under_geso_and_under_pdff() {
    let dir = temp("identify-stage");
    for controller in ["geso", "pdff"] {
        let r = run(&dir, 1, controller);
        let v = &r.plant;
        let mass = v["mass"].as_float().unwrap();
        let damping = v["damping"].as_float().unwrap();
        let lag = v["lag"].as_float().unwrap();
        eprintln!(
            "{controller}: mass {mass} (M / g = {}, g = {}), damping {damping} (D / g = {}), lag {lag}\n{}",
            MASS / r.gain,
            r.gain,
            DAMPING / r.gain,
            r.report
        );
        assert!((mass * r.gain / MASS - 1.0).abs() < 0.01, "{}", r.report);
        assert!(
            (damping * r.gain / DAMPING - 1.0).abs() < 0.1,
            "{}",
            r.report
        );
        assert!((lag / LAG - 1.0).abs() < 0.1, "{}", r.report);
        assert_eq!(v["sensor"]["delay"].as_integer(), Some(1), "{}", r.report);
        // decided: the [identified] table lists no other consistent delay
        assert!(v["identified"].get("delays").is_none(), "{}", r.report);
        assert_eq!(covered(&r), [true; 3], "{}", r.report);
        assert!(
            r.report.contains("verdict: the model is not rejected"),
            "{}",
            r.report
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Monte Carlo over 100 noise seeds under the GESO: how often each 95 % interval holds
/// the truth (`cargo test --release -p geso --test identify_stage -- --ignored
/// --nocapture`; the table is in docs/guide/identifying.md).
#[test]
#[ignore]
fn coverage_over_100_seeds() {
    let n = 100u64;
    // two workers, each in its own folder
    let results: Vec<(u64, [bool; 3], bool, String)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2u64)
            .map(|w| {
                scope.spawn(move || {
                    let dir = temp(&format!("identify-stage-mc{w}"));
                    let mut out = Vec::new();
                    for seed in (1..=n).filter(|s| s % 2 == w) {
                        let r = run(&dir, seed, "geso");
                        let line = format!(
                            "seed {seed}: mass {:.6} (M / g {:.6}), damping {:.5} (D / g {:.5}), lag {:.6e}",
                            r.plant["mass"].as_float().unwrap(),
                            MASS / r.gain,
                            r.plant["damping"].as_float().unwrap(),
                            DAMPING / r.gain,
                            r.plant["lag"].as_float().unwrap()
                        );
                        let delay = r.plant["sensor"]["delay"].as_integer() == Some(1)
                            && r.plant["identified"].get("delays").is_none();
                        out.push((seed, covered(&r), delay, line));
                    }
                    let _ = std::fs::remove_dir_all(&dir);
                    out
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    let mut hits = [0usize; 3];
    let mut delay = 0;
    for (_, c, d, line) in &results {
        eprintln!("{line}: {c:?}");
        for (h, ok) in hits.iter_mut().zip(c) {
            *h += usize::from(*ok);
        }
        delay += usize::from(*d);
    }
    eprintln!(
        "of {n}: mass {}, damping {}, lag {} inside their 95 % intervals; delay exact {delay}",
        hits[0], hits[1], hits[2]
    );
    // measured: mass 96, damping 96, lag 97 of 100, the delay exact in 100 (damping mean
    // 2.48612, spread 0.00708 N s/m, against D / g = 2.48931: 0.45 spreads low)
    for (name, h) in ["mass", "damping", "lag"].iter().zip(hits) {
        assert!((90..=99).contains(&h), "{name}: {hits:?}");
    }
    assert_eq!(delay, n as usize);
}
