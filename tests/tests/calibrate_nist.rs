//! Code-minus-carrier arcs of the NIST day (`pvt::cmc`) and their calibration (`stochastic`),
//! cross-checked against independent computations: elevations against CODE precise orbits,
//! arc starts against the file's own loss-of-lock flags, the accumulator's per-bin variance and
//! de-correlation against a brute-force recomputation from the arcs.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use obs::{Constellation, ObsEpoch, Sat};
use pvt::cmc::{CmcArc, CmcArcs, CmcConfig, CmcOutput};
use pvt::{EphemerisStore, OrbitSource, PreciseOrbits};
use stochastic::{ArcUse, CalibrationAccumulator, CalibrationConfig, Combination};

/// Broadcast and precise orbits agree to a few metres; seen from the ground at 20 000 km that
/// is ~1e-5°. A wrong frame or time scale would be off by far more.
const ELEVATION_TOLERANCE_DEG: f64 = 1e-4;
/// Sums over ~2500 samples: equal up to the order of floating-point additions.
const SUM_TOLERANCE: f64 = 1e-9;

use e2e::data_dir as data;

fn nist_path() -> PathBuf {
    data()
        .join("rinex")
        .join("NIST00USA_R_20230010000_01D_30S_MO.crx.gz")
}

fn broadcast() -> EphemerisStore {
    let p = data()
        .join("rinex")
        .join("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
    let nav = obs::nav::read(obs::open_decompressed(&p).expect("nav opens")).expect("nav reads");
    let mut store = EphemerisStore::new();
    store.extend(nav.ephemerides.iter());
    store
}

fn precise() -> PreciseOrbits {
    let p = data()
        .join("rinex")
        .join("COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz");
    let sp3 = obs::sp3::read(obs::open_decompressed(&p).expect("sp3 opens")).expect("sp3 reads");
    PreciseOrbits::new(&sp3, pvt::PRECISE_DEFAULT_NODES)
}

/// The arcs of the NIST day, GPS and Galileo iono-free, and the epochs (for the LLI check).
fn nist_arcs(orbits: &dyn OrbitSource, keep_epochs: bool) -> (CmcOutput, Vec<ObsEpoch>) {
    let mut reader = obs::open(&nist_path()).expect("NIST opens");
    let header = reader.header().clone();
    let config = CmcConfig::new(
        vec![Constellation::Gps, Constellation::Galileo],
        Combination::IonoFree,
    );
    let mut arcs = CmcArcs::new(&header, orbits, None, config).expect("GPS and Galileo plans");
    let mut epochs = Vec::new();
    let mut e = ObsEpoch::default();
    while reader.next_epoch(&mut e).expect("NIST reads") {
        arcs.push(&e);
        if keep_epochs {
            epochs.push(e.clone());
        }
    }
    (arcs.finish(), epochs)
}

#[test]
fn elevations_agree_with_precise_orbits_and_arcs_do_not_depend_on_the_orbit() {
    let (b, _) = nist_arcs(&broadcast(), false);
    let (p, _) = nist_arcs(&precise(), false);
    let index = |o: &CmcOutput| -> BTreeMap<(Sat, i64), (f64, f64)> {
        o.arcs
            .iter()
            .flat_map(|a| {
                a.samples
                    .iter()
                    .map(move |s| ((a.sat, s.t_ns), (s.cmc_m, s.elevation_rad)))
            })
            .collect()
    };
    let (bi, pi) = (index(&b), index(&p));
    let mut common = 0;
    let mut worst: f64 = 0.0;
    for (k, (cmc_b, el_b)) in &bi {
        if let Some((cmc_p, el_p)) = pi.get(k) {
            common += 1;
            assert_eq!(cmc_b, cmc_p, "{k:?}: the CmC does not depend on the orbit");
            worst = worst.max((el_b - el_p).abs().to_degrees());
        }
    }
    assert!(
        common as f64 >= 0.95 * bi.len() as f64,
        "{common} of {} samples",
        bi.len()
    );
    eprintln!("broadcast vs precise elevation: worst {worst:.2e} deg over {common} samples");
    assert!(
        worst < ELEVATION_TOLERANCE_DEG,
        "worst elevation difference {worst}°"
    );
    // Arc starts are the same, except in the first minutes: the SP3 begins at 00:00:00, so the
    // transmit times of the first epoch (67 ms earlier) are outside it, and one Galileo
    // satellite has no broadcast ephemeris before 00:08:30.
    let t0_ns = bi.keys().map(|k| k.1).min().expect("samples");
    let starts = |o: &CmcOutput| -> BTreeSet<(Sat, i64)> {
        o.arcs
            .iter()
            .filter_map(|a| a.samples.first().map(|s| (a.sat, s.t_ns)))
            .filter(|s| s.1 > t0_ns + 600_000_000_000)
            .collect()
    };
    let (sb, sp) = (starts(&b), starts(&p));
    assert!(sb.len() >= 100, "{} arc starts", sb.len());
    assert_eq!(sb, sp);
}

#[test]
fn every_loss_of_lock_flag_starts_an_arc_and_slip_splits_stay_few() {
    let (out, epochs) = nist_arcs(&broadcast(), true);
    let mut reader = obs::open(&nist_path()).expect("NIST opens");
    let header = reader.header().clone();
    let _ = reader.next_epoch(&mut ObsEpoch::default());
    // The phases of the plans, read independently of pvt: GPS L1C + L2W, Galileo L1C + L5Q.
    let phase_index = |sys: Constellation, a: &str, b: &str| {
        [a, b].map(|c| {
            header
                .code_index(sys, obs::ObsCode::parse(c).expect("code"))
                .expect("phase in header")
        })
    };
    let phases = BTreeMap::from([
        (
            Constellation::Gps,
            phase_index(Constellation::Gps, "L1C", "L2W"),
        ),
        (
            Constellation::Galileo,
            phase_index(Constellation::Galileo, "L1C", "L5Q"),
        ),
    ]);
    let first: BTreeSet<(Sat, i64)> = out
        .arcs
        .iter()
        .filter_map(|a| a.samples.first().map(|s| (a.sat, s.t_ns)))
        .collect();
    let sampled: BTreeSet<(Sat, i64)> = out
        .arcs
        .iter()
        .flat_map(|a| a.samples.iter().map(move |s| (a.sat, s.t_ns)))
        .collect();
    let mut flagged = 0;
    for e in &epochs {
        for so in e.iter() {
            let Some(idx) = phases.get(&so.sat.system) else {
                continue;
            };
            let lli = idx
                .iter()
                .any(|&i| so.obs.get(i).is_some_and(|o| o.loss_of_lock()));
            let key = (so.sat, e.epoch().gpst_ns());
            if lli && sampled.contains(&key) {
                flagged += 1;
                assert!(first.contains(&key), "{key:?}: LLI set but no arc starts");
            }
        }
    }
    assert!(
        flagged >= 20,
        "only {flagged} flagged samples: test would be vacuous"
    );
    // An LLI on the first sight of a satellite counts as a start, not as a loss of lock.
    assert!(out.stats.loss_of_lock as usize <= flagged && out.stats.loss_of_lock > 0);
    // ALGORITHM.md §4: a geometry-free first-difference test fires hundreds of times a day at
    // 30 s; the extrapolation test used by the filter must not.
    let slips = out.stats.geometry_free_slips + out.stats.melbourne_wubbena_slips;
    assert!(slips < 100, "{slips} slip splits in the day");
}

#[test]
fn accumulator_matches_a_brute_force_recomputation_on_real_arcs() {
    let (out, _) = nist_arcs(&broadcast(), false);
    let mut config = CalibrationConfig::new(30.0);
    config.smoothing_s = 300.0;
    let mut acc = CalibrationAccumulator::new(config).expect("valid config");
    let gps: Vec<&CmcArc> = out
        .arcs
        .iter()
        .filter(|a| a.sat.system == Constellation::Gps)
        .collect();
    let mut used = Vec::new();
    for a in &gps {
        if let ArcUse::Used { .. } = acc.add_arc_with_direct(&a.key, &a.samples).expect("valid") {
            used.push(*a);
        }
    }
    let table = acc.finish().expect("fits").table;
    let model = &table.models()[0];
    assert_eq!(model.key().signals, "C1W+C2W");
    // Brute force: per 5° bin from 5°, the arc-mean-removed samples and the pairs 30 s apart
    // (bin of the earlier sample).
    let bin = |el_rad: f64| {
        let e = el_rad.to_degrees();
        (e >= 5.0).then(|| (((e - 5.0) / 5.0).floor() as usize).min(16))
    };
    let mut sums: BTreeMap<usize, (f64, f64, f64, f64, f64)> = BTreeMap::new();
    for a in &used {
        let mean = a.samples.iter().map(|s| s.cmc_m).sum::<f64>() / a.samples.len() as f64;
        for (i, s) in a.samples.iter().enumerate() {
            let Some(b) = bin(s.elevation_rad) else {
                continue;
            };
            let y = s.cmc_m - mean;
            let e = sums.entry(b).or_default();
            e.0 += 1.0;
            e.1 += y;
            e.2 += y * y;
            if let Some(n) = a.samples.get(i + 1) {
                if n.t_ns - s.t_ns == 30_000_000_000 {
                    let d = n.cmc_m - s.cmc_m;
                    e.3 += 1.0;
                    e.4 += d * d;
                }
            }
        }
    }
    let mut checked = 0;
    for b in model.bins() {
        let i = ((b.elevation_deg - 5.0) / 5.0).floor() as usize;
        let (n, s1, s2, np, sd) = sums[&i];
        assert_eq!(b.n_samples, n as u64, "bin {}", b.elevation_deg);
        let m = s1 / n;
        let r0 = s2 / n - m * m;
        let reported =
            b.sigma_total_m.expect("σ_total").powi(2) - b.mean_removal_bias_m2.expect("bias");
        assert!(
            (reported - r0).abs() <= SUM_TOLERANCE * r0,
            "bin {}: R(0) {reported} vs {r0}",
            b.elevation_deg
        );
        assert!((b.mean_cmc_m.expect("mean") - m).abs() < 1e-9);
        let lag = &b.acf[0];
        assert_eq!((lag.lag_s, lag.n_pairs), (30.0, np as u64));
        let d = sd / (2.0 * np);
        assert!(
            (lag.decorrelation_m2 - d).abs() <= SUM_TOLERANCE * d,
            "bin {}: D(30 s) {} vs {d}",
            b.elevation_deg,
            lag.decorrelation_m2
        );
        checked += 1;
    }
    assert!(checked >= 15, "{checked} bins checked");
}
