//! A second receiver for the calibration: ZIMM 2021-01-01 (Trimble NetR9, 24 h at 30 s, RINEX
//! 2.11, GPS only) through `pvt::cmc` and `stochastic`.
//!
//! What holds here and is tested, through the check of `calibrate --check` and `validate`
//! (`smooth::RestartedCheck`): the RINEX 2 path gives arcs and a table, no judged cell
//! under-bounds (ratio > 1.15), and the propagated model follows k = 1 (≥ 0.80) where the
//! direct calibration under-predicts it by more than 1.15.
//! What does not hold (printed, see docs/calibration.md): at 5-20° the converged classes
//! (k = 5-10, > 10) over-bound at 0.5-0.7, because the fits of the 7.5° and 12.5° bins end on
//! τ = 10⁴ s.

use obs::{Constellation, ObsEpoch};
use pvt::cmc::{CmcArc, CmcArcs, CmcConfig};
use pvt::EphemerisStore;
use smooth::{CheckConfig, Verdict, OVER_BOUND_RATIO, UNDER_BOUND_RATIO};
use stochastic::{AgeClass, ArcUse, CalibrationAccumulator, CalibrationConfig, Combination};

const SMOOTHING_S: f64 = 300.0;
const INTERVAL_S: f64 = 30.0;

use e2e::data_dir as data;

fn zimm_arcs() -> Vec<CmcArc> {
    let nav = data().join("rinex").join("cbw10010.21n.gz");
    let nav = obs::nav::read(obs::open_decompressed(&nav).expect("nav opens")).expect("nav reads");
    let mut store = EphemerisStore::new();
    store.extend(nav.ephemerides.iter());
    let mut reader = obs::open(&data().join("rinex").join("zimm0010.21o")).expect("ZIMM opens");
    let header = reader.header().clone();
    let config = CmcConfig::new(vec![Constellation::Gps], Combination::IonoFree);
    let mut arcs = CmcArcs::new(&header, &store, None, config).expect("GPS plan");
    let mut e = ObsEpoch::default();
    while reader.next_epoch(&mut e).expect("ZIMM reads") {
        arcs.push(&e);
    }
    arcs.finish().arcs
}

#[test]
fn zimm_rinex2_calibration_follows_young_filters() {
    let arcs = zimm_arcs();
    assert!(arcs.iter().all(|a| a.key.signals == "C1C+C2W"));
    let mut config = CalibrationConfig::new(INTERVAL_S);
    config.smoothing_s = SMOOTHING_S;
    let mut acc = CalibrationAccumulator::new(config).expect("valid config");
    let mut used = Vec::new();
    for a in &arcs {
        if let ArcUse::Used { .. } = acc.add_arc_with_direct(&a.key, &a.samples).expect("valid") {
            used.push(a);
        }
    }
    let table = acc.finish().expect("fits").table;
    let model = &table.models()[0];
    let bins = model.bins();
    assert!(bins.len() >= 15, "{} bins", bins.len());
    let (low, high) = (bins[0].sigma_total_m, bins[bins.len() - 1].sigma_total_m);
    assert!(
        low.zip(high).is_some_and(|(l, h)| l >= 1.5 * h),
        "{low:?} {high:?}"
    );

    // The restarted-filter check of `calibrate --check` and `validate` (smooth::RestartedCheck).
    let mut config = CheckConfig::new(INTERVAL_S, SMOOTHING_S);
    config.min_arc_s = 0.0; // the accumulator chose the arcs
    let (check, no_model) =
        pipeline::validate::check_arcs(&table, used.iter().copied(), config).expect("checks");
    assert!(no_model.is_empty(), "{no_model:?}");
    let m = check.models().next().expect("the GPS model");
    let cells = m.cells();
    for c in &cells {
        eprintln!(
            "ZIMM {:>2.0}-{:<2.0} k={:<4} {:>4} arcs  propagated {:.2}±{:.2} {}  direct {:.2}",
            c.elevation_min_deg,
            c.elevation_max_deg,
            c.class.label(),
            c.arcs,
            c.ratio.unwrap_or(f64::NAN),
            c.ratio_se.unwrap_or(f64::NAN),
            if c.judged { "judged" } else { "      " },
            c.direct_ratio.unwrap_or(f64::NAN),
        );
    }
    let judged: Vec<_> = cells.iter().filter(|c| c.judged).collect();
    assert!(judged.len() >= 12, "{} judged cells", judged.len());
    for c in &judged {
        let r = c.ratio.expect("judged cells have a ratio");
        // Issue 20: never under-bound (the over-bound converged cells are docs/calibration.md's).
        assert_ne!(c.verdict, Some(Verdict::UnderBound), "{c:?}");
        if c.class == AgeClass::K1 {
            assert!(r >= OVER_BOUND_RATIO, "{c:?}");
            let d = c.direct_ratio.expect("direct ratio");
            assert!(d > UNDER_BOUND_RATIO, "k=1 direct {d}: {c:?}");
        }
    }
}
