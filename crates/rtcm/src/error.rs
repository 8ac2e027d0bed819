//! Why a message could not be decoded.

/// Why one RTCM message was not decoded; the decoder counts it and goes on with the next.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MessageError {
    /// The payload ends before its fields do.
    #[error("message cut at bit {bit} (wanted {wanted} more bits)")]
    Truncated {
        /// Bits read when it ran out.
        bit: usize,
        /// Bits the next field needed.
        wanted: usize,
    },
    /// A message number this crate does not decode.
    #[error("message type {0} is not decoded")]
    Unsupported(u16),
    /// A field out of its range.
    #[error("{0}")]
    Invalid(String),
    /// The message cannot be dated yet: no date (`--date`, message 1013, or an ephemeris with a
    /// complete week) has been seen.
    #[error("no date known yet to resolve its week or day")]
    NoTime,
}
