//! SVG charts of the commands, in one style ([`style`]): x-y charts with clock-time,
//! logarithmic or category axes ([`Chart`]), Stanford-ESA diagrams ([`Stanford`]) and polar sky
//! plots ([`SkyPlot`]).
//!
//! Every chart has a title, a subtitle naming the station, the date and the time system
//! ([`Frame`]), axis labels with their units and a legend below the plotting area (it never
//! hides data) whose samples are drawn as the series are (dash pattern, width, marker).
//! Non-finite points are dropped, never drawn; the drawn points are thinned to the pixel (a line
//! keeps each pixel column's first, lowest, highest and last point, a point series one marker a
//! pixel), so that an SVG's size does not grow with the length of the file.
//!
//! The root element carries `data-*` attributes with what the chart shows (kind, axis labels,
//! legend entries, region counts), for the tests and for a reader of the SVG text.

use std::collections::HashSet;
use std::path::Path;

use anyhow::bail;
use obs::{Epoch, TimeSystem};

pub mod axis;
mod sky;
mod stanford;
pub mod style;
mod svg;

pub use axis::Axis;
pub use sky::SkyPlot;
pub use stanford::Stanford;
use svg::{Anchor, Svg};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A line (solid for the first series, each later one its own dash pattern).
    Line,
    /// A dashed line (never solid).
    Dashed,
    /// A solid line whatever its index (a family of solid lines beside a dashed one).
    Solid,
    /// Markers.
    Points,
}

/// One named series of (x, y) points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (an empty name has no legend entry).
    pub name: String,
    /// Points in data units.
    pub points: Vec<(f64, f64)>,
    /// Line or points.
    pub style: Style,
    /// The style index (colour, dash, marker, width); the series' position when `None`.
    pub index: Option<usize>,
}

impl Series {
    /// A series drawn as a line.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.into(),
            points,
            style: Style::Line,
            index: None,
        }
    }

    /// A series drawn as a solid line whatever its style index.
    pub fn solid(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            style: Style::Solid,
            ..Series::line(name, points)
        }
    }

    /// The dash pattern of this series drawn with style index `k` (lines only).
    fn dash(&self, k: usize) -> &'static str {
        match self.style {
            Style::Solid => "",
            s => style::dashes(k, s == Style::Dashed),
        }
    }

    /// A series drawn as a dashed line.
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            style: Style::Dashed,
            ..Series::line(name, points)
        }
    }

    /// A series drawn as markers.
    pub fn points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            style: Style::Points,
            ..Series::line(name, points)
        }
    }

    /// Shares the colour (and marker) of style index `i` (a model drawn in its data's colour).
    pub fn index(mut self, i: usize) -> Series {
        self.index = Some(i);
        self
    }
}

/// What every title of a run names: station, date, time system; and the run's first epoch for
/// clock-time axes.
#[derive(Debug, Clone)]
pub struct Frame {
    /// "TLSE · 2024-01-01 · GPST".
    pub subtitle: String,
    /// The first epoch of the run (value 0 of the clock axes).
    pub t0: Option<Epoch>,
    /// The time system of the clock axes.
    pub system: TimeSystem,
}

impl Frame {
    /// The frame of a run of `station` starting at `t0`, clock axes in `system`.
    pub fn new(station: &str, t0: Option<Epoch>, system: TimeSystem) -> Frame {
        let station = station.trim().to_uppercase();
        let station = if station.is_empty() {
            "unnamed station".to_string()
        } else {
            station
        };
        let date = t0.map(|t| {
            let c = t.to_system(system).calendar();
            format!("{:04}-{:02}-{:02}", c.year, c.month, c.day)
        });
        let subtitle = match date {
            Some(d) => format!("{station} · {d} · {}", axis::system_name(system)),
            None => format!("{station} · {}", axis::system_name(system)),
        };
        Frame {
            subtitle,
            t0,
            system,
        }
    }

    /// A frame that is not a station's run (the propagator's closed model).
    pub fn plain(subtitle: &str) -> Frame {
        Frame {
            subtitle: subtitle.to_string(),
            t0: None,
            system: TimeSystem::Gpst,
        }
    }

    /// The x axis of a time series whose values are seconds since [`Frame::t0`].
    pub fn clock_axis(&self) -> Axis {
        match self.t0 {
            Some(t0) => Axis::clock(t0, self.system),
            None => Axis::linear("time since the first epoch (s)"),
        }
    }
}

/// The time system of the clock axes, `--time-axis`.
pub fn parse_time_axis(text: &str) -> anyhow::Result<TimeSystem> {
    match text {
        "gpst" => Ok(TimeSystem::Gpst),
        "utc" => Ok(TimeSystem::Utc),
        other => bail!("--time-axis: unknown time system {other:?}: use gpst or utc"),
    }
}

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

/// A JSON array of strings (the `data-legend` attribute: names may hold any character).
pub(crate) fn json_list(items: impl Iterator<Item = String>) -> String {
    serde_json::Value::Array(items.map(serde_json::Value::String).collect()).to_string()
}

/// The plotting area in pixels and the data ranges it shows.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlotArea {
    pub left: f64,
    pub top: f64,
    pub width: f64,
    pub height: f64,
    pub xr: (f64, f64),
    pub yr: (f64, f64),
}

impl PlotArea {
    pub fn to_px(&self, x: &Axis, y: &Axis, p: (f64, f64)) -> (f64, f64) {
        (
            self.left + self.width * x.fraction(self.xr, p.0),
            self.top + self.height * (1.0 - y.fraction(self.yr, p.1)),
        )
    }
}

/// Grid, ticks, tick labels, axis labels and the box of the plotting area.
pub(crate) fn draw_frame(svg: &mut Svg, a: &PlotArea, x: &Axis, y: &Axis, step: Option<f64>) {
    let ticks = |axis: &Axis, r: (f64, f64)| match (step, &axis.kind) {
        (Some(s), axis::Kind::Linear) => {
            let first = (r.0 / s - 1e-9).ceil() as i64;
            let last = (r.1 / s + 1e-9).floor() as i64;
            let major = (first..=last)
                .map(|k| (k as f64 * s, axis::number_label(k as f64 * s, s)))
                .collect();
            (major, Vec::new())
        }
        _ => axis.ticks(r),
    };
    let (xt, xm) = ticks(x, a.xr);
    let (yt, ym) = ticks(y, a.yr);
    let bottom = a.top + a.height;
    let right = a.left + a.width;
    for v in &xm {
        let (px, _) = a.to_px(x, y, (*v, a.yr.0.max(f64::MIN_POSITIVE)));
        svg.line((px, a.top), (px, bottom), "#efefef", 1.0, "");
    }
    for v in &ym {
        let (_, py) = a.to_px(x, y, (a.xr.0.max(f64::MIN_POSITIVE), *v));
        svg.line((a.left, py), (right, py), "#efefef", 1.0, "");
    }
    for (v, label) in &xt {
        let (px, _) = a.to_px(x, y, (*v, a.yr.0.max(f64::MIN_POSITIVE)));
        if px < a.left - 0.5 || px > right + 0.5 {
            continue;
        }
        svg.line((px, a.top), (px, bottom), style::GRID, 1.0, "");
        svg.line((px, bottom), (px, bottom + 5.0), style::INK, 1.0, "");
        svg.text(
            (px, bottom + 19.0),
            label,
            style::TICK_PX,
            Anchor::Middle,
            "tick",
        );
    }
    for (v, label) in &yt {
        let (_, py) = a.to_px(x, y, (a.xr.0.max(f64::MIN_POSITIVE), *v));
        if py < a.top - 0.5 || py > bottom + 0.5 {
            continue;
        }
        svg.line((a.left, py), (right, py), style::GRID, 1.0, "");
        svg.line((a.left - 5.0, py), (a.left, py), style::INK, 1.0, "");
        svg.text(
            (a.left - 8.0, py + 4.0),
            label,
            style::TICK_PX,
            Anchor::End,
            "tick",
        );
    }
    svg.raw(&format!(
        r#"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="{}" stroke-width="1.2"/>"#,
        svg::px(a.left),
        svg::px(a.top),
        svg::px(a.width),
        svg::px(a.height),
        style::INK
    ));
    svg.raw("\n");
    svg.text(
        (a.left + 0.5 * a.width, bottom + 42.0),
        &x.label,
        style::AXIS_LABEL_PX,
        Anchor::Middle,
        "axis-label x",
    );
    svg.text_rotated(
        (a.left - 62.0, a.top + 0.5 * a.height),
        &y.label,
        style::AXIS_LABEL_PX,
        Anchor::Middle,
        "axis-label y",
        -90.0,
    );
}

/// Title and subtitle (station, date, time system).
pub(crate) fn draw_titles(svg: &mut Svg, title: &str, subtitle: &str) {
    svg.text(
        (style::MARGIN_PX[0], 24.0),
        title,
        style::TITLE_PX,
        Anchor::Start,
        "title",
    );
    svg.text(
        (style::MARGIN_PX[0], 44.0),
        subtitle,
        style::SUBTITLE_PX,
        Anchor::Start,
        "subtitle",
    );
}

/// A clip-path id that is the same for the same chart (output stays reproducible) and differs
/// between the charts of one HTML report.
pub(crate) fn clip_id(title: &str, subtitle: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in title.bytes().chain(subtitle.bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("clip{h:016x}")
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
