//! Issue 17 (no silent wrong answer): options, outputs and run semantics, through the binary.
//!
//! Every derived input (a header line cut, records moved or removed) is built here at run time
//! in a temporary folder from the shared files; the reference of each check is an independent
//! run (the unmodified file, or the file with the offending record simply removed).

mod common;

use std::path::{Path, PathBuf};

use common::{data, pvt_app, rinex, truth_csv};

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
    // calibrate, monitor and compare too.
    let out_s = s(&dir.join("table.json"));
    let truth = format!("--truth={POS_0759}");
    let compare_out = s(&dir.join("compare"));
    for extra in [
        vec!["calibrate", "--out", out_s.as_str()],
        vec!["monitor", truth.as_str()],
        vec!["compare", truth.as_str(), "--out", compare_out.as_str()],
    ] {
        let (command, rest) = extra.split_first().expect("command");
        let mut args = vec![*command, "--obs"];
        let obs = s(&header_only);
        let nav = rinex(NAV_0759);
        args.extend([obs.as_str(), "--nav", nav.as_str(), "--systems", "G"]);
        args.extend(rest);
        let o = pvt_app(&args);
        assert_eq!(o.status.code(), Some(2), "{command}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("no observation epoch"),
            "{command}: {}",
            stderr(&o)
        );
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

/// The 0759 pair with the options `extra`, to `out` when given; the whole output.
fn solve_0759_with(extra: &[&str], out: Option<&Path>) -> std::process::Output {
    let obs = rinex(OBS_0759);
    let nav = rinex(NAV_0759);
    let mut args = vec!["solve", "--obs", &obs, "--nav", &nav, "--systems", "G"];
    args.extend_from_slice(extra);
    let out_s = out.map(s);
    if let Some(o) = &out_s {
        args.extend(["--out", o.as_str()]);
    }
    pvt_app(&args)
}

/// The APPROX POSITION of 07590920.05o (m): a point on the surface, metre-level right.
const POS_0759: &str = "-3976219.5082,3382372.5671,3652512.9849";

#[test]
fn issue_17_numeric_options_outside_their_range_are_refused() {
    // Each value once gave NaN, inf or invalid epochs with exit 0.
    for (option, value) in [
        ("--k-v", "1e308"),
        ("--k-h", "inf"),
        ("--sis-sigma", "G=1e300"),
        ("--tropo-zenith-sigma-m", "1e300"),
        ("--iono-residual-share", "NaN"),
        ("--smoothing-s", "1e300"),
        ("--pfa", "0.7"),
        ("--truth", "0,0,0"),
        // A coordinate in km, and one with Z lost: not on the Earth's surface.
        ("--truth", "-3976.2195082,3382.3725671,3652.5129849"),
        ("--truth", "-3976219.5082,3382372.5671,0"),
    ] {
        let o = solve_0759_with(&[&format!("{option}={value}")], None);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{option} {value}: {err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(err.contains(option), "{option} named: {err}");
        assert!(o.stdout.is_empty(), "{option} {value}: no rows");
    }
    // The ranges are stated in --help.
    let help = String::from_utf8_lossy(&pvt_app(&["solve", "--help"]).stdout).into_owned();
    for range in ["(0, 20]", "[0, 100]", "[0, 2.5]", "(0, 3600]", "[0, 0.5)"] {
        assert!(help.contains(range), "--help states {range}");
    }
    // At the top of every range the run is valid and no cell is NaN or inf.
    let dir = scratch("ranges");
    let out = dir.join("top.csv");
    let truth = format!("--truth={POS_0759}");
    let o = solve_0759_with(
        &[
            "--k-h=20",
            "--k-v=20",
            "--sis-sigma=G=100",
            "--tropo-zenith-sigma-m=2.5",
            "--smoothing-s=3600",
            &truth,
        ],
        Some(&out),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = read(&out);
    assert!(rows.lines().count() > 100);
    for (i, line) in rows.lines().enumerate() {
        let lower = line.to_ascii_lowercase();
        assert!(
            !lower.contains("nan") && !lower.contains("inf"),
            "line {i}: {line}"
        );
    }
}

#[test]
fn issue_17_options_of_the_other_commands_outside_their_range_are_refused() {
    let dir = scratch("ranges-other");
    let truth = format!("--truth={POS_0759}");
    // calibrate, propagate, simulate and monitor options too.
    for args in [
        vec![
            "propagate",
            "--sigma-wn-m",
            "1e300",
            "--sigma-gm-m",
            "0",
            "--tau-s",
            "1",
            "--epochs",
            "3",
        ],
        vec![
            "propagate",
            "--sigma-wn-m",
            "1",
            "--sigma-gm-m",
            "0",
            "--tau-s",
            "1e300",
            "--epochs",
            "3",
        ],
        vec![
            "simulate",
            "--out",
            "/nonexistent/never",
            "--duration-s",
            "1e300",
        ],
        vec![
            "simulate",
            "--out",
            "/nonexistent/never",
            "--station",
            "0,0,0",
        ],
    ] {
        let o = pvt_app(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("outside") || stderr(&o).contains("surface"),
            "{}",
            stderr(&o)
        );
    }
    let o = pvt_app(&[
        "calibrate",
        "--obs",
        &rinex(OBS_0759),
        "--nav",
        &rinex(NAV_0759),
        "--noise-floor-m",
        "1e300",
        "--out",
        &s(&dir.join("t.json")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--noise-floor-m"), "{}", stderr(&o));
    let o = solve_like("monitor", &["--k-alarm", "1e300", &truth]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--k-alarm"), "{}", stderr(&o));
}

/// `command` on the 0759 pair with `extra`.
fn solve_like(command: &str, extra: &[&str]) -> std::process::Output {
    let obs = rinex(OBS_0759);
    let nav = rinex(NAV_0759);
    let mut args = vec![command, "--obs", &obs, "--nav", &nav, "--systems", "G"];
    args.extend_from_slice(extra);
    pvt_app(&args)
}

#[test]
fn issue_17_an_output_never_replaces_an_input() {
    let dir = scratch("overwrite");
    let obs = dir.join("copy.05o");
    std::fs::copy(rinex(OBS_0759), &obs).expect("copy");
    let before = std::fs::read(&obs).expect("input");
    let nav = rinex(NAV_0759);
    // The input itself, another spelling of it, a link to it; the navigation file.
    let link = dir.join("link.05o");
    #[cfg(unix)]
    std::os::unix::fs::symlink(&obs, &link).expect("symlink");
    let nav_copy = dir.join("copy.05n");
    std::fs::copy(&nav, &nav_copy).expect("copy");
    let other_spelling = dir
        .join("..")
        .join(dir.file_name().expect("name"))
        .join("copy.05o");
    for (input, out) in [
        (&obs, &obs),
        (&obs, &other_spelling),
        (&link, &obs),
        (&obs, &nav_copy),
    ] {
        let o = pvt_app(&[
            "solve",
            "--obs",
            &s(input),
            "--nav",
            &s(&nav_copy),
            "--systems",
            "G",
            "--out",
            &s(out),
        ]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "--out {}: {}",
            out.display(),
            stderr(&o)
        );
        assert!(stderr(&o).contains("never replaces"), "{}", stderr(&o));
    }
    assert_eq!(
        std::fs::read(&obs).expect("input"),
        before,
        "the input is untouched"
    );
}

/// A FIFO and a device node are refused and stay what they were. Both are made in the test's
/// own folder: a regression must never be able to replace a system node such as `/dev/null`
/// (as root, the code before the fix did).
#[cfg(unix)]
#[test]
fn issue_17_an_output_never_replaces_a_device() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = scratch("device");
    let (obs, nav) = (rinex(OBS_0759), rinex(NAV_0759));
    let fifo = dir.join("fifo");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(made.success(), "mkfifo");
    let mut nodes = vec![fifo];
    // A character device like /dev/null (major 1, minor 3), where the test may make one (root).
    let null = dir.join("null");
    let made = std::process::Command::new("mknod")
        .args([s(&null).as_str(), "c", "1", "3"])
        .stderr(std::process::Stdio::null())
        .status();
    if made.is_ok_and(|st| st.success()) {
        nodes.push(null);
    }
    for node in &nodes {
        let o = pvt_app(&[
            "solve",
            "--obs",
            &obs,
            "--nav",
            &nav,
            "--systems",
            "G",
            "--out",
            &s(node),
        ]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}: {}",
            node.display(),
            stderr(&o)
        );
        assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
        let kind = std::fs::symlink_metadata(node).expect("node").file_type();
        assert!(
            kind.is_fifo() || kind.is_char_device(),
            "{} is still what it was",
            node.display()
        );
    }
}

#[test]
fn issue_17_batch_outputs_cannot_clash_with_the_summary() {
    // A batch input named like the summary writes its own output, and the summary stays the
    // summary.
    let dir = scratch("named");
    let nav = rinex(NAV_0759);
    let named = dir.join("in");
    std::fs::create_dir_all(&named).expect("folder");
    std::fs::copy(rinex(OBS_0759), named.join("summary.rnx")).expect("copy");
    std::fs::copy(rinex(OBS_0759), named.join("timings.rnx")).expect("copy");
    let out_dir = dir.join("batch");
    let o = pvt_app(&[
        "solve",
        "--obs",
        &s(&named),
        "--nav",
        &nav,
        "--systems",
        "G",
        "--out-dir",
        &s(&out_dir),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = read(&out_dir.join("summary.csv"));
    assert!(summary.starts_with("input,station,"), "{summary}");
    assert_eq!(summary.lines().count(), 3, "{summary}");
    let single = dir.join("single.csv");
    solve_0759(Path::new(&rinex(OBS_0759)), &single);
    for name in ["summary_input.csv", "timings_input.csv"] {
        assert_eq!(read(&out_dir.join(name)), read(&single), "{name}");
    }
    assert!(read(&out_dir.join("timings.csv")).starts_with("input,seconds"));
}

#[test]
fn issue_17_negative_values_of_options() {
    let dir = scratch("args");
    // A negative coordinate as the option's value (space-separated, as users type it), a
    // negative mask.
    let out = dir.join("neg.csv");
    let o = solve_0759_with(
        &["--truth", POS_0759, "--elevation-mask-deg", "-2"],
        Some(&out),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(read(&out)
        .lines()
        .next()
        .is_some_and(|h| h.contains("err_e_m")));
}

#[test]
fn issue_17_usage_errors_keep_clap_details() {
    // A usage error keeps clap's useful part, on one line.
    let o = pvt_app(&["solve", "--obs", "x.rnx"]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("--nav"),
        "the missing argument is named: {err}"
    );
    let o = solve_0759_with(&["--weighting", "best"], None);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("propagated, elevation, equal"),
        "valid values: {err}"
    );
}

#[test]
fn issue_17_pvt_app_alone_prints_the_help() {
    let o = pvt_app(&[]);
    assert_eq!(o.status.code(), Some(2));
    let text = format!("{}{}", stderr(&o), String::from_utf8_lossy(&o.stdout));
    assert!(
        text.contains("Usage:") && text.contains("Commands:") && text.contains("solve"),
        "{text}"
    );
}

#[test]
fn issue_17_a_closed_stdout_is_a_quiet_exit_0() {
    // The reader of stdout leaves at once: a quiet exit 0.
    for args in [vec!["inspect", "--json"], vec!["inspect"]] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_pvt-app"))
            .args(&args)
            .arg(rinex("zimm0010.21o"))
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn");
        drop(child.stdout.take());
        let o = child.wait_with_output().expect("runs");
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(o.stderr.is_empty(), "{args:?}: quiet: {}", stderr(&o));
    }
}

#[test]
fn issue_17_empty_statistics_are_na_and_the_summary_is_reproducible() {
    let dir = scratch("na");
    // No satellite above an 89.9° mask: no epoch solved.
    let truth = format!("--truth={POS_0759}");
    let o = solve_0759_with(
        &["--elevation-mask-deg", "89.9", &truth],
        Some(&dir.join("x.csv")),
    );
    let err = stderr(&o);
    assert!(err.contains("solved 0 "), "{err}");
    assert!(err.contains("H rms n/a") && !err.contains("0.000"), "{err}");
    // Batch: the statistics are n/a, the summary byte-identical across runs.
    let mut summaries = Vec::new();
    for run in 0..2 {
        let out_dir = dir.join(format!("batch{run}"));
        let o = pvt_app(&[
            "solve",
            "--obs",
            &rinex(OBS_0759),
            "--nav",
            &rinex(NAV_0759),
            "--systems",
            "G",
            "--elevation-mask-deg",
            "89.9",
            &truth,
            "--out-dir",
            &s(&out_dir),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        summaries.push(std::fs::read(out_dir.join("summary.csv")).expect("summary"));
        let timings = read(&out_dir.join("timings.csv"));
        assert!(timings.starts_with("input,seconds\n"), "{timings}");
    }
    assert_eq!(summaries[0], summaries[1], "summary.csv byte-identical");
    let text = String::from_utf8_lossy(&summaries[0]).into_owned();
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let row: Vec<&str> = text.lines().nth(1).expect("row").split(',').collect();
    assert!(!header.contains(&"seconds"), "{text}");
    for col in ["h_rms_m", "h95_m", "hpl_mean_m", "vpl_max_m", "sats_mean"] {
        let i = header.iter().position(|c| *c == col).expect("column");
        assert_eq!(row[i], "n/a", "{col}: {text}");
    }
}

#[test]
fn issue_17_sp3_gaps_are_reported_per_satellite() {
    let dir = scratch("sp3");
    // CODE's precise orbits with G05's clock the bad-clock marker for two hours.
    let sp3 =
        obs::read_decompressed(&data().join("rinex/COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz"))
            .expect("SP3");
    let text = String::from_utf8_lossy(&sp3).into_owned();
    let mut hour = None;
    let mut edited = 0;
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        if line.starts_with("*  ") {
            hour = line[14..16].trim().parse::<u32>().ok();
        }
        if line.starts_with("PG05") && matches!(hour, Some(10 | 11)) {
            out.push_str(&format!("{}{:>14}", &line[..46], "999999.999999"));
            out.push_str(&line[60.min(line.len())..]);
            edited += 1;
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    assert_eq!(edited, 24, "two hours of 5 min records");
    let path = dir.join("bad_clock.sp3");
    std::fs::write(&path, out).expect("written");
    let o = pvt_app(&[
        "solve",
        "--obs",
        &rinex("TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--sp3",
        &s(&path),
        "--out",
        &s(&dir.join("x.csv")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    // The file itself has no clock for any satellite at its last epoch (00:00 of the next
    // day): G05 lacks 24 + 1 epochs, the others that one.
    assert!(
        err.contains("G05: 25 of 289 epochs (2023-01-01T10:00:00 to 2023-01-02T00:00:00)"),
        "{err}"
    );
    assert!(err.contains("G04 G06 "), "the others together: {err}");
}

/// Every `sigma_smoothed_m` (the direct calibration) of a table multiplied by `factor`.
fn scale_direct(table: &Path, factor: f64, out: &Path) {
    fn walk(v: &mut serde_json::Value, factor: f64) -> usize {
        match v {
            serde_json::Value::Object(m) => m
                .iter_mut()
                .map(|(k, x)| match (k.as_str(), x.as_f64()) {
                    ("sigma_smoothed_m", Some(f)) => {
                        *x = serde_json::json!(f * factor);
                        1
                    }
                    _ => walk(x, factor),
                })
                .sum(),
            serde_json::Value::Array(a) => a.iter_mut().map(|x| walk(x, factor)).sum(),
            _ => 0,
        }
    }
    let mut v: serde_json::Value = serde_json::from_str(&read(table)).expect("table json");
    assert!(
        walk(&mut v, factor) > 5,
        "{}: direct σ found",
        table.display()
    );
    std::fs::write(out, serde_json::to_string_pretty(&v).expect("json")).expect("written");
}

#[test]
fn issue_17_a_table_of_another_interval_or_time_constant() {
    let dir = scratch("table");
    let zimm = rinex("zimm0010.21o");
    let nav = rinex("cbw10010.21n.gz");
    // Tables of the 30 s ZIMM day, the direct calibration for T = 100 s and for T = 300 s.
    for t in ["100", "300"] {
        let o = pvt_app(&[
            "calibrate",
            "--obs",
            &zimm,
            "--nav",
            &nav,
            "--systems",
            "G",
            "--smoothing-s",
            t,
            "--out",
            &s(&dir.join(format!("t{t}.json"))),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        scale_direct(
            &dir.join(format!("t{t}.json")),
            10.0,
            &dir.join(format!("t{t}x10.json")),
        );
    }
    let solve = |table: &str| -> String {
        let out = dir.join(format!("{table}.csv"));
        let o = pvt_app(&[
            "solve",
            "--obs",
            &zimm,
            "--nav",
            &nav,
            "--systems",
            "G",
            "--weighting",
            "elevation",
            "--calibration",
            &s(&dir.join(format!("{table}.json"))),
            "--out",
            &s(&out),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        read(&out)
    };
    // At the table's own dt and T the elevation-only weights are its direct calibration (a
    // change to it changes the rows); at another T they come from the model at the run's dt
    // and T (the direct σ for T = 300 s is not used for T = 100 s).
    assert_ne!(
        solve("t100"),
        solve("t100x10"),
        "the direct σ is used at its own dt and T"
    );
    assert_eq!(
        solve("t300"),
        solve("t300x10"),
        "a direct σ for another T is not used"
    );
    // A 30 s table on 1 Hz data: said, once.
    let o = pvt_app(&[
        "solve",
        "--obs",
        &rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"),
        "--systems",
        "G",
        "--calibration",
        &s(&dir.join("t100.json")),
        "--out",
        &s(&dir.join("tlse.csv")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("calibrated at 30 s, the data are at 1 s"),
        "{err}"
    );
}

#[test]
fn issue_17_compare_statistics_of_no_solved_epoch_are_na() {
    // No satellite above an 89.9° mask: every mode solves nothing. Before: mean HPL, VPL and
    // lines of sight printed and written as 0.
    let dir = scratch("compare-na");
    let truth = format!("--truth={POS_0759}");
    let o = pvt_app(&[
        "compare",
        "--obs",
        &rinex(OBS_0759),
        "--nav",
        &rinex(NAV_0759),
        "--systems",
        "G",
        "--elevation-mask-deg",
        "89.9",
        &truth,
        "--out",
        &s(&dir),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&read(&dir.join("report.json"))).expect("report.json");
    for mode in ["propagated", "elevation", "equal"] {
        let m = &json["modes"][mode];
        assert_eq!(m["solved"], 0, "{mode}");
        for key in ["hpl_mean_m", "vpl_mean_m", "sats_mean", "h95_m"] {
            assert!(m[key].is_null(), "{mode}.{key} is {}", m[key]);
        }
    }
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(table.contains("n/a"), "{table}");
    assert!(!table.contains("| 0.00 |"), "{table}");
}
