//! Satellite antenna phase-centre offsets for precise orbits (`--antex`).
//!
//! Precise orbits (SP3) give the satellite's centre of mass; the range a receiver measures ends
//! at the transmit antenna's phase centre, and the precise clocks were estimated with the
//! analysis centre's antenna offsets (ANTEX) applied (docs/algorithms/orbits.md, "Antenna
//! offsets"). [`SatelliteAntennas::phase_centre_m`] moves the centre of mass to the phase centre
//! of the signals in use: the offsets of the ANTEX entry valid for the PRN at the time, per
//! frequency, combined as the codes are (iono-free: (γ o₁ − o₂)/(γ − 1), γ = (f₁/f₂)²),
//! in the nominal yaw-steering body frame (z to the Earth's centre, y along the solar-panel
//! axis e_z × e_sun, x = y × z, Montenbruck et al. 2015). Phase-centre variations are not
//! applied (below 2 cm within a GPS satellite's nadir range).

use std::collections::BTreeMap;

use obs::antex::AntexFile;
use obs::{Constellation, Epoch, Sat};

use crate::astro::sun_ecef_m;
use crate::orbit::signals::{Band, Signals};

/// One entry: validity (GPST ns, inclusive) and the offsets per ANTEX frequency code.
#[derive(Debug, Clone)]
struct Entry {
    from_ns: i64,
    until_ns: Option<i64>,
    offsets: Vec<(String, [f64; 3])>,
}

/// Satellite antenna offsets by PRN and time, from ANTEX files.
#[derive(Debug, Clone, Default)]
pub struct SatelliteAntennas {
    by_sat: BTreeMap<Sat, Vec<Entry>>,
}

impl SatelliteAntennas {
    /// The satellite entries of read ANTEX files (a later file's entry wins where two are
    /// valid at once).
    pub fn new(files: &[AntexFile]) -> SatelliteAntennas {
        let mut by_sat: BTreeMap<Sat, Vec<Entry>> = BTreeMap::new();
        for f in files {
            for a in &f.satellites {
                by_sat.entry(a.sat).or_default().push(Entry {
                    from_ns: a.valid_from.gpst_ns(),
                    until_ns: a.valid_until.map(|u| u.gpst_ns()),
                    offsets: a
                        .offsets
                        .iter()
                        .map(|o| (o.frequency.clone(), o.offset_m))
                        .collect(),
                });
            }
        }
        SatelliteAntennas { by_sat }
    }

    /// Number of PRNs with at least one entry.
    pub fn satellite_count(&self) -> usize {
        self.by_sat.len()
    }

    fn entry(&self, sat: Sat, t: Epoch) -> Option<&Entry> {
        let tn = t.gpst_ns();
        self.by_sat
            .get(&sat)?
            .iter()
            .rev()
            .find(|e| e.from_ns <= tn && e.until_ns.is_none_or(|u| tn <= u))
    }

    /// Whether an entry is valid for `sat` at `t`.
    pub fn has_entry(&self, sat: Sat, t: Epoch) -> bool {
        self.entry(sat, t).is_some()
    }

    /// The body-frame offset (x, y, z m) of `signals` for `sat` at `t`: one band's offset, or
    /// the iono-free combination of the pair's. `None` when no entry is valid then or the entry
    /// lacks a frequency of the signals.
    pub fn offset_body_m(&self, sat: Sat, t: Epoch, signals: Signals) -> Option<[f64; 3]> {
        let e = self.entry(sat, t)?;
        let of = |band: Band| {
            let code = antex_frequency(sat.system, band)?;
            e.offsets.iter().find(|(f, _)| *f == code).map(|(_, o)| *o)
        };
        let o1 = of(signals.first)?;
        let Some(b2) = signals.second else {
            return Some(o1);
        };
        let o2 = of(b2)?;
        let g = (signals.first.frequency_hz() / b2.frequency_hz()).powi(2);
        Some(std::array::from_fn(|i| (g * o1[i] - o2[i]) / (g - 1.0)))
    }

    /// The phase centre (ECEF m) of `signals` of `sat` at `t`, from its centre of mass
    /// `com_ecef_m`: the body-frame offset rotated by the nominal attitude. `None` as for
    /// [`SatelliteAntennas::offset_body_m`].
    pub fn phase_centre_m(
        &self,
        sat: Sat,
        t: Epoch,
        signals: Signals,
        com_ecef_m: [f64; 3],
    ) -> Option<[f64; 3]> {
        let o = self.offset_body_m(sat, t, signals)?;
        let [ex, ey, ez] = body_axes(com_ecef_m, sun_ecef_m(t));
        Some(std::array::from_fn(|i| {
            com_ecef_m[i] + o[0] * ex[i] + o[1] * ey[i] + o[2] * ez[i]
        }))
    }
}

/// The ANTEX frequency code of a band for a constellation: the system letter and the RINEX band
/// number (`G01`, `E05`, `C06`, `R02`, `J05`).
pub fn antex_frequency(system: Constellation, band: Band) -> Option<String> {
    let n = match band {
        Band::L1 | Band::E1 | Band::G1 => 1,
        Band::L2 | Band::B1I | Band::G2 => 2,
        Band::L5 | Band::E5a => 5,
        Band::E6 | Band::B3I => 6,
        Band::E5b | Band::B2I => 7,
    };
    Some(format!("{}{n:02}", system.letter()))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    (n.is_finite() && n > 0.0).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

/// The nominal yaw-steering axes [e_x, e_y, e_z] of a satellite at `pos_ecef_m` with the Sun
/// at `sun_ecef_m`: e_z to the Earth's centre, e_y = e_z × e_sun (normalised), e_x = e_y × e_z.
/// With the Sun on the z axis (e_y undefined) x and y are returned as zero: only z applies.
pub fn body_axes(pos_ecef_m: [f64; 3], sun_ecef_m: [f64; 3]) -> [[f64; 3]; 3] {
    let Some(ez) = unit([-pos_ecef_m[0], -pos_ecef_m[1], -pos_ecef_m[2]]) else {
        return [[0.0; 3]; 3];
    };
    let to_sun = unit(std::array::from_fn(|i| sun_ecef_m[i] - pos_ecef_m[i]));
    match to_sun.and_then(|s| unit(cross(ez, s)).filter(|_| norm(cross(ez, s)) > 1e-9)) {
        Some(ey) => [cross(ey, ez), ey, ez],
        None => [[0.0; 3], [0.0; 3], ez],
    }
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::astro::tests::epoch;

    fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
        let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (norm(a) * norm(b));
        d.clamp(-1.0, 1.0).acos().to_degrees()
    }

    #[test]
    fn body_axes_are_orthonormal_with_z_to_the_earth_and_x_towards_the_sun() {
        let pos = [15_000e3, 10_000e3, 18_000e3];
        let sun = sun_ecef_m(epoch(2023, 1, 1, 6));
        let [ex, ey, ez] = body_axes(pos, sun);
        for (a, b) in [(ex, ey), (ey, ez), (ez, ex)] {
            assert!(angle_deg(a, b).abs() - 90.0 < 1e-9);
        }
        for a in [ex, ey, ez] {
            assert!((norm(a) - 1.0).abs() < 1e-12);
        }
        assert!(angle_deg(ez, [-pos[0], -pos[1], -pos[2]]) < 1e-9);
        // The Sun lies in the x-z plane, on the +x side.
        let to_sun: [f64; 3] = std::array::from_fn(|i| sun[i] - pos[i]);
        assert!((angle_deg(ey, to_sun) - 90.0).abs() < 1e-9);
        assert!(angle_deg(ex, to_sun) < 90.0);
        // Right-handed.
        assert!(angle_deg(cross(ex, ey), ez) < 1e-9);
    }

    #[test]
    fn the_iono_free_offset_combines_the_bands_and_a_missing_band_is_none() {
        let text =
            "     1.4            M                                       ANTEX VERSION / SYST
                                                            END OF HEADER
                                                            START OF ANTENNA
BLOCK IIIA          G04                 G074      2018-109A TYPE / SERIAL NO
  2019    10    21     0     0    0.0000000                 VALID FROM
   G01                                                      START OF FREQUENCY
    -59.94     17.48   1179.80                              NORTH / EAST / UP
   G01                                                      END OF FREQUENCY
   G02                                                      START OF FREQUENCY
    -59.26     15.60    687.83                              NORTH / EAST / UP
   G02                                                      END OF FREQUENCY
                                                            END OF ANTENNA
";
        let atx = obs::antex::read(text.as_bytes()).expect("test value");
        let ant = SatelliteAntennas::new(&[atx]);
        let g04 = Sat::parse("G04").expect("test value");
        let t = epoch(2023, 1, 1, 0);
        // By hand: γ = (1575.42/1227.60)² = 1.646944; z = (1.646944·1.17980 − 0.68783)/0.646944
        // = 1.255235/0.646944 = 1.940252 m.
        let o = ant
            .offset_body_m(g04, t, Signals::pair(Band::L1, Band::L2))
            .expect("test value");
        assert!((o[2] - 1.940252).abs() < 1e-5, "{o:?}");
        let l1 = ant
            .offset_body_m(g04, t, Signals::single(Band::L1))
            .expect("test value");
        assert!((l1[2] - 1.1798).abs() < 1e-12);
        assert!(ant
            .offset_body_m(g04, t, Signals::pair(Band::L1, Band::L5))
            .is_none());
        assert!(ant
            .offset_body_m(g04, epoch(2019, 1, 1, 0), Signals::single(Band::L1))
            .is_none());
        // The phase centre is the z offset closer to the Earth (x, y rotate with the Sun).
        let com = [15_000e3, 10_000e3, 18_000e3];
        let pc = ant
            .phase_centre_m(g04, t, Signals::pair(Band::L1, Band::L2), com)
            .expect("test value");
        let moved = norm(std::array::from_fn(|i| pc[i] - com[i]));
        let full = norm(o);
        assert!((moved - full).abs() < 1e-6);
        assert!((norm(com) - norm(pc) - o[2]).abs() < 1e-3);
    }
}
