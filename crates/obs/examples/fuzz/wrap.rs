//! The compressed inputs of the fuzzers (issue 16): a (mutated) plain input wrapped in one of
//! the compressions `obs::decompress` detects (gzip, bzip2, zip with one member, stored or
//! deflated, Unix compress at a random width, block mode or not), sometimes a zip of two
//! members or none; then, half the time, damaged: cut at a random byte and/or a few bytes
//! flipped. An undamaged wrap must decompress to the plain input exactly (`check_roundtrip`).

use std::io::{Cursor, Read, Write};

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A compressed input built from `plain`, and `Some(plain)` when it was left undamaged (its
/// decompression must then give `plain` back).
pub struct Wrapped {
    pub bytes: Vec<u8>,
    pub intact: Option<Vec<u8>>,
}

fn gzip(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(data).expect("in memory");
    e.finish().expect("in memory")
}

fn bzip2(data: &[u8]) -> Vec<u8> {
    let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
    e.write_all(data).expect("in memory");
    e.finish().expect("in memory")
}

fn zip(members: &[&[u8]], deflate: bool) -> Vec<u8> {
    let method = if deflate {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let mut w = zip::ZipWriter::new(Cursor::new(Vec::new()));
    for (i, data) in members.iter().enumerate() {
        let options = zip::write::SimpleFileOptions::default().compression_method(method);
        w.start_file(format!("member{i}.rnx"), options)
            .expect("in memory");
        w.write_all(data).expect("in memory");
    }
    w.finish().expect("in memory").into_inner()
}

/// `plain` in a random compression, damaged half the time.
pub fn wrap(rng: &mut ChaCha8Rng, plain: &[u8]) -> Wrapped {
    let (mut bytes, one_member) = match rng.gen_range(0..12) {
        0..=1 => (gzip(plain), true),
        2..=3 => (bzip2(plain), true),
        4..=5 => (zip(&[plain], true), true),
        6 => (zip(&[plain], false), true),
        7 => (zip(&[plain, plain], rng.gen_bool(0.5)), false),
        8 => (zip(&[], true), false),
        _ => (
            obs::encode_unix_compress(plain, rng.gen_range(9..=16), rng.gen_bool(0.8)),
            true,
        ),
    };
    let mut damaged = false;
    if rng.gen_bool(0.5) {
        if rng.gen_bool(0.7) {
            bytes.truncate(rng.gen_range(0..=bytes.len()));
            damaged = true;
        }
        for _ in 0..rng.gen_range(0..4) {
            if bytes.is_empty() {
                break;
            }
            let i = rng.gen_range(0..bytes.len());
            bytes[i] ^= 1 << rng.gen_range(0..8);
            damaged = true;
        }
    }
    Wrapped {
        bytes,
        intact: (one_member && !damaged).then(|| plain.to_vec()),
    }
}

/// Whether `obs::decompress` treats `bytes` as compressed (for `replay`).
#[allow(dead_code)] // fuzz_obs has no replay
pub fn looks_compressed(bytes: &[u8]) -> bool {
    bytes.starts_with(&[0x1f, 0x8b])
        || bytes.starts_with(&[0x1f, 0x9d])
        || bytes.starts_with(b"BZh")
        || bytes.starts_with(b"PK")
}

/// An undamaged wrap of text decompresses to exactly that text. (Text whose first KiB holds a
/// control byte is refused as binary: nothing to compare then.)
pub fn check_roundtrip(bytes: &[u8], plain: &[u8]) {
    let binary = plain
        .iter()
        .take(1024)
        .any(|&b| matches!(b, 0..=8 | 14..=31 | 127));
    let opened = obs::decompress(Cursor::new(bytes.to_vec()));
    if binary {
        assert!(
            opened.is_err(),
            "binary content inside a compression passed"
        );
        return;
    }
    let mut out = Vec::new();
    opened
        .expect("an intact compressed text opens")
        .read_to_end(&mut out)
        .expect("an intact compressed text reads to its end");
    assert!(
        out == plain,
        "decompressed {} bytes, {} compressed",
        out.len(),
        plain.len()
    );
}
