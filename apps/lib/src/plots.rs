//! PNG figures (plotters, pure Rust: the DejaVu Sans font ships in `apps/lib/assets`).
//!
//! A figure is a column of panels sharing the time axis; each panel holds labelled series.

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| ())
            .expect("the shipped font is a valid TrueType file");
    });
}

/// One curve.
pub struct Series {
    /// legend label
    pub label: String,
    /// points `(x, y)`
    pub points: Vec<(f64, f64)>,
}

/// One panel.
pub struct Panel {
    /// y-axis label (with unit)
    pub ylabel: String,
    /// curves
    pub series: Vec<Series>,
}

/// Distinct curve colours (the tab10 palette without its greys): enough for the seven curves
/// of the largest figure (the eps sweep), so no two curves of a figure share one.
const COLORS: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
];

/// Keeps at most `n` points (every k-th).
pub fn thin(points: Vec<(f64, f64)>, n: usize) -> Vec<(f64, f64)> {
    let step = points.len().div_ceil(n.max(1)).max(1);
    points.into_iter().step_by(step).collect()
}

/// The largest magnitude a plotted value may have: beyond it the tick computation of the
/// axes is meaningless (and at `f64::MAX` it does not end).
pub const MAX_PLOTTED: f64 = 1e100;

/// Why the data of `panels` cannot be plotted, if they cannot: a value that is not finite,
/// one beyond [`MAX_PLOTTED`], or a panel without points.
pub fn unplottable(panels: &[Panel]) -> Option<String> {
    for p in panels {
        let mut any = false;
        for s in &p.series {
            for &(x, y) in &s.points {
                if !(x.is_finite() && y.is_finite()) {
                    return Some(format!("{} holds a value that is not finite", s.label));
                }
                if x.abs() > MAX_PLOTTED || y.abs() > MAX_PLOTTED {
                    return Some(format!(
                        "{} holds a value beyond {MAX_PLOTTED:e} in magnitude",
                        s.label
                    ));
                }
                any = true;
            }
        }
        if !any {
            return Some(format!("the panel {} has no points", p.ylabel));
        }
    }
    None
}

/// The y scale of a figure's panels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// the values as they are
    Linear,
    /// `|y|` on a logarithmic axis, so that curves orders of magnitude apart all show (the
    /// runs of a sweep); values below `1e-12` of the largest are drawn at that floor
    LogMagnitude,
}

/// The tick label of `v` on an axis spanning `span`: `0` for a value within `1e-9` of the
/// span of zero (the rounding noise of the tick computation, such as `-5.551e-17`), else
/// three significant digits.
pub fn tick_label(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        "0".into()
    } else {
        format!("{v:.3e}")
    }
}

/// Draws `panels` stacked vertically into a PNG at `path` on linear axes (see
/// [`draw_scaled`]).
pub fn draw(
    path: &Path,
    title: &str,
    xlabel: &str,
    panels: &[Panel],
) -> Result<Option<String>, String> {
    draw_scaled(path, title, xlabel, panels, Scale::Linear)
}

/// Draws `panels` stacked vertically into a PNG at `path` with y axes of `scale`. Data that
/// cannot be plotted ([`unplottable`]) are not drawn: the result is `Ok(Some(reason))` and
/// nothing is written.
pub fn draw_scaled(
    path: &Path,
    title: &str,
    xlabel: &str,
    panels: &[Panel],
    scale: Scale,
) -> Result<Option<String>, String> {
    if let Some(reason) = unplottable(panels) {
        return Ok(Some(reason));
    }
    let log_panels: Vec<Panel>;
    let panels = match scale {
        Scale::Linear => panels,
        Scale::LogMagnitude => {
            log_panels = panels.iter().map(log_magnitude).collect();
            &log_panels
        }
    };
    register_font();
    let height = 60 + 220 * panels.len() as u32;
    let root = BitMapBackend::new(path, (1000, height)).into_drawing_area();
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| err(&e))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let pts = panel.series.iter().flat_map(|s| s.points.iter());
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in pts {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
        // a range that is empty or below the resolution of its magnitude is widened, so
        // that the axes always get distinct ticks
        let widen = |lo: &mut f64, hi: &mut f64| {
            let mag = lo.abs().max(hi.abs());
            if !(*hi - *lo > 1e-9 * mag) {
                let m = mag.max(1e-12);
                *lo -= m;
                *hi += m;
            }
        };
        widen(&mut x0, &mut x1);
        widen(&mut y0, &mut y1);
        let pad = 0.05 * (y1 - y0);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(xlabel)
            .y_desc(panel.ylabel.as_str())
            .y_label_formatter(&|v| match scale {
                Scale::Linear => tick_label(*v, y1 - y0 + 2.0 * pad),
                Scale::LogMagnitude => format!("{:.1e}", 10f64.powf(*v)),
            })
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
        for (k, s) in panel.series.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(s.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(None)
}

/// The panel with `log10 |y|`, floored at `1e-12` of its largest `|y|`.
fn log_magnitude(p: &Panel) -> Panel {
    let top = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|(_, y)| y.abs()))
        .fold(0.0_f64, f64::max);
    let floor = (top * 1e-12).max(f64::MIN_POSITIVE);
    Panel {
        ylabel: format!("|{}| (log)", p.ylabel),
        series: p
            .series
            .iter()
            .map(|s| Series {
                label: s.label.clone(),
                points: s
                    .points
                    .iter()
                    .map(|&(x, y)| (x, y.abs().max(floor).log10()))
                    .collect(),
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_show_zero_not_rounding_noise() {
        assert_eq!(tick_label(-5.551e-17, 2.0), "0");
        assert_eq!(tick_label(-6.617e-24, 1e-7), "0");
        assert_eq!(tick_label(2.5e-2, 0.03), "2.500e-2");
        // a tiny but real value on a tiny axis keeps its digits
        assert_eq!(tick_label(1e-12, 4e-12), "1.000e-12");
    }

    #[test]
    fn the_log_magnitude_panel_shows_curves_orders_of_magnitude_apart() {
        let p = Panel {
            ylabel: "e (m)".into(),
            series: vec![
                Series {
                    label: "stable".into(),
                    points: vec![(0.0, 1e-9), (1.0, -2e-9)],
                },
                Series {
                    label: "unstable".into(),
                    points: vec![(0.0, 0.0), (1.0, 1e-2)],
                },
            ],
        };
        let l = log_magnitude(&p);
        assert_eq!(l.series[0].points[1].1, (2e-9f64).log10());
        // zero is floored at 1e-12 of the largest
        assert!((l.series[1].points[0].1 - (-14.0)).abs() < 1e-12);
        let dir = std::env::temp_dir().join(format!("geso-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("log.png");
        assert_eq!(
            draw_scaled(&path, "t", "t (s)", &[p], Scale::LogMagnitude).unwrap(),
            None
        );
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
        std::fs::remove_dir_all(dir).unwrap();
    }
}
