//! The product readers on the real files of the shared data folder (`$PVT_DATA_DIR`, else
//! `../shared/data`): the WUM clock file against the same centre's SP3 clocks.

use std::path::{Path, PathBuf};

fn data_dir() -> PathBuf {
    match std::env::var_os("PVT_DATA_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    }
}

/// Half the last digit of an SP3 clock (1 ps): the SP3 value is the clock file's, rounded.
const SP3_CLOCK_ROUNDING_S: f64 = 0.5e-12 + 1e-16;

/// WUM MGEX final clocks of 2023-01-01 (30 s): every record read, the header's 121 satellites,
/// 2881 records per satellite with a full day, and at each 5-min epoch of WUM's own SP3 the same
/// clock to the SP3 rounding (an independent reading of the same product).
#[test]
fn wum_clock_file_agrees_with_wum_sp3() {
    let dir = data_dir().join("products");
    let open = |name: &str| obs::open_decompressed(&dir.join(name)).expect("shared data file");
    let clk = obs::clk::read(open("WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz")).expect("reads");
    assert!(clk.skipped.is_empty(), "{:?}", clk.skipped.first());
    assert_eq!(clk.version, 3.0);
    assert_eq!(clk.agency, "WHU");
    assert_eq!(clk.interval_s, Some(30.0));
    assert_eq!(clk.sampling_ns(), Some(30_000_000_000));
    assert!(
        clk.station_records().is_empty(),
        "the file has no AR records"
    );
    assert_eq!(clk.satellites().count(), 121, "# OF SOLN SATS");
    // `zcat ... | grep -c '^AS '` = 348601.
    let records: usize = clk
        .satellites()
        .map(|s| clk.series(s).map_or(0, <[_]>::len))
        .sum();
    assert_eq!(records, 348_601);
    let g01 = obs::Sat::parse("G01").expect("id");
    assert_eq!(clk.series(g01).map(<[_]>::len), Some(2881));

    let sp3 = obs::sp3::read(open("WUM0MGXFIN_20230010000_01D_05M_ORB.SP3.gz")).expect("reads");
    let mut compared = 0;
    for sat in sp3.satellites() {
        let (Some(points), Some(series)) = (sp3.series(sat), clk.series(sat)) else {
            continue;
        };
        for (t, p) in sp3.epochs.iter().zip(points) {
            let Some(c_sp3) = p.clock_s else { continue };
            let Ok(k) = series.binary_search_by_key(t, |s| s.time) else {
                continue;
            };
            let d = (series[k].bias_s - c_sp3).abs();
            assert!(d <= SP3_CLOCK_ROUNDING_S, "{sat} {}: {d:e} s", t.iso8601());
            compared += 1;
        }
    }
    assert!(compared > 30_000, "{compared} clocks compared");
}

/// CODE MGEX OSBs of 2024-223 (latin-1 bytes in the header comments): every record read,
/// hand-read values (`grep 'G10 .*C1[CW]'`), and the file's clock reference: the OSBs of
/// `SATELLITE_CLOCK_REFERENCE_OBSERVABLES` (GPS C1W/C2W, Galileo C1C/C5Q) cancel in the
/// iono-free combination, α·OSB1 − β·OSB2 = 0 to the rounding of the 4 decimals.
#[test]
fn cod_osb_file_reads_and_its_reference_pairs_cancel_iono_free() {
    let path = data_dir().join("bias/COD0MGXFIN_20242230000_01D_01D_OSB.BIA");
    let bia = obs::bias::read(obs::open_decompressed(&path).expect("shared data")).expect("reads");
    assert!(bia.skipped.is_empty(), "{:?}", bia.skipped.first());
    assert_eq!(bia.agency, "COD");
    assert_eq!(bia.time_system, Some(obs::TimeSystem::Gpst));
    // `grep -ac '^ OSB' ...` = 762, all satellite records.
    assert_eq!(bia.satellite_record_counts(), (762, 0));
    assert!(bia.station_records().is_empty());
    let t = obs::Epoch::parse_iso8601("2024-08-10T12:00:00", obs::TimeSystem::Gpst).expect("t");
    let code = |c: &str| obs::ObsCode::parse(c).expect("code");
    let sat = |s: &str| obs::Sat::parse(s).expect("sat");
    assert_eq!(bia.osb_ns(sat("G10"), code("C1C"), t), Some(8.7869));
    assert_eq!(bia.osb_ns(sat("G10"), code("C1W"), t), Some(8.9677));
    let dsb = bia
        .relative_ns(sat("G10"), code("C1C"), code("C1W"), t)
        .expect("G10");
    assert!((dsb - -0.1808).abs() < 1e-9, "{dsb}");
    // Outside the day of validity.
    let later = obs::Epoch::parse_iso8601("2024-08-11T00:00:00", obs::TimeSystem::Gpst).expect("t");
    assert_eq!(bia.osb_ns(sat("G10"), code("C1C"), later), None);
    let iono_free = |f1: f64, f2: f64, a: f64, b: f64| {
        let g = (f1 / f2).powi(2);
        (g * a - b) / (g - 1.0)
    };
    let mut checked = 0;
    for s in bia.satellites() {
        let (c1, c2, f1, f2) = match s.system {
            obs::Constellation::Gps => ("C1W", "C2W", 1575.42, 1227.60),
            obs::Constellation::Galileo => ("C1C", "C5Q", 1575.42, 1176.45),
            _ => continue,
        };
        let (Some(a), Some(b)) = (bia.osb_ns(s, code(c1), t), bia.osb_ns(s, code(c2), t)) else {
            continue;
        };
        let r = iono_free(f1, f2, a, b);
        assert!(r.abs() < 3e-4, "{s}: iono-free OSB of {c1}/{c2} = {r} ns");
        checked += 1;
    }
    assert!(checked >= 50, "{checked} satellites checked");
}

/// The CNAV group-delay terms of the RINEX 4 file BRD400DLR_S_20230710000_01D_MN: one per
/// GPS/QZSS CNAV record (`zcat ... | grep -c '> EPH [GJ].. CNAV'`), none skipped, and every
/// term within the broadcast field's range; T_GD of a CNAV record equals the LNAV T_GD of the
/// same satellite within 2 h, to the LNAV field's resolution (the same quantity in two
/// messages: a check of the field order).
#[test]
fn brd4_cnav_group_delays_read() {
    let path = data_dir().join("rinex/BRD400DLR_S_20230710000_01D_MN.rnx.gz");
    let text =
        String::from_utf8(obs::read_decompressed(&path).expect("shared data")).expect("ASCII");
    let cnav_records = text
        .lines()
        .filter(|l| l.starts_with("> EPH G") || l.starts_with("> EPH J"))
        .filter(|l| l.get(10..14) == Some("CNAV"))
        .count();
    let nav = obs::nav::read(text.as_bytes()).expect("reads");
    assert!(
        nav.skipped.iter().all(|e| !e.to_string().contains("CNAV")),
        "{:?}",
        nav.skipped
    );
    assert_eq!(nav.inter_signal.len(), cnav_records);
    assert!(cnav_records > 100, "{cnav_records}");
    for r in &nav.inter_signal {
        for x in [
            r.tgd_s,
            r.isc_l1ca_s,
            r.isc_l2c_s,
            r.isc_l5i5_s,
            r.isc_l5q5_s,
        ] {
            assert!(x.is_finite() && x.abs() < 1.2e-7, "{r:?}");
        }
    }
    // LNAV T_GD (broadcast orbit 6, third field) of the same satellite within 2 h.
    let mut compared = 0;
    for e in &nav.ephemerides {
        let obs::nav::Ephemeris::Kepler(k) = e else {
            continue;
        };
        if k.message != obs::nav::NavMessage::GpsLnav {
            continue;
        }
        let near = |c: &&obs::nav::InterSignalCorrections| {
            c.sat == k.sat && c.toc.ns_since(k.toc).abs() <= 2 * 3_600_000_000_000
        };
        if let Some(c) = nav.inter_signal.iter().find(near) {
            // LNAV T_GD: 2^-31 s resolution.
            assert!(
                (c.tgd_s - k.tgd_s).abs() <= 2f64.powi(-31) * 1.01,
                "{c:?} {}",
                k.tgd_s
            );
            compared += 1;
        }
    }
    assert!(compared > 100, "{compared} CNAV/LNAV T_GD pairs within 2 h");
}
