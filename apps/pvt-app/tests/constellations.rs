//! Issue 18 (part): GLONASS, BeiDou and QZSS in the position solution.

mod common;

use common::{data, pvt_app, rinex, summary_number, truth_csv};

/// (H95, V95, mean HPL, misleading H + V, lines of sight per epoch) of a run's summary.
fn run(obs: &str, nav: &str, systems: &str) -> (f64, f64, f64, usize, f64, String) {
    run_files(&[obs], nav, systems, &[])
}

/// [`run`] over the observation files `obs` with the `extra` options.
fn run_files(
    obs: &[&str],
    nav: &str,
    systems: &str,
    extra: &[&str],
) -> (f64, f64, f64, usize, f64, String) {
    let tag: String = systems.chars().filter(char::is_ascii_alphabetic).collect();
    let out = std::env::temp_dir().join(format!(
        "pvt-gnss-{}-{tag}-{}.csv",
        std::process::id(),
        obs.len()
    ));
    let truth = truth_csv();
    let out_text = out.display().to_string();
    let mut args = vec!["solve", "--obs"];
    args.extend_from_slice(obs);
    args.extend_from_slice(&[
        "--nav",
        nav,
        "--systems",
        systems,
        "--truth-csv",
        &truth,
        "--out",
        &out_text,
    ]);
    args.extend_from_slice(extra);
    let o = pvt_app(&args);
    let _ = std::fs::remove_file(&out);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{systems}: {stderr}");
    let num = |key: &str| summary_number(&stderr, key);
    let from = stderr.rfind("misleading H").expect("misleading figures");
    let misleading = num("misleading H") as usize + summary_number(&stderr[from..], ", V") as usize;
    (
        num("H95"),
        num("V95"),
        num("HPL mean"),
        misleading,
        num("lines of sight used"),
        stderr,
    )
}

#[test]
fn issue_18_every_constellation_helps_on_tlse() {
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let ge = run(&obs, &nav, "G,E");
    let all = run(&obs, &nav, "all");
    // Each of G, R, E, C planned (TLSE has no QZSS in view: J is left out with a note).
    for sys in [
        "G: iono-free",
        "R: iono-free",
        "E: iono-free",
        "C: iono-free C2I+C6I",
    ] {
        assert!(all.5.contains(sys), "{sys} in {}", all.5);
    }
    assert!(all.4 > ge.4 + 10.0, "lines of sight {} vs {}", all.4, ge.4);
    assert!(
        all.0 <= 1.05 * ge.0 && all.1 <= 1.05 * ge.1,
        "H95/V95 {:?} vs G+E {:?}",
        (all.0, all.1),
        (ge.0, ge.1)
    );
    assert!(all.2 < ge.2, "mean HPL {} vs {}", all.2, ge.2);
    assert_eq!(all.3, 0, "misleading epochs");
    // The summary's lines of sight per constellation: they add up to the total, G and E use
    // the same lines with or without R and C beside them, R and C appear only when asked for.
    let by_system = |stderr: &str| -> Vec<(char, f64)> {
        let key = "lines of sight used per epoch by constellation: ";
        let line = stderr
            .lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_else(|| panic!("no per-constellation line in {stderr}"));
        line.split(", ")
            .map(|item| {
                let (sys, n) = item.split_once(' ').expect("letter and count");
                (
                    sys.chars().next().expect("letter"),
                    n.parse().expect("count"),
                )
            })
            .collect()
    };
    let (ge_sys, all_sys) = (by_system(&ge.5), by_system(&all.5));
    for (systems, total) in [(&ge_sys, ge.4), (&all_sys, all.4)] {
        let sum: f64 = systems.iter().map(|x| x.1).sum();
        assert!(
            (sum - total).abs() <= 0.05 * systems.len() as f64 + 0.05,
            "{systems:?} vs {total}"
        );
    }
    let of = |v: &[(char, f64)], c: char| v.iter().find(|x| x.0 == c).map(|x| x.1);
    assert_eq!(ge_sys.iter().map(|x| x.0).collect::<String>(), "GE");
    assert_eq!(all_sys.iter().map(|x| x.0).collect::<String>(), "GREC");
    for c in ['G', 'E'] {
        let (a, b) = (
            of(&ge_sys, c).expect("in G,E"),
            of(&all_sys, c).expect("in all"),
        );
        assert!((a - b).abs() <= 0.3, "{c}: {a} with G,E vs {b} with all");
    }
}

#[test]
fn issue_18_glonass_needs_its_frequency_channel() {
    // BRUX 2012: GLONASS with channels from the navigation records; the observation header
    // (RINEX 3.01, BNC) has no GLONASS SLOT / FRQ # lines.
    let stations = data().join("stations");
    let obs = stations.join("brux350a00.12o").display().to_string();
    let nav = stations.join("brdc350a.12p").display().to_string();
    let gr = run(&obs, &nav, "G,R");
    assert!(gr.5.contains("R: iono-free"), "{}", gr.5);
    assert_eq!(gr.3, 0, "misleading epochs");
    // Without GLONASS navigation no channel is known: the GLONASS satellites are reported
    // with that reason, GPS positions alone.
    let text = String::from_utf8(obs::read_decompressed(std::path::Path::new(&nav)).expect("nav"))
        .expect("text");
    let mut gps_only = String::new();
    let mut keep = true;
    let mut header = true;
    for l in text.lines() {
        if !header && !l.starts_with(' ') {
            keep = !l.starts_with('R');
        }
        if header || keep {
            gps_only.push_str(l);
            gps_only.push('\n');
        }
        header &= !l.contains("END OF HEADER");
    }
    let path = std::env::temp_dir().join(format!("pvt-gnss-{}-gps.12p", std::process::id()));
    std::fs::write(&path, gps_only).expect("write");
    let g = run(&obs, &path.display().to_string(), "G,R");
    assert!(g.5.contains("no GLONASS frequency channel"), "{}", g.5);
}

#[test]
fn issue_18_systems_option_is_checked() {
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    for bad in ["G,G", "S", "X", "GE"] {
        let o = pvt_app(&[
            "solve",
            "--obs",
            &obs,
            "--nav",
            &nav,
            "--systems",
            bad,
            "--out",
            "/tmp/never-written.csv",
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert_eq!(
            String::from_utf8_lossy(&o.stderr)
                .trim_end()
                .lines()
                .count(),
            1
        );
    }
}

#[test]
fn issue_18_beidou_geo_is_optional() {
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let out = std::env::temp_dir().join(format!("pvt-gnss-{}-geo.csv", std::process::id()));
    let used = |extra: &[&str]| -> f64 {
        let mut args = vec!["solve", "--obs", &obs, "--nav", &nav, "--systems", "C"];
        let o_s = out.display().to_string();
        args.extend_from_slice(&["--out", &o_s]);
        args.extend_from_slice(extra);
        let o = pvt_app(&args);
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "{stderr}");
        let at = stderr.find("lines of sight used").expect("summary") + 19;
        stderr[at..]
            .trim_start()
            .split(' ')
            .next()
            .and_then(|v| v.parse().ok())
            .expect("number")
    };
    let without = used(&[]);
    let with = used(&["--beidou-geo"]);
    assert!(with > without, "GEO lines {with} vs {without}");
}

/// The acceptance of issue 18 on one pair of runs: H95 and V95 within 5 % of the reference
/// constellations' (or better), mean HPL lower, no misleading epoch.
fn helps_or_is_neutral(
    all: &(f64, f64, f64, usize, f64, String),
    reference: &(f64, f64, f64, usize, f64, String),
) {
    assert!(
        all.0 <= 1.05 * reference.0 && all.1 <= 1.05 * reference.1,
        "H95/V95 {:?} vs {:?}",
        (all.0, all.1),
        (reference.0, reference.1)
    );
    assert!(all.2 < reference.2, "mean HPL {} vs {}", all.2, reference.2);
    assert_eq!((all.3, reference.3), (0, 0), "misleading epochs");
}

#[test]
fn issue_18_glonass_helps_on_brux_as_one_session() {
    // BRUX 2012-350 00:00-00:30 in two 15-min files, GPS + GLONASS navigation only: G,R
    // against G over the half hour (`--continuous`).
    let stations = data().join("stations");
    let a = stations.join("brux350a00.12o").display().to_string();
    let b = stations.join("brux350a15.12o").display().to_string();
    let nav = stations.join("brdc350a.12p").display().to_string();
    let g = run_files(&[&a, &b], &nav, "G", &["--continuous"]);
    let gr = run_files(&[&a, &b], &nav, "G,R", &["--continuous"]);
    assert!(gr.4 > g.4 + 5.0, "lines of sight {} vs {}", gr.4, g.4);
    helps_or_is_neutral(&gr, &g);
}

#[test]
fn issue_18_every_constellation_helps_on_cut0() {
    // CUT0 2015-194: GPS, GLONASS, Galileo, BeiDou, QZSS in a BNC-written RINEX 3.03 file. With
    // all of them one more epoch is solved (G+E has too few satellites there) and R14, 11 m off,
    // is excluded once (fault-mode PLs there): the mean PLs compare on the epochs both solve.
    let stations = data().join("stations");
    let obs = stations.join("CUT0194M.15O").display().to_string();
    let nav = stations.join("BRDC194M.15P").display().to_string();
    let pls = |systems: &str| -> (std::collections::BTreeMap<String, (f64, f64)>, String) {
        let out = std::env::temp_dir().join(format!(
            "pvt-gnss-{}-cut0-{}.csv",
            std::process::id(),
            systems.len()
        ));
        let o = pvt_app(&[
            "solve",
            "--obs",
            &obs,
            "--nav",
            &nav,
            "--systems",
            systems,
            "--truth-csv",
            &truth_csv(),
            "--out",
            &out.display().to_string(),
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "{stderr}");
        let text = std::fs::read_to_string(&out).expect("csv");
        let _ = std::fs::remove_file(&out);
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().expect("header").split(',').collect();
        let col = |n: &str| header.iter().position(|h| *h == n).expect("column");
        let (t, h, v) = (col("time_gpst"), col("hpl_m"), col("vpl_m"));
        let rows = lines
            .filter_map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                Some((f[t].to_string(), (f[h].parse().ok()?, f[v].parse().ok()?)))
            })
            .collect();
        (rows, stderr)
    };
    let (ge_pl, ge_text) = pls("G,E");
    let (all_pl, all_text) = pls("all");
    let common: Vec<&String> = ge_pl.keys().filter(|t| all_pl.contains_key(*t)).collect();
    assert!(
        common.len() + 2 >= ge_pl.len().max(all_pl.len()),
        "{common:?}"
    );
    let mean = |m: &std::collections::BTreeMap<String, (f64, f64)>, f: fn(&(f64, f64)) -> f64| {
        common.iter().map(|t| f(&m[*t])).sum::<f64>() / common.len() as f64
    };
    for (name, f) in [
        ("HPL", (|p: &(f64, f64)| p.0) as fn(&(f64, f64)) -> f64),
        ("VPL", |p| p.1),
    ] {
        assert!(
            mean(&all_pl, f) < mean(&ge_pl, f),
            "mean {name} on common epochs {} vs {}",
            mean(&all_pl, f),
            mean(&ge_pl, f)
        );
    }
    let figure = |text: &str, key: &str| summary_number(text, key);
    for key in ["H95", "V95"] {
        assert!(
            figure(&all_text, key) <= 1.05 * figure(&ge_text, key),
            "{key}: {all_text}"
        );
    }
    for text in [&ge_text, &all_text] {
        let from = text.rfind("misleading H").expect("misleading figures");
        assert_eq!(
            figure(text, "misleading H") + summary_number(&text[from..], ", V"),
            0.0
        );
    }
}

#[test]
fn issue_18_calibrate_pools_glonass_channels_and_checks_the_pool() {
    // NIST 2023-001: GLONASS arcs on each satellite's own wavelengths, pooled under one model
    // per signal pair, with the per-channel consistency line; the table then positions G,R,E.
    let obs = rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
    let table = std::env::temp_dir().join(format!("pvt-gnss-{}-gre.json", std::process::id()));
    let table_text = table.display().to_string();
    let o = pvt_app(&[
        "calibrate",
        "--obs",
        &obs,
        "--nav",
        &nav,
        "--systems",
        "G,R,E",
        "--out",
        &table_text,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{stderr}");
    let line = stderr
        .lines()
        .find(|l| l.starts_with("R channels pooled"))
        .unwrap_or_else(|| panic!("pooling line in {stderr}"));
    assert!(line.contains("consistent:"), "{line}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&table).expect("table")).expect("JSON");
    let text = json.to_string();
    assert!(text.contains("\"R\""), "a GLONASS model in {text:.300}");
    let out = std::env::temp_dir().join(format!("pvt-gnss-{}-gre.csv", std::process::id()));
    let o = pvt_app(&[
        "solve",
        "--obs",
        &obs,
        "--nav",
        &nav,
        "--systems",
        "G,R,E",
        "--calibration",
        &table_text,
        "--truth-csv",
        &truth_csv(),
        "--out",
        &out.display().to_string(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    let _ = std::fs::remove_file(&table);
    let _ = std::fs::remove_file(&out);
    assert!(o.status.success(), "{stderr}");
    assert_eq!(summary_number(&stderr, "misleading H"), 0.0, "{stderr}");
}
