//! The summary table of a batch: one row a job, as CSV (`summary.csv`, `timings.csv`) and on
//! screen, filled column by column by name; the columns every batch has.

use std::fmt::Write as _;

use super::Job;

/// A summary table: the CSV file has every column, the screen the `screen` ones.
pub struct Table {
    /// Column names.
    pub columns: Vec<&'static str>,
    /// Columns shown on screen (the rest only in the CSV).
    pub screen: Vec<&'static str>,
    /// One row a job, a cell a column.
    pub rows: Vec<Vec<String>>,
}

/// One row of a summary table, filled by column name.
pub struct Row<'a> {
    columns: &'a [&'static str],
    cells: Vec<String>,
}

impl<'a> Row<'a> {
    /// An empty row of `columns`.
    pub fn new(columns: &'a [&'static str]) -> Row<'a> {
        Row {
            columns,
            cells: vec![String::new(); columns.len()],
        }
    }

    /// Sets the cell of `column` (a name not in the table is ignored).
    pub fn set(&mut self, column: &str, value: impl Into<String>) {
        if let Some(i) = self.columns.iter().position(|c| *c == column) {
            self.cells[i] = value.into();
        }
    }

    /// The cells of the columns `range` (indices into the columns).
    pub fn cells_mut(&mut self, range: std::ops::Range<usize>) -> &mut [String] {
        &mut self.cells[range]
    }
}

/// What the columns every batch summary has come from, for a job that ran.
pub struct JobInfo<'a> {
    /// Its observation header (station, day).
    pub header: &'a obs::ObsHeader,
    /// Its wall-clock time (s).
    pub seconds: f64,
}

/// The station of a row: the marker name, else the first four characters of the file name
/// (RINEX 3 long names and RINEX 2 both start with the 4-character marker), upper case.
fn station(job: &Job, marker: &str) -> String {
    if marker.trim().is_empty() {
        job.name.chars().take(4).collect::<String>().to_uppercase()
    } else {
        marker.trim().to_uppercase()
    }
}

/// The rows of a batch summary of `columns`: per job `input` and `station`; a failed job
/// `result` "failed" and its `error`; a job that ran `day`, `seconds` (from `info`), `result`
/// "ok", and what `fill` sets.
pub fn summary_rows<R>(
    jobs: &[Job],
    reports: &[anyhow::Result<R>],
    columns: &[&'static str],
    info: fn(&R) -> JobInfo<'_>,
    mut fill: impl FnMut(&Job, &R, &mut Row<'_>),
) -> Vec<Vec<String>> {
    let mut rows = Vec::with_capacity(jobs.len());
    for (job, report) in jobs.iter().zip(reports) {
        let mut row = Row::new(columns);
        row.set("input", job.name.clone());
        match report {
            Err(e) => {
                row.set("station", station(job, ""));
                row.set("result", "failed");
                row.set("error", format!("{e:#}"));
            }
            Ok(r) => {
                let i = info(r);
                row.set("station", station(job, &i.header.marker_name));
                if let Some(t) = i.header.time_of_first_obs {
                    row.set("day", day_of_year(t));
                }
                row.set("seconds", cell(Some(i.seconds), 2));
                row.set("result", "ok");
                fill(job, r, &mut row);
            }
        }
        rows.push(row.cells);
    }
    rows
}

/// Columns that change from one run of the same inputs to the next (wall time): kept out of
/// `summary.csv`, which is byte-identical across runs, and written to `timings.csv`.
const VOLATILE: [&str; 1] = ["seconds"];

/// The cell of a statistic that has nothing to be computed from (no solved epoch, no truth).
pub const NOT_AVAILABLE: &str = "n/a";

impl Table {
    /// The CSV text (cells with commas or quotes quoted) of every column but the volatile ones.
    pub fn csv(&self) -> String {
        self.csv_of(|c| !VOLATILE.contains(&c))
    }

    /// `input` and the volatile columns (wall time), `None` when the table has none.
    pub fn timings_csv(&self) -> Option<String> {
        self.columns
            .iter()
            .any(|c| VOLATILE.contains(c))
            .then(|| self.csv_of(|c| c == "input" || VOLATILE.contains(&c)))
    }

    fn csv_of(&self, keep: impl Fn(&str) -> bool) -> String {
        let kept: Vec<usize> = (0..self.columns.len())
            .filter(|&i| keep(self.columns[i]))
            .collect();
        let quote = |c: &str| {
            if c.contains([',', '"', '\n']) {
                format!("\"{}\"", c.replace('"', "\"\"").replace('\n', " "))
            } else {
                c.to_string()
            }
        };
        let names: Vec<&str> = kept.iter().map(|&i| self.columns[i]).collect();
        let mut s = names.join(",");
        s.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = kept
                .iter()
                .map(|&i| quote(row.get(i).map_or("", String::as_str)))
                .collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// The screen columns, aligned; long cells are cut.
    pub fn text(&self) -> String {
        const MAX: usize = 48;
        let idx: Vec<usize> = self
            .screen
            .iter()
            .filter_map(|c| self.columns.iter().position(|x| x == c))
            .collect();
        let cut = |c: &str| {
            if c.chars().count() > MAX {
                format!("{}…", c.chars().take(MAX - 1).collect::<String>())
            } else {
                c.to_string()
            }
        };
        let cells: Vec<Vec<String>> =
            std::iter::once(idx.iter().map(|&i| self.columns[i].to_string()).collect())
                .chain(self.rows.iter().map(|r| {
                    idx.iter()
                        .map(|&i| cut(r.get(i).map_or("", |c| c)))
                        .collect()
                }))
                .collect();
        let widths: Vec<usize> = (0..idx.len())
            .map(|k| {
                cells
                    .iter()
                    .map(|r| r[k].chars().count())
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut s = String::new();
        for row in &cells {
            let line: Vec<String> = row
                .iter()
                .zip(&widths)
                .map(|(c, w)| format!("{c:<w$}"))
                .collect();
            let _ = writeln!(s, "{}", line.join("  ").trim_end());
        }
        s
    }
}

/// A number cell: fixed decimals, empty when absent or not finite.
pub fn cell(x: Option<f64>, decimals: usize) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.decimals$}"),
        _ => String::new(),
    }
}

/// `YYYY-DDD` of an epoch (the IGS way of naming a station-day).
pub fn day_of_year(t: obs::Epoch) -> String {
    let c = t.calendar();
    let leap = |y: i32| (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    const BEFORE: [u32; 12] = [0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334];
    let month = c.month.clamp(1, 12) as usize;
    let doy = BEFORE[month - 1] + c.day + u32::from(month > 2 && leap(c.year));
    format!("{:04}-{doy:03}", c.year)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_csv_leaves_the_wall_times_to_timings_csv() {
        let t = Table {
            columns: vec!["input", "seconds", "result"],
            screen: vec!["input"],
            rows: vec![vec!["a".into(), "1.25".into(), "ok".into()]],
        };
        assert_eq!(t.csv(), "input,result\na,ok\n");
        assert_eq!(t.timings_csv().as_deref(), Some("input,seconds\na,1.25\n"));
    }

    #[test]
    fn days_of_year() {
        let t = |y, m, d| {
            obs::Epoch::from_calendar(
                obs::time::Calendar::midnight(y, m, d),
                obs::TimeSystem::Gpst,
            )
            .expect("valid")
        };
        assert_eq!(day_of_year(t(2023, 1, 1)), "2023-001");
        assert_eq!(day_of_year(t(2024, 7, 8)), "2024-190");
        assert_eq!(day_of_year(t(2022, 6, 8)), "2022-159");
        assert_eq!(day_of_year(t(2024, 12, 31)), "2024-366");
    }

    #[test]
    fn csv_quotes_and_text_aligns() {
        let t = Table {
            columns: vec!["a", "b", "c"],
            screen: vec!["a", "c"],
            rows: vec![vec!["1".into(), "x,y".into(), "long".into()]],
        };
        assert_eq!(t.csv(), "a,b,c\n1,\"x,y\",long\n");
        assert_eq!(t.text(), "a  c\n1  long\n");
    }

    #[test]
    fn summary_rows_fill_the_common_columns_by_name() {
        let jobs = [
            Job {
                input: "a/nist0010.23o".into(),
                name: "nist0010.23o".into(),
            },
            Job {
                input: "b/x.rnx".into(),
                name: "x".into(),
            },
            Job {
                input: "c/ZIMM.rnx".into(),
                name: "ZIMM".into(),
            },
        ];
        let mut named = obs::ObsHeader::new_v3();
        named.marker_name = " tlse ".into();
        let mut unnamed = obs::ObsHeader::new_v3();
        unnamed.time_of_first_obs =
            obs::Epoch::parse_iso8601("2023-01-01T00:00:00", obs::TimeSystem::Gpst);
        let reports: Vec<anyhow::Result<(&obs::ObsHeader, f64)>> = vec![
            Ok((&unnamed, 1.234)),
            Err(anyhow::anyhow!("bad").context("reading x")),
            Ok((&named, 0.5)),
        ];
        const COLUMNS: [&str; 7] = ["input", "station", "day", "n", "seconds", "result", "error"];
        let rows = summary_rows(
            &jobs,
            &reports,
            &COLUMNS,
            |r| JobInfo {
                header: r.0,
                seconds: r.1,
            },
            |job, _, row| row.set("n", job.name.len().to_string()),
        );
        let row = |r: &[&str]| r.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        assert_eq!(
            rows[0],
            row(&["nist0010.23o", "NIST", "2023-001", "12", "1.23", "ok", ""])
        );
        assert_eq!(
            rows[1],
            row(&["x", "X", "", "", "", "failed", "reading x: bad"])
        );
        assert_eq!(rows[2], row(&["ZIMM", "TLSE", "", "4", "0.50", "ok", ""]));
    }
}
