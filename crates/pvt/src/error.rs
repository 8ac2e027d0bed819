//! The crate's error type.

use obs::{Epoch, Sat};

use crate::orbit::signals::Band;

/// What went wrong in orbit computation, corrections or positioning.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// No usable broadcast ephemeris (healthy, valid, transmitted, of the right message).
    #[error("{sat}: no usable ephemeris at {t}")]
    NoEphemeris {
        /// The satellite.
        sat: Sat,
        /// The time asked for.
        t: Epoch,
    },
    /// The broadcast message has no group delay for this signal.
    #[error("{sat}: no broadcast group delay for {band:?}")]
    UnsupportedSignal {
        /// The satellite.
        sat: Sat,
        /// The band.
        band: Band,
    },
    /// The clock files have no clock of this satellite at this time (see
    /// [`crate::PreciseClocks::clock`]).
    #[error("{sat}: no precise clock at {t}")]
    NoPreciseClock {
        /// The satellite.
        sat: Sat,
        /// The time asked for.
        t: Epoch,
    },
    /// The precise orbit does not cover this satellite and time (or a node is missing).
    #[error("{sat}: precise orbit does not cover {t}")]
    OutsidePrecise {
        /// The satellite.
        sat: Sat,
        /// The time asked for.
        t: Epoch,
    },
    /// Satellite antenna offsets are applied and none is known for this satellite and its
    /// signals at this time.
    #[error("{sat}: no satellite antenna offset at {t}")]
    NoAntennaOffset {
        /// The satellite.
        sat: Sat,
        /// The time asked for.
        t: Epoch,
    },
}
