//! Keplerian broadcast orbits (IS-GPS-200 table 20-IV; Galileo OS SIS ICD §5.1.1; BeiDou ICD
//! §5.2.4 with the GEO rotation; QZSS and NavIC as GPS).

use obs::nav::{is_beidou_geo, KeplerEphemeris};
use obs::{Constellation, Epoch};

use crate::constants::{gm_m3_per_s2, omega_e_rad_per_s, relativistic_f};
use crate::orbit::SatState;

/// Solves Kepler's equation M = E - e sin E by Newton iteration (|ΔE| < 1e-14 rad).
pub fn eccentric_anomaly_rad(m_rad: f64, e: f64) -> f64 {
    let mut ecc = if e < 0.8 { m_rad } else { std::f64::consts::PI };
    for _ in 0..30 {
        let (s, c) = ecc.sin_cos();
        let d = (ecc - e * s - m_rad) / (1.0 - e * c);
        ecc -= d;
        if d.abs() < 1e-14 {
            break;
        }
    }
    ecc
}

/// Position and velocity in the orbit's working frame, before the BeiDou GEO rotation.
struct Kepler {
    pos: [f64; 3],
    vel: [f64; 3],
    ecc_anomaly_rad: f64,
    ecc_anomaly_rate: f64,
}

fn orbit(eph: &KeplerEphemeris, tk: f64, geo: bool) -> Kepler {
    let system = eph.sat.system;
    let mu = gm_m3_per_s2(system);
    let we = omega_e_rad_per_s(system);
    let a = eph.sqrt_a_sqrt_m * eph.sqrt_a_sqrt_m;
    let n = (mu / (a * a * a)).sqrt() + eph.delta_n_rad_per_s;
    let m = eph.m0_rad + n * tk;
    let e = eph.e;
    let ecc = eccentric_anomaly_rad(m, e);
    let (se, ce) = ecc.sin_cos();
    let one_m_ecos = 1.0 - e * ce;
    let root = (1.0 - e * e).sqrt();
    let nu = (root * se).atan2(ce - e);
    let phi = nu + eph.omega_rad;
    let (s2, c2) = (2.0 * phi).sin_cos();
    let du = eph.cus_rad * s2 + eph.cuc_rad * c2;
    let dr = eph.crs_m * s2 + eph.crc_m * c2;
    let di = eph.cis_rad * s2 + eph.cic_rad * c2;
    let u = phi + du;
    let r = a * one_m_ecos + dr;
    let i = eph.i0_rad + di + eph.idot_rad_per_s * tk;
    // Rates.
    let e_dot = n / one_m_ecos;
    let phi_dot = e_dot * root / one_m_ecos;
    let u_dot = phi_dot * (1.0 + 2.0 * (eph.cus_rad * c2 - eph.cuc_rad * s2));
    let r_dot = a * e * se * e_dot + 2.0 * phi_dot * (eph.crs_m * c2 - eph.crc_m * s2);
    let i_dot = eph.idot_rad_per_s + 2.0 * phi_dot * (eph.cis_rad * c2 - eph.cic_rad * s2);
    let (su, cu) = u.sin_cos();
    let xp = r * cu;
    let yp = r * su;
    let xp_dot = r_dot * cu - r * u_dot * su;
    let yp_dot = r_dot * su + r * u_dot * cu;
    // GEO: node in the inertial-like frame (no Earth rotation during tk); others: Earth-fixed.
    let (omega, omega_dot) = if geo {
        (
            eph.omega0_rad + eph.omega_dot_rad_per_s * tk - we * eph.toe_sow_s,
            eph.omega_dot_rad_per_s,
        )
    } else {
        (
            eph.omega0_rad + (eph.omega_dot_rad_per_s - we) * tk - we * eph.toe_sow_s,
            eph.omega_dot_rad_per_s - we,
        )
    };
    let (so, co) = omega.sin_cos();
    let (si, ci) = i.sin_cos();
    let x = xp * co - yp * ci * so;
    let y = xp * so + yp * ci * co;
    let z = yp * si;
    let vx = xp_dot * co - yp_dot * ci * so + yp * si * so * i_dot - omega_dot * y;
    let vy = xp_dot * so + yp_dot * ci * co - yp * si * co * i_dot + omega_dot * x;
    let vz = yp_dot * si + yp * ci * i_dot;
    Kepler {
        pos: [x, y, z],
        vel: [vx, vy, vz],
        ecc_anomaly_rad: ecc,
        ecc_anomaly_rate: e_dot,
    }
}

/// BeiDou GEO: rotate the working-frame state by -5° about X, then by Ω̇e tk about Z (BeiDou ICD
/// §5.2.4.12). The velocity includes the rotation rate of the second turn.
fn geo_rotate(k: &Kepler, tk: f64) -> ([f64; 3], [f64; 3]) {
    let we = omega_e_rad_per_s(Constellation::BeiDou);
    let (sx, cx) = (-5.0f64).to_radians().sin_cos();
    let rx = |v: [f64; 3]| [v[0], cx * v[1] + sx * v[2], -sx * v[1] + cx * v[2]];
    let (sz, cz) = (we * tk).sin_cos();
    let rz = |v: [f64; 3]| [cz * v[0] + sz * v[1], -sz * v[0] + cz * v[1], v[2]];
    let p1 = rx(k.pos);
    let v1 = rx(k.vel);
    let pos = rz(p1);
    let v2 = rz(v1);
    // d/dt Rz(we t) p = Rz v + we * [y', -x', 0] of the rotated position.
    let vel = [v2[0] + we * pos[1], v2[1] - we * pos[0], v2[2]];
    (pos, vel)
}

/// Satellite state from a Keplerian ephemeris at `t` (any time system; converted exactly).
/// `clock_s` is the polynomial plus the relativistic term, without group delay.
pub fn kepler_state(eph: &KeplerEphemeris, t: Epoch) -> SatState {
    let tk = t.seconds_since(eph.toe);
    let geo = eph.sat.system == Constellation::BeiDou && is_beidou_geo(eph.sat.prn);
    let k = orbit(eph, tk, geo);
    let (pos, vel) = if geo {
        geo_rotate(&k, tk)
    } else {
        (k.pos, k.vel)
    };
    let f = relativistic_f(eph.sat.system);
    let (se, ce) = k.ecc_anomaly_rad.sin_cos();
    let rel = f * eph.e * eph.sqrt_a_sqrt_m * se;
    let rel_rate = f * eph.e * eph.sqrt_a_sqrt_m * ce * k.ecc_anomaly_rate;
    let dt = t.seconds_since(eph.toc);
    SatState {
        pos_ecef_m: pos,
        vel_ecef_m_per_s: vel,
        clock_s: eph.clock_polynomial_s(t) + rel,
        clock_drift_s_per_s: eph.af1_s_per_s + 2.0 * eph.af2_s_per_s2 * dt + rel_rate,
        relativistic_s: rel,
        group_delay_s: 0.0,
        group_delay_sigma_s: 0.0,
        message: None,
        healthy: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kepler_equation_is_solved() {
        for &(m, e) in &[
            (0.0, 0.0),
            (1.0, 0.01),
            (3.0, 0.2),
            (-2.5, 0.7),
            (6.0, 0.85),
        ] {
            let ecc = eccentric_anomaly_rad(m, e);
            assert!((ecc - e * ecc.sin() - m).abs() < 1e-13, "m {m} e {e}");
        }
    }
}
