//! The files of a scenario (docs/simulator.md): `sim.obs.rnx` (RINEX 3.05 observations),
//! `sim.nav.rnx` (RINEX 3.05 broadcast ephemerides), `truth.json` (station, receiver clock, the
//! model used, every slip, gap and fault), `truth_errors.csv` (every line of sight at every
//! epoch: the true iono-free code error and the terms of the range) and `truth_clock.csv`
//! (receiver clock per epoch). Written to any [`Write`], epoch by epoch; the caller opens and
//! closes the files. Deterministic: the same configuration gives the same bytes.

use std::fmt::Write as _;
use std::io::Write;

use obs::nav::writer::{NavWriter, NavWriterConfig};
use obs::ObsWriter;
use serde_json::json;
use stochastic::CalibrationTable;

use crate::{SimError, Simulator, IONO_LAYER_HEIGHT_M};

/// Name of the observation file in the scenario folder.
pub const OBS_FILE: &str = "sim.obs.rnx";
/// Name of the navigation file.
pub const NAV_FILE: &str = "sim.nav.rnx";
/// Name of the per-line-of-sight truth (CSV, [`ERRORS_HEADER`]).
pub const ERRORS_FILE: &str = "truth_errors.csv";
/// Name of the receiver-clock truth (CSV, [`CLOCK_HEADER`]).
pub const CLOCK_FILE: &str = "truth_clock.csv";
/// Name of the scenario's description (JSON).
pub const TRUTH_FILE: &str = "truth.json";

/// Columns of truth_errors.csv (described in truth.json and docs/simulator.md).
pub const ERRORS_HEADER: &str = "time_gpst,sat,elevation_deg,azimuth_deg,code_error_m,\
code_error_1_m,code_error_2_m,phase_error_1_m,phase_error_2_m,geometric_range_m,sat_clock_s,\
receiver_clock_m,troposphere_m,iono_1_m,clean_range_m,ambiguity_1_cycles,ambiguity_2_cycles,\
sigma_wn_m,sigma_gm_m,tau_s,sigma_nf_m,fault_m,sis_m\n";
/// Columns of truth_clock.csv.
pub const CLOCK_HEADER: &str = "time_gpst,receiver_clock_gps_s,receiver_clock_galileo_s\n";

/// One output of a scenario: where it goes and the name its errors give it (its path).
#[derive(Debug)]
pub struct Output<W> {
    /// The name in error messages (`writing NAME: ...`).
    pub name: String,
    /// The destination.
    pub writer: W,
}

/// The five outputs of a scenario.
#[derive(Debug)]
pub struct Outputs<W> {
    /// [`NAV_FILE`].
    pub nav: Output<W>,
    /// [`OBS_FILE`].
    pub obs: Output<W>,
    /// [`ERRORS_FILE`].
    pub errors: Output<W>,
    /// [`CLOCK_FILE`].
    pub clock: Output<W>,
    /// [`TRUTH_FILE`].
    pub truth: Output<W>,
}

impl<W> Outputs<W> {
    /// Opens the five outputs by their file names ([`NAV_FILE`], ...), in the order they are
    /// written.
    pub fn open<E>(mut open: impl FnMut(&'static str) -> Result<W, E>) -> Result<Outputs<W>, E> {
        let mut output = |name: &'static str| {
            open(name).map(|writer| Output {
                name: name.to_string(),
                writer,
            })
        };
        Ok(Outputs {
            nav: output(NAV_FILE)?,
            obs: output(OBS_FILE)?,
            errors: output(ERRORS_FILE)?,
            clock: output(CLOCK_FILE)?,
            truth: output(TRUTH_FILE)?,
        })
    }

    /// The five, in the order they are written.
    pub fn into_array(self) -> [Output<W>; 5] {
        [self.nav, self.obs, self.errors, self.clock, self.truth]
    }
}

/// What a written scenario holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct Written {
    /// Epochs written.
    pub epochs: u64,
    /// Lines of sight written (satellite-epochs).
    pub lines: u64,
    /// Cycle slips injected.
    pub slips: usize,
    /// Gaps injected.
    pub gaps: usize,
}

fn io(name: &str) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |source| SimError::Write {
        name: name.to_string(),
        source,
    }
}

/// Runs `sim` to its end and writes its scenario into `out`, the model `table` (the one `sim`
/// was made with) named `model_source` in truth.json. The writers are not flushed: the caller
/// closes them.
pub fn write_scenario<W: Write>(
    mut sim: Simulator,
    table: &CalibrationTable,
    model_source: &str,
    out: &mut Outputs<W>,
) -> Result<Written, SimError> {
    // Navigation.
    let config = sim.config().clone();
    let mut nav_config = NavWriterConfig::default();
    nav_config.system = None;
    nav_config.program = crate::program(config.start);
    nav_config.comments = vec![
        format!("simulated broadcast ephemerides, seed {}", config.seed),
        "GPS-like 24 sats a=26560 km i=55; Galileo-like 24 sats".into(),
        "a=29600 km i=56; healthy, zero group delays".into(),
    ];
    nav_config.leap_seconds = Some(18);
    let mut nav = NavWriter::new(&mut out.nav.writer, &nav_config).map_err(io(&out.nav.name))?;
    for e in sim.ephemerides() {
        nav.write_ephemeris(e).map_err(io(&out.nav.name))?;
    }
    nav.finish().map_err(io(&out.nav.name))?;

    // Observations, errors and clock, streamed.
    let mut writer =
        ObsWriter::new(&mut out.obs.writer, sim.header()).map_err(io(&out.obs.name))?;
    (out.errors.writer)
        .write_all(ERRORS_HEADER.as_bytes())
        .map_err(io(&out.errors.name))?;
    (out.clock.writer)
        .write_all(CLOCK_HEADER.as_bytes())
        .map_err(io(&out.clock.name))?;
    let galileo_bias_s = sim.receiver_clock().galileo_bias_s;
    let (mut epochs, mut lines) = (0u64, 0u64);
    let mut text = String::with_capacity(8192);
    for e in sim.by_ref() {
        writer.write_epoch(&e.obs).map_err(io(&out.obs.name))?;
        let time = e.truth.time.iso8601();
        text.clear();
        for l in &e.truth.lines {
            let p = &l.params;
            let _ = writeln!(
                text,
                "{time},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.4},{:.15e},{:.4},{:.4},{:.4},{:.4},{},{},{:.6},{:.6},{:.3},{:.6},{:.4},{:.4}",
                l.sat,
                l.elevation_rad.to_degrees(),
                l.azimuth_rad.to_degrees(),
                l.code_error_m,
                l.code_errors_m[0],
                l.code_errors_m[1],
                l.phase_errors_m[0],
                l.phase_errors_m[1],
                l.geometric_range_m,
                l.sat_clock_s,
                l.receiver_clock_m,
                l.troposphere_m,
                l.iono_first_m,
                l.clean_range_m,
                l.ambiguities_cycles[0],
                l.ambiguities_cycles[1],
                p.sigma_wn_m(),
                p.sigma_gm_m(),
                p.tau_s(),
                p.sigma_nf_m(),
                l.fault_m,
                l.sis_m,
            );
        }
        (out.errors.writer)
            .write_all(text.as_bytes())
            .map_err(io(&out.errors.name))?;
        let clk = e.truth.receiver_clock_s;
        writeln!(
            out.clock.writer,
            "{time},{clk:.15e},{:.15e}",
            clk + galileo_bias_s
        )
        .map_err(io(&out.clock.name))?;
        epochs += 1;
        lines += e.truth.lines.len() as u64;
    }
    writer.finish().map_err(io(&out.obs.name))?;

    // truth.json.
    let truth = truth_json(&sim, table, model_source, epochs, lines);
    let text = serde_json::to_string_pretty(&truth).map_err(SimError::Truth)?;
    (out.truth.writer)
        .write_all(text.as_bytes())
        .and_then(|()| out.truth.writer.write_all(b"\n"))
        .map_err(io(&out.truth.name))?;
    Ok(Written {
        epochs,
        lines,
        slips: sim.slips().len(),
        gaps: sim.gaps().len(),
    })
}

fn truth_json(
    sim: &Simulator,
    table: &CalibrationTable,
    model_source: &str,
    epochs: u64,
    lines: u64,
) -> serde_json::Value {
    let c = sim.config();
    let clock = sim.receiver_clock();
    let signals: Vec<serde_json::Value> = sim
        .signals()
        .iter()
        .map(|s| {
            json!({
                "system": s.system.letter().to_string(),
                "codes": s.codes,
                "iono_free_pair": s.label,
                "frequencies_hz": s.frequencies_hz,
                "model_key": s.model.key().to_string(),
                "iono_free_noise_factor": s.iono_free_factor(),
            })
        })
        .collect();
    let slips: Vec<serde_json::Value> = sim
        .slips()
        .iter()
        .map(|s| {
            json!({
                "sat": s.sat.to_string(),
                "time_gpst": s.time.iso8601(),
                "cycles": s.cycles,
                "lli": s.lli,
            })
        })
        .collect();
    let gaps: Vec<serde_json::Value> = sim
        .gaps()
        .iter()
        .map(|g| {
            json!({
                "sat": g.sat.to_string(),
                "first_missing_gpst": g.first_missing.iso8601(),
                "last_missing_gpst": g.last_missing.iso8601(),
                "epochs": g.epochs,
            })
        })
        .collect();
    let last = c
        .start
        .add_ns((sim.epoch_count() as i64 - 1) * (c.interval_s * 1e9).round() as i64);
    json!({
        "format": "pvt-sim-truth/1",
        "seed": c.seed,
        "start_gpst": c.start.iso8601(),
        "last_epoch_gpst": last.iso8601(),
        "interval_s": c.interval_s,
        "epochs": epochs,
        "lines_of_sight": lines,
        "station_ecef_m": c.station_ecef_m,
        "antenna_delta_hen_m": [0.0, 0.0, 0.0],
        "elevation_mask_deg": c.elevation_mask_deg,
        "files": {
            "observations": OBS_FILE,
            "navigation": NAV_FILE,
            "errors": ERRORS_FILE,
            "receiver_clock": CLOCK_FILE,
        },
        "receiver_clock": {
            "model": "dt_r = bias + drift (t - start) + random walk; Galileo adds a constant bias",
            "bias_s": clock.bias_s,
            "drift_s_per_s": clock.drift_s_per_s,
            "random_walk_s_per_sqrt_s": clock.random_walk_s_per_sqrt_s,
            "galileo_minus_gps_s": clock.galileo_bias_s,
        },
        "signals": signals,
        "model_source": model_source,
        "model": stochastic::format::TableFile::from(table),
        "code_errors": "per frequency: 3-component model with the iono-free parameters divided by \
            iono_free_noise_factor (same tau), independent draws; code_error_m is the error of the \
            iono-free pseudorange (gamma P1 - P2)/(gamma - 1) and follows the iono-free model exactly",
        "carrier_sigma_m": c.carrier_sigma_m,
        "troposphere": "pvt::corrections::troposphere_delay_m (Saastamoinen, standard atmosphere, \
            DO-229 mapping), at the elevation of the Earth-rotated satellite position",
        "ionosphere": {
            "model": "single layer, VTEC = s (4 + 16 (1 + cos(2 pi (h_local - 14)/24))/2 \
                (0.55 + 0.45 cos lat_ipp)) TECU, thin-shell obliquity; code +I, phase -I, (f1/f)^2",
            "layer_height_m": IONO_LAYER_HEIGHT_M,
            "vtec_scale": sim.iono_scale(),
        },
        "orbits": "broadcast ephemerides are exact; zero group delays; signal-in-space error: \
            per satellite a Gauss-Markov range error (code and carrier) of sis_sigma_m and \
            sis_tau_s (sis_m in truth_errors.csv)",
        "sis_sigma_m": c.systems.iter().map(|s| (s.letter().to_string(), json!(c.sis_sigma_m[s.index()]))).collect::<serde_json::Map<_, _>>(),
        "sis_tau_s": c.sis_tau_s,
        "slips": slips,
        "gaps": gaps,
        "faults": c.faults.iter().map(|f| json!({
            "sat": f.sat.to_string(),
            "start_gpst": c.start.add_ns(f.start_ns).iso8601(),
            "step_m": f.step_m,
            "rate_m_s": f.rate_m_s,
        })).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outputs() -> Outputs<Vec<u8>> {
        let o = |name: &str| Output {
            name: name.to_string(),
            writer: Vec::new(),
        };
        Outputs {
            nav: o(NAV_FILE),
            obs: o(OBS_FILE),
            errors: o(ERRORS_FILE),
            clock: o(CLOCK_FILE),
            truth: o(TRUTH_FILE),
        }
    }

    /// The written rows are the simulator's epochs: one clock row per epoch, one error row
    /// per line of sight, the counts in truth.json, and the observation file reads back.
    #[test]
    fn files_hold_every_epoch_and_line() {
        let table = CalibrationTable::builtin_default();
        let mut config = crate::SimConfig::new(3);
        config.duration_s = 30.0;
        let expected: Vec<_> = Simulator::new(&config, &table).expect("sim").collect();
        let sim = Simulator::new(&config, &table).expect("sim");
        let mut out = outputs();
        let w = write_scenario(sim, &table, "built-in", &mut out).expect("written");
        let lines: u64 = expected.iter().map(|e| e.truth.lines.len() as u64).sum();
        assert_eq!((w.epochs, w.lines), (30, lines));
        let clock = String::from_utf8(out.clock.writer).expect("utf-8");
        assert_eq!(clock.lines().count(), 31);
        assert!(clock.starts_with(CLOCK_HEADER));
        let errors = String::from_utf8(out.errors.writer).expect("utf-8");
        assert_eq!(errors.lines().count() as u64, lines + 1);
        assert_eq!(
            errors.lines().nth(1).map(|l| l.split(',').count()),
            Some(ERRORS_HEADER.split(',').count())
        );
        let truth: serde_json::Value = serde_json::from_slice(&out.truth.writer).expect("json");
        assert_eq!(truth["epochs"], 30);
        assert_eq!(truth["lines_of_sight"], lines);
        let reader = obs::ObsReader::new(std::io::Cursor::new(out.obs.writer)).expect("header");
        let read: Vec<_> = reader.map(|e| e.expect("epoch")).collect();
        assert_eq!(read.len(), 30);
        assert_eq!(read[0].len(), expected[0].obs.len());
    }

    /// An output that refuses bytes is named in the error.
    #[test]
    fn a_refused_write_names_the_output() {
        struct Full;
        impl Write for Full {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(std::io::Error::other("disk full"))
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let table = CalibrationTable::builtin_default();
        let mut config = crate::SimConfig::new(3);
        config.duration_s = 5.0;
        let sim = Simulator::new(&config, &table).expect("sim");
        let o = |name: &str| Output {
            name: name.to_string(),
            writer: Full,
        };
        let mut out = Outputs {
            nav: o("/x/sim.nav.rnx"),
            obs: o("b"),
            errors: o("c"),
            clock: o("d"),
            truth: o("e"),
        };
        let e = write_scenario(sim, &table, "built-in", &mut out).expect_err("refused");
        assert_eq!(e.to_string(), "writing /x/sim.nav.rnx: disk full");
    }
}
