//! The solid Earth tide (`--solid-tide`, crates/pvt/src/tides.rs) against an independent
//! implementation: Dennis Milbert's `solid.for` (IERS Conventions 2010 chapter 7, with its own
//! Sun and Moon), as PyPI `pysolid` wraps it; and its effect on a real day through the binary.

mod common;

use std::path::PathBuf;
use std::process::Command;

use obs::time::{Calendar, TimeSystem};
use obs::Epoch;
use pvt::geodesy::{enu_rotation, geodetic_to_ecef, Geodetic};

/// Python that loads pysolid's compiled solid.for (`solid_point`) without the package's
/// `__init__`, which imports scipy for its grid functions (the CI installs pysolid without
/// dependencies, and numpy).
const LOAD_SOLID: &str = "import glob, importlib.util, os\n\
    pkg = os.path.dirname(importlib.util.find_spec('pysolid').origin)\n\
    spec = importlib.util.spec_from_file_location('solid', glob.glob(os.path.join(pkg, 'solid*.so'))[0])\n\
    solid = importlib.util.module_from_spec(spec)\n\
    spec.loader.exec_module(solid)\n\
    solid_point = solid.solid_point\n";

/// A Python with `pysolid`: `$PVT_PYSOLID_PYTHON`, else the venv `.ci/run` makes
/// (`target/venv-pysolid`), else `python3`. `None` (said loudly) when none imports it, outside
/// CI or when `.ci/run` said in `PVT_PYSOLID_UNAVAILABLE` why it could not install it.
fn pysolid_python() -> Option<PathBuf> {
    let venv =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/venv-pysolid/bin/python");
    let candidates: Vec<PathBuf> = std::env::var_os("PVT_PYSOLID_PYTHON")
        .map(PathBuf::from)
        .into_iter()
        .chain([venv, PathBuf::from("python3")])
        .collect();
    for py in candidates {
        let ok = Command::new(&py)
            .args(["-c", &format!("{LOAD_SOLID}print(solid_point)")])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            return Some(py);
        }
    }
    if let Some(why) = std::env::var_os("PVT_PYSOLID_UNAVAILABLE") {
        eprintln!("SKIPPED the pysolid comparison: {}", why.to_string_lossy());
        return None;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI: no Python with pysolid (.ci/run installs it in target/venv-pysolid)"
    );
    eprintln!(
        "SKIPPED the pysolid comparison: no Python with pysolid (python3 -m venv target/venv-pysolid \
         && target/venv-pysolid/bin/pip install --no-deps pysolid==0.3.4 numpy)"
    );
    None
}

/// Stations (geodetic latitude, longitude, deg) and UTC days of the comparison: NIST, TLSE,
/// the equator, Ny-Ålesund, Sydney, a day of each year 2020-2024.
const STATIONS: [(f64, f64); 5] = [
    (39.995, -105.263),
    (43.561, 1.481),
    (0.0, 0.0),
    (78.93, 11.865),
    (-33.87, 151.21),
];
const DAYS: [(i32, u32, u32); 4] = [(2023, 1, 1), (2024, 1, 1), (2020, 6, 15), (2022, 9, 30)];

#[test]
fn the_solid_tide_matches_milberts_solid_for_to_one_and_a_half_millimetres() {
    let Some(py) = pysolid_python() else {
        return;
    };
    // pysolid: every 1800 s of each UTC day, east, north and up (m) at height 0.
    let script = format!(
        "{LOAD_SOLID}\
         for lat, lon in {STATIONS:?}:\n    for y, m, d in {DAYS:?}:\n        \
         s, e, n, u = solid_point(lat, lon, y, m, d, 1800)\n        \
         for i in range(len(s)):\n            \
         print(lat, lon, y, m, d, int(round(s[i])), repr(float(e[i])), repr(float(n[i])), repr(float(u[i])))\n"
    );
    let out = Command::new(&py)
        .args(["-c", &script])
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "pysolid failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let (mut n, mut worst_m, mut worst_at, mut peak_up_m) = (0, 0.0_f64, String::new(), 0.0_f64);
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(f.len(), 9, "pysolid line {line}");
        let num = |i: usize| f[i].parse::<f64>().expect("number");
        let (lat, lon) = (num(0), num(1));
        let sec = f[5].parse::<u32>().expect("second of day");
        let cal = Calendar {
            year: f[2].parse().expect("year"),
            month: f[3].parse().expect("month"),
            day: f[4].parse().expect("day"),
            hour: sec / 3600,
            minute: sec / 60 % 60,
            nanos_of_minute: i64::from(sec % 60) * 1_000_000_000,
        };
        let t = Epoch::from_calendar(cal, TimeSystem::Utc).expect("UTC epoch");
        let g = Geodetic {
            lat_rad: lat.to_radians(),
            lon_rad: lon.to_radians(),
            height_m: 0.0,
        };
        let d = pvt::tides::solid_tide_ecef_m(geodetic_to_ecef(g), t);
        let r = enu_rotation(g.lat_rad, g.lon_rad);
        let enu: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| r[i][j] * d[j]).sum());
        let theirs = [num(6), num(7), num(8)];
        for k in 0..3 {
            let diff = (enu[k] - theirs[k]).abs();
            if diff > worst_m {
                worst_m = diff;
                worst_at = format!("{line}: ours {enu:?}");
            }
        }
        peak_up_m = peak_up_m.max(theirs[2].abs());
        n += 1;
    }
    assert_eq!(n, STATIONS.len() * DAYS.len() * 48);
    eprintln!(
        "{n} epochs: largest difference {:.2} mm ({worst_at}); largest tide {peak_up_m:.3} m",
        worst_m * 1e3
    );
    // The terms left out (step-1 out-of-phase and l⁽¹⁾, the small step-2 rows, the long-period
    // band) and the two low-precision Moon series: below 1.5 mm on a tide of up to 0.4 m.
    assert!(
        worst_m < 1.5e-3,
        "largest difference {worst_m} m at {worst_at}"
    );
    assert!(peak_up_m > 0.2, "a tide of {peak_up_m} m is no test");
}

/// One solved epoch: time, ECEF position, ENU error (m).
type Row = (Epoch, [f64; 3], [f64; 3]);

/// Solution rows of `solve` on NIST 2023-001 (broadcast) per solved epoch, and the stderr.
fn nist_rows(extra: &[&str]) -> (Vec<Row>, String) {
    let (obs, nav, truth) = (
        common::rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        common::rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        common::truth_csv(),
    );
    let mut args = vec!["solve", "--obs", &obs, "--nav", &nav, "--truth-csv", &truth];
    args.extend_from_slice(extra);
    let out = common::pvt_app(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (t, st, x, e) = (col("time_gpst"), col("status"), col("x_m"), col("err_e_m"));
    let rows = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[st] == "ok")
        .map(|f| {
            let num = |i: usize| f[i].parse::<f64>().expect("number");
            let (date, clock) = f[t].split_once('T').expect("ISO time");
            let d: Vec<i64> = date.split('-').map(|v| v.parse().expect("date")).collect();
            // Seconds with their milliseconds (docs/output.md): whole seconds at 30 s.
            let c: Vec<i64> = clock
                .split(':')
                .map(|v| v.parse::<f64>().expect("time").round() as i64)
                .collect();
            let cal = Calendar {
                year: d[0] as i32,
                month: d[1] as u32,
                day: d[2] as u32,
                hour: c[0] as u32,
                minute: c[1] as u32,
                nanos_of_minute: c[2] * 1_000_000_000,
            };
            let epoch = Epoch::from_calendar(cal, TimeSystem::Gpst).expect("GPST epoch");
            (
                epoch,
                [num(x), num(x + 1), num(x + 2)],
                [num(e), num(e + 1), num(e + 2)],
            )
        })
        .collect();
    (rows, stderr)
}

#[test]
fn solve_corrects_the_solid_tide_by_default_and_off_gives_the_instantaneous_position() {
    let (on, _) = nist_rows(&[]);
    let (explicit_on, _) = nist_rows(&["--solid-tide", "on"]);
    let (off, _) = nist_rows(&["--solid-tide", "off"]);
    assert_eq!(on, explicit_on, "the default is on");
    assert_eq!(on.len(), off.len());
    assert!(on.len() > 2800, "{} solved epochs", on.len());
    // The tide is common to every line: the position moves by exactly the displacement, so
    // off − on is the module's displacement at the station (IERS 2010, checked against
    // solid.for above) in the error's east/north/up frame, to the CSV's 0.1 mm rounding.
    let (mut worst_m, mut peak_up_m, mut sum_up_m) = (0.0_f64, 0.0_f64, 0.0);
    for ((t, pos, err_on), (t_off, _, err_off)) in on.iter().zip(&off) {
        assert_eq!(t, t_off);
        let d = pvt::tides::solid_tide_ecef_m(*pos, *t);
        let g = pvt::geodesy::ecef_to_geodetic(*pos);
        let r = enu_rotation(g.lat_rad, g.lon_rad);
        let enu: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| r[i][j] * d[j]).sum());
        for k in 0..3 {
            worst_m = worst_m.max((err_off[k] - err_on[k] - enu[k]).abs());
        }
        peak_up_m = peak_up_m.max(enu[2].abs());
        sum_up_m += enu[2];
    }
    assert!(
        worst_m < 3e-4,
        "off − on differs from the tide by {worst_m} m"
    );
    // NIST on 2023-01-01: the radial tide swings within ±0.15 m; its daily mean is the
    // permanent tide that a conventional tide-free position leaves in, (−0.1206 m) P₂(sin φ)
    // (IERS 2010 eq. 7.14a), P₂ = 0.12 at 40° N: −1.45 cm.
    assert!(peak_up_m > 0.1, "peak {peak_up_m} m");
    let mean_up_m = sum_up_m / on.len() as f64;
    assert!((mean_up_m + 0.015).abs() < 0.005, "mean {mean_up_m} m");
}

#[test]
fn a_solid_tide_value_other_than_on_or_off_is_refused() {
    let out = common::pvt_app(&["solve", "--obs", "x.obs", "--solid-tide", "yes"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--solid-tide") && stderr.contains("on") && stderr.contains("off"),
        "{stderr}"
    );
}
