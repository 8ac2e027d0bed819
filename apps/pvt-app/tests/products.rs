//! Issue 19 through the binary: `--clk` beside `--sp3`. Derived clock files are written in a
//! temporary folder at run time from the shared WUM product (never copied into the repository).

mod common;

use std::path::PathBuf;

use common::{data, pvt_app, rinex};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pvt-issue19-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn wum(name: &str) -> String {
    data().join("products").join(name).display().to_string()
}

/// The WUM 30 s clock file of 2023-01-01, header and the records from 00:30 to 01:30, with
/// `keep` deciding on each record line.
fn derived_clk(keep: impl Fn(&str) -> bool) -> String {
    let bytes = obs::read_decompressed(std::path::Path::new(&wum(
        "WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz",
    )))
    .expect("shared data");
    let text = String::from_utf8(bytes).expect("ASCII");
    let mut out = String::new();
    let mut body = false;
    for l in text.lines() {
        if !body {
            out += l;
            out.push('\n');
            body = l.contains("END OF HEADER");
            continue;
        }
        let in_window = second_of_day(l).is_some_and(|s| (1800..=5400).contains(&s));
        if in_window && keep(l) {
            out += l;
            out.push('\n');
        }
    }
    out
}

/// Second of day of a clock record (type, name, year, month, day, hour, minute, second).
fn second_of_day(l: &str) -> Option<u32> {
    let t: Vec<&str> = l.split_whitespace().collect();
    let f = |i: usize| t.get(i)?.parse::<f64>().ok();
    Some((f(5)? * 3600.0 + f(6)? * 60.0 + f(7)?) as u32)
}

/// `--clk` needs `--sp3`: a usage error naming the option, exit 2, one line.
#[test]
fn issue_19_clk_without_sp3_is_a_usage_error() {
    let clk = wum("WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz");
    let o = pvt_app(&[
        "solve",
        "--obs",
        &rinex("tlse001b.23o"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--clk",
        &clk,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("pvt-app: --clk") && stderr.contains("--sp3"),
        "{stderr}"
    );
}

/// A satellite whose clock records stop for 20 minutes around the observations has no clock
/// there (reported with the gap), one missing record is bridged (not reported), a damaged
/// record is a reported skip, and the run still succeeds with the other satellites.
#[test]
fn issue_19_clock_gaps_are_reported_per_satellite() {
    let dir = scratch("gaps");
    let clk = dir.join("gaps.clk");
    // TLSE 2023-001 01:00:00-01:00:09 (its GPS satellites have no P1: Galileo alone is used).
    // E04: records 00:50:30-01:10:00 removed (a gap from 00:50:00 to 01:10:30, 1230 s); E10:
    // the 01:00:00 record removed (60 s, bridged); E02's 00:45:00 record damaged.
    let text = derived_clk(|l| {
        let e04 =
            l.starts_with("AS E04") && second_of_day(l).is_some_and(|s| (3030..=4200).contains(&s));
        let e10 = l.starts_with("AS E10  2023  1  1  1  0  0.0");
        !(e04 || e10)
    })
    .replace(
        "AS E02  2023  1  1  0 45  0.000000  1    ",
        "AS E02  2023  1  1  0 45  0.000000  1   x",
    );
    std::fs::write(&clk, text).expect("write");
    let damaged_line = std::fs::read_to_string(&clk)
        .expect("read")
        .lines()
        .position(|l| l.starts_with("AS E02  2023  1  1  0 45"))
        .expect("damaged record")
        + 1;
    let out = dir.join("o.csv");
    let o = pvt_app(&[
        "solve",
        "--obs",
        &rinex("tlse001b.23o"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--sp3",
        &wum("WUM0MGXFIN_20230010000_01D_05M_ORB.SP3.gz"),
        "--clk",
        &clk.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "1 clock record(s) skipped, the first at line {damaged_line}:"
        )),
        "{stderr}"
    );
    assert!(
        stderr.contains("E04: in a 1230 s gap of the clock files"),
        "{stderr}"
    );
    // The file blamed is the clock file, not the SP3 or the navigation file.
    let gap_line = stderr
        .lines()
        .find(|l| l.contains("gap of the clock files"))
        .expect("gap line");
    assert!(
        gap_line.starts_with(&format!("pvt-app: {}: no usable ephemeris", clk.display())),
        "{gap_line}"
    );
    assert!(
        !stderr.contains("E10"),
        "E10's one missing record is bridged: {stderr}"
    );
    let csv = std::fs::read_to_string(&out).expect("output");
    assert_eq!(csv.lines().count(), 11, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.contains(",ok,")), "{csv}");
}

/// The residuals of one satellite in `monitor`'s residuals.csv, by time.
fn residuals_of(dir: &std::path::Path, sat: &str) -> std::collections::BTreeMap<String, f64> {
    let text = std::fs::read_to_string(dir.join("residuals.csv")).expect("residuals.csv");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).expect("column");
    let (t, s, r) = (col("time_gpst"), col("sat"), col("residual_m"));
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[s] == sat)
        .map(|f| (f[t].to_string(), f[r].parse::<f64>().expect("residual")))
        .collect()
}

/// The documented sign (docs/algorithms/biases.md) through the binary: a DSB C1C−C1W of +1 ns
/// on G19 changes its C1C+C2W iono-free range, so its monitor residual (whose clock comes from
/// the other lines only), by −c·1 ns·f1²/(f1² − f2²) = −0.7632 m at every epoch.
#[test]
fn issue_19_dsb_c1c_c1w_changes_the_range_by_the_documented_amount() {
    let dir = scratch("dsb");
    let bia = dir.join("one.bia");
    std::fs::write(
        &bia,
        "%=BIA 1.00 TST 2024:001:00000 TST 2024:001:00000 2024:002:00000 A 00000001
+BIAS/SOLUTION
 DSB  G059 G19           C1C  C1W  2024:001:00000 2024:002:00000 ns                  1.0000      0.0100
-BIAS/SOLUTION
%=ENDBIA
",
    )
    .expect("write");
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let truth = common::truth_csv();
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let out_s = out.display().to_string();
        let mut args = vec![
            "monitor",
            "--obs",
            &obs,
            "--nav",
            &nav,
            "--truth-csv",
            &truth,
            "--out",
            &out_s,
        ];
        args.extend_from_slice(extra);
        let o = pvt_app(&args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        residuals_of(&out, "G19")
    };
    let bia_s = bia.display().to_string();
    let before = run("before", &[]);
    let after = run("after", &["--bias", &bia_s]);
    let f1 = 1575.42_f64;
    let f2 = 1227.60_f64;
    let expected_m = -299_792_458.0 * 1e-9 * f1 * f1 / (f1 * f1 - f2 * f2);
    assert!((expected_m - -0.7632).abs() < 1e-4);
    assert!(before.len() > 800, "{} G19 residuals", before.len());
    assert_eq!(before.len(), after.len());
    for (t, r) in &before {
        let d = after[t] - r;
        // residuals.csv has 4 decimals.
        assert!((d - expected_m).abs() < 2e-4, "{t}: {d} m");
    }
}

/// `--bias-outside-validity` needs `--bias`; a file that is no Bias-SINEX is refused with one
/// line naming it.
#[test]
fn issue_19_bias_usage_errors() {
    let obs = rinex("tlse001b.23o");
    let nav = rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
    let o = pvt_app(&[
        "solve",
        "--obs",
        &obs,
        "--nav",
        &nav,
        "--bias-outside-validity",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = pvt_app(&["solve", "--obs", &obs, "--nav", &nav, "--bias", &nav]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("BRDC00IGS_R_20230010000_01D_MN.rnx.gz") && stderr.contains("Bias-SINEX"),
        "{stderr}"
    );
}

/// A bias file of another day applies nowhere by default, and the run says so per satellite
/// (nothing silently uncorrected); `--bias-outside-validity` applies it, and the note goes.
#[test]
fn issue_19_bias_file_of_another_day_is_reported() {
    let dir = scratch("another-day");
    let out = dir.join("o.csv").display().to_string();
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let bia = data()
        .join("bias/COD0MGXFIN_20242230000_01D_01D_OSB.BIA")
        .display()
        .to_string();
    let o = pvt_app(&[
        "solve", "--obs", &obs, "--nav", &nav, "--bias", &bia, "--out", &out,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("no code bias valid for G10") && stderr.contains("--bias-outside-validity"),
        "{stderr}"
    );
    let o = pvt_app(&[
        "solve",
        "--obs",
        &obs,
        "--nav",
        &nav,
        "--bias",
        &bia,
        "--bias-outside-validity",
        "--out",
        &out,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("no code bias"), "{stderr}");
}

/// NIST 2023-001 with WUM SP3 + 30 s clocks and the precise σ_SIS table (the default with
/// `--clk`): smaller protection levels than broadcast, and still no misleading epoch against
/// the truth. (Accuracy: docs/solve.md, "Precise products": not better than broadcast in V95.)
#[test]
fn issue_19_nist_precise_clocks_no_misleading_epoch() {
    let dir = scratch("nist");
    let out = dir.join("o.csv").display().to_string();
    let o = pvt_app(&[
        "solve",
        "--obs",
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--sp3",
        &wum("WUM0MGXFIN_20230010000_01D_05M_ORB.SP3.gz"),
        "--clk",
        &wum("WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz"),
        "--truth-csv",
        &common::truth_csv(),
        "--out",
        &out,
    ]);
    let stdout =
        String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("misleading H 0, V 0"), "{stdout}");
    // Every epoch whose transmit times fall inside the SP3 interpolation window is solved.
    assert!(stdout.contains("solved 2870"), "{stdout}");
    // Against the output itself: |error| ≤ PL at every solved epoch, no NaN.
    let csv = std::fs::read_to_string(&out).expect("output");
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).expect("column");
    let (hpl, vpl, e, n, u) = (
        col("hpl_m"),
        col("vpl_m"),
        col("err_e_m"),
        col("err_n_m"),
        col("err_u_m"),
    );
    let mut solved = 0;
    let mut vpl_sum = 0.0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let Ok(v) = f[vpl].parse::<f64>() else {
            continue;
        };
        let num = |i: usize| f[i].parse::<f64>().expect("number");
        assert!(num(hpl).is_finite() && v.is_finite());
        assert!(num(e).hypot(num(n)) <= num(hpl) && num(u).abs() <= v, "{l}");
        vpl_sum += v;
        solved += 1;
    }
    assert_eq!(solved, 2870);
    // Broadcast gives a VPL mean of 3.88 m on this day (docs/solve.md).
    assert!(
        vpl_sum / f64::from(solved) < 3.88,
        "VPL mean {}",
        vpl_sum / f64::from(solved)
    );
}

/// One block: name, L1 offset, L2 offset (x, y, z m), PRNs.
type Block = (&'static str, [f64; 3], [f64; 3], &'static [u8]);

/// Conventional block-mean satellite antenna offsets (x, y, z m; L1 and L2) for the GPS
/// constellation of 2023-01-01: the means of the igs20.atx entries of each block's satellites
/// valid that day (docs/algorithms/orbits.md, "Satellite antenna offsets", where the table and the
/// PRN→block mapping of that day are given; the mapping changes with every launch, which is why
/// the engine takes ANTEX files rather than a built-in table).
const GPS_BLOCKS_2023_001: [Block; 5] = [
    (
        "BLOCK IIR-A",
        [0.0, 0.0, 1.293],
        [0.0, 0.0, 1.293],
        &[13, 16, 20, 21, 22],
    ),
    (
        "BLOCK IIR-B",
        [0.0, 0.0, 0.700],
        [0.0, 0.0, 0.700],
        &[2, 19],
    ),
    (
        "BLOCK IIR-M",
        [0.0, 0.0, 0.723],
        [0.0, 0.0, 0.723],
        &[5, 7, 12, 15, 17, 29, 31],
    ),
    (
        "BLOCK IIF",
        [0.394, 0.0, 1.437],
        [0.394, 0.0, 1.437],
        &[1, 3, 6, 8, 9, 10, 24, 25, 26, 27, 30, 32],
    ),
    (
        "BLOCK IIIA",
        [-0.064, 0.020, 1.185],
        [-0.063, 0.020, 0.696],
        &[4, 11, 14, 18, 23],
    ),
];

/// An ANTEX file with [`GPS_BLOCKS_2023_001`] (PRNs in `skip` left out) and, for every Galileo
/// PRN, the conventional FOC offset (a common value: the Galileo receiver clock absorbs it).
fn block_mean_antex(skip: &[&str]) -> String {
    let l = |body: String, label: &str| format!("{body:<60}{label}\n");
    let mut s = l("     1.4            M".into(), "ANTEX VERSION / SYST");
    s += &l(String::new(), "END OF HEADER");
    let mut antenna = |prn: String, kind: &str, freqs: &[(&str, [f64; 3])]| {
        if skip.contains(&prn.as_str()) {
            return;
        }
        s += &l(String::new(), "START OF ANTENNA");
        let svn = format!("{}9{}", &prn[..1], &prn[1..]);
        s += &l(format!("{kind:<20}{prn:<20}{svn:<10}"), "TYPE / SERIAL NO");
        s += &l(
            "  2022    12     1     0     0    0.0000000".into(),
            "VALID FROM",
        );
        for (f, o) in freqs {
            s += &l(format!("   {f}"), "START OF FREQUENCY");
            s += &l(
                format!("{:10.2}{:10.2}{:10.2}", o[0] * 1e3, o[1] * 1e3, o[2] * 1e3),
                "NORTH / EAST / UP",
            );
            s += &l(format!("   {f}"), "END OF FREQUENCY");
        }
        s += &l(String::new(), "END OF ANTENNA");
    };
    for (kind, l1, l2, prns) in GPS_BLOCKS_2023_001 {
        for p in prns {
            antenna(format!("G{p:02}"), kind, &[("G01", l1), ("G02", l2)]);
        }
    }
    for p in 1..=36 {
        let foc = [0.12, -0.01, 1.10];
        antenna(
            format!("E{p:02}"),
            "GALILEO-2",
            &[("E01", foc), ("E05", foc), ("E07", foc)],
        );
    }
    s
}

fn nist_precise_args<'a>(
    obs: &'a str,
    nav: &'a str,
    sp3: &'a str,
    clk: &'a str,
    truth: &'a str,
) -> Vec<&'a str> {
    vec![
        "--obs",
        obs,
        "--nav",
        nav,
        "--sp3",
        sp3,
        "--clk",
        clk,
        "--truth-csv",
        truth,
    ]
}

/// The satellite antenna offsets the precise products were made with (issue 19, acceptance A):
/// on NIST 2023-001 with WUM SP3 + 30 s clocks the GPS per-satellite mean residuals of
/// `monitor` spread by block without them (GPS III, z 1.94 m for L1/L2, against IIR-M's
/// 0.72 m); with the block-mean offsets the spread shrinks, and H95 and V95 of `solve` improve.
/// A wrong sign or axis would widen both.
#[test]
fn issue_19_antex_offsets_remove_the_block_pattern_of_precise_residuals() {
    let dir = scratch("antex");
    let atx = dir.join("blocks.atx");
    std::fs::write(&atx, block_mean_antex(&[])).expect("write");
    let atx = atx.display().to_string();
    let (obs, nav) = (
        rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
    );
    let (sp3, clk, truth) = (
        wum("WUM0MGXFIN_20230010000_01D_05M_ORB.SP3.gz"),
        wum("WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz"),
        common::truth_csv(),
    );
    let base = nist_precise_args(&obs, &nav, &sp3, &clk, &truth);
    let run = |cmd: &str, extra: &[&str]| {
        let mut args = vec![cmd];
        args.extend_from_slice(&base);
        args.extend_from_slice(extra);
        let o = pvt_app(&args);
        let text =
            String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{text}");
        text
    };
    let gps_spread = |text: &str| -> f64 {
        let key = "G: per-satellite mean residuals RMS ";
        let at = text.find(key).unwrap_or_else(|| panic!("{text}")) + key.len();
        text[at..]
            .split(' ')
            .next()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{text}"))
    };
    let without = run("monitor", &[]);
    let with = run("monitor", &["--antex", &atx]);
    let (s0, s1) = (gps_spread(&without), gps_spread(&with));
    assert!(s1 < s0, "GPS per-satellite mean RMS {s0} m → {s1} m");
    let out = dir.join("o.csv").display().to_string();
    let solve0 = run("solve", &["--out", &out]);
    let solve1 = run("solve", &["--antex", &atx, "--out", &out]);
    for key in ["H95", "V95"] {
        let (a, b) = (
            common::summary_number(&solve0, key),
            common::summary_number(&solve1, key),
        );
        assert!(b < a, "{key} {a} → {b} m");
    }
    assert!(solve1.contains("misleading H 0, V 0"), "{solve1}");
}

/// `--antex` needs `--sp3` (usage error, exit 2); a file that is no ANTEX is refused with one
/// line naming it; a satellite without an entry has no state and the run names it.
#[test]
fn issue_19_antex_refusals_and_missing_entries() {
    let dir = scratch("antex-errors");
    let obs = rinex("tlse001b.23o");
    let nav = rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
    let atx = dir.join("no-g14.atx");
    std::fs::write(&atx, block_mean_antex(&["G14"])).expect("write");
    let atx = atx.display().to_string();
    let o = pvt_app(&["solve", "--obs", &obs, "--nav", &nav, "--antex", &atx]);
    assert_eq!(o.status.code(), Some(2));
    let sp3 = wum("WUM0MGXFIN_20230010000_01D_05M_ORB.SP3.gz");
    let o = pvt_app(&[
        "solve", "--obs", &obs, "--nav", &nav, "--sp3", &sp3, "--antex", &nav,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("BRDC00IGS_R_20230010000_01D_MN.rnx.gz") && stderr.contains("ANTEX"),
        "{stderr}"
    );
    let out = dir.join("o.csv").display().to_string();
    let o = pvt_app(&[
        "solve", "--obs", &obs, "--nav", &nav, "--sp3", &sp3, "--antex", &atx, "--out", &out,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("the ANTEX files") && stderr.contains("no entry valid then in the ANTEX"),
        "{stderr}"
    );
    let note = stderr
        .lines()
        .find(|l| l.contains("no entry valid then"))
        .expect("note");
    assert!(note.contains("G14"), "{note}");
}

/// Per-satellite means of `monitor`'s summary.json: (mean_m, mean_nobias_m) by satellite.
fn monitor_means(dir: &std::path::Path) -> std::collections::BTreeMap<String, (f64, f64)> {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    v["summary"]["per_satellite"]
        .as_array()
        .expect("per_satellite")
        .iter()
        .map(|p| {
            let f = |k: &str| p[k].as_f64().unwrap_or_else(|| panic!("{k} in {p}"));
            (
                p["sat"].as_str().expect("sat").to_string(),
                (f("mean_m"), f("mean_nobias_m")),
            )
        })
        .collect()
}

/// `monitor` reports each satellite's mean residual before and after the code-bias correction
/// (issue 19): with the hand-made DSB C1C−C1W of +1 ns on G19, every satellite's mean before
/// the correction is its mean of the run without `--bias` (the clocks of the other satellites
/// re-estimated from uncorrected ranges too), G19's mean after it is lower by the documented
/// 0.7632 m, and the table shows both columns and both RMS.
#[test]
fn issue_19_monitor_reports_means_before_and_after_the_code_biases() {
    let dir = scratch("monitor-nobias");
    let bia = dir.join("one.bia");
    std::fs::write(
        &bia,
        "%=BIA 1.00 TST 2024:001:00000 TST 2024:001:00000 2024:002:00000 A 00000001
+BIAS/SOLUTION
 DSB  G059 G19           C1C  C1W  2024:001:00000 2024:002:00000 ns                  1.0000      0.0100
-BIAS/SOLUTION
%=ENDBIA
",
    )
    .expect("write");
    let bia = bia.display().to_string();
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let truth = common::truth_csv();
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let out_s = out.display().to_string();
        let mut args = vec![
            "monitor",
            "--obs",
            &obs,
            "--nav",
            &nav,
            "--truth-csv",
            &truth,
            "--out",
            &out_s,
        ];
        args.extend_from_slice(extra);
        let o = pvt_app(&args);
        let stdout = String::from_utf8_lossy(&o.stdout).to_string();
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        (monitor_means(&out), stdout)
    };
    let (plain, plain_table) = run("plain", &[]);
    let (with, table) = run("with", &["--bias", &bia]);
    assert!(!plain_table.contains("nobias_m"), "{plain_table}");
    assert!(
        table.contains("nobias_m") && table.contains("m before the code biases"),
        "{table}"
    );
    // Without --bias both means are the same.
    assert!(plain.values().all(|(a, b)| a == b), "{plain:?}");
    assert_eq!(
        plain.keys().collect::<Vec<_>>(),
        with.keys().collect::<Vec<_>>()
    );
    for (sat, (_, before)) in &with {
        let d = before - plain[sat].0;
        assert!(
            d.abs() < 1e-6,
            "{sat}: before the biases {before}, without --bias {}",
            plain[sat].0
        );
    }
    let (after, before) = with["G19"];
    let f1 = 1575.42_f64;
    let f2 = 1227.60_f64;
    let expected_m = -299_792_458.0 * 1e-9 * f1 * f1 / (f1 * f1 - f2 * f2);
    assert!(
        (after - before - expected_m).abs() < 1e-6,
        "G19 {before} → {after}"
    );
}

/// A RINEX 4 navigation file made at run time: G19's LNAV record of 12:00 from the shared
/// BRDC file of 2024-01-01, and a G19 CNAV record of 12:00 whose T_GD and ISCs are given (its
/// orbit lines are the BRD400DLR G01 record's: CNAV orbits are not decoded).
fn cnav_nav_file(tgd_s: f64, isc_l1ca_s: f64, isc_l2c_s: f64) -> String {
    let bytes = obs::read_decompressed(std::path::Path::new(&rinex(
        "BRDC00IGS_R_20240010000_01D_MN.rnx.gz",
    )))
    .expect("shared data");
    let text = String::from_utf8(bytes).expect("ASCII");
    let lnav: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("G19 2024 01 01 12 00 00"))
        .take(8)
        .collect();
    assert_eq!(lnav.len(), 8, "G19 LNAV record of 12:00");
    let e = |x: f64| {
        format!("{x:19.12e}")
            .replace('e', "e+")
            .replace("e+-", "e-")
    };
    let mut s = format!(
        "{:<60}RINEX VERSION / TYPE\n",
        "     4.00           N: GNSS NAV DATA    M: MIXED"
    );
    s += &format!("{:<60}END OF HEADER\n", "");
    s += "> EPH G19 LNAV\n";
    for l in lnav {
        s += l;
        s.push('\n');
    }
    s += "> EPH G19 CNAV\n";
    s += "G19 2024 01 01 12 00 00 4.205037839711e-04 5.229594535194e-12 0.000000000000e+00\n";
    s += "     1.004886627197e-02-7.072656250000e+01 3.657473777035e-09 3.125034792323e+00
    -3.700144588947e-06 1.249689736869e-02 1.198053359985e-05 5.153655571344e+03
     5.427000000000e+05 3.539025783539e-08-2.635818870379e+00-1.955777406693e-07
     9.898042815727e-01 1.578281250000e+02 9.391968103684e-01-7.430610178219e-09
    -1.892935991239e-11-1.056170179553e-13-6.000000000000e+00 2.000000000000e+00\n";
    s += &format!(
        "    -1.000000000000e+00 0.000000000000e+00{} 7.000000000000e+00\n",
        e(tgd_s)
    );
    s += &format!(
        "    {}{} 0.000000000000e+00 0.000000000000e+00\n",
        e(isc_l1ca_s),
        e(isc_l2c_s)
    );
    s += "     6.000000000000e+00 2.295000000000e+03\n";
    s
}

/// Where no bias file is given, the CNAV inter-signal corrections of RINEX 4 navigation files
/// refer GPS C/A and L2C codes to P(Y) (issue 19, docs/algorithms/biases.md): on TLSE 2024-001
/// (C1C+C2W) an ISC_L1C/A of +1 ns for G19 moves its `monitor` residual by
/// +c·1 ns·γ/(γ − 1) = +0.7632 m at every epoch (the sign IS-GPS-200 gives: a C/A user's clock
/// is dt − T_GD + ISC_L1C/A), the run says which corrections it applied, and `--bias` replaces
/// them.
#[test]
fn issue_19_cnav_isc_correct_c1c_where_no_bias_file_is_given() {
    let dir = scratch("cnav");
    let nav4 = dir.join("G19_CNAV.rnx");
    std::fs::write(&nav4, cnav_nav_file(-1.536682248116e-08, 1e-9, -2e-9)).expect("write");
    let nav4 = nav4.display().to_string();
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let truth = common::truth_csv();
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let out_s = out.display().to_string();
        let mut args = vec![
            "monitor",
            "--obs",
            &obs,
            "--truth-csv",
            &truth,
            "--out",
            &out_s,
            "--nav",
            &nav,
        ];
        args.extend_from_slice(extra);
        let o = pvt_app(&args);
        let stderr = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(0), "{stderr}");
        (residuals_of(&out, "G19"), stderr)
    };
    let (before, _) = run("before", &[]);
    let (after, stderr) = run("after", &[&nav4]);
    assert!(
        stderr.contains("CNAV inter-signal corrections of 1 satellite"),
        "{stderr}"
    );
    let f1 = 1575.42_f64;
    let f2 = 1227.60_f64;
    let expected_m = 299_792_458.0 * 1e-9 * f1 * f1 / (f1 * f1 - f2 * f2);
    assert!(before.len() > 800, "{} G19 residuals", before.len());
    assert_eq!(before.len(), after.len());
    for (t, r) in &before {
        let d = after[t] - r;
        // residuals.csv has 4 decimals.
        assert!((d - expected_m).abs() < 2e-4, "{t}: {d} m");
    }
    // A bias file replaces them: with a file that has nothing for G19, G19 is as before.
    let bia = dir.join("other.bia");
    std::fs::write(
        &bia,
        "%=BIA 1.00 TST 2024:001:00000 TST 2024:001:00000 2024:002:00000 A 00000001
+BIAS/SOLUTION
 DSB  G073 G10           C1C  C1W  2024:001:00000 2024:002:00000 ns                  0.0000      0.0100
-BIAS/SOLUTION
%=ENDBIA
",
    )
    .expect("write");
    let bia = bia.display().to_string();
    let (replaced, stderr) = run("replaced", &[&nav4, "--bias", &bia]);
    assert!(!stderr.contains("CNAV inter-signal"), "{stderr}");
    for (t, r) in &before {
        assert!((replaced[t] - r).abs() < 2e-4, "{t}");
    }
}

/// A hand-made Bias-SINEX with OSB and DSB records for one satellite, applied with the
/// documented signs on both bands (docs/algorithms/biases.md): TLSE 2024-001 with
/// `--signals G=C1C+C2X`; for G10 OSB(C1C) = +2.0 ns and OSB(C1W) = +0.5 ns give b₁ = +1.5 ns,
/// the DSB C2X−C2W = +1.0 ns gives b₂ = +1.0 ns, and the iono-free range moves by
/// −c·(γ b₁ − b₂)/(γ − 1) = −0.299792 m·(1.646944·1.5 − 1)/0.646944 = −0.6814 m.
#[test]
fn issue_19_hand_made_osb_and_dsb_apply_with_their_signs() {
    let dir = scratch("osb-dsb");
    let bia = dir.join("osb-dsb.bia");
    std::fs::write(
        &bia,
        "%=BIA 1.00 TST 2024:001:00000 TST 2024:001:00000 2024:002:00000 A 00000003
+BIAS/SOLUTION
 OSB  G073 G10           C1C       2024:001:00000 2024:002:00000 ns                  2.0000      0.0100
 OSB  G073 G10           C1W       2024:001:00000 2024:002:00000 ns                  0.5000      0.0100
 DSB  G073 G10           C2X  C2W  2024:001:00000 2024:002:00000 ns                  1.0000      0.0100
-BIAS/SOLUTION
%=ENDBIA
",
    )
    .expect("write");
    let bia = bia.display().to_string();
    let obs = rinex("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = rinex("BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let truth = common::truth_csv();
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let out_s = out.display().to_string();
        let mut args = vec![
            "monitor",
            "--obs",
            &obs,
            "--nav",
            &nav,
            "--truth-csv",
            &truth,
            "--signals",
            "G=C1C+C2X",
            "--out",
            &out_s,
        ];
        args.extend_from_slice(extra);
        let o = pvt_app(&args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        residuals_of(&out, "G10")
    };
    let before = run("before", &[]);
    let after = run("after", &["--bias", &bia]);
    let (f1, f2) = (1575.42_f64, 1227.60_f64);
    let gamma = (f1 / f2).powi(2);
    let expected_m = -299_792_458.0 * 1e-9 * (gamma * 1.5 - 1.0) / (gamma - 1.0);
    assert!((expected_m - -0.6814).abs() < 1e-4, "{expected_m}");
    assert!(before.len() > 800, "{} G10 residuals", before.len());
    assert_eq!(before.len(), after.len());
    for (t, r) in &before {
        let d = after[t] - r;
        // residuals.csv has 4 decimals.
        assert!((d - expected_m).abs() < 2e-4, "{t}: {d} m");
    }
}
