//! Issue 24: RTCM 3 captures converted to RINEX (`convert`), checked against an independent
//! decoder (RTKLIB's convbin, Debian package `rtklib`; `.ci/run` installs it), and positioned
//! live (`live`) against `solve` on the converted files.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{data, pvt_app, rinex, truth_csv};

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
        .arg("-n")
        .arg(out.join("rtklib.nav"))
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
    // solve's columns, then the integrity columns of live.
    assert_eq!(
        h1[..],
        h2[..h1.len().min(h2.len())],
        "solve's columns first"
    );
    assert_eq!(
        h2[h1.len()..].join(","),
        "fault_detected,test_statistic,test_threshold,hpl_exceeds_hal,vpl_exceeds_val,\
         los_monitored,los_alarms,max_abs_normalised"
    );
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

/// `convert --to rtcm` of `obs` with `nav`: the path of the stream and the stderr.
fn encode(obs: &str, nav: &str, dir: &Path, extra: &[&str]) -> (PathBuf, String) {
    let mut args = vec![
        "convert",
        obs,
        "--nav",
        nav,
        "--to",
        "rtcm",
        "--out",
        dir.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    let out = pvt_app(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "convert --to rtcm {obs}: {stderr}");
    let name = Path::new(obs)
        .file_name()
        .and_then(|s| s.to_str())
        .expect("file name");
    let stem = name
        .trim_end_matches(".gz")
        .trim_end_matches(".crx")
        .trim_end_matches(".rnx");
    (dir.join(format!("{stem}.rtcm3")), stderr)
}

/// Resolution of the MSM7 fields (RTCM 10403.3 DF405, DF406, DF404, DF408): pseudorange
/// 2⁻²⁹ light-ms, phase range 2⁻³¹ light-ms, phase-range rate 0.0001 m/s, C/N0 2⁻⁴ dB-Hz.
const MSM7_PR_M: f64 = 299_792.458 / 536_870_912.0;
const MSM7_CP_M: f64 = 299_792.458 / 2_147_483_648.0;
const MSM7_RATE_M_S: f64 = 1e-4;
const MSM7_CNR_DBHZ: f64 = 1.0 / 16.0;
/// The shortest carrier wavelength of the signals compared (GPS/Galileo L1, m).
const MIN_WAVELENGTH_M: f64 = 0.190_293_672;
/// Half a unit of the 3rd decimal: the RINEX field of the decoded value.
const PRINT: f64 = 0.5e-3;

/// Compares a decoded stream's values with the RINEX it was encoded from: every value of a
/// signal RTCM carries is there, at the field's resolution; phases differ by a whole number of
/// cycles constant over each arc (the encoder's shift); the loss-of-lock bit of the original is
/// kept. `extra_snr`/`extra_doppler`: the decoder's own quantisation (RTKLIB: quarter dB-Hz, f32).
fn check_decoded(
    name: &str,
    original: &Values,
    decoded: &Values,
    extra_snr: f64,
    extra_doppler_hz: f64,
) -> usize {
    // Signals the decoder knows: RTKLIB 2.4.3 predates the BeiDou B1C/B2a/B2b ids of RTCM 3.3
    // amendment 1 (counted, not compared).
    let known: std::collections::BTreeSet<(char, String)> = decoded
        .keys()
        .map(|k| (k.1.chars().next().unwrap_or(' '), k.2.clone()))
        .collect();
    let mut unknown: BTreeMap<(char, String), usize> = BTreeMap::new();
    let mut carried = |sat: &str, code: &str| {
        let sys = sat.chars().next().unwrap_or(' ');
        if !matches!(sys, 'G' | 'R' | 'E' | 'C' | 'J') {
            return false;
        }
        let k = (sys, code.to_string());
        if known.contains(&k) {
            true
        } else {
            *unknown.entry(k).or_default() += 1;
            false
        }
    };
    let mut problems = Vec::new();
    let mut shifts: BTreeMap<(String, String), f64> = BTreeMap::new();
    let mut compared = 0;
    for (key, &(v, lli)) in original {
        if !carried(&key.1, &key.2) {
            continue;
        }
        let Some(&(w, dlli)) = decoded.get(key) else {
            problems.push(format!("{key:?}: {v} not decoded"));
            continue;
        };
        compared += 1;
        let d = w - v;
        let ok = match key.2.as_bytes()[0] {
            b'C' => d.abs() <= 0.5 * MSM7_PR_M + PRINT + 1e-9,
            b'L' => {
                let n = d.round();
                let arc = (key.1.clone(), key.2.clone());
                let same_arc = dlli & 1 == 0;
                let prev = shifts.insert(arc, n);
                if same_arc && prev.is_some_and(|p| p != n) {
                    problems.push(format!("{key:?}: phase shift changed inside an arc"));
                }
                if lli & 1 == 1 && dlli & 1 == 0 {
                    problems.push(format!("{key:?}: loss of lock not kept"));
                }
                (d - n).abs() <= 0.5 * MSM7_CP_M / MIN_WAVELENGTH_M + PRINT + 1e-9
            }
            b'D' => d.abs() <= 0.5 * MSM7_RATE_M_S / MIN_WAVELENGTH_M + PRINT + extra_doppler_hz,
            _ => d.abs() <= 0.5 * MSM7_CNR_DBHZ + PRINT + extra_snr,
        };
        if !ok {
            problems.push(format!("{key:?}: original {v}, decoded {w}"));
        }
    }
    for key in decoded.keys() {
        if !original.contains_key(key) {
            problems.push(format!("{key:?}: decoded, not in the original"));
        }
    }
    assert!(
        problems.is_empty(),
        "{name}: {} problems over {compared} values, e.g.\n{}",
        problems.len(),
        problems
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(compared > 1000, "{name}: {compared} values compared");
    eprintln!("{name}: signals the decoder does not know (not compared): {unknown:?}");
    compared
}

/// Ephemerides of a RINEX navigation file keyed by satellite, toe (GLONASS: tb) and message
/// (Galileo I/NAV and F/NAV records of one toe differ in their clocks).
fn nav_records(path: &Path) -> BTreeMap<(String, i64, String), obs::nav::Ephemeris> {
    let text = obs::open_decompressed(path).expect("navigation file");
    let file = obs::nav::read(text).expect("navigation reads");
    file.ephemerides
        .into_iter()
        .map(|e| {
            let key = match &e {
                obs::nav::Ephemeris::Kepler(k) => (
                    k.sat.to_string(),
                    k.toe.gpst_ns(),
                    format!("{:?}", k.message),
                ),
                obs::nav::Ephemeris::Glonass(g) => {
                    (g.sat.to_string(), g.toc.gpst_ns(), "FDMA".into())
                }
            };
            (key, e)
        })
        .collect()
}

/// Every record of `decoded` equals the record of `original` of the same satellite and toe to
/// the resolution of the RTCM fields (the coarsest of the five messages for each field).
fn check_ephemerides(name: &str, original: &Path, decoded: &Path) -> usize {
    use obs::nav::Ephemeris::{Glonass, Kepler};
    let orig = nav_records(original);
    let dec = nav_records(decoded);
    assert!(dec.len() > 20, "{name}: {} ephemerides decoded", dec.len());
    let sc = 3.141_592_653_589_8;
    let p2 = |n: i32| 2f64.powi(n);
    for (key, d) in &dec {
        let o = orig
            .get(key)
            .unwrap_or_else(|| panic!("{name}: decoded {key:?} is not in the original"));
        let fields: Vec<(&str, f64, f64, f64)> = match (o, d) {
            (Kepler(a), Kepler(b)) => vec![
                ("sqrt_a", a.sqrt_a_sqrt_m, b.sqrt_a_sqrt_m, p2(-19)),
                ("e", a.e, b.e, p2(-33)),
                ("m0", a.m0_rad, b.m0_rad, p2(-31) * sc),
                ("omega0", a.omega0_rad, b.omega0_rad, p2(-31) * sc),
                ("i0", a.i0_rad, b.i0_rad, p2(-31) * sc),
                ("omega", a.omega_rad, b.omega_rad, p2(-31) * sc),
                (
                    "omega_dot",
                    a.omega_dot_rad_per_s,
                    b.omega_dot_rad_per_s,
                    p2(-43) * sc,
                ),
                (
                    "delta_n",
                    a.delta_n_rad_per_s,
                    b.delta_n_rad_per_s,
                    p2(-43) * sc,
                ),
                ("idot", a.idot_rad_per_s, b.idot_rad_per_s, p2(-43) * sc),
                ("cuc", a.cuc_rad, b.cuc_rad, p2(-29)),
                ("crs", a.crs_m, b.crs_m, p2(-5)),
                ("af0", a.af0_s, b.af0_s, p2(-31)),
                ("af1", a.af1_s_per_s, b.af1_s_per_s, p2(-43)),
                ("toc", a.toc.gpst_ns() as f64, b.toc.gpst_ns() as f64, 0.0),
                ("iode", f64::from(a.iode), f64::from(b.iode), 0.0),
                ("health", f64::from(a.health), f64::from(b.health), 0.0),
            ],
            (Glonass(a), Glonass(b)) => (0..3)
                .flat_map(|i| {
                    [
                        ("pos", a.pos_m[i], b.pos_m[i], p2(-11) * 1e3),
                        ("vel", a.vel_m_per_s[i], b.vel_m_per_s[i], p2(-20) * 1e3),
                        ("acc", a.acc_m_per_s2[i], b.acc_m_per_s2[i], p2(-30) * 1e3),
                    ]
                })
                .chain([
                    ("tau_n", a.minus_tau_n_s, b.minus_tau_n_s, p2(-30)),
                    ("gamma_n", a.gamma_n, b.gamma_n, p2(-40)),
                    (
                        "channel",
                        f64::from(a.frequency_channel),
                        f64::from(b.frequency_channel),
                        0.0,
                    ),
                ])
                .collect(),
            _ => panic!("{name}: {key:?} changed kind"),
        };
        for (f, a, b, scale) in fields {
            // Half a unit of the field, and the 12 significant digits of a RINEX value.
            let tol = 0.5 * scale + 1e-11 * a.abs().max(b.abs()) + 1e-15;
            assert!(
                (a - b).abs() <= tol,
                "{name}: {key:?} {f}: original {a}, decoded {b}"
            );
        }
    }
    dec.len()
}

#[test]
fn issue_24_encoder_round_trip_through_convbin_and_our_decoder() {
    let obs_file = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let dir = scratch("encode");
    let (stream, stderr) = encode(&obs_file, &nav, &dir, &[]);
    assert!(stderr.contains("900 epochs"), "{stderr}");
    let sent: usize = stderr
        .split(" ephemerides")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("ephemerides sent in {stderr}"));
    let original = read_values(Path::new(&obs_file));
    // The independent decoder.
    let theirs = read_values(&convbin(
        stream.to_str().expect("utf-8"),
        "2024/01/01 12:00:00",
        &dir,
    ));
    // RTKLIB 2.4.3 holds C/N0 in quarter dB-Hz and Doppler in an f32.
    let n_theirs = check_decoded("convbin", &original, &theirs, 0.125, 1.5e-3);
    let ours_dir = dir.join("ours");
    let (ours_obs, ours_nav, _) = convert(stream.to_str().expect("utf-8"), &ours_dir, &[]);
    let ours = read_values(&ours_obs);
    let n_ours = check_decoded("ours", &original, &ours, 0.0, 0.0);
    let n_eph = check_ephemerides("ours", Path::new(&nav), &ours_nav);
    let n_eph_rtklib = check_ephemerides("convbin", Path::new(&nav), &dir.join("rtklib.nav"));
    // Every ephemeris sent comes back from both decoders (I/NAV and F/NAV apart).
    assert_eq!(
        (n_eph, n_eph_rtklib),
        (sent, sent),
        "ephemerides sent {sent}"
    );
    eprintln!(
        "encoded TLSE 15 min: {n_theirs} values equal after convbin, {n_ours} after ours; \
         {n_eph} ephemerides (ours), {n_eph_rtklib} (convbin) equal to the originals"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Largest growth of `live`'s peak memory from a 20 min to a 60 min stream at 1 Hz (2 400 more
/// epochs): the summary's per-epoch compact records (88 bytes each, 211 kB, twice that while
/// their vector doubles), the events in flight between the reader thread and the engine (a
/// channel of 256, about 0.7 MB of decoded epochs, more or less full with the machine's load)
/// and allocator slack. Keeping each epoch's decoded signals (about 60 signals × 48 bytes) or
/// its rows would add more than 7 MB.
const LIVE_GROWTH_LIMIT_KB: u64 = 1536;

#[test]
fn issue_24_live_memory_is_flat_in_stream_length() {
    const LONG_S: usize = 3600;
    const SHORT_S: usize = 1200;
    let dir = scratch("memory");
    let sim = dir.join("sim");
    run_ok(&[
        "simulate",
        "--out",
        sim.to_str().expect("utf-8"),
        "--duration-s",
        &LONG_S.to_string(),
        "--interval-s",
        "1",
    ]);
    let long_obs = sim.join("sim.obs.rnx");
    let short_obs = dir.join("short.obs.rnx");
    let text = std::fs::read_to_string(&long_obs).expect("simulated file");
    std::fs::write(&short_obs, common::cut_obs(&text, SHORT_S)).expect("write");
    let nav = sim.join("sim.nav.rnx");
    let nav = nav.to_str().expect("utf-8");
    let (long, _) = encode(
        long_obs.to_str().expect("utf-8"),
        nav,
        &dir.join("long"),
        &[],
    );
    let (short, _) = encode(
        short_obs.to_str().expect("utf-8"),
        nav,
        &dir.join("short"),
        &[],
    );
    let station = "4627851.6,119640.4,4372993.8";
    let peak = |stream: &Path| {
        common::peak_kb(&[
            "live",
            "--source",
            stream.to_str().expect("utf-8"),
            "--truth",
            station,
        ])
    };
    let (Some(short_kb), Some(long_kb)) = (peak(&short), peak(&long)) else {
        eprintln!("no /proc/PID/status here: live memory not measured");
        return;
    };
    eprintln!("live peak memory: {short_kb} kB on 20 min, {long_kb} kB on 60 min at 1 Hz");
    assert!(
        long_kb < short_kb + LIVE_GROWTH_LIMIT_KB,
        "live peak {short_kb} kB on 20 min, {long_kb} kB on 60 min"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Largest growth of `live`'s peak memory from the first 6 h to the whole day of NIST at 30 s
/// (2 135 more epochs; 6 200 more ephemerides received, Galileo I/NAV and F/NAV every 10 min):
/// the summary's compact records (188 kB, twice that while their vector doubles), the events in
/// flight between the reader thread and the engine (a channel of 256: up to about 1 MB of
/// decoded epochs, more or less full with the machine's load) and allocator slack. Keeping
/// every ephemeris received (as before) grew it by 3.9 MB (9.8 to 13.8 MB).
const LIVE_DAY_GROWTH_LIMIT_KB: u64 = 2048;

#[test]
fn issue_24_live_memory_is_flat_over_a_day_of_ephemerides() {
    let dir = scratch("memory-day");
    let (day, _) = encode(
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        &dir,
        &[],
    );
    // The first quarter of the stream (the frame cut at the end is dropped by its CRC).
    let bytes = std::fs::read(&day).expect("stream");
    let quarter = dir.join("quarter.rtcm3");
    std::fs::write(&quarter, &bytes[..bytes.len() / 4]).expect("write");
    let truth = truth_csv();
    let peak = |stream: &Path| {
        common::peak_kb(&[
            "live",
            "--source",
            stream.to_str().expect("utf-8"),
            "--systems",
            "G,E",
            "--truth-csv",
            &truth,
            "--marker",
            "NIST",
        ])
    };
    let (Some(short_kb), Some(long_kb)) = (peak(&quarter), peak(&day)) else {
        eprintln!("no /proc/PID/status here: live memory not measured");
        return;
    };
    eprintln!("live peak memory on NIST 2023-001: {short_kb} kB on 6 h, {long_kb} kB on 24 h");
    assert!(
        long_kb < short_kb + LIVE_DAY_GROWTH_LIMIT_KB,
        "live peak {short_kb} kB on 6 h, {long_kb} kB on 24 h"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_24_live_rows_carry_the_monitors_alarms_on_the_faulty_satellite() {
    // A simulated 20 min at 1 Hz with a 20 m step on G21's code and carrier from 600 s,
    // encoded as a stream: the range-domain test (monitor's) alarms on G21 from the step on,
    // the position test detects and excludes it on the same epochs, and nothing else alarms.
    const STEP_AT_S: usize = 600;
    let dir = scratch("alarms");
    let sim = dir.join("sim");
    let station = "4627851.6,119640.4,4372993.8";
    run_ok(&[
        "simulate",
        "--out",
        sim.to_str().expect("utf-8"),
        "--duration-s",
        "1200",
        "--interval-s",
        "1",
        "--fault-step",
        &format!("G21:{STEP_AT_S}:20"),
    ]);
    let obs_file = sim.join("sim.obs.rnx");
    let nav = sim.join("sim.nav.rnx");
    let (stream, _) = encode(
        obs_file.to_str().expect("utf-8"),
        nav.to_str().expect("utf-8"),
        &dir,
        &[],
    );
    let (csv, _) = run_ok(&[
        "live",
        "--source",
        stream.to_str().expect("utf-8"),
        "--truth",
        station,
    ]);
    let (header, rows) = rows(&csv);
    for c in [
        "fault_detected",
        "test_statistic",
        "test_threshold",
        "hpl_exceeds_hal",
        "vpl_exceeds_val",
        "los_monitored",
        "los_alarms",
        "max_abs_normalised",
    ] {
        assert!(header.iter().any(|h| h == c), "column {c} in {header:?}");
    }
    assert_eq!(rows.len(), 1200);
    let t0 = rows[0]["time_gpst"].clone();
    let mut alarm_epochs = 0;
    for (i, r) in rows.iter().enumerate() {
        let faulty = i >= STEP_AT_S;
        let want = if faulty { "G21" } else { "" };
        assert_eq!(
            r["los_alarms"], want,
            "epoch {i} ({}) from {t0}",
            r["time_gpst"]
        );
        if r["status"] == "ok" {
            assert!(
                r["los_monitored"].parse::<usize>().expect("count") >= 10,
                "{r:?}"
            );
            assert_eq!(
                r["fault_detected"],
                if faulty { "1" } else { "0" },
                "epoch {i}"
            );
            assert_eq!(r["excluded"], want, "epoch {i}");
            // 40/50 m alert limits against PLs of a few metres.
            assert_eq!(
                (r["hpl_exceeds_hal"].as_str(), r["vpl_exceeds_val"].as_str()),
                ("0", "0")
            );
            let norm: f64 = r["max_abs_normalised"].parse().expect("number");
            // The step is 20 m against a σ of about 1 m.
            assert_eq!(norm > 5.33, faulty, "epoch {i}: max |r/σ| {norm}");
        }
        alarm_epochs += usize::from(faulty);
    }
    // The same statistic as `monitor` on the RINEX file: the same (epoch, satellite) alarms.
    let mon = dir.join("monitor");
    run_ok(&[
        "monitor",
        "--obs",
        obs_file.to_str().expect("utf-8"),
        "--nav",
        nav.to_str().expect("utf-8"),
        "--truth",
        station,
        "--out",
        mon.to_str().expect("utf-8"),
    ]);
    let residuals = std::fs::read_to_string(mon.join("residuals.csv")).expect("residuals.csv");
    let (_, monitored) = self::rows(&residuals);
    // The epochs as times (`live` writes them with milliseconds, docs/output.md).
    let ns = |text: &str| {
        obs::Epoch::parse_iso8601(text, obs::TimeSystem::Gpst)
            .expect("ISO 8601 time")
            .gpst_ns()
    };
    let mut monitor_alarms: Vec<(i64, String)> = monitored
        .iter()
        .filter(|r| r["alarm"] == "1")
        .map(|r| (ns(&r["time_gpst"]), r["sat"].clone()))
        .collect();
    monitor_alarms.sort();
    let mut live_alarms: Vec<(i64, String)> = rows
        .iter()
        .filter(|r| !r["los_alarms"].is_empty())
        .flat_map(|r| {
            r["los_alarms"]
                .split(';')
                .map(|s| (ns(&r["time_gpst"]), s.to_string()))
                .collect::<Vec<_>>()
        })
        .collect();
    live_alarms.sort();
    assert_eq!(live_alarms.len(), alarm_epochs);
    assert_eq!(live_alarms, monitor_alarms);
    // JSON rows carry the same members.
    let (json, _) = run_ok(&[
        "live",
        "--source",
        stream.to_str().expect("utf-8"),
        "--truth",
        station,
        "--format",
        "json",
    ]);
    let last: serde_json::Value =
        serde_json::from_str(json.lines().last().expect("a row")).expect("JSON");
    assert_eq!(last["los_alarms"], serde_json::json!(["G21"]));
    assert_eq!(last["fault_detected"], serde_json::json!(true));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Legacy 1004/1012 resolution: pseudorange 0.02 m (L2: the L1 value plus the 0.02 m
/// difference), phase range 0.0005 m from the L1 pseudorange, C/N0 0.25 dB-Hz.
const LEGACY_PR_M: f64 = 0.02;
const LEGACY_CP_M: f64 = 0.0005;
const LEGACY_CNR_DBHZ: f64 = 0.25;

/// Compares the GPS and GLONASS values of a decoded legacy stream with the RINEX they were
/// encoded from: every decoded value is the original at the legacy resolution (phases after
/// the arc's integer shift), every original L1 C/A pseudorange and every GPS L2 P(Y) (`C2W`)
/// value is decoded, and each loss-of-lock bit of L1 is kept.
fn check_legacy(name: &str, original: &Values, decoded: &Values) -> usize {
    let legacy = |sat: &str| matches!(sat.as_bytes().first(), Some(b'G' | b'R'));
    let mut problems = Vec::new();
    let mut shifts: BTreeMap<(String, String), f64> = BTreeMap::new();
    let mut compared = 0;
    for (key, &(w, dlli)) in decoded.iter().filter(|(k, _)| legacy(&k.1)) {
        let Some(&(v, lli)) = original.get(key) else {
            problems.push(format!("{key:?}: decoded {w}, not in the original"));
            continue;
        };
        compared += 1;
        let d = w - v;
        let ok = match key.2.as_bytes()[0] {
            b'C' => {
                let tol = if key.2.as_bytes()[1] == b'1' {
                    0.5
                } else {
                    1.0
                };
                d.abs() <= tol * LEGACY_PR_M + PRINT + 1e-9
            }
            b'L' => {
                let n = d.round();
                let prev = shifts.insert((key.1.clone(), key.2.clone()), n);
                if dlli & 1 == 0 && prev.is_some_and(|p| p != n) {
                    problems.push(format!("{key:?}: phase shift changed inside an arc"));
                }
                if lli & 1 == 1 && dlli & 1 == 0 {
                    problems.push(format!("{key:?}: loss of lock not kept"));
                }
                (d - n).abs() <= 0.5 * LEGACY_CP_M / 0.18 + PRINT + 1e-9
            }
            b'S' => d.abs() <= 0.5 * LEGACY_CNR_DBHZ + PRINT + 1e-9,
            _ => {
                problems.push(format!("{key:?}: legacy messages carry no {}", key.2));
                false
            }
        };
        if !ok {
            problems.push(format!("{key:?}: original {v}, decoded {w}"));
        }
    }
    for key in original.keys() {
        let must = (key.1.starts_with('G') && (key.2 == "C1C" || key.2 == "C2W"))
            || (key.1.starts_with('R') && key.2 == "C1C");
        if must && !decoded.contains_key(key) {
            problems.push(format!("{key:?}: not decoded"));
        }
    }
    assert!(
        problems.is_empty(),
        "{name}: {} problems over {compared} values, e.g.\n{}",
        problems.len(),
        problems
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(compared > 10_000, "{name}: {compared} values compared");
    compared
}

#[test]
fn issue_24_legacy_1004_1012_through_convbin_and_our_decoder() {
    // GPS and GLONASS as 1004/1012, the other constellations as MSM7 in the same epochs.
    let obs_file = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let dir = scratch("legacy");
    let (stream, _) = encode(&obs_file, &nav, &dir, &["--messages", "legacy"]);
    let original = read_values(Path::new(&obs_file));
    let theirs = read_values(&convbin(
        stream.to_str().expect("utf-8"),
        "2024/01/01 12:00:00",
        &dir,
    ));
    let n_theirs = check_legacy("convbin", &original, &theirs);
    let (ours_obs, _, stderr) = convert(stream.to_str().expect("utf-8"), &dir.join("ours"), &[]);
    assert!(
        stderr.contains("1004×900") && stderr.contains("1012×900"),
        "{stderr}"
    );
    let ours = read_values(&ours_obs);
    let n_ours = check_legacy("ours", &original, &ours);
    // The epochs are assembled across legacy and MSM messages: every epoch has G, R, E and C.
    let mut systems: BTreeMap<i64, std::collections::BTreeSet<char>> = BTreeMap::new();
    for k in ours.keys() {
        systems
            .entry(k.0)
            .or_default()
            .insert(k.1.chars().next().unwrap_or(' '));
    }
    assert_eq!(systems.len(), 900);
    assert!(
        systems
            .values()
            .all(|s| ['G', 'R', 'E', 'C'].iter().all(|c| s.contains(c))),
        "an epoch without one of G, R, E, C"
    );
    eprintln!("legacy TLSE 15 min: {n_theirs} G/R values equal after convbin, {n_ours} after ours");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The help block of each `--option` of a command's `--help`: its line and the description
/// lines under it.
fn help_blocks(command: &str) -> BTreeMap<String, String> {
    let (help, _) = run_ok(&[command, "--help"]);
    let mut blocks: BTreeMap<String, String> = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in help.lines() {
        let t = line.trim_start();
        if t.starts_with("--") || t.starts_with("-h, ") {
            let name = t
                .trim_start_matches("-h, ")
                .split(|c: char| c == ' ' || c == '<')
                .next()
                .unwrap_or("")
                .trim_start_matches("--")
                .to_string();
            blocks.insert(name.clone(), t.to_string());
            current = Some(name);
        } else if t.is_empty() || !line.starts_with(' ') {
            current = None;
        } else if let Some(c) = &current {
            if let Some(b) = blocks.get_mut(c) {
                b.push('\n');
                b.push_str(t);
            }
        }
    }
    blocks
}

#[test]
fn issue_24_live_takes_solves_engine_options() {
    // Every option of solve is either an engine option, which live accepts with the same
    // name, help, default and values, or one that has no meaning on a stream.
    const ENGINE: &[&str] = &[
        "calibration",
        "combination",
        "systems",
        "beidou-geo",
        "smoothing-s",
        "elevation-mask-deg",
        "signals",
        "lli",
        "sis-sigma",
        "iono-residual-share",
        "tropo-zenith-sigma-m",
        "k-h",
        "k-v",
        "pfa",
        "fault-mode-pl",
        "p-sat",
        "propagator",
        "sigma-phase-m",
        "solid-tide",
        "truth",
        "truth-csv",
        "weighting",
        "config",
        "help",
    ];
    // The same option with a meaning of its own in live (the rows' alert-limit columns, solve's
    // Stanford diagrams): the same default.
    const SAME_DEFAULT: &[&str] = &["alert-limits"];
    // Files (a stream carries its observations and ephemerides; no precise products in real
    // time), the ephemeris rule (real time: `transmitted`), the batch and the plot options, the
    // map exports beside a file output, and the σ_SIS estimate over a whole run (its `apply`
    // is a second pass).
    const NOT_FOR_A_STREAM: &[&str] = &[
        "export",
        "estimate-sis",
        "sis-out",
        "obs",
        "nav",
        "sp3",
        "clk",
        "antex",
        "bias",
        "bias-outside-validity",
        "continuous",
        "ephemeris",
        "format",
        "out",
        "out-dir",
        "jobs",
        "plots",
        "report",
        "time-axis",
    ];
    let solve = help_blocks("solve");
    let live = help_blocks("live");
    for name in solve.keys() {
        assert!(
            ENGINE.contains(&name.as_str())
                || NOT_FOR_A_STREAM.contains(&name.as_str())
                || SAME_DEFAULT.contains(&name.as_str()),
            "solve --{name}: neither an engine option of live nor classed as not for a stream"
        );
    }
    let mut differ = Vec::new();
    for name in ENGINE {
        match (solve.get(*name), live.get(*name)) {
            (Some(a), Some(b)) if a == b => {}
            (a, b) => differ.push(format!("--{name}:\nsolve: {a:?}\nlive:  {b:?}")),
        }
    }
    for name in SAME_DEFAULT {
        let default = |b: Option<&String>| {
            b.and_then(|b| b.split("[default: ").nth(1))
                .map(|d| d.split(']').next().unwrap_or("").to_string())
        };
        let (a, b) = (default(solve.get(*name)), default(live.get(*name)));
        if a.is_none() || a != b {
            differ.push(format!("--{name}: defaults {a:?} and {b:?}"));
        }
    }
    assert!(differ.is_empty(), "{}", differ.join("\n\n"));
    // And the options are used: live with the exact propagator and fault-mode PLs always
    // gives other PLs than with the defaults.
    let file = rtcm("week-rollover-STR24.rtcm3");
    let (a, _) = run_ok(&["live", "--source", &file, "--date", "2018-07-14"]);
    let (b, _) = run_ok(&[
        "live",
        "--source",
        &file,
        "--date",
        "2018-07-14",
        "--propagator",
        "exact",
        "--sigma-phase-m",
        "0.05",
        "--fault-mode-pl",
        "always",
    ]);
    let (_, ra) = rows(&a);
    let (_, rb) = rows(&b);
    assert_eq!(ra.len(), rb.len());
    let changed = ra
        .iter()
        .zip(&rb)
        .filter(|(x, y)| x["status"] == "ok" && y["status"] == "ok" && x["vpl_m"] != y["vpl_m"])
        .count();
    assert!(
        changed > ra.len() / 2,
        "{changed} of {} rows changed",
        ra.len()
    );
}
