//! Broadcast orbits and clocks against the CODE precise orbit of 2023-01-01 (issue 3 acceptance).
//!
//! Truth: COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz (centre of mass, clocks for the iono-free
//! P1/P2 and E1/E5a combinations). Broadcast: BRDC00IGS_R_20230010000_01D_MN.rnx.gz. At every
//! 5-minute SP3 epoch, every satellite with a healthy, usable ephemeris is compared. Broadcast
//! orbits refer to the antenna phase centre, so ~1 m of radial offset is part of the difference.
//! Galileo uses the F/NAV ephemeris (E1/E5a pair, the clock CODE refers to).
//!
//! The signal-in-space range error per sample is
//! SISRE = sqrt((w_r Δr - c Δt)² + w_ac² (Δa² + Δc²)) with the weights of Montenbruck et al.
//! (2015, "Broadcast versus precise ephemerides: a multi-GNSS perspective", GPS Solutions 19):
//! w_r = 0.98 and w_ac² = 1/49 (GPS), 1/45 (GLONASS), 1/61 (Galileo), 1/54 (BeiDou MEO),
//! 0.99 and 1/126 (BeiDou IGSO/GEO, QZSS). The median over the satellites of each epoch and
//! system of w_r Δr - c Δt is removed first: a receiver clock per constellation absorbs it (the
//! clock datum, and the mean offset between centre of mass and antenna phase centre).
//! `SISRE_m` is the RMS over all samples, `SISREsat` the median of the per-satellite RMS,
//! `SISREorb` the orbit-only part sqrt((w_r Δr)² + w_ac² (Δa² + Δc²)) (radial offset included).
//! Run with `--nocapture` to see the table.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use obs::{Constellation, Sat};
use pvt::engine::SisSigma;
use pvt::{Band, BeiDouOrbit, EphemerisStore, PreciseClocks, PreciseOrbits, Selection, Signals};

const C: f64 = 299_792_458.0;

use e2e::data_dir;

/// A group of satellites reported together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Group {
    Gps,
    Glonass,
    Galileo,
    BeidouMeo,
    BeidouIgso,
    BeidouGeo,
    Qzss,
}

impl Group {
    fn name(self) -> &'static str {
        match self {
            Group::Gps => "GPS",
            Group::Glonass => "GLONASS",
            Group::Galileo => "Galileo",
            Group::BeidouMeo => "BeiDou MEO",
            Group::BeidouIgso => "BeiDou IGSO",
            Group::BeidouGeo => "BeiDou GEO",
            Group::Qzss => "QZSS",
        }
    }

    /// (w_r, w_ac²) of the SISRE.
    fn weights(self) -> (f64, f64) {
        match self {
            Group::Gps => (0.98, 1.0 / 49.0),
            Group::Glonass => (0.98, 1.0 / 45.0),
            Group::Galileo => (0.98, 1.0 / 61.0),
            Group::BeidouMeo => (0.98, 1.0 / 54.0),
            Group::BeidouIgso | Group::BeidouGeo | Group::Qzss => (0.99, 1.0 / 126.0),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    sat: Sat,
    epoch: usize,
    d3_m: f64,
    radial_m: f64,
    along_m: f64,
    cross_m: f64,
    /// Broadcast - precise clock (s), raw.
    clock_s: f64,
}

#[derive(Debug, Default)]
struct GroupStats {
    samples: Vec<Sample>,
    /// SP3 samples (position and clock present) for which no healthy ephemeris was usable.
    missing: usize,
    /// Clock residuals after the per-epoch median (s).
    clock_resid_s: Vec<f64>,
    /// w_r Δr - c Δt (raw clock) after removing its per-epoch median over the system (m).
    radial_clock_resid_m: Vec<f64>,
}

struct Comparison {
    groups: BTreeMap<Group, GroupStats>,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 - 1.0) * p).round() as usize;
    v[i.min(v.len() - 1)]
}

fn std_dev(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

fn group_of(sat: Sat, pos_ecef_m: [f64; 3]) -> Option<Group> {
    Some(match sat.system {
        Constellation::Gps => Group::Gps,
        Constellation::Glonass => Group::Glonass,
        Constellation::Galileo => Group::Galileo,
        Constellation::BeiDou => match BeiDouOrbit::of(sat.prn, pos_ecef_m) {
            BeiDouOrbit::Meo => Group::BeidouMeo,
            BeiDouOrbit::Igso => Group::BeidouIgso,
            BeiDouOrbit::Geo => Group::BeidouGeo,
        },
        Constellation::Qzss => Group::Qzss,
        _ => return None,
    })
}

fn selection(sat: Sat) -> Selection {
    let signals = match sat.system {
        Constellation::Gps | Constellation::Qzss => Some(Signals::pair(Band::L1, Band::L2)),
        Constellation::Galileo => Some(Signals::pair(Band::E1, Band::E5a)),
        // CODE's BeiDou clocks are for the B1I/B3I (C2I/C6I) pair; the broadcast clock for B3I.
        Constellation::BeiDou => Some(Signals::pair(Band::B1I, Band::B3I)),
        _ => None,
    };
    Selection {
        signals,
        allow_unhealthy: false,
    }
}

/// The precise products the broadcast ones are compared with (2023-01-01, both MGEX finals).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Reference {
    /// CODE: SP3 orbits and its 5-min clocks.
    Cod,
    /// Wuhan University: SP3 orbits with the 30 s clock file.
    Wum,
}

fn compare_with(reference: Reference) -> &'static Comparison {
    static COD: OnceLock<Comparison> = OnceLock::new();
    static WUM: OnceLock<Comparison> = OnceLock::new();
    let cell = match reference {
        Reference::Cod => &COD,
        Reference::Wum => &WUM,
    };
    cell.get_or_init(|| {
        let root = data_dir();
        let dir = root.join("rinex");
        let nav_path = dir.join("BRDC00IGS_R_20230010000_01D_MN.rnx.gz");
        let sp3_path = match reference {
            Reference::Cod => dir.join("COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz"),
            Reference::Wum => root.join("products/WUM0MGXFIN_20230010000_01D_05M_ORB.SP3.gz"),
        };
        let nav = obs::nav::read(obs::open_decompressed(&nav_path).expect("open BRDC"))
            .expect("read BRDC");
        let sp3 =
            obs::sp3::read(obs::open_decompressed(&sp3_path).expect("open SP3")).expect("read SP3");
        assert!(
            nav.skipped.is_empty(),
            "BRDC skipped: {:?}",
            &nav.skipped[..3.min(nav.skipped.len())]
        );
        assert!(sp3.skipped.is_empty(), "SP3 skipped: {:?}", sp3.skipped);
        // CODE's day file closes with the next midnight, WUM's stops at 23:55.
        let epochs = match reference {
            Reference::Cod => 289,
            Reference::Wum => 288,
        };
        assert_eq!(sp3.epochs.len(), epochs);
        let mut store = EphemerisStore::new();
        store.extend(&nav.ephemerides);
        let mut precise = PreciseOrbits::new(&sp3, pvt::PRECISE_DEFAULT_NODES);
        if reference == Reference::Wum {
            let clk_path = root.join("products/WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz");
            let clk = obs::clk::read(obs::open_decompressed(&clk_path).expect("open CLK"))
                .expect("read CLK");
            precise = precise.with_clocks(PreciseClocks::new(&[clk]));
        }
        let mut groups: BTreeMap<Group, GroupStats> = BTreeMap::new();
        for (k, &t) in sp3.epochs.iter().enumerate() {
            for sat in precise.satellites() {
                let Ok(truth) = precise.state(sat, t) else {
                    continue;
                };
                let p = truth.pos_ecef_m;
                let Some(group) = group_of(sat, p) else {
                    continue;
                };
                let stats = groups.entry(group).or_default();
                let Ok(brdc) = store.state(sat, t, selection(sat)) else {
                    stats.missing += 1;
                    continue;
                };
                let d = [
                    brdc.pos_ecef_m[0] - p[0],
                    brdc.pos_ecef_m[1] - p[1],
                    brdc.pos_ecef_m[2] - p[2],
                ];
                // Radial, along-track, cross-track unit vectors from the precise state.
                let v = truth.vel_ecef_m_per_s;
                let unit = |a: [f64; 3]| {
                    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                    [a[0] / n, a[1] / n, a[2] / n]
                };
                let cross = |a: [f64; 3], b: [f64; 3]| {
                    [
                        a[1] * b[2] - a[2] * b[1],
                        a[2] * b[0] - a[0] * b[2],
                        a[0] * b[1] - a[1] * b[0],
                    ]
                };
                let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                let er = unit(p);
                let ec = unit(cross(p, v));
                let ea = cross(ec, er);
                stats.samples.push(Sample {
                    sat,
                    epoch: k,
                    d3_m: dot(d, d).sqrt(),
                    radial_m: dot(d, er),
                    along_m: dot(d, ea),
                    cross_m: dot(d, ec),
                    clock_s: brdc.clock_s - truth.clock_s,
                });
            }
        }
        // Clock residuals: remove the median over satellites per epoch and group.
        for stats in groups.values_mut() {
            let mut by_epoch: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
            for s in &stats.samples {
                by_epoch.entry(s.epoch).or_default().push(s.clock_s);
            }
            let medians: BTreeMap<usize, f64> = by_epoch
                .into_iter()
                .map(|(k, mut v)| (k, median(&mut v)))
                .collect();
            stats.clock_resid_s = stats
                .samples
                .iter()
                .map(|s| s.clock_s - medians[&s.epoch])
                .collect();
        }
        // The radial-clock part of the range error, minus what all satellites of the system
        // share at an epoch (a receiver clock per constellation absorbs it: the common clock
        // datum, and the mean antenna offset between centre of mass and phase centre). One
        // median per constellation and epoch: BeiDou's orbit types share one receiver clock.
        let rc = |g: Group, s: &Sample| g.weights().0 * s.radial_m - C * s.clock_s;
        let mut by_epoch: BTreeMap<(Constellation, usize), Vec<f64>> = BTreeMap::new();
        for (&group, stats) in &groups {
            for s in &stats.samples {
                by_epoch
                    .entry((s.sat.system, s.epoch))
                    .or_default()
                    .push(rc(group, s));
            }
        }
        let medians: BTreeMap<(Constellation, usize), f64> = by_epoch
            .into_iter()
            .map(|(k, mut v)| (k, median(&mut v)))
            .collect();
        for (&group, stats) in groups.iter_mut() {
            stats.radial_clock_resid_m = stats
                .samples
                .iter()
                .map(|s| rc(group, s) - medians[&(s.sat.system, s.epoch)])
                .collect();
        }
        Comparison { groups }
    })
}

/// Figures of one group.
#[derive(Debug)]
struct Figures {
    n: usize,
    sats: usize,
    missing: usize,
    median_m: f64,
    p95_m: f64,
    max_m: f64,
    worst: Sat,
    radial_mean_m: f64,
    clock_std_ns: f64,
    sisre_rms_m: f64,
    sisre_p95_m: f64,
    sisre_sat_median_m: f64,
    sisre_orbit_rms_m: f64,
}

fn figures(group: Group) -> Figures {
    figures_against(Reference::Cod, group).expect("group compared")
}

fn figures_against(reference: Reference, group: Group) -> Option<Figures> {
    let stats = compare_with(reference).groups.get(&group)?;
    assert!(!stats.samples.is_empty(), "{}: no samples", group.name());
    let mut d3: Vec<f64> = stats.samples.iter().map(|s| s.d3_m).collect();
    let worst = stats
        .samples
        .iter()
        .max_by(|a, b| a.d3_m.total_cmp(&b.d3_m))
        .map(|s| s.sat)
        .expect("non-empty");
    let (wr, wac2) = group.weights();
    let mut per_sat: BTreeMap<Sat, (f64, usize)> = BTreeMap::new();
    let mut sum2 = 0.0;
    let mut orbit2 = 0.0;
    let mut sisre: Vec<f64> = Vec::with_capacity(stats.samples.len());
    for (s, rc) in stats.samples.iter().zip(&stats.radial_clock_resid_m) {
        let e2 = rc.powi(2) + wac2 * (s.along_m.powi(2) + s.cross_m.powi(2));
        sisre.push(e2.sqrt());
        orbit2 += (wr * s.radial_m).powi(2) + wac2 * (s.along_m.powi(2) + s.cross_m.powi(2));
        sum2 += e2;
        let e = per_sat.entry(s.sat).or_insert((0.0, 0));
        e.0 += e2;
        e.1 += 1;
    }
    let n = stats.samples.len();
    let mut sat_rms: Vec<f64> = per_sat
        .values()
        .map(|(s, k)| (s / *k as f64).sqrt())
        .collect();
    Some(Figures {
        n,
        sats: per_sat.len(),
        missing: stats.missing,
        median_m: median(&mut d3.clone()),
        p95_m: percentile(&mut d3.clone(), 0.95),
        max_m: percentile(&mut d3, 1.0),
        worst,
        radial_mean_m: stats.samples.iter().map(|s| s.radial_m).sum::<f64>() / n as f64,
        clock_std_ns: std_dev(&stats.clock_resid_s) * 1e9,
        sisre_rms_m: (sum2 / n as f64).sqrt(),
        sisre_p95_m: percentile(&mut sisre, 0.95),
        sisre_sat_median_m: median(&mut sat_rms),
        sisre_orbit_rms_m: (orbit2 / n as f64).sqrt(),
    })
}

fn print_table() {
    println!(
        "{:<16} {:>6} {:>4} {:>5} {:>8} {:>8} {:>8} {:>5} {:>8} {:>9} {:>9} {:>9} {:>9}",
        "system",
        "n",
        "sats",
        "miss",
        "med3D_m",
        "p95_m",
        "max_m",
        "worst",
        "rad_m",
        "clkstd_ns",
        "SISRE_m",
        "SISREsat",
        "SISREorb"
    );
}

fn report(group: Group) -> Figures {
    print_table();
    let f = figures(group);
    println!(
        "{:<16} {:>6} {:>4} {:>5} {:>8.3} {:>8.3} {:>8.3} {:>5} {:>8.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3}",
        group.name(),
        f.n,
        f.sats,
        f.missing,
        f.median_m,
        f.p95_m,
        f.max_m,
        f.worst.to_string(),
        f.radial_mean_m,
        f.clock_std_ns,
        f.sisre_rms_m,
        f.sisre_sat_median_m,
        f.sisre_orbit_rms_m
    );
    // Every group must be compared at nearly every SP3 sample (a few unhealthy or unannounced
    // satellites may be missing).
    assert!(
        f.missing * 10 < f.n,
        "{}: {} of {} samples without an ephemeris",
        group.name(),
        f.missing,
        f.n + f.missing
    );
    f
}

#[test]
fn orbits_gps_vs_sp3() {
    const MEDIAN_MAX_M: f64 = 2.0;
    const MAX_M: f64 = 5.0;
    const CLOCK_STD_MAX_NS: f64 = 3.0;
    let f = report(Group::Gps);
    assert!(f.median_m <= MEDIAN_MAX_M, "{f:?}");
    assert!(f.max_m <= MAX_M, "{f:?}");
    assert!(f.clock_std_ns <= CLOCK_STD_MAX_NS, "{f:?}");
}

#[test]
fn orbits_galileo_vs_sp3() {
    const MEDIAN_MAX_M: f64 = 1.2;
    const MAX_M: f64 = 2.5;
    const CLOCK_STD_MAX_NS: f64 = 1.5;
    let f = report(Group::Galileo);
    assert!(f.median_m <= MEDIAN_MAX_M, "{f:?}");
    assert!(f.max_m <= MAX_M, "{f:?}");
    assert!(f.clock_std_ns <= CLOCK_STD_MAX_NS, "{f:?}");
}

#[test]
fn orbits_beidou_meo_vs_sp3() {
    const MEDIAN_MAX_M: f64 = 2.0;
    let f = report(Group::BeidouMeo);
    assert!(f.median_m <= MEDIAN_MAX_M, "{f:?}");
}

#[test]
fn orbits_beidou_igso_vs_sp3() {
    // No acceptance figure: a sanity bound (broadcast IGSO orbits are good to a few metres).
    const MEDIAN_MAX_M: f64 = 10.0;
    let f = report(Group::BeidouIgso);
    assert!(f.median_m <= MEDIAN_MAX_M, "{f:?}");
}

#[test]
fn orbits_glonass_vs_sp3() {
    const MEDIAN_MAX_M: f64 = 3.5;
    const MAX_M: f64 = 8.0;
    let f = report(Group::Glonass);
    assert!(f.median_m <= MEDIAN_MAX_M, "{f:?}");
    assert!(f.max_m <= MAX_M, "{f:?}");
}

#[test]
fn orbits_qzss_vs_sp3() {
    // No acceptance figure: a sanity bound.
    const MEDIAN_MAX_M: f64 = 5.0;
    let f = report(Group::Qzss);
    assert!(f.median_m <= MEDIAN_MAX_M, "{f:?}");
}

/// Interpolation check: drop every other SP3 epoch (10-min spacing), interpolate at the dropped
/// epochs, compare with the dropped values. 11-point Lagrange on 10-min GNSS orbits is good to
/// ~1 cm (MEO); linear clocks over 10 min to a few 0.1 ns.
#[test]
fn orbits_sp3_interpolation_at_dropped_epochs() {
    const POS_MAX_M: f64 = 0.05;
    const POS_MEDIAN_MAX_M: f64 = 0.01;
    const CLOCK_MEDIAN_MAX_S: f64 = 0.3e-9;
    let path = data_dir().join("rinex/COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz");
    let bytes = obs::read_decompressed(&path).expect("SP3 reads");
    let text = String::from_utf8(bytes).expect("SP3 is ASCII");
    let mut kept = String::new();
    let mut epoch = -1i64;
    for line in text.lines() {
        if line.starts_with('*') {
            epoch += 1;
        }
        if epoch < 0 || epoch % 2 == 0 || line.starts_with("EOF") {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    let full = obs::sp3::read(text.as_bytes()).expect("full SP3");
    let half = obs::sp3::read(kept.as_bytes()).expect("decimated SP3");
    assert_eq!(half.epochs.len(), 145);
    let interp = PreciseOrbits::new(&half, pvt::PRECISE_DEFAULT_NODES);
    let mut pos_err = Vec::new();
    let mut clk_err = Vec::new();
    for (k, &t) in full.epochs.iter().enumerate().filter(|(k, _)| k % 2 == 1) {
        for sat in full
            .satellites()
            .filter(|s| s.system != Constellation::BeiDou || s.prn > 5)
        {
            let Some(truth) = full.series(sat).map(|s| s[k]) else {
                continue;
            };
            let (Some(p), Ok(st)) = (truth.pos_m, interp.state(sat, t)) else {
                continue;
            };
            pos_err.push(pvt::distance_m(p, st.pos_ecef_m));
            if let Some(c) = truth.clock_s {
                // Compare clocks without the relativistic term the state adds.
                clk_err.push((st.clock_s - st.relativistic_s - c).abs());
            }
        }
    }
    let n = pos_err.len();
    let max = percentile(&mut pos_err, 1.0);
    let med = median(&mut pos_err);
    let clk_med = median(&mut clk_err);
    println!(
        "SP3 interpolation at {n} dropped samples: position median {:.4} m, max {:.4} m; clock median {:.3} ns",
        med,
        max,
        clk_med * 1e9
    );
    assert!(n > 10_000, "{n}");
    assert!(
        med < POS_MEDIAN_MAX_M && max < POS_MAX_M,
        "median {med} max {max}"
    );
    assert!(clk_med < CLOCK_MEDIAN_MAX_S, "{clk_med}");
}

/// Galileo group delays, cross-checked between the two messages: the E1 single-frequency clock
/// is dt_I/NAV - BGD(E1,E5b) from I/NAV and dt_F/NAV - BGD(E1,E5a) from F/NAV; both describe
/// the same signal and must agree. Measured: std 0.18 ns over satellites and epochs, and a
/// common offset of -0.64 ns (the broadcast I/NAV and F/NAV clock pairs do not close exactly
/// with the BGDs; with the BGD sign flipped, E14 and E33 at 12:00 would differ by -1.5 ns
/// instead of -0.6 ns).
#[test]
fn orbits_galileo_e1_clock_same_from_inav_and_fnav() {
    const STD_MAX_NS: f64 = 0.5;
    const MEDIAN_MAX_NS: f64 = 1.0;
    let dir = data_dir().join("rinex");
    let nav = obs::nav::read(
        obs::open_decompressed(&dir.join("BRDC00IGS_R_20230010000_01D_MN.rnx.gz")).expect("open"),
    )
    .expect("read");
    let mut store = EphemerisStore::new();
    store.extend(&nav.ephemerides);
    let e1 = Selection {
        signals: Some(Signals::single(Band::E1)),
        allow_unhealthy: false,
    };
    let fnav = Selection {
        signals: Some(Signals::pair(Band::E1, Band::E5a)),
        allow_unhealthy: false,
    };
    let mut diffs = Vec::new();
    let t0 = obs::Epoch::parse_iso8601("2023-01-01T00:30:00", obs::TimeSystem::Gpst).expect("t");
    let sats: Vec<Sat> = store
        .satellites()
        .filter(|s| s.system == Constellation::Galileo)
        .collect();
    for step in 0..46 {
        let t = t0.add_ns(step * 1800 * obs::time::NS_PER_S);
        for &sat in &sats {
            let (Ok(i), Ok(f)) = (store.state(sat, t, e1), store.select(sat, t, fnav)) else {
                continue;
            };
            let obs::nav::Ephemeris::Kepler(k) = f else {
                continue;
            };
            let f_state = pvt::ephemeris_state(f, t);
            let f_e1 = f_state.clock_s
                + pvt::group_delay_s(k, Signals::single(Band::E1)).expect("F/NAV E1");
            diffs.push(i.clock_s - f_e1);
        }
    }
    let s = std_dev(&diffs) * 1e9;
    let m = median(&mut diffs.clone()) * 1e9;
    println!(
        "Galileo E1 clock, I/NAV vs F/NAV: {} samples, median {m:.3} ns, std {s:.3} ns",
        diffs.len()
    );
    assert!(diffs.len() > 500);
    assert!(
        s < STD_MAX_NS && m.abs() < MEDIAN_MAX_NS,
        "median {m} std {s}"
    );
}

/// The engine's broadcast σ_SIS per constellation and BeiDou orbit type
/// ([`SisSigma::broadcast_default`]) against the measured SISRE of the broadcast orbits and
/// clocks, with two analysis centres as references (CODE has no BeiDou GEO; WUM does): the σ
/// must cover the RMS against either, and not exceed the larger by more than half (a table that
/// stopped following the measurement fails either way). `--nocapture` prints the table of
/// docs/algorithms/orbits.md.
#[test]
fn broadcast_sis_sigma_table_follows_the_measured_sisre() {
    let table = SisSigma::broadcast_default();
    println!(
        "{:<16} {:>6} {:>9} {:>9} {:>6} {:>9} {:>9} {:>9}",
        "group", "n_COD", "rms_COD", "p95_COD", "n_WUM", "rms_WUM", "p95_WUM", "sigma_m"
    );
    for group in [
        Group::Gps,
        Group::Glonass,
        Group::Galileo,
        Group::BeidouMeo,
        Group::BeidouIgso,
        Group::BeidouGeo,
        Group::Qzss,
    ] {
        let cod = figures_against(Reference::Cod, group);
        let wum = figures_against(Reference::Wum, group);
        let (sat, pos) = match group {
            Group::Gps => (Sat::new(Constellation::Gps, 1), [0.0, 0.0, 26.6e6]),
            Group::Glonass => (Sat::new(Constellation::Glonass, 1), [0.0, 0.0, 25.5e6]),
            Group::Galileo => (Sat::new(Constellation::Galileo, 1), [0.0, 0.0, 29.6e6]),
            Group::BeidouMeo => (Sat::new(Constellation::BeiDou, 20), [0.0, 0.0, 27.9e6]),
            Group::BeidouIgso => (Sat::new(Constellation::BeiDou, 7), [0.0, 0.0, 42.2e6]),
            Group::BeidouGeo => (Sat::new(Constellation::BeiDou, 2), [42.2e6, 0.0, 0.0]),
            Group::Qzss => (Sat::new(Constellation::Qzss, 2), [0.0, 0.0, 42.2e6]),
        };
        let sigma_m = table.for_line(sat, pos);
        let cell = |f: &Option<Figures>| match f {
            Some(f) => format!("{:>6} {:>9.3} {:>9.3}", f.n, f.sisre_rms_m, f.sisre_p95_m),
            None => format!("{:>6} {:>9} {:>9}", 0, "-", "-"),
        };
        println!(
            "{:<16} {} {} {:>9.2}",
            group.name(),
            cell(&cod),
            cell(&wum),
            sigma_m
        );
        let measured: Vec<f64> = [&cod, &wum]
            .iter()
            .filter_map(|f| f.as_ref().filter(|f| f.n >= 200).map(|f| f.sisre_rms_m))
            .collect();
        assert!(!measured.is_empty(), "{}: not measured", group.name());
        let worst = measured.iter().copied().fold(0.0, f64::max);
        assert!(
            sigma_m >= 0.97 * worst && sigma_m <= 1.5 * worst,
            "{}: σ_SIS {sigma_m} m against a measured SISRE RMS of {measured:?} m",
            group.name()
        );
    }
}
