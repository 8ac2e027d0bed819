//! Polar sky plots: north up, east right, the horizon a circle, elevation rings and azimuth
//! spokes labelled, each satellite's name at its highest point, classes of points drawn in
//! order (the rarest last, largest and on top, so that a few outliers over 24 h stay visible).
//!
//! Points are kept per class as 0.5° cells: memory does not grow with the file's length.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use anyhow::bail;

use super::area::draw_titles;
use super::svg::{Anchor, Svg};
use super::{style, Frame};

/// The cell size of the kept points (deg).
const CELL_DEG: f64 = 0.5;
/// Sky radius (px).
const RADIUS_PX: f64 = 225.0;
/// Class colours and marker radii (px), least to most severe.
const CLASS_STYLE: [(&str, f64); 5] = [
    ("#cfcfcf", 1.3),
    ("#56B4E9", 1.5),
    ("#E69F00", 3.6),
    ("#D55E00", 4.6),
    ("#000000", 5.0),
];

/// A sky plot being accumulated.
#[derive(Debug, Clone)]
pub struct SkyPlot {
    classes: Vec<(String, BTreeSet<(i16, i16)>, u64)>,
    /// Per satellite its lowest point (elevation, azimuth, rad): where its pass meets the
    /// horizon ring, labels spread around the sky instead of piling up at the zenith.
    labels: BTreeMap<String, (f64, f64)>,
}

impl SkyPlot {
    /// An empty sky plot with these classes (least severe first).
    pub fn new(class_names: &[String]) -> SkyPlot {
        SkyPlot {
            classes: class_names
                .iter()
                .map(|n| (n.clone(), BTreeSet::new(), 0))
                .collect(),
            labels: BTreeMap::new(),
        }
    }

    /// Adds a point of satellite `sat` in class `class` (non-finite angles are left out).
    pub fn add(&mut self, class: usize, sat: &str, azimuth_rad: f64, elevation_rad: f64) {
        if !(azimuth_rad.is_finite() && elevation_rad.is_finite()) {
            return;
        }
        let Some(c) = self.classes.get_mut(class) else {
            return;
        };
        let az = azimuth_rad.to_degrees().rem_euclid(360.0);
        let el = elevation_rad.to_degrees().clamp(-5.0, 90.0);
        c.1.insert((
            (az / CELL_DEG).floor() as i16,
            (el / CELL_DEG).floor() as i16,
        ));
        c.2 += 1;
        let e = self
            .labels
            .entry(sat.to_string())
            .or_insert((elevation_rad, azimuth_rad));
        if elevation_rad < e.0 {
            *e = (elevation_rad, azimuth_rad);
        }
    }

    /// Writes the sky plot (atomically, never over an input).
    pub fn write(&self, path: &Path, title: &str, frame: &Frame) -> anyhow::Result<()> {
        let text = self.render(title, frame)?;
        pipeline::output::write_atomically(path, text.as_bytes())
    }

    /// The SVG text.
    pub fn render(&self, title: &str, frame: &Frame) -> anyhow::Result<String> {
        if self.classes.iter().all(|c| c.2 == 0) {
            bail!("nothing to plot: no point in the sky");
        }
        let mut svg = Svg::new(style::WIDTH_PX, style::HEIGHT_PX);
        svg.data("kind", "sky");
        svg.data(
            "legend",
            &super::json_list(self.classes.iter().map(|c| c.0.clone())),
        );
        svg.data(
            "class-counts",
            &format!(
                "[{}]",
                self.classes
                    .iter()
                    .map(|c| c.2.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            ),
        );
        svg.data("satellites", &self.labels.len().to_string());
        let (cx, cy) = (
            style::MARGIN_PX[0] + RADIUS_PX + 20.0,
            62.0 + 22.0 + RADIUS_PX,
        );
        let at = |az_deg: f64, el_deg: f64| {
            let r = RADIUS_PX * (90.0 - el_deg) / 90.0;
            let a = az_deg.to_radians();
            (cx + r * a.sin(), cy - r * a.cos())
        };
        // Rings and spokes.
        for el in [0.0, 15.0, 30.0, 45.0, 60.0, 75.0] {
            let r = RADIUS_PX * (90.0 - el) / 90.0;
            let (w, colour) = if el == 0.0 {
                (1.5, style::INK)
            } else {
                (1.0, "#b0b0b0")
            };
            svg.circle((cx, cy), r, colour, w, "");
            if el > 0.0 {
                svg.text(
                    (cx + 3.0, cy - r + 12.0),
                    &format!("{el:.0}°"),
                    style::TICK_PX - 1.0,
                    Anchor::Start,
                    "tick",
                );
            }
        }
        for k in 0..12 {
            let az = f64::from(k) * 30.0;
            svg.line((cx, cy), at(az, 0.0), "#b0b0b0", 1.0, "");
            let label = match k {
                0 => "N".to_string(),
                3 => "E".to_string(),
                6 => "S".to_string(),
                9 => "W".to_string(),
                _ => format!("{az:.0}°"),
            };
            let r = RADIUS_PX + 16.0;
            let a = az.to_radians();
            svg.text(
                (cx + r * a.sin(), cy - r * a.cos() + 4.0),
                &label,
                if k % 3 == 0 {
                    style::AXIS_LABEL_PX
                } else {
                    style::TICK_PX
                },
                Anchor::Middle,
                "tick",
            );
        }
        // Classes, least severe first.
        for (i, (_, cells, _)) in self.classes.iter().enumerate() {
            let (colour, r, shape) = class_style(i);
            for &(a, e) in cells {
                let p = at(
                    (f64::from(a) + 0.5) * CELL_DEG,
                    (f64::from(e) + 0.5) * CELL_DEG,
                );
                if i >= 2 {
                    // The rare classes outlined, so that they stand out on any background.
                    svg.marker(p, shape, r + 1.2, style::INK);
                }
                svg.marker(p, shape, r, colour);
            }
        }
        // Satellite names where their passes are lowest; a name that would overlap one already
        // placed or a marker of the rare classes tries other offsets around that point,
        // nearest first, else is left out (named in the data attribute).
        let mut placed: Vec<(f64, f64, f64, f64)> = Vec::new();
        for (i, (_, cells, _)) in self.classes.iter().enumerate().skip(2) {
            let r = class_style(i).1 + 1.2;
            for &(a, e) in cells {
                let p = at(
                    (f64::from(a) + 0.5) * CELL_DEG,
                    (f64::from(e) + 0.5) * CELL_DEG,
                );
                placed.push((p.0 - r, p.1 - r, p.0 + r, p.1 + r));
            }
        }
        let mut left_out = Vec::new();
        let size = style::TICK_PX - 1.0;
        for (sat, (el, az)) in &self.labels {
            let p = at(az.to_degrees(), el.to_degrees().max(0.0));
            let w = sat.chars().count() as f64 * 0.62 * size;
            // Beside the point (right, left), then further above and below it (right, left,
            // centred).
            let mut offsets = vec![(4.0, -4.0), (4.0, 12.0), (-w - 4.0, -4.0), (-w - 4.0, 12.0)];
            for dy in [-18.0, 26.0, -32.0, 40.0, -46.0] {
                offsets.extend([(4.0, dy), (-w - 4.0, dy), (-0.5 * w, dy)]);
            }
            let spot = offsets
                .into_iter()
                .map(|(dx, dy)| (p.0 + dx, p.1 + dy))
                .find(|&(x, y)| {
                    !placed
                        .iter()
                        .any(|b| x < b.2 && x + w > b.0 && y - size < b.3 && y > b.1)
                });
            match spot {
                Some((x, y)) => {
                    placed.push((x, y - size, x + w, y));
                    svg.text((x, y), sat, size, Anchor::Start, "prn");
                }
                None => left_out.push(sat.clone()),
            }
        }
        svg.data("labels-left-out", &left_out.join(" "));
        // Legend at the right.
        let lx = cx + RADIUS_PX + 60.0;
        let mut ly = 110.0;
        for (i, (name, _, n)) in self.classes.iter().enumerate() {
            let (colour, r, shape) = class_style(i);
            svg.raw(r#"<g class="legend-entry">"#);
            svg.marker((lx + 8.0, ly - 4.0), shape, r.max(2.5), colour);
            svg.text(
                (lx + 22.0, ly),
                &format!("{name} (n = {n})"),
                style::LEGEND_PX,
                Anchor::Start,
                "legend",
            );
            svg.raw("</g>\n");
            ly += 22.0;
        }
        let notes = [
            "north up, east right;",
            "radius: 90° − elevation;",
            "satellite names where their",
            "pass is lowest; rarer classes",
            "drawn last, larger, on top",
        ];
        svg.text_lines((lx, ly + 10.0), &notes, style::TICK_PX, "note", 17.0);
        draw_titles(&mut svg, title, &frame.subtitle);
        Ok(svg.finish())
    }
}

/// Colour, marker radius (px) and shape of class `i` (the least severe a plain circle; classes
/// past the last style share it).
fn class_style(i: usize) -> (&'static str, f64, style::Marker) {
    let (colour, r) = CLASS_STYLE[i.min(CLASS_STYLE.len() - 1)];
    let shape = if i == 0 {
        style::Marker::Circle
    } else {
        style::marker(i)
    };
    (colour, r, shape)
}
