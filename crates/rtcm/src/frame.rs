//! RTCM 3 transport frames: preamble 0xD3, 6 reserved bits, a 10-bit payload length, the
//! payload and a CRC-24Q. Resynchronises after garbage or a failed CRC by looking for the next
//! preamble one byte further on.

use std::io::Read;
use std::time::Instant;

use crate::crc::crc24q;

/// The frame preamble.
pub const PREAMBLE: u8 = 0xD3;
/// Largest payload a frame announces (10 bits).
pub const MAX_PAYLOAD_BYTES: usize = 1023;
/// Bytes read from the source at a time.
const CHUNK_BYTES: usize = 4096;

/// One frame whose CRC checked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// The payload (message type in its first 12 bits).
    pub payload: Vec<u8>,
    /// Offset of the preamble in the stream (bytes).
    pub offset: u64,
}

impl Frame {
    /// The message number (first 12 bits), 0 for an empty payload.
    pub fn message_type(&self) -> u16 {
        match self.payload.as_slice() {
            [a, b, ..] => (u16::from(*a) << 4) | (u16::from(*b) >> 4),
            _ => 0,
        }
    }
}

/// What the framer met besides frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Bytes pushed in.
    pub bytes: u64,
    /// Frames with a good CRC.
    pub frames: u64,
    /// Candidate frames (preamble and length seen) whose CRC failed.
    pub crc_errors: u64,
    /// Bytes skipped outside good frames (garbage, failed frames, a cut last frame).
    pub skipped_bytes: u64,
}

/// Push-based framing: feed bytes with [`Framer::push`], take frames with [`Framer::next_frame`].
/// Holds at most one frame's worth of bytes beyond what was pushed last.
#[derive(Debug, Default)]
pub struct Framer {
    buf: Vec<u8>,
    start: usize,
    /// Stream offset of `buf[0]`.
    base: u64,
    stats: FrameStats,
    /// No more bytes will come: a candidate frame that cannot complete is skipped.
    ended: bool,
}

impl Framer {
    /// An empty framer.
    pub fn new() -> Framer {
        Framer::default()
    }

    /// Appends received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 && self.start >= self.buf.len() / 2 {
            self.buf.drain(..self.start);
            self.base += self.start as u64;
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
        self.stats.bytes += bytes.len() as u64;
    }

    /// The next complete frame with a good CRC, `None` when more bytes are needed.
    pub fn next_frame(&mut self) -> Option<Frame> {
        loop {
            let data = &self.buf[self.start..];
            let Some(p) = data.iter().position(|&b| b == PREAMBLE) else {
                self.stats.skipped_bytes += data.len() as u64;
                self.start = self.buf.len();
                return None;
            };
            self.stats.skipped_bytes += p as u64;
            self.start += p;
            let data = &self.buf[self.start..];
            let len = match data {
                [_, hi, lo, ..] => (usize::from(hi & 0x03) << 8) | usize::from(*lo),
                _ => usize::MAX - 6,
            };
            if data.len() < len + 6 {
                if !self.ended {
                    return None;
                }
                // The stream ended: this preamble cannot start a frame.
                self.stats.skipped_bytes += 1;
                self.start += 1;
                continue;
            }
            let crc = (u32::from(data[len + 3]) << 16)
                | (u32::from(data[len + 4]) << 8)
                | u32::from(data[len + 5]);
            if crc24q(&data[..len + 3]) == crc {
                let frame = Frame {
                    payload: data[3..len + 3].to_vec(),
                    offset: self.base + self.start as u64,
                };
                self.start += len + 6;
                self.stats.frames += 1;
                return Some(frame);
            }
            self.stats.crc_errors += 1;
            self.stats.skipped_bytes += 1;
            self.start += 1;
        }
    }

    /// Marks the end of the stream: [`Framer::next_frame`] then returns the frames left and
    /// counts the bytes of a cut last frame as skipped.
    pub fn finish(&mut self) {
        self.ended = true;
    }

    /// The counts so far.
    pub fn stats(&self) -> FrameStats {
        self.stats
    }

    /// More bytes will come after all (a new connection after [`Framer::finish`]).
    pub fn resume(&mut self) {
        self.ended = false;
    }
}

/// Frames read from any [`Read`] (a file, stdin, a socket), each with the time its last byte
/// was received.
pub struct FrameReader<R: Read> {
    source: R,
    framer: Framer,
    chunk: Vec<u8>,
    received: Instant,
    ended: bool,
    keep_partial: bool,
}

impl<R: Read> FrameReader<R> {
    /// Reads frames from `source`.
    pub fn new(source: R) -> FrameReader<R> {
        FrameReader {
            source,
            framer: Framer::new(),
            chunk: vec![0; CHUNK_BYTES],
            received: Instant::now(),
            ended: false,
            keep_partial: false,
        }
    }

    /// At the end of the source, keep the bytes of a frame it cut (a connection that will be
    /// replaced: if the new one goes on where the old one stopped the frame completes, else
    /// its CRC fails and the framer resynchronises).
    pub fn keep_partial_frames(&mut self, keep: bool) {
        self.keep_partial = keep;
    }

    /// The next frame and the instant its last byte was read; `Ok(None)` at the end of the
    /// stream. A read error is returned as it is (the caller may reconnect and carry on with
    /// [`FrameReader::replace_source`]).
    pub fn next_frame(&mut self) -> std::io::Result<Option<(Frame, Instant)>> {
        loop {
            if let Some(f) = self.framer.next_frame() {
                return Ok(Some((f, self.received)));
            }
            if self.ended {
                return Ok(None);
            }
            let n = match self.source.read(&mut self.chunk) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if n == 0 {
                self.ended = true;
                if self.keep_partial {
                    return Ok(None);
                }
                self.framer.finish();
                continue;
            }
            self.received = Instant::now();
            self.framer.push(&self.chunk[..n]);
        }
    }

    /// Continues on a new source (after a reconnection); a frame cut by the old one is
    /// dropped by the CRC check.
    pub fn replace_source(&mut self, source: R) {
        self.source = source;
        self.ended = false;
        self.framer.resume();
    }

    /// The framing counts so far.
    pub fn stats(&self) -> FrameStats {
        self.framer.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bits::BitWriter;

    fn frame_of(kind: i64, extra: &[i64]) -> Vec<u8> {
        let mut w = BitWriter::new();
        w.put(12, kind);
        for &e in extra {
            w.put(8, e);
        }
        w.frame()
    }

    #[test]
    fn frames_survive_garbage_cuts_and_crc_errors() {
        let a = frame_of(1005, &[1, 2, 3]);
        let b = frame_of(1077, &[0xD3, 0xD3, 0, 9]);
        let mut bad = frame_of(1019, &[7, 7, 7]);
        let n = bad.len();
        bad[n - 1] ^= 0x40;
        let mut stream = vec![0xD3, 0x00, 0xFF, 0x11];
        stream.extend_from_slice(&a);
        stream.extend_from_slice(&bad);
        stream.extend_from_slice(&[0x00, 0xD3]);
        stream.extend_from_slice(&b);
        stream.extend_from_slice(&b[..5]);
        for chunk in [1, 3, 7, stream.len()] {
            let mut f = Framer::new();
            let mut got = Vec::new();
            for c in stream.chunks(chunk) {
                f.push(c);
                while let Some(fr) = f.next_frame() {
                    got.push(fr.message_type());
                }
            }
            f.finish();
            while let Some(fr) = f.next_frame() {
                got.push(fr.message_type());
            }
            assert_eq!(got, vec![1005, 1077], "chunk {chunk}");
            let s = f.stats();
            assert_eq!(s.frames, 2);
            assert!(s.crc_errors >= 1, "the damaged frame is counted");
            assert_eq!(
                s.skipped_bytes + (a.len() + b.len()) as u64,
                stream.len() as u64,
                "every byte is in a frame or counted as skipped"
            );
        }
    }
}
