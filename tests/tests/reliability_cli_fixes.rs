//! Issue 9: reliability findings in the app and the engine, each test naming the fix that closed
//! it (option validation, SP3 skips reported, unhealthy satellites not reported as missing an
//! ephemeris). They drive the binary: `PVT_APP_BIN`, or the `pvt-app` that
//! `cargo test --workspace --release` builds in the same target folder.

use std::path::PathBuf;
use std::process::{Command, Output};

use obs::Sat;

use e2e::data_dir as data;

mod unhealthy;
use unhealthy::run;

fn rinex(name: &str) -> String {
    data().join("rinex").join(name).display().to_string()
}

const TLSE_2024: &str = "TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz";
const NAV_2024: &str = "BRDC00IGS_R_20240010000_01D_MN.rnx.gz";

fn bin() -> PathBuf {
    if let Some(p) = std::env::var_os("PVT_APP_BIN") {
        return PathBuf::from(p);
    }
    // target/<profile>/deps/this-test → target/<profile>/pvt-app
    let exe = std::env::current_exe().expect("test path");
    let p = exe
        .parent()
        .and_then(|d| d.parent())
        .map(|d| d.join("pvt-app"))
        .expect("target folder");
    assert!(
        p.exists(),
        "build pvt-app first or set PVT_APP_BIN ({})",
        p.display()
    );
    p
}

fn pvt_app(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .output()
        .expect("pvt-app runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Fix 3 (run.rs engine_config): --tropo-zenith-sigma-m and --iono-residual-share are σ and a
/// share: non-finite or negative values exit 2 (today: NaN runs and gives `invalid-input` on
/// every epoch with exit 0; -1 is accepted).
#[test]
fn issue_9_tropo_and_iono_options_validated() {
    let (obs, nav) = (rinex(TLSE_2024), rinex(NAV_2024));
    for extra in [
        &["--tropo-zenith-sigma-m", "nan"][..],
        &["--tropo-zenith-sigma-m=-1"][..],
        &["--iono-residual-share=-1", "--combination", "single"][..],
        &["--iono-residual-share", "inf", "--combination", "single"][..],
    ] {
        let out = pvt_app(&[&["solve", "--obs", &obs, "--nav", &nav][..], extra].concat());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        let option = extra[0].split('=').next().unwrap_or("");
        assert!(err.lines().last().unwrap_or("").contains(option), "{err}");
    }
}

/// Fix 8 (run.rs `run`, where `--sp3` is read): records the SP3 reader skipped are reported on
/// stderr with the file and the first bad line, as navigation records are.
#[test]
fn issue_9_skipped_sp3_records_are_reported() {
    const SP3_2023: &str = "COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz";
    let text = obs::read_decompressed(&data().join("rinex").join(SP3_2023)).expect("sp3");
    let mut text = String::from_utf8(text).expect("ASCII");
    let i = text.find("\nPG05").expect("a G05 record") + 1;
    text.replace_range(i + 4..i + 18, " not-a-number ");
    let line = text[..i].lines().count() + 1;
    let dir = std::env::temp_dir().join(format!("pvt-rel-pending-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("bad_record.sp3");
    std::fs::write(&path, text).expect("write");
    let out = pvt_app(&[
        "solve",
        "--obs",
        &rinex("NIST00USA_R_20230010000_01D_30S_MO.crx.gz"),
        "--nav",
        &rinex("BRDC00IGS_R_20230010000_01D_MN.rnx.gz"),
        "--sp3",
        &path.display().to_string(),
    ]);
    let _ = std::fs::remove_dir_all(&dir);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    let report = err
        .lines()
        .find(|l| l.contains("bad_record.sp3"))
        .unwrap_or_else(|| panic!("no report of the skipped record in {err}"));
    assert!(report.contains(&format!("line {line}")), "{report}");
}

/// Fix 9 (crates/pvt/src/engine.rs `sat_state`/`process`): an unhealthy satellite is not a
/// satellite "without ephemeris": select with `allow_unhealthy: true` and let the existing
/// `if !state.healthy { continue; }` skip it (or list it apart), so that `no_ephemeris` (and the
/// wrong-day messages built on it) only name satellites whose ephemeris is really missing.
#[test]
fn issue_9_unhealthy_satellite_is_not_reported_as_missing_an_ephemeris() {
    let sat = Sat::parse("G10").expect("id");
    let marked = run(Some(sat));
    let reported = marked.iter().filter(|(_, _, m)| m.contains(&sat)).count();
    assert_eq!(
        reported, 0,
        "{sat} (unhealthy) reported without ephemeris at {reported} epochs"
    );
}
