//! The crate's one error type.

use obs::Constellation;

/// Whether a `--fault` text is a ramp (`RATE_M_S`) or a step (`STEP_M`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// The range grows by a rate (m/s) from the onset.
    Ramp,
    /// The range jumps by a step (m) at the onset.
    Step,
}

impl FaultKind {
    /// The name of the value field in `SAT:START_S:VALUE`.
    pub fn value_name(self) -> &'static str {
        match self {
            FaultKind::Ramp => "RATE_M_S",
            FaultKind::Step => "STEP_M",
        }
    }

    /// An example value.
    pub fn example(self) -> &'static str {
        match self {
            FaultKind::Ramp => "0.1",
            FaultKind::Step => "20",
        }
    }
}

/// Why a scenario cannot be simulated, an option's text is refused or a scenario cannot be
/// written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The duration or the interval is not positive.
    #[error(
        "invalid simulation setting: duration {duration_s} s and interval {interval_s} s must be positive"
    )]
    Length {
        /// The duration asked for (s).
        duration_s: f64,
        /// The interval asked for (s).
        interval_s: f64,
    },
    /// The interval is not a whole number of milliseconds.
    #[error(
        "invalid simulation setting: interval {interval_s} s is not a whole number of milliseconds"
    )]
    Interval {
        /// The interval asked for (s).
        interval_s: f64,
    },
    /// More epochs than the simulator makes (10⁸).
    #[error("invalid simulation setting: {epochs} epochs is too many")]
    TooManyEpochs {
        /// The number of epochs asked for.
        epochs: f64,
    },
    /// No constellation asked for.
    #[error("invalid simulation setting: no constellation")]
    NoConstellation,
    /// A constellation other than GPS and Galileo.
    #[error("invalid simulation setting: system {system} is not simulated (use G and/or E)")]
    NotSimulated {
        /// The constellation letter.
        system: char,
    },
    /// The signal-in-space σ or its correlation time out of range.
    #[error(
        "invalid simulation setting: signal-in-space σ must be within [0, 100] m and its correlation time > 0"
    )]
    SisSetting,
    /// Carrier σ, slip or gap rate, or elevation mask out of range.
    #[error(
        "invalid simulation setting: carrier σ, slip and gap rates must be ≥ 0 and the mask within -5..90°"
    )]
    NoiseSetting,
    /// The station is not within 6 000-7 000 km of the Earth's centre.
    #[error(
        "invalid simulation setting: station {station_ecef_m:?} is not near the Earth's surface"
    )]
    Station {
        /// The station asked for (ECEF, m).
        station_ecef_m: [f64; 3],
    },
    /// The first epoch is not a whole millisecond.
    #[error("invalid simulation setting: start is not a whole millisecond")]
    Start,
    /// The error-model table has no iono-free model for a constellation simulated.
    #[error("the error-model table has no iono-free model for system {system} ({signals})")]
    NoModel {
        /// The constellation letter.
        system: char,
        /// The signals looked for.
        signals: &'static str,
    },
    /// A fault text that is not `SAT:START_S:VALUE` (or whose satellite or numbers do not read).
    #[error("{option} {text:?}: expected SAT:START_S:{}, e.g. G05:600:{}", .kind.value_name(), .kind.example())]
    FaultSyntax {
        /// The option the text came with.
        option: String,
        /// The text.
        text: String,
        /// Ramp or step.
        kind: FaultKind,
    },
    /// A fault on a satellite of a constellation not simulated.
    #[error("{option} {text:?}: {system} is not among the simulated constellations")]
    FaultSystem {
        /// The option the text came with.
        option: String,
        /// The text.
        text: String,
        /// The satellite's constellation.
        system: Constellation,
    },
    /// A fault onset outside the scenario.
    #[error("{option} {text:?}: START_S {start_s} is not within [0, {duration_s}) s")]
    FaultStart {
        /// The option the text came with.
        option: String,
        /// The text.
        text: String,
        /// The onset asked for (s after the first epoch).
        start_s: f64,
        /// The scenario's length (s).
        duration_s: f64,
    },
    /// A fault step or rate beyond the largest accepted.
    #[error("{option} {text:?}: {} {value} is not within [-{max}, {max}]", .kind.value_name())]
    FaultSize {
        /// The option the text came with.
        option: String,
        /// The text.
        text: String,
        /// Ramp or step.
        kind: FaultKind,
        /// The step (m) or rate (m/s) asked for.
        value: f64,
        /// The largest accepted magnitude.
        max: f64,
    },
    /// A signal-in-space σ item that is not `SYSTEM=METRES`.
    #[error("{option} {item:?}: expected SYSTEM=METRES, e.g. G=0.8")]
    SisSyntax {
        /// The option the item came with.
        option: String,
        /// The item.
        item: String,
    },
    /// A signal-in-space σ item of a constellation not simulated.
    #[error("{option} {item:?}: {key:?} is not among the simulated constellations")]
    SisSystem {
        /// The option the item came with.
        option: String,
        /// The item.
        item: String,
        /// Its key (before `=`), trimmed.
        key: String,
    },
    /// An output of the scenario refused bytes.
    #[error("writing {name}: {source}")]
    Write {
        /// The output's name (`scenario::Output::name`).
        name: String,
        /// What the writer said.
        source: std::io::Error,
    },
    /// truth.json could not be formatted.
    #[error("truth.json")]
    Truth(#[source] serde_json::Error),
}
