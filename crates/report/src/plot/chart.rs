//! x-y charts: clock-time, linear, logarithmic or category axes, lines and markers thinned to
//! the pixel, an equal-aspect scatter with circles, the legend below the plotting area.

use std::collections::HashSet;
use std::path::Path;

use anyhow::bail;

use super::area::{draw_frame, draw_titles, PlotArea};
use super::svg::{self, Anchor, Svg};
use super::{axis, clip_id, json_list, style, Axis, Frame, Series, Style};

/// An x-y chart.
#[derive(Debug, Clone)]
pub struct Chart {
    title: String,
    frame: Frame,
    x: Axis,
    y: Axis,
    series: Vec<Series>,
    equal_aspect: bool,
    crosshair: bool,
    circles: Vec<(f64, String)>,
    notes: Vec<String>,
}

impl Chart {
    /// A chart titled `title` (the frame's station, date and time system below it).
    pub fn new(title: &str, frame: &Frame, x: Axis, y: Axis) -> Chart {
        Chart {
            title: title.to_string(),
            frame: frame.clone(),
            x,
            y,
            series: Vec::new(),
            equal_aspect: false,
            crosshair: false,
            circles: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Adds series.
    pub fn series(mut self, series: Vec<Series>) -> Chart {
        self.series.extend(series);
        self
    }

    /// One data unit is as long on both axes, both centred on the origin, whose cross is drawn
    /// (a horizontal scatter).
    pub fn equal_aspect(mut self) -> Chart {
        self.equal_aspect = true;
        self.crosshair = true;
        self
    }

    /// A circle of radius `r` about the origin, labelled in the legend.
    pub fn circle(mut self, r: f64, label: &str) -> Chart {
        if r.is_finite() && r > 0.0 {
            self.circles.push((r, label.to_string()));
        }
        self
    }

    /// A line of text under the legend.
    pub fn note(mut self, text: &str) -> Chart {
        self.notes.push(text.to_string());
        self
    }

    /// Writes the chart to `path` (atomically, never over an input).
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let text = self.render()?;
        pipeline::output::write_atomically(path, text.as_bytes())
    }

    /// The SVG text.
    pub fn render(&self) -> anyhow::Result<String> {
        let accepted = |p: &(f64, f64)| self.x.accepts(p.0) && self.y.accepts(p.1);
        let mut ext = Extent::default();
        for s in &self.series {
            for p in s.points.iter().filter(|p| accepted(p)) {
                ext.add(*p);
            }
        }
        for (r, _) in &self.circles {
            ext.add((-r, -r));
            ext.add((*r, *r));
        }
        if ext.is_empty() {
            bail!("nothing to plot: no finite point");
        }
        let entries = self.legend_entries();
        // Columns as wide as the longest entry needs.
        let longest = entries
            .iter()
            .map(|e| e.name.chars().count())
            .max()
            .unwrap_or(0);
        let column_px =
            (longest as f64 * 0.6 * style::LEGEND_PX + 56.0).max(style::LEGEND_COLUMN_PX);
        let columns = ((style::WIDTH_PX - 2.0 * 20.0) / column_px)
            .floor()
            .max(1.0) as usize;
        let legend_rows = entries.len().div_ceil(columns);
        let legend_h = legend_rows as f64 * style::LEGEND_ROW_PX
            + self.notes.len() as f64 * style::LEGEND_ROW_PX
            + if legend_rows + self.notes.len() > 0 {
                10.0
            } else {
                0.0
            };
        let height = style::HEIGHT_PX + legend_h;
        let [ml, mr, mt, mb] = style::MARGIN_PX;
        let (pw, ph) = (style::WIDTH_PX - ml - mr, style::HEIGHT_PX - mt - mb);
        let mut xr = self.x.resolve(ext.x0, ext.x1);
        let mut yr = self.y.resolve(ext.y0, ext.y1);
        let mut shared_step = None;
        if self.equal_aspect {
            // Symmetric about the origin; one metre as long on both axes.
            let hx = ext.x0.abs().max(ext.x1.abs());
            let hy = ext.y0.abs().max(ext.y1.abs());
            let m_per_px = (2.0 * hx / pw).max(2.0 * hy / ph) * 1.08;
            let m_per_px = if m_per_px > 0.0 { m_per_px } else { 1e-3 };
            xr = (-0.5 * pw * m_per_px, 0.5 * pw * m_per_px);
            yr = (-0.5 * ph * m_per_px, 0.5 * ph * m_per_px);
            shared_step = Some(axis::nice_step((yr.1 - yr.0) / 6.0));
        }
        let frame = PlotArea {
            left: ml,
            top: mt,
            width: pw,
            height: ph,
            xr,
            yr,
        };
        let mut svg = Svg::new(style::WIDTH_PX, height);
        svg.data(
            "kind",
            if self.equal_aspect {
                "scatter-equal"
            } else {
                "xy"
            },
        );
        svg.data("x-label", &self.x.label);
        svg.data("y-label", &self.y.label);
        svg.data(
            "px-per-unit",
            &format!(
                "{:.6},{:.6}",
                pw / (xr.1 - xr.0).max(f64::MIN_POSITIVE),
                ph / (yr.1 - yr.0).max(f64::MIN_POSITIVE)
            ),
        );
        svg.data("legend", &json_list(entries.iter().map(|e| e.name.clone())));
        draw_frame(&mut svg, &frame, &self.x, &self.y, shared_step);
        let clip = clip_id(&self.title, &self.frame.subtitle);
        svg.raw(&format!(
            r#"<clipPath id="{clip}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath><g clip-path="url(#{clip})">"#,
            svg::px(ml),
            svg::px(mt),
            svg::px(pw),
            svg::px(ph)
        ));
        svg.raw("\n");
        if self.crosshair {
            let (ox, oy) = frame.to_px(&self.x, &self.y, (0.0, 0.0));
            svg.line((ml, oy), (ml + pw, oy), "#808080", 1.0, "");
            svg.line((ox, mt), (ox, mt + ph), "#808080", 1.0, "");
        }
        for (k, (r, _)) in self.circles.iter().enumerate() {
            let (ox, oy) = frame.to_px(&self.x, &self.y, (0.0, 0.0));
            let (rx, _) = frame.to_px(&self.x, &self.y, (*r, 0.0));
            svg.circle((ox, oy), rx - ox, style::INK, 2.0, style::dashes(k, true));
        }
        for (i, s) in self.series.iter().enumerate() {
            let k = s.index.unwrap_or(i);
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter(|p| accepted(p))
                .map(|p| frame.to_px(&self.x, &self.y, *p))
                .collect();
            match s.style {
                Style::Points => {
                    // Larger markers where they are few.
                    let radius = match pts.len() {
                        0..50 => 4.2,
                        50..400 => 3.2,
                        _ => 2.2,
                    };
                    let mut seen = HashSet::new();
                    for p in pts {
                        let inside = p.0 >= ml - 3.0
                            && p.0 <= ml + pw + 3.0
                            && p.1 >= mt - 3.0
                            && p.1 <= mt + ph + 3.0;
                        if inside && seen.insert((p.0.round() as i32, p.1.round() as i32)) {
                            svg.marker(p, style::marker(k), radius, style::colour(k));
                        }
                    }
                }
                Style::Line | Style::Dashed | Style::Solid => {
                    let dash = s.dash(k);
                    for run in split_at_gaps(&pts) {
                        svg.polyline(&thin_line(run), style::colour(k), style::width_px(k), dash);
                    }
                }
            }
        }
        svg.raw("</g>\n");
        // Legend and notes below the plotting area.
        let top = style::HEIGHT_PX + 4.0;
        for (j, e) in entries.iter().enumerate() {
            let col = j % columns;
            let row = j / columns;
            let x = 20.0 + col as f64 * column_px;
            let y = top + row as f64 * style::LEGEND_ROW_PX;
            svg.raw(r#"<g class="legend-entry">"#);
            match e.sample {
                Sample::Line { k, dash, marker } => {
                    svg.line(
                        (x, y),
                        (x + 34.0, y),
                        style::colour(k),
                        style::width_px(k),
                        dash,
                    );
                    if marker {
                        svg.marker((x + 17.0, y), style::marker(k), 3.2, style::colour(k));
                    }
                }
                Sample::Marker { k } => {
                    svg.marker((x + 17.0, y), style::marker(k), 3.2, style::colour(k))
                }
                Sample::Circle { k } => svg.line(
                    (x, y),
                    (x + 34.0, y),
                    style::INK,
                    2.0,
                    style::dashes(k, true),
                ),
            }
            svg.text(
                (x + 42.0, y + 4.0),
                &e.name,
                style::LEGEND_PX,
                Anchor::Start,
                "legend",
            );
            svg.raw("</g>\n");
        }
        for (j, n) in self.notes.iter().enumerate() {
            let y = top + (legend_rows + j) as f64 * style::LEGEND_ROW_PX;
            svg.text((20.0, y + 4.0), n, style::LEGEND_PX, Anchor::Start, "note");
        }
        draw_titles(&mut svg, &self.title, &self.frame.subtitle);
        Ok(svg.finish())
    }

    fn legend_entries(&self) -> Vec<LegendEntry> {
        let mut out: Vec<LegendEntry> = self
            .series
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.name.is_empty())
            .map(|(i, s)| {
                let k = s.index.unwrap_or(i);
                // A line that shares its colour with unnamed markers (data and its model) shows
                // both in its sample.
                let marker = self.series.iter().enumerate().any(|(j, o)| {
                    o.name.is_empty() && o.style == Style::Points && o.index.unwrap_or(j) == k
                });
                LegendEntry {
                    name: s.name.clone(),
                    sample: match s.style {
                        Style::Points => Sample::Marker { k },
                        Style::Line | Style::Dashed | Style::Solid => Sample::Line {
                            k,
                            dash: s.dash(k),
                            marker,
                        },
                    },
                }
            })
            .collect();
        out.extend(
            self.circles
                .iter()
                .enumerate()
                .map(|(k, (_, l))| LegendEntry {
                    name: l.clone(),
                    sample: Sample::Circle { k },
                }),
        );
        out
    }
}

struct LegendEntry {
    name: String,
    sample: Sample,
}

#[derive(Clone, Copy)]
enum Sample {
    Line {
        k: usize,
        dash: &'static str,
        marker: bool,
    },
    Marker {
        k: usize,
    },
    Circle {
        k: usize,
    },
}

#[derive(Debug, Clone, Copy)]
struct Extent {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Default for Extent {
    fn default() -> Extent {
        Extent {
            x0: f64::INFINITY,
            x1: f64::NEG_INFINITY,
            y0: f64::INFINITY,
            y1: f64::NEG_INFINITY,
        }
    }
}

impl Extent {
    fn add(&mut self, (x, y): (f64, f64)) {
        self.x0 = self.x0.min(x);
        self.x1 = self.x1.max(x);
        self.y0 = self.y0.min(y);
        self.y1 = self.y1.max(y);
    }
    fn is_empty(&self) -> bool {
        self.x0 > self.x1
    }
}

/// Splits a line where consecutive points are much further apart in x than usual (epochs
/// without a value: the line is not drawn across them).
fn split_at_gaps(pts: &[(f64, f64)]) -> Vec<&[(f64, f64)]> {
    let mut steps: Vec<f64> = pts
        .windows(2)
        .map(|w| (w[1].0 - w[0].0).abs())
        .filter(|d| *d > 1e-9)
        .collect();
    if pts.len() < 10 || steps.is_empty() {
        return vec![pts];
    }
    let mid = steps.len() / 2;
    steps.select_nth_unstable_by(mid, f64::total_cmp);
    let limit = (steps[mid] * 20.0).max(3.0);
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..pts.len() {
        if (pts[i].0 - pts[i - 1].0).abs() > limit {
            out.push(&pts[start..i]);
            start = i;
        }
    }
    out.push(&pts[start..]);
    out
}

/// Per pixel column the first, lowest, highest and last point (of consecutive points in one
/// column): the drawn line looks the same with at most four points a column.
fn thin_line(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if pts.len() < 4000 {
        return pts.to_vec();
    }
    let mut out = Vec::new();
    let mut i = 0;
    while i < pts.len() {
        let col = pts[i].0.floor();
        let mut j = i;
        let (mut lo, mut hi) = (i, i);
        while j < pts.len() && pts[j].0.floor() == col {
            if pts[j].1 < pts[lo].1 {
                lo = j;
            }
            if pts[j].1 > pts[hi].1 {
                hi = j;
            }
            j += 1;
        }
        let mut idx = vec![i, lo, hi, j - 1];
        idx.sort_unstable();
        idx.dedup();
        out.extend(idx.into_iter().map(|k| pts[k]));
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(series: Vec<Series>) -> String {
        Chart::new(
            "t",
            &Frame::plain("test"),
            Axis::linear("x (m)"),
            Axis::linear("y (m)"),
        )
        .series(series)
        .render()
        .expect("renders")
    }

    #[test]
    fn legend_samples_follow_the_series_style() {
        let svg = chart(vec![
            Series::line("a", vec![(0.0, 0.0), (1.0, 1.0)]),
            Series::dashed("b", vec![(0.0, 1.0), (1.0, 0.0)]),
        ]);
        let legend: Vec<&str> = svg.split("<g class=\"legend-entry\">").skip(1).collect();
        assert_eq!(legend.len(), 2);
        assert!(!legend[0]
            .split("</g>")
            .next()
            .unwrap_or("")
            .contains("dasharray"));
        assert!(legend[1]
            .split("</g>")
            .next()
            .unwrap_or("")
            .contains("stroke-dasharray"));
    }

    #[test]
    fn no_point_is_an_error_not_an_empty_chart() {
        let r = Chart::new(
            "t",
            &Frame::plain("x"),
            Axis::linear("x (m)"),
            Axis::log("y (m)"),
        )
        .series(vec![Series::points("p", vec![(1.0, 0.0), (f64::NAN, 1.0)])])
        .render();
        assert!(r.is_err());
    }

    #[test]
    fn thinned_line_is_bounded_by_the_pixel_columns() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (f64::from(i) * 0.007, f64::from(i % 17)))
            .collect();
        assert!(thin_line(&pts).len() <= 4 * 701);
    }
}
