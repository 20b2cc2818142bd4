//! PNG figures (plotters, pure Rust: the DejaVu Sans font ships in `apps/assets`).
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

/// Draws `panels` stacked vertically into a PNG at `path`. Data that cannot be plotted
/// ([`unplottable`]) are not drawn: the result is `Ok(Some(reason))` and nothing is written.
pub fn draw(
    path: &Path,
    title: &str,
    xlabel: &str,
    panels: &[Panel],
) -> Result<Option<String>, String> {
    if let Some(reason) = unplottable(panels) {
        return Ok(Some(reason));
    }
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
            .y_label_formatter(&|v| format!("{v:.3e}"))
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
