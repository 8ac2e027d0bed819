//! Shared by reliability_engine.rs and reliability_cli_fixes.rs: the engine over the first
//! epochs of TLSE 2024-001, with one satellite's broadcast health optionally set to unhealthy.

use obs::nav::Ephemeris;
use obs::{Constellation, ObsEpoch, Sat};
use pvt::engine::{Engine, EngineConfig, Weighting};
use pvt::EphemerisStore;
use stochastic::{CalibrationTable, Combination};

use e2e::data_dir as data;

/// Epochs (1 Hz) processed per run.
pub const EPOCHS: usize = 120;

/// Per epoch: satellites among the lines of sight, whether solved, satellites reported without
/// an ephemeris.
pub type Trace = Vec<(Vec<Sat>, bool, Vec<Sat>)>;

pub fn run(unhealthy: Option<Sat>) -> Trace {
    let dir = data().join("rinex");
    let nav = obs::nav::read(
        obs::open_decompressed(&dir.join("BRDC00IGS_R_20240010000_01D_MN.rnx.gz"))
            .expect("nav opens"),
    )
    .expect("nav reads");
    let mut ephemerides = nav.ephemerides.clone();
    for e in &mut ephemerides {
        if let Ephemeris::Kepler(k) = e {
            if Some(k.sat) == unhealthy {
                k.health = 1;
            }
        }
    }
    let mut store = EphemerisStore::new();
    store.extend(ephemerides.iter());
    let mut reader =
        obs::open(&dir.join("TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz")).expect("obs opens");
    let header = reader.header().clone();
    let table = CalibrationTable::builtin_default();
    // The app's defaults: broadcast σ_SIS table, T 100 s, 10° mask.
    let config = EngineConfig::new(
        vec![Constellation::Gps, Constellation::Galileo],
        Combination::IonoFree,
        Weighting::Propagated,
    );
    let mut engine = Engine::new(&header, &store, &table, config).expect("engine");
    let mut epoch = ObsEpoch::default();
    let mut trace = Vec::new();
    while trace.len() < EPOCHS && reader.next_epoch(&mut epoch).expect("epoch reads") {
        let r = engine.process(&epoch).expect("an observation epoch");
        trace.push((
            r.lines.iter().map(|l| l.sat).collect(),
            r.solution.is_some(),
            r.no_ephemeris.clone(),
        ));
    }
    trace
}
