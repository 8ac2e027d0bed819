//! Reading big-endian bit fields of an RTCM 3 payload; running past the end is an error, never
//! a panic.

use crate::MessageError;

/// A cursor over the bits of one message payload.
pub(crate) struct Bits<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bits<'a> {
    pub(crate) fn new(data: &'a [u8]) -> Bits<'a> {
        Bits { data, pos: 0 }
    }

    /// Bits left.
    pub(crate) fn remaining(&self) -> usize {
        (self.data.len() * 8).saturating_sub(self.pos)
    }

    /// An unsigned field of `n` ≤ 64 bits.
    pub(crate) fn u(&mut self, n: usize) -> Result<u64, MessageError> {
        if n > 64 || n > self.remaining() {
            return Err(MessageError::Truncated {
                bit: self.pos,
                wanted: n,
            });
        }
        let mut v: u64 = 0;
        for _ in 0..n {
            let byte = self.data[self.pos / 8];
            let bit = (byte >> (7 - (self.pos % 8))) & 1;
            v = (v << 1) | u64::from(bit);
            self.pos += 1;
        }
        Ok(v)
    }

    /// An unsigned field of at most 32 bits.
    pub(crate) fn u32(&mut self, n: usize) -> Result<u32, MessageError> {
        debug_assert!(n <= 32);
        self.u(n.min(32)).map(|v| v as u32)
    }

    /// A two's-complement field of `n` ≤ 64 bits.
    pub(crate) fn s(&mut self, n: usize) -> Result<i64, MessageError> {
        let v = self.u(n)?;
        if n == 0 {
            return Ok(0);
        }
        if n == 64 {
            return Ok(v as i64);
        }
        let sign = 1u64 << (n - 1);
        Ok(if v & sign != 0 {
            (v as i64) - (1i64 << n)
        } else {
            v as i64
        })
    }

    /// A sign-magnitude field of `n` bits (GLONASS ephemeris values: first bit the sign).
    pub(crate) fn sm(&mut self, n: usize) -> Result<i64, MessageError> {
        if n == 0 {
            return Ok(0);
        }
        let negative = self.u(1)? == 1;
        let magnitude = self.u(n - 1)? as i64;
        Ok(if negative { -magnitude } else { magnitude })
    }

    /// Skips `n` bits.
    pub(crate) fn skip(&mut self, n: usize) -> Result<(), MessageError> {
        if n > self.remaining() {
            return Err(MessageError::Truncated {
                bit: self.pos,
                wanted: n,
            });
        }
        self.pos += n;
        Ok(())
    }

    /// `n` bytes as text (RTCM descriptors are ISO 8859-1; non-printable bytes become `?`).
    pub(crate) fn text(&mut self, n: usize) -> Result<String, MessageError> {
        let mut s = String::with_capacity(n);
        for _ in 0..n {
            let b = self.u(8)? as u8;
            s.push(if (0x20..0x7F).contains(&b) {
                b as char
            } else {
                '?'
            });
        }
        Ok(s)
    }
}

/// Writes big-endian bit fields: the encoder ([`crate::encode`]), the tests and the fuzzer
/// build messages with it.
#[derive(Debug, Default, Clone)]
pub struct BitWriter {
    bytes: Vec<u8>,
    bits: usize,
    /// Position of the multiple-message bit, when marked.
    sync_bit: Option<usize>,
}

impl BitWriter {
    /// An empty payload.
    pub fn new() -> BitWriter {
        BitWriter::default()
    }

    /// Appends the low `n` bits of `v` (two's complement for negative values).
    pub fn put(&mut self, n: usize, v: i64) -> &mut BitWriter {
        for i in (0..n).rev() {
            if self.bits % 8 == 0 {
                self.bytes.push(0);
            }
            let bit = ((v as u64) >> i) & 1;
            if let Some(last) = self.bytes.last_mut() {
                *last |= (bit as u8) << (7 - (self.bits % 8));
            }
            self.bits += 1;
        }
        self
    }

    /// Marks the next bit as the multiple-message (synchronous) bit, for [`BitWriter::set_sync`].
    pub fn mark_sync_bit(&mut self) -> &mut BitWriter {
        self.sync_bit = Some(self.bits);
        self
    }

    /// Sets the bit marked by [`BitWriter::mark_sync_bit`] (nothing when none is marked).
    pub fn set_sync(&mut self, more_follow: bool) {
        if let Some(pos) = self.sync_bit.filter(|p| *p < self.bits) {
            let mask = 1u8 << (7 - (pos % 8));
            if let Some(b) = self.bytes.get_mut(pos / 8) {
                if more_follow {
                    *b |= mask;
                } else {
                    *b &= !mask;
                }
            }
        }
    }

    /// Appends the bits of `other`.
    pub fn append(&mut self, other: &BitWriter) -> &mut BitWriter {
        for i in 0..other.bits {
            let bit = (other.bytes[i / 8] >> (7 - (i % 8))) & 1;
            self.put(1, i64::from(bit));
        }
        self
    }

    /// Bits written.
    pub fn len_bits(&self) -> usize {
        self.bits
    }

    /// Appends a sign-magnitude field of `n` bits.
    pub fn put_sm(&mut self, n: usize, v: i64) -> &mut BitWriter {
        self.put(1, i64::from(v < 0));
        self.put(n - 1, v.abs())
    }

    /// The payload, padded with zero bits to whole bytes.
    pub fn payload(&self) -> Vec<u8> {
        self.bytes.clone()
    }

    /// The payload framed: preamble, length, payload, CRC-24Q.
    pub fn frame(&self) -> Vec<u8> {
        let len = self.bytes.len();
        let mut f = vec![0xD3, ((len >> 8) & 0x03) as u8, (len & 0xFF) as u8];
        f.extend_from_slice(&self.bytes);
        let crc = crate::crc::crc24q(&f);
        f.extend_from_slice(&[(crc >> 16) as u8, (crc >> 8) as u8, crc as u8]);
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_round_trip() {
        let mut w = BitWriter::new();
        w.put(12, 1077)
            .put(5, -3)
            .put_sm(11, -1000)
            .put(30, 123_456_789)
            .put(3, 5);
        let p = w.payload();
        let mut b = Bits::new(&p);
        assert_eq!(b.u(12).ok(), Some(1077));
        assert_eq!(b.s(5).ok(), Some(-3));
        assert_eq!(b.sm(11).ok(), Some(-1000));
        assert_eq!(b.u(30).ok(), Some(123_456_789));
        assert_eq!(b.u(3).ok(), Some(5));
        assert!(b.u(64).is_err(), "past the end is an error");
    }
}
