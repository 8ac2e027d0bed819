//! Streaming reading of GNSS files: RINEX 2/3/4 observations and navigation messages, Hatanaka
//! (CRINEX) decoding, SP3 precise orbits, RINEX clock files, Bias-SINEX code biases, ANTEX
//! satellite antenna offsets, a RINEX 3.05 writer, and exact GNSS time scales.
//!
//! Main types: [`ObsReader`] (header, then one [`ObsEpoch`] at a time, memory flat in file
//! length), [`ObsHeader`], [`ObsCode`] (RINEX 3 codes for every version; RINEX 2 types mapped by
//! [`rinex2_to_3`]), [`ObsWriter`] (RINEX 3.05), [`Epoch`] and [`TimeSystem`] (integer
//! nanoseconds), [`Sat`]. [`open`] detects the compression (gzip, bzip2, zip, Unix
//! compress) and CRINEX by content.
//!
//! What it does not do: no orbit computation, no corrections, no positioning (see `pvt`).
//! Nothing here touches the file system except the `open` helpers.
//!
//! ```
//! let text = "     3.04           OBSERVATION DATA    M                   RINEX VERSION / TYPE
//! G    2 C1C L1C                                              SYS / # / OBS TYPES
//!   2024     1     1    12     0    0.0000000     GPS         TIME OF FIRST OBS
//!                                                             END OF HEADER
//! > 2024 01 01 12 00  0.0000000  0  1
//! G05  20520514.852 8 107836021.75718
//! ";
//! let mut reader = obs::ObsReader::new(text.as_bytes())?;
//! let l1c = obs::ObsCode::parse("L1C").expect("code");
//! let i = reader.header().code_index(obs::Constellation::Gps, l1c).expect("L1C in header");
//! for epoch in reader.by_ref() {
//!     let epoch = epoch?;
//!     for s in epoch.iter() {
//!         assert_eq!(s.sat.to_string(), "G05");
//!         assert_eq!(s.obs[i].value, Some(107836021.757));
//!         assert!(s.obs[i].loss_of_lock());
//!     }
//! }
//! assert!(reader.skipped().is_empty());
//! # Ok::<(), obs::Error>(())
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod antex;
pub mod bias;
pub mod clk;
pub mod codes;
pub mod crinex;
mod error;
mod header;
pub mod interval;
mod io;
mod lzw;
pub mod nav;
mod observation;
mod reader;
mod sat;
pub mod sp3;
mod text;
pub mod time;
mod writer;

pub use codes::{rinex2_to_3, ObsCode, ObsKind};
pub use error::{Error, ParseError, ParseErrorKind};
pub use header::{Equipment, ObsHeader, PhaseShift, ScaleFactor};
pub use io::{
    decode, decompress, open, open_decompressed, open_text, read_decompressed, TextReader,
    READ_BUFFER_BYTES, UNSUPPORTED,
};
pub use lzw::encode_unix_compress;
pub use observation::{EpochFlag, Obs, ObsEpoch, SatObs, Skipped};
pub use reader::ObsReader;
pub use sat::{Constellation, Sat};
pub use time::{Calendar, Epoch, TimeError, TimeSystem};
pub use writer::ObsWriter;
