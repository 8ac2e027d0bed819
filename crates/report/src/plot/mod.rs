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

use std::path::Path;

use obs::{Epoch, TimeSystem};

mod area;
pub mod axis;
mod chart;
mod sky;
mod stanford;
pub mod style;
mod svg;

pub use axis::Axis;
pub use chart::Chart;
pub use sky::SkyPlot;
pub use stanford::Stanford;

/// Writes the horizontal and vertical Stanford-ESA diagrams of a position solution, `h` and
/// `v`, to `paths` (horizontal, vertical), titled "Stanford-ESA diagram, horizontal{what}" and
/// "..., vertical{what}".
pub fn write_position_stanford(
    (h, v): (&Stanford, &Stanford),
    paths: [&Path; 2],
    what: &str,
    frame: &Frame,
) -> anyhow::Result<()> {
    h.write(
        paths[0],
        &format!("Stanford-ESA diagram, horizontal{what}"),
        frame,
        "HPL (m)",
        "horizontal position error (m)",
        "HAL",
    )?;
    v.write(
        paths[1],
        &format!("Stanford-ESA diagram, vertical{what}"),
        frame,
        "VPL (m)",
        "|vertical position error| (m)",
        "VAL",
    )
}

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
        other => anyhow::bail!("--time-axis: unknown time system {other:?}: use gpst or utc"),
    }
}

/// A JSON array of strings (the `data-legend` attribute: names may hold any character).
pub(crate) fn json_list(items: impl Iterator<Item = String>) -> String {
    serde_json::Value::Array(items.map(serde_json::Value::String).collect()).to_string()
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
