//! Files written by `geso simulate` and `geso sweep`: the trace CSV and the figures of the
//! paper (Fig. 3: tracking error for several eps; Fig. 4: GESO vs PD+FF; Fig. 5: signals,
//! estimates and estimation errors of one axis).

use apps::closed_loop::Sample;
use apps::plots::{draw, thin, Panel, Series};
use std::io::Write;
use std::path::Path;

/// Axis names.
pub const AXES: [&str; 3] = ["x", "y", "phi"];

/// Writes all samples as CSV (SI units: m, rad, s, N, N m).
pub fn write_trace(path: &Path, samples: &[Sample]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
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
    for a in AXES {
        for c in cols {
            header.push(format!("{c}_{a}"));
        }
    }
    header.push("saturated".into());
    writeln!(w, "{}", header.join(",")).map_err(err)?;
    for s in samples {
        let mut row = format!("{:.6}", s.t);
        for a in 0..3 {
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
                row.push_str(&format!(",{v:.9e}"));
            }
        }
        row.push_str(if s.saturated { ",1" } else { ",0" });
        writeln!(w, "{row}").map_err(err)?;
    }
    w.flush().map_err(err)
}

fn series(label: &str, samples: &[Sample], f: impl Fn(&Sample) -> f64) -> Series {
    Series {
        label: label.to_string(),
        points: thin(samples.iter().map(|s| (s.t, f(s))).collect(), PLOT_POINTS),
    }
}

fn units(axis: usize) -> (&'static str, &'static str) {
    if axis == 2 {
        ("rad", "N m")
    } else {
        ("m", "N")
    }
}

/// Fig. 5: signals of one axis (`Ok(Some(reason))`: not drawn, see [`apps::plots::draw`]).
pub fn fig5(
    path: &Path,
    samples: &[Sample],
    axis: usize,
    title: &str,
) -> Result<Option<String>, String> {
    let (u, f) = units(axis);
    let a = axis;
    let n = AXES[a];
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
) -> Result<Option<String>, String> {
    let (u, _) = units(axis);
    let n = AXES[axis];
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
    axis: usize,
) -> Result<Option<String>, String> {
    let (u, _) = units(axis);
    let n = AXES[axis];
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
    draw(path, title, "t (s)", &[panel])
}
