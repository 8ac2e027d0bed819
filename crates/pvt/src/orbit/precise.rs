//! SP3 precise orbits: Lagrange interpolation of positions, linear interpolation of clocks.

use std::collections::BTreeMap;

use obs::sp3::Sp3;
use obs::{Epoch, Sat};

use crate::orbit::{relativistic_from_state_s, SatState};
use crate::Error;

/// Default number of interpolation nodes (a 10th-order polynomial).
pub const DEFAULT_NODES: usize = 11;

/// Positions and clocks from SP3, ready for interpolation.
#[derive(Debug, Clone)]
pub struct PreciseOrbits {
    /// Epoch times in GPST ns.
    t_ns: Vec<i64>,
    series: BTreeMap<Sat, Vec<obs::sp3::Sp3Point>>,
    nodes: usize,
}

impl PreciseOrbits {
    /// From a read SP3 file, with `nodes` interpolation nodes (at least 2; 11 by default).
    pub fn new(sp3: &Sp3, nodes: usize) -> PreciseOrbits {
        let series = sp3
            .satellites()
            .filter_map(|s| sp3.series(s).map(|v| (s, v.to_vec())))
            .collect();
        PreciseOrbits {
            t_ns: sp3.epochs.iter().map(|e| e.gpst_ns()).collect(),
            series,
            nodes: nodes.max(2),
        }
    }

    /// Satellites in the file.
    pub fn satellites(&self) -> impl Iterator<Item = Sat> + '_ {
        self.series.keys().copied()
    }

    /// State of `sat` at `t`: position and velocity from the Lagrange polynomial through the
    /// nearest `nodes` epochs (all with a position, inside the file's span), clock linear between
    /// the two bracketing epochs plus the relativistic term -2 r·v/c² (SP3 clocks exclude it).
    pub fn state(&self, sat: Sat, t: Epoch) -> Result<SatState, Error> {
        let outside = || Error::OutsidePrecise { sat, t };
        let points = self.series.get(&sat).ok_or_else(outside)?;
        let tn = t.gpst_ns();
        let n = self.t_ns.len();
        if n < self.nodes || tn < self.t_ns[0] || tn > self.t_ns[n - 1] {
            return Err(outside());
        }
        // k: last epoch ≤ t.
        let k = self.t_ns.partition_point(|&x| x <= tn).saturating_sub(1);
        let half = self.nodes / 2;
        let start = k.saturating_sub(half.saturating_sub(1)).min(n - self.nodes);
        let window = start..start + self.nodes;
        let x: Vec<f64> = self.t_ns[window.clone()]
            .iter()
            .map(|&a| (a - tn) as f64 * 1e-9)
            .collect();
        let mut pos = [0.0; 3];
        let mut vel = [0.0; 3];
        for (j, i) in window.clone().enumerate() {
            let p = points[i].pos_m.ok_or_else(outside)?;
            // Lagrange basis l_j(0) and its derivative at 0 (nodes are relative to t).
            let mut l = 1.0;
            let mut dl = 0.0;
            for (m, &xm) in x.iter().enumerate() {
                if m == j {
                    continue;
                }
                let den = x[j] - xm;
                // d/dt of Π (t - xm)/(xj - xm) at t = 0.
                dl = dl * (-xm) / den + l / den;
                l *= -xm / den;
            }
            for a in 0..3 {
                pos[a] += l * p[a];
                vel[a] += dl * p[a];
            }
        }
        // Clock: linear between k and k+1 (or exactly at k).
        let c0 = points[k].clock_s.ok_or_else(outside)?;
        let (clock, drift) = if self.t_ns[k] == tn || k + 1 >= n {
            let drift = if k + 1 < n {
                points[k + 1]
                    .clock_s
                    .map(|c1| (c1 - c0) / ((self.t_ns[k + 1] - self.t_ns[k]) as f64 * 1e-9))
                    .unwrap_or(0.0)
            } else {
                0.0
            };
            (c0, drift)
        } else {
            let c1 = points[k + 1].clock_s.ok_or_else(outside)?;
            let span = (self.t_ns[k + 1] - self.t_ns[k]) as f64 * 1e-9;
            let drift = (c1 - c0) / span;
            (c0 + drift * (tn - self.t_ns[k]) as f64 * 1e-9, drift)
        };
        let rel = relativistic_from_state_s(pos, vel);
        Ok(SatState {
            pos_ecef_m: pos,
            vel_ecef_m_per_s: vel,
            clock_s: clock + rel,
            clock_drift_s_per_s: drift,
            relativistic_s: rel,
            group_delay_s: 0.0,
            group_delay_sigma_s: 0.0,
            message: None,
            healthy: true,
        })
    }
}
