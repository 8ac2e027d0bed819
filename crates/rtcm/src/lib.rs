//! Streaming RTCM 3 decoding: frames, MSM observations assembled into epochs, broadcast
//! ephemerides, station and antenna messages.
//!
//! Main types: [`FrameReader`] (sync on the 0xD3 preamble, CRC-24Q, resynchronisation after
//! garbage; from any [`std::io::Read`]), [`Decoder`] (MSM4/5/6/7 of GPS, GLONASS, Galileo,
//! BeiDou and QZSS dated and assembled across the messages of one epoch by the
//! multiple-message bit; ephemerides 1019, 1020, 1042, 1044, 1045, 1046; station 1005/1006,
//! antenna and receiver 1007/1008/1033; the date of 1013), [`RtcmReader`] (both together) and
//! [`rinex`] (RINEX 3 header and records of the decoded epochs, for `obs::ObsWriter` and the
//! positioning engine).
//!
//! Time: MSM time tags are times of week (GLONASS: of day) and GPS ephemerides carry a 10-bit
//! week, so a stream needs a date: [`DecoderOptions::date`], else the first 1013 message or
//! ephemeris with a complete week (Galileo, BeiDou); every later epoch is dated near the
//! previous one, so week and day rollovers pass without a gap. A stream whose BeiDou time tags
//! are GPS time (pre-standard) is reported in [`DecodeReport::beidou_gpst_tagged`] and its
//! BeiDou observations dropped, never silently shifted. Epochs are exact GPST [`obs::Epoch`]s.
//!
//! Legacy observations 1004 (GPS) and 1012 (GLONASS) are decoded into the same epochs as MSM
//! (one L1 and one L2 signal a satellite, no Doppler); [`encode`] writes all of these
//! messages from RINEX records.
//!
//! What it does not do: no legacy 1001-1003/1009-1011, no SSR, no network, no files. Nothing panics on input: a bad message is counted
//! ([`DecodeReport::failed`]) and skipped.
//!
//! ```
//! use rtcm::{BitWriter, Decoder, DecoderOptions, Event};
//! // A 1005: station 7 at (1, -2, 3) m.
//! let mut w = BitWriter::new();
//! w.put(12, 1005).put(12, 7).put(6, 0).put(4, 0).put(38, 10_000).put(2, 0);
//! w.put(38, -20_000).put(2, 0).put(38, 30_000);
//! let bytes = w.frame();
//! let mut frames = rtcm::FrameReader::new(bytes.as_slice());
//! let mut decoder = Decoder::new(DecoderOptions::default());
//! while let Some((frame, _received)) = frames.next_frame()? {
//!     decoder.decode(&frame.payload);
//! }
//! match decoder.next_event() {
//!     Some(Event::Station(s)) => assert_eq!(s.arp_ecef_m, [1.0, -2.0, 3.0]),
//!     other => panic!("{other:?}"),
//! }
//! # Ok::<(), std::io::Error>(())
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod bits;
mod crc;
mod decoder;
pub mod encode;
mod eph;
mod error;
mod frame;
mod legacy;
mod msm;
pub mod rinex;
mod signals;
mod station;

use std::io::Read;
use std::time::Instant;

pub use bits::BitWriter;
pub use crc::crc24q;
pub use decoder::{DecodeReport, Decoder, DecoderOptions, Event, ObsRecord, SignalObs};
pub use eph::decode_ephemeris;
pub use error::MessageError;
pub use frame::{Frame, FrameReader, FrameStats, Framer, MAX_PAYLOAD_BYTES, PREAMBLE};
pub use msm::{decode_msm, msm_kind, MsmCell, MsmMessage, MsmSat};
pub use signals::{carrier_hz, msm_signal};
pub use station::{
    decode_equipment, decode_station_position, decode_system_date, StationEquipment,
    StationPosition, SystemDate,
};

/// Frames and decoder together: the events of a byte stream, each with the instant the last
/// byte of the frame that completed it was read.
pub struct RtcmReader<R: Read> {
    frames: FrameReader<R>,
    decoder: Decoder,
    received: Instant,
    ended: bool,
    reconnectable: bool,
}

impl<R: Read> RtcmReader<R> {
    /// Decodes `source` with `options`.
    pub fn new(source: R, options: DecoderOptions) -> RtcmReader<R> {
        RtcmReader {
            frames: FrameReader::new(source),
            decoder: Decoder::new(options),
            received: Instant::now(),
            ended: false,
            reconnectable: false,
        }
    }

    /// For a source that will be replaced when it ends (a network connection): its end then
    /// keeps a cut frame and the epoch being assembled; [`RtcmReader::finish`] closes them.
    pub fn set_reconnectable(&mut self, reconnectable: bool) {
        self.reconnectable = reconnectable;
        self.frames.keep_partial_frames(reconnectable);
    }

    /// Closes the epoch being assembled (the final end of a reconnectable stream); its events
    /// come from [`RtcmReader::next_event`].
    pub fn finish(&mut self) {
        self.decoder.finish();
        self.reconnectable = false;
    }

    /// The next event; `Ok(None)` at the end of the stream (the epoch being assembled is closed
    /// first). A read error is returned as it is: after [`RtcmReader::replace_source`] the
    /// stream goes on where it was.
    pub fn next_event(&mut self) -> std::io::Result<Option<(Event, Instant)>> {
        loop {
            if let Some(e) = self.decoder.next_event() {
                return Ok(Some((e, self.received)));
            }
            if self.ended {
                return Ok(None);
            }
            match self.frames.next_frame()? {
                Some((frame, at)) => {
                    self.received = at;
                    self.decoder.decode(&frame.payload);
                }
                None => {
                    self.ended = true;
                    if self.reconnectable {
                        return Ok(None);
                    }
                    self.decoder.finish();
                }
            }
        }
    }

    /// Continues on a new source (a reconnection); the epoch being assembled is kept.
    pub fn replace_source(&mut self, source: R) {
        self.frames.replace_source(source);
        self.ended = false;
    }

    /// The decoder (its report, GLONASS channels, reference time).
    pub fn decoder(&self) -> &Decoder {
        &self.decoder
    }

    /// The framing counts.
    pub fn frame_stats(&self) -> FrameStats {
        self.frames.stats()
    }
}
