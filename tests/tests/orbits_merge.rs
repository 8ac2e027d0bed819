//! Navigation for batches (issue 10): decoding only the constellations a run uses loses nothing
//! of those; a day split into two files and merged gives the store of the whole file; and the
//! store's windowed selection (binary search on reference time) picks what an exhaustive scan
//! over every ephemerides of the satellite picks, spelled out here from the documented rules.

use obs::nav::{Ephemeris, NavFile, NavMessage, ReadOptions};
use obs::time::{Calendar, NS_PER_S};
use obs::{Constellation, Epoch, Sat, TimeSystem};
use pvt::{is_healthy, max_age_s, EphemerisRule, EphemerisStore, Selection};

use e2e::data_dir;

const BRDC_2023: &str = "rinex/BRDC00IGS_R_20230010000_01D_MN.rnx.gz";

fn new_year(year: i32) -> Epoch {
    let cal = Calendar::midnight(year, 1, 1);
    Epoch::from_calendar(cal, TimeSystem::Gpst).expect("valid date")
}

fn read_with(name: &str, options: &ReadOptions) -> NavFile {
    let path = data_dir().join(name);
    let reader = obs::open_decompressed(&path).expect("file opens");
    obs::nav::read_with(reader, options).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn decoding_some_systems_keeps_all_of_theirs_and_counts_the_rest() {
    let wanted = [Constellation::Gps, Constellation::Galileo];
    for name in [
        BRDC_2023,
        "rinex/BRD400DLR_S_20230710000_01D_MN.rnx.gz",
        "rinex/cbw10010.21n.gz",
        "rinex/07590920.05n",
    ] {
        let all = read_with(name, &ReadOptions::all());
        let some = read_with(name, &ReadOptions::systems(&wanted));
        let expected: Vec<&Ephemeris> = all
            .ephemerides
            .iter()
            .filter(|e| wanted.contains(&e.sat().system))
            .collect();
        assert!(!expected.is_empty(), "{name}: has GPS or Galileo");
        let got: Vec<&Ephemeris> = some.ephemerides.iter().collect();
        assert_eq!(got, expected, "{name}: same GPS + Galileo ephemerides");
        assert_eq!(
            some.skipped.len(),
            all.skipped.len(),
            "{name}: no new skips"
        );
        assert_eq!(some.ionosphere, all.ionosphere, "{name}: ionosphere kept");
        let not_requested: usize = some
            .ignored
            .iter()
            .filter(|(k, _)| k.starts_with("not requested"))
            .map(|(_, n)| n)
            .sum();
        let others = all.ephemerides.len() - expected.len();
        // Every record of another system is counted (repeats too, which the full read drops
        // as duplicates), and none of the requested ones is.
        assert!(
            not_requested >= others,
            "{name}: {not_requested} < {others}"
        );
        if name == BRDC_2023 {
            assert!(
                some.ignored.contains_key("not requested S") && not_requested > 10_000,
                "{name}: the SBAS records are the bulk: {:?}",
                some.ignored
            );
        }
    }
}

/// The records of a RINEX 3 navigation text, split at `split_hour`: header + earlier records,
/// header + later records.
fn split_day(text: &str, split_hour: u32) -> (String, String) {
    let end = text.find("END OF HEADER").expect("header end");
    let body_start = text[end..]
        .find('\n')
        .map(|i| end + i + 1)
        .expect("newline");
    let (header, body) = text.split_at(body_start);
    let (mut early, mut late) = (header.to_string(), header.to_string());
    let mut to_late = false;
    for line in body.lines() {
        if line.starts_with(|c: char| c.is_ascii_uppercase()) {
            let hour: u32 = line
                .get(15..17)
                .and_then(|h| h.trim().parse().ok())
                .expect("hour");
            to_late = hour >= split_hour;
        }
        let out = if to_late { &mut late } else { &mut early };
        out.push_str(line);
        out.push('\n');
    }
    (early, late)
}

#[test]
fn a_day_in_two_files_merges_into_the_store_of_the_whole_file() {
    use std::io::Read;
    let mut text = String::new();
    obs::open_decompressed(&data_dir().join(BRDC_2023))
        .expect("opens")
        .read_to_string(&mut text)
        .expect("reads");
    let (early, late) = split_day(&text, 12);
    let options = ReadOptions::systems(&[Constellation::Gps, Constellation::Galileo]);
    let parts: Vec<NavFile> = [early, late]
        .iter()
        .map(|t| obs::nav::read_with(t.as_bytes(), &options).expect("part reads"))
        .collect();
    assert!(parts.iter().all(|p| p.ephemerides.len() > 1000));
    let whole = obs::nav::read_with(text.as_bytes(), &options).expect("whole reads");
    let mut merged = EphemerisStore::new();
    // Later file first, and the early one twice: order and repeats must not matter.
    for p in [&parts[1], &parts[0], &parts[0]] {
        merged.extend(p.ephemerides.iter());
    }
    let mut full = EphemerisStore::new();
    full.extend(whole.ephemerides.iter());
    let sats: Vec<Sat> = full.satellites().collect();
    assert_eq!(merged.satellites().collect::<Vec<_>>(), sats);
    let day = new_year(2023);
    let mut compared = 0;
    for sat in &sats {
        for minute in (0..24 * 60).step_by(7) {
            let t = day.add_ns(minute * 60 * NS_PER_S);
            let a = merged.state(*sat, t, Selection::default());
            let b = full.state(*sat, t, Selection::default());
            match (a, b) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(a.pos_ecef_m, b.pos_ecef_m, "{sat} at {}", t.iso8601());
                    assert_eq!(a.clock_s, b.clock_s, "{sat} at {}", t.iso8601());
                    compared += 1;
                }
                (Err(_), Err(_)) => {}
                (a, b) => panic!("{sat} at {}: merged {a:?}, whole {b:?}", t.iso8601()),
            }
        }
    }
    assert!(compared > 5000, "{compared} states compared");
}

/// The selection rules of `EphemerisStore::select` (issue 16: Galileo's other message ranks after
/// the one the signals need; transmission time by `rule`; implausible records never), applied to
/// every ephemeris of the satellite.
fn exhaustive(
    store: &EphemerisStore,
    rule: EphemerisRule,
    sat: Sat,
    t: Epoch,
    sel: Selection,
) -> Option<&Ephemeris> {
    let t_ns = t.gpst_ns();
    let preferred = match (sat.system, sel.signals) {
        (Constellation::Galileo, Some(s)) => Some(s.galileo_message()),
        (Constellation::Galileo, None) => Some(NavMessage::GalInav),
        _ => None,
    };
    let sent = |e: &Ephemeris| e.transmission().map_or(i64::MIN, |x| x.gpst_ns());
    let pick = |healthy_only: bool| {
        store
            .ephemerides(sat)
            .iter()
            .filter(|e| pvt::implausibility(e).is_none())
            .filter(|e| {
                let age_s = (t_ns - e.reference_time().gpst_ns()).abs() as f64 / 1e9;
                age_s <= max_age_s(e)
            })
            .filter(|e| rule != EphemerisRule::Transmitted || sent(e) <= t_ns)
            .filter(|e| !healthy_only || is_healthy(e))
            .min_by_key(|e| {
                let other = preferred.is_some_and(|m| e.message() != m);
                let future = rule == EphemerisRule::TransmittedFirst && sent(e) > t_ns;
                let age_ns = (t_ns - e.reference_time().gpst_ns()).unsigned_abs();
                (
                    2 * u8::from(other) + u8::from(future),
                    age_ns,
                    std::cmp::Reverse(sent(e)),
                )
            })
    };
    pick(true).or_else(|| {
        if sel.allow_unhealthy {
            pick(false)
        } else {
            None
        }
    })
}

#[test]
fn windowed_selection_equals_the_exhaustive_scan() {
    // Two days of different years in one store: the window must not reach across.
    let mut store = EphemerisStore::new();
    for name in [BRDC_2023, "rinex/BRDC00IGS_R_20240010000_01D_MN.rnx.gz"] {
        store.extend(read_with(name, &ReadOptions::all()).ephemerides.iter());
    }
    let mut checked = 0;
    for (y, sel, rule) in [
        (2023, false, EphemerisRule::TransmittedFirst),
        (2024, true, EphemerisRule::TransmittedFirst),
        (2023, true, EphemerisRule::Nearest),
        (2024, false, EphemerisRule::Transmitted),
    ] {
        store.set_rule(rule);
        let day = new_year(y);
        let selection = Selection {
            signals: None,
            allow_unhealthy: sel,
        };
        for sat in store.satellites().collect::<Vec<_>>() {
            // Every 5 min 17 s over the day and an hour either side.
            for k in -12..=(26 * 3600 / 317) {
                let t = day.add_ns(k * 317 * NS_PER_S);
                let got = store.select(sat, t, selection).ok();
                let want = exhaustive(&store, rule, sat, t, selection);
                assert_eq!(got, want, "{sat} at {}", t.iso8601());
                checked += usize::from(got.is_some());
            }
        }
    }
    assert!(checked > 100_000, "{checked} selections compared");
}
