//! Files written by `geso simulate` and `geso sweep`: the trace CSV and the figures of the
//! paper (Fig. 3: tracking error for several eps; Fig. 4: GESO vs PD+FF; Fig. 5: signals,
//! estimates and estimation errors of one axis).

use crate::output::{Batch, Output};
use crate::Failure;
use geso::closed_loop::{RunStatus, Sample};
use geso::plots::{draw, draw_scaled, thin, Panel, Scale, Series};
use geso::sci_format::push_sci9;
use observer_design::limits::num;
use std::path::Path;

/// Axis names.
pub const AXES: [&str; 3] = ["x", "y", "phi"];

/// The trace's per-axis columns, each followed by `_<axis>`.
const TRACE_COLUMNS: [&str; 12] = [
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

/// A CSV field, quoted (with `"` doubled) when it holds a comma, a quote or a line break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The trace CSV, written while the run goes (SI units: m, rad, s, N, N m): column `t`,
/// then per axis in `names` (the first `names.len()` entries of each sample) `q_<axis>`,
/// ..., `y_<axis>`, then `saturated`. Every `every`-th sample is written (the first one
/// always), so that neither memory nor the time to write grows beyond what the user asks.
/// `t` has six decimals, more when the trace's interval needs them (`T = 2.5e-6` s: eight).
pub struct TraceWriter {
    w: std::io::BufWriter<std::fs::File>,
    path: std::path::PathBuf,
    axes: usize,
    every: usize,
    time_decimals: usize,
    k: usize,
    error: Option<String>,
    /// one row, reused
    line: Vec<u8>,
}

impl TraceWriter {
    /// Creates the file at `path` and writes the header, for a run sampled every
    /// `sample_time` seconds.
    pub fn create(
        path: &Path,
        names: &[&str],
        every: usize,
        sample_time: f64,
    ) -> Result<Self, String> {
        use std::io::Write;
        let err = |e: std::io::Error| format!("{}: {e}", path.display());
        let file = std::fs::File::create(path).map_err(err)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 16, file);
        let mut header = vec!["t".to_string()];
        for a in names {
            for c in TRACE_COLUMNS {
                header.push(csv_field(&format!("{c}_{a}")));
            }
        }
        header.push("saturated".into());
        writeln!(w, "{}", header.join(",")).map_err(err)?;
        // enough decimals that two rows' times differ in at least their last two digits
        let interval = every.max(1) as f64 * sample_time;
        let needed = (-(interval.max(1e-12)).log10()).ceil() + 2.0;
        Ok(Self {
            w,
            path: path.to_path_buf(),
            axes: names.len().min(3),
            every: every.max(1),
            time_decimals: (needed.max(6.0) as usize).min(15),
            k: 0,
            error: None,
            line: Vec::with_capacity(512),
        })
    }

    /// Writes `s` when it is an `every`-th sample. A write error is kept and reported by
    /// [`TraceWriter::finish`]; nothing more is written after it.
    pub fn push(&mut self, s: &Sample) {
        let keep = self.k % self.every == 0;
        self.k += 1;
        if keep && self.error.is_none() {
            if let Err(e) = self.row(s) {
                self.error = Some(format!("{}: {e}", self.path.display()));
            }
        }
    }

    fn row(&mut self, s: &Sample) -> std::io::Result<()> {
        use std::io::Write;
        let line = &mut self.line;
        line.clear();
        write!(line, "{:.*}", self.time_decimals, s.t)?;
        for a in 0..self.axes {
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
                line.push(b',');
                push_sci9(line, v);
            }
        }
        line.extend_from_slice(if s.saturated { b",1\n" } else { b",0\n" });
        self.w.write_all(line)
    }

    /// Flushes the file; the first write error, if any.
    pub fn finish(mut self) -> Result<(), String> {
        use std::io::Write;
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.w
            .flush()
            .map_err(|e| format!("{}: {e}", self.path.display()))
    }
}

/// The samples a figure draws, kept while the run goes: every `stride`-th, the stride
/// doubling (and every other kept sample dropped) whenever more than `2 PLOT_POINTS` are
/// held, so that a run of any length holds at most that many.
pub struct PlotSamples {
    kept: Vec<Sample>,
    stride: usize,
    k: usize,
}

impl Default for PlotSamples {
    fn default() -> Self {
        Self::new()
    }
}

impl PlotSamples {
    /// None kept yet.
    pub fn new() -> Self {
        Self {
            kept: Vec::new(),
            stride: 1,
            k: 0,
        }
    }

    /// Offers the run's next sample.
    pub fn push(&mut self, s: &Sample) {
        if self.k % self.stride == 0 {
            self.kept.push(s.clone());
            if self.kept.len() > 2 * PLOT_POINTS {
                let mut i = 0;
                self.kept.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
                self.stride *= 2;
            }
        }
        self.k += 1;
    }

    /// The kept samples, in time order.
    pub fn samples(&self) -> &[Sample] {
        &self.kept
    }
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
/// `(t, e)` points (see [`crate::commands::simulate::collect_error`]).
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

/// Draws a figure into its reserved file and adds it to `batch` (renamed with the others at
/// the end). The file's name when it was drawn, `None` when its data could not be plotted
/// (then a warning says why, and its temporary file is removed), so that the `wrote` line
/// names only the figures that exist.
pub fn figure(
    out: Output,
    batch: &mut Batch,
    draw: impl FnOnce(&std::path::Path) -> Result<Option<String>, String>,
) -> Result<Option<String>, Failure> {
    let io = |message: String| Failure { code: 1, message };
    let name = out
        .target()
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match draw(out.tmp_path()).map_err(io)? {
        None => {
            batch.add(out);
            Ok(Some(name))
        }
        Some(reason) => {
            eprintln!("warning: {} not drawn: {reason}", out.target().display());
            Ok(None)
        }
    }
}

/// The summary line's window: "over the whole run", or "over t >= 0.1 s; whole run: max
/// 1.0e-5" (`whole_max` the whole run's max error).
pub fn window_text(settle: f64, whole_max: f64) -> String {
    if settle == 0.0 {
        "over the whole run".into()
    } else {
        format!(
            "over t >= {} s; whole run: max {whole_max:.3e}",
            num(settle)
        )
    }
}

/// `", a, b"` for the figures drawn, or `""`.
pub fn drawn_list(drawn: &[Option<String>]) -> String {
    drawn.iter().flatten().map(|n| format!(", {n}")).collect()
}

/// `a / b` in words for people: "5531x" or "0.42x".
pub fn ratio_text(r: f64) -> String {
    if !r.is_finite() {
        "n/a".into()
    } else if r >= 10.0 {
        format!("{r:.0}x")
    } else {
        format!("{r:.3}x")
    }
}

/// The line comparing the GESO's RMS error on axis `name` with PD+FF's (`rms` and `status`
/// in that order): their ratio when both runs are `ok`, else why not.
pub fn comparison_line(name: &str, rms: [f64; 2], status: [RunStatus; 2]) -> String {
    let compared = status.iter().all(|s| *s == RunStatus::Ok);
    let verdict = if compared {
        ratio_text(rms[1] / rms[0])
    } else {
        format!("not compared: GESO {:?}, PD+FF {:?}", status[0], status[1]).to_lowercase()
    };
    format!(
        "GESO vs PD+FF RMS error on {name}: {:.3e} vs {:.3e} ({verdict})\n",
        rms[0], rms[1]
    )
}
