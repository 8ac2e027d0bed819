//! Hand-built messages: each field written with the widths and scales of RTCM 10403.3, the
//! decode checked against the values put in (an independent path from the captures).

use obs::{Constellation, Epoch, Sat, TimeSystem};
use rtcm::{BitWriter, Decoder, DecoderOptions, Event, ObsRecord};

/// c × 1 ms (m).
const RANGE_MS_M: f64 = 299_792.458;
/// Agreement of a hand computation with the decode (m, cycles, Hz).
const TOLERANCE: f64 = 1e-6;

/// One cell's raw fields.
struct Cell {
    fine_pr: i64,
    fine_cp: i64,
    lock: i64,
    half: i64,
    cnr: i64,
    fine_rate: i64,
}

/// An MSM message of `kind` (4-7) for `system` whose message number is `number`: satellites
/// (id, whole ms, 1/1024 ms, extended info, rough rate m/s) and signal ids, every cell present.
#[allow(clippy::too_many_arguments)]
fn msm(
    number: i64,
    kind: u8,
    epoch_field: i64,
    more: bool,
    sats: &[(u8, i64, i64, i64, i64)],
    sigs: &[u8],
    cells: &[Cell],
) -> Vec<u8> {
    let mut w = BitWriter::new();
    w.put(12, number)
        .put(12, 1)
        .put(30, epoch_field)
        .put(1, i64::from(more));
    w.put(3, 0)
        .put(7, 0)
        .put(2, 0)
        .put(2, 0)
        .put(1, 0)
        .put(3, 0);
    let mut sat_mask: u64 = 0;
    for s in sats {
        sat_mask |= 1 << (64 - u32::from(s.0));
    }
    w.put(64, sat_mask as i64);
    let mut sig_mask: u64 = 0;
    for &s in sigs {
        sig_mask |= 1 << (32 - u32::from(s));
    }
    w.put(32, sig_mask as i64);
    for _ in 0..sats.len() * sigs.len() {
        w.put(1, 1);
    }
    let ext = matches!(kind, 5 | 7);
    for s in sats {
        w.put(8, s.1);
    }
    if ext {
        for s in sats {
            w.put(4, s.3);
        }
    }
    for s in sats {
        w.put(10, s.2);
    }
    if ext {
        for s in sats {
            w.put(14, s.4);
        }
    }
    let (pr, cp, lk, cn) = if kind <= 5 {
        (15, 22, 4, 6)
    } else {
        (20, 24, 10, 10)
    };
    for c in cells {
        w.put(pr, c.fine_pr);
    }
    for c in cells {
        w.put(cp, c.fine_cp);
    }
    for c in cells {
        w.put(lk, c.lock);
    }
    for c in cells {
        w.put(1, c.half);
    }
    for c in cells {
        w.put(cn, c.cnr);
    }
    if ext {
        for c in cells {
            w.put(15, c.fine_rate);
        }
    }
    w.frame()
}

fn decode_all(stream: &[u8], date: Option<Epoch>) -> (Vec<Event>, Decoder) {
    let mut frames = rtcm::FrameReader::new(stream);
    let mut options = DecoderOptions::default();
    options.date = date;
    let mut d = Decoder::new(options);
    while let Ok(Some((f, _))) = frames.next_frame() {
        d.decode(&f.payload);
    }
    d.finish();
    let mut events = Vec::new();
    while let Some(e) = d.next_event() {
        events.push(e);
    }
    (events, d)
}

fn epochs(events: &[Event]) -> Vec<&ObsRecord> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Epoch(r) => Some(r),
            _ => None,
        })
        .collect()
}

fn gps(week: i64, tow_ms: i64) -> Epoch {
    Epoch::from_gps_week_ns(week, tow_ms * 1_000_000, TimeSystem::Gpst)
}

#[test]
fn msm5_gps_cell_values() {
    // G05: 70 ms + 300/1024 ms; signal 2 (1C) and 15 (2S).
    let sats = [(5u8, 70, 300, 0, -512)];
    let cells = [
        Cell {
            fine_pr: 1000,
            fine_cp: -2000,
            lock: 9,
            half: 1,
            cnr: 45,
            fine_rate: 1234,
        },
        Cell {
            fine_pr: -16384,
            fine_cp: 500,
            lock: 0,
            half: 0,
            cnr: 0,
            fine_rate: -16384,
        },
    ];
    let tow_ms = 345_600_000;
    let bytes = msm(1075, 5, tow_ms, false, &sats, &[2, 15], &cells);
    let (events, d) = decode_all(&bytes, Some(gps(2000, 300_000_000)));
    let e = epochs(&events);
    assert_eq!(e.len(), 1, "{:?}", d.report());
    let r = e[0];
    assert_eq!(r.time, Some(gps(2000, tow_ms)));
    assert!(r.complete);
    let rough_m = (70.0 + 300.0 / 1024.0) * RANGE_MS_M;
    let l1 = &r.signals[0];
    assert_eq!(l1.sat, Sat::new(Constellation::Gps, 5));
    assert_eq!((l1.band, l1.attribute), (1, b'C'));
    let pr = rough_m + 1000.0 * 2f64.powi(-24) * RANGE_MS_M;
    assert!((l1.pseudorange_m.expect("pr") - pr).abs() < TOLERANCE);
    let wl = 299_792_458.0 / 1_575.42e6;
    let cp = (rough_m - 2000.0 * 2f64.powi(-29) * RANGE_MS_M) / wl;
    assert!((l1.phase_cycles.expect("cp") - cp).abs() < TOLERANCE);
    let dop = -(-512.0 + 1234.0 * 1e-4) / wl;
    assert!((l1.doppler_hz.expect("doppler") - dop).abs() < TOLERANCE);
    assert_eq!(l1.cnr_dbhz, Some(45.0));
    assert_eq!(l1.lli, 1 | 2, "first sight and half-cycle ambiguity");
    let l2 = &r.signals[1];
    assert_eq!((l2.band, l2.attribute), (2, b'S'));
    assert_eq!(l2.pseudorange_m, None, "invalid fine pseudorange");
    assert_eq!(l2.doppler_hz, None, "invalid fine rate");
    assert_eq!(l2.cnr_dbhz, None);
    assert!(l2.phase_cycles.is_some());
}

#[test]
fn msm7_glonass_channel_from_extended_info_and_msm4_without_it() {
    // R07 on channel -3 (extended info 4); signal 2 (1C).
    let cell = || Cell {
        fine_pr: 0,
        fine_cp: 0,
        lock: 100,
        half: 0,
        cnr: 800,
        fine_rate: 0,
    };
    // GLONASS epoch field: day 1, 3 h 00 min 00 s of GLONASS time (= 00:00 UTC).
    let tod_ms = 3 * 3_600_000;
    let field = (1 << 27) | tod_ms;
    let mut stream = msm(1084, 4, field, false, &[(7, 70, 0, 0, 0)], &[2], &[cell()]);
    stream.extend(msm(
        1087,
        7,
        field + 1000,
        false,
        &[(7, 70, 0, 4, 0)],
        &[2],
        &[cell()],
    ));
    stream.extend(msm(
        1084,
        4,
        field + 2000,
        false,
        &[(7, 70, 0, 0, 0)],
        &[2],
        &[cell()],
    ));
    // A UTC date: 2018-07-15T00:00:00 UTC is GPST 00:00:18.
    let date = Epoch::parse_iso8601("2018-07-15T00:00:30", TimeSystem::Gpst);
    let (events, _) = decode_all(&stream, date);
    let e = epochs(&events);
    assert_eq!(e.len(), 3);
    let expect = Epoch::parse_iso8601("2018-07-15T00:00:18", TimeSystem::Gpst);
    assert_eq!(e[0].time, expect);
    assert_eq!(e[0].signals[0].phase_cycles, None, "channel not yet known");
    let wl = 299_792_458.0 / (1_602.0e6 - 3.0 * 562.5e3);
    let want = 70.0 * RANGE_MS_M / wl;
    for r in &e[1..] {
        let cp = r.signals[0].phase_cycles.expect("channel known from MSM7");
        assert!((cp - want).abs() < TOLERANCE);
    }
    assert_eq!(e[1].signals[0].cnr_dbhz, Some(50.0), "MSM7: 2^-4 dB-Hz");
}

#[test]
fn epochs_assemble_across_messages_and_weeks() {
    let cell = || Cell {
        fine_pr: 0,
        fine_cp: 0,
        lock: 5,
        half: 0,
        cnr: 40,
        fine_rate: 0,
    };
    let last_ms = 604_799_000;
    let mut s = Vec::new();
    // Epoch 1 (end of week 2009): GPS then Galileo (last).
    s.extend(msm(
        1074,
        4,
        last_ms,
        true,
        &[(1, 70, 0, 0, 0)],
        &[2],
        &[cell()],
    ));
    s.extend(msm(
        1094,
        4,
        last_ms,
        false,
        &[(2, 75, 0, 0, 0)],
        &[2],
        &[cell()],
    ));
    // Epoch 2 (start of week 2010): BeiDou (BDT = GPST - 14 s) then GPS (last).
    s.extend(msm(
        1124,
        4,
        604_800_000 - 14_000,
        true,
        &[(8, 72, 0, 0, 0)],
        &[2],
        &[cell()],
    ));
    s.extend(msm(1074, 4, 0, false, &[(1, 70, 0, 0, 0)], &[2], &[cell()]));
    let (events, d) = decode_all(&s, Some(gps(2009, 600_000_000)));
    let e = epochs(&events);
    let times: Vec<_> = e.iter().map(|r| r.time).collect();
    assert_eq!(
        times,
        vec![Some(gps(2009, last_ms)), Some(gps(2010, 0))],
        "{:?}",
        d.report()
    );
    assert_eq!(e[0].messages, 2);
    assert_eq!(e[1].messages, 2);
    let sats: Vec<String> = e[1].signals.iter().map(|s| s.sat.to_string()).collect();
    assert_eq!(sats, vec!["C08", "G01"]);
    assert_eq!(d.report().incomplete_epochs, 0);
}

#[test]
fn a_lost_last_message_closes_the_epoch_as_incomplete() {
    let cell = || Cell {
        fine_pr: 0,
        fine_cp: 0,
        lock: 5,
        half: 0,
        cnr: 40,
        fine_rate: 0,
    };
    let mut s = msm(1074, 4, 1000, true, &[(1, 70, 0, 0, 0)], &[2], &[cell()]);
    s.extend(msm(
        1074,
        4,
        2000,
        false,
        &[(1, 70, 0, 0, 0)],
        &[2],
        &[cell()],
    ));
    let (events, d) = decode_all(&s, Some(gps(2000, 0)));
    let e = epochs(&events);
    assert_eq!(e.len(), 2);
    assert!(!e[0].complete && e[1].complete);
    assert_eq!(d.report().incomplete_epochs, 1);
}

#[test]
fn pre_standard_beidou_time_tags_are_reported_not_shifted() {
    let cell = || Cell {
        fine_pr: 0,
        fine_cp: 0,
        lock: 5,
        half: 0,
        cnr: 40,
        fine_rate: 0,
    };
    // BeiDou tagged with the GPS time of week (not BDT).
    let mut s = Vec::new();
    for k in 0..3 {
        let t = 100_000 + 1000 * k;
        s.extend(msm(1074, 4, t, true, &[(1, 70, 0, 0, 0)], &[2], &[cell()]));
        s.extend(msm(1124, 4, t, false, &[(8, 72, 0, 0, 0)], &[2], &[cell()]));
    }
    let (events, d) = decode_all(&s, Some(gps(2000, 0)));
    let e = epochs(&events);
    assert_eq!(e.len(), 3);
    assert!(e.iter().all(|r| r.complete));
    assert!(e
        .iter()
        .all(|r| r.signals.iter().all(|s| s.sat.system == Constellation::Gps)));
    assert_eq!(d.report().beidou_gpst_tagged, 3);
}

#[test]
fn gps_1019_fields_and_scales() {
    // IS-GPS-200 values written with the DF widths of 1019.
    let mut w = BitWriter::new();
    w.put(12, 1019)
        .put(6, 12)
        .put(10, 2010 % 1024)
        .put(4, 2)
        .put(2, 1);
    w.put(14, -100); // IDOT
    w.put(8, 77).put(16, 7200 / 16); // IODE, toc
    w.put(8, 0).put(16, -3).put(22, 123_456); // af2, af1, af0
    w.put(10, 333); // IODC
    w.put(16, 640).put(16, 9000).put(32, 1_000_000_000); // crs, Δn, M0
    w.put(16, -50).put(32, 85_899_346).put(16, 60); // cuc, e, cus
    w.put(32, 2_702_000_000).put(16, 7200 / 16); // √A, toe
    w.put(16, 7).put(32, -1_500_000_000).put(16, -9); // cic, Ω0, cis
    w.put(32, 650_000_000)
        .put(16, 6400)
        .put(32, 12_345)
        .put(24, -20_000); // i0, crc, ω, Ω̇
    w.put(8, -11).put(6, 0).put(1, 0).put(1, 0); // tgd, health, L2P, fit
    let (events, d) = decode_all(&w.frame(), Some(gps(2010, 0)));
    let Some(Event::Ephemeris(obs::nav::Ephemeris::Kepler(k))) = events.first() else {
        panic!("{events:?} {:?}", d.report());
    };
    let sc = 3.141_592_653_589_8;
    assert_eq!(k.sat, Sat::new(Constellation::Gps, 12));
    assert_eq!(k.week, 2010);
    assert_eq!(k.toc, gps(2010, 7_200_000));
    assert_eq!(k.toe, gps(2010, 7_200_000));
    assert_eq!(k.iode, 77);
    assert_eq!(k.iodc, Some(333));
    assert_eq!(k.accuracy_m, Some(4.85));
    assert_eq!(k.af0_s, 123_456.0 * 2f64.powi(-31));
    assert_eq!(k.af1_s_per_s, -3.0 * 2f64.powi(-43));
    assert_eq!(k.crs_m, 640.0 / 32.0);
    assert_eq!(k.m0_rad, 1e9 * 2f64.powi(-31) * sc);
    assert_eq!(k.e, 85_899_346.0 * 2f64.powi(-33));
    assert_eq!(k.sqrt_a_sqrt_m, 2_702_000_000.0 * 2f64.powi(-19));
    assert_eq!(k.omega0_rad, -1.5e9 * 2f64.powi(-31) * sc);
    assert_eq!(k.omega_dot_rad_per_s, -20_000.0 * 2f64.powi(-43) * sc);
    assert_eq!(k.idot_rad_per_s, -100.0 * 2f64.powi(-43) * sc);
    assert_eq!(k.tgd_s, -11.0 * 2f64.powi(-31));
    assert_eq!(k.fit_interval_s, 4.0 * 3600.0);
    // Without a date the 10-bit week cannot be resolved: counted, not guessed.
    let (events, d) = decode_all(&w.frame(), None);
    assert!(events.is_empty());
    assert_eq!(d.report().undated, 1);
}

#[test]
fn truncated_and_damaged_messages_are_counted() {
    let cell = || Cell {
        fine_pr: 0,
        fine_cp: 0,
        lock: 5,
        half: 0,
        cnr: 40,
        fine_rate: 0,
    };
    let whole = msm(
        1077,
        7,
        1000,
        false,
        &[(1, 70, 0, 0, 0), (3, 71, 0, 0, 0)],
        &[2, 3],
        &[cell(), cell(), cell(), cell()],
    );
    let payload = &whole[3..whole.len() - 3];
    let mut stream = Vec::new();
    for cut in [5, 20, payload.len() - 1] {
        let mut w = BitWriter::new();
        for &b in &payload[..cut] {
            w.put(8, i64::from(b));
        }
        stream.extend(w.frame());
    }
    let (events, d) = decode_all(&stream, Some(gps(2000, 0)));
    assert!(epochs(&events).is_empty());
    assert_eq!(d.report().failed.get(&1077), Some(&3));
}
