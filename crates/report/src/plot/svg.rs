//! A minimal SVG writer: the few elements the charts need, text escaped, numbers rounded.

use std::fmt::Write as _;

use super::style;
use crate::markup::escape_all as escape;

/// An SVG document being written.
pub struct Svg {
    body: String,
    width_px: f64,
    height_px: f64,
    /// `data-*` attributes of the root element (what a test or a reader can check).
    data: Vec<(String, String)>,
}

/// A coordinate rounded to 0.1 px (finite by construction of the callers; 0 otherwise).
pub fn px(v: f64) -> String {
    if v.is_finite() {
        let r = (v * 10.0).round() / 10.0;
        if r == 0.0 {
            "0".into()
        } else {
            format!("{r}")
        }
    } else {
        "0".into()
    }
}

/// Text anchor.
#[derive(Debug, Clone, Copy)]
pub enum Anchor {
    /// Left aligned.
    Start,
    /// Centred.
    Middle,
    /// Right aligned.
    End,
}

impl Svg {
    /// An empty white document.
    pub fn new(width_px: f64, height_px: f64) -> Svg {
        let mut s = Svg {
            body: String::new(),
            width_px,
            height_px,
            data: Vec::new(),
        };
        s.rect(0.0, 0.0, width_px, height_px, "#ffffff", None);
        s
    }

    /// Adds a `data-NAME="value"` attribute to the root element.
    pub fn data(&mut self, name: &str, value: &str) {
        self.data.push((name.to_string(), value.to_string()));
    }

    /// Raw markup (already escaped).
    pub fn raw(&mut self, markup: &str) {
        self.body.push_str(markup);
    }

    /// A filled rectangle with an optional stroke.
    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, fill: &str, stroke: Option<&str>) {
        let _ = write!(
            self.body,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{fill}""#,
            px(x),
            px(y),
            px(w.max(0.0)),
            px(h.max(0.0))
        );
        if let Some(s) = stroke {
            let _ = write!(self.body, r#" stroke="{s}" stroke-width="1""#);
        }
        self.body.push_str("/>\n");
    }

    /// A straight line.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), stroke: &str, width: f64, dash: &str) {
        let _ = write!(
            self.body,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{stroke}" stroke-width="{width}"{}/>"#,
            px(a.0),
            px(a.1),
            px(b.0),
            px(b.1),
            dash_attr(dash)
        );
        self.body.push('\n');
    }

    /// A polyline.
    pub fn polyline(&mut self, points: &[(f64, f64)], stroke: &str, width: f64, dash: &str) {
        if points.len() < 2 {
            return;
        }
        let mut d = String::with_capacity(points.len() * 12);
        for (i, p) in points.iter().enumerate() {
            let _ = write!(
                d,
                "{}{} {}",
                if i == 0 { "M" } else { "L" },
                px(p.0),
                px(p.1)
            );
        }
        let _ = writeln!(
            self.body,
            r#"<path d="{d}" fill="none" stroke="{stroke}" stroke-width="{width}" stroke-linejoin="round"{}/>"#,
            dash_attr(dash)
        );
    }

    /// A closed filled polygon.
    pub fn polygon(&mut self, points: &[(f64, f64)], fill: &str, opacity: f64) {
        let mut d = String::new();
        for p in points {
            let _ = write!(d, "{},{} ", px(p.0), px(p.1));
        }
        let _ = writeln!(
            self.body,
            r#"<polygon points="{}" fill="{fill}" fill-opacity="{opacity}"/>"#,
            d.trim_end()
        );
    }

    /// A circle outline.
    pub fn circle(&mut self, c: (f64, f64), r: f64, stroke: &str, width: f64, dash: &str) {
        let _ = writeln!(
            self.body,
            r#"<circle cx="{}" cy="{}" r="{}" fill="none" stroke="{stroke}" stroke-width="{width}"{}/>"#,
            px(c.0),
            px(c.1),
            px(r),
            dash_attr(dash)
        );
    }

    /// A marker of `shape` centred at `c`.
    pub fn marker(&mut self, c: (f64, f64), shape: style::Marker, r: f64, colour: &str) {
        let (x, y) = c;
        let _ = match shape {
            style::Marker::Circle => write!(
                self.body,
                r#"<circle cx="{}" cy="{}" r="{}" fill="{colour}"/>"#,
                px(x),
                px(y),
                px(r)
            ),
            style::Marker::Square => write!(
                self.body,
                r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{colour}"/>"#,
                px(x - r),
                px(y - r),
                px(2.0 * r),
                px(2.0 * r)
            ),
            style::Marker::Triangle => write!(
                self.body,
                r#"<polygon points="{},{} {},{} {},{}" fill="{colour}"/>"#,
                px(x),
                px(y - 1.2 * r),
                px(x + 1.1 * r),
                px(y + 0.8 * r),
                px(x - 1.1 * r),
                px(y + 0.8 * r)
            ),
            style::Marker::Diamond => write!(
                self.body,
                r#"<polygon points="{},{} {},{} {},{} {},{}" fill="{colour}"/>"#,
                px(x),
                px(y - 1.3 * r),
                px(x + 1.3 * r),
                px(y),
                px(x),
                px(y + 1.3 * r),
                px(x - 1.3 * r),
                px(y)
            ),
            style::Marker::Cross => write!(
                self.body,
                r#"<path d="M{} {}L{} {}M{} {}L{} {}" stroke="{colour}" stroke-width="1.5"/>"#,
                px(x - r),
                px(y - r),
                px(x + r),
                px(y + r),
                px(x - r),
                px(y + r),
                px(x + r),
                px(y - r)
            ),
            style::Marker::Plus => write!(
                self.body,
                r#"<path d="M{} {}L{} {}M{} {}L{} {}" stroke="{colour}" stroke-width="1.5"/>"#,
                px(x - 1.2 * r),
                px(y),
                px(x + 1.2 * r),
                px(y),
                px(x),
                px(y - 1.2 * r),
                px(x),
                px(y + 1.2 * r)
            ),
        };
        self.body.push('\n');
    }

    /// Text at `p`; `class` names it for the tests (`title`, `axis-label`, `tick`, `legend`).
    pub fn text(&mut self, p: (f64, f64), text: &str, size_px: f64, anchor: Anchor, class: &str) {
        self.text_rotated(p, text, size_px, anchor, class, 0.0);
    }

    /// Lines of text from `p` down, left aligned, `step_px` apart.
    pub fn text_lines(
        &mut self,
        p: (f64, f64),
        lines: &[&str],
        size_px: f64,
        class: &str,
        step_px: f64,
    ) {
        let mut y = p.1;
        for line in lines {
            self.text((p.0, y), line, size_px, Anchor::Start, class);
            y += step_px;
        }
    }

    /// Text rotated by `deg` about its anchor point.
    pub fn text_rotated(
        &mut self,
        p: (f64, f64),
        text: &str,
        size_px: f64,
        anchor: Anchor,
        class: &str,
        deg: f64,
    ) {
        let a = match anchor {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        };
        let rotate = if deg == 0.0 {
            String::new()
        } else {
            format!(
                r#" transform="rotate({} {} {})""#,
                px(deg),
                px(p.0),
                px(p.1)
            )
        };
        let _ = writeln!(
            self.body,
            r#"<text class="{class}" x="{}" y="{}" font-size="{size_px}" text-anchor="{a}" fill="{}"{rotate}>{}</text>"#,
            px(p.0),
            px(p.1),
            style::INK,
            escape(text)
        );
    }

    /// The document's text.
    pub fn finish(self) -> String {
        let mut s = String::with_capacity(self.body.len() + 400);
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{}""#,
            style::FONT,
            w = px(self.width_px),
            h = px(self.height_px),
        );
        for (k, v) in &self.data {
            let _ = write!(s, r#" data-{k}="{}""#, escape(v));
        }
        s.push_str(">\n");
        s.push_str(&self.body);
        s.push_str("</svg>\n");
        s
    }
}

fn dash_attr(dash: &str) -> String {
    if dash.is_empty() {
        String::new()
    } else {
        format!(r#" stroke-dasharray="{dash}""#)
    }
}
