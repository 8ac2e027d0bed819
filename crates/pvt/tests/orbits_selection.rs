//! Ephemeris selection, time systems, week rollover and group delays, on records taken from the
//! 2023-01-01 IGS merged file (values unmodified unless the test says so).

use obs::nav::{Ephemeris, KeplerEphemeris, NavMessage};
use obs::time::NS_PER_S;
use obs::{Epoch, Sat, TimeSystem};
use pvt::{
    distance_m, ephemeris_state, group_delay_s, kepler_state, Band, EphemerisStore, Selection,
    Signals,
};

const NAV: &str = "     3.05           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE
                                                            END OF HEADER
G05 2023 01 01 00 00 00-1.102401874960e-04-1.477928890380e-12 0.000000000000e+00
     7.800000000000e+01-1.765625000000e+01 4.385896975930e-09 2.380218446040e+00
    -9.685754776000e-07 5.815390497450e-03 8.678063750270e-06 5.153587350850e+03
     0.000000000000e+00 6.891787052150e-08-3.965148021470e-01-1.136213541030e-07
     9.642199034240e-01 2.149062500000e+02 1.138172278200e+00-7.865327622470e-09
     3.285851154600e-10 1.000000000000e+00 2.243000000000e+03 0.000000000000e+00
     2.000000000000e+00 0.000000000000e+00-1.117587089540e-08 7.800000000000e+01
     0.999900000000e+09 4.000000000000e+00
G05 2023 01 01 02 00 00-1.102508977056e-04-1.477928890381e-12 0.000000000000e+00
     8.100000000000e+01-1.921875000000e+01 4.390540026472e-09-2.852679461161e+00
    -1.002103090286e-06 5.815386539325e-03 8.858740329742e-06 5.153587215424e+03
     7.200000000000e+03 1.173466444016e-07-3.965713702637e-01-4.842877388000e-08
     9.642223055350e-01 2.105312500000e+02 1.138118088787e+00-7.855327205909e-09
     3.478716331070e-10 1.000000000000e+00 2.243000000000e+03 0.000000000000e+00
     2.000000000000e+00 0.000000000000e+00-1.117587089539e-08 8.100000000000e+01
     1.800000000000e+01 4.000000000000e+00
C01 2023 01 01 00 00 00 9.237574413420e-04-3.637090628670e-12 0.000000000000e+00
     1.000000000000e+00 3.817968750000e+02-3.762656729760e-09 4.538029886590e-01
     1.247832551600e-05 6.316911894830e-04-5.510635674000e-06 6.493338190080e+03
     0.000000000000e+00-5.448237061500e-08-3.015315086420e+00 2.421438694000e-08
     6.570690847650e-02 1.617343750000e+02-1.199303693870e+00 4.905561479180e-09
    -3.578720496640e-10 0.000000000000e+00 8.870000000000e+02 0.000000000000e+00
     2.000000000000e+00 0.000000000000e+00-4.699999944790e-09-1.000000000000e-08
     0.999900000000e+09 0.000000000000e+00
C01 2023 01 01 01 00 00 9.237445192410e-04-3.623767952380e-12 0.000000000000e+00
     1.000000000000e+00 2.379375000000e+02-5.314149927100e-09 7.205797055510e-01
     7.587485015390e-06 6.292597390710e-04-1.186830922960e-05 6.493329454420e+03
     3.600000000000e+03-1.131556928160e-07-2.680109087540e+00-1.117587089540e-08
     6.945233863730e-02 3.573906250000e+02-1.538522139110e+00 6.520271595480e-09
    -1.967939115420e-10 0.000000000000e+00 8.870000000000e+02 0.000000000000e+00
     2.000000000000e+00 0.000000000000e+00-4.699999944790e-09-1.000000000000e-08
     3.600000000000e+03 0.000000000000e+00
";

/// A Galileo pair from the same file (E11 at 00:00, F/NAV 258 and I/NAV 517), unmodified.
const GAL: &str = "     3.05           N: GNSS NAV DATA    E: GALILEO          RINEX VERSION / TYPE
                                                            END OF HEADER
E11 2023 01 01 00 00 00 2.590991207398e-04 1.709707930786e-10-3.469446951954e-18
     0.000000000000e+00-1.019687500000e+02 2.511533186867e-09 4.875013578169e-01
    -4.673376679420e-06 2.315718447790e-04 8.407980203629e-06 5.440612966537e+03
     0.000000000000e+00 5.960464477539e-08-1.471976149098e+00-1.303851604462e-08
     9.955551551769e-01 1.722500000000e+02 2.450753585438e-01-5.463441859998e-09
    -1.910793877949e-10 2.580000000000e+02 2.243000000000e+03 0.000000000000e+00
     3.120000000000e+00 0.000000000000e+00-1.350417733192e-08 0.000000000000e+00
     7.000000000000e+02
E11 2023 01 01 00 00 00 2.590970252641e-04 1.709707930786e-10-3.469446951954e-18
     0.000000000000e+00-1.019687500000e+02 2.511533186867e-09 4.875013578169e-01
    -4.673376679420e-06 2.315718447790e-04 8.407980203629e-06 5.440612966537e+03
     0.000000000000e+00 5.960464477539e-08-1.471976149098e+00-1.303851604462e-08
     9.955551551769e-01 1.722500000000e+02 2.450753585438e-01-5.463441859998e-09
    -1.910793877949e-10 5.170000000000e+02 2.243000000000e+03 0.000000000000e+00
     3.120000000000e+00 0.000000000000e+00-1.350417733192e-08-1.443549990654e-08
     6.550000000000e+02
";

fn store(text: &str) -> EphemerisStore {
    let nav = obs::nav::read(text.as_bytes()).expect("records are valid");
    assert!(nav.skipped.is_empty(), "{:?}", nav.skipped);
    let mut s = EphemerisStore::new();
    s.extend(&nav.ephemerides);
    s
}

fn gpst(iso: &str) -> Epoch {
    Epoch::parse_iso8601(iso, TimeSystem::Gpst).expect("valid time")
}

fn sat(id: &str) -> Sat {
    Sat::parse(id).expect("valid id")
}

fn kepler(e: &Ephemeris) -> &KeplerEphemeris {
    match e {
        Ephemeris::Kepler(k) => k,
        Ephemeris::Glonass(_) => panic!("Keplerian expected"),
    }
}

#[test]
fn nearest_toe_within_fit_interval_and_transmitted() {
    let s = store(NAV);
    let g05 = sat("G05");
    let sel = Selection::default();
    // 00:50: toe 00:00 is nearest (toe 02:00 was already transmitted at 00:00:18).
    let e = s
        .select(g05, gpst("2023-01-01T00:50:00"), sel)
        .expect("usable");
    assert_eq!(kepler(e).iode, 78);
    // 01:10: toe 02:00 is nearer.
    let e = s
        .select(g05, gpst("2023-01-01T01:10:00"), sel)
        .expect("usable");
    assert_eq!(kepler(e).iode, 81);
    // 00:00:10: toe 02:00 is not yet transmitted (00:00:18) - toe 00:00 anyway nearest; and
    // 04:00 is the end of the second fit interval (±2 h); 04:00:01 is outside.
    assert!(s.select(g05, gpst("2023-01-01T04:00:00"), sel).is_ok());
    assert!(s.select(g05, gpst("2023-01-01T04:00:01"), sel).is_err());
    assert!(s.select(g05, gpst("2022-12-31T21:59:59"), sel).is_err());
}

#[test]
fn transmission_time_keeps_future_messages_out() {
    let s = store(NAV);
    let c01 = sat("C01");
    let sel = Selection::default();
    // BeiDou toe 01:00 BDT was transmitted at 01:00 BDT = 01:00:14 GPST. At 00:59 GPST the
    // 00:00 ephemeris is used although 01:00 is nearer.
    let e = s
        .select(c01, gpst("2023-01-01T00:59:00"), sel)
        .expect("usable");
    assert_eq!(e.reference_time().week_ns().1, 0);
    // At 01:00:13 GPST (= 00:59:59 BDT) still the old one; at 01:00:14 GPST the new one.
    let e = s
        .select(c01, gpst("2023-01-01T01:00:13"), sel)
        .expect("usable");
    assert_eq!(e.reference_time().week_ns().1, 0);
    let e = s
        .select(c01, gpst("2023-01-01T01:00:14"), sel)
        .expect("usable");
    assert_eq!(e.reference_time().week_ns().1, 3600 * NS_PER_S);
}

#[test]
fn beidou_time_is_gpst_minus_14_s() {
    let s = store(NAV);
    let c01 = sat("C01");
    let e = s
        .select(c01, gpst("2023-01-01T00:30:00"), Selection::default())
        .expect("usable");
    let t_gps = gpst("2023-01-01T00:30:00");
    let t_bdt = Epoch::parse_iso8601("2023-01-01T00:29:46", TimeSystem::Bdt).expect("time");
    let a = ephemeris_state(e, t_gps);
    let b = ephemeris_state(e, t_bdt);
    assert_eq!(a.pos_ecef_m, b.pos_ecef_m);
    // Evaluating at 00:30 BDT instead (14 s later) moves the satellite by |v| × 14 s.
    let wrong = Epoch::parse_iso8601("2023-01-01T00:30:00", TimeSystem::Bdt).expect("time");
    let c = ephemeris_state(e, wrong);
    let moved = distance_m(a.pos_ecef_m, c.pos_ecef_m);
    let speed = distance_m(a.vel_ecef_m_per_s, [0.0; 3]);
    assert!(
        (moved - 14.0 * speed).abs() < 0.01 * moved,
        "{moved} vs {speed}"
    );
}

#[test]
fn beidou_geo_is_geostationary() {
    // C01 (GEO, inclination ~3.8°, near 144.5° E) over its validity: radius ~42 164 km,
    // longitude constant to 0.5°, latitude within the inclination, Earth-fixed speed ≤ 2π r sin i / day
    // (≈ 200 m/s). Without the -5° GEO rotation the speed would be ~ km/s.
    let s = store(NAV);
    let e = &s.ephemerides(sat("C01"))[0];
    let mut lon_deg = Vec::new();
    for minutes in (-60..=60).step_by(10) {
        let t = gpst("2023-01-01T00:00:14").add_ns(minutes * 60 * NS_PER_S);
        let st = ephemeris_state(e, t);
        let p = st.pos_ecef_m;
        let r = distance_m(p, [0.0; 3]);
        assert!((r - 42_164e3).abs() < 50e3, "{r}");
        let g = pvt::geodesy::ecef_to_geodetic(p);
        lon_deg.push(g.lon_rad.to_degrees());
        assert!(
            g.lat_rad.to_degrees().abs() < 4.5,
            "{}",
            g.lat_rad.to_degrees()
        );
        let speed = distance_m(st.vel_ecef_m_per_s, [0.0; 3]);
        assert!(speed < 300.0, "{speed}");
    }
    let (lo, hi) = lon_deg
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(hi - lo < 0.5 && lo > 100.0 && hi < 180.0, "{lon_deg:?}");
    // Velocity (from the rotated frame) matches a finite difference of positions.
    let t = gpst("2023-01-01T00:30:00");
    let v = ephemeris_state(e, t).vel_ecef_m_per_s;
    let a = ephemeris_state(e, t.add_ns(-NS_PER_S / 2)).pos_ecef_m;
    let b = ephemeris_state(e, t.add_ns(NS_PER_S / 2)).pos_ecef_m;
    for k in 0..3 {
        assert!(
            (v[k] - (b[k] - a[k])).abs() < 1e-3,
            "{k}: {} vs {}",
            v[k],
            b[k] - a[k]
        );
    }
}

#[test]
fn kepler_velocity_matches_finite_difference() {
    let s = store(NAV);
    let e = &s.ephemerides(sat("G05"))[1];
    let t = gpst("2023-01-01T02:40:00");
    let st = ephemeris_state(e, t);
    let a = ephemeris_state(e, t.add_ns(-NS_PER_S / 2));
    let b = ephemeris_state(e, t.add_ns(NS_PER_S / 2));
    for k in 0..3 {
        let fd = b.pos_ecef_m[k] - a.pos_ecef_m[k];
        assert!((st.vel_ecef_m_per_s[k] - fd).abs() < 1e-3, "{k}");
    }
    assert!((st.clock_drift_s_per_s - (b.clock_s - a.clock_s)).abs() < 1e-15);
    // Relativistic term: F e √A sin E, |.| ≤ 4.44e-10 × 0.0058 × 5153.6 = 13 ns.
    assert!(st.relativistic_s.abs() < 13.3e-9 && st.relativistic_s != 0.0);
    // -2 r·v/c² gives the same term on a Kepler orbit (to the J2/harmonic perturbations, <0.1 ns).
    let alt = pvt::relativistic_from_state_s(st.pos_ecef_m, st.vel_ecef_m_per_s);
    assert!(
        (alt - st.relativistic_s).abs() < 0.1e-9,
        "{alt} vs {}",
        st.relativistic_s
    );
}

#[test]
fn week_rollover_is_seamless() {
    // Move the G05 toe-02:00 ephemeris to the last hour of a week (Saturday 23:00, sow 601200)
    // and evaluate 30 min into the next week: tk = +1.5 h exactly, as if no week boundary existed.
    let s = store(NAV);
    let orig = kepler(&s.ephemerides(sat("G05"))[1]).clone();
    let shift_ns = (601_200 - 7_200) * NS_PER_S;
    let mut moved = orig.clone();
    moved.toe = orig.toe.add_ns(shift_ns);
    moved.toc = orig.toc.add_ns(shift_ns);
    moved.toe_sow_s = 601_200.0;
    // The node longitude is referred to the week start: keep the orbit in inertial space by
    // moving Ω0 with the shifted toe (Ω = Ω0 - Ω̇e toe is what matters at tk = 0).
    moved.omega0_rad =
        orig.omega0_rad + pvt::constants::OMEGA_E_GPS_RAD_PER_S * (601_200.0 - 7_200.0);
    let t_orig = orig.toe.add_ns(5400 * NS_PER_S);
    let t_moved = moved.toe.add_ns(5400 * NS_PER_S);
    assert_ne!(
        t_moved.week_ns().0,
        moved.toe.week_ns().0,
        "crosses the week"
    );
    let a = kepler_state(&orig, t_orig);
    let b = kepler_state(&moved, t_moved);
    assert!(distance_m(a.pos_ecef_m, b.pos_ecef_m) < 1e-6);
    assert!((a.clock_s - b.clock_s).abs() < 1e-18);
}

#[test]
fn galileo_message_follows_signals() {
    let s = store(GAL);
    let e11 = sat("E11");
    let t = gpst("2023-01-01T00:20:00");
    let pick = |signals: Option<Signals>| {
        s.select(
            e11,
            t,
            Selection {
                signals,
                allow_unhealthy: false,
            },
        )
        .expect("usable")
        .message()
    };
    assert_eq!(
        pick(Some(Signals::pair(Band::E1, Band::E5a))),
        NavMessage::GalFnav
    );
    assert_eq!(pick(Some(Signals::single(Band::E5a))), NavMessage::GalFnav);
    assert_eq!(
        pick(Some(Signals::pair(Band::E1, Band::E5b))),
        NavMessage::GalInav
    );
    assert_eq!(pick(Some(Signals::single(Band::E1))), NavMessage::GalInav);
    assert_eq!(pick(None), NavMessage::GalInav);
    // Transmission: F/NAV at 00:11:40, I/NAV at 00:10:55. At 00:11:00 only I/NAV is out.
    let early = gpst("2023-01-01T00:11:00");
    let fnav = Selection {
        signals: Some(Signals::pair(Band::E1, Band::E5a)),
        allow_unhealthy: false,
    };
    // Post-processing (transmitted-first): the F/NAV record, though not yet transmitted, is
    // within its validity and of the matching message.
    let pick_at = |s: &EphemerisStore| s.select(e11, early, fnav).expect("usable").message();
    assert_eq!(pick_at(&s), NavMessage::GalFnav);
    // Real time: F/NAV is not out yet, so E1/E5a falls back to I/NAV (issue 16), whose
    // BGD(E1,E5a) and BGD(E1,E5b) refer its clock to E1/E5a exactly.
    let mut real_time = s.clone();
    real_time.set_rule(pvt::EphemerisRule::Transmitted);
    assert_eq!(pick_at(&real_time), NavMessage::GalInav);
    // Before any transmission, nothing under the real-time rule; the reason says so.
    let before = gpst("2023-01-01T00:10:00");
    assert!(real_time.select(e11, before, fnav).is_err());
    assert_eq!(
        real_time.why_missing(e11, before),
        pvt::MissingReason::NotYetTransmitted
    );
}

#[test]
fn issue_16_galileo_e1_e5a_from_inav_equals_fnav_clock() {
    // The same satellite and time: E1/E5a from the F/NAV record (exact, its own pair) and from
    // the I/NAV record through BGD(E1,E5a) - BGD(E1,E5b). The two messages' clocks are separate
    // estimates, so they agree to the clock difference between the two uploads (< 1 ns here),
    // and the group-delay term of I/NAV is exactly BGD_a - BGD_b.
    let s = store(GAL);
    let e11 = sat("E11");
    let t = gpst("2023-01-01T00:20:00");
    let list = s.ephemerides(e11);
    let inav = list
        .iter()
        .find(|e| e.message() == NavMessage::GalInav)
        .expect("I/NAV");
    let k = kepler(inav);
    let pair = Signals::pair(Band::E1, Band::E5a);
    let d = group_delay_s(k, pair).expect("I/NAV carries both BGDs");
    let bgd_b = k.tgd2_s.expect("I/NAV BGD(E1,E5b)");
    assert!(
        (d - (k.tgd_s - bgd_b)).abs() < 1e-20,
        "{d} vs {}",
        k.tgd_s - bgd_b
    );
    assert_eq!(pvt::group_delay_sigma_s(k, pair), 0.0);
    let fnav = list
        .iter()
        .find(|e| e.message() == NavMessage::GalFnav)
        .expect("F/NAV");
    let clock = |e: &obs::nav::Ephemeris| {
        pvt::ephemeris_state(e, t).clock_s + group_delay_s(kepler(e), pair).expect("delay")
    };
    let diff_m = (clock(inav) - clock(fnav)).abs() * 299_792_458.0;
    assert!(
        diff_m < 0.5,
        "I/NAV and F/NAV E1/E5a clocks differ by {diff_m} m"
    );
    // E1/E5b from F/NAV is the documented approximation, with its σ.
    let e5b = Signals::pair(Band::E1, Band::E5b);
    assert!(pvt::group_delay_sigma_s(kepler(fnav), e5b) > 0.0);
}

#[test]
fn group_delays_per_signal() {
    const EPS_S: f64 = 1e-20;
    let s = store(NAV);
    let g05 = kepler(&s.ephemerides(sat("G05"))[0]).clone();
    let tgd = g05.tgd_s;
    let gamma = (1575.42f64 / 1227.60).powi(2);
    let gd = |k: &KeplerEphemeris, sig| group_delay_s(k, sig).expect("supported");
    assert!((gd(&g05, Signals::single(Band::L1)) + tgd).abs() < EPS_S);
    assert!((gd(&g05, Signals::single(Band::L2)) + gamma * tgd).abs() < EPS_S);
    assert!(gd(&g05, Signals::pair(Band::L1, Band::L2)).abs() < EPS_S);
    assert!(group_delay_s(&g05, Signals::single(Band::E5b)).is_err());
    let c01 = kepler(&s.ephemerides(sat("C01"))[0]).clone();
    assert!((gd(&c01, Signals::single(Band::B1I)) + c01.tgd_s).abs() < EPS_S);
    assert!((gd(&c01, Signals::single(Band::B2I)) - 1.0e-8).abs() < EPS_S);
    assert_eq!(gd(&c01, Signals::single(Band::B3I)), 0.0);
    let g = (1561.098f64 / 1268.52).powi(2);
    let want = g * (-c01.tgd_s) / (g - 1.0);
    assert!((gd(&c01, Signals::pair(Band::B1I, Band::B3I)) - want).abs() < EPS_S);
    // Galileo: E1 from I/NAV uses BGD(E1,E5b), from F/NAV BGD(E1,E5a); each pair is 0.
    let gal = store(GAL);
    let list = gal.ephemerides(sat("E11"));
    let fnav = kepler(
        list.iter()
            .find(|e| e.message() == NavMessage::GalFnav)
            .expect("F/NAV"),
    );
    let inav = kepler(
        list.iter()
            .find(|e| e.message() == NavMessage::GalInav)
            .expect("I/NAV"),
    );
    assert!((gd(inav, Signals::single(Band::E1)) - 1.443549990654e-8).abs() < EPS_S);
    assert!((gd(fnav, Signals::single(Band::E1)) - 1.350417733192e-8).abs() < EPS_S);
    assert!(gd(fnav, Signals::pair(Band::E1, Band::E5a)).abs() < EPS_S);
    assert!(gd(inav, Signals::pair(Band::E1, Band::E5b)).abs() < EPS_S);
    // The state applies it.
    let t = gpst("2023-01-01T00:30:00");
    let e1 = gal
        .state(
            sat("E11"),
            t,
            Selection {
                signals: Some(Signals::single(Band::E1)),
                allow_unhealthy: false,
            },
        )
        .expect("usable");
    assert!((e1.group_delay_s - 1.443549990654e-8).abs() < EPS_S);
}

#[test]
fn glonass_reference_time_is_utc() {
    // R05 from the 2023-01-01 file: tb = 00:15:00 UTC = 00:15:18 GPST = 03:15:00 GLONASST.
    let text = "     3.05           N: GNSS NAV DATA    R: GLONASS          RINEX VERSION / TYPE
                                                            END OF HEADER
R05 2023 01 01 00 15 00 1.054750755429e-04 9.094947017729e-13 0.000000000000e+00
    -1.880853417969e+04-2.272194862366e+00 0.000000000000e+00 0.000000000000e+00
     3.961640136719e+03-3.519315719604e-01 9.313225746155e-10 1.000000000000e+00
     1.676125048828e+04-2.470417022705e+00-2.793967723846e-09 0.000000000000e+00
                         .999999999999e+09 1.500000000000e+01
";
    let s = store(text);
    let r05 = sat("R05");
    let at_tb = gpst("2023-01-01T00:15:18");
    let st = s.state(r05, at_tb, Selection::default()).expect("usable");
    let broadcast_m = [-1.880853417969e7, 3.961640136719e6, 1.676125048828e7];
    assert!(distance_m(st.pos_ecef_m, broadcast_m) < 1e-6);
    assert_eq!(st.clock_s, 1.054750755429e-04);
    let glot = Epoch::parse_iso8601("2023-01-01T03:15:00", TimeSystem::Glonasst).expect("time");
    assert_eq!(
        s.state(r05, glot, Selection::default()).expect("usable"),
        st
    );
    // 30 min validity either side of tb, then no ephemeris.
    assert!(s
        .select(r05, at_tb.add_ns(1800 * NS_PER_S), Selection::default())
        .is_ok());
    assert!(s
        .select(r05, at_tb.add_ns(1801 * NS_PER_S), Selection::default())
        .is_err());
    // 15 min of integration moves the satellite by |v| × 900 s to within the curvature (~ 1 %).
    let later = s
        .state(r05, at_tb.add_ns(900 * NS_PER_S), Selection::default())
        .expect("usable");
    let speed = distance_m(st.vel_ecef_m_per_s, [0.0; 3]);
    let moved = distance_m(st.pos_ecef_m, later.pos_ecef_m);
    assert!(
        (moved / (900.0 * speed) - 1.0).abs() < 0.02,
        "{moved} vs {speed}"
    );
}

#[test]
fn issue_16_why_missing_names_the_cause() {
    let s = store(GAL);
    let t = gpst("2023-01-01T00:20:00");
    assert_eq!(
        s.why_missing(sat("E30"), t),
        pvt::MissingReason::NoneInFiles
    );
    // Two days later: outside every fit interval, with how far the nearest reference time is.
    match s.why_missing(sat("E11"), gpst("2023-01-03T00:20:00")) {
        pvt::MissingReason::OutsideFit { nearest_s } => {
            assert!(
                (1.9 * 86_400.0..2.1 * 86_400.0).contains(&nearest_s),
                "{nearest_s}"
            )
        }
        other => panic!("{other:?}"),
    }
}
