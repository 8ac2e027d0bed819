//! Small SVG charts for the commands (σ against time, Stanford-style scatter plots), on
//! `plotters`. Non-finite points are dropped, never drawn.

use std::path::Path;

use anyhow::{bail, Context};
use plotters::prelude::*;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Solid line.
    Line,
    /// Dashed line.
    Dashed,
    /// Small filled circles.
    Points,
}

/// One named series of (x, y) points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points in data units.
    pub points: Vec<(f64, f64)>,
    /// Line or points.
    pub style: Style,
}

const WIDTH_PX: u32 = 900;
const HEIGHT_PX: u32 = 560;
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// A chart of the series with their own styles (lines by default), axes from the data.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> anyhow::Result<()> {
    draw(path, title, x_label, y_label, series, None)
        .with_context(|| format!("writing {}", path.display()))
}

/// A scatter chart: every series as points, the same range on both axes (from 0) and the
/// diagonal y = x drawn (the Stanford diagram: error against protection level).
#[allow(dead_code)] // for the positioning commands
pub fn scatter_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> anyhow::Result<()> {
    let points: Vec<Series> = series
        .iter()
        .map(|s| Series {
            style: Style::Points,
            ..s.clone()
        })
        .collect();
    let max = finite_points(&points)
        .fold(0.0f64, |m, (x, y)| m.max(x).max(y))
        .max(f64::MIN_POSITIVE);
    draw(path, title, x_label, y_label, &points, Some(max * 1.05))
        .with_context(|| format!("writing {}", path.display()))
}

fn finite_points(series: &[Series]) -> impl Iterator<Item = (f64, f64)> + '_ {
    series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|(x, y)| x.is_finite() && y.is_finite())
}

/// Data range with a little padding; a degenerate range is widened.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 {
        (lo - 0.03 * span, hi + 0.03 * span)
    } else {
        let d = lo.abs().max(1.0) * 0.5;
        (lo - d, hi + d)
    }
}

/// `square`: both axes over [0, square] with the diagonal.
fn draw(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    square: Option<f64>,
) -> anyhow::Result<()> {
    let mut pts = finite_points(series).peekable();
    if pts.peek().is_none() {
        bail!("nothing to plot: no finite point");
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let ((x0, x1), (y0, y1)) = match square {
        Some(m) => ((0.0, m), (0.0, m)),
        // σ-like quantities read best from a zero baseline.
        None if y0 >= 0.0 => (padded(x0, x1), (0.0, padded(y0, y1).1)),
        None => (padded(x0, x1), padded(y0, y1)),
    };

    crate::output::check_writable(path)?;
    let root = SVGBackend::new(path, (WIDTH_PX, HEIGHT_PX)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    if let Some(m) = square {
        chart.draw_series(LineSeries::new([(0.0, 0.0), (m, m)], BLACK.mix(0.5)))?;
    }
    for (i, s) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        let anno = match s.style {
            Style::Line => chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?,
            Style::Dashed => {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(2)))?
            }
            Style::Points => chart.draw_series(PointSeries::of_element(
                pts,
                2,
                color.filled(),
                &|c, size, st| Circle::new(c, size, st),
            ))?,
        };
        anno.label(s.name.as_str()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
        });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}
