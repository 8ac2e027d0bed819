//! The one plotting style of the project: sizes, fonts, colours, dash patterns and markers.
//!
//! Colours are the Okabe-Ito palette (safe for colour-blind readers); every series also has its
//! own dash pattern, marker and line width, so that a grey-scale print still tells them apart
//! and a line drawn over an equal one leaves the one below visible.

/// Chart width (px).
pub const WIDTH_PX: f64 = 900.0;
/// Height of the plotting area with its axes and title, without the legend (px).
pub const HEIGHT_PX: f64 = 560.0;
/// Font families, the first one installed wins.
pub const FONT: &str = "DejaVu Sans, Liberation Sans, Arial, Helvetica, sans-serif";
/// Title font size (px).
pub const TITLE_PX: f64 = 17.0;
/// Subtitle (station, date, time system) font size (px).
pub const SUBTITLE_PX: f64 = 13.0;
/// Axis label font size (px).
pub const AXIS_LABEL_PX: f64 = 14.0;
/// Tick label font size (px).
pub const TICK_PX: f64 = 12.0;
/// Legend font size (px).
pub const LEGEND_PX: f64 = 12.0;
/// Margins around the plotting area (px): left, right, top, bottom.
pub const MARGIN_PX: [f64; 4] = [84.0, 30.0, 62.0, 58.0];
/// Height of one legend row (px).
pub const LEGEND_ROW_PX: f64 = 20.0;
/// Width of one legend column (px).
pub const LEGEND_COLUMN_PX: f64 = 270.0;
/// Grid line colour.
pub const GRID: &str = "#d9d9d9";
/// Axis and text colour.
pub const INK: &str = "#000000";

/// Okabe-Ito colours ordered so that neighbours differ in lightness too.
const COLOURS: [&str; 8] = [
    "#000000", "#E69F00", "#0072B2", "#D55E00", "#009E73", "#56B4E9", "#CC79A7", "#7f7f7f",
];
/// Dash patterns (SVG `stroke-dasharray`, px) of lines drawn as lines.
const SOLID_DASHES: [&str; 8] = [
    "", "9 4", "2 3", "12 3 3 3", "5 2", "1 2", "14 4", "6 3 1 3",
];
/// Dash patterns of lines drawn as dashed (never solid).
const DASHED_DASHES: [&str; 8] = ["7 4", "3 3", "12 4", "8 3 2 3", "4 2", "10 2", "2 2", "6 6"];
/// Line widths: the first series widest, so that one drawn over it leaves it visible.
const WIDTHS_PX: [f64; 4] = [3.2, 2.2, 1.6, 1.2];

/// Marker shapes of point series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Filled square.
    Square,
    /// Filled triangle.
    Triangle,
    /// Filled diamond.
    Diamond,
    /// Cross (x).
    Cross,
    /// Plus (+).
    Plus,
}

const MARKERS: [Marker; 6] = [
    Marker::Circle,
    Marker::Square,
    Marker::Triangle,
    Marker::Diamond,
    Marker::Cross,
    Marker::Plus,
];

/// The colour of series `i`.
pub fn colour(i: usize) -> &'static str {
    COLOURS[i % COLOURS.len()]
}

/// The dash pattern of series `i` (`dashed`: never the solid one).
pub fn dashes(i: usize, dashed: bool) -> &'static str {
    if dashed {
        DASHED_DASHES[i % DASHED_DASHES.len()]
    } else {
        SOLID_DASHES[i % SOLID_DASHES.len()]
    }
}

/// The line width of series `i` (px).
pub fn width_px(i: usize) -> f64 {
    WIDTHS_PX[i.min(WIDTHS_PX.len() - 1)]
}

/// The marker of series `i`.
pub fn marker(i: usize) -> Marker {
    MARKERS[i % MARKERS.len()]
}

/// The sequential colour map of the 2-D histograms (viridis, dark to light: its lightness grows
/// monotonically, so it survives grey-scale printing), `f` in [0, 1].
pub fn sequential(f: f64) -> String {
    const STOPS: [(f64, [u8; 3]); 6] = [
        (0.0, [68, 1, 84]),
        (0.2, [65, 68, 135]),
        (0.4, [42, 120, 142]),
        (0.6, [34, 168, 132]),
        (0.8, [122, 209, 81]),
        (1.0, [253, 231, 37]),
    ];
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut rgb = STOPS[STOPS.len() - 1].1;
    for w in STOPS.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if f <= b {
            let t = (f - a) / (b - a);
            for k in 0..3 {
                rgb[k] =
                    (f64::from(ca[k]) + t * (f64::from(cb[k]) - f64::from(ca[k]))).round() as u8;
            }
            break;
        }
    }
    format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2])
}
