//! The plotting area of a chart: its pixels and data ranges, grid, ticks and labels, titles.

use super::axis::{self, Axis};
use super::style;
use super::svg::{self, Anchor, Svg};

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
