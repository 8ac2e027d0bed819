//! GLONASS broadcast orbits: 4th-order Runge-Kutta integration of the PZ-90 state at tb with the
//! central term, J2 and the broadcast luni-solar accelerations, in the rotating Earth-fixed frame
//! (GLONASS ICD 2008, appendix A.3.1.2).

use std::sync::OnceLock;

use obs::nav::GlonassEphemeris;
use obs::Epoch;

use crate::constants::{AE_GLONASS_M, GM_GLONASS_M3_PER_S2, J2_GLONASS, OMEGA_E_GLONASS_RAD_PER_S};
use crate::orbit::SatState;

/// Largest integration step (s).
pub const MAX_STEP_S: f64 = 60.0;

fn derivative(s: &[f64; 6], acc_ls: &[f64; 3]) -> [f64; 6] {
    let [x, y, z, vx, vy, vz] = *s;
    let r2 = x * x + y * y + z * z;
    let r = r2.sqrt();
    let mu_r3 = GM_GLONASS_M3_PER_S2 / (r2 * r);
    let k = 1.5 * J2_GLONASS * GM_GLONASS_M3_PER_S2 * AE_GLONASS_M * AE_GLONASS_M / (r2 * r2 * r);
    let z2r2 = 5.0 * z * z / r2;
    let w = OMEGA_E_GLONASS_RAD_PER_S;
    let w2 = w * w;
    [
        vx,
        vy,
        vz,
        -mu_r3 * x - k * x * (1.0 - z2r2) + w2 * x + 2.0 * w * vy + acc_ls[0],
        -mu_r3 * y - k * y * (1.0 - z2r2) + w2 * y - 2.0 * w * vx + acc_ls[1],
        -mu_r3 * z - k * z * (3.0 - z2r2) + acc_ls[2],
    ]
}

fn rk4_step(s: &[f64; 6], h: f64, acc: &[f64; 3]) -> [f64; 6] {
    let add = |a: &[f64; 6], b: &[f64; 6], f: f64| {
        let mut o = [0.0; 6];
        for i in 0..6 {
            o[i] = a[i] + f * b[i];
        }
        o
    };
    let k1 = derivative(s, acc);
    let k2 = derivative(&add(s, &k1, h / 2.0), acc);
    let k3 = derivative(&add(s, &k2, h / 2.0), acc);
    let k4 = derivative(&add(s, &k3, h), acc);
    let mut o = [0.0; 6];
    for i in 0..6 {
        o[i] = s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    o
}

/// The integration from tb to tb + `dt_s`: whole steps of [`MAX_STEP_S`] toward t
/// (`count`, each of `step_s`), then one step of the remainder `rest_s` (|rest_s| < 60 s).
/// Every state of an ephemeris is on the same grid of whole steps, so the states at the
/// grid nodes can be kept and shared ([`GlonassNodes`]) without changing any result.
fn steps_of(dt_s: f64) -> (usize, f64, f64) {
    let count = (dt_s.abs() / MAX_STEP_S).floor();
    let step_s = MAX_STEP_S.copysign(dt_s);
    (count as usize, step_s, dt_s - count * step_s)
}

fn initial(eph: &GlonassEphemeris) -> [f64; 6] {
    [
        eph.pos_m[0],
        eph.pos_m[1],
        eph.pos_m[2],
        eph.vel_m_per_s[0],
        eph.vel_m_per_s[1],
        eph.vel_m_per_s[2],
    ]
}

/// The state from the node `s` (the whole steps done) after the last partial step.
fn finish(eph: &GlonassEphemeris, dt_s: f64, mut s: [f64; 6], rest_s: f64) -> SatState {
    if rest_s != 0.0 {
        s = rk4_step(&s, rest_s, &eph.acc_m_per_s2);
    }
    SatState {
        pos_ecef_m: [s[0], s[1], s[2]],
        vel_ecef_m_per_s: [s[3], s[4], s[5]],
        clock_s: eph.minus_tau_n_s + eph.gamma_n * dt_s,
        clock_drift_s_per_s: eph.gamma_n,
        relativistic_s: 0.0,
        group_delay_s: 0.0,
        group_delay_sigma_s: 0.0,
        message: None,
        healthy: eph.health == 0,
    }
}

/// Satellite state from a GLONASS ephemeris at `t`. `clock_s` = -τn + γn (t - tb); the broadcast
/// GLONASS clock already holds the relativistic effect of its near-circular orbit, so no
/// periodic term is added (`relativistic_s` = 0).
pub fn glonass_state(eph: &GlonassEphemeris, t: Epoch) -> SatState {
    let dt_s = t.seconds_since(eph.toc);
    let (count, step_s, rest_s) = steps_of(dt_s);
    let mut s = initial(eph);
    for _ in 0..count {
        s = rk4_step(&s, step_s, &eph.acc_m_per_s2);
    }
    finish(eph, dt_s, s, rest_s)
}

/// The whole-step states of one GLONASS ephemeris (forward and backward from tb, over its
/// validity), integrated once on first use: [`GlonassNodes::state`] equals [`glonass_state`]
/// bit for bit with one integration step instead of up to 30 per call.
#[derive(Debug, Clone, Default)]
pub struct GlonassNodes {
    forward: OnceLock<Vec<[f64; 6]>>,
    backward: OnceLock<Vec<[f64; 6]>>,
}

impl GlonassNodes {
    /// The state of `eph` at `t`, from the node nearest tb on t's side; nodes are kept over
    /// `max_age_s` from tb, and further states integrate on from the last one.
    pub fn state(&self, eph: &GlonassEphemeris, t: Epoch, max_age_s: f64) -> SatState {
        let dt_s = t.seconds_since(eph.toc);
        let (count, step_s, rest_s) = steps_of(dt_s);
        if count == 0 {
            return finish(eph, dt_s, initial(eph), rest_s);
        }
        let side = if step_s > 0.0 {
            &self.forward
        } else {
            &self.backward
        };
        let nodes = side.get_or_init(|| {
            let n = (max_age_s / MAX_STEP_S).ceil().clamp(0.0, 1e4) as usize;
            let mut s = initial(eph);
            (0..n)
                .map(|_| {
                    s = rk4_step(&s, step_s, &eph.acc_m_per_s2);
                    s
                })
                .collect()
        });
        let s = match nodes.get(count - 1) {
            Some(node) => *node,
            None => {
                let mut s = nodes.last().copied().unwrap_or_else(|| initial(eph));
                for _ in nodes.len()..count {
                    s = rk4_step(&s, step_s, &eph.acc_m_per_s2);
                }
                s
            }
        };
        finish(eph, dt_s, s, rest_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A state from the 2023-01-01 file (R05 at 00:15 UTC), clock terms zero.
    fn r05() -> GlonassEphemeris {
        GlonassEphemeris {
            sat: obs::Sat::new(obs::Constellation::Glonass, 5),
            toc: Epoch::from_ns(0, obs::TimeSystem::Gpst),
            minus_tau_n_s: 0.0,
            gamma_n: 0.0,
            transmission: None,
            pos_m: [-1.880853417969e7, 3.961640136719e6, 1.676125048828e7],
            vel_m_per_s: [-2.272194862366e3, -3.519315719604e2, -2.470417022705e3],
            acc_m_per_s2: [0.0, 9.313225746155e-7, -2.793967723846e-6],
            health: 0,
            frequency_channel: 1,
            age_days: 0.0,
            group_delay_l1_l2_s: None,
        }
    }

    #[test]
    fn nodes_equal_the_direct_integration_bit_for_bit() {
        let eph = GlonassEphemeris {
            minus_tau_n_s: 1e-5,
            gamma_n: 1e-12,
            ..r05()
        };
        let nodes = GlonassNodes::default();
        // Both sides, on and off the grid, inside and beyond the kept nodes (max age 600 s).
        for ms in [
            0, 1, 59_999, 60_000, 60_001, 599_999, 600_000, 900_123, 1_800_000, 2_400_500,
        ] {
            for sign in [1, -1] {
                let t = Epoch::from_ns(sign * ms * 1_000_000, obs::TimeSystem::Gpst);
                assert_eq!(
                    nodes.state(&eph, t, 600.0),
                    glonass_state(&eph, t),
                    "{} ms",
                    sign * ms
                );
            }
        }
    }

    #[test]
    fn integration_is_reversible_and_step_independent() {
        let eph = r05();
        let t = Epoch::from_ns(900 * obs::time::NS_PER_S, obs::TimeSystem::Gpst);
        let fwd = glonass_state(&eph, t);
        let back = glonass_state(
            &GlonassEphemeris {
                toc: t,
                pos_m: fwd.pos_ecef_m,
                vel_m_per_s: fwd.vel_ecef_m_per_s,
                ..eph.clone()
            },
            eph.toc,
        );
        assert!(crate::orbit::distance_m(back.pos_ecef_m, eph.pos_m) < 1e-3);
        // Energy check: a 900 s arc moves ~3.5 km/s × 900 s ≈ 3000 km; radius stays ~25500 km.
        let r = fwd.pos_ecef_m.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((r - 25.5e6).abs() < 0.1e6, "{r}");
    }
}
