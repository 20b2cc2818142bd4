//! A user's own axis in closed loop, from Rust: the plant file and the trajectory CSV of
//! `examples/user-axis`, the sampled loop with the GESO and with PD+FF, and the comparison
//! `geso simulate --plant ... --trajectory ...` prints.
//!
//! `cargo run --release -p geso-examples --example user_axis_loop`

use geso::closed_loop::ClosedLoopConfig;
use geso::control::{ControllerKind, LawGains};
use geso::plant::single_axis::SingleAxis;
use geso::plant::Plant;
use geso::sampled_loop::run_plant;
use geso_examples::data_dir;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    run().map(|_| ())
}

/// Runs the example; the RMS errors of the GESO and of PD+FF (m).
pub fn run() -> Result<[f64; 2], Box<dyn std::error::Error>> {
    let dir = data_dir();
    let axis = SingleAxis::from_toml(&std::fs::read_to_string(dir.join("axis.toml"))?)?;
    let names = [axis.axis_name(0)];
    let reference =
        geso::trajectory_file::parse(std::fs::File::open(dir.join("move.csv"))?, &names)?;
    let mut rms = Vec::new();
    for controller in [ControllerKind::Geso, ControllerKind::Pdff] {
        let cfg = ClosedLoopConfig {
            controller,
            // the paper's tracking gains; try LawGains::bandwidth(30.0, 1.0) for w_c = 30
            law: LawGains::paper(),
            substeps: axis.default_substeps(1e-4),
            // the summary over the whole run, as `geso simulate --trajectory` takes it
            settle: 0.0,
            ..ClosedLoopConfig::default()
        };
        let mut plant = axis.clone();
        let mut peak_estimate_error = 0.0_f64;
        let summary = run_plant(&mut plant, &reference, &cfg, |s| {
            peak_estimate_error = peak_estimate_error.max((s.f[0] - s.f_hat[0]).abs());
        })?;
        let a = &summary.axes[0].summary;
        println!(
            "{controller:?}: status {:?}, RMS error {:.3e} m, max {:.3e} m, peak force {:.2} N, peak |f - f^| {:.3e} m/s^2",
            summary.status(),
            a.rms_error,
            a.max_error,
            a.peak_force,
            peak_estimate_error
        );
        rms.push(a.rms_error);
    }
    println!("PD+FF / GESO RMS error: {:.0}x", rms[1] / rms[0]);
    Ok([rms[0], rms[1]])
}
