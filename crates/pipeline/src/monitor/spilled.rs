//! The residuals of a monitor run kept on disk, one spill per satellite.

use std::collections::BTreeMap;

use obs::{Constellation, Epoch, Sat, TimeSystem};
use pvt::monitor::{correlation_samples, model_at, Residual};
use stochastic::ModelParams;

use crate::spill::{Packer, Spill, SpillReader, Unpacker};

/// Bytes of one spilled residual ([`pack`]).
const RECORD_BYTES: usize = 80;

/// One residual as a spill record, numbered `seq` in the order computed. Only what the summary
/// and the plots read is kept (the CSV is written as the residuals are computed).
fn pack(seq: u64, r: &Residual) -> [u8; RECORD_BYTES] {
    let mut b = [0u8; RECORD_BYTES];
    let system = u8::try_from(r.sat.system.index()).unwrap_or(u8::MAX);
    Packer::new(&mut b)
        .u64(seq)
        .i64(r.time.gpst_ns())
        .u8(system)
        .u8(r.sat.prn)
        .u8(u8::from(r.alarm))
        .u8(0)
        .u32(r.k)
        .f64(r.elevation_rad)
        .f64(r.azimuth_rad)
        .f64(r.residual_m)
        .f64(r.sigma_m)
        .f64(r.slow_share)
        .f64(r.sigma_smoothed_m)
        .f64(r.residual_nobias_m);
    b
}

/// The residual of a [`pack`]ed record (time in GPST), with its model correlation time at
/// epoch spacing `dt_s`.
fn unpack(
    b: &[u8; RECORD_BYTES],
    models: &BTreeMap<Constellation, Vec<ModelParams>>,
    dt_s: f64,
) -> (u64, Residual) {
    let mut u = Unpacker::new(b);
    let seq = u.u64();
    let time = Epoch::from_ns(u.i64(), TimeSystem::Gpst);
    let system = Constellation::ALL[usize::from(u.u8()) % Constellation::ALL.len()];
    let sat = Sat::new(system, u.u8());
    let alarm = u.u8() == 1;
    let _ = u.u8();
    let k = u.u32();
    let elevation_rad = u.f64();
    let azimuth_rad = u.f64();
    let residual_m = u.f64();
    let sigma_m = u.f64();
    let slow_share = u.f64();
    let sigma_smoothed_m = u.f64();
    let residual_nobias_m = u.f64();
    let model = model_at(models, system, elevation_rad);
    let r = Residual {
        time,
        sat,
        elevation_rad,
        azimuth_rad,
        k,
        residual_m,
        residual_nobias_m,
        sigma_m,
        sigma_smoothed_m,
        sigma_sis_m: 0.0,
        sigma_tropo_m: 0.0,
        sigma_iono_m: 0.0,
        sigma_clock_m: 0.0,
        clock_lines: 0,
        slow_share,
        correlation_samples: correlation_samples(model, sigma_smoothed_m, dt_s),
        alarm,
    };
    (seq, r)
}

/// The residuals of a run, kept on disk: one spill per satellite, records in time order and
/// numbered in the order computed. Memory: one buffer per satellite.
#[derive(Default)]
pub struct Spilled {
    by_sat: BTreeMap<Sat, Spill<RECORD_BYTES>>,
    /// Residuals spilled.
    pub count: u64,
    /// The earliest residual time.
    pub t0: Option<Epoch>,
}

impl Spilled {
    /// Spills one residual (residuals in the order computed).
    pub fn push(&mut self, r: &Residual) -> anyhow::Result<()> {
        let spill = match self.by_sat.entry(r.sat) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => e.insert(Spill::new()?),
        };
        spill.push(&pack(self.count, r))?;
        self.count += 1;
        self.t0 = Some(self.t0.map_or(r.time, |t| t.min(r.time)));
        Ok(())
    }

    /// Every residual in the order computed (time, then constellation, then line of sight).
    pub fn for_each(
        &mut self,
        models: &BTreeMap<Constellation, Vec<ModelParams>>,
        dt_s: f64,
        f: &mut dyn FnMut(&Residual),
    ) -> anyhow::Result<()> {
        use std::cmp::Reverse;
        let mut readers: Vec<SpillReader<RECORD_BYTES>> = self
            .by_sat
            .values_mut()
            .map(Spill::read)
            .collect::<anyhow::Result<_>>()?;
        let mut current: Vec<Option<Residual>> = vec![None; readers.len()];
        let mut next = std::collections::BinaryHeap::new();
        for (i, reader) in readers.iter_mut().enumerate() {
            if let Some(rec) = reader.next() {
                let (seq, r) = unpack(&rec?, models, dt_s);
                current[i] = Some(r);
                next.push(Reverse((seq, i)));
            }
        }
        while let Some(Reverse((_, i))) = next.pop() {
            if let Some(r) = current[i].take() {
                f(&r);
            }
            if let Some(rec) = readers[i].next() {
                let (seq, r) = unpack(&rec?, models, dt_s);
                current[i] = Some(r);
                next.push(Reverse((seq, i)));
            }
        }
        Ok(())
    }

    /// The residuals of `sat`, in time order.
    pub fn of_sat(
        &mut self,
        sat: Sat,
        models: &BTreeMap<Constellation, Vec<ModelParams>>,
        dt_s: f64,
        f: &mut dyn FnMut(&Residual),
    ) -> anyhow::Result<()> {
        if let Some(spill) = self.by_sat.get_mut(&sat) {
            for rec in spill.read()? {
                f(&unpack(&rec?, models, dt_s).1);
            }
        }
        Ok(())
    }

    /// The satellites with residuals.
    pub fn sats(&self) -> Vec<Sat> {
        self.by_sat.keys().copied().collect()
    }
}
