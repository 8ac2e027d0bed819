//! A second receiver for the calibration: ZIMM 2021-01-01 (Trimble NetR9, 24 h at 30 s, RINEX
//! 2.11, GPS only) through `pvt::cmc` and `stochastic`.
//!
//! What holds here and is tested: the RINEX 2 path gives arcs and a table, and the propagated
//! model follows the young filters (k = 1 and 2-4 within [0.75, 1.33] in every bin with ≥ 2000
//! epochs) where the direct calibration under-predicts k = 1 by more than 1.33.
//! What does not hold (printed, see docs/calibration.md): at 10-20° the converged classes
//! (k = 5-10, > 10) fall to 0.5-0.7, because the fits of the 7.5° and 12.5° bins end on τ = 10⁴ s.

use obs::{Constellation, ObsEpoch};
use pvt::cmc::{CmcArc, CmcArcs, CmcConfig};
use pvt::EphemerisStore;
use smooth::{Form, Propagator};
use stochastic::{
    for_each_restarted_smoothing, AgeClass, ArcUse, CalibrationAccumulator, CalibrationConfig,
    Combination, ErrorModel, RatioTable,
};

/// Issue 5: empirical / predicted σ band, and the epochs a judged bin needs.
const RATIO_BOUNDS: (f64, f64) = (0.75, 1.33);
const MIN_EPOCHS: u64 = 2000;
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

    let mut propagated = RatioTable::new(5.0, 5.0).expect("bins");
    let mut direct = RatioTable::new(5.0, 5.0).expect("bins");
    let em = model.error_model();
    let w_inf = INTERVAL_S / SMOOTHING_S;
    for a in &used {
        let mut prop = Propagator::new(Form::Simplified, 0.0).expect("propagator");
        for_each_restarted_smoothing(&a.samples, INTERVAL_S, SMOOTHING_S, 60, |s| {
            let p = em.params_at(s.elevation_rad);
            let var = if s.k == 1 {
                prop.restart(&p)
            } else {
                let dt_s = (a.samples[s.index].t_ns - a.samples[s.index - 1].t_ns) as f64 * 1e-9;
                prop.advance((1.0 / f64::from(s.k)).max(w_inf), dt_s, &p)
            };
            propagated.add(s.elevation_rad, s.k, s.smoothed_cmc_m, var.sqrt());
            if let Some(d) = model.sigma_smoothed_m_at(s.elevation_rad) {
                direct.add(s.elevation_rad, s.k, s.smoothed_cmc_m, d);
            }
        });
    }
    let mut judged = 0;
    for i in 0..propagated.bin_count() {
        let epochs = propagated.cell(i, AgeClass::K1).map_or(0, |c| c.n);
        let ratio = |t: &RatioTable, k| t.cell(i, k).and_then(|c| c.ratio).unwrap_or(f64::NAN);
        let (lo, hi) = propagated.bin_edges_deg(i);
        eprintln!(
            "ZIMM {lo:>2.0}-{hi:<2.0} {epochs:>5} epochs  propagated {:.2} {:.2} {:.2} {:.2}  \
             direct {:.2} {:.2} {:.2} {:.2}",
            ratio(&propagated, AgeClass::K1),
            ratio(&propagated, AgeClass::K2To4),
            ratio(&propagated, AgeClass::K5To10),
            ratio(&propagated, AgeClass::Over10),
            ratio(&direct, AgeClass::K1),
            ratio(&direct, AgeClass::K2To4),
            ratio(&direct, AgeClass::K5To10),
            ratio(&direct, AgeClass::Over10),
        );
        if epochs < MIN_EPOCHS {
            continue;
        }
        judged += 1;
        for k in [AgeClass::K1, AgeClass::K2To4] {
            let r = ratio(&propagated, k);
            assert!(
                (RATIO_BOUNDS.0..=RATIO_BOUNDS.1).contains(&r),
                "{lo}° k={}: propagated {r}",
                k.label()
            );
        }
        let d = ratio(&direct, AgeClass::K1);
        assert!(d > RATIO_BOUNDS.1, "{lo}°: direct k=1 {d}");
    }
    assert!(judged >= 3, "{judged} judged bins");
}
