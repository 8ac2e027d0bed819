//! Unix `compress` (`.Z`) decoding: the LZW format of compress(1), streamed.
//!
//! The format, as ncompress and gzip's `unlzw.c` read it: the magic bytes `1f 9d`, a flag byte
//! (bits 0-4 the largest code width, 9 to 16; bit 7 "block mode"), then codes packed least
//! significant bit first, starting 9 bits wide. The width grows by one when the next free table
//! entry no longer fits, up to the flag byte's maximum; in block mode code 256 clears the table
//! and restarts at 9 bits. compress(1) writes its codes in groups of eight (a group of `n` bytes
//! at width `n`) and pads the group out when the width changes or the table is cleared, so the
//! reader skips to the next group boundary of the old width at those two points. There is no
//! check sum: a cut file ends where the cut is (a cut inside a code is an error).
//!
//! No crate was found that reads this format with its group padding and clear codes (GIF/TIFF
//! LZW decoders have neither), hence this module.

use std::io::{self, BufRead, Read};

/// The magic bytes of a compress(1) file.
pub(crate) const MAGIC: [u8; 2] = [0x1f, 0x9d];
const BLOCK_MODE: u8 = 0x80;
const MAX_BITS_MASK: u8 = 0x1f;
const INIT_BITS: u32 = 9;
const MAX_BITS: u32 = 16;
const CLEAR: u32 = 256;
/// First free code: after the 256 literals, and after CLEAR in block mode.
const FIRST_LITERALS: u32 = 256;

/// Decodes a compress(1) stream read from `inner` (which starts with the magic bytes).
pub(crate) struct Decoder<R> {
    inner: R,
    max_bits: u32,
    block_mode: bool,
    n_bits: u32,
    /// The largest code of the current width (`2^n_bits - 1`; `2^max_bits` at full width).
    max_code: u32,
    /// `2^max_bits`: no entry is added at or beyond it.
    table_end: u32,
    free_ent: u32,
    old_code: Option<u32>,
    fin_char: u8,
    prefix: Vec<u16>,
    suffix: Vec<u8>,
    /// Decoded bytes not yet handed out, in reverse order (popped from the end).
    pending: Vec<u8>,
    /// Codes read since the width last changed, modulo 8 (the position in the group).
    in_group: u32,
    bits: u64,
    n_bits_held: u32,
    done: bool,
}

fn corrupt(what: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!("corrupt Unix compress (.Z) data: {what}"),
    )
}

impl<R: BufRead> Decoder<R> {
    /// Reads the three header bytes; fails unless they are a compress(1) header.
    pub(crate) fn new(mut inner: R) -> io::Result<Decoder<R>> {
        let mut header = [0u8; 3];
        inner.read_exact(&mut header).map_err(|e| {
            if e.kind() == io::ErrorKind::UnexpectedEof {
                corrupt("file ends inside its 3-byte header")
            } else {
                e
            }
        })?;
        if header[..2] != MAGIC {
            return Err(corrupt("not a compress(1) header"));
        }
        let max_bits = u32::from(header[2] & MAX_BITS_MASK);
        if !(INIT_BITS..=MAX_BITS).contains(&max_bits) {
            return Err(corrupt(&format!(
                "largest code width {max_bits} bits (9 to 16 are valid)"
            )));
        }
        let block_mode = header[2] & BLOCK_MODE != 0;
        let table_end = 1u32 << max_bits;
        Ok(Decoder {
            inner,
            max_bits,
            block_mode,
            n_bits: INIT_BITS,
            max_code: width_max_code(INIT_BITS, max_bits),
            table_end,
            free_ent: if block_mode {
                FIRST_LITERALS + 1
            } else {
                FIRST_LITERALS
            },
            old_code: None,
            fin_char: 0,
            prefix: vec![0; table_end as usize],
            suffix: (0..table_end).map(|c| (c & 0xff) as u8).collect(),
            pending: Vec::new(),
            in_group: 0,
            bits: 0,
            n_bits_held: 0,
            done: false,
        })
    }

    /// The next `n_bits` code, `None` at the end of the input (fewer than a code's bits left:
    /// the final byte's padding, or nothing). Whole bytes left over mean the file was cut.
    fn next_code(&mut self) -> io::Result<Option<u32>> {
        while self.n_bits_held < self.n_bits {
            let buf = self.inner.fill_buf()?;
            let Some(&byte) = buf.first() else {
                if self.n_bits_held >= 8 {
                    return Err(io::Error::new(
                        io::ErrorKind::UnexpectedEof,
                        "Unix compress (.Z) data cut inside a code",
                    ));
                }
                return Ok(None);
            };
            self.inner.consume(1);
            self.bits |= u64::from(byte) << self.n_bits_held;
            self.n_bits_held += 8;
        }
        let code = (self.bits & ((1u64 << self.n_bits) - 1)) as u32;
        self.bits >>= self.n_bits;
        self.n_bits_held -= self.n_bits;
        self.in_group = (self.in_group + 1) % 8;
        Ok(Some(code))
    }

    /// Skips the rest of the current group of eight codes (compress(1) pads it out when the
    /// width changes or the table is cleared). The input may end inside the padding.
    fn skip_group_padding(&mut self) -> io::Result<()> {
        while self.in_group != 0 {
            if self.next_code()?.is_none() {
                break;
            }
        }
        Ok(())
    }

    /// Decodes codes until some bytes are pending or the stream ends.
    fn decode_more(&mut self) -> io::Result<()> {
        while self.pending.is_empty() && !self.done {
            if self.free_ent > self.max_code {
                self.skip_group_padding()?;
                self.n_bits += 1;
                self.max_code = width_max_code(self.n_bits, self.max_bits);
            }
            let Some(code) = self.next_code()? else {
                self.done = true;
                break;
            };
            let Some(old) = self.old_code else {
                if code >= FIRST_LITERALS {
                    return Err(corrupt(&format!("first code {code} is not a literal")));
                }
                self.fin_char = code as u8;
                self.old_code = Some(code);
                self.pending.push(code as u8);
                continue;
            };
            if code == CLEAR && self.block_mode {
                self.skip_group_padding()?;
                self.free_ent = FIRST_LITERALS;
                self.n_bits = INIT_BITS;
                self.max_code = width_max_code(INIT_BITS, self.max_bits);
                continue;
            }
            let mut c = code;
            if c >= self.free_ent {
                if c > self.free_ent {
                    return Err(corrupt(&format!(
                        "code {c} beyond the table's next entry {}",
                        self.free_ent
                    )));
                }
                // The KwKwK case: the string of the previous code and its first byte.
                self.pending.push(self.fin_char);
                c = old;
            }
            while c >= FIRST_LITERALS {
                let i = c as usize;
                self.pending.push(self.suffix[i]);
                c = u32::from(self.prefix[i]);
            }
            self.fin_char = self.suffix[c as usize];
            self.pending.push(self.fin_char);
            if self.free_ent < self.table_end {
                let i = self.free_ent as usize;
                self.prefix[i] = old as u16;
                self.suffix[i] = self.fin_char;
                self.free_ent += 1;
            }
            self.old_code = Some(code);
        }
        Ok(())
    }
}

/// The largest code at width `n_bits`: `2^n - 1`, or the whole table at the largest width.
/// As in gzip and ncompress, the start width 9 is never "the largest" (with 9-bit tables the
/// codes grow to 10 bits once the table is full).
fn width_max_code(n_bits: u32, max_bits: u32) -> u32 {
    if n_bits == max_bits && n_bits > INIT_BITS {
        1 << max_bits
    } else {
        (1 << n_bits) - 1
    }
}

impl<R: BufRead> Read for Decoder<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        self.decode_more()?;
        let n = buf.len().min(self.pending.len());
        for slot in buf.iter_mut().take(n) {
            // `pending` holds the string backwards: its first byte is last.
            *slot = self.pending.pop().unwrap_or_default();
        }
        Ok(n)
    }
}

/// Encodes `data` as compress(1) does, `max_bits` (9 to 16, clamped) the largest code width;
/// in block mode a CLEAR code restarts the table whenever it is full. For building `.Z` input
/// in tests and fuzzers (the reading path does not use it); written from the format's
/// description (ncompress `compress()`/`output()`): after a code is written, the width grows
/// when the next free entry exceeds the width's largest code, and a width change or a CLEAR
/// pads the group of eight codes out.
pub fn encode_unix_compress(data: &[u8], max_bits: u32, block_mode: bool) -> Vec<u8> {
    let max_bits = max_bits.clamp(INIT_BITS, MAX_BITS);
    let mut w = CodeWriter {
        out: vec![
            MAGIC[0],
            MAGIC[1],
            max_bits as u8 | if block_mode { BLOCK_MODE } else { 0 },
        ],
        acc: 0,
        held: 0,
        in_group: 0,
        n_bits: INIT_BITS,
    };
    let table_end = 1u32 << max_bits;
    let first = if block_mode {
        FIRST_LITERALS + 1
    } else {
        FIRST_LITERALS
    };
    let mut table: std::collections::HashMap<(u32, u8), u32> = std::collections::HashMap::new();
    let mut free_ent = first;
    let mut bytes = data.iter();
    let Some(&b0) = bytes.next() else {
        return w.out;
    };
    let mut ent = u32::from(b0);
    for &c in bytes {
        if let Some(&code) = table.get(&(ent, c)) {
            ent = code;
            continue;
        }
        w.put(ent, free_ent > width_max_code(w.n_bits, max_bits));
        if free_ent < table_end {
            table.insert((ent, c), free_ent);
            free_ent += 1;
        } else if block_mode {
            table.clear();
            free_ent = first;
            w.put(CLEAR, true);
            w.n_bits = INIT_BITS;
        }
        ent = u32::from(c);
    }
    w.put(ent, false);
    if w.held > 0 {
        w.out.push(w.acc as u8);
    }
    w.out
}

/// The bit packer of [`encode_unix_compress`].
struct CodeWriter {
    out: Vec<u8>,
    acc: u64,
    held: u32,
    in_group: u32,
    n_bits: u32,
}

impl CodeWriter {
    /// Writes `code`; with `boundary`, pads the group of eight out and grows the width by one.
    fn put(&mut self, code: u32, boundary: bool) {
        self.bits(u64::from(code));
        if boundary {
            while self.in_group != 0 {
                self.bits(0);
            }
            self.n_bits += 1;
        }
    }

    fn bits(&mut self, value: u64) {
        self.acc |= value << self.held;
        self.held += self.n_bits;
        while self.held >= 8 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.held -= 8;
        }
        self.in_group = (self.in_group + 1) % 8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(z: &[u8]) -> io::Result<Vec<u8>> {
        let mut out = Vec::new();
        Decoder::new(z)?.read_to_end(&mut out)?;
        Ok(out)
    }

    /// Lines with repeats and a varying part, so that codes of every width occur and the table
    /// fills (a 64 Ki-entry table fills after some hundred KB of such text).
    fn text(len: usize) -> Vec<u8> {
        let mut out = Vec::new();
        let mut x: u64 = 12345;
        while out.len() < len {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let line = format!(
                "G{:02} {:14} {:9}\n",
                x % 32,
                (x >> 20) % 100_000_000,
                x >> 50
            );
            out.extend_from_slice(line.as_bytes());
        }
        out.truncate(len);
        out
    }

    #[test]
    fn round_trips_every_width_and_mode() {
        for max_bits in [9, 10, 12, 16] {
            for block_mode in [true, false] {
                for len in [0, 1, 2, 100, 5_000, 300_000] {
                    let data = text(len);
                    let z = encode_unix_compress(&data, max_bits, block_mode);
                    assert_eq!(
                        decode(&z).expect("decodes"),
                        data,
                        "{max_bits} bits, block mode {block_mode}, {len} bytes"
                    );
                }
            }
        }
    }

    /// A fixture written by ncompress 4.2.4.6 (`compress -b 10`) from `text(30_000)`: an
    /// independent encoder, with its clear codes (ratio-driven) and the padding after each
    /// width change.
    #[test]
    fn reads_ncompress_output() {
        let z = include_bytes!("../tests/data/lzw_b10.Z");
        assert_eq!(decode(z).expect("decodes"), text(30_000));
    }

    #[test]
    fn header_and_code_errors() {
        assert!(decode(&[0x1f, 0x9d]).is_err(), "no flag byte");
        assert!(decode(&[0x1f, 0x9d, 0x88]).is_err(), "8-bit codes");
        assert!(decode(&[0x1f, 0x9d, 0x91]).is_err(), "17-bit codes");
        // First code 300 (9 bits, least significant bit first): not a literal.
        assert!(decode(&[0x1f, 0x9d, 0x90, 0x2c, 0x01]).is_err());
        // A code beyond the next free entry.
        assert!(decode(&[0x1f, 0x9d, 0x90, b'a', 0xfe, 0x03]).is_err());
        assert_eq!(decode(&[0x1f, 0x9d, 0x90]).expect("header only"), b"");
        // 16-bit codes are two whole bytes: a cut one byte into a code is reported.
        // Without block mode the full table stays at 16 bits to the end.
        let z = encode_unix_compress(&text(300_000), 16, false);
        let cut = &z[..z.len() - 1];
        let mut out = Vec::new();
        let mut d = Decoder::new(cut).expect("header");
        let e = d.read_to_end(&mut out).expect_err("cut inside a code");
        assert_eq!(e.kind(), io::ErrorKind::UnexpectedEof);
        assert!(text(300_000).starts_with(&out));
    }
}
