//! The simulated slips and gaps seen by the engine: every injected cycle slip (with or without
//! the loss-of-lock indicator) restarts that satellite's filter at its epoch, a gap longer
//! than the 40 s limit restarts it at the first epoch after, and no other epoch restarts a
//! filter (no false slip on the simulated noise and ionosphere) except, possibly, the first
//! epoch after a short (bridged) gap: the geometry-free test extrapolates the phase across the
//! gap from the last two values, whose 1 Hz noise slope (~5 mm/s) grows to the 5 cm threshold
//! over ~20 s. Such a restart is conservative (the propagated σ restarts with the filter); it
//! is counted and printed, not failed.

use std::collections::BTreeMap;

use obs::{Constellation, Epoch, Sat};
use pvt::engine::{Engine, EngineConfig, SisSigma, Weighting};
use sim::{SimConfig, Simulator};
use stochastic::{CalibrationTable, Combination};

/// smooth's default reset limit on gaps (s).
const MAX_GAP_S: f64 = 40.0;

#[test]
fn every_slip_and_long_gap_restarts_the_filter_and_nothing_else_does() {
    let table = CalibrationTable::builtin_default();
    let (mut slips, mut long_gaps, mut short_gaps, mut starts) = (0, 0, 0, 0);
    let mut after_short_gap = Vec::new();
    for seed in 0..4u64 {
        let mut c = SimConfig::new(100 + seed);
        c.start = c.start.add_ns(seed as i64 * 21_601 * 1_000_000_000);
        let mut sim = Simulator::new(&c, &table).expect("scenario");
        let store = sim.store().clone();
        let header = sim.header().clone();
        // Exact simulated orbits and troposphere: no σ_SIS or troposphere residual; mask 0°.
        let mut config = EngineConfig::new(
            vec![Constellation::Gps, Constellation::Galileo],
            Combination::IonoFree,
            Weighting::Propagated,
        );
        config.elevation_mask_deg = 0.0;
        config.sis = SisSigma::new([0.0; 7]);
        config.tropo_zenith_sigma_m = 0.0;
        config.iono_residual_share = 0.0;
        let mut engine = Engine::new(&header, &store, &table, config).expect("engine");
        // Expected restarts: (sat, epoch) -> why.
        let mut expected: BTreeMap<(Sat, Epoch), &str> = BTreeMap::new();
        let mut tolerated: BTreeMap<(Sat, Epoch), u32> = BTreeMap::new();
        for s in sim.slips() {
            expected.insert((s.sat, s.time), if s.lli { "slip+LLI" } else { "slip" });
        }
        let interval_ns = 1_000_000_000;
        for g in sim.gaps() {
            let after = g.last_missing.add_ns(interval_ns);
            let gap_s = after.seconds_since(g.first_missing.add_ns(-interval_ns));
            if gap_s > MAX_GAP_S {
                expected.insert((g.sat, after), "long gap");
                long_gaps += 1;
            } else {
                tolerated.insert((g.sat, after), g.epochs);
                short_gaps += 1;
            }
        }
        let mut seen: BTreeMap<Sat, Epoch> = BTreeMap::new();
        let mut unexplained = Vec::new();
        let mut restarted = Vec::new();
        for e in sim.by_ref() {
            let t = e.obs.epoch();
            let Some(result) = engine.process(&e.obs) else {
                continue;
            };
            for l in &result.lines {
                let first = match seen.insert(l.sat, t) {
                    None => true,
                    // Rose again after setting.
                    Some(prev) => t.seconds_since(prev) > 300.0,
                };
                if !l.reset {
                    continue;
                }
                if first {
                    starts += 1;
                } else if expected.contains_key(&(l.sat, t)) {
                    restarted.push((l.sat, t));
                } else if let Some(n) = tolerated.get(&(l.sat, t)) {
                    after_short_gap.push(format!("{} after a {n} s gap", l.sat));
                } else {
                    unexplained.push(format!("{} {} k {}", l.sat, t.iso8601(), l.k));
                }
            }
        }
        for (key, why) in &expected {
            assert!(
                restarted.contains(key),
                "seed {seed}: {why} of {} at {} did not restart the filter",
                key.0,
                key.1.iso8601()
            );
        }
        slips += sim.slips().len();
        assert!(
            unexplained.is_empty(),
            "seed {seed}: {unexplained:?}; slips {:?} gaps {:?}",
            sim.slips(),
            sim.gaps()
        );
    }
    eprintln!(
        "{slips} slips, {long_gaps} long gaps restarted; {short_gaps} short gaps, restarted \
         after: {after_short_gap:?}; {starts} filter starts"
    );
    assert_eq!(slips, 24);
    assert!(long_gaps >= 4 && short_gaps >= 4);
}
