//! Issue 22: report-grade pictures (one style, Stanford-ESA diagrams, equal-aspect scatter,
//! polar sky plots, clock-time and log axes, units in every label, legends as drawn), the HTML
//! report opened in a real browser, the map exports, the `.pos` header and `--config`.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use common::{data, pvt_app, rinex, truth_csv};

const TLSE: &str = "TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz";
const BRDC_2024: &str = "BRDC00IGS_R_20240010000_01D_MN.rnx.gz";

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pvt-issue22-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn ok(args: &[&str]) -> (String, String) {
    let o = pvt_app(args);
    assert!(
        o.status.success(),
        "pvt-app {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The `data-NAME` attribute of an SVG's root element.
fn data_attr(svg: &str, name: &str) -> Option<String> {
    let root = &svg[..svg.find('>')?];
    let key = format!(" data-{name}=\"");
    let at = root.find(&key)? + key.len();
    let end = root[at..].find('"')? + at;
    Some(
        root[at..end]
            .replace("&amp;", "&")
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\""),
    )
}

/// The texts of the `<text class="CLASS"...>` elements.
fn texts(svg: &str, class: &str) -> Vec<String> {
    let key = format!("<text class=\"{class}\"");
    svg.match_indices(&key)
        .filter_map(|(i, _)| {
            let rest = &svg[i..];
            let open = rest.find('>')? + 1;
            let close = rest.find("</text>")?;
            Some(
                rest[open..close]
                    .replace("&amp;", "&")
                    .replace("&lt;", "<")
                    .replace("&gt;", ">"),
            )
        })
        .collect()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Every SVG under `dir`.
fn svgs(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("folder").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "svg") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// What every chart must show: axis labels with a unit in parentheses, a title and subtitle,
/// no "-0" tick, a legend entry per legend name.
fn check_chart(p: &Path) {
    let svg = read(p);
    let name = p.display();
    let kind = data_attr(&svg, "kind").unwrap_or_else(|| panic!("{name}: data-kind"));
    if kind != "sky" {
        for axis in ["x-label", "y-label"] {
            let label = data_attr(&svg, axis).unwrap_or_else(|| panic!("{name}: {axis}"));
            assert!(
                label.contains('(') && label.trim_end().ends_with(')'),
                "{name}: {axis} {label:?} names no unit"
            );
        }
    }
    assert_eq!(texts(&svg, "title").len(), 1, "{name}: one title");
    assert_eq!(texts(&svg, "subtitle").len(), 1, "{name}: one subtitle");
    for t in texts(&svg, "tick") {
        let negative_zero = t.starts_with('-') && t[1..].chars().all(|c| c == '0' || c == '.');
        assert!(!negative_zero, "{name}: tick {t:?}");
    }
    assert!(
        !svg.contains("NaN") && !svg.contains("inf\""),
        "{name}: a non-finite number"
    );
    if let Some(legend) = data_attr(&svg, "legend") {
        let names: Vec<String> = serde_json::from_str(&legend).expect("legend: a JSON array");
        assert_eq!(
            svg.matches("<g class=\"legend-entry\">").count(),
            names.len(),
            "{name}: legend entries"
        );
        assert!(names.len() <= 8, "{name}: {} legend entries", names.len());
    }
}

/// The legend entries of an x-y chart, each with whether its sample line is dashed.
fn legend(svg: &str) -> Vec<(String, bool)> {
    svg.split("<g class=\"legend-entry\">")
        .skip(1)
        .map(|part| {
            let entry = part.split("</g>").next().unwrap_or("");
            let name = texts(entry, "legend")
                .into_iter()
                .next()
                .unwrap_or_default();
            (name, entry.contains("stroke-dasharray"))
        })
        .collect()
}

/// Stanford-ESA regions of (PL, error) rows for the alert limit `al` (independent of the
/// program: nominal error ≤ PL < AL, MI PL < error < AL, HMI PL < AL ≤ error, unavailable
/// PL ≥ AL).
fn regions(rows: &[(f64, f64)], al: f64) -> [u64; 4] {
    let mut c = [0; 4];
    for &(pl, e) in rows {
        let i = if pl >= al {
            3
        } else if e >= al {
            2
        } else if e > pl {
            1
        } else {
            0
        };
        c[i] += 1;
    }
    c
}

fn csv_columns(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn solve_tlse(dir: &Path, extra: &[&str]) -> (String, String) {
    let out = dir.join("tlse.csv");
    let mut args = vec![
        "solve".to_string(),
        "--obs".into(),
        rinex(TLSE),
        "--nav".into(),
        rinex(BRDC_2024),
        "--truth-csv".into(),
        truth_csv(),
        "--out".into(),
        s(&out),
        "--plots".into(),
        s(&dir.join("plots")),
    ];
    args.extend(extra.iter().map(|a| a.to_string()));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (_, stderr) = ok(&refs);
    (read(&out), stderr)
}

/// The `<rect class="CLASS" x= y= width= height=>` boxes of an SVG (px).
fn rects(svg: &str, class: &str) -> Vec<[f64; 4]> {
    let attr = |el: &str, name: &str| -> f64 {
        let key = format!(" {name}=\"");
        let at = el.find(&key).unwrap_or_else(|| panic!("{name} in {el}")) + key.len();
        el[at..]
            .split('"')
            .next()
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{name} in {el}"))
    };
    svg.split(&format!("<rect class=\"{class}\""))
        .skip(1)
        .map(|el| {
            let el = &el[..el.find("/>").expect("closed")];
            [
                attr(el, "x"),
                attr(el, "y"),
                attr(el, "width"),
                attr(el, "height"),
            ]
        })
        .collect()
}

/// A Stanford-ESA diagram's region labels (the count in each region, on a white box) hide no
/// bin of its histogram, and there are bins to hide.
fn stanford_labels_hide_no_bin(svg: &str, what: &str) {
    let bins = rects(svg, "bin");
    let labels = rects(svg, "label-box");
    assert!(!bins.is_empty(), "{what}: bins drawn");
    assert_eq!(labels.len(), 4, "{what}: one label a region");
    let overlap = |a: &[f64; 4], b: &[f64; 4]| {
        a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3]
    };
    for l in &labels {
        let hidden = bins.iter().filter(|b| overlap(l, b)).count();
        assert_eq!(hidden, 0, "{what}: the label box {l:?} hides {hidden} bins");
    }
}

#[test]
fn issue_22_stanford_esa_region_counts_equal_the_csv() {
    let dir = scratch("stanford");
    // Alert limits inside the range of the TLSE protection levels, so that more than one region
    // is filled: halfway between two protection levels of the CSV near their median (the CSV
    // rounds to 1 mm; no epoch is then closer to the limit than that).
    let (csv, _) = solve_tlse(&dir, &[]);
    let (header, rows) = csv_columns(&csv);
    let split = |name: &str| -> f64 {
        let i = header.iter().position(|h| h == name).expect(name);
        let mut v: Vec<f64> = rows.iter().filter_map(|r| r.get(i)?.parse().ok()).collect();
        v.sort_by(f64::total_cmp);
        let mid = v.len() / 3;
        let k = (mid..v.len() - 1)
            .find(|&k| v[k + 1] - v[k] > 0.0025)
            .expect("a gap");
        0.5 * (v[k] + v[k + 1])
    };
    let (hal, val) = (split("hpl_m"), split("vpl_m"));
    let limits = format!("{hal},{val}");
    let (csv, _) = solve_tlse(&dir, &["--alert-limits", &limits]);
    let (header, rows) = csv_columns(&csv);
    let col = |n: &str| header.iter().position(|h| h == n).expect(n);
    let (e, n, u, hpl, vpl) = (
        col("err_e_m"),
        col("err_n_m"),
        col("err_u_m"),
        col("hpl_m"),
        col("vpl_m"),
    );
    let num = |r: &Vec<String>, i: usize| r.get(i).and_then(|v| v.parse::<f64>().ok());
    let mut h_rows = Vec::new();
    let mut v_rows = Vec::new();
    for r in &rows {
        if let (Some(e), Some(n), Some(u), Some(hpl), Some(vpl)) =
            (num(r, e), num(r, n), num(r, u), num(r, hpl), num(r, vpl))
        {
            h_rows.push((hpl, e.hypot(n)));
            v_rows.push((vpl, u.abs()));
        }
    }
    assert!(h_rows.len() > 800);
    for (file, rows, al) in [
        ("stanford_horizontal.svg", &h_rows, hal),
        ("stanford_vertical.svg", &v_rows, val),
    ] {
        let svg = read(&dir.join("plots").join(file));
        assert_eq!(data_attr(&svg, "kind").as_deref(), Some("stanford"));
        let expected = regions(rows, al);
        let shown: Vec<u64> = ["nominal", "mi", "hmi", "unavailable"]
            .iter()
            .map(|r| {
                data_attr(&svg, &format!("region-{r}"))
                    .and_then(|v| v.parse().ok())
                    .unwrap_or_else(|| panic!("{file}: region {r}"))
            })
            .collect();
        println!("{file}: regions {shown:?} (CSV {expected:?})");
        assert_eq!(shown, expected.to_vec(), "{file}");
        assert!(
            expected.iter().filter(|c| **c > 0).count() >= 2,
            "{file}: the alert limit splits the epochs"
        );
        // The counts are printed in the picture, and the colour scale is logarithmic.
        assert!(texts(&svg, "table")
            .iter()
            .any(|t| t.starts_with(&format!("nominal: {}", expected[0]))));
        assert!(svg.contains("epochs per bin (log scale)"));
        stanford_labels_hide_no_bin(&svg, file);
        check_chart(&dir.join("plots").join(file));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_horizontal_scatter_equal_axes_origin_and_95_circle() {
    let dir = scratch("scatter");
    solve_tlse(&dir, &[]);
    let p = dir.join("plots/horizontal_scatter.svg");
    let svg = read(&p);
    check_chart(&p);
    assert_eq!(data_attr(&svg, "kind").as_deref(), Some("scatter-equal"));
    let scale: Vec<f64> = data_attr(&svg, "px-per-unit")
        .expect("px-per-unit")
        .split(',')
        .map(|v| v.parse().expect("number"))
        .collect();
    assert!(
        (scale[0] / scale[1] - 1.0).abs() < 1e-3,
        "one metre as long east and north: {scale:?}"
    );
    assert!(
        svg.contains("<circle cx=") && svg.contains("fill=\"none\""),
        "the 95 % circle"
    );
    let entries = legend(&svg);
    assert!(entries
        .iter()
        .any(|(n, _)| n.starts_with("95 % of the epochs: radius")));
    // The ticks are the same on both axes and include the origin.
    assert!(
        texts(&svg, "tick")
            .iter()
            .filter(|t| *t == "0.0" || *t == "0")
            .count()
            >= 2
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_time_axes_are_clock_time_titles_name_station_and_date_legends_as_drawn() {
    let dir = scratch("clock");
    solve_tlse(&dir, &[]);
    let p = dir.join("plots/errors_and_pl.svg");
    let svg = read(&p);
    check_chart(&p);
    assert_eq!(data_attr(&svg, "x-label").as_deref(), Some("time (GPST)"));
    let ticks = texts(&svg, "tick");
    assert!(
        ticks.iter().any(|t| t == "12:00") && ticks.iter().any(|t| t == "12:10"),
        "{ticks:?}"
    );
    assert!(
        !ticks
            .iter()
            .any(|t| t.parse::<f64>().is_ok_and(|v| v > 1000.0)),
        "{ticks:?}"
    );
    assert_eq!(
        texts(&svg, "subtitle"),
        vec!["TLSE · 2024-01-01 · GPST".to_string()]
    );
    let entries = legend(&svg);
    let names: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
    assert_eq!(
        names,
        ["HPL", "VPL", "horizontal error", "|vertical error|"]
    );
    assert!(
        !entries[0].1 && entries[1].1,
        "VPL is dashed in the plot and in its legend"
    );
    // UTC on request: 18 s behind GPST in 2024, the same minutes labelled.
    let utc = scratch("clock-utc");
    solve_tlse(&utc, &["--time-axis", "utc"]);
    let svg = read(&utc.join("plots/errors_and_pl.svg"));
    assert_eq!(data_attr(&svg, "x-label").as_deref(), Some("time (UTC)"));
    assert!(texts(&svg, "subtitle")[0].ends_with("UTC"));
    let o = pvt_app(&[
        "solve",
        "--obs",
        &rinex(TLSE),
        "--nav",
        &rinex(BRDC_2024),
        "--time-axis",
        "tai",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--time-axis") && err.contains("gpst"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&utc);
}

/// `monitor` of a `rinex/` file at its truth: `DIR/out` and `DIR/plots`.
fn monitor_at_truth(dir: &Path, obs: &str, nav: &str) {
    ok(&[
        "monitor",
        "--obs",
        &rinex(obs),
        "--nav",
        &rinex(nav),
        "--truth-csv",
        &truth_csv(),
        "--out",
        &s(&dir.join("out")),
        "--plots",
        &s(&dir.join("plots")),
    ]);
}

#[test]
fn issue_22_monitor_sky_plot_polar_histogram_log_and_range_stanford() {
    let dir = scratch("monitor");
    monitor_at_truth(&dir, TLSE, BRDC_2024);
    for p in svgs(&dir.join("plots")) {
        check_chart(&p);
    }
    let residuals = read(&dir.join("out/residuals.csv")).lines().count() - 1;
    let sky = read(&dir.join("plots/skyplot.svg"));
    assert_eq!(data_attr(&sky, "kind").as_deref(), Some("sky"));
    let counts: u64 =
        serde_json::from_str::<Vec<u64>>(&data_attr(&sky, "class-counts").expect("counts"))
            .expect("JSON")
            .iter()
            .sum();
    assert_eq!(counts as usize, residuals, "every residual in one class");
    // Polar: the horizon and elevation rings are circles, the cardinal points are named, and the
    // satellites are labelled.
    assert!(sky.matches("<circle cx=").count() >= 6);
    for c in ["N", "E", "S", "W"] {
        assert!(texts(&sky, "tick").iter().any(|t| t == c), "{c}");
    }
    assert!(texts(&sky, "prn").len() >= 10, "satellite names");
    let legend_names: Vec<String> =
        serde_json::from_str(&data_attr(&sky, "legend").expect("legend")).expect("JSON");
    assert_eq!(
        legend_names[0], "|r/σ| < 1",
        "least severe class first, drawn first"
    );
    let hist = read(&dir.join("plots/histogram.svg"));
    assert!(data_attr(&hist, "y-label")
        .expect("y")
        .contains("log scale"));
    assert!(
        texts(&hist, "tick").iter().any(|t| t == "0.001"),
        "decades of density"
    );
    let range = read(&dir.join("plots/stanford_range.svg"));
    let total: u64 = ["nominal", "mi", "hmi", "unavailable"]
        .iter()
        .map(|r| {
            data_attr(&range, &format!("region-{r}"))
                .and_then(|v| v.parse::<u64>().ok())
                .expect("count")
        })
        .sum();
    assert_eq!(total as usize, residuals);
    stanford_labels_hide_no_bin(&range, "stanford_range.svg");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_batch_summary_names_station_days_and_pools_stanford() {
    let dir = scratch("batch");
    let nav_2005 = data().join("rinex/07590920.05n");
    ok(&[
        "solve",
        "--obs",
        &rinex(TLSE),
        "--obs",
        &rinex("07590920.05o"),
        "--nav",
        &rinex(BRDC_2024),
        "--nav",
        &s(&nav_2005),
        "--systems",
        "G",
        "--truth-csv",
        &truth_csv(),
        "--out-dir",
        &s(&dir.join("out")),
        "--plots",
        &s(&dir.join("plots")),
        "--jobs",
        "1",
    ]);
    let p = dir.join("plots/batch_summary.svg");
    check_chart(&p);
    let svg = read(&p);
    let ticks = texts(&svg, "tick");
    assert!(ticks.iter().any(|t| t == "TLSE 2024-001"), "{ticks:?}");
    assert!(!ticks.iter().any(|t| t == "1.0"), "{ticks:?}");
    // Pooled Stanford: the epochs with a truth of every job (TLSE has one, 0759 none).
    let pooled = read(&dir.join("plots/stanford_horizontal_pooled.svg"));
    let single =
        read(&dir.join("plots/TLSE00FRA_R_20240011200_15M_01S_MO/stanford_horizontal.svg"));
    assert_eq!(data_attr(&pooled, "epochs"), data_attr(&single, "epochs"));
    stanford_labels_hide_no_bin(&pooled, "stanford_horizontal_pooled.svg");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The `stroke="..."` of a piece of SVG.
fn stroke(piece: &str) -> Option<String> {
    let at = piece.find(" stroke=\"")? + 9;
    piece[at..].split('"').next().map(str::to_string)
}

#[test]
fn issue_22_calibration_check_figure_models_solid_direct_dashed() {
    // The figure's note says "solid: the propagated model; dashed: the direct σ": every age
    // class's model line was drawn with that class's dash pattern (k = 2-4 dashed "9 4").
    let dir = scratch("check");
    ok(&[
        "calibrate",
        "--obs",
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--check",
        "--out",
        &s(&dir.join("cal.csv")),
        "--plots",
        &s(&dir.join("plots")),
    ]);
    let figures: Vec<PathBuf> = svgs(&dir.join("plots"))
        .into_iter()
        .filter(|p| p.display().to_string().ends_with("_check.svg"))
        .collect();
    assert!(!figures.is_empty(), "a check figure");
    for p in figures {
        check_chart(&p);
        let svg = read(&p);
        assert!(svg.contains("solid: the propagated model; dashed: the direct"));
        let entries = legend(&svg);
        assert!(entries.len() >= 2, "{}: age classes", p.display());
        let body = &svg[..svg.find("<g class=\"legend-entry\">").expect("legend")];
        let paths: Vec<&str> = body.split("<path ").skip(1).collect();
        for (part, (name, dashed)) in svg
            .split("<g class=\"legend-entry\">")
            .skip(1)
            .zip(&entries)
        {
            assert!(!dashed, "{}: legend {name} drawn dashed", p.display());
            let colour = stroke(part).expect("legend colour");
            let of = |dashed: bool| {
                paths.iter().any(|d| {
                    stroke(d).as_deref() == Some(colour.as_str())
                        && d.split("/>")
                            .next()
                            .unwrap_or("")
                            .contains("stroke-dasharray")
                            == dashed
                })
            };
            assert!(of(false), "{}: {name}: a solid model line", p.display());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_sky_plot_names_every_satellite_over_a_day() {
    // NIST, 24 h: the passes crowd at the horizon; four satellites went unnamed (G04 G15 G24
    // G26) and names were written over the rare-class markers.
    let dir = scratch("sky24");
    monitor_at_truth(
        &dir,
        "NIST00USA_R_20230010000_01D_30S_MO.crx.gz",
        "BRDC00IGS_R_20230010000_01D_MN.rnx.gz",
    );
    let sky = read(&dir.join("plots/skyplot.svg"));
    check_chart(&dir.join("plots/skyplot.svg"));
    let sats: BTreeSet<String> = read(&dir.join("out/residuals.csv"))
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(1).map(str::to_string))
        .collect();
    assert!(sats.len() > 40, "{} satellites", sats.len());
    let named: BTreeSet<String> = texts(&sky, "prn").into_iter().collect();
    assert_eq!(data_attr(&sky, "labels-left-out").as_deref(), Some(""));
    assert_eq!(named, sats, "every satellite named once");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs the demo once for the tests that use its scenario.
fn demo(dir: &Path) {
    ok(&["demo", "--out", &s(dir)]);
}

#[test]
fn issue_22_demo_plots_report_grade() {
    let dir = scratch("demo");
    demo(&dir);
    let all = svgs(&dir);
    assert!(all.len() >= 15, "{} plots", all.len());
    for p in &all {
        check_chart(p);
    }
    // los_time: the first weighting drawn widest, a later equal one on top leaves it visible.
    let los = read(&dir.join("report/los_time.svg"));
    let widths: Vec<f64> = los
        .match_indices("<path d=")
        .filter_map(|(i, _)| {
            let rest = &los[i..];
            let at = rest.find("stroke-width=\"")? + 14;
            rest[at..].split('"').next()?.parse().ok()
        })
        .collect();
    assert!(widths.first() > widths.last(), "{widths:?}");
    let names: Vec<String> = legend(&los).into_iter().map(|e| e.0).collect();
    assert_eq!(names, ["propagated", "elevation", "equal"]);
    // τ on a logarithmic axis.
    let tau = all
        .iter()
        .find(|p| p.display().to_string().ends_with("_tau.svg"))
        .expect("τ plot");
    assert!(data_attr(&read(tau), "y-label")
        .expect("y")
        .contains("log scale"));
    let _ = std::fs::remove_dir_all(&dir);
}

// --- The HTML report in a real browser --------------------------------------------------------

/// The headless browser: `chromium` (Debian), `chromium-browser`, `google-chrome`.
fn browser() -> Option<String> {
    for b in ["chromium", "chromium-browser", "google-chrome"] {
        let found = std::process::Command::new(b)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success());
        if found {
            return Some(b.to_string());
        }
    }
    None
}

/// Loads `html` from disk in the browser: its DOM after load, the console errors, the
/// screenshot's size in bytes.
fn open_in_browser(browser: &str, html: &Path, work: &Path) -> (String, Vec<String>, u64) {
    let url = format!(
        "file://{}",
        html.canonicalize().expect("report path").display()
    );
    let profile = work.join("browser-profile");
    let common = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--allow-file-access-from-files",
        "--enable-logging=stderr",
        "--v=0",
    ];
    let dom = std::process::Command::new(browser)
        .args(common)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("browser runs");
    let stderr = String::from_utf8_lossy(&dom.stderr).into_owned();
    let console: Vec<String> = stderr
        .lines()
        .filter(|l| l.contains("CONSOLE") || l.contains("Uncaught"))
        .map(str::to_string)
        .collect();
    let png = work.join("screenshot.png");
    let _ = std::fs::remove_file(&png);
    let shot = std::process::Command::new(browser)
        .args(common)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", png.display()))
        .arg("--window-size=1200,2400")
        .arg(&url)
        .output()
        .expect("browser runs");
    assert!(
        shot.status.success(),
        "{}",
        String::from_utf8_lossy(&shot.stderr)
    );
    let bytes = std::fs::read(&png).expect("screenshot written");
    assert_eq!(&bytes[1..4], b"PNG", "a PNG screenshot");
    (
        String::from_utf8_lossy(&dom.stdout).into_owned(),
        console,
        bytes.len() as u64,
    )
}

/// The report's checks in the browser: every table (by caption or count), every figure a
/// rendered inline SVG with its content, no external resource, no console error, a screenshot
/// that is not blank.
fn check_report(browser: &str, html: &Path, captions: &[&str], min_figures: usize) {
    let text = read(html);
    assert!(!text.contains("<script"), "no script");
    assert!(
        !text.contains("http://") || !text.contains("src=\"http"),
        "no network resource"
    );
    assert!(!text.contains("<img"), "inline SVG only");
    let work = html.parent().expect("folder").join("browser");
    std::fs::create_dir_all(&work).expect("work folder");
    let (dom, console, png_bytes) = open_in_browser(browser, html, &work);
    assert!(
        dom.contains("</html>"),
        "the browser loaded the report: {dom:.200}"
    );
    assert!(console.is_empty(), "console: {console:?}");
    assert!(!dom.contains("parsererror"), "an inline SVG did not parse");
    for c in captions {
        assert!(
            dom.contains(&format!("<caption>{c}")),
            "{}: table {c:?}",
            html.display()
        );
    }
    let declared: usize = text
        .split("data-figures=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .and_then(|v| v.parse().ok())
        .expect("data-figures");
    assert!(declared >= min_figures, "{declared} figures");
    assert_eq!(dom.matches("<figure id=\"fig-").count(), declared);
    // Links to figures point at figures of the page.
    for (i, _) in dom.match_indices("href=\"#") {
        let id = dom[i + 7..].split('"').next().unwrap_or("");
        assert!(
            dom.contains(&format!("id=\"{id}\"")),
            "a link to #{id} without its figure"
        );
    }
    assert_eq!(
        dom.matches("<svg xmlns=\"http://www.w3.org/2000/svg\"")
            .count(),
        declared,
        "every figure an inline SVG in the DOM"
    );
    assert!(dom.matches("<table").count() >= captions.len().max(2));
    assert!(
        png_bytes > 30_000,
        "screenshot of {png_bytes} bytes: blank?"
    );
    println!(
        "{}: {declared} figures, {} tables, screenshot {png_bytes} bytes",
        html.display(),
        dom.matches("<table").count()
    );
}

#[test]
fn issue_22_html_reports_open_in_a_real_browser() {
    let Some(browser) = browser() else {
        eprintln!(
            "SKIPPED issue_22_html_reports_open_in_a_real_browser: no chromium installed \
             (.ci/run installs the Debian package `chromium`; `apt-get install -y chromium`)"
        );
        return;
    };
    let dir = scratch("html");
    // The checker sees a console error and a broken inline SVG (it can fail).
    let bad = dir.join("bad.html");
    std::fs::write(
        &bad,
        "<!DOCTYPE html><html><body><script>console.error('broken')</script>\
         <svg xmlns=\"http://www.w3.org/2000/svg\"><rect></svg></body></html>",
    )
    .expect("written");
    let (_, console, _) = open_in_browser(&browser, &bad, &dir);
    assert!(!console.is_empty(), "a console error is seen");
    // The demo scenario: compare's report.
    let demo_dir = dir.join("demo");
    demo(&demo_dir);
    check_report(
        &browser,
        &demo_dir.join("report/report.html"),
        &["Options of the run", "Input files"],
        8,
    );
    // TLSE: solve, compare, monitor, calibrate.
    let tlse = [
        "--obs".to_string(),
        rinex(TLSE),
        "--nav".into(),
        rinex(BRDC_2024),
        "--truth-csv".into(),
        truth_csv(),
    ];
    let run = |cmd: &str, extra: &[String]| {
        let mut a = vec![cmd.to_string()];
        a.extend(tlse.iter().cloned());
        a.extend(extra.iter().cloned());
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        ok(&refs);
    };
    let solve = dir.join("solve");
    run(
        "solve",
        &[
            "--out".into(),
            s(&dir.join("tlse.csv")),
            "--report".into(),
            s(&solve),
        ],
    );
    check_report(
        &browser,
        &solve.join("report.html"),
        &[
            "Summary of the run",
            "Stanford-ESA regions",
            "Input files and observation header",
            "Options of the run",
        ],
        4,
    );
    let compare = dir.join("compare");
    run(
        "compare",
        &[
            "--out".into(),
            s(&dir.join("cmp")),
            "--report".into(),
            s(&compare),
        ],
    );
    check_report(
        &browser,
        &compare.join("report.html"),
        &["Input files", "Options of the run"],
        8,
    );
    let monitor = dir.join("monitor");
    run("monitor", &["--report".into(), s(&monitor)]);
    check_report(
        &browser,
        &monitor.join("report.html"),
        &["Input files", "Options of the run"],
        4,
    );
    let calibrate = dir.join("calibrate");
    ok(&[
        "calibrate",
        "--obs",
        &rinex(TLSE),
        "--nav",
        &rinex(BRDC_2024),
        "--min-arc-s",
        "300",
        "--out",
        &s(&dir.join("table.json")),
        "--report",
        &s(&calibrate),
    ]);
    check_report(
        &browser,
        &calibrate.join("report.html"),
        &["Input files", "Options of the run"],
        4,
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_report_settings_name_every_option_and_its_source() {
    let dir = scratch("settings");
    solve_tlse(
        &dir,
        &["--report", &s(&dir.join("r")), "--elevation-mask-deg", "12"],
    );
    let html = read(&dir.join("r/report.html"));
    let row = |opt: &str| -> Option<String> {
        let at = html.find(&format!("<td>{opt}</td>"))?;
        Some(html[at..].split("</tr>").next()?.to_string())
    };
    let mask = row("--elevation-mask-deg").expect("the mask row");
    assert!(
        mask.contains("<td>12</td>") && mask.contains("command line"),
        "{mask}"
    );
    let smoothing = row("--smoothing-s").expect("a default is listed too");
    assert!(
        smoothing.contains("<td>100</td>") && smoothing.contains("default"),
        "{smoothing}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// --- Exports, the .pos header, --config ----------------------------------------------------

fn solve_format(dir: &Path, format: &str) -> String {
    let out = dir.join(format!("tlse.{format}"));
    ok(&[
        "solve",
        "--obs",
        &rinex(TLSE),
        "--nav",
        &rinex(BRDC_2024),
        "--format",
        format,
        "--out",
        &s(&out),
    ]);
    read(&out)
}

/// Well-formed XML by `xmllint` when installed (Debian libxml2-utils), said loudly otherwise.
fn xml_well_formed(path: &Path) {
    match std::process::Command::new("xmllint")
        .arg("--noout")
        .arg(path)
        .output()
    {
        Ok(o) => assert!(
            o.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(_) => eprintln!(
            "NOTE: xmllint not installed: {} checked by structure only",
            path.display()
        ),
    }
}

#[test]
fn issue_22_exports_kml_geojson_gpx_nmea() {
    let dir = scratch("exports");
    let csv = solve_format(&dir, "csv");
    let (header, rows) = csv_columns(&csv);
    let col = |n: &str| header.iter().position(|h| h == n).expect(n);
    let solved: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter_map(|r| {
            Some((
                r[col("lat_deg")].parse().ok()?,
                r[col("lon_deg")].parse().ok()?,
                r[col("hpl_m")].parse().ok()?,
            ))
        })
        .collect();
    assert!(solved.len() > 800);

    let geojson: serde_json::Value =
        serde_json::from_str(&solve_format(&dir, "geojson")).expect("GeoJSON parses");
    assert_eq!(geojson["type"], "FeatureCollection");
    let features = geojson["features"].as_array().expect("features");
    assert_eq!(features.len(), solved.len());
    let first = &features[0];
    let c = first["geometry"]["coordinates"]
        .as_array()
        .expect("coordinates");
    assert!(
        (c[0].as_f64().expect("lon") - solved[0].1).abs() < 1e-8,
        "longitude first"
    );
    assert!((c[1].as_f64().expect("lat") - solved[0].0).abs() < 1e-8);
    assert!((first["properties"]["hpl_m"].as_f64().expect("hpl") - solved[0].2).abs() < 1e-3);
    assert_eq!(first["properties"]["status"], "ok");

    let kml = solve_format(&dir, "kml");
    xml_well_formed(&dir.join("tlse.kml"));
    assert!(kml.contains("<kml xmlns=\"http://www.opengis.net/kml/2.2\">"));
    assert_eq!(kml.matches("<Placemark>").count(), solved.len());
    assert!(kml.contains("<Data name=\"hpl_m\">") && kml.trim_end().ends_with("</kml>"));
    // The OGC KML 2.2 schema's order of a Feature's children: TimeStamp, styleUrl, ExtendedData,
    // then the geometry.
    let pm = kml.split("<Placemark>").nth(1).expect("a placemark");
    let at: Vec<usize> = ["<TimeStamp>", "<styleUrl>", "<ExtendedData>", "<Point>"]
        .iter()
        .map(|t| pm.find(t).expect(t))
        .collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "{pm}");

    let gpx = solve_format(&dir, "gpx");
    xml_well_formed(&dir.join("tlse.gpx"));
    assert!(gpx.contains("xmlns=\"http://www.topografix.com/GPX/1/1\""));
    assert_eq!(gpx.matches("<trkpt ").count(), solved.len());
    // GPX 1.1 element order within trkpt: ele, time, ..., fix, sat, hdop, vdop, pdop, ..., extensions.
    let pt = gpx.split("<trkpt ").nth(1).expect("a point");
    let order = [
        "<ele>",
        "<time>",
        "<fix>",
        "<sat>",
        "<hdop>",
        "<vdop>",
        "<pdop>",
        "<extensions>",
    ];
    let at: Vec<usize> = order.iter().map(|t| pt.find(t).expect(t)).collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "{pt}");
    assert!(
        pt.contains("<time>2024-01-01T11:59:42.000Z</time>"),
        "UTC: 18 s behind GPST"
    );

    let nmea = solve_format(&dir, "nmea");
    let mut kinds: BTreeSet<String> = BTreeSet::new();
    let mut gga = 0;
    for line in nmea.split("\r\n").filter(|l| !l.is_empty()) {
        let body = line.strip_prefix('$').expect("starts with $");
        let (body, cs) = body.split_once('*').expect("checksum");
        let x = body.bytes().fold(0u8, |a, b| a ^ b);
        assert_eq!(format!("{x:02X}"), cs, "{line}");
        kinds.insert(body[..5].to_string());
        if body.starts_with("GPGGA") {
            gga += 1;
        }
    }
    assert_eq!(
        kinds.into_iter().collect::<Vec<_>>(),
        ["GPGGA", "GPGST", "GPRMC"]
    );
    assert_eq!(gga, solved.len());
    assert!(!nmea.contains("NaN") && !nmea.contains("inf"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The folder of the official schemas (`scripts/fetch-xsd.sh DIR`): `$PVT_XSD_DIR`, by default
/// the workspace's `target/xsd`. `None` (said loudly) outside CI when they or xmllint are
/// missing, and in CI only when `.ci/run` said in `PVT_XSD_UNAVAILABLE` why it could not get
/// them; otherwise a missing validator fails the test.
fn schemas() -> Option<PathBuf> {
    let dir = std::env::var_os("PVT_XSD_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/xsd"));
    let have_files = dir.join("kml/ogckml22.xsd").is_file() && dir.join("gpx/gpx.xsd").is_file();
    let have_xmllint = std::process::Command::new("xmllint")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if have_files && have_xmllint {
        return Some(dir);
    }
    let missing = format!(
        "{}{}",
        if have_xmllint {
            ""
        } else {
            "xmllint (Debian libxml2-utils) "
        },
        if have_files {
            String::new()
        } else {
            format!(
                "the schemas in {} (scripts/fetch-xsd.sh DIR)",
                dir.display()
            )
        }
    );
    if let Some(why) = std::env::var_os("PVT_XSD_UNAVAILABLE") {
        eprintln!(
            "SKIPPED schema validation: {} ({missing} missing)",
            why.to_string_lossy()
        );
        return None;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI: {missing} missing (.ci/run installs them)"
    );
    eprintln!("SKIPPED schema validation: {missing} missing (run scripts/fetch-xsd.sh target/xsd)");
    None
}

/// `xmllint --schema XSD FILE`: whether it validates, and xmllint's words.
fn xsd_validates(xsd: &Path, file: &Path) -> (bool, String) {
    let o = std::process::Command::new("xmllint")
        .arg("--noout")
        .arg("--nonet")
        .arg("--schema")
        .arg(xsd)
        .arg(file)
        .output()
        .expect("xmllint runs");
    let words = String::from_utf8_lossy(&o.stderr).into_owned();
    let validates = o.status.success() && words.contains(" validates");
    (
        validates,
        words.lines().take(3).collect::<Vec<_>>().join("\n"),
    )
}

/// Replaces the first `from` by `to`, which must be there.
fn replace_first(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from} is in the output");
    text.replacen(from, to, 1)
}

/// The first `<tag>...</tag>` of `text`.
fn element<'a>(text: &'a str, tag: &str) -> &'a str {
    let start = text.find(&format!("<{tag}>")).expect(tag);
    let close = format!("</{tag}>");
    let end = start + text[start..].find(&close).expect(tag) + close.len();
    &text[start..end]
}

#[test]
fn issue_22_kml_and_gpx_validate_against_the_official_schemas() {
    let Some(xsd) = schemas() else {
        return;
    };
    let dir = scratch("xsd");
    let kml_xsd = xsd.join("kml/ogckml22.xsd");
    // GPX 1.1 with the program's extension schema: gpx.xsd lets any other namespace into
    // <extensions> (lax), so the extension elements are checked only where their schema is
    // known; this wrapper imports both.
    let gpx_xsd = dir.join("gpx-with-pvt.xsd");
    std::fs::write(
        &gpx_xsd,
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
             <xsd:schema xmlns:xsd=\"http://www.w3.org/2001/XMLSchema\">\n\
             <xsd:import namespace=\"http://www.topografix.com/GPX/1/1\" schemaLocation=\"{}\"/>\n\
             <xsd:import namespace=\"https://pvt-engine.invalid/gpx/1\" schemaLocation=\"{}\"/>\n\
             </xsd:schema>\n",
            s(&xsd.join("gpx/gpx.xsd")),
            s(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("schemas/pvt-gpx-1.xsd"))
        ),
    )
    .expect("written");

    let kml = solve_format(&dir, "kml");
    let gpx = solve_format(&dir, "gpx");
    assert!(kml.matches("<Placemark>").count() > 800 && gpx.matches("<trkpt ").count() > 800);
    for (xsd, file) in [(&kml_xsd, "tlse.kml"), (&gpx_xsd, "tlse.gpx")] {
        let (valid, words) = xsd_validates(xsd, &dir.join(file));
        assert!(valid, "{file} against {}: {words}", xsd.display());
    }
    // The GPX track point's extensions are really checked: they are there, and a negative
    // protection level or an unknown status word is refused.
    assert!(gpx.contains("<extensions><pvt:hpl_m>"));

    // The validators can fail: outputs broken in the ways the schemas forbid are refused.
    let pm = element(&kml, "Placemark");
    let ext = element(pm, "ExtendedData");
    let point = element(pm, "Point");
    let pt_body = element(&gpx, "ele");
    let time = element(&gpx, "time");
    let hpl = element(&gpx, "pvt:hpl_m");
    let broken = [
        (
            "kml: ExtendedData after the geometry",
            "bad1.kml",
            &kml_xsd,
            replace_first(
                &kml,
                pm,
                &pm.replacen(ext, "", 1)
                    .replacen(point, &format!("{point}{ext}"), 1),
            ),
        ),
        (
            "kml: an altitudeMode the schema does not know",
            "bad2.kml",
            &kml_xsd,
            replace_first(&kml, "<altitudeMode>absolute", "<altitudeMode>above-sea"),
        ),
        (
            "gpx: time before ele",
            "bad1.gpx",
            &gpx_xsd,
            replace_first(
                &gpx,
                &format!("{pt_body}{time}"),
                &format!("{time}{pt_body}"),
            ),
        ),
        (
            "gpx: latitude out of range",
            "bad2.gpx",
            &gpx_xsd,
            replace_first(&gpx, "<trkpt lat=\"", "<trkpt lat=\"9"),
        ),
        (
            "gpx: negative HPL in the extension",
            "bad3.gpx",
            &gpx_xsd,
            replace_first(&gpx, hpl, "<pvt:hpl_m>-1.000</pvt:hpl_m>"),
        ),
        (
            "gpx: unknown status word",
            "bad4.gpx",
            &gpx_xsd,
            replace_first(&gpx, "<pvt:status>ok<", "<pvt:status>fine<"),
        ),
    ];
    for (what, name, xsd, text) in broken {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("written");
        let (valid, words) = xsd_validates(xsd, &path);
        assert!(!valid, "{what}: validated ({words})");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_solve_export_beside_the_main_output() {
    let dir = scratch("export");
    let base = ["solve", "--obs", &rinex(TLSE), "--nav", &rinex(BRDC_2024)].map(String::from);
    let run = |extra: &[&str]| {
        let mut args: Vec<&str> = base.iter().map(String::as_str).collect();
        args.extend_from_slice(extra);
        pvt_app(&args)
    };
    let main = dir.join("tlse.csv");
    std::fs::create_dir_all(dir.join("alone")).expect("folder");
    let o = run(&["--out", &s(&main), "--export", "kml,gpx,geojson,nmea"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Each export equals the file --format writes (validated by the other tests).
    for f in ["kml", "gpx", "geojson", "nmea"] {
        let beside = std::fs::read(dir.join(format!("tlse.{f}"))).expect(f);
        let alone = solve_format(&dir.join("alone"), f);
        assert!(!beside.is_empty());
        assert!(
            beside == alone.as_bytes(),
            "{f}: --export equals --format {f}"
        );
    }
    assert_eq!(read(&main), solve_format(&dir.join("alone"), "csv"));

    // Refused, with one line naming the option, nothing written.
    let refused = |extra: &[&str], says: &str| {
        let o = run(extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?} refused");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(says), "{extra:?}: {err}");
    };
    refused(&["--export", "kml"], "--export kml: needs --out");
    refused(
        &["--export", "xml", "--out", &s(&dir.join("x.csv"))],
        "'xml'",
    );
    refused(
        &[
            "--format",
            "kml",
            "--out",
            &s(&dir.join("t.kml")),
            "--export",
            "kml",
        ],
        "already written",
    );
    // An export whose path is an input.
    let nav = dir.join("nav.kml");
    std::fs::copy(rinex(BRDC_2024), &nav).expect("copied");
    let before = std::fs::read(&nav).expect("nav");
    let mut args: Vec<String> = vec!["solve".into(), "--obs".into(), rinex(TLSE), "--nav".into()];
    args.extend([
        s(&nav),
        "--out".into(),
        s(&dir.join("nav.csv")),
        "--export".into(),
        "kml".into(),
    ]);
    let o = pvt_app(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("it is the input"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&nav).expect("nav"),
        before,
        "the input is untouched"
    );
    let left: Vec<String> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| Some(e.ok()?.file_name().to_string_lossy().into_owned()))
        .filter(|n| {
            n.trim_start_matches('.').starts_with("nav") || n.contains("t.") || n.contains("x.")
        })
        .collect();
    assert_eq!(left, ["nav.kml"], "no output nor temporary file left");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_pos_header_as_rnx2rtkp_and_read_by_pos2kml() {
    let dir = scratch("pos");
    let pos = solve_format(&dir, "pos");
    let header: Vec<&str> = pos.lines().take_while(|l| l.starts_with('%')).collect();
    let has = |prefix: &str| header.iter().any(|l| l.starts_with(prefix));
    assert!(has("% program   : pvt-app"));
    assert!(
        header
            .iter()
            .filter(|l| l.starts_with("% inp file  : "))
            .count()
            >= 2
    );
    assert!(
        header.contains(&"% obs start : 2024/01/01 12:00:00.0 GPST (week2295 129600.0s)"),
        "{header:#?}"
    );
    assert!(
        header.contains(&"% obs end   : 2024/01/01 12:14:59.0 GPST (week2295 130499.0s)"),
        "{header:#?}"
    );
    for p in [
        "% elev mask : 10.0 deg",
        "% ionos opt : ",
        "% tropo opt : ",
        "% navi sys  : gps galileo",
    ] {
        assert!(has(p), "{p}");
    }
    assert!(has("%  GPST "), "the column header");
    assert!(!pos.contains('\r'), "LF line ends");
    // The data lines as the RTKLIB reference writes them (same column layout).
    let reference = read(&data().join("reference/rtklib_TLSE_2024001_GE_IF.pos"));
    let ours = pos
        .lines()
        .find(|l| !l.starts_with('%'))
        .expect("a data line");
    let theirs = reference
        .lines()
        .find(|l| !l.starts_with('%'))
        .expect("a data line");
    assert_eq!(ours.len(), theirs.len(), "{ours}\n{theirs}");
    // RTKLIB's pos2kml reads it, when installed.
    match std::process::Command::new("pos2kml")
        .arg(dir.join("tlse.pos"))
        .output()
    {
        Ok(o) => {
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let kml = read(&dir.join("tlse.kml"));
            assert!(
                kml.matches("<Placemark>").count() >= 900,
                "pos2kml read every epoch"
            );
        }
        Err(_) => eprintln!("NOTE: RTKLIB pos2kml not installed: the .pos file was not read by it"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_config_equals_the_command_line() {
    let dir = scratch("config");
    let cli_out = dir.join("cli.pos");
    ok(&[
        "solve",
        "--obs",
        &rinex(TLSE),
        "--nav",
        &rinex(BRDC_2024),
        "--systems",
        "G,E",
        "--elevation-mask-deg",
        "15",
        "--smoothing-s",
        "60",
        "--format",
        "pos",
        "--out",
        &s(&cli_out),
    ]);
    let config = dir.join("run.toml");
    std::fs::write(
        &config,
        format!(
            "# solve options\nsystems = [\"G\", \"E\"]\nelevation_mask_deg = 15\n\n[solve]\nobs = [{:?}]\nnav = [{:?}]\nsmoothing_s = 60.0\nformat = \"pos\"\n\n[monitor]\nk_alarm = 5.33\n",
            rinex(TLSE),
            rinex(BRDC_2024)
        ),
    )
    .expect("config written");
    let cfg_out = dir.join("cfg.pos");
    ok(&["solve", "--config", &s(&config), "--out", &s(&cfg_out)]);
    let strip = |t: String| t.replace(&s(&cli_out), "").replace(&s(&cfg_out), "");
    assert_eq!(
        strip(read(&cfg_out)),
        strip(read(&cli_out)),
        "byte-identical"
    );
    // The command line overrides the file.
    let over = dir.join("over.pos");
    ok(&[
        "solve",
        "--config",
        &s(&config),
        "--elevation-mask-deg",
        "10",
        "--out",
        &s(&over),
    ]);
    assert!(read(&over).contains("% elev mask : 10.0 deg"));
    // An unknown key is refused, naming it.
    std::fs::write(dir.join("bad.toml"), "[solve]\nelevation_mask = 15\n").expect("written");
    let o = pvt_app(&[
        "solve",
        "--config",
        &s(&dir.join("bad.toml")),
        "--obs",
        "x",
        "--nav",
        "y",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("unknown key `elevation_mask`") && err.lines().count() == 1,
        "{err}"
    );
    std::fs::write(dir.join("bad2.toml"), "no_such_option = 1\n").expect("written");
    let o = pvt_app(&[
        "solve",
        "--config",
        &s(&dir.join("bad2.toml")),
        "--obs",
        "x",
        "--nav",
        "y",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("`no_such_option`"));
    // config --print: the effective configuration, which gives the same run again.
    let (printed, _) = ok(&["config", "--print", "solve", "--config", &s(&config)]);
    assert!(
        printed.contains("[solve]") && printed.contains("elevation_mask_deg = 15"),
        "{printed}"
    );
    assert!(printed.contains("smoothing_s = 60"), "{printed}");
    let effective = dir.join("effective.toml");
    std::fs::write(&effective, &printed).expect("written");
    let again = dir.join("again.pos");
    ok(&["solve", "--config", &s(&effective), "--out", &s(&again)]);
    let strip2 = |t: String| strip(t).replace(&s(&again), "");
    assert_eq!(strip2(read(&again)), strip2(read(&cli_out)));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn issue_22_rtklib_conf_import() {
    let dir = scratch("rtklib-conf");
    let conf = data().join("reference/rtklib_GE_IF.conf");
    let (printed, stderr) = ok(&[
        "config",
        "--print",
        "solve",
        "--obs",
        "x",
        "--nav",
        "y",
        "--config",
        &s(&conf),
    ]);
    assert!(printed.contains("elevation_mask_deg = 15"), "{printed}");
    assert!(printed.contains("systems = [\"G\", \"E\"]"), "{printed}");
    assert!(printed.contains("combination = \"iono-free\""), "{printed}");
    assert!(
        stderr.contains("RTKLIB options used: pos1-elmask, pos1-navsys"),
        "{stderr}"
    );
    assert!(stderr.contains("ignored (no equivalent here):"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
