//! Issue 17 item 8: headers real software writes (codes that are not RINEX 3/4 codes) and
//! leap-second epochs, through the binary.

mod common;

use std::path::{Path, PathBuf};

use common::{data, pvt_app, truth_csv};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-headers-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn stations(name: &str) -> PathBuf {
    data().join("stations").join(name)
}

fn arg(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

fn json(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// CUT0 2015 (BNC 2.12) lists `SX1 SX5 SX7 SX8` among its Galileo codes: the file is read,
/// the four columns skipped with one warning naming them, every other value under its own code.
#[test]
fn issue_17_bnc_header_codes_are_skipped_not_fatal() {
    let cut0 = stations("CUT0194M.15O");
    let out = pvt_app(&["inspect", "--json", arg(&cut0)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    let skipped: Vec<(String, u64)> = v["skipped_codes"]
        .as_array()
        .expect("skipped_codes")
        .iter()
        .map(|c| {
            assert_eq!(c["system"], "E");
            (
                c["code"].as_str().expect("code").to_string(),
                c["line"].as_u64().expect("line"),
            )
        })
        .collect();
    let want: Vec<(String, u64)> = ["SX1", "SX5", "SX7", "SX8"]
        .iter()
        .map(|c| (c.to_string(), 17))
        .collect();
    assert_eq!(skipped, want);
    assert_eq!(v["skipped_count"], 0, "{}", v["skipped"]);
    let codes = v["systems"]["E"]["codes"].as_array().expect("E codes");
    assert_eq!(
        codes,
        &["C1X", "L1X", "C5X", "L5X", "C7X", "L7X", "C8X", "L8X"]
            .map(serde_json::Value::from)
            .to_vec()
    );

    // Independent check of the column bookkeeping: the same file with the four codes renamed
    // to what they are (S1X S5X S7X S8X, valid RINEX 3) is read with 12 Galileo columns; every
    // value of the 8 common codes must be the same in both readings.
    let text = std::fs::read_to_string(&cut0).expect("CUT0 reads");
    let renamed = text.replacen(
        "E   12 C1X L1X SX1 C5X L5X SX5 C7X L7X SX7 C8X L8X SX8",
        "E   12 C1X L1X S1X C5X L5X S5X C7X L7X S7X C8X L8X S8X",
        1,
    );
    assert_ne!(renamed, text, "CUT0 header line as documented");
    let dir = temp_dir("bnc");
    let fixed = dir.join("CUT0-renamed.15O");
    std::fs::write(&fixed, renamed).expect("write the derived file");
    let values = |p: &Path| -> Vec<(String, String, Option<f64>)> {
        let mut r = obs::open(p).expect("opens");
        let h = r.header().clone();
        let mut rows = Vec::new();
        for e in r.by_ref() {
            let e = e.expect("no I/O error");
            for s in e
                .iter()
                .filter(|s| s.sat.system == obs::Constellation::Galileo)
            {
                for (c, o) in h.codes(obs::Constellation::Galileo).iter().zip(s.obs) {
                    rows.push((s.sat.to_string(), c.to_string(), o.value));
                }
            }
        }
        assert!(r.skipped().is_empty(), "{:?}", r.skipped());
        rows
    };
    let with_skip = values(&cut0);
    let common: Vec<_> = values(&fixed)
        .into_iter()
        .filter(|(_, c, _)| !c.starts_with('S'))
        .collect();
    assert!(
        with_skip.len() >= 8 * 36,
        "{} Galileo values",
        with_skip.len()
    );
    assert_eq!(with_skip, common);

    // Solve reads it too, says which columns it skipped, and positions: GPS iono-free L1 C/A +
    // L2 P(Y) against the IGS truth, within 1.5 x the RTKLIB figures of the data README
    // (CUT0 G+E: H95 3.17 m, V95 5.61 m).
    let csv = dir.join("cut0.csv");
    let out = pvt_app(&[
        "solve",
        "--obs",
        arg(&cut0),
        "--nav",
        arg(&stations("BRDC194M.15P")),
        "--systems",
        "G",
        "--signals",
        "G=C1C+C2W",
        "--truth-csv",
        &truth_csv(),
        "--out",
        arg(&csv),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let warnings: Vec<&str> = stderr.lines().filter(|l| l.contains("SX1")).collect();
    assert_eq!(warnings.len(), 1, "{stderr}");
    for code in ["SX1", "SX5", "SX7", "SX8"] {
        assert!(warnings[0].contains(code), "{stderr}");
    }
    let rows = std::fs::read_to_string(&csv).expect("CSV written");
    let header: Vec<&str> = rows.lines().next().expect("header").split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).expect(n);
    let (ce, cn, cu) = (col("err_e_m"), col("err_n_m"), col("err_u_m"));
    let (mut h, mut v) = (Vec::new(), Vec::new());
    for line in rows.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if let (Ok(e), Ok(n), Ok(u)) = (
            f[ce].parse::<f64>(),
            f[cn].parse::<f64>(),
            f[cu].parse::<f64>(),
        ) {
            h.push(e.hypot(n));
            v.push(u.abs());
        }
    }
    assert!(h.len() >= 30, "{} solved epochs of 36", h.len());
    let p95 = |x: &mut Vec<f64>| {
        x.sort_by(f64::total_cmp);
        x[((0.95 * x.len() as f64).ceil() as usize).clamp(1, x.len()) - 1]
    };
    const RTKLIB_H95_M: f64 = 3.17;
    const RTKLIB_V95_M: f64 = 5.61;
    let (h95, v95) = (p95(&mut h), p95(&mut v));
    assert!(h95 < 1.5 * RTKLIB_H95_M, "H95 {h95}");
    assert!(v95 < 1.5 * RTKLIB_V95_M, "V95 {v95}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Any code that is not a RINEX 3/4 code for its system (private, a band the system does not
/// have) is skipped with one warning; a header with nothing else is an error naming them.
#[test]
fn issue_17_unknown_codes_in_any_system_are_skipped() {
    let text = std::fs::read_to_string(stations("CUT0194M.15O")).expect("CUT0 reads");
    // GPS: C5X becomes C6X (GPS has no band 6); its column, and only it, goes.
    let changed = text.replacen(
        "G   15 C1C L1C S1C C1W L1W S1W C2X L2X S2X C2W L2W S2W C5X",
        "G   15 C1C L1C S1C C1W L1W S1W C2X L2X S2X C2W L2W S2W C6X",
        1,
    );
    assert_ne!(changed, text);
    let dir = temp_dir("unknown");
    let p = dir.join("derived.15O");
    std::fs::write(&p, &changed).expect("write");
    let out = pvt_app(&["inspect", "--json", arg(&p)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    let named: Vec<String> = v["skipped_codes"]
        .as_array()
        .expect("list")
        .iter()
        .map(|c| {
            format!(
                "{} {}",
                c["system"].as_str().unwrap_or(""),
                c["code"].as_str().unwrap_or("")
            )
        })
        .collect();
    assert_eq!(named, ["E SX1", "E SX5", "E SX7", "E SX8", "G C6X"]);
    let g = v["systems"]["G"]["codes"].as_array().expect("G codes");
    assert_eq!(g.len(), 14);
    assert!(!g.contains(&serde_json::Value::from("C5X")));
    assert_eq!(g[12], "L5X");
    assert_eq!(g[13], "S5X");
    // The Galileo and the other GPS values are those of the unchanged file.
    let base = json(&pvt_app(&[
        "inspect",
        "--json",
        arg(&stations("CUT0194M.15O")),
    ]));
    assert_eq!(v["systems"]["E"], base["systems"]["E"]);
    for c in ["C1C", "C2W", "L5X", "S5X"] {
        assert_eq!(
            v["systems"]["G"]["per_code"][c], base["systems"]["G"]["per_code"][c],
            "{c}"
        );
    }
    // Only unknown codes: refused, naming them.
    let hl = |content: &str, label: &str| format!("{content:<60}{label}\n");
    let only = [
        hl(
            "     3.04           OBSERVATION DATA    G",
            "RINEX VERSION / TYPE",
        ),
        hl("G    2 SX1 QQ9", "SYS / # / OBS TYPES"),
        hl(
            "  2024     1     1     0     0    0.0000000     GPS",
            "TIME OF FIRST OBS",
        ),
        hl("", "END OF HEADER"),
        "> 2024 01 01 00 00  0.0000000  0  1\nG01  20520514.852   107836021.757\n".to_string(),
    ]
    .concat();
    let p = dir.join("only.rnx");
    std::fs::write(&p, only).expect("write");
    let out = pvt_app(&["inspect", arg(&p)]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("SX1") && stderr.contains("QQ9"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// GPST seconds since 2016-12-31T00:00:00 GPST as the UTC label of that instant, by the IERS
/// rule (Bulletin C 52): GPST - UTC = 17 s until the leap second 2016-12-31T23:59:60 UTC
/// (GPST 2017-01-01T00:00:17), 18 s after it. Independent of the code under test.
fn utc_label(gpst_s: f64) -> (i32, u32, u32, u32, u32, f64) {
    const DAY_S: f64 = 86_400.0;
    if (DAY_S + 17.0..DAY_S + 18.0).contains(&gpst_s) {
        return (2016, 12, 31, 23, 59, 60.0 + (gpst_s - DAY_S - 17.0));
    }
    let u = if gpst_s < DAY_S + 17.0 {
        gpst_s - 17.0
    } else {
        gpst_s - 18.0
    };
    let (date, r) = if u < DAY_S {
        ((2016, 12, 31), u)
    } else {
        ((2017, 1, 1), u - DAY_S)
    };
    let h = (r / 3600.0).floor();
    let m = ((r - 3600.0 * h) / 60.0).floor();
    (
        date.0,
        date.1,
        date.2,
        h as u32,
        m as u32,
        r - 3600.0 * h - 60.0 * m,
    )
}

/// The simulator's GPST file rewritten with UTC time tags (TIME OF FIRST/LAST OBS `UTC`).
fn to_utc_tags(text: &str) -> String {
    let gpst_s = |y: &str, mo: &str, d: &str, h: &str, mi: &str, s: &str| -> f64 {
        let num = |t: &str| t.trim().parse::<f64>().expect("number");
        let day = if (num(y), num(mo), num(d)) == (2016.0, 12.0, 31.0) {
            0.0
        } else {
            1.0
        };
        day * 86_400.0 + num(h) * 3600.0 + num(mi) * 60.0 + num(s)
    };
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with('>') {
            let t = gpst_s(
                &line[2..6],
                &line[7..9],
                &line[10..12],
                &line[13..15],
                &line[16..18],
                &line[18..29],
            );
            let (y, mo, d, h, mi, s) = utc_label(t);
            out.push_str(&format!(
                "> {y:4} {mo:02} {d:02} {h:02} {mi:02}{s:11.7}{}\n",
                &line[29..]
            ));
        } else if line.get(60..).is_some_and(|l| {
            l.starts_with("TIME OF FIRST OBS") || l.starts_with("TIME OF LAST OBS")
        }) {
            let f: Vec<&str> = line[..43].split_whitespace().collect();
            let t = gpst_s(f[0], f[1], f[2], f[3], f[4], f[5]);
            let (y, mo, d, h, mi, s) = utc_label(t);
            let fields = format!("{y:6}{mo:6}{d:6}{h:6}{mi:6}{s:13.7}     UTC");
            out.push_str(&format!("{fields:<60}{}\n", &line[60..]));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// A 1 Hz file tagged in UTC across 2016-12-31T23:59:60: the leap-second epoch is its own
/// epoch (not 00:00:00 of the next day), and solving it gives the same rows, byte for byte, as
/// the same data tagged in GPST.
#[test]
fn issue_17_leap_second_epoch_is_distinct_and_correct() {
    let dir = temp_dir("leap");
    let sim = dir.join("sim");
    let out = pvt_app(&[
        "simulate",
        "--out",
        arg(&sim),
        "--start",
        "2016-12-31T23:58:00",
        "--duration-s",
        "240",
        "--interval-s",
        "1",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let gpst_file = sim.join("sim.obs.rnx");
    let text = std::fs::read_to_string(&gpst_file).expect("simulated file");
    let utc_text = to_utc_tags(&text);
    assert!(
        utc_text.contains("> 2016 12 31 23 59 60.0000000"),
        "leap second in the file"
    );
    let utc_file = dir.join("utc.obs.rnx");
    std::fs::write(&utc_file, &utc_text).expect("write");

    let out = pvt_app(&["inspect", "--json", arg(&utc_file)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    assert_eq!(v["time_system"], "UTC");
    assert_eq!(v["epochs"], 240);
    assert_eq!(v["epoch_gaps"], 0);
    assert_eq!(v["first_epoch"], "2016-12-31T23:57:43");
    assert_eq!(v["last_epoch"], "2017-01-01T00:01:41");
    assert_eq!(v["skipped_count"], 0, "{}", v["skipped"]);

    let truth = "4627851.6,119640.4,4372993.8";
    let solve = |obs: &Path, csv: &Path| {
        let out = pvt_app(&[
            "solve",
            "--obs",
            arg(obs),
            "--nav",
            arg(&sim.join("sim.nav.rnx")),
            "--truth",
            truth,
            "--out",
            arg(csv),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(csv).expect("CSV")
    };
    let a = solve(&gpst_file, &dir.join("gpst.csv"));
    let b = solve(&utc_file, &dir.join("utc.csv"));
    assert_eq!(a.lines().count(), 241);
    assert!(a == b, "UTC-tagged rows differ from the GPST-tagged ones");
    // A second 60 where no leap second was inserted is a reported bad epoch, not a silent
    // 00:00:00 of the next minute.
    let wrong = text.replacen(
        "> 2016 12 31 23 59 59.0000000",
        "> 2016 12 31 23 59 60.0000000",
        1,
    );
    assert_ne!(wrong, text);
    let p = dir.join("wrong.obs.rnx");
    std::fs::write(&p, wrong).expect("write");
    let out = pvt_app(&["inspect", "--json", arg(&p)]);
    assert!(out.status.success());
    let v = json(&out);
    assert_eq!(v["skipped_count"], 1);
    assert!(
        v["skipped"][0]["reason"]
            .as_str()
            .is_some_and(|r| r.contains("no leap second")),
        "{}",
        v["skipped"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}
