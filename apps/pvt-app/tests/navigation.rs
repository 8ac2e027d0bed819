//! Issue 16: navigation data as real archives deliver it, and signal choices checked against
//! the RINEX code tables. Derived navigation files are built in a temporary folder from the
//! shared files (records removed or damaged), never copied into the repository.

mod common;

use std::path::{Path, PathBuf};

use common::{data, pvt_app, rinex, summary_number, truth_csv};

/// Tolerance on H95/V95 of an I/NAV-only or F/NAV-only file against the full one (issue 16
/// acceptance (a), (b)).
const ONE_MESSAGE_TOLERANCE: f64 = 0.05;
/// Tolerance on H95/V95 of another signal pair against the default pair (acceptance (f)).
const OTHER_PAIR_TOLERANCE: f64 = 0.25;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pvt-nav-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn gunzip(path: &Path) -> String {
    String::from_utf8(obs::read_decompressed(path).expect("readable")).expect("text")
}

/// A RINEX 3 navigation file split into its header and records (each record with its lines).
fn records(text: &str) -> (String, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let mut header = String::new();
    for l in lines.by_ref() {
        header.push_str(l);
        header.push('\n');
        if l.contains("END OF HEADER") {
            break;
        }
    }
    let mut out: Vec<Vec<String>> = Vec::new();
    for l in lines {
        if l.starts_with(' ') {
            if let Some(r) = out.last_mut() {
                r.push(l.to_string());
            }
        } else {
            out.push(vec![l.to_string()]);
        }
    }
    (header, out)
}

fn write_records(path: &Path, header: &str, recs: &[Vec<String>]) {
    let mut text = header.to_string();
    for r in recs {
        for l in r {
            text.push_str(l);
            text.push('\n');
        }
    }
    std::fs::write(path, text).expect("write nav");
}

/// The Galileo data-source word of a RINEX 3 Galileo record (value 20: line 6, second field).
fn data_source(rec: &[String]) -> u32 {
    let field = &rec[5][23..42];
    field
        .trim()
        .replace('D', "E")
        .parse::<f64>()
        .expect("data source") as u32
}

/// (H95, V95, misleading H, misleading V, solved, epochs) from the summary on stderr.
fn figures(stderr: &str) -> (f64, f64, usize, usize, usize, usize) {
    let n = |key: &str| summary_number(stderr, key);
    (
        n("H95"),
        n("V95"),
        n("misleading H") as usize,
        {
            let from = stderr.rfind("misleading H").expect("misleading figures");
            summary_number(&stderr[from..], ", V") as usize
        },
        n("solved") as usize,
        n("epochs") as usize,
    )
}

fn solve(
    obs: &str,
    nav: &str,
    extra: &[&str],
    out: &Path,
) -> (f64, f64, usize, usize, usize, usize) {
    let out_s = out.display().to_string();
    let truth = truth_csv();
    let mut args = vec![
        "solve",
        "--obs",
        obs,
        "--nav",
        nav,
        "--truth-csv",
        &truth,
        "--out",
        &out_s,
    ];
    args.extend_from_slice(extra);
    let o = pvt_app(&args);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "solve {args:?}: {stderr}");
    figures(&stderr)
}

fn within(got: f64, reference: f64, share: f64) -> bool {
    got <= reference * (1.0 + share)
}

#[test]
fn issue_16_one_galileo_message_is_enough() {
    let dir = scratch("one-message");
    let full = rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
    let (header, recs) = records(&gunzip(Path::new(&full)));
    let is_fnav = |r: &Vec<String>| r[0].starts_with('E') && data_source(r) & 2 != 0;
    let is_inav = |r: &Vec<String>| r[0].starts_with('E') && data_source(r) & 2 == 0;
    assert!(recs.iter().any(is_fnav) && recs.iter().any(is_inav));
    let inav_only = dir.join("inav.rnx");
    let fnav_only = dir.join("fnav.rnx");
    let keep = |drop: &dyn Fn(&Vec<String>) -> bool| -> Vec<Vec<String>> {
        recs.iter().filter(|r| !drop(r)).cloned().collect()
    };
    write_records(&inav_only, &header, &keep(&is_fnav));
    write_records(&fnav_only, &header, &keep(&is_inav));
    let obs = rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz");
    let reference = solve(&obs, &full, &[], &dir.join("full.csv"));
    for (name, nav) in [("I/NAV only", &inav_only), ("F/NAV only", &fnav_only)] {
        let got = solve(&obs, &nav.display().to_string(), &[], &dir.join("one.csv"));
        assert!(
            within(got.0, reference.0, ONE_MESSAGE_TOLERANCE)
                && within(got.1, reference.1, ONE_MESSAGE_TOLERANCE),
            "{name}: H95/V95 {:.3}/{:.3} against the full file's {:.3}/{:.3}",
            got.0,
            got.1,
            reference.0,
            reference.1
        );
        assert_eq!((got.2, got.3), (0, 0), "{name}: misleading epochs");
        assert_eq!(got.4, reference.4, "{name}: epochs solved");
    }
    // The note says which message served: I/NAV for all Galileo lines of the I/NAV-only file.
    let o = pvt_app(&[
        "solve",
        "--obs",
        &obs,
        "--nav",
        &inav_only.display().to_string(),
        "--out",
        &dir.join("n.csv").display().to_string(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("E lines of sight used by broadcast message: I/NAV"),
        "{stderr}"
    );
    assert!(!stderr.contains("F/NAV"), "{stderr}");
}

#[test]
fn issue_16_station_galileo_file_solves_galileo_only() {
    let dir = scratch("ajac");
    let stations = data().join("stations");
    let obs = stations.join("AJAC00FRA_R_20242090000_01D_30S_MO.crx.gz");
    let nav = stations.join("GRAS00FRA_R_20242090000_01D_EN.rnx.gz");
    let (_, _, mh, mv, solved, epochs) = solve(
        &obs.display().to_string(),
        &nav.display().to_string(),
        &["--systems", "E"],
        &dir.join("ajac.csv"),
    );
    assert!(
        solved as f64 >= 0.98 * epochs as f64,
        "{solved} of {epochs} epochs solved"
    );
    assert_eq!((mh, mv), (0, 0));
}

#[test]
fn issue_16_other_signal_pairs_stay_close_to_the_default() {
    let dir = scratch("pairs");
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let reference = solve(&obs, &nav, &[], &dir.join("default.csv"));
    for pair in ["E=C1X+C7X", "G=C1C+C5X"] {
        let got = solve(&obs, &nav, &["--signals", pair], &dir.join("pair.csv"));
        assert!(
            within(got.0, reference.0, OTHER_PAIR_TOLERANCE)
                && within(got.1, reference.1, OTHER_PAIR_TOLERANCE),
            "{pair}: H95/V95 {:.3}/{:.3} against the default's {:.3}/{:.3}",
            got.0,
            got.1,
            reference.0,
            reference.1
        );
        assert_eq!((got.2, got.3), (0, 0), "{pair}: misleading epochs");
    }
}

#[test]
fn issue_16_wrong_signals_are_usage_errors() {
    let dir = scratch("signals");
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let out = dir.join("never.csv");
    let out_s = out.display().to_string();
    let cases: &[(&[&str], &str)] = &[
        (&["--signals", "G=C1C+C1C"], "both on L1"),
        (&["--signals", "G=C1C+C1W"], "both on L1"),
        (&["--signals", "G=C1C+C7Q"], "not a GPS code"),
        (&["--signals", "E=C1C+C2W"], "not a Galileo code"),
        (&["--signals", "G=C1C+C2W+C5X"], "3 codes"),
        (&["--signals", "E=C1X+C6X"], "E6"),
        (&["--signals", "G=C1C"], "iono-free needs a pair"),
        (
            &["--signals", "R=C1C+C2C"],
            "not among the run's constellations",
        ),
        (&["--signals", "G=L1C+L2W"], "not a pseudorange"),
        (
            &["--signals", "G=C1C+C2W", "--signals", "G=C1C+C5X"],
            "given twice",
        ),
        (
            &["--combination", "single", "--signals", "G=C1C+C2W"],
            "takes one code",
        ),
        (&["--signals", "G=C1C+C5Q"], "has no C5Q"),
    ];
    for (extra, why) in cases {
        let mut args = vec!["solve", "--obs", &obs, "--nav", &nav, "--out", &out_s];
        args.extend_from_slice(extra);
        let o = pvt_app(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {stderr}");
        assert_eq!(
            stderr.trim_end().lines().count(),
            1,
            "{extra:?}: one line: {stderr}"
        );
        assert!(stderr.contains(why), "{extra:?}: {why:?} in {stderr}");
        assert!(!out.exists(), "{extra:?} wrote an output");
    }
    // The band and constellation errors list the valid codes.
    let o = pvt_app(&[
        "solve",
        "--obs",
        &obs,
        "--nav",
        &nav,
        "--out",
        &out_s,
        "--signals",
        "G=C1C+C1C",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("L5 C5I C5Q C5X"), "{stderr}");
}

/// Replaces field `index` (0-3) of a RINEX 2 "broadcast orbit" line (3X,4D19.12) or of the
/// first line's clock values (index 0-2 after the epoch) with `value`.
fn set_field(line: &str, first_line: bool, index: usize, value: f64) -> String {
    let start = if first_line {
        22 + 19 * index
    } else {
        3 + 19 * index
    };
    let text = format!("{:>19}", format!("{value:.12E}"));
    let mut l = format!("{line:<80}");
    l.replace_range(start..start + 19, &text);
    l.trim_end().to_string()
}

#[test]
fn issue_16_implausible_ephemerides_are_skipped_and_lose_nothing_else() {
    let dir = scratch("implausible");
    let text = gunzip(&data().join("rinex/cbw10010.21n.gz"));
    let mut lines = text.lines();
    let mut header = String::new();
    for l in lines.by_ref() {
        header.push_str(l);
        header.push('\n');
        if l.contains("END OF HEADER") {
            break;
        }
    }
    let body: Vec<&str> = lines.collect();
    // RINEX 2 records are 8 lines, the PRN in columns 1-2.
    let recs: Vec<Vec<String>> = body
        .chunks(8)
        .map(|c| c.iter().map(|l| l.to_string()).collect())
        .collect();
    let prn = |r: &Vec<String>| r[0][..2].trim().parse::<u32>().expect("prn");
    // Damage every record of three satellites: a negative toe (G01), af0 = 9e14 s (G08), an
    // orbit 9 000 km from the geocentre (sqrt(A) = 3000 m^½, G11).
    let damaged: Vec<Vec<String>> = recs
        .iter()
        .map(|r| {
            let mut r = r.clone();
            match prn(&r) {
                1 => {
                    let toe: f64 = r[3][3..22].trim().replace('D', "E").parse().expect("toe");
                    r[3] = set_field(&r[3], false, 0, -toe);
                }
                8 => r[0] = set_field(&r[0], true, 0, 9.0e14),
                11 => r[2] = set_field(&r[2], false, 3, 3000.0),
                _ => {}
            }
            r
        })
        .collect();
    let without: Vec<Vec<String>> = recs
        .iter()
        .filter(|r| ![1, 8, 11].contains(&prn(r)))
        .cloned()
        .collect();
    let write = |name: &str, rs: &[Vec<String>]| {
        let p = dir.join(name);
        let mut t = header.clone();
        for r in rs {
            for l in r {
                t.push_str(l);
                t.push('\n');
            }
        }
        std::fs::write(&p, t).expect("write");
        p.display().to_string()
    };
    let damaged_nav = write("damaged.21n", &damaged);
    let without_nav = write("without.21n", &without);
    let obs = rinex("zimm0010.21o");
    let run = |nav: &str, out: &Path| {
        let o = pvt_app(&[
            "solve",
            "--obs",
            &obs,
            "--nav",
            nav,
            "--systems",
            "G",
            "--out",
            &out.display().to_string(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let stderr = run(&damaged_nav, &dir.join("damaged.csv"));
    run(&without_nav, &dir.join("without.csv"));
    // Each damage is reported ...
    for what in ["toe -", "af0 9e14", "orbit radius"] {
        assert!(stderr.contains(what), "{what:?} reported in {stderr}");
    }
    // ... and the positions are those of the file without the three satellites' records.
    let a = std::fs::read(dir.join("damaged.csv")).expect("output");
    let b = std::fs::read(dir.join("without.csv")).expect("output");
    assert!(a == b, "a damaged ephemeris changed the solution");
}

#[test]
fn issue_16_rinex_2_12_qzss_file_is_read() {
    // `J 1` satellite fields, every value one column right: before, every record was lost.
    let nav = data().join("nav-edge/brdc3050.12q").display().to_string();
    let o = pvt_app(&["satpos", "--nav", &nav, "--time", "2012-10-31T02:00:00"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let row = stdout
        .lines()
        .find(|l| l.starts_with("J01,"))
        .unwrap_or_else(|| panic!("J01 in {stdout}"));
    let v: Vec<f64> = row
        .split(',')
        .skip(1)
        .take(3)
        .map(|x| x.parse().expect("number"))
        .collect();
    let r_km = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() / 1e3;
    // QZS-1: an inclined geosynchronous orbit, a = 42 164 km, e = 0.075.
    assert!((38_000.0..46_000.0).contains(&r_km), "J01 at {r_km} km");
}

#[test]
fn issue_16_reasons_name_the_file_and_the_cause() {
    let dir = scratch("reasons");
    let out = dir.join("o.csv").display().to_string();
    // An SP3 of another day: the SP3 file is blamed, not the navigation file.
    let sp3 = rinex("COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz");
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let o = pvt_app(&[
        "solve", "--obs", &obs, "--nav", &nav, "--sp3", &sp3, "--out", &out,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("COD0MGXFIN") && stderr.contains("precise orbits"),
        "{stderr}"
    );
    assert!(!stderr.contains("BRDC00IGS_R_2024"), "{stderr}");
    // A navigation file of another day: the reason says how far the nearest ephemeris is.
    let old_nav = rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
    let o = pvt_app(&["solve", "--obs", &obs, "--nav", &old_nav, "--out", &out]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("days away (wrong day?)"), "{stderr}");
    // Every ephemeris unhealthy: the run says so.
    let text = gunzip(&data().join("rinex/cbw10010.21n.gz"));
    let mut body = String::new();
    let mut in_header = true;
    let mut line_in_record = 0;
    for l in text.lines() {
        if in_header {
            body.push_str(l);
            body.push('\n');
            in_header = !l.contains("END OF HEADER");
            continue;
        }
        // RINEX 2 GPS: health is the second value of the sixth orbit line (record line 7).
        let l = if line_in_record == 6 {
            set_field(l, false, 1, 1.0)
        } else {
            l.to_string()
        };
        body.push_str(&l);
        body.push('\n');
        line_in_record = (line_in_record + 1) % 8;
    }
    let sick = dir.join("sick.21n");
    std::fs::write(&sick, body).expect("write");
    let o = pvt_app(&[
        "solve",
        "--obs",
        &rinex("zimm0010.21o"),
        "--nav",
        &sick.display().to_string(),
        "--systems",
        "G",
        "--out",
        &out,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("flagged unhealthy"), "{stderr}");
}

#[test]
fn issue_16_signals_follow_the_values_not_only_the_header() {
    // CUT0 2015 (BNC): the header lists GPS C1W, the records leave it empty for every
    // satellite. Before: C1W+C2W chosen from the header, no epoch solved. Now each satellite
    // takes the first pair with values (C1C+C2W), and the run says so.
    let dir = scratch("cut0");
    let stations = data().join("stations");
    let obs = stations.join("CUT0194M.15O").display().to_string();
    let nav = stations.join("BRDC194M.15P").display().to_string();
    let out = dir.join("cut0.csv").display().to_string();
    let truth = truth_csv();
    let o = pvt_app(&[
        "solve",
        "--obs",
        &obs,
        "--nav",
        &nav,
        "--truth-csv",
        &truth,
        "--out",
        &out,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("C1C+C2W for"), "{stderr}");
    let (h95, v95, mh, mv, solved, epochs) = figures(&stderr);
    assert!(solved + 1 >= epochs, "{solved} of {epochs}");
    assert_eq!((mh, mv), (0, 0));
    // RTKLIB EX 2.5.1 G+E on the same file (shared/data/README.md): 3.17 / 5.61 m.
    assert!(h95 <= 3.17 && v95 <= 5.61, "H95/V95 {h95}/{v95}");
}

#[test]
fn issue_16_nist_and_tlse_stay_at_or_below_the_figures_before() {
    // The issue's bounds: H95/V95 at or below the figures before issue 16 (0.54/1.34 m NIST,
    // 0.57/1.99 m TLSE). A satellite rising without C1W waits for it on NIST: with a per-pass
    // fallback to C1C+C2W, NIST rose to 0.562/1.386 m.
    let dir = scratch("bounds");
    let cases = [
        (
            "NIST00USA_R_20230010000_01D_30S_MO.crx.gz",
            "BRDC00IGS_R_20230010000_01D_MN.rnx.gz",
            0.54,
            1.342,
        ),
        (
            "TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz",
            "BRDC00IGS_R_20240010000_01D_MN.rnx.gz",
            0.57,
            1.995,
        ),
    ];
    // The figures before were measured without the solid Earth tide (issue 19): the same model
    // here, so that the bound judges the ephemeris selection alone.
    for (obs, nav, h95_max, v95_max) in cases {
        let (h95, v95, mh, mv, _, _) = solve(
            &rinex(obs),
            &rinex(nav),
            &["--solid-tide", "off"],
            &dir.join("o.csv"),
        );
        assert!(
            h95 <= h95_max && v95 <= v95_max,
            "{obs}: H95/V95 {h95}/{v95}"
        );
        assert_eq!((mh, mv), (0, 0), "{obs}");
    }
}
