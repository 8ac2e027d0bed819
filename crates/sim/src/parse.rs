//! The text forms of the scenario settings that the CLI takes (`--fault`, `--sis-sigma`).

use obs::{Constellation, Sat};

use crate::{FaultKind, SimError, SimFault};

/// Largest fault step accepted (m): 10 km is far beyond any test's need.
pub const MAX_FAULT_STEP_M: f64 = 1e4;
/// Largest fault ramp accepted (m/s).
pub const MAX_FAULT_RATE_M_S: f64 = 100.0;

impl SimFault {
    /// Reads `SAT:START_S:VALUE` (e.g. `G05:600:0.1`), the text of option `option` (named in
    /// the errors): a `kind` fault on a satellite of `systems` from START_S seconds (within
    /// [0, `duration_s`), rounded to the millisecond) after the first epoch.
    pub fn parse(
        option: &str,
        text: &str,
        kind: FaultKind,
        systems: &[Constellation],
        duration_s: f64,
    ) -> Result<SimFault, SimError> {
        let syntax = || SimError::FaultSyntax {
            option: option.to_string(),
            text: text.to_string(),
            kind,
        };
        let parts: Vec<&str> = text.split(':').collect();
        let [sat, start, value] = parts.as_slice() else {
            return Err(syntax());
        };
        let sat = Sat::parse(sat.trim()).ok_or_else(syntax)?;
        if !systems.contains(&sat.system) {
            return Err(SimError::FaultSystem {
                option: option.to_string(),
                text: text.to_string(),
                system: sat.system,
            });
        }
        let number = |t: &str| t.trim().parse().ok().filter(|v: &f64| v.is_finite());
        let start_s = number(start).ok_or_else(syntax)?;
        if !(0.0..duration_s).contains(&start_s) {
            return Err(SimError::FaultStart {
                option: option.to_string(),
                text: text.to_string(),
                start_s,
                duration_s,
            });
        }
        let value = number(value).ok_or_else(syntax)?;
        let max = match kind {
            FaultKind::Ramp => MAX_FAULT_RATE_M_S,
            FaultKind::Step => MAX_FAULT_STEP_M,
        };
        if value.abs() > max {
            return Err(SimError::FaultSize {
                option: option.to_string(),
                text: text.to_string(),
                kind,
                value,
                max,
            });
        }
        let (step_m, rate_m_s) = match kind {
            FaultKind::Ramp => (0.0, value),
            FaultKind::Step => (value, 0.0),
        };
        Ok(SimFault {
            sat,
            start_ns: (start_s * 1e3).round() as i64 * 1_000_000,
            step_m,
            rate_m_s,
        })
    }
}

/// Reads one `SYSTEM=METRES` item (e.g. `G=0.8`) of option `option`: a constellation of
/// `systems` and a number (its range is the caller's to check).
pub fn parse_sis_item(
    option: &str,
    item: &str,
    systems: &[Constellation],
) -> Result<(Constellation, f64), SimError> {
    let syntax = || SimError::SisSyntax {
        option: option.to_string(),
        item: item.to_string(),
    };
    let (k, v) = item.split_once('=').ok_or_else(syntax)?;
    let k = k.trim();
    let system = k
        .chars()
        .next()
        .filter(|_| k.len() == 1)
        .and_then(Constellation::from_letter)
        .filter(|s| systems.contains(s))
        .ok_or_else(|| SimError::SisSystem {
            option: option.to_string(),
            item: item.to_string(),
            key: k.to_string(),
        })?;
    let sigma_m = v.trim().parse().map_err(|_| syntax())?;
    Ok((system, sigma_m))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GE: [Constellation; 2] = [Constellation::Gps, Constellation::Galileo];

    #[test]
    fn faults_read_and_are_refused_with_their_reason() {
        let f = SimFault::parse("--fault", "G05:600.0004:0.1", FaultKind::Ramp, &GE, 3600.0)
            .expect("ramp");
        assert_eq!(
            (f.sat.to_string(), f.start_ns),
            ("G05".into(), 600_000_000_000)
        );
        assert_eq!((f.step_m, f.rate_m_s), (0.0, 0.1));
        let f =
            SimFault::parse("--fault-step", "E11:0:-20", FaultKind::Step, &GE, 60.0).expect("step");
        assert_eq!((f.step_m, f.rate_m_s), (-20.0, 0.0));
        let err = |text: &str, kind| {
            SimFault::parse("--fault", text, kind, &GE, 3600.0)
                .expect_err(text)
                .to_string()
        };
        assert_eq!(
            err("G05:600", FaultKind::Ramp),
            r#"--fault "G05:600": expected SAT:START_S:RATE_M_S, e.g. G05:600:0.1"#
        );
        assert_eq!(
            err("X05:600:1", FaultKind::Step),
            r#"--fault "X05:600:1": expected SAT:START_S:STEP_M, e.g. G05:600:20"#
        );
        assert_eq!(
            err("R05:600:1", FaultKind::Step),
            r#"--fault "R05:600:1": R is not among the simulated constellations"#
        );
        assert_eq!(
            err("G05:3600:1", FaultKind::Step),
            r#"--fault "G05:3600:1": START_S 3600 is not within [0, 3600) s"#
        );
        assert_eq!(
            err("G05:1:100.5", FaultKind::Ramp),
            r#"--fault "G05:1:100.5": RATE_M_S 100.5 is not within [-100, 100]"#
        );
        assert_eq!(
            err("G05:1:inf", FaultKind::Ramp),
            r#"--fault "G05:1:inf": expected SAT:START_S:RATE_M_S, e.g. G05:600:0.1"#
        );
    }

    #[test]
    fn sis_items_read_and_are_refused_with_their_reason() {
        let gps = [Constellation::Gps];
        assert_eq!(
            parse_sis_item("--sis-sigma", " G = 0.8", &gps).expect("item"),
            (Constellation::Gps, 0.8)
        );
        let err = |item: &str| {
            parse_sis_item("--sis-sigma", item, &gps)
                .expect_err(item)
                .to_string()
        };
        assert_eq!(
            err("G0.8"),
            r#"--sis-sigma "G0.8": expected SYSTEM=METRES, e.g. G=0.8"#
        );
        assert_eq!(
            err("G=x"),
            r#"--sis-sigma "G=x": expected SYSTEM=METRES, e.g. G=0.8"#
        );
        assert_eq!(
            err("E=0.3"),
            r#"--sis-sigma "E=0.3": "E" is not among the simulated constellations"#
        );
    }
}
