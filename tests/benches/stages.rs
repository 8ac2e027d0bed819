//! The speed budget of issue 10, stage by stage, on the NIST day (2023-001, 24 h at 30 s,
//! multi-GNSS CRINEX 3 + gzip; GPS + Galileo iono-free), every input prepared in memory so
//! that each figure is the stage alone, on one core (docs/performance.md):
//!
//! - `nist/gunzip_crinex_read`: the whole observation path (gzip + Hatanaka + RINEX reader),
//!   throughput in bytes of the decoded RINEX text;
//! - `nist/crinex_decode`: Hatanaka decoding only (input already gunzipped), decoded bytes;
//! - `nist/read_rinex3`: the RINEX 3 reader only, on the decoded text;
//! - `nist/nav_read_ge`: the broadcast navigation file of the day (gzip, GPS + Galileo decoded)
//!   into an ephemeris store;
//! - `nist/orbits`: selection + satellite state at transmit time for every line of sight;
//! - `nist/smooth_propagate`: Hatch filter + slip detection + covariance propagation for every
//!   line of sight (iono-free), elevation from the engine;
//! - `nist/lsq_pl`: weighted least squares + fault detection + protection levels per epoch,
//!   from the lines the engine gave the solver;
//! - `nist/engine`: the engine per epoch (all of orbits, smoothing, corrections, least
//!   squares) on decoded epochs;
//! - `nist/engine_all`: the same with every constellation of the file (G, R, E, C; the
//!   navigation store with all of theirs): issue 18 asks for ≤ 1.6 × `nist/engine`.
//!
//! The end-to-end figure (the CLI on the compressed file) is apps/pvt-app/benches.

#![allow(missing_docs)] // criterion_group! generates undocumented items.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::io::Read;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use obs::nav::ReadOptions;
use obs::{Constellation, ObsEpoch, ObsReader, Sat};
use pvt::engine::{Engine, EngineConfig, EpochResult, Weighting};
use pvt::{EphemerisStore, Line, NoDelays, Selection, SolverConfig};
use smooth::{FrequencyPair, LineOfSight, Observation, SmootherConfig, Variant};
use stochastic::{CalibrationTable, Combination, ModelParams};

const OBS: &str = "rinex/NIST00USA_R_20230010000_01D_30S_MO.crx.gz";
const NAV: &str = "rinex/BRDC00IGS_R_20230010000_01D_MN.rnx.gz";
const SYSTEMS: [Constellation; 2] = [Constellation::Gps, Constellation::Galileo];
/// Every constellation NIST's file has signals of (no QZSS: `--systems all` leaves J out).
const ALL_SYSTEMS: [Constellation; 4] = [
    Constellation::Gps,
    Constellation::Glonass,
    Constellation::Galileo,
    Constellation::BeiDou,
];

/// A data file, kept for the whole run (the readers want `'static` input).
fn file(name: &str) -> &'static [u8] {
    let bytes = std::fs::read(e2e::data_dir().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    Box::leak(bytes.into_boxed_slice())
}

fn gunzip(bytes: &'static [u8]) -> &'static [u8] {
    let mut out = Vec::new();
    obs::decompress(std::io::Cursor::new(bytes))
        .expect("gzip header")
        .read_to_end(&mut out)
        .expect("gunzips");
    Box::leak(out.into_boxed_slice())
}

fn decode_all(compressed: &'static [u8]) -> Vec<u8> {
    let mut out = Vec::new();
    obs::decode(std::io::Cursor::new(compressed))
        .expect("decodes")
        .read_to_end(&mut out)
        .expect("decodes to the end");
    out
}

fn read_epochs(rinex: &[u8]) -> (obs::ObsHeader, Vec<ObsEpoch>) {
    let mut reader = ObsReader::new(rinex).expect("header");
    let header = reader.header().clone();
    let mut epochs = Vec::new();
    let mut e = ObsEpoch::default();
    while reader.next_epoch(&mut e).expect("reads") {
        epochs.push(e.clone());
    }
    (header, epochs)
}

fn count_values(rinex: &[u8]) -> usize {
    let mut reader = ObsReader::new(rinex).expect("header");
    let mut e = ObsEpoch::default();
    let mut n = 0;
    while reader.next_epoch(&mut e).expect("reads") {
        n += e.all_obs().len();
    }
    n
}

fn nav_store(nav_gz: &'static [u8], systems: &[Constellation]) -> EphemerisStore {
    let nav = obs::nav::read_with(
        obs::decompress(std::io::Cursor::new(nav_gz)).expect("gzip header"),
        &ReadOptions::systems(systems),
    )
    .expect("nav reads");
    let mut store = EphemerisStore::new();
    store.extend(nav.ephemerides.iter());
    store
}

/// One smoothing input: time, satellite, the engine's observation and elevation.
struct SmoothInput {
    t_ns: i64,
    sat: Sat,
    obs: Observation,
    elevation_rad: f64,
}

fn bench(c: &mut Criterion) {
    let compressed = file(OBS);
    let crinex = gunzip(compressed);
    let rinex = decode_all(compressed);
    let nav_gz = file(NAV);
    let (header, epochs) = read_epochs(&rinex);
    let store = nav_store(nav_gz, &SYSTEMS);
    let store_all = nav_store(nav_gz, &ALL_SYSTEMS);
    let table = CalibrationTable::builtin_default();
    let config = EngineConfig::new(
        SYSTEMS.to_vec(),
        Combination::IonoFree,
        Weighting::Propagated,
    );
    let engine_pass = || -> Vec<EpochResult> {
        let mut engine = Engine::new(&header, &store, &table, config.clone()).expect("engine");
        epochs.iter().filter_map(|e| engine.process(e)).collect()
    };
    let config_all = EngineConfig::new(
        ALL_SYSTEMS.to_vec(),
        Combination::IonoFree,
        Weighting::Propagated,
    );
    let engine_all_pass = || -> Vec<EpochResult> {
        let mut engine =
            Engine::new(&header, &store_all, &table, config_all.clone()).expect("engine");
        epochs.iter().filter_map(|e| engine.process(e)).collect()
    };
    let results = engine_pass();
    let solved = results.iter().filter(|r| r.solution.is_some()).count();
    let n_los: usize = results.iter().map(|r| r.lines.len()).sum();
    eprintln!(
        "NIST: {} bytes gz, {} CRINEX, {} RINEX; {} epochs, {solved} solved, {n_los} lines of sight",
        compressed.len(),
        crinex.len(),
        rinex.len(),
        epochs.len()
    );

    // Orbit inputs: every line of sight at its transmit time.
    let orbit_inputs: Vec<(Sat, obs::Epoch)> = results
        .iter()
        .flat_map(|r| {
            r.lines.iter().map(move |l| {
                let travel_ns = (l.range_m / 299_792_458.0 * 1e9) as i64;
                (l.sat, r.time.add_ns(-travel_ns))
            })
        })
        .collect();

    // Smoothing inputs: the engine's signals, observation by observation.
    let engine = Engine::new(&header, &store, &table, config.clone()).expect("engine");
    let plans: BTreeMap<
        Constellation,
        (
            usize,
            Option<usize>,
            usize,
            Option<usize>,
            (f64, f64),
            Option<FrequencyPair>,
        ),
    > = engine
        .plans()
        .map(|p| {
            let (c1, c2) = p.code_indices();
            let (p1, p2) = p.phase_indices();
            (
                p.system,
                (c1, c2, p1, p2, p.wavelengths_m(), p.frequency_pair()),
            )
        })
        .collect();
    let mut elevation: BTreeMap<(i64, Sat), f64> = BTreeMap::new();
    for r in &results {
        for l in &r.lines {
            elevation.insert((r.time.gpst_ns(), l.sat), l.elevation_rad);
        }
    }
    let mut smooth_inputs = Vec::new();
    for e in &epochs {
        let t_ns = e.epoch().gpst_ns();
        for so in e.iter() {
            let Some(&(c1, c2, p1, p2, (l1, l2), _)) = plans.get(&so.sat.system) else {
                continue;
            };
            let Some(&el) = elevation.get(&(t_ns, so.sat)) else {
                continue;
            };
            let v = |i: usize| so.obs.get(i).and_then(|o| o.value);
            let (Some(code1), Some(code2), Some(ph1), Some(ph2)) =
                (v(c1), c2.and_then(v), v(p1), p2.and_then(v))
            else {
                continue;
            };
            smooth_inputs.push(SmoothInput {
                t_ns,
                sat: so.sat,
                obs: Observation::dual(code1, code2, ph1 * l1, ph2 * l2),
                elevation_rad: el,
            });
        }
    }
    let model = ModelParams::new(0.5, 0.3, 60.0, 0.05).expect("valid model");
    let pairs: BTreeMap<Constellation, Option<FrequencyPair>> =
        plans.iter().map(|(s, p)| (*s, p.5)).collect();

    // Least-squares inputs: the lines the engine used, per solved epoch.
    let lsq_inputs: Vec<Vec<Line>> = results
        .iter()
        .filter(|r| r.solution.is_some())
        .map(|r| {
            r.lines
                .iter()
                .filter_map(|l| {
                    Some(Line {
                        clock_group: l.sat.system.index(),
                        sat_pos_ecef_m: l.sat_pos_ecef_m,
                        range_m: l.range_m,
                        sigma_m: l.sigma_used_m?,
                    })
                })
                .collect()
        })
        .collect();
    let priors: Vec<[f64; 3]> = results
        .iter()
        .filter_map(|r| r.solution.as_ref().map(|s| s.pos_ecef_m))
        .collect();
    let solver = SolverConfig::default();

    let mut g = c.benchmark_group("nist");
    g.sample_size(10);
    g.throughput(Throughput::Bytes(rinex.len() as u64));
    g.bench_function("gunzip_crinex_read", |b| {
        b.iter(|| count_values(&decode_all(black_box(compressed))))
    });
    g.bench_function("crinex_decode", |b| {
        b.iter(|| decode_all(black_box(crinex)).len())
    });
    g.bench_function("read_rinex3", |b| {
        b.iter(|| count_values(black_box(&rinex)))
    });
    g.throughput(Throughput::Bytes(nav_gz.len() as u64));
    g.bench_function("nav_read_ge", |b| {
        b.iter(|| nav_store(black_box(nav_gz), &SYSTEMS).satellites().count())
    });
    g.throughput(Throughput::Elements(orbit_inputs.len() as u64));
    g.bench_function("orbits", |b| {
        b.iter(|| {
            orbit_inputs
                .iter()
                .filter_map(|(sat, t)| store.state(*sat, *t, Selection::default()).ok())
                .map(|s| s.pos_ecef_m[0])
                .sum::<f64>()
        })
    });
    g.throughput(Throughput::Elements(smooth_inputs.len() as u64));
    g.bench_function("smooth_propagate", |b| {
        b.iter(|| {
            let mut filters: BTreeMap<Sat, LineOfSight> = BTreeMap::new();
            let mut acc = 0.0;
            for s in &smooth_inputs {
                let los = filters.entry(s.sat).or_insert_with(|| {
                    let mut cfg = SmootherConfig::default();
                    cfg.variant = Variant::IonoFree;
                    cfg.pair = pairs.get(&s.sat.system).copied().flatten();
                    cfg.hatch = smooth::HatchConfig::new(100.0, Some(30.0)).unwrap_or_default();
                    LineOfSight::new(cfg).expect("valid config")
                });
                if let Ok(out) = los.update(s.t_ns, &s.obs, s.elevation_rad, &model) {
                    acc += out.sigma_m;
                }
            }
            acc
        })
    });
    g.throughput(Throughput::Elements(lsq_inputs.len() as u64));
    g.bench_function("lsq_pl", |b| {
        b.iter(|| {
            lsq_inputs
                .iter()
                .zip(&priors)
                .filter_map(|(lines, prior)| {
                    pvt::solve(lines, 7, &NoDelays, Some(*prior), &solver, None).ok()
                })
                .map(|s| s.hpl_m)
                .sum::<f64>()
        })
    });
    g.throughput(Throughput::Elements(epochs.len() as u64));
    g.bench_function("engine", |b| b.iter(|| engine_pass().len()));
    g.bench_function("engine_all", |b| b.iter(|| engine_all_pass().len()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
