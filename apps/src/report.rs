//! Files written by `geso simulate` and `geso sweep`: the trace CSV and the figures of the
//! paper (Fig. 3: tracking error for several eps; Fig. 4: GESO vs PD+FF; Fig. 5: signals,
//! estimates and estimation errors of one axis).

use geso::closed_loop::Sample;
use geso::plots::{draw, draw_scaled, thin, Panel, Scale, Series};
use std::path::Path;

/// Axis names.
pub const AXES: [&str; 3] = ["x", "y", "phi"];

/// Writes all samples as CSV (SI units: m, rad, s, N, N m): column `t`, then per axis in
/// `names` (the first `names.len()` entries of each sample) `q_<axis>`, ..., `y_<axis>`,
/// then `saturated`.
pub fn write_trace(path: &Path, samples: &[Sample], names: &[&str]) -> Result<(), String> {
    let err = |e: csv::Error| format!("{}: {e}", path.display());
    let mut w = csv::Writer::from_path(path).map_err(err)?;
    let cols = [
        "q",
        "q_ref",
        "qd",
        "qd_ref",
        "qdd",
        "qdd_ref",
        "tau_r",
        "tau_applied",
        "f",
        "f_hat",
        "qd_hat",
        "y",
    ];
    let mut header = vec!["t".to_string()];
    for a in names {
        for c in cols {
            header.push(format!("{c}_{a}"));
        }
    }
    header.push("saturated".into());
    w.write_record(&header).map_err(err)?;
    let mut row: Vec<String> = Vec::with_capacity(header.len());
    for s in samples {
        row.clear();
        row.push(format!("{:.6}", s.t));
        for a in 0..names.len().min(3) {
            for v in [
                s.q[a],
                s.q_ref[a],
                s.qd[a],
                s.qd_ref[a],
                s.qdd[a],
                s.qdd_ref[a],
                s.tau_r[a],
                s.tau_applied[a],
                s.f[a],
                s.f_hat[a],
                s.qd_hat[a],
                s.y[a],
            ] {
                row.push(format!("{v:.9e}"));
            }
        }
        row.push(if s.saturated { "1" } else { "0" }.into());
        w.write_record(&row).map_err(err)?;
    }
    w.flush().map_err(|e| format!("{}: {e}", path.display()))
}

fn series(label: &str, samples: &[Sample], f: impl Fn(&Sample) -> f64) -> Series {
    Series {
        label: label.to_string(),
        points: thin(samples.iter().map(|s| (s.t, f(s))).collect(), PLOT_POINTS),
    }
}

/// The position and force units of an axis by its name (`phi` is the stage's yaw).
fn units(name: &str) -> (&'static str, &'static str) {
    if name == "phi" {
        ("rad", "N m")
    } else {
        ("m", "N")
    }
}

/// Fig. 5: signals of one axis (`Ok(Some(reason))`: not drawn, see [`geso::plots::draw`]).
pub fn fig5(
    path: &Path,
    samples: &[Sample],
    axis: usize,
    name: &str,
    title: &str,
) -> Result<Option<String>, String> {
    let (u, f) = units(name);
    let a = axis;
    let n = name;
    draw(
        path,
        title,
        "t (s)",
        &[
            Panel {
                ylabel: format!("{n} ({u})"),
                series: vec![
                    series(n, samples, |s| s.q[a]),
                    series(&format!("{n}^r"), samples, |s| s.q_ref[a]),
                ],
            },
            Panel {
                ylabel: format!("{n}' ({u}/s)"),
                series: vec![
                    series(&format!("{n}'"), samples, |s| s.qd[a]),
                    series(&format!("{n}'^r"), samples, |s| s.qd_ref[a]),
                    series(&format!("{n}' estimate"), samples, |s| s.qd_hat[a]),
                ],
            },
            Panel {
                ylabel: format!("{n}'' ({u}/s^2)"),
                series: vec![
                    series(&format!("{n}''"), samples, |s| s.qdd[a]),
                    series(&format!("{n}''^r"), samples, |s| s.qdd_ref[a]),
                ],
            },
            Panel {
                ylabel: format!("tau^r ({f})"),
                series: vec![series("tau^r", samples, |s| s.tau_r[a])],
            },
            Panel {
                ylabel: format!("f ({u}/s^2)"),
                series: vec![
                    series("f", samples, |s| s.f[a]),
                    series("f estimate (xi^)", samples, |s| s.f_hat[a]),
                ],
            },
            Panel {
                ylabel: format!("f - f^ ({u}/s^2)"),
                series: vec![series("estimation error", samples, |s| s.f[a] - s.f_hat[a])],
            },
        ],
    )
}

/// Fig. 4: tracking error of GESO and PD+FF (one panel each: their scales differ by orders
/// of magnitude).
pub fn fig4(
    path: &Path,
    geso: &[Sample],
    pdff: &[Sample],
    axis: usize,
    name: &str,
) -> Result<Option<String>, String> {
    let (u, _) = units(name);
    let n = name;
    draw(
        path,
        &format!("Tracking error e_{n}: GESO (10) vs PD + acceleration feed-forward"),
        "t (s)",
        &[
            Panel {
                ylabel: format!("e_{n} ({u})"),
                series: vec![series("GESO, law (10)", geso, |s| {
                    s.q[axis] - s.q_ref[axis]
                })],
            },
            Panel {
                ylabel: format!("e_{n} ({u})"),
                series: vec![series("PD + feed-forward", pdff, |s| {
                    s.q[axis] - s.q_ref[axis]
                })],
            },
        ],
    )
}

/// Points kept per curve of a figure.
pub const PLOT_POINTS: usize = 4000;

/// Fig. 3 style: tracking error of one axis for several runs, each given as its
/// `(t, e)` points (see [`crate::simulate_cmd::collect_error`]).
pub fn fig_runs(
    path: &Path,
    title: &str,
    runs: &[(String, Vec<(f64, f64)>)],
    name: &str,
) -> Result<Option<String>, String> {
    let (u, _) = units(name);
    let n = name;
    let panel = Panel {
        ylabel: format!("e_{n} ({u})"),
        series: runs
            .iter()
            .map(|(label, points)| Series {
                label: label.clone(),
                points: thin(points.clone(), PLOT_POINTS),
            })
            .collect(),
    };
    // the runs' errors can lie orders of magnitude apart (a stable eps beside a saturated
    // one): on a log scale of |e| every curve shows
    draw_scaled(path, title, "t (s)", &[panel], Scale::LogMagnitude)
}
