//! SP3 precise orbits: Lagrange interpolation of positions; clocks linear between the SP3
//! epochs, or from clock files ([`PreciseClocks`]) when given.

use std::collections::BTreeMap;

use obs::sp3::Sp3;
use obs::{Epoch, Sat};

use crate::orbit::antenna::SatelliteAntennas;
use crate::orbit::clocks::PreciseClocks;
use crate::orbit::signals::Signals;
use crate::orbit::store::MissingReason;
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
    clocks: Option<PreciseClocks>,
    antennas: Option<SatelliteAntennas>,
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
            clocks: None,
            antennas: None,
        }
    }

    /// The same orbits moved to the satellites' antenna phase centres (ANTEX offsets) for the
    /// signals asked for ([`PreciseOrbits::state_for`]): a satellite without an offset for
    /// them then has no state.
    pub fn with_antennas(mut self, antennas: SatelliteAntennas) -> PreciseOrbits {
        self.antennas = Some(antennas);
        self
    }

    /// Whether satellite antenna offsets are applied.
    pub fn has_antennas(&self) -> bool {
        self.antennas.is_some()
    }

    /// The same orbits with the clocks of clock files instead of the SP3 clocks: a satellite
    /// without a clock there (see [`PreciseClocks::clock`]) has no state, whatever the SP3 says.
    pub fn with_clocks(mut self, clocks: PreciseClocks) -> PreciseOrbits {
        self.clocks = Some(clocks);
        self
    }

    /// Whether the clocks come from clock files.
    pub fn has_clock_files(&self) -> bool {
        self.clocks.is_some()
    }

    /// Why [`PreciseOrbits::state`] has nothing for `sat` at `t`: the orbit first, then the
    /// clock files.
    pub fn why_missing(&self, sat: Sat, t: Epoch) -> MissingReason {
        if self.orbit(sat, t).is_err() {
            return MissingReason::OutsidePrecise;
        }
        if let Some(Err(reason)) = self.clocks.as_ref().map(|c| c.clock(sat, t)) {
            return reason;
        }
        match &self.antennas {
            Some(a) if !a.has_entry(sat, t) => MissingReason::NoAntennaOffset { entry: false },
            Some(_) => MissingReason::NoAntennaOffset { entry: true },
            None => MissingReason::OutsidePrecise,
        }
    }

    /// Satellites in the file.
    pub fn satellites(&self) -> impl Iterator<Item = Sat> + '_ {
        self.series.keys().copied()
    }

    /// State of `sat` at `t`: position and velocity from the Lagrange polynomial through the
    /// nearest `nodes` epochs (all with a position, inside the file's span), clock linear between
    /// the two bracketing epochs (or from the clock files, [`PreciseOrbits::with_clocks`]) plus
    /// the relativistic term -2 r·v/c² (SP3 and clock-file clocks exclude it).
    pub fn state(&self, sat: Sat, t: Epoch) -> Result<SatState, Error> {
        self.state_for(sat, t, None)
    }

    /// [`PreciseOrbits::state`] at the antenna phase centre of `signals` when antenna offsets
    /// are given ([`PreciseOrbits::with_antennas`]; the centre of mass without `signals` or
    /// without offsets). The clock and the relativistic term stay those of the centre of mass.
    pub fn state_for(
        &self,
        sat: Sat,
        t: Epoch,
        signals: Option<Signals>,
    ) -> Result<SatState, Error> {
        let (com, vel, k) = self.orbit(sat, t)?;
        let pos = match (&self.antennas, signals) {
            (Some(a), Some(s)) => a
                .phase_centre_m(sat, t, s, com)
                .ok_or(Error::NoAntennaOffset { sat, t })?,
            _ => com,
        };
        let (clock, drift) = match &self.clocks {
            Some(c) => c
                .clock(sat, t)
                .map_err(|_| Error::NoPreciseClock { sat, t })?,
            None => self.sp3_clock(sat, t, k)?,
        };
        let rel = relativistic_from_state_s(com, vel);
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

    /// Position and velocity at `t`, and the last SP3 epoch ≤ t.
    #[allow(clippy::type_complexity)]
    fn orbit(&self, sat: Sat, t: Epoch) -> Result<([f64; 3], [f64; 3], usize), Error> {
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
        Ok((pos, vel, k))
    }

    /// The SP3 clock: linear between epochs k and k+1 (or exactly at k).
    fn sp3_clock(&self, sat: Sat, t: Epoch, k: usize) -> Result<(f64, f64), Error> {
        let outside = || Error::OutsidePrecise { sat, t };
        let points = self.series.get(&sat).ok_or_else(outside)?;
        let tn = t.gpst_ns();
        let n = self.t_ns.len();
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
        Ok((clock, drift))
    }
}
