//! Issue 24: RTCM 3 captures converted to RINEX (`convert`), checked against an independent
//! decoder (RTKLIB's convbin, Debian package `rtklib`; `.ci/run` installs it), and positioned
//! live (`live`) against `solve` on the converted files.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{data, pvt_app};

fn rtcm(name: &str) -> String {
    data().join("rtcm").join(name).display().to_string()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-rtcm-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temporary directory");
    d
}

/// Every observation value of a RINEX file: (epoch GPST ns, satellite, code) → (value, LLI).
type Values = BTreeMap<(i64, String, String), (f64, u8)>;

fn read_values(path: &Path) -> Values {
    let mut reader = obs::open(path).expect("RINEX reads");
    let header = reader.header().clone();
    let mut out = Values::new();
    for epoch in reader.by_ref() {
        let epoch = epoch.expect("epoch");
        let t = epoch.epoch().gpst_ns();
        for s in epoch.iter() {
            for (code, o) in header.codes(s.sat.system).iter().zip(s.obs) {
                if let Some(v) = o.value {
                    out.insert(
                        (t, s.sat.to_string(), code.to_string()),
                        (v, o.lli.unwrap_or(0)),
                    );
                }
            }
        }
    }
    assert!(reader.skipped().is_empty(), "{:?}", reader.skipped());
    out
}

/// convbin is the independent decoder: the test fails when it is absent (CI installs it).
fn convbin(file: &str, start: &str, out: &Path) -> PathBuf {
    let obs = out.join("rtklib.obs");
    let (date, time) = start.split_once(' ').expect("date and time");
    let status = Command::new("convbin")
        .args([
            "-r", "rtcm3", "-tr", date, time, "-v", "3.03", "-od", "-os", "-f", "5",
        ])
        .arg("-o")
        .arg(&obs)
        .arg(file)
        .output()
        .expect(
            "convbin (RTKLIB) is needed by this test: apt-get install rtklib (.ci/run does it)",
        );
    assert!(status.status.success(), "convbin failed: {status:?}");
    obs
}

fn convert(file: &str, dir: &Path, extra: &[&str]) -> (PathBuf, PathBuf, String) {
    let mut args = vec!["convert", file, "--out", dir.to_str().expect("utf-8 path")];
    args.extend_from_slice(extra);
    let out = pvt_app(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "convert {file}: {stderr}");
    let stem = Path::new(file)
        .file_stem()
        .and_then(|s| s.to_str())
        .expect("file stem")
        .to_string();
    (
        dir.join(format!("{stem}_MO.rnx")),
        dir.join(format!("{stem}_MN.rnx")),
        stderr,
    )
}

/// Per observation type: largest difference allowed against convbin for value `v`. C and L:
/// one unit of the last digit of the RINEX field (0.001; a value at the rounding boundary
/// x.xxx5 may print either way from the same decode), plus the f64 spacing at that magnitude;
/// such last-digit cases are counted and must stay rare. D: RTKLIB 2.4.3 holds Doppler in an
/// f32 (24-bit mantissa: 0.0005 Hz at 5 kHz); S: RTKLIB 2.4.3 holds C/N0 in quarter dB-Hz.
fn tolerance(code: &str, v: f64) -> f64 {
    match code.as_bytes().first() {
        Some(b'C') | Some(b'L') => 1.0e-3 + v.abs() * 1e-15,
        Some(b'D') => 2.0e-3,
        _ => 0.125 + 1e-9,
    }
}

/// Largest share of C/L values that may differ from convbin by the last printed digit.
const LAST_DIGIT_SHARE: f64 = 1e-4;

/// Compares our conversion with convbin's, epoch by epoch, value by value.
fn check_against_convbin(file: &str, start: &str, name: &str, extra: &[&str]) {
    let dir = scratch(name);
    let (ours_path, _, _) = convert(file, &dir, extra);
    let ours = read_values(&ours_path);
    let theirs = read_values(&convbin(file, start, &dir));
    let epochs_theirs: std::collections::BTreeSet<i64> = theirs.keys().map(|k| k.0).collect();
    let epochs_ours: std::collections::BTreeSet<i64> = ours.keys().map(|k| k.0).collect();
    assert!(
        epochs_theirs.len() > 10,
        "{name}: convbin decoded {} epochs",
        epochs_theirs.len()
    );
    // Every epoch convbin writes is ours too (we also keep an epoch cut at the end of a capture).
    let missing: Vec<_> = epochs_theirs.difference(&epochs_ours).collect();
    assert!(
        missing.is_empty(),
        "{name}: epochs convbin has and we lack: {missing:?}"
    );
    // The systems each decoder has per epoch: a whole MSM message convbin does not decode
    // (RTKLIB 2.4.3 drops the whole candidate frame when a CRC fails instead of looking for
    // the next preamble inside it, so it can lose the first message of a capture) is
    // counted, not a mismatch.
    let systems = |v: &Values| {
        let mut m: std::collections::BTreeSet<(i64, char)> = Default::default();
        for k in v.keys() {
            m.insert((k.0, k.1.chars().next().unwrap_or(' ')));
        }
        m
    };
    let systems_theirs = systems(&theirs);
    // The loss-of-lock bit is compared where both decoders saw the signal at the epoch before:
    // at the first sight of a signal it is a convention (ours: always set, the start of an arc).
    let previous: BTreeMap<i64, i64> = epochs_ours
        .iter()
        .zip(epochs_ours.iter().skip(1))
        .map(|(&a, &b)| (b, a))
        .collect();
    let mut mismatches = Vec::new();
    let mut compared = 0;
    let mut lli_compared = 0;
    let mut last_digit = Vec::new();
    for (key, &(v, lli)) in &theirs {
        compared += 1;
        match ours.get(key) {
            None => mismatches.push(format!("{key:?}: convbin {v}, ours missing")),
            Some(&(w, our_lli)) => {
                if (v - w).abs() > tolerance(&key.2, v) {
                    mismatches.push(format!("{key:?}: convbin {v}, ours {w}"));
                } else if matches!(key.2.as_bytes().first(), Some(b'C' | b'L'))
                    && (v - w).abs() > 1e-4
                {
                    last_digit.push(format!("{key:?}: convbin {v}, ours {w}"));
                }
                let seen_before = previous.get(&key.0).is_some_and(|&p| {
                    let k = (p, key.1.clone(), key.2.clone());
                    theirs.contains_key(&k) && ours.contains_key(&k)
                });
                if key.2.starts_with('L') && seen_before {
                    lli_compared += 1;
                    if (lli & 1) != (our_lli & 1) {
                        mismatches.push(format!("{key:?}: LLI convbin {lli}, ours {our_lli}"));
                    }
                }
            }
        }
    }
    let mut lost_by_convbin: std::collections::BTreeSet<(i64, char)> = Default::default();
    for (key, &(w, _)) in &ours {
        if epochs_theirs.contains(&key.0) && !theirs.contains_key(key) {
            let sys = (key.0, key.1.chars().next().unwrap_or(' '));
            if systems_theirs.contains(&sys) {
                mismatches.push(format!("{key:?}: ours {w}, convbin missing"));
            } else {
                lost_by_convbin.insert(sys);
            }
        }
    }
    assert!(
        mismatches.is_empty(),
        "{name}: {} of {compared} values differ from convbin, e.g.\n{}",
        mismatches.len(),
        mismatches
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(
        (last_digit.len() as f64) <= LAST_DIGIT_SHARE * compared as f64,
        "{name}: {} values differ by the last digit: {last_digit:?}",
        last_digit.len()
    );
    assert!(
        lost_by_convbin.len() <= 1,
        "{name}: convbin lacks whole messages we decode: {lost_by_convbin:?}"
    );
    eprintln!(
        "{name}: {compared} values of {} epochs equal to convbin's, {} by the last printed \
         digit {last_digit:?} ({lli_compared} loss-of-lock bits compared; {} message(s) only \
         we decode)",
        epochs_theirs.len(),
        last_digit.len(),
        lost_by_convbin.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_24_sept_equals_convbin() {
    check_against_convbin(&rtcm("sept.rtcm"), "2018/01/02 19:58:00", "sept", &[]);
}

#[test]
fn issue_24_week_rollover_equals_convbin() {
    check_against_convbin(
        &rtcm("week-rollover-STR24.rtcm3"),
        "2018/07/14 23:50:00",
        "rollover",
        &[],
    );
}

/// Position and protection-level agreement of `live` (full MSM resolution, ephemerides as
/// sent) with `solve` on the converted RINEX (ranges to 1 mm, ephemerides to 13 digits) (m).
const LIVE_VS_SOLVE_M: f64 = 0.01;

/// CSV rows by time.
fn rows(csv: &str) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let mut lines = csv.lines();
    let header: Vec<String> = lines
        .next()
        .expect("a header line")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect();
    (header, rows)
}

fn run_ok(args: &[&str]) -> (String, String) {
    let out = pvt_app(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{args:?}: {stderr}");
    (String::from_utf8_lossy(&out.stdout).into_owned(), stderr)
}

#[test]
fn issue_24_live_equals_solve_on_the_converted_rinex() {
    let file = rtcm("week-rollover-STR24.rtcm3");
    let truth = common::truth_csv();
    let dir = scratch("live");
    let (obs, nav, _) = convert(&file, &dir, &["--marker", "STR2"]);
    let (solved, _) = run_ok(&[
        "solve",
        "--obs",
        obs.to_str().expect("path"),
        "--nav",
        nav.to_str().expect("path"),
        "--ephemeris",
        "transmitted",
        "--truth-csv",
        &truth,
    ]);
    let (live, live_err) = run_ok(&[
        "live",
        "--source",
        &file,
        "--date",
        "2018-07-14",
        "--marker",
        "STR2",
        "--truth-csv",
        &truth,
    ]);
    let (h1, a) = rows(&solved);
    let (h2, b) = rows(&live);
    assert_eq!(h1, h2, "same columns as solve");
    assert_eq!(a.len(), b.len(), "same epochs");
    assert!(a.len() > 1000);
    let mut largest: f64 = 0.0;
    let mut solved_rows = 0;
    for (x, y) in a.iter().zip(&b) {
        for k in [
            "time_gpst",
            "week",
            "tow_s",
            "status",
            "n_sats",
            "excluded",
            "n_seen",
        ] {
            assert_eq!(x[k], y[k], "{k} at {}", x["time_gpst"]);
        }
        for k in [
            "x_m", "y_m", "z_m", "hpl_m", "vpl_m", "err_e_m", "err_n_m", "err_u_m",
        ] {
            if x[k].is_empty() {
                assert!(y[k].is_empty());
                continue;
            }
            let d =
                (x[k].parse::<f64>().expect("number") - y[k].parse::<f64>().expect("number")).abs();
            largest = largest.max(d);
            assert!(
                d <= LIVE_VS_SOLVE_M,
                "{k} at {}: solve {} live {}",
                x["time_gpst"],
                x[k],
                y[k]
            );
        }
        solved_rows += usize::from(!x["x_m"].is_empty());
    }
    assert!(solved_rows > 1000, "{solved_rows} solved");
    // The week boundary (GPST 2018-07-15 00:00:00, week 2009 → 2010) leaves no gap.
    let tows: Vec<(i64, f64)> = b
        .iter()
        .map(|r| {
            (
                r["week"].parse().expect("week"),
                r["tow_s"].parse().expect("tow"),
            )
        })
        .collect();
    assert!(tows.iter().any(|t| t.0 == 2009) && tows.iter().any(|t| t.0 == 2010));
    for w in tows.windows(2) {
        let dt = (w[1].0 - w[0].0) as f64 * 604_800.0 + w[1].1 - w[0].1;
        assert!((dt - 1.0).abs() < 1e-9, "gap {dt} s after {:?}", w[0]);
    }
    let h95 = common::summary_number(&live_err, "H95");
    let v95 = common::summary_number(&live_err, "V95");
    eprintln!(
        "live = solve on {} rows (largest difference {largest:.4} m); vs truth H95 {h95} m, V95 {v95} m",
        a.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_24_every_capture_converts_and_reads_back() {
    let dir = scratch("all");
    for (name, extra) in [
        ("sept.rtcm", vec!["--marker", "DAV1"]),
        ("trimble.rtcm", vec![]),
        ("week-rollover-STR24.rtcm3", vec!["--marker", "STR2"]),
        ("dropped-packets-STR24.rtcm3", vec!["--marker", "STR2"]),
        (
            "GMSD7_20121014.rtcm3",
            vec!["--marker", "GMSD", "--date", "2012-10-14"],
        ),
    ] {
        let (obs, nav, stderr) = convert(&rtcm(name), &dir, &extra);
        let (text, _) = run_ok(&["inspect", obs.to_str().expect("path")]);
        assert!(text.contains("no record skipped"), "{name}: {text}");
        let epochs = read_values(&obs)
            .keys()
            .map(|k| k.0)
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        assert!(epochs > 50, "{name}: {epochs} epochs");
        let navfile = obs::nav::read(std::io::BufReader::new(
            std::fs::File::open(&nav).expect("nav"),
        ))
        .expect("navigation reads back");
        assert!(navfile.skipped.is_empty(), "{name}: {:?}", navfile.skipped);
        let said: usize = stderr
            .split(" ephemerides")
            .next()
            .and_then(|s| s.rsplit(", ").next())
            .and_then(|n| n.trim().parse().ok())
            .expect("the ephemeris count");
        assert_eq!(navfile.ephemerides.len(), said, "{name}");
        if name.starts_with("GMSD") {
            assert!(stderr.contains("BeiDou time tags are GPS time"), "{stderr}");
        }
        if name == "trimble.rtcm" {
            assert_eq!(said, 0, "no ephemerides in that capture");
        } else {
            assert!(said > 0, "{name}");
        }
    }
    // Without --date a capture that cannot date itself is refused, naming the option.
    let out = pvt_app(&[
        "convert",
        &rtcm("GMSD7_20121014.rtcm3"),
        "--out",
        dir.to_str().expect("path"),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--date"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_24_bad_options_are_refused_with_one_line() {
    let file = rtcm("sept.rtcm");
    for args in [
        vec!["live", "--source", "ftp://host:21"],
        vec!["live", "--source", "tcp://host"],
        vec!["live", "--source", "/no/such/capture.rtcm3"],
        vec!["live", "--source", file.as_str(), "--replay-speed", "0"],
        vec!["live", "--source", file.as_str(), "--stall-s", "-1"],
        vec!["live", "--source", "-", "--replay-speed", "2"],
        vec![
            "convert",
            file.as_str(),
            "--out",
            "/tmp",
            "--date",
            "yesterday",
        ],
        vec!["convert", "/no/such/capture.rtcm3", "--out", "/tmp"],
    ] {
        let out = pvt_app(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
    }
}

/// How the test caster serves.
#[derive(Clone, Copy, PartialEq)]
enum Serve {
    /// Raw bytes over TCP.
    Tcp,
    /// NTRIP 1: `ICY 200 OK`, raw bytes.
    Ntrip1,
    /// NTRIP 2: HTTP/1.1 200 with chunked transfer.
    Ntrip2,
}

/// A caster on 127.0.0.1 that serves `bytes` over two connections, the first dropped at
/// `split` (inside a frame), the second going on from there; then it stops listening.
fn caster(
    bytes: Vec<u8>,
    split: usize,
    serve: Serve,
) -> (u16, std::thread::JoinHandle<Vec<String>>) {
    use std::io::{BufRead, Write};
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("a local port");
    let port = listener.local_addr().expect("address").port();
    let handle = std::thread::spawn(move || {
        let mut requests = Vec::new();
        for part in [&bytes[..split], &bytes[split..]] {
            let (stream, _) = listener.accept().expect("live connects");
            let mut reader = std::io::BufReader::new(stream.try_clone().expect("clone"));
            let mut w = stream;
            if serve != Serve::Tcp {
                let mut request = String::new();
                loop {
                    let mut line = String::new();
                    if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
                        break;
                    }
                    request.push_str(&line);
                }
                // user:pass in Base64 (RFC 4648) is dXNlcjpwYXNz.
                let authorised = request.starts_with("GET /STR24 ")
                    && request.contains("Authorization: Basic dXNlcjpwYXNz\r\n");
                requests.push(request);
                if !authorised {
                    let _ = w.write_all(b"HTTP/1.1 401 Unauthorized\r\n\r\n");
                    continue;
                }
                let head: &[u8] = if serve == Serve::Ntrip1 {
                    b"ICY 200 OK\r\n\r\n"
                } else {
                    b"HTTP/1.1 200 OK\r\nContent-Type: gnss/data\r\nTransfer-Encoding: chunked\r\n\r\n"
                };
                w.write_all(head).expect("response");
            }
            // Odd chunk sizes, so that chunks and frames do not line up.
            for chunk in part.chunks(1777) {
                let ok = if serve == Serve::Ntrip2 {
                    w.write_all(format!("{:x}\r\n", chunk.len()).as_bytes())
                        .and_then(|_| w.write_all(chunk))
                        .and_then(|_| w.write_all(b"\r\n"))
                } else {
                    w.write_all(chunk)
                };
                if ok.is_err() {
                    break;
                }
            }
            // The drop: the connection closes without the chunked terminator.
        }
        requests
    });
    (port, handle)
}

#[test]
fn issue_24_loopback_caster_drop_and_reconnect_lose_nothing() {
    let file = rtcm("week-rollover-STR24.rtcm3");
    let bytes = std::fs::read(&file).expect("capture");
    let split = bytes.len() / 2 + 7;
    let common_args = ["--date", "2018-07-14", "--marker", "STR2"];
    let mut reference_args = vec!["live", "--source", file.as_str()];
    reference_args.extend_from_slice(&common_args);
    let (reference, _) = run_ok(&reference_args);
    assert!(reference.lines().count() > 1000);
    for serve in [Serve::Tcp, Serve::Ntrip1, Serve::Ntrip2] {
        let (port, handle) = caster(bytes.clone(), split, serve);
        let source = match serve {
            Serve::Tcp => format!("tcp://127.0.0.1:{port}"),
            _ => format!("ntrip://user:pass@127.0.0.1:{port}/STR24"),
        };
        let mut args = vec![
            "live",
            "--source",
            source.as_str(),
            "--reconnect-max-s",
            "0.05",
            "--max-reconnects",
            "2",
        ];
        args.extend_from_slice(&common_args);
        let (rows, stderr) = run_ok(&args);
        let requests = handle.join().expect("caster");
        assert_eq!(
            rows, reference,
            "{source}: the rows of the uninterrupted file\n{stderr}"
        );
        assert!(stderr.contains("reconnections 1"), "{stderr}");
        assert!(
            stderr.contains("gave up after 2 failed connection attempt(s)"),
            "{stderr}"
        );
        if serve != Serve::Tcp {
            assert_eq!(requests.len(), 2);
        }
    }
    // Wrong credentials: refused with the caster's answer, not retried for ever.
    let (port, _handle) = caster(bytes[..1000].to_vec(), 500, Serve::Ntrip2);
    let out = pvt_app(&[
        "live",
        "--source",
        &format!("ntrip://user:wrong@127.0.0.1:{port}/STR24"),
        "--reconnect-max-s",
        "0.05",
        "--max-reconnects",
        "1",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr.contains("not authorised"), "{stderr}");
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "refused at once: {stderr}"
    );
}
