//! Opening files and streams: the only place in the crate that touches the file system.
//!
//! Formats are detected by content, never by file name:
//! - gzip by its magic bytes `1f 8b` (concatenated members are read through);
//! - bzip2 by `BZh1`..`BZh9` (concatenated streams, as pbzip2 writes, are read through);
//! - Unix compress (`.Z`, LZW) by `1f 9d` (see `lzw.rs`);
//! - zip by `PK 03 04`: an archive of exactly one file (directories aside), stored or
//!   deflated, its CRC checked at the end; any other count is refused naming the
//!   members. An archive whose central directory is cut off is read from its first local
//!   header, and the missing directory is the stream's error after the last byte decoded;
//! - Hatanaka-compressed RINEX (CRINEX 1.0/3.0) by `CRINEX VERS / TYPE` on its first line.
//!
//! Anything else that starts with binary bytes (another compression, a picture, UTF-16) is
//! refused with [`UNSUPPORTED`], never read as text. A stream that fails part way (a cut or
//! damaged file) yields every byte decoded before the damage, then the error: the readers keep
//! the records read and report the failure as their last skipped entry.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use crate::{Error, ObsReader};

/// Buffer size for file reading (large reads keep syscalls off the profile).
pub const READ_BUFFER_BYTES: usize = 1 << 18;

/// A boxed text stream, as returned by [`decode`] and [`open_text`].
pub type TextReader = Box<dyn BufRead + Send>;

/// The message (an [`io::ErrorKind::InvalidData`] error) for a file that is neither text nor
/// of a supported compression.
pub const UNSUPPORTED: &str = "unsupported compression or not a RINEX/SP3 text file";

/// How many leading bytes of a stream are looked at for binary content.
const SNIFF_BYTES: usize = 1024;

/// The compressions recognised by their first bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Compression {
    Gzip,
    Bzip2,
    UnixCompress,
    Zip,
}

impl Compression {
    fn sniff(head: &[u8]) -> Option<Compression> {
        match head {
            [0x1f, 0x8b, ..] => Some(Compression::Gzip),
            [b'B', b'Z', b'h', b'1'..=b'9', ..] => Some(Compression::Bzip2),
            [a, b, ..] if [*a, *b] == crate::lzw::MAGIC => Some(Compression::UnixCompress),
            // A local file header, or the end record of an empty archive.
            [b'P', b'K', 3, 4, ..] | [b'P', b'K', 5, 6, ..] => Some(Compression::Zip),
            _ => None,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Compression::Gzip => "gzip",
            Compression::Bzip2 => "bzip2",
            Compression::UnixCompress => "Unix compress",
            Compression::Zip => "zip",
        }
    }
}

/// Other formats named in the refusal (their magic bytes), so that the user knows what it is.
const OTHER_FORMATS: [(&[u8], &str); 5] = [
    (&[0xfd, b'7', b'z', b'X', b'Z', 0], "xz"),
    (&[0x28, 0xb5, 0x2f, 0xfd], "zstd"),
    (&[b'7', b'z', 0xbc, 0xaf, 0x27, 0x1c], "7-zip"),
    (&[b'R', b'a', b'r', b'!', 0x1a, 0x07], "rar"),
    (&[0x04, 0x22, 0x4d, 0x18], "lz4"),
];

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, message)
}

/// Whether `head` holds a byte that no RINEX or SP3 text has: NUL, a C0 control other than
/// tab, line feed, vertical tab, form feed and carriage return, or DEL. (Bytes above 0x7f pass:
/// comments may hold UTF-8 or Latin-1 names.)
fn looks_binary(head: &[u8]) -> bool {
    head.iter()
        .take(SNIFF_BYTES)
        .any(|&b| matches!(b, 0..=8 | 14..=31 | 127))
}

/// Refuses `text` when its first [`SNIFF_BYTES`] are binary; `inside` names the compression it
/// came out of, if any. The bytes looked at are read ahead (a decoder may hand out a few bytes a
/// read) and put back in front of the stream.
fn refuse_binary(mut text: TextReader, inside: Option<Compression>) -> io::Result<TextReader> {
    let mut head = Vec::with_capacity(SNIFF_BYTES);
    let mut failed = None;
    while head.len() < SNIFF_BYTES {
        let buf = match text.fill_buf() {
            Ok(buf) => buf,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            // A stream damaged in its first bytes: the reader meets the error after them,
            // where it reads (a header cut short names its line).
            Err(e) => {
                failed = Some(e);
                break;
            }
        };
        if buf.is_empty() {
            break;
        }
        let n = buf.len().min(SNIFF_BYTES - head.len());
        head.extend_from_slice(&buf[..n]);
        text.consume(n);
    }
    if looks_binary(&head) {
        let named = OTHER_FORMATS
            .iter()
            .find(|(magic, _)| head.starts_with(magic))
            .map(|(_, name)| *name);
        return Err(invalid(match (named, inside) {
            (Some(name), None) => format!("unsupported compression ({name})"),
            (Some(name), Some(outer)) => {
                format!("unsupported compression ({name} inside {})", outer.name())
            }
            (None, None) => UNSUPPORTED.to_string(),
            (None, Some(outer)) => format!("{UNSUPPORTED} (inside {})", outer.name()),
        }));
    }
    let rest: TextReader = match failed {
        Some(e) => Box::new(BufReader::new(ThenFail {
            inner: Box::new(io::empty()),
            error: Some(e),
        })),
        None => text,
    };
    Ok(Box::new(Cursor::new(head).chain(rest)))
}

/// Unwraps `reader` when it starts with the magic bytes of gzip, bzip2, Unix compress or zip
/// (one member), and returns it unchanged when it starts with text; binary content of any other
/// kind is an [`io::ErrorKind::InvalidData`] error ([`UNSUPPORTED`]). Seeking is needed for
/// zip only (its directory is at its end); a file or bytes in memory qualify.
pub fn decompress<R: BufRead + Seek + Send + 'static>(mut reader: R) -> io::Result<TextReader> {
    let kind = Compression::sniff(reader.fill_buf()?);
    let buffered = |r: Box<dyn Read + Send>| -> TextReader {
        Box::new(BufReader::with_capacity(READ_BUFFER_BYTES, r))
    };
    let text: TextReader = match kind {
        None => Box::new(reader),
        Some(Compression::Gzip) => buffered(Box::new(flate2::bufread::MultiGzDecoder::new(reader))),
        Some(Compression::Bzip2) => buffered(Box::new(bzip2::bufread::MultiBzDecoder::new(reader))),
        Some(Compression::UnixCompress) => buffered(Box::new(crate::lzw::Decoder::new(reader)?)),
        Some(Compression::Zip) => buffered(zip_member(reader)?),
    };
    refuse_binary(text, kind)
}

/// The decompressed content of the one file of the zip archive `reader`.
fn zip_member<R: BufRead + Seek + Send + 'static>(
    mut reader: R,
) -> io::Result<Box<dyn Read + Send>> {
    let start = reader.stream_position()?;
    let mut archive = match zip::ZipArchive::new(&mut reader) {
        Ok(a) => a,
        Err(e) => {
            // No usable central directory (a cut archive): read the first member from its
            // local header, and report the damage after its last byte.
            reader.seek(SeekFrom::Start(start))?;
            return zip_member_from_local_header(reader, e.to_string());
        }
    };
    // The files of the directory (folders end with a slash), without reading their headers.
    let files: Vec<(usize, String)> = archive
        .file_names_raw()
        .enumerate()
        .filter(|(_, raw)| !raw.ends_with(b"/") && !raw.ends_with(b"\\"))
        .map(|(i, raw)| (i, String::from_utf8_lossy(raw).into_owned()))
        .collect();
    let [(index, name)] = files.as_slice() else {
        let mut names: Vec<&str> = files.iter().take(3).map(|(_, n)| n.as_str()).collect();
        if files.len() > 3 {
            names.push("...");
        }
        return Err(invalid(format!(
            "zip archive of {} files{}: one RINEX/SP3 file expected",
            files.len(),
            if names.is_empty() {
                String::new()
            } else {
                format!(" ({})", names.join(", "))
            }
        )));
    };
    let f = archive.by_index_raw(*index).map_err(zip_error)?;
    if f.encrypted() {
        return Err(invalid(format!("zip member {name} is encrypted")));
    }
    let method = f.compression();
    let (data_start, compressed, size, crc) =
        (f.data_start(), f.compressed_size(), f.size(), f.crc32());
    drop(f);
    drop(archive);
    // Set by `by_index_raw`, which reads the local header.
    let data_start =
        data_start.ok_or_else(|| invalid(format!("zip member {name}: no local header")))?;
    reader.seek(SeekFrom::Start(data_start))?;
    let body = reader.take(compressed);
    let content = member_decoder(body, method, name)?;
    Ok(Box::new(CrcChecked {
        inner: content,
        crc: flate2::Crc::new(),
        expected_crc: crc,
        expected_size: size,
        name: name.to_string(),
    }))
}

fn zip_error(e: zip::result::ZipError) -> io::Error {
    match e {
        zip::result::ZipError::Io(e) => e,
        other => invalid(format!("zip archive: {other}")),
    }
}

/// The decoder of a zip member's data for its compression method.
fn member_decoder<R: BufRead + Send + 'static>(
    body: R,
    method: zip::CompressionMethod,
    name: &str,
) -> io::Result<Box<dyn Read + Send>> {
    if method == zip::CompressionMethod::Stored {
        Ok(Box::new(body))
    } else if method == zip::CompressionMethod::DEFLATE {
        Ok(Box::new(flate2::bufread::DeflateDecoder::new(body)))
    } else {
        Err(invalid(format!(
            "zip member {name}: compression method {method} not supported (stored and deflate are)"
        )))
    }
}

/// Reads the first member of a zip archive whose central directory could not be read, from its
/// local header; the stream ends with an error saying so (`directory` is why).
fn zip_member_from_local_header<R: BufRead + Send + 'static>(
    mut reader: R,
    directory: String,
) -> io::Result<Box<dyn Read + Send>> {
    const LOCAL_HEADER_BYTES: usize = 30;
    const ENCRYPTED: u16 = 1;
    const SIZES_AFTER_DATA: u16 = 8;
    let damaged = |what: &str| invalid(format!("zip archive damaged ({directory}); {what}"));
    let mut h = [0u8; LOCAL_HEADER_BYTES];
    if reader.read_exact(&mut h).is_err() || !h.starts_with(b"PK\x03\x04") {
        return Err(damaged("no file header at its start"));
    }
    let u16_at = |i: usize| u16::from_le_bytes([h[i], h[i + 1]]);
    let u32_at = |i: usize| u32::from_le_bytes([h[i], h[i + 1], h[i + 2], h[i + 3]]);
    let (flags, method, compressed) = (u16_at(6), u16_at(8), u32_at(18));
    let skip = u64::from(u16_at(26)) + u64::from(u16_at(28));
    let mut name = Vec::new();
    (&mut reader)
        .take(u64::from(u16_at(26)))
        .read_to_end(&mut name)?;
    let name = String::from_utf8_lossy(&name).into_owned();
    io::copy(
        &mut (&mut reader).take(skip - u64::from(u16_at(26))),
        &mut io::sink(),
    )?;
    if flags & ENCRYPTED != 0 {
        return Err(damaged(&format!("its member {name} is encrypted")));
    }
    let size_known = flags & SIZES_AFTER_DATA == 0 && compressed != u32::MAX;
    #[allow(deprecated)] // from_u16 is the only way from a method number without features
    let method = zip::CompressionMethod::from_u16(method);
    if method == zip::CompressionMethod::Stored && !size_known {
        return Err(damaged(&format!("its stored member {name} has no size")));
    }
    let limit = if size_known {
        u64::from(compressed)
    } else {
        u64::MAX
    };
    let content = member_decoder(reader.take(limit), method, &name)?;
    Ok(Box::new(ThenFail {
        inner: content,
        error: Some(invalid(format!(
            "zip archive damaged ({directory}): {name} read up to here"
        ))),
    }))
}

/// A zip member's content, checked against the size and CRC-32 of the archive's directory
/// when it ends.
struct CrcChecked {
    inner: Box<dyn Read + Send>,
    crc: flate2::Crc,
    expected_crc: u32,
    expected_size: u64,
    name: String,
}

impl Read for CrcChecked {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.crc.update(&buf[..n]);
        if n == 0 && !buf.is_empty() {
            // The size is counted modulo 2^32 by the CRC; the directory's is exact.
            let size_ok = u64::from(self.crc.amount()) == self.expected_size & 0xffff_ffff;
            if !size_ok || self.crc.sum() != self.expected_crc {
                return Err(invalid(format!(
                    "zip member {}: damaged (size or CRC-32 differs from the archive's directory)",
                    self.name
                )));
            }
        }
        Ok(n)
    }
}

/// A stream that ends with an error instead of its end of file (once; then it ends).
struct ThenFail {
    inner: Box<dyn Read + Send>,
    error: Option<io::Error>,
}

impl Read for ThenFail {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n == 0 && !buf.is_empty() {
            if let Some(e) = self.error.take() {
                return Err(e);
            }
        }
        Ok(n)
    }
}

/// Whether a first line is a CRINEX version line (`CRINEX VERS   / TYPE` in columns 61-80).
fn is_crinex_first_line(line: &[u8]) -> bool {
    line.len() > 60 && line[60..].starts_with(b"CRINEX VERS")
}

/// Decodes `reader` into plain RINEX text: decompresses it (see [`decompress`]), and decodes
/// Hatanaka compression if its first line says CRINEX. Plain text passes through.
pub fn decode<R: BufRead + Seek + Send + 'static>(reader: R) -> Result<TextReader, Error> {
    let mut text = decompress(reader)?;
    // Read the first line (bounded), look at it, and put it back in front of the stream.
    let mut first = Vec::with_capacity(128);
    (&mut text).take(4096).read_until(b'\n', &mut first)?;
    let crinex = is_crinex_first_line(first.strip_suffix(b"\n").unwrap_or(&first));
    let joined = Cursor::new(first).chain(text);
    if crinex {
        crinex_decoder(joined)
    } else {
        Ok(Box::new(joined))
    }
}

fn crinex_decoder<R: BufRead + Send + 'static>(reader: R) -> Result<TextReader, Error> {
    let d = crate::crinex::Decoder::new(reader)?;
    Ok(Box::new(d))
}

/// Opens `path` as plain RINEX text, decompressing and decoding CRINEX (detected by content).
pub fn open_text(path: &Path) -> Result<TextReader, Error> {
    let file = BufReader::with_capacity(READ_BUFFER_BYTES, File::open(path)?);
    decode(file)
}

/// Opens an observation file (plain, CRINEX, either compressed; detected by content) and
/// reads its header.
pub fn open(path: &Path) -> Result<ObsReader<TextReader>, Error> {
    ObsReader::new(open_text(path)?)
}

/// Opens `path` for reading text, decompressing it as [`decompress`] does (by content, not by
/// the file name).
pub fn open_decompressed(path: &Path) -> io::Result<TextReader> {
    decompress(BufReader::with_capacity(
        READ_BUFFER_BYTES,
        File::open(path)?,
    ))
}

/// Reads the whole (decompressed) content of `path` into memory; for small files in tests.
pub fn read_decompressed(path: &Path) -> io::Result<Vec<u8>> {
    let mut out = Vec::new();
    open_decompressed(path)?.read_to_end(&mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write as _;

    /// Text of `lines` RINEX-like lines (long enough for several deflate/bzip2 blocks when
    /// asked).
    fn text(lines: usize) -> Vec<u8> {
        (0..lines)
            .map(|i| {
                format!(
                    "G{:02} {:14.3} {:14.3} line {i}\n",
                    i % 32,
                    i as f64 * 1.5,
                    i as f64 / 7.0
                )
            })
            .collect::<String>()
            .into_bytes()
    }

    fn gzip(data: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(data).expect("in memory");
        e.finish().expect("in memory")
    }

    fn bzip2(data: &[u8]) -> Vec<u8> {
        let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
        e.write_all(data).expect("in memory");
        e.finish().expect("in memory")
    }

    /// A zip archive of `members` (name, content), each with `method`.
    fn zip(members: &[(&str, &[u8])], method: zip::CompressionMethod) -> Vec<u8> {
        let mut w = zip::ZipWriter::new(Cursor::new(Vec::new()));
        for (name, data) in members {
            let options = zip::write::SimpleFileOptions::default().compression_method(method);
            if name.ends_with('/') {
                w.add_directory(*name, options).expect("in memory");
            } else {
                w.start_file(*name, options).expect("in memory");
                w.write_all(data).expect("in memory");
            }
        }
        w.finish().expect("in memory").into_inner()
    }

    /// Everything `bytes` decompresses to, and the error that ended it, if any.
    fn read_all(bytes: Vec<u8>) -> io::Result<(Vec<u8>, Option<io::Error>)> {
        let mut r = decompress(Cursor::new(bytes))?;
        let mut out = Vec::new();
        let end = r.read_to_end(&mut out).err();
        Ok((out, end))
    }

    fn check_same(bytes: Vec<u8>, expected: &[u8], what: &str) {
        let (out, end) = read_all(bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(end.is_none(), "{what}: {end:?}");
        assert!(
            out == expected,
            "{what}: {} bytes, {} expected",
            out.len(),
            expected.len()
        );
    }

    #[test]
    fn every_compression_gives_the_text() {
        let t = text(20_000);
        check_same(t.clone(), &t, "plain");
        check_same(gzip(&t), &t, "gzip");
        check_same(
            [gzip(&t[..1000]), gzip(&t[1000..])].concat(),
            &t,
            "gzip, 2 members",
        );
        check_same(bzip2(&t), &t, "bzip2");
        check_same(
            [bzip2(&t[..1000]), bzip2(&t[1000..])].concat(),
            &t,
            "bzip2, 2 streams",
        );
        for bits in [9, 12, 16] {
            check_same(crate::encode_unix_compress(&t, bits, true), &t, "compress");
        }
        for method in [
            zip::CompressionMethod::Stored,
            zip::CompressionMethod::DEFLATE,
        ] {
            check_same(zip(&[("a.rnx", &t)], method), &t, &format!("zip {method}"));
            // A directory entry beside the one file is no second member.
            check_same(
                zip(&[("d/", b""), ("d/a.rnx", &t)], method),
                &t,
                "zip with a folder",
            );
        }
    }

    #[test]
    fn zip_of_other_than_one_file_is_refused_naming_them() {
        let t = text(10);
        let two = zip(
            &[("a.rnx", &t), ("b.rnx", &t)],
            zip::CompressionMethod::DEFLATE,
        );
        let e = read_all(two).expect_err("two members");
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert_eq!(
            e.to_string(),
            "zip archive of 2 files (a.rnx, b.rnx): one RINEX/SP3 file expected"
        );
        let none = zip(&[], zip::CompressionMethod::DEFLATE);
        let e = read_all(none).expect_err("empty");
        assert_eq!(
            e.to_string(),
            "zip archive of 0 files: one RINEX/SP3 file expected"
        );
    }

    /// A zip cut anywhere in its member's data (directory gone) gives a prefix of the text and
    /// then an error; a damaged byte inside the data is caught by the CRC at the end at worst.
    #[test]
    fn damaged_zip_keeps_what_was_decoded() {
        let t = text(20_000);
        let z = zip(&[("a.rnx", &t)], zip::CompressionMethod::DEFLATE);
        for k in 1..10 {
            let at = 40 + (z.len() - 200) * k / 10;
            let (out, end) = read_all(z[..at].to_vec()).expect("local header readable");
            assert!(t.starts_with(&out), "cut at {at}");
            assert!(end.is_some(), "cut at {at}: no error");
            assert!(!out.is_empty() || k == 1, "cut at {at}: nothing decoded");
        }
        let mut flipped = z.clone();
        flipped[z.len() / 2] ^= 0x55;
        let (out, end) = read_all(flipped).expect("directory intact");
        assert!(end.is_some() || out == t, "a damaged byte went unnoticed");
    }

    #[test]
    fn cut_bzip2_and_compress_keep_a_prefix() {
        let t = text(60_000);
        for (what, bytes) in [
            ("bzip2", bzip2(&t)),
            ("compress", crate::encode_unix_compress(&t, 16, true)),
        ] {
            let at = bytes.len() * 2 / 3;
            let r = read_all(bytes[..at].to_vec());
            let (out, end) = r.unwrap_or_else(|e| panic!("{what}: {e}"));
            assert!(t.starts_with(&out) && out.len() < t.len(), "{what}");
            if what == "bzip2" {
                assert!(end.is_some(), "a cut bzip2 stream is reported");
                assert!(
                    !out.is_empty(),
                    "bzip2: the whole blocks before the cut are kept"
                );
            }
        }
    }

    #[test]
    fn binary_content_is_refused() {
        let e = read_all(vec![0, 1, 2, 3, 200, 17]).expect_err("binary");
        assert_eq!(e.to_string(), UNSUPPORTED);
        let e = read_all(b"\xfd7zXZ\0\0\x04".to_vec()).expect_err("xz");
        assert_eq!(e.to_string(), "unsupported compression (xz)");
        let e = read_all(gzip(b"\x89PNG\r\n\x1a\n")).expect_err("png in gzip");
        assert_eq!(e.to_string(), format!("{UNSUPPORTED} (inside gzip)"));
        // The whole first KiB is looked at, however few bytes a decoder hands out a read
        // (fuzz_obs finding: a NUL 500 bytes into a .Z file passed).
        let mut t = text(100);
        t[500] = 0;
        for z in [
            crate::encode_unix_compress(&t, 16, true),
            bzip2(&t),
            gzip(&t),
        ] {
            assert_eq!(
                read_all(z).expect_err("NUL in the first KiB").kind(),
                io::ErrorKind::InvalidData
            );
        }
        // Text with UTF-8 and tabs passes.
        check_same(
            "OBSERVER\t\u{e9}\n".as_bytes().to_vec(),
            "OBSERVER\t\u{e9}\n".as_bytes(),
            "utf-8",
        );
        check_same(Vec::new(), b"", "empty");
    }
}
