//! Solves one epoch from prepared ranges: satellite positions, corrected pseudoranges and
//! their σ go in; position, receiver clocks, σ east/north/up and the protection levels come
//! out. The geometry is synthetic, around a known receiver position (TLSE, 2024-01-01), so the
//! output can be checked against the truth.
//!
//! `cargo run --release -p pvt --example solve_epoch -- [NOISE_SEED]`
//!
//! Without a seed the ranges are exact (the solution is the truth to well below a millimetre);
//! with one, Gaussian noise of each line's σ is added. Output (the test `tests/examples.rs`
//! reads these lines):
//!
//! ```text
//! truth ecef_m 4627851.5910 119640.3820 4372993.7620 clocks_m 3000.0000 3004.5000
//! lines 14 groups 2 noise none
//! line 0 group 0 sat_ecef_m 15276409.5174 1310363.8796 21687504.6688 range_m 20364774.3416 sigma_m 0.154043
//! ...
//! solution ecef_m 4627851.5910 119640.3820 4372993.7620 clocks_m 3000.0000 3004.5000 iterations 5
//! error_enu_m 0.000001 0.000000 0.000024
//! sigma_enu_m 0.1243 0.1220 0.2431
//! hpl_m 0.7818 vpl_m 1.2957
//! dop gdop 1.6371 pdop 1.2730 hdop 0.7074 vdop 1.0584
//! test statistic 0.0000 threshold 39.3407 dof 9 excluded none
//! ```

use pvt::corrections::corrected_range_m;
use pvt::geodesy::{ecef_to_enu, ecef_to_geodetic, enu_rotation};
use pvt::{solve, Line, NoDelays, SolverConfig};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// TLSE marker on 2024-01-01 (ECEF, m; shared data `truth/`).
const RECEIVER_ECEF_M: [f64; 3] = [4_627_851.591, 119_640.382, 4_372_993.762];
/// Receiver clock offsets of the GPS and Galileo clock groups (m).
const CLOCKS_M: [f64; 2] = [3000.0, 3004.5];
/// (clock group, orbit radius m, azimuth deg, elevation deg) of each line of sight.
const SKY: [(usize, f64, f64, f64); 14] = [
    (0, 26_560e3, 10.0, 75.0),
    (0, 26_560e3, 60.0, 35.0),
    (0, 26_560e3, 115.0, 18.0),
    (0, 26_560e3, 170.0, 50.0),
    (0, 26_560e3, 220.0, 12.0),
    (0, 26_560e3, 265.0, 40.0),
    (0, 26_560e3, 310.0, 22.0),
    (0, 26_560e3, 345.0, 58.0),
    (1, 29_600e3, 30.0, 20.0),
    (1, 29_600e3, 95.0, 62.0),
    (1, 29_600e3, 150.0, 28.0),
    (1, 29_600e3, 200.0, 80.0),
    (1, 29_600e3, 250.0, 15.0),
    (1, 29_600e3, 330.0, 33.0),
];

/// σ of a smoothed range at an elevation (m): 0.15 m at zenith, growing to the horizon.
fn sigma_m(elevation_rad: f64) -> f64 {
    0.15 + 0.6 * (-elevation_rad.to_degrees() / 15.0).exp()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed = std::env::args()
        .nth(1)
        .map(|s| s.parse::<u64>())
        .transpose()?;
    let mut rng = seed.map(rand_chacha::ChaCha8Rng::seed_from_u64);

    // Prepare the lines: a satellite on each direction at its orbit radius, taken as its
    // position at transmit time; the range is the Earth-rotation-corrected geometric range plus
    // the receiver clock (satellite clock, group delays, troposphere and ionosphere already
    // removed, as the solver expects).
    let rx = RECEIVER_ECEF_M;
    let at = ecef_to_geodetic(rx);
    let r = enu_rotation(at.lat_rad, at.lon_rad);
    let mut lines = Vec::new();
    for (group, radius_m, az_deg, el_deg) in SKY {
        let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
        let enu = [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()];
        // ECEF direction = Rᵀ enu; then |rx + s dir| = radius.
        let dir: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| r[j][i] * enu[j]).sum());
        let b: f64 = (0..3).map(|i| rx[i] * dir[i]).sum();
        let rx2: f64 = rx.iter().map(|v| v * v).sum();
        let s = -b + (b * b - rx2 + radius_m * radius_m).sqrt();
        let sat: [f64; 3] = std::array::from_fn(|i| rx[i] + s * dir[i]);
        let sigma = sigma_m(el);
        let noise_m = match rng.as_mut() {
            Some(rng) => sigma * Distribution::<f64>::sample(&StandardNormal, rng),
            None => 0.0,
        };
        lines.push(Line {
            clock_group: group,
            sat_pos_ecef_m: sat,
            range_m: corrected_range_m(rx, sat) + CLOCKS_M[group] + noise_m,
            sigma_m: sigma,
        });
    }

    let solution = solve(&lines, 2, &NoDelays, None, &SolverConfig::default(), None)?;

    let xyz = |p: [f64; 3]| format!("{:.4} {:.4} {:.4}", p[0], p[1], p[2]);
    println!(
        "truth ecef_m {} clocks_m {:.4} {:.4}",
        xyz(rx),
        CLOCKS_M[0],
        CLOCKS_M[1]
    );
    let noise = seed.map_or("none".to_string(), |s| format!("seed {s}"));
    println!("lines {} groups 2 noise {noise}", lines.len());
    for (i, l) in lines.iter().enumerate() {
        println!(
            "line {i} group {} sat_ecef_m {} range_m {:.4} sigma_m {:.6}",
            l.clock_group,
            xyz(l.sat_pos_ecef_m),
            l.range_m,
            l.sigma_m
        );
    }
    let clocks: Vec<String> = solution
        .clocks_m
        .iter()
        .map(|c| c.map_or("none".to_string(), |c| format!("{c:.4}")))
        .collect();
    println!(
        "solution ecef_m {} clocks_m {} iterations {}",
        xyz(solution.pos_ecef_m),
        clocks.join(" "),
        solution.iterations
    );
    let d: [f64; 3] = std::array::from_fn(|i| solution.pos_ecef_m[i] - rx[i]);
    let e = ecef_to_enu(at, d);
    println!("error_enu_m {:.6} {:.6} {:.6}", e[0], e[1], e[2]);
    println!("sigma_enu_m {}", xyz(solution.sigma_enu_m()));
    println!("hpl_m {:.4} vpl_m {:.4}", solution.hpl_m, solution.vpl_m);
    println!(
        "dop gdop {:.4} pdop {:.4} hdop {:.4} vdop {:.4}",
        solution.gdop, solution.pdop, solution.hdop, solution.vdop
    );
    let t = solution.test;
    println!(
        "test statistic {:.4} threshold {} dof {} excluded {}",
        t.statistic,
        t.threshold
            .map_or("none".to_string(), |x| format!("{x:.4}")),
        t.dof,
        solution
            .excluded
            .map_or("none".to_string(), |i| i.to_string())
    );
    Ok(())
}
