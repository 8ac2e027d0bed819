//! `satpos`: satellite positions and clocks at one time, from navigation files (and SP3), as
//! data: ECEF at the given GPS time taken as transmit time (no light time), clock with the
//! relativistic term and without group delays; one row per satellite with a usable ephemeris
//! (healthy or not), sorted by satellite. With `--sp3`, satellites the SP3 covers at that time
//! come from it (Lagrange interpolation, healthy unless the broadcast says otherwise).

use std::collections::BTreeSet;
use std::path::PathBuf;

use anyhow::{bail, Context};
use obs::{Constellation, Epoch, Sat, TimeSystem};
use pvt::{EphemerisStore, PreciseOrbits, SatState, Selection};

/// Options of `satpos`.
#[derive(clap::Args, Debug, Clone)]
pub struct SatposArgs {
    /// Navigation files (RINEX 2/3/4, gzip accepted); `--nav a b` and `--nav a --nav b` both work.
    #[arg(long, num_args = 1.., action = clap::ArgAction::Append, required = true)]
    pub nav: Vec<PathBuf>,
    /// SP3 precise orbit file (gzip accepted): used for the satellites it covers.
    #[arg(long)]
    pub sp3: Option<PathBuf>,
    /// GPS time, `YYYY-MM-DDTHH:MM:SS[.fff]`.
    #[arg(long)]
    pub time: String,
    /// Constellations to print, as RINEX letters (`G,E,R,C,J,I`); all when absent.
    #[arg(long, value_delimiter = ',')]
    pub systems: Option<Vec<String>>,
}

/// One satellite at the time asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SatPosition {
    /// The satellite.
    pub sat: Sat,
    /// ECEF position (m).
    pub pos_ecef_m: [f64; 3],
    /// Clock offset (s), with the relativistic term, without group delays.
    pub clock_s: f64,
    /// Health as broadcast (true for an SP3 satellite the broadcast does not mark).
    pub healthy: bool,
}

/// `satpos` as a library call: the navigation (and SP3) files read, the satellites at
/// `--time`.
pub fn satpos(args: &SatposArgs) -> anyhow::Result<Vec<SatPosition>> {
    let t = Epoch::parse_iso8601(&args.time, TimeSystem::Gpst)
        .with_context(|| format!("--time {:?}: expected YYYY-MM-DDTHH:MM:SS", args.time))?;
    let systems = parse_systems(args.systems.as_deref())?;
    let mut store = EphemerisStore::new();
    for path in &args.nav {
        let reader =
            obs::open_decompressed(path).with_context(|| format!("reading {}", path.display()))?;
        let nav = obs::nav::read(reader)
            .map_err(|e| anyhow::anyhow!("{e}"))
            .with_context(|| format!("reading {}", path.display()))?;
        store.extend(&nav.ephemerides);
    }
    let precise = match &args.sp3 {
        Some(path) => {
            let reader = obs::open_decompressed(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let sp3 =
                obs::sp3::read(reader).with_context(|| format!("reading {}", path.display()))?;
            crate::run::report_skipped_sp3(path, &sp3);
            Some(PreciseOrbits::new(&sp3, pvt::PRECISE_DEFAULT_NODES))
        }
        None => None,
    };
    Ok(positions(&store, precise.as_ref(), t, &systems))
}

/// The constellations of `--systems`, every one when absent.
pub fn parse_systems(list: Option<&[String]>) -> anyhow::Result<BTreeSet<Constellation>> {
    let Some(list) = list else {
        return Ok(Constellation::ALL.into_iter().collect());
    };
    let mut out = BTreeSet::new();
    for item in list {
        let item = item.trim();
        let mut chars = item.chars();
        match (
            chars.next().and_then(Constellation::from_letter),
            chars.next(),
        ) {
            (Some(c), None) if item != " " => {
                out.insert(c);
            }
            _ => bail!("--systems: {item:?} is not a constellation letter (G, R, E, C, J, I, S)"),
        }
    }
    Ok(out)
}

/// The satellites of `systems` with a finite state at `t`, sorted.
pub fn positions(
    store: &EphemerisStore,
    precise: Option<&PreciseOrbits>,
    t: Epoch,
    systems: &BTreeSet<Constellation>,
) -> Vec<SatPosition> {
    let mut sats: BTreeSet<Sat> = store.satellites().collect();
    if let Some(p) = precise {
        sats.extend(p.satellites());
    }
    let sel = Selection {
        signals: None,
        allow_unhealthy: true,
    };
    let mut out = Vec::new();
    for sat in sats.into_iter().filter(|s| systems.contains(&s.system)) {
        let broadcast = store.state(sat, t, sel).ok();
        let state: Option<SatState> = precise
            .and_then(|p| p.state(sat, t).ok())
            .map(|mut s| {
                s.healthy = broadcast.is_none_or(|b| b.healthy);
                s
            })
            .or(broadcast);
        if let Some(s) = state {
            if s.pos_ecef_m
                .iter()
                .chain([&s.clock_s])
                .all(|v| v.is_finite())
            {
                out.push(SatPosition {
                    sat,
                    pos_ecef_m: s.pos_ecef_m,
                    clock_s: s.clock_s,
                    healthy: s.healthy,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAV: &str =
        "     3.05           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE
                                                            END OF HEADER
G05 2023 01 01 02 00 00-1.102508977056e-04-1.477928890381e-12 0.000000000000e+00
     8.100000000000e+01-1.921875000000e+01 4.390540026472e-09-2.852679461161e+00
    -1.002103090286e-06 5.815386539325e-03 8.858740329742e-06 5.153587215424e+03
     7.200000000000e+03 1.173466444016e-07-3.965713702637e-01-4.842877388000e-08
     9.642223055350e-01 2.105312500000e+02 1.138118088787e+00-7.855327205909e-09
     3.478716331070e-10 1.000000000000e+00 2.243000000000e+03 0.000000000000e+00
     2.000000000000e+00 0.000000000000e+00-1.117587089539e-08 8.100000000000e+01
     1.800000000000e+01 4.000000000000e+00
";

    #[test]
    fn positions_filter_by_system_and_time() {
        let nav = obs::nav::read(NAV.as_bytes()).expect("valid record");
        let mut store = EphemerisStore::new();
        store.extend(&nav.ephemerides);
        let t = Epoch::parse_iso8601("2023-01-01T02:30:00", TimeSystem::Gpst).expect("time");
        let all = parse_systems(None).expect("all");
        let r = positions(&store, None, t, &all);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].sat.to_string(), "G05");
        assert!(r[0].healthy);
        // A GPS orbit: about 26 560 km from the Earth's centre.
        let radius_m = r[0].pos_ecef_m.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((radius_m - 26.56e6).abs() < 0.2e6, "{radius_m}");
        let only_e = parse_systems(Some(&["E".to_string()])).expect("E");
        assert!(positions(&store, None, t, &only_e).is_empty());
        // Outside the fit interval: no row.
        let late = Epoch::parse_iso8601("2023-01-01T05:00:00", TimeSystem::Gpst).expect("time");
        assert!(positions(&store, None, late, &all).is_empty());
        assert!(parse_systems(Some(&["X".to_string()])).is_err());
        assert!(parse_systems(Some(&["GE".to_string()])).is_err());
    }
}
