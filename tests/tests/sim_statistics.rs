//! Issue 8's statistical acceptance on simulated data with known truth (built-in table,
//! 600 s at 1 s, GPS + Galileo, one scenario per seed with its own start time so that the
//! geometry differs).
//!
//! 1. Smoothed-range σ: on every line of sight, an iono-free Hatch filter (`smooth`, the
//!    engine's settings: T = 100 s, simplified propagator) is started at every 10th epoch and
//!    run for up to 250 epochs; each output's error R̂ - (noise-free iono-free range) is binned
//!    by elevation × filter age. The empirical RMS over the propagated RMS must be within 5 %
//!    of 1 in every class.
//! 2. Position: the engine (`pvt::engine::Engine`, propagated weighting, signal-in-space σ = 0
//!    and troposphere residual σ = 0 because the simulated orbits and troposphere are exact,
//!    fault detection off) solves every epoch in memory; the ENU errors normalised by the
//!    formal σ must have a standard deviation within 0.9-1.1. The engine's own lines of sight
//!    (one filter per arc, so few young-filter samples) are checked more loosely: within
//!    `ENGINE_RATIO_TOL` in classes with at least `ENGINE_MIN_SAMPLES` samples.
//!
//! `SIM_SEEDS` overrides the number of seeds (default 200).

use std::collections::BTreeMap;
use std::time::Instant;

use obs::{Constellation, Sat};
use pvt::engine::{Engine, EngineConfig, SisSigma, Weighting};
use sim::{SimConfig, Simulator};
use smooth::{FrequencyPair, HatchConfig, LineOfSight, Observation, SmootherConfig, Variant};
use stochastic::{CalibrationTable, Combination, ElevationModel};

/// The tolerance on the σ ratio.
const RATIO_TOL: f64 = 0.05;
/// The bounds on the normalised position-error σ.
const NORMALISED_BOUNDS: (f64, f64) = (0.9, 1.1);
/// Looser check of the engine's per-arc classes (a few hundred independent arcs per class).
const ENGINE_RATIO_TOL: f64 = 0.12;
const ENGINE_MIN_SAMPLES: u64 = 400;
/// Scenario length (s) and spacing.
const DURATION_S: f64 = 600.0;
/// Restarted filters: one every this many epochs, each run for at most `RUN_EPOCHS`.
const START_EVERY: usize = 10;
const RUN_EPOCHS: usize = 250;
/// Elevation classes (deg): 15° bins, the top two merged (few samples above 75°).
const ELEVATION_EDGES_DEG: [f64; 6] = [0.0, 15.0, 30.0, 45.0, 60.0, 90.1];
/// Filter-age classes (k).
const AGE_CLASSES: [(u32, u32, &str); 5] = [
    (1, 1, "1"),
    (2, 4, "2-4"),
    (5, 10, "5-10"),
    (11, 100, "11-100"),
    (101, u32::MAX, ">100"),
];

fn seeds() -> u64 {
    std::env::var("SIM_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200)
}

/// Scenario of one seed: start moved by 3607 s per seed (about 8 days over 200 seeds, so the
/// satellites cross the whole sky).
fn config(seed: u64) -> SimConfig {
    let mut c = SimConfig::new(seed);
    c.duration_s = DURATION_S;
    c.start = c.start.add_ns(seed as i64 * 3607 * 1_000_000_000);
    c
}

fn class_of(el_rad: f64, k: u32) -> Option<(usize, usize)> {
    let el = el_rad.to_degrees();
    let e = ELEVATION_EDGES_DEG
        .windows(2)
        .position(|w| el >= w[0] && el < w[1])?;
    let a = AGE_CLASSES.iter().position(|c| k >= c.0 && k <= c.1)?;
    Some((e, a))
}

#[derive(Default, Clone, Copy)]
struct Cell {
    n: u64,
    sum_e: f64,
    sum_e2: f64,
    sum_s2: f64,
}

impl Cell {
    fn add(&mut self, e: f64, s: f64) {
        self.n += 1;
        self.sum_e += e;
        self.sum_e2 += e * e;
        self.sum_s2 += s * s;
    }
    fn ratio(&self) -> f64 {
        (self.sum_e2 / self.sum_s2).sqrt()
    }
}

type Table = [[Cell; 5]; 5];

fn print_table(title: &str, t: &Table) {
    eprintln!("{title}: empirical / propagated RMS (samples)");
    eprint!("{:>10}", "el \\ k");
    for a in AGE_CLASSES {
        eprint!("{:>18}", a.2);
    }
    eprintln!();
    for (e, row) in t.iter().enumerate() {
        eprint!(
            "{:>4.0}-{:<5.0}",
            ELEVATION_EDGES_DEG[e],
            ELEVATION_EDGES_DEG[e + 1].floor()
        );
        for c in row {
            eprint!("{:>9.3} ({:>6})", c.ratio(), c.n);
        }
        eprintln!();
    }
}

struct Sample {
    t_ns: i64,
    obs: Observation,
    el: f64,
    clean: f64,
}

fn pair_of(system: Constellation) -> FrequencyPair {
    match system {
        Constellation::Galileo => FrequencyPair::L1_L5,
        _ => FrequencyPair::GPS_L1_L2,
    }
}

#[test]
fn smoothed_range_error_matches_propagated_sigma() {
    let t0 = Instant::now();
    let table = CalibrationTable::builtin_default();
    let mut cells: Table = Default::default();
    let (mut updates, mut epochs) = (0u64, 0u64);
    for seed in 0..seeds() {
        let mut sim = Simulator::new(&config(seed), &table).expect("valid scenario");
        let models: BTreeMap<Constellation, ElevationModel> = sim
            .signals()
            .iter()
            .map(|s| (s.system, s.model.error_model().clone()))
            .collect();
        let lambdas: BTreeMap<Constellation, [f64; 2]> = sim
            .signals()
            .iter()
            .map(|s| {
                let c = pvt::constants::C_M_PER_S;
                (s.system, [c / s.frequencies_hz[0], c / s.frequencies_hz[1]])
            })
            .collect();
        let mut arcs: BTreeMap<Sat, Vec<Sample>> = BTreeMap::new();
        for e in sim.by_ref() {
            epochs += 1;
            for (so, l) in e.obs.iter().zip(&e.truth.lines) {
                let lam = lambdas[&so.sat.system];
                let v = |i: usize| so.obs[i].value.expect("simulated values are present");
                let mut obs = Observation::dual(v(0), v(2), v(1) * lam[0], v(3) * lam[1]);
                obs.lli = so.obs[1].loss_of_lock() || so.obs[3].loss_of_lock();
                arcs.entry(so.sat).or_default().push(Sample {
                    t_ns: e.obs.epoch().gpst_ns(),
                    obs,
                    el: l.elevation_rad,
                    clean: l.clean_range_m,
                });
            }
        }
        for (sat, samples) in &arcs {
            let model = &models[&sat.system];
            let mut config = SmootherConfig::default();
            config.variant = Variant::IonoFree;
            config.pair = Some(pair_of(sat.system));
            config.hatch = HatchConfig::new(100.0, Some(1.0)).expect("valid T");
            for start in (0..samples.len()).step_by(START_EVERY) {
                let mut los = LineOfSight::new(config).expect("valid filter");
                for s in &samples[start..(start + RUN_EPOCHS).min(samples.len())] {
                    let out = los
                        .update(s.t_ns, &s.obs, s.el, model)
                        .expect("finite simulated data");
                    updates += 1;
                    if let Some((e, a)) = class_of(s.el, out.k) {
                        cells[e][a].add(out.range_m - s.clean, out.sigma_m);
                    }
                }
            }
        }
    }
    print_table("smoothed range (restarted filters)", &cells);
    eprintln!(
        "{} seeds, {epochs} epochs, {updates} filter updates, {:.1} s",
        seeds(),
        t0.elapsed().as_secs_f64()
    );
    let mut failures = Vec::new();
    for (e, row) in cells.iter().enumerate() {
        for (a, c) in row.iter().enumerate() {
            let r = c.ratio();
            if c.n < 1000 || (r - 1.0).abs() > RATIO_TOL {
                failures.push(format!(
                    "el {}° k {}: ratio {r:.3} over {} samples",
                    ELEVATION_EDGES_DEG[e], AGE_CLASSES[a].2, c.n
                ));
            }
            // No bias: the mean error is small against the σ.
            let mean = c.sum_e / c.n.max(1) as f64;
            let rms_s = (c.sum_s2 / c.n.max(1) as f64).sqrt();
            assert!(mean.abs() < 0.1 * rms_s, "el {e} age {a}: mean {mean}");
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn position_error_normalised_by_formal_sigma_is_unit() {
    let t0 = Instant::now();
    let table = CalibrationTable::builtin_default();
    let mut sum = [0.0f64; 3];
    let mut sum2 = [0.0f64; 3];
    let mut n = 0u64;
    let mut h_max_m = 0.0f64;
    let mut cells: Table = Default::default();
    for seed in 0..seeds() {
        let c = config(seed);
        let mut sim = Simulator::new(&c, &table).expect("valid scenario");
        let store = sim.store().clone();
        let header = sim.header().clone();
        // Exact simulated orbits and troposphere: no σ_SIS or troposphere residual; mask 0°,
        // fault detection off (the statistics must see every epoch).
        let mut engine_config = EngineConfig::new(
            vec![Constellation::Gps, Constellation::Galileo],
            Combination::IonoFree,
            Weighting::Propagated,
        );
        engine_config.elevation_mask_deg = 0.0;
        engine_config.sis = SisSigma::new([0.0; 7]);
        engine_config.tropo_zenith_sigma_m = 0.0;
        engine_config.iono_residual_share = 0.0;
        engine_config.solver.p_false_alarm = None;
        let mut engine =
            Engine::new(&header, &store, &table, engine_config).expect("engine builds");
        let station = pvt::geodesy::ecef_to_geodetic(c.station_ecef_m);
        for e in sim.by_ref() {
            let Some(result) = engine.process(&e.obs) else {
                continue;
            };
            for l in &result.lines {
                let Some(t) = e.truth.lines.iter().find(|t| t.sat == l.sat) else {
                    continue;
                };
                let err = l.range_m - (t.geometric_range_m + t.receiver_clock_m + t.troposphere_m);
                if let Some((ei, ai)) = class_of(t.elevation_rad, l.k) {
                    cells[ei][ai].add(err, l.sigma_propagated_m);
                }
            }
            let Some(sol) = result.solution else {
                panic!("seed {seed}: no solution at {}", e.obs.epoch().iso8601());
            };
            let d = [
                sol.pos_ecef_m[0] - c.station_ecef_m[0],
                sol.pos_ecef_m[1] - c.station_ecef_m[1],
                sol.pos_ecef_m[2] - c.station_ecef_m[2],
            ];
            let enu = pvt::geodesy::ecef_to_enu(station, d);
            let sigma = sol.sigma_enu_m();
            h_max_m = h_max_m.max((enu[0] * enu[0] + enu[1] * enu[1]).sqrt());
            for i in 0..3 {
                let z = enu[i] / sigma[i];
                sum[i] += z;
                sum2[i] += z * z;
            }
            n += 1;
        }
    }
    print_table("engine lines of sight (one filter per arc)", &cells);
    let mut stds = [0.0; 3];
    for i in 0..3 {
        let mean = sum[i] / n as f64;
        stds[i] = (sum2[i] / n as f64 - mean * mean).sqrt();
    }
    eprintln!(
        "position error / formal σ: std E {:.3} N {:.3} U {:.3} over {n} epochs, {} seeds; \
         largest horizontal error {h_max_m:.2} m; {:.1} s",
        stds[0],
        stds[1],
        stds[2],
        seeds(),
        t0.elapsed().as_secs_f64()
    );
    for (e, row) in cells.iter().enumerate() {
        for (a, c) in row.iter().enumerate() {
            if c.n >= ENGINE_MIN_SAMPLES {
                assert!(
                    (c.ratio() - 1.0).abs() < ENGINE_RATIO_TOL,
                    "engine el {}° k {}: ratio {:.3} over {} samples",
                    ELEVATION_EDGES_DEG[e],
                    AGE_CLASSES[a].2,
                    c.ratio(),
                    c.n
                );
            }
        }
    }
    for (i, s) in stds.iter().enumerate() {
        assert!(
            *s >= NORMALISED_BOUNDS.0 && *s <= NORMALISED_BOUNDS.1,
            "component {i}: {s}"
        );
    }
}
