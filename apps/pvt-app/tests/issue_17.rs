//! Issue 17 (no silent wrong answer): options, outputs and run semantics, through the binary.
//!
//! Every derived input (a header line cut, records moved or removed) is built here at run time
//! in a temporary folder from the shared files; the reference of each check is an independent
//! run (the unmodified file, or the file with the offending record simply removed).

mod common;

use std::path::{Path, PathBuf};

use common::{pvt_app, rinex, truth_csv};

/// A fresh scratch folder of this test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-issue17-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A RINEX 2 observation file split into its header lines and its epoch records (the epoch
/// line and its continuation lines), read from the text.
struct Rinex2 {
    header: Vec<String>,
    records: Vec<Vec<String>>,
}

impl Rinex2 {
    fn read(path: &str) -> Rinex2 {
        let text = std::fs::read_to_string(path).expect("readable RINEX 2 file");
        let mut lines = text.lines().map(str::to_string);
        let mut header = Vec::new();
        for l in lines.by_ref() {
            let end = l.contains("END OF HEADER");
            header.push(l);
            if end {
                break;
            }
        }
        let mut records: Vec<Vec<String>> = Vec::new();
        for l in lines {
            // An epoch line: ` yy mm dd hh mm ss.sssssss  f nnG..` (the seconds' point in
            // column 18, the flag in column 28).
            let b = l.as_bytes();
            let is_epoch = b.len() >= 32
                && b[0] == b' '
                && b[3] == b' '
                && b[18] == b'.'
                && b[26] == b' '
                && b[28].is_ascii_digit();
            if is_epoch {
                records.push(vec![l]);
            } else if let Some(r) = records.last_mut() {
                r.push(l);
            }
        }
        assert!(records.len() > 10, "{path}: epoch records found");
        Rinex2 { header, records }
    }

    /// The header with the INTERVAL line replaced by `line` (`None`: removed).
    fn with_interval(&self, line: Option<&str>) -> Vec<String> {
        self.header
            .iter()
            .filter_map(|l| {
                if l.get(60..).is_some_and(|x| x.trim_end() == "INTERVAL") {
                    line.map(str::to_string)
                } else {
                    Some(l.clone())
                }
            })
            .collect()
    }

    fn write(path: &Path, header: &[String], records: &[Vec<String>]) {
        let mut text = header.join("\n");
        text.push('\n');
        for r in records {
            for l in r {
                text.push_str(l);
                text.push('\n');
            }
        }
        std::fs::write(path, text).expect("derived file written");
    }
}

/// An INTERVAL header line of `dt` seconds.
fn interval_line(dt: f64) -> String {
    format!("{dt:>10.3}{:50}INTERVAL", "")
}

const OBS_0759: &str = "07590920.05o";
const NAV_0759: &str = "07590920.05n";

/// `solve` of the small GEONET pair (GPS, 30 s) to `out`; the stderr on success.
fn solve_0759(obs: &Path, out: &Path) -> String {
    let o = pvt_app(&[
        "solve",
        "--obs",
        &s(obs),
        "--nav",
        &rinex(NAV_0759),
        "--systems",
        "G",
        "--out",
        &s(out),
    ]);
    assert!(
        o.status.success(),
        "solve {}: {}",
        obs.display(),
        stderr(&o)
    );
    stderr(&o)
}

#[test]
fn issue_17_interval_learnt_from_the_epochs_not_the_header() {
    let dir = scratch("interval");
    let original = Rinex2::read(&rinex(OBS_0759));
    let reference = dir.join("reference.csv");
    let quiet = solve_0759(Path::new(&rinex(OBS_0759)), &reference);
    assert!(
        !quiet.contains("INTERVAL"),
        "no warning when the header is right: {quiet}"
    );
    // No INTERVAL line (optional in RINEX), and a wrong one (300 s on 30 s data): the rows are
    // those of the file whose header says 30 s, and the wrong header is reported.
    for (name, line) in [("none", None), ("wrong", Some(interval_line(300.0)))] {
        let obs = dir.join(format!("{name}.05o"));
        Rinex2::write(
            &obs,
            &original.with_interval(line.as_deref()),
            &original.records,
        );
        let out = dir.join(format!("{name}.csv"));
        let err = solve_0759(&obs, &out);
        assert_eq!(
            read(&out),
            read(&reference),
            "{name}: rows as with INTERVAL 30"
        );
        if line.is_some() {
            assert!(
                err.contains("INTERVAL 300 s disagrees") && err.contains("30 s is used"),
                "{name}: the disagreement is reported: {err}"
            );
        }
    }
}

#[test]
fn issue_17_calibrate_and_monitor_use_the_epochs_interval() {
    let dir = scratch("interval-cal");
    let original = Rinex2::read(&rinex("zimm0010.21o"));
    let wrong = dir.join("zimm_wrong.21o");
    Rinex2::write(
        &wrong,
        &original.with_interval(Some(&interval_line(300.0))),
        &original.records,
    );
    let calibrate = |obs: &str, out: &Path| {
        let o = pvt_app(&[
            "calibrate",
            "--obs",
            obs,
            "--nav",
            &rinex("cbw10010.21n.gz"),
            "--systems",
            "G",
            "--out",
            &s(out),
        ]);
        assert!(o.status.success(), "calibrate {obs}: {}", stderr(&o));
        stderr(&o)
    };
    calibrate(&rinex("zimm0010.21o"), &dir.join("right.json"));
    let err = calibrate(&s(&wrong), &dir.join("wrong.json"));
    assert!(err.contains("INTERVAL 300 s disagrees"), "{err}");
    assert_eq!(
        read(&dir.join("wrong.json")),
        read(&dir.join("right.json")),
        "the table of 30 s data whatever the header says"
    );
    // monitor states the interval it used.
    let o = pvt_app(&[
        "monitor",
        "--obs",
        &s(&wrong),
        "--nav",
        &rinex("cbw10010.21n.gz"),
        "--systems",
        "G",
        "--truth-csv",
        &truth_csv(),
        "--out",
        &s(&dir.join("monitor")),
    ]);
    assert!(o.status.success(), "monitor: {}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&read(&dir.join("monitor/summary.json"))).expect("json");
    assert_eq!(summary["interval_s"], 30.0);
}

#[test]
fn issue_17_epoch_out_of_time_order_is_reported_dropped_and_the_run_goes_on() {
    let dir = scratch("order");
    let original = Rinex2::read(&rinex(OBS_0759));
    let n = original.records.len();
    // (how the file is broken, the record to drop for the reference)
    let cases: Vec<(&str, Vec<Vec<String>>, usize)> = vec![
        // The 00:30:00 record moved after 00:45:00: earlier than the previous epoch.
        (
            "late",
            {
                let mut r = original.records.clone();
                let moved = r.remove(n / 2);
                r.insert(3 * n / 4, moved);
                r
            },
            n / 2,
        ),
        // The 00:15:00 record's hour typed one too high: it jumped ahead of all that follow.
        (
            "ahead",
            {
                let mut r = original.records.clone();
                let l = &r[n / 4][0];
                let hour: u32 = l[10..12].trim().parse().expect("hour");
                r[n / 4][0] = format!("{}{:2}{}", &l[..10], hour + 1, &l[12..]);
                r
            },
            n / 4,
        ),
    ];
    for (name, records, dropped) in cases {
        let broken = dir.join(format!("{name}.05o"));
        Rinex2::write(&broken, &original.header, &records);
        let mut without = original.records.clone();
        without.remove(dropped);
        let reference = dir.join(format!("{name}-reference.05o"));
        Rinex2::write(&reference, &original.header, &without);
        let (out, ref_out) = (
            dir.join(format!("{name}.csv")),
            dir.join(format!("{name}-ref.csv")),
        );
        let err = solve_0759(&broken, &out);
        solve_0759(&reference, &ref_out);
        assert!(
            err.contains("1 epoch(s) out of time order dropped"),
            "{name}: reported: {err}"
        );
        assert_eq!(
            read(&out),
            read(&ref_out),
            "{name}: the rows of the file without that one epoch"
        );
    }
}

#[test]
fn issue_17_no_readable_epoch_is_an_error() {
    let dir = scratch("empty");
    let original = Rinex2::read(&rinex(OBS_0759));
    let header_only = dir.join("header_only.05o");
    Rinex2::write(&header_only, &original.header, &[]);
    // Every epoch line unreadable (a letter in the seconds): every record is skipped.
    let garbled: Vec<Vec<String>> = original
        .records
        .iter()
        .map(|r| {
            let mut r = r.clone();
            r[0].replace_range(17..19, "xx");
            r
        })
        .collect();
    let unreadable = dir.join("unreadable.05o");
    Rinex2::write(&unreadable, &original.header, &garbled);
    for obs in [&header_only, &unreadable] {
        let out = dir.join("out.csv");
        let o = pvt_app(&[
            "solve",
            "--obs",
            &s(obs),
            "--nav",
            &rinex(NAV_0759),
            "--systems",
            "G",
            "--out",
            &s(&out),
        ]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}: {}",
            obs.display(),
            stderr(&o)
        );
        assert!(
            stderr(&o).contains("no observation epoch"),
            "{}",
            stderr(&o)
        );
        assert!(!out.exists(), "no output file");
    }
    // In a batch the file is a failed row, the others are solved.
    let batch = dir.join("batch");
    let o = pvt_app(&[
        "solve",
        "--obs",
        &s(&header_only),
        &rinex(OBS_0759),
        "--nav",
        &rinex(NAV_0759),
        "--systems",
        "G",
        "--out-dir",
        &s(&batch),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let summary = read(&batch.join("summary.csv"));
    let row = summary
        .lines()
        .find(|l| l.starts_with("header_only"))
        .expect("a row for the file");
    assert!(
        row.contains(",failed,") && row.contains("no observation epoch"),
        "{row}"
    );
    let good = summary
        .lines()
        .find(|l| l.starts_with(OBS_0759))
        .expect("a row for the good file");
    assert!(good.contains(",ok,"), "{good}");
}
