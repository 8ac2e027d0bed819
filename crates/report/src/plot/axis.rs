//! Axes: linear, logarithmic, clock time and categories; their ranges, ticks and tick labels.

use obs::{Epoch, TimeSystem};

/// How an axis maps its values.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// Linear.
    Linear,
    /// Base-10 logarithmic (values ≤ 0 are not drawn).
    Log,
    /// Clock time: values are seconds since `t0`, labelled as the time of day in `system`.
    Clock {
        /// The epoch of value 0.
        t0: Epoch,
        /// The time system of the labels.
        system: TimeSystem,
    },
    /// One tick per category at values 0, 1, 2, ...
    Categories(Vec<String>),
}

/// One axis: its label (with its unit), kind and optional fixed range.
#[derive(Debug, Clone)]
pub struct Axis {
    /// The label, with its unit in parentheses.
    pub label: String,
    /// Mapping.
    pub kind: Kind,
    /// A fixed range, else from the data.
    pub range: Option<(f64, f64)>,
    /// A data range of non-negative values starts at 0.
    pub from_zero: bool,
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: &str) -> Axis {
        Axis {
            label: label.to_string(),
            kind: Kind::Linear,
            range: None,
            from_zero: false,
        }
    }

    /// A logarithmic axis.
    pub fn log(label: &str) -> Axis {
        Axis {
            kind: Kind::Log,
            ..Axis::linear(label)
        }
    }

    /// A clock-time axis: values are seconds since `t0`; labelled "time (GPST)" or "time (UTC)".
    pub fn clock(t0: Epoch, system: TimeSystem) -> Axis {
        Axis {
            label: format!("time ({})", system_name(system)),
            kind: Kind::Clock { t0, system },
            range: None,
            from_zero: false,
        }
    }

    /// A category axis (one tick per name, at 0, 1, 2, ...).
    pub fn categories(label: &str, names: Vec<String>) -> Axis {
        let n = names.len().max(1) as f64;
        Axis {
            range: Some((-0.5, n - 0.5)),
            kind: Kind::Categories(names),
            ..Axis::linear(label)
        }
    }

    /// Starts the axis at 0 when every value is non-negative.
    pub fn from_zero(mut self) -> Axis {
        self.from_zero = true;
        self
    }

    /// A fixed range.
    pub fn range(mut self, lo: f64, hi: f64) -> Axis {
        self.range = Some((lo, hi));
        self
    }

    /// Whether value `v` can be drawn on this axis.
    pub fn accepts(&self, v: f64) -> bool {
        v.is_finite() && (self.kind != Kind::Log || v > 0.0)
    }

    /// The drawn range for data in [lo, hi].
    pub fn resolve(&self, lo: f64, hi: f64) -> (f64, f64) {
        if let Some(r) = self.range {
            return r;
        }
        match self.kind {
            Kind::Log => {
                let (lo, hi) = if lo > 0.0 && hi >= lo {
                    (lo, hi)
                } else {
                    (1.0, 10.0)
                };
                let a = lo.log10().floor();
                let b = hi.log10().ceil().max(a + 1.0);
                (10f64.powf(a), 10f64.powf(b))
            }
            Kind::Clock { .. } => {
                if hi > lo {
                    (lo, hi)
                } else {
                    (lo - 30.0, lo + 30.0)
                }
            }
            _ => {
                let lo = if self.from_zero && lo >= 0.0 { 0.0 } else { lo };
                padded(lo, hi, self.from_zero)
            }
        }
    }

    /// Position in [0, 1] of `v` on the range.
    pub fn fraction(&self, (lo, hi): (f64, f64), v: f64) -> f64 {
        match self.kind {
            Kind::Log => (v.log10() - lo.log10()) / (hi.log10() - lo.log10()),
            _ => (v - lo) / (hi - lo),
        }
    }

    /// Major ticks (value, label) and minor tick values within the range.
    pub fn ticks(&self, (lo, hi): (f64, f64)) -> (Vec<(f64, String)>, Vec<f64>) {
        match &self.kind {
            Kind::Linear => {
                let step = nice_step((hi - lo) / 6.0);
                let ticks = multiples(lo, hi, step)
                    .into_iter()
                    .map(|v| (v, number_label(v, step)))
                    .collect();
                (ticks, Vec::new())
            }
            Kind::Log => log_ticks(lo, hi),
            Kind::Clock { t0, system } => (clock_ticks(*t0, *system, lo, hi), Vec::new()),
            Kind::Categories(names) => {
                // At most ~14 labels; the others keep a minor tick.
                let every = names.len().div_ceil(14).max(1);
                let mut major = Vec::new();
                let mut minor = Vec::new();
                for (i, n) in names.iter().enumerate() {
                    if i % every == 0 {
                        major.push((i as f64, n.clone()));
                    } else {
                        minor.push(i as f64);
                    }
                }
                (major, minor)
            }
        }
    }
}

/// "GPST", "UTC", ...
pub fn system_name(system: TimeSystem) -> &'static str {
    match system {
        TimeSystem::Utc => "UTC",
        TimeSystem::Gst => "GST",
        TimeSystem::Bdt => "BDT",
        TimeSystem::Glonasst => "GLONASST",
        _ => "GPST",
    }
}

/// Data range with a little padding; a degenerate range is widened.
fn padded(lo: f64, hi: f64, from_zero: bool) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 {
        let below = if from_zero && lo == 0.0 {
            0.0
        } else {
            0.04 * span
        };
        (lo - below, hi + 0.04 * span)
    } else {
        let d = lo.abs().max(1.0) * 0.5;
        if from_zero && lo >= 0.0 {
            (0.0, lo + d)
        } else {
            (lo - d, hi + d)
        }
    }
}

/// The 1-2-5 step nearest above `raw`.
pub fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let k = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    k * p
}

/// Multiples of `step` within [lo, hi].
fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    if last < first || last - first > 1000 {
        return Vec::new();
    }
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label with the decimals the step needs; never "-0".
pub fn number_label(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let text = format!("{v:.decimals$}");
    // "-0.0", "-0.00": a zero that rounding made negative.
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_string()
    } else {
        text
    }
}

fn log_ticks(lo: f64, hi: f64) -> (Vec<(f64, String)>, Vec<f64>) {
    let a = lo.log10().floor() as i32;
    let b = hi.log10().ceil() as i32;
    let mut major = Vec::new();
    let mut minor = Vec::new();
    for k in a..=b {
        let v = 10f64.powi(k);
        if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
            let label = if k < 0 {
                format!("{v:.*}", (-k) as usize)
            } else {
                format!("{v:.0}")
            };
            major.push((v, label));
        }
        for m in 2..10 {
            let w = v * f64::from(m);
            if w > lo && w < hi {
                // Few decades: 2 and 5 labelled too.
                if b - a <= 2 && (m == 2 || m == 5) {
                    let label = if k < 0 {
                        format!("{w:.*}", (-k) as usize)
                    } else {
                        format!("{w:.0}")
                    };
                    major.push((w, label));
                } else {
                    minor.push(w);
                }
            }
        }
    }
    (major, minor)
}

/// Clock-time steps (s).
const CLOCK_STEPS_S: [f64; 17] = [
    1.0, 2.0, 5.0, 10.0, 15.0, 30.0, 60.0, 120.0, 300.0, 600.0, 900.0, 1800.0, 3600.0, 7200.0,
    10800.0, 21600.0, 43200.0,
];

fn clock_ticks(t0: Epoch, system: TimeSystem, lo: f64, hi: f64) -> Vec<(f64, String)> {
    let span = hi - lo;
    let step = CLOCK_STEPS_S
        .iter()
        .copied()
        .find(|s| span / s <= 8.0)
        .unwrap_or(86400.0);
    // Seconds of day of t0 in the label system.
    let c = t0.to_system(system).calendar();
    let sod0 = f64::from(c.hour * 3600 + c.minute * 60) + c.nanos_of_minute as f64 / 1e9;
    let first = ((sod0 + lo) / step - 1e-9).ceil() as i64;
    let last = ((sod0 + hi) / step + 1e-9).floor() as i64;
    let mut out = Vec::new();
    if last < first || last - first > 100 {
        return out;
    }
    for k in first..=last {
        let sod = k as f64 * step;
        let day = (sod / 86400.0).floor();
        let s = (sod - day * 86400.0).round() as i64;
        let (h, m, sec) = (s / 3600, (s / 60) % 60, s % 60);
        let mut label = if step < 60.0 {
            format!("{h:02}:{m:02}:{sec:02}")
        } else {
            format!("{h:02}:{m:02}")
        };
        if day >= 1.0 {
            label = format!("+{}d {label}", day as i64);
        }
        out.push((sod - sod0, label));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_never_negative_zero() {
        assert_eq!(number_label(-0.00001, 0.1), "0.0");
        assert_eq!(number_label(-0.2, 0.1), "-0.2");
        assert_eq!(number_label(25.0, 5.0), "25");
    }

    #[test]
    fn clock_ticks_are_times_of_day() {
        let t0 = Epoch::parse_iso8601("2024-01-01T12:00:00", TimeSystem::Gpst).expect("time");
        let ticks = clock_ticks(t0, TimeSystem::Gpst, 0.0, 900.0);
        assert_eq!(ticks.first().map(|t| t.1.as_str()), Some("12:00"));
        assert!(ticks.iter().any(|t| t.1 == "12:10"));
        // UTC is 18 s behind GPST in 2024: the first whole minute after t0 is 11:59:42 GPST + 18 s.
        let utc = clock_ticks(t0, TimeSystem::Utc, 0.0, 900.0);
        assert_eq!(utc.first().map(|t| t.1.as_str()), Some("12:00"));
        assert!((utc[0].0 - 18.0).abs() < 1e-6, "{utc:?}");
    }

    #[test]
    fn log_range_is_whole_decades() {
        let a = Axis::log("τ (s)");
        assert_eq!(a.resolve(3.0, 8000.0), (1.0, 10000.0));
    }
}
