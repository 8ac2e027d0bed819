//! The signal-in-space error of precise products, measured as the disagreement of two analysis
//! centres on 2023-01-01 (issue 19): WUM (SP3 orbits, Lagrange, with its 30 s clock file) against
//! CODE (SP3 orbits and clocks), at every 5-min CODE epoch, per constellation.
//!
//! SISRE per sample = sqrt((w_r Δr - c Δt - m)² + w_ac² (Δa² + Δc²)) with the weights of
//! Montenbruck et al. (2015, GPS Solutions 19) as in `orbits_sp3.rs` (w_r 0.98; w_ac² 1/49 GPS,
//! 1/45 GLONASS, 1/61 Galileo, 1/54 BeiDou, 1/126 QZSS), m the median of w_r Δr - c Δt over the
//! system's satellites at the epoch (the two centres' clock datums differ; a receiver clock per
//! constellation absorbs it). Both centres refer to the centre of mass with the same IGS20
//! antenna offsets, so what the engine leaves out (no satellite antenna offset is applied,
//! docs/algorithms/orbits.md) is not in this figure. The difference of two products of similar
//! quality is √2 times either's own error: taking it whole as σ_SIS is conservative by that
//! factor. `SisSigma::precise_default` must not be below it. `--nocapture` prints the table.

use std::collections::BTreeMap;

use obs::{Constellation, Sat};
use pvt::engine::SisSigma;
use pvt::{PreciseClocks, PreciseOrbits};

use e2e::data_dir;

const C_M_PER_S: f64 = 299_792_458.0;

fn weights(sat: Sat) -> (f64, f64) {
    match sat.system {
        Constellation::Gps => (0.98, 1.0 / 49.0),
        Constellation::Glonass => (0.98, 1.0 / 45.0),
        Constellation::Galileo => (0.98, 1.0 / 61.0),
        Constellation::BeiDou => (0.98, 1.0 / 54.0),
        _ => (0.99, 1.0 / 126.0),
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[test]
fn precise_sis_sigma_covers_the_wum_cod_disagreement() {
    let dir = data_dir();
    let open = |p: &str| obs::open_decompressed(&dir.join(p)).expect("shared data file");
    let cod = obs::sp3::read(open("rinex/COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz")).expect("COD");
    let wum_sp3 =
        obs::sp3::read(open("products/WUM0MGXFIN_20230010000_01D_05M_ORB.SP3.gz")).expect("WUM");
    let wum_clk =
        obs::clk::read(open("products/WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz")).expect("CLK");
    let cod = PreciseOrbits::new(&cod, pvt::PRECISE_DEFAULT_NODES);
    let epochs: Vec<obs::Epoch> = wum_sp3.epochs.clone();
    let wum = PreciseOrbits::new(&wum_sp3, pvt::PRECISE_DEFAULT_NODES)
        .with_clocks(PreciseClocks::new(&[wum_clk]));
    // Per (system, epoch): (w_r Δr - c Δt, w_ac² (Δa² + Δc²)) per satellite.
    let mut samples: BTreeMap<(Constellation, usize), Vec<(f64, f64)>> = BTreeMap::new();
    for (k, &t) in epochs.iter().enumerate() {
        for sat in cod.satellites() {
            let (Ok(a), Ok(b)) = (cod.state(sat, t), wum.state(sat, t)) else {
                continue;
            };
            let p = a.pos_ecef_m;
            let v = a.vel_ecef_m_per_s;
            let d = [
                b.pos_ecef_m[0] - p[0],
                b.pos_ecef_m[1] - p[1],
                b.pos_ecef_m[2] - p[2],
            ];
            let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
            let unit = |x: [f64; 3]| {
                let n = dot(x, x).sqrt();
                [x[0] / n, x[1] / n, x[2] / n]
            };
            let cross = |x: [f64; 3], y: [f64; 3]| {
                [
                    x[1] * y[2] - x[2] * y[1],
                    x[2] * y[0] - x[0] * y[2],
                    x[0] * y[1] - x[1] * y[0],
                ]
            };
            let er = unit(p);
            let ec = unit(cross(p, v));
            let ea = cross(ec, er);
            let (wr, wac2) = weights(sat);
            let rc = wr * dot(d, er) - C_M_PER_S * (b.clock_s - a.clock_s);
            let ac = wac2 * (dot(d, ea).powi(2) + dot(d, ec).powi(2));
            samples.entry((sat.system, k)).or_default().push((rc, ac));
        }
    }
    let mut sums: BTreeMap<Constellation, (f64, usize)> = BTreeMap::new();
    for ((system, _), v) in &samples {
        if v.len() < 2 {
            continue;
        }
        let m = median(&mut v.iter().map(|x| x.0).collect::<Vec<_>>());
        let e = sums.entry(*system).or_default();
        for (rc, ac) in v {
            e.0 += (rc - m).powi(2) + ac;
            e.1 += 1;
        }
    }
    let table = SisSigma::precise_default();
    println!("system  samples  SISRE_rms_m  precise_default_m");
    for (system, (sum2, n)) in &sums {
        let rms = (sum2 / *n as f64).sqrt();
        println!("{system:?}  {n}  {rms:.3}  {:.3}", table.get(*system));
        assert!(rms.is_finite() && *n > 500, "{system:?}: {n} samples");
        assert!(
            table.get(*system) >= rms,
            "{system:?}: precise_default {} m below the measured {rms:.3} m",
            table.get(*system)
        );
    }
    for system in [
        Constellation::Gps,
        Constellation::Galileo,
        Constellation::BeiDou,
        Constellation::Glonass,
    ] {
        assert!(sums.contains_key(&system), "{system:?} compared");
    }
}
