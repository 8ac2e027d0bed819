//! Stanford-ESA diagrams (as gLAB draws them): a 2-D histogram of (protection level, error) on
//! logarithmic axes with a logarithmic colour scale, the alert-limit lines, the diagonal, and the
//! regions nominal / MI / HMI / unavailable with their epoch counts.
//!
//! Accumulated epoch by epoch into fixed bins: memory does not grow with the file's length, and
//! batches pool their jobs' diagrams with [`Stanford::merge`]. The region counts come from the
//! exact values ([`pipeline::stats::RegionCounts`]), not from the bins.

use std::path::Path;

use anyhow::bail;

use super::area::{draw_frame, draw_titles, PlotArea};
use super::axis::Axis;
use super::svg::{self, Anchor, Svg};
use super::{style, Frame};
use pipeline::stats::{Region, RegionCounts};

/// Lowest decade of the bins (values below land in the first bin).
const DECADE_LO: i32 = -2;
/// Decades the bins cover (0.01 m to 10 km).
const DECADES: usize = 6;
/// Bins a decade.
const PER_DECADE: usize = 20;
const BINS: usize = DECADES * PER_DECADE;

/// A Stanford-ESA diagram being accumulated.
#[derive(Debug, Clone)]
pub struct Stanford {
    alert_limit_m: f64,
    counts: Vec<u32>,
    regions: RegionCounts,
    /// Largest and smallest positive value seen on either axis.
    max_m: f64,
    min_m: f64,
}

fn bin_of(v: f64) -> usize {
    if !(v > 0.0) {
        return 0;
    }
    let f = (v.log10() - f64::from(DECADE_LO)) * PER_DECADE as f64;
    if f < 0.0 {
        0
    } else {
        (f.floor() as usize).min(BINS - 1)
    }
}

fn bin_edge(i: usize) -> f64 {
    10f64.powf(f64::from(DECADE_LO) + i as f64 / PER_DECADE as f64)
}

impl Stanford {
    /// An empty diagram for alert limit `alert_limit_m`.
    pub fn new(alert_limit_m: f64) -> Stanford {
        Stanford {
            alert_limit_m,
            counts: vec![0; BINS * BINS],
            regions: RegionCounts::default(),
            max_m: 0.0,
            min_m: f64::INFINITY,
        }
    }

    /// Adds one epoch (non-finite values are left out).
    pub fn add(&mut self, pl_m: f64, error_m: f64) {
        if !(pl_m.is_finite() && error_m.is_finite()) {
            return;
        }
        let error_m = error_m.abs();
        self.regions.add(pl_m, error_m, self.alert_limit_m);
        let cell = bin_of(error_m) * BINS + bin_of(pl_m);
        self.counts[cell] = self.counts[cell].saturating_add(1);
        for v in [pl_m, error_m] {
            self.max_m = self.max_m.max(v);
            if v > 0.0 {
                self.min_m = self.min_m.min(v);
            }
        }
    }

    /// Adds another diagram's epochs (same alert limit).
    pub fn merge(&mut self, other: &Stanford) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a = a.saturating_add(*b);
        }
        self.regions.merge(&other.regions);
        self.max_m = self.max_m.max(other.max_m);
        self.min_m = self.min_m.min(other.min_m);
    }

    /// The region counts.
    pub fn regions(&self) -> RegionCounts {
        self.regions
    }

    /// Writes the diagram (atomically, never over an input).
    pub fn write(
        &self,
        path: &Path,
        title: &str,
        frame: &Frame,
        pl_label: &str,
        error_label: &str,
        al_name: &str,
    ) -> anyhow::Result<()> {
        let text = self.render(title, frame, pl_label, error_label, al_name)?;
        pipeline::output::write_atomically(path, text.as_bytes())
    }

    /// The SVG text; `al_name` names the alert limit ("HAL", "VAL").
    pub fn render(
        &self,
        title: &str,
        frame: &Frame,
        pl_label: &str,
        error_label: &str,
        al_name: &str,
    ) -> anyhow::Result<String> {
        let n = self.regions().total();
        if n == 0 {
            bail!("nothing to plot: no epoch with a protection level and an error");
        }
        let al = self.alert_limit_m;
        let lo_decade = (self.min_m.max(bin_edge(0)).log10().floor() as i32).max(DECADE_LO);
        let hi_decade = (self.max_m.max(2.0 * al).log10().ceil() as i32)
            .min(DECADE_LO + DECADES as i32)
            .max(lo_decade + 1);
        let (lo, hi) = (10f64.powi(lo_decade), 10f64.powi(hi_decade));
        let x = Axis::log(pl_label).range(lo, hi);
        let y = Axis::log(error_label).range(lo, hi);
        let [ml, _, mt, mb] = style::MARGIN_PX;
        let side = style::HEIGHT_PX - mt - mb;
        let area = PlotArea {
            left: ml,
            top: mt,
            width: side,
            height: side,
            xr: (lo, hi),
            yr: (lo, hi),
        };
        let height = style::HEIGHT_PX;
        let mut svg = Svg::new(style::WIDTH_PX, height);
        let counts = self.regions();
        svg.data("kind", "stanford");
        svg.data("x-label", pl_label);
        svg.data("y-label", error_label);
        svg.data("alert-limit-m", &format!("{al}"));
        svg.data("epochs", &n.to_string());
        for r in Region::ALL {
            svg.data(
                &format!("region-{}", r.name().to_lowercase()),
                &counts.of(r).to_string(),
            );
        }
        let to = |p: (f64, f64)| area.to_px(&x, &y, p);
        // Region shading (light tints of distinct lightness, named in the plot as well).
        let al_c = al.clamp(lo, hi);
        let shade: [(Region, Vec<(f64, f64)>, &str); 4] = [
            (
                Region::Nominal,
                vec![(lo, lo), (al_c, al_c), (al_c, lo)],
                "#ffffff",
            ),
            (
                Region::Misleading,
                vec![(lo, lo), (lo, al_c), (al_c, al_c)],
                "#fde3b5",
            ),
            (
                Region::Hazardous,
                vec![(lo, al_c), (lo, hi), (al_c, hi), (al_c, al_c)],
                "#f4a582",
            ),
            (
                Region::Unavailable,
                vec![(al_c, lo), (al_c, hi), (hi, hi), (hi, lo)],
                "#d9d9d9",
            ),
        ];
        for (_, poly, fill) in &shade {
            let pts: Vec<(f64, f64)> = poly.iter().map(|p| to(*p)).collect();
            svg.polygon(&pts, fill, 1.0);
        }
        draw_frame(&mut svg, &area, &x, &y, None);
        // The 2-D histogram, colour by log10(count).
        let cmax = self.counts.iter().copied().max().unwrap_or(1).max(2);
        let lc = f64::from(cmax).log10();
        // The drawn bins (px: x, y, width, height), which no label may hide.
        let mut cells: Vec<[f64; 4]> = Vec::new();
        for ey in 0..BINS {
            for px_ in 0..BINS {
                let c = self.counts[ey * BINS + px_];
                if c == 0 {
                    continue;
                }
                let (x0, x1) = (bin_edge(px_).max(lo), bin_edge(px_ + 1).min(hi));
                let (y0, y1) = (bin_edge(ey).max(lo), bin_edge(ey + 1).min(hi));
                if x1 <= x0 || y1 <= y0 {
                    continue;
                }
                let (a, b) = (to((x0, y1)), to((x1, y0)));
                let colour = style::sequential(f64::from(c).log10() / lc);
                let cell = [a.0, a.1, b.0 - a.0, b.1 - a.1];
                svg.raw(&format!(
                    r#"<rect class="bin" x="{}" y="{}" width="{}" height="{}" fill="{colour}"/>
"#,
                    svg::px(cell[0]),
                    svg::px(cell[1]),
                    svg::px(cell[2]),
                    svg::px(cell[3])
                ));
                cells.push(cell);
            }
        }
        // Diagonal and alert limits.
        svg.line(to((lo, lo)), to((hi, hi)), style::INK, 1.5, "");
        svg.line(to((al_c, lo)), to((al_c, hi)), style::INK, 1.5, "8 4");
        svg.line(to((lo, al_c)), to((hi, al_c)), style::INK, 1.5, "8 4");
        let (ax, _) = to((al_c, lo));
        // The limit named at the top of its vertical line, on a white ground (left of the
        // line, or right of it when the line is near the left edge).
        let text = format!("{al_name} = {al} m");
        let w = text.chars().count() as f64 * 0.6 * style::TICK_PX;
        let (x0, anchor) = if ax - ml > w + 10.0 {
            (ax - 5.0 - w, Anchor::End)
        } else {
            (ax + 5.0, Anchor::Start)
        };
        svg.raw(&format!(
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#ffffff" fill-opacity="0.9"/>"##,
            svg::px(x0 - 2.0),
            svg::px(mt + 3.0),
            svg::px(w + 4.0),
            svg::px(style::TICK_PX + 4.0)
        ));
        let tx = match anchor {
            Anchor::End => ax - 5.0,
            _ => ax + 5.0,
        };
        svg.text(
            (tx, mt + 3.0 + style::TICK_PX),
            &text,
            style::TICK_PX,
            anchor,
            "al",
        );
        // Region names with their counts, each inside its region on a white box that hides no
        // bin of the histogram nor the alert limit's name: the free place nearest to the
        // region's usual one (the one hiding fewest bins when none is free). A region narrower
        // than its label has it written upwards.
        let f = x.fraction((lo, hi), al_c);
        let mut obstacles = cells;
        obstacles.push([x0 - 2.0, mt + 3.0, w + 4.0, style::TICK_PX + 4.0]);
        for r in Region::ALL {
            let label = format!("{}: {}", r.name(), counts.of(r));
            let (w_px, h_px) = (
                label.chars().count() as f64 * 0.6 * style::LEGEND_PX + 6.0,
                style::LEGEND_PX + 5.0,
            );
            let upright = r == Region::Unavailable && (1.0 - f) * side < w_px + 8.0;
            let (bw, bh) = if upright { (h_px, w_px) } else { (w_px, h_px) };
            let (bu, bv) = (bw / side, bh / side);
            // The usual place: the box's lower-left corner in fractions of the plotting area.
            let usual = match r {
                Region::Nominal => (f - 0.02 - bu, 0.02),
                Region::Misleading => (0.03, 0.78 * f),
                Region::Hazardous => (0.03, 0.5 * (1.0 + f) - 0.5 * bv),
                _ => (0.5 * (1.0 + f) - 0.5 * bu, 0.02),
            };
            let m = 0.005;
            let fits = |u: f64, v: f64| {
                let (u1, v1) = (u + bu, v + bv);
                u >= m
                    && v >= m
                    && u1 <= 1.0 - m
                    && v1 <= 1.0 - m
                    && match r {
                        Region::Nominal => v1 <= u && u1 <= f - m,
                        Region::Misleading => v >= u1 && v1 <= f - m,
                        Region::Hazardous => v >= f + m && u1 <= f - m,
                        _ => u >= f + m,
                    }
            };
            let boxed = |u: f64, v: f64| [ml + u * side, mt + (1.0 - v - bv) * side, bw, bh];
            let hidden = |b: &[f64; 4]| {
                obstacles
                    .iter()
                    .filter(|c| {
                        b[0] < c[0] + c[2]
                            && c[0] < b[0] + b[2]
                            && b[1] < c[1] + c[3]
                            && c[1] < b[1] + b[3]
                    })
                    .count()
            };
            let mut best: Option<(usize, f64, [f64; 4])> = None;
            for i in 0..=100 {
                for j in 0..=100 {
                    let (u, v) = (i as f64 / 100.0, j as f64 / 100.0);
                    if !fits(u, v) {
                        continue;
                    }
                    let b = boxed(u, v);
                    let key = (hidden(&b), (u - usual.0).hypot(v - usual.1));
                    if best.is_none_or(|(h, d, _)| (key.0, key.1) < (h, d)) {
                        best = Some((key.0, key.1, b));
                    }
                }
            }
            let b = best.map_or_else(|| boxed(usual.0, usual.1), |(_, _, b)| b);
            svg.raw(&format!(
                r##"<rect class="label-box" x="{}" y="{}" width="{}" height="{}" fill="#ffffff" fill-opacity="0.85"/>"##,
                svg::px(b[0]),
                svg::px(b[1]),
                svg::px(b[2]),
                svg::px(b[3])
            ));
            if upright {
                svg.text_rotated(
                    (b[0] + style::LEGEND_PX, b[1] + b[3] - 3.0),
                    &label,
                    style::LEGEND_PX,
                    Anchor::Start,
                    "region",
                    -90.0,
                );
            } else {
                svg.text(
                    (b[0] + 3.0, b[1] + style::LEGEND_PX),
                    &label,
                    style::LEGEND_PX,
                    Anchor::Start,
                    "region",
                );
            }
        }
        // Colour bar.
        let bx = ml + side + 22.0;
        let steps = 40;
        for i in 0..steps {
            let v = i as f64 / steps as f64;
            let y0 = mt + side * (1.0 - (i + 1) as f64 / steps as f64);
            svg.rect(
                bx,
                y0,
                16.0,
                side / steps as f64 + 0.5,
                &style::sequential(v),
                None,
            );
        }
        svg.raw(&format!(
            r#"<rect x="{}" y="{}" width="16" height="{}" fill="none" stroke="{}"/>"#,
            svg::px(bx),
            svg::px(mt),
            svg::px(side),
            style::INK
        ));
        let mut k = 0;
        while 10f64.powi(k) <= f64::from(cmax) {
            let v = f64::from(k) / lc;
            let yy = mt + side * (1.0 - v);
            svg.line((bx + 16.0, yy), (bx + 21.0, yy), style::INK, 1.0, "");
            svg.text(
                (bx + 24.0, yy + 4.0),
                &format!("{}", 10u64.pow(k.unsigned_abs())),
                style::TICK_PX,
                Anchor::Start,
                "tick",
            );
            k += 1;
        }
        svg.text_rotated(
            (bx + 70.0, mt + 0.5 * side),
            "epochs per bin (log scale)",
            style::AXIS_LABEL_PX,
            Anchor::Middle,
            "axis-label c",
            -90.0,
        );
        // The region table.
        let tx = bx + 100.0;
        let mut ty = mt + 14.0;
        svg.text(
            (tx, ty),
            &format!("epochs: {n}"),
            style::LEGEND_PX,
            Anchor::Start,
            "table",
        );
        ty += 6.0;
        for r in Region::ALL {
            ty += 20.0;
            let c = counts.of(r);
            let pct = counts.share_pct(r).unwrap_or(0.0);
            svg.text(
                (tx, ty),
                &format!("{}: {c} ({pct:.2} %)", r.name()),
                style::LEGEND_PX,
                Anchor::Start,
                "table",
            );
        }
        let key = [
            "nominal: error ≤ PL < AL",
            "MI: PL < error < AL",
            "HMI: PL < AL ≤ error",
            "unavailable: PL ≥ AL",
            "bins: 20 a decade",
        ];
        svg.text_lines((tx, ty + 34.0), &key, style::TICK_PX, "table", 18.0);
        draw_titles(&mut svg, title, &frame.subtitle);
        Ok(svg.finish())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_counted_from_exact_values_and_pooled() {
        let mut a = Stanford::new(40.0);
        a.add(10.0, 1.0);
        a.add(10.0, 11.0);
        a.add(10.0, 45.0);
        a.add(50.0, 1.0);
        a.add(f64::NAN, 1.0);
        let mut b = Stanford::new(40.0);
        b.add(5.0, 0.0);
        b.merge(&a);
        assert_eq!(b.regions().counts, [2, 1, 1, 1]);
        let svg = b
            .render(
                "s",
                &Frame::plain("x"),
                "HPL (m)",
                "horizontal error (m)",
                "HAL",
            )
            .expect("renders");
        assert!(svg.contains(r#"data-region-mi="1""#));
    }
}
