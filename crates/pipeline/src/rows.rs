//! The output rows of `solve` and `live` as data: [`OutputRow`] (one epoch: time, status,
//! position, DOPs, formal σ, protection levels, errors against a truth) and [`Alarms`] (the
//! integrity columns `live` adds). Each row lists its columns once ([`Columns::cells`]); the
//! CSV records are written by the `csv` crate and the JSON objects by `serde_json` from the same
//! cells (docs/output.md: the columns, their units and sign conventions).

use obs::TimeSystem;
use serde::ser::{SerializeMap, Serializer};

use crate::run::Row;

pub use crate::alarms::{Alarms, LiveRow, LosCheck};

/// One value of a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// No value (an epoch without a solution, no truth): an empty CSV field, JSON `null`.
    Empty,
    /// Text (time, status, a satellite).
    Text(String),
    /// A count.
    Int(i64),
    /// A real number written with this many decimals.
    Fixed(f64, usize),
    /// A real number written with this many decimals in CSV, at full precision in JSON.
    Real(f64, usize),
    /// A yes/no flag: `1`/`0` in CSV, `true`/`false` in JSON.
    Flag(bool),
    /// Satellites: `;`-separated in CSV, an array of strings in JSON.
    List(Vec<String>),
}

impl Cell {
    /// A real number with `decimals`, or [`Cell::Empty`].
    fn fixed(v: Option<f64>, decimals: usize) -> Cell {
        v.map_or(Cell::Empty, |v| Cell::Fixed(v, decimals))
    }

    /// The CSV field.
    pub fn text(&self) -> String {
        match self {
            Cell::Empty => String::new(),
            Cell::Text(s) => s.clone(),
            Cell::Int(n) => n.to_string(),
            Cell::Fixed(v, d) | Cell::Real(v, d) => format!("{v:.d$}"),
            Cell::Flag(b) => u8::from(*b).to_string(),
            Cell::List(l) => l.join(";"),
        }
    }

    /// The JSON value: a number as written in CSV (its decimals), never NaN nor infinite (null).
    pub fn json(&self) -> serde_json::Value {
        use serde_json::Value;
        match self {
            Cell::Empty => Value::Null,
            Cell::Text(s) if s.is_empty() => Value::Null,
            Cell::Text(s) => Value::String(s.clone()),
            Cell::Int(n) => Value::from(*n),
            Cell::Fixed(..) => self
                .text()
                .parse::<f64>()
                .ok()
                .and_then(serde_json::Number::from_f64)
                .map_or(Value::Null, Value::Number),
            Cell::Real(v, _) => serde_json::Number::from_f64(*v).map_or(Value::Null, Value::Number),
            Cell::Flag(b) => Value::Bool(*b),
            Cell::List(l) => Value::Array(l.iter().map(|s| Value::String(s.clone())).collect()),
        }
    }
}

/// A row as named cells in the fixed column order of its file.
pub trait Columns {
    /// The columns (name, value), in order.
    fn cells(&self) -> Vec<(&'static str, Cell)>;
}

/// One epoch of `solve` (and the first columns of `live`), docs/output.md.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OutputRow {
    /// The epoch on the GPS clock, ISO 8601 with milliseconds ([`iso8601_ms`]).
    pub time_gpst: String,
    /// GPS week.
    pub week: i64,
    /// Seconds of the GPS week.
    pub tow_s: f64,
    /// Status word of the epoch ([`pvt::engine::EpochStatus::word`]).
    pub status: &'static str,
    /// The solution's columns, if the epoch was solved.
    pub solution: Option<SolutionColumns>,
    /// Whether the file has the error columns (a truth was given).
    pub with_truth: bool,
    /// East, north, up error against the truth (m): estimate minus truth.
    pub error_enu_m: Option<[f64; 3]>,
    /// The satellite excluded by the fault test.
    pub excluded: Option<String>,
    /// Lines of sight in view (before the mask and the checks).
    pub n_seen: usize,
}

/// The columns of a solved epoch.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolutionColumns {
    /// ECEF position (m).
    pub pos_ecef_m: [f64; 3],
    /// Geodetic latitude (deg, north positive).
    pub lat_deg: f64,
    /// Longitude (deg, east positive).
    pub lon_deg: f64,
    /// Ellipsoidal height (m).
    pub height_m: f64,
    /// Lines of sight used.
    pub n_sats: usize,
    /// Geometric, horizontal and vertical DOP.
    pub dop: [f64; 3],
    /// Formal σ of the east, north, up errors (m).
    pub sigma_enu_m: [f64; 3],
    /// Horizontal protection level (m).
    pub hpl_m: f64,
    /// Vertical protection level (m).
    pub vpl_m: f64,
}

impl OutputRow {
    /// The row of an engine result; `with_truth` adds the error columns.
    pub fn of(row: &Row, with_truth: bool) -> OutputRow {
        let r = &row.result;
        let t = r.time.to_system(TimeSystem::Gpst);
        let (week, tow_s) = t.gps_week_tow_s();
        let solution = r.solution.as_ref().map(|sol| SolutionColumns {
            pos_ecef_m: sol.pos_ecef_m,
            lat_deg: sol.geodetic.lat_rad.to_degrees(),
            lon_deg: sol.geodetic.lon_rad.to_degrees(),
            height_m: sol.geodetic.height_m,
            n_sats: sol.used.len(),
            dop: [sol.gdop, sol.hdop, sol.vdop],
            sigma_enu_m: sol.sigma_enu_m(),
            hpl_m: sol.hpl_m,
            vpl_m: sol.vpl_m,
        });
        let excluded = r
            .solution
            .as_ref()
            .and_then(|sol| sol.excluded)
            .and_then(|i| r.lines.get(i))
            .map(|l| l.sat.to_string());
        OutputRow {
            time_gpst: iso8601_ms(t),
            week,
            tow_s,
            status: r.status.word(),
            solution,
            with_truth,
            error_enu_m: row.error_enu_m,
            excluded,
            n_seen: r.lines.len(),
        }
    }

    /// The column names of a file (with the error columns when a truth is given).
    pub fn columns(with_truth: bool) -> Vec<&'static str> {
        let empty = OutputRow {
            with_truth,
            ..OutputRow::default()
        };
        empty.cells().into_iter().map(|(name, _)| name).collect()
    }
}

impl Columns for OutputRow {
    fn cells(&self) -> Vec<(&'static str, Cell)> {
        let s = self.solution.as_ref();
        let f = |v: Option<f64>, d| Cell::fixed(v, d);
        let mut c = vec![
            ("time_gpst", Cell::Text(self.time_gpst.clone())),
            ("week", Cell::Int(self.week)),
            ("tow_s", Cell::Fixed(self.tow_s, 3)),
            ("status", Cell::Text(self.status.into())),
            ("x_m", f(s.map(|s| s.pos_ecef_m[0]), 4)),
            ("y_m", f(s.map(|s| s.pos_ecef_m[1]), 4)),
            ("z_m", f(s.map(|s| s.pos_ecef_m[2]), 4)),
            ("lat_deg", f(s.map(|s| s.lat_deg), 9)),
            ("lon_deg", f(s.map(|s| s.lon_deg), 9)),
            ("height_m", f(s.map(|s| s.height_m), 4)),
            (
                "n_sats",
                s.map_or(Cell::Empty, |s| Cell::Int(s.n_sats as i64)),
            ),
            ("gdop", f(s.map(|s| s.dop[0]), 3)),
            ("hdop", f(s.map(|s| s.dop[1]), 3)),
            ("vdop", f(s.map(|s| s.dop[2]), 3)),
            ("sigma_e_m", f(s.map(|s| s.sigma_enu_m[0]), 4)),
            ("sigma_n_m", f(s.map(|s| s.sigma_enu_m[1]), 4)),
            ("sigma_u_m", f(s.map(|s| s.sigma_enu_m[2]), 4)),
            ("hpl_m", f(s.map(|s| s.hpl_m), 3)),
            ("vpl_m", f(s.map(|s| s.vpl_m), 3)),
        ];
        if self.with_truth {
            let e = self.error_enu_m;
            c.push(("err_e_m", f(e.map(|e| e[0]), 4)));
            c.push(("err_n_m", f(e.map(|e| e[1]), 4)));
            c.push(("err_u_m", f(e.map(|e| e[2]), 4)));
        }
        c.push((
            "excluded",
            self.excluded.clone().map_or(Cell::Empty, Cell::Text),
        ));
        c.push(("n_seen", Cell::Int(self.n_seen as i64)));
        c
    }
}

/// `t` as ISO 8601 with milliseconds, fixed width (`2024-01-01T12:00:00.000`, 23 characters):
/// the same number of decimals on every row (the epoch rounded to the nearest millisecond, as
/// `tow_s` is).
pub fn iso8601_ms(t: obs::Epoch) -> String {
    const NS_PER_MS: i64 = 1_000_000;
    let r = t.ns().rem_euclid(NS_PER_MS);
    let t = t.add_ns(if 2 * r >= NS_PER_MS {
        NS_PER_MS - r
    } else {
        -r
    });
    let c = t.calendar();
    let ns_per_s = obs::time::NS_PER_S;
    format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}",
        c.year,
        c.month,
        c.day,
        c.hour,
        c.minute,
        c.nanos_of_minute / ns_per_s,
        c.nanos_of_minute % ns_per_s / NS_PER_MS
    )
}

/// A row serialised as a map of its cells, in column order (`serde_json` writes one object).
pub struct Json<'a, T>(pub &'a T);

impl<T: Columns> serde::Serialize for Json<'_, T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let cells = self.0.cells();
        let mut map = serializer.serialize_map(Some(cells.len()))?;
        for (name, cell) in &cells {
            map.serialize_entry(name, &cell.json())?;
        }
        map.end()
    }
}

/// A row serialised as a sequence of its CSV fields (the `csv` crate writes one record).
pub struct Csv<'a, T>(pub &'a T);

impl<T: Columns> serde::Serialize for Csv<'_, T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let cells = self.0.cells();
        let mut seq = serializer.serialize_seq(Some(cells.len()))?;
        for (_, cell) in &cells {
            seq.serialize_element(&cell.text())?;
        }
        seq.end()
    }
}

/// One CSV record of `fields` (with its newline), written by the `csv` crate.
fn csv_record<T: serde::Serialize>(fields: &T) -> anyhow::Result<String> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.serialize(fields)?;
    let bytes = w
        .into_inner()
        .map_err(|e| anyhow::anyhow!("{}", e.error()))?;
    Ok(String::from_utf8(bytes)?)
}

/// The CSV header line of a row type (`names`: its columns).
pub fn csv_header(names: &[&str]) -> anyhow::Result<String> {
    csv_record(&names)
}

/// One CSV line (with its newline).
pub fn csv_line<T: Columns>(row: &T) -> anyhow::Result<String> {
    csv_record(&Csv(row))
}

/// One JSON object on a line (with its newline).
pub fn json_line<T: Columns>(row: &T) -> anyhow::Result<String> {
    let mut s = serde_json::to_string(&Json(row))?;
    s.push('\n');
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use obs::Sat;

    fn solved() -> OutputRow {
        OutputRow {
            time_gpst: "2024-01-01T12:00:00.000".into(),
            week: 2295,
            tow_s: 43_200.0,
            status: "ok",
            solution: Some(SolutionColumns {
                pos_ecef_m: [4_627_851.75, 119_640.1, 4_372_993.5],
                lat_deg: 43.560_7,
                lon_deg: 1.480_9,
                height_m: 207.25,
                n_sats: 14,
                dop: [1.5, 0.8, 1.25],
                sigma_enu_m: [0.5, 0.25, 1.0],
                hpl_m: 3.25,
                vpl_m: 5.5,
            }),
            with_truth: true,
            error_enu_m: Some([0.1, -0.2, f64::NAN]),
            excluded: None,
            n_seen: 20,
        }
    }

    #[test]
    fn csv_and_json_have_the_same_columns_in_order() {
        let r = solved();
        let names = OutputRow::columns(true);
        assert_eq!(names.len(), 24);
        let header = csv_header(&names).unwrap();
        assert!(header.starts_with("time_gpst,week,tow_s,status,x_m"));
        assert!(header.ends_with("err_u_m,excluded,n_seen\n"));
        let line = csv_line(&r).unwrap();
        assert_eq!(line.split(',').count(), names.len());
        assert!(line.starts_with("2024-01-01T12:00:00.000,2295,43200.000,ok,4627851.7500,"));
        let json: serde_json::Value = serde_json::from_str(&json_line(&r).unwrap()).unwrap();
        let obj = json.as_object().unwrap();
        assert_eq!(obj.len(), names.len());
        assert_eq!(obj["hpl_m"], serde_json::json!(3.25));
        // Integers as integers, keys in the column order.
        assert_eq!(obj["week"].as_i64(), Some(2295));
        assert_eq!(obj["n_sats"].as_i64(), Some(14));
        let line = json_line(&r).unwrap();
        assert!(
            line.starts_with(
                r#"{"time_gpst":"2024-01-01T12:00:00.000","week":2295,"tow_s":43200.0,"#
            ),
            "{line}"
        );
        // Never NaN in an output: a non-finite value is null.
        assert_eq!(obj["err_u_m"], serde_json::Value::Null);
        assert_eq!(obj["excluded"], serde_json::Value::Null);
    }

    #[test]
    fn an_unsolved_epoch_leaves_the_solution_columns_empty() {
        let r = OutputRow {
            solution: None,
            with_truth: false,
            ..solved()
        };
        let line = csv_line(&r).unwrap();
        assert_eq!(
            line,
            "2024-01-01T12:00:00.000,2295,43200.000,ok,,,,,,,,,,,,,,,,,20\n"
        );
    }

    #[test]
    fn live_alarms_follow_the_solve_columns() {
        let r = solved();
        let a = Alarms {
            fault_detected: Some(false),
            los: Some(LosCheck {
                monitored: 9,
                alarms: vec![
                    Sat::new(obs::Constellation::Gps, 5),
                    Sat::new(obs::Constellation::Galileo, 11),
                ],
                max_abs_normalised: Some(4.5),
            }),
            ..Alarms::default()
        };
        let line = csv_line(&LiveRow {
            row: &r,
            alarms: &a,
        })
        .unwrap();
        assert!(line.ends_with(",20,0,,,,,9,G05;E11,4.500\n"), "{line}");
    }

    #[test]
    fn the_time_has_milliseconds_on_every_row() {
        use obs::{Epoch, TimeSystem};
        let t = Epoch::parse_iso8601("2024-01-01T12:00:00", TimeSystem::Gpst).unwrap();
        assert_eq!(iso8601_ms(t), "2024-01-01T12:00:00.000");
        assert_eq!(iso8601_ms(t.add_ns(500_000_000)), "2024-01-01T12:00:00.500");
        // Rounded to the millisecond, carrying into the minute, the hour and the day.
        let before_midnight =
            Epoch::parse_iso8601("2023-12-31T23:59:59", TimeSystem::Gpst).unwrap();
        assert_eq!(
            iso8601_ms(before_midnight.add_ns(999_600_000)),
            "2024-01-01T00:00:00.000"
        );
        assert_eq!(iso8601_ms(t.add_ns(1_499_999)), "2024-01-01T12:00:00.001");
        assert_eq!(iso8601_ms(t.add_ns(-1)), "2024-01-01T12:00:00.000");
        assert_eq!(iso8601_ms(t).len(), 23);
    }
}
