//! Issue 16 (station and archive files): compressed and damaged inputs through the binary.
//! Every compressed variant is built here at run time from the shared files (zip and bzip2 by
//! the same crates the reader uses, `.Z` by `obs::encode_unix_compress`, whose output gzip -d
//! and ncompress decode identically), in a temporary folder, under names that say nothing of
//! the format: detection is by content.

use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::atomic::{AtomicUsize, Ordering};

mod common;
use common::{pvt_app, rinex};

const NAV_2023: &str = "BRDC00IGS_R_20230010000_01D_MN.rnx.gz";
const TLSE_2023_10S: &str = "TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz";
const SP3_2023: &str = "COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz";

fn temp_dir(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "pvt-archives-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The decompressed content of a shared gzip file (flate2, independently of the app).
fn gunzip(name: &str) -> Vec<u8> {
    let mut out = Vec::new();
    flate2::read::MultiGzDecoder::new(std::fs::File::open(rinex(name)).expect("shared file"))
        .read_to_end(&mut out)
        .expect("gunzips");
    out
}

fn gzip(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    e.write_all(data).expect("in memory");
    e.finish().expect("in memory")
}

fn bzip2(data: &[u8]) -> Vec<u8> {
    let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::default());
    e.write_all(data).expect("in memory");
    e.finish().expect("in memory")
}

/// A zip archive of `members` (name, content), deflated or stored.
fn zip(members: &[(&str, &[u8])], deflate: bool) -> Vec<u8> {
    let method = if deflate {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, data) in members {
        let options = zip::write::SimpleFileOptions::default().compression_method(method);
        w.start_file(*name, options).expect("in memory");
        w.write_all(data).expect("in memory");
    }
    w.finish().expect("in memory").into_inner()
}

/// Every compressed form of `text` the reader supports, by name.
fn variants(text: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    vec![
        ("gzip", gzip(text)),
        ("zip-deflate", zip(&[("member.txt", text)], true)),
        ("zip-stored", zip(&[("member.txt", text)], false)),
        ("bzip2", bzip2(text)),
        ("compress-16", obs::encode_unix_compress(text, 16, true)),
        ("compress-12", obs::encode_unix_compress(text, 12, false)),
    ]
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write");
    p.display().to_string()
}

fn ok(out: &Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what}: exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).expect("UTF-8")
}

fn solve(obs: &str, nav: &str) -> Output {
    pvt_app(&["solve", "--obs", obs, "--nav", nav])
}

/// `inspect`'s report without its first line (the file name).
fn inspect(path: &str) -> String {
    let out = ok(&pvt_app(&["inspect", path]), path);
    out.lines().skip(1).collect::<Vec<_>>().join("\n")
}

/// Acceptance (issue 16, item 4): the navigation, observation and SP3 files in each supported
/// compression give `solve` rows byte-identical to the plain files, and `inspect` (which reads
/// observation files) the same report.
#[test]
fn issue_16_every_compression_solves_and_inspects_like_the_plain_file() {
    let dir = temp_dir("variants");
    let nav_text = gunzip(NAV_2023);
    let obs_text = gunzip(TLSE_2023_10S); // CRINEX 3 text
    let nav_plain = write(&dir, "nav-plain", &nav_text);
    let obs_plain = write(&dir, "obs-plain", &obs_text);
    let reference = ok(&solve(&obs_plain, &nav_plain), "plain files");
    assert!(reference.lines().count() > 10, "{reference}");
    let obs_report = inspect(&obs_plain);
    let sp3_text = gunzip(SP3_2023);
    let sp3_plain = write(&dir, "sp3-plain", &sp3_text);
    let precise =
        |obs: &str, sp3: &str| pvt_app(&["solve", "--obs", obs, "--nav", &nav_plain, "--sp3", sp3]);
    let precise_reference = ok(&precise(&obs_plain, &sp3_plain), "plain SP3");
    let all = variants(&nav_text)
        .into_iter()
        .zip(variants(&obs_text))
        .zip(variants(&sp3_text));
    for (((kind, nav), (_, obs)), (_, sp3)) in all {
        let nav = write(&dir, &format!("nav-{kind}"), &nav);
        let obs = write(&dir, &format!("obs-{kind}"), &obs);
        let sp3 = write(&dir, &format!("sp3-{kind}"), &sp3);
        let rows = ok(&solve(&obs, &nav), kind);
        assert!(
            rows == reference,
            "{kind}: solve rows differ from the plain files'"
        );
        assert_eq!(inspect(&obs), obs_report, "{kind}: observation report");
        let rows = ok(&precise(&obs_plain, &sp3), kind);
        assert!(
            rows == precise_reference,
            "{kind}: --sp3 rows differ from the plain SP3's"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 16: folders given to `--obs` and `--nav` are sorted by content through every
/// compression (names without extensions), and a binary file among them is passed over.
#[test]
fn issue_16_folder_inputs_are_sniffed_through_every_compression() {
    let nav_text = gunzip(NAV_2023);
    let obs_text = gunzip(TLSE_2023_10S);
    let plain = temp_dir("folder-plain");
    let reference = ok(
        &solve(
            &write(&plain, "o", &obs_text),
            &write(&plain, "n", &nav_text),
        ),
        "plain files",
    );
    for ((kind, nav), (_, obs)) in variants(&nav_text).into_iter().zip(variants(&obs_text)) {
        let dir = temp_dir("folder");
        write(&dir, "a", &obs);
        write(&dir, "b", &nav);
        write(&dir, "c", &[0x89, b'P', b'N', b'G', 0, 0, 1, 2]);
        let d = dir.display().to_string();
        let out = dir.join("out.csv");
        let run = pvt_app(&[
            "solve",
            "--obs",
            &d,
            "--nav",
            &d,
            "--out",
            &out.display().to_string(),
        ]);
        ok(&run, kind);
        let rows = std::fs::read_to_string(&out).expect("output written");
        assert!(rows == reference, "{kind}: rows from the folder differ");
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&plain);
}

/// The complete lines of `decoded` (up to its last line end).
fn complete_lines(decoded: &[u8]) -> &[u8] {
    let end = decoded
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    &decoded[..end]
}

/// What a damaged stream decodes to before it fails, read by `reader` to its error.
fn decoded_prefix(mut reader: impl std::io::Read) -> Vec<u8> {
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    loop {
        match reader.read(&mut buf) {
            Ok(0) | Err(_) => return out,
            Ok(n) => out.extend_from_slice(&buf[..n]),
        }
    }
}

/// Solves `obs` with `damaged` (a cut navigation file) and with the plain text of every
/// complete line decoded before the damage: the rows must be identical, and the damage a
/// reported skip.
fn check_cut(dir: &Path, obs: &str, damaged: &[u8], prefix: &[u8], case: &str) {
    let cut = write(dir, "cut", damaged);
    let plain = write(dir, "cut-plain", complete_lines(prefix));
    let run = solve(obs, &cut);
    let rows = ok(&run, case);
    let reference = ok(&solve(obs, &plain), &format!("{case}, plain prefix"));
    assert!(
        rows == reference,
        "{case}: rows differ from the decoded prefix's"
    );
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains(&format!("{cut}: ")) && err.contains("navigation record(s) skipped"),
        "{case}: the damage is not reported: {err}"
    );
}

/// Issue 16 (regression): a cut navigation gzip keeps every complete line decoded before the
/// cut. The read-ahead used to drop its whole last 256 KiB block on the error, so any cut file
/// under 256 KiB of text was fatal. Cases: the 0759 navigation text (95 KB) gzipped here and
/// the shared cbw10010.21n.gz (110 KB of text), each cut at five points.
#[test]
fn issue_16_cut_navigation_gzip_solves_with_the_records_before_the_cut() {
    let dir = temp_dir("cut-gzip");
    let nav_0759 = gzip(&std::fs::read(rinex("07590920.05n")).expect("shared file"));
    let cbw1 = std::fs::read(rinex("cbw10010.21n.gz")).expect("shared file");
    for (obs, gz) in [
        (rinex("07590920.05o"), nav_0759),
        (rinex("zimm0010.21o"), cbw1),
    ] {
        for k in [3, 4, 5, 6, 7] {
            let at = gz.len() * k / 8 + k; // off any block boundary
            let prefix = decoded_prefix(flate2::read::MultiGzDecoder::new(&gz[..at]));
            let case = format!(
                "{obs} with its navigation gzip cut at byte {at} of {}",
                gz.len()
            );
            check_cut(&dir, &obs, &gz[..at], &prefix, &case);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 16: the same for the other compressions. A zip cut in its member's data (its
/// directory gone) is read from its local header; a bzip2 file keeps its whole blocks before
/// the cut (bzip2 decodes a block only once it is whole); a `.Z` file keeps the codes before the
/// cut. Each is solved like the plain text of the complete lines decoded before the damage.
#[test]
fn issue_16_cut_zip_bzip2_and_compress_navigation_keep_what_was_decoded() {
    let dir = temp_dir("cut-other");
    let obs = rinex(TLSE_2023_10S);
    let nav_text = gunzip(NAV_2023);
    let nav_bytes = std::fs::read(rinex("07590920.05n")).expect("shared file");
    let zip_0759 = zip(&[("07590920.05n", &nav_bytes)], true);
    let cases = [
        ("zip", zip(&[("brdc.rnx", &nav_text)], true)),
        ("bzip2", bzip2(&nav_text)),
        ("compress", obs::encode_unix_compress(&nav_text, 16, true)),
    ];
    for (kind, bytes) in &cases {
        for k in [4, 6] {
            let at = bytes.len() * k / 7 + 11;
            let prefix = decoded_prefix(
                obs::decompress(std::io::Cursor::new(bytes[..at].to_vec())).expect("opens"),
            );
            assert!(
                prefix.len() > 100_000,
                "{kind}: {} bytes decoded",
                prefix.len()
            );
            let case = format!(
                "BRDC 2023-001 as {kind} cut at byte {at} of {}",
                bytes.len()
            );
            check_cut(&dir, &obs, &bytes[..at], &prefix, &case);
        }
    }
    // A small zip cut (the 0759 file, 95 KB of text), checked against flate2 reading the
    // member's deflate data from its local header (30 bytes + the name).
    let data_start = 30 + "07590920.05n".len();
    let at = zip_0759.len() * 3 / 5;
    let prefix = decoded_prefix(flate2::read::DeflateDecoder::new(&zip_0759[data_start..at]));
    let obs_0759 = rinex("07590920.05o");
    check_cut(&dir, &obs_0759, &zip_0759[..at], &prefix, "0759 zip cut");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 16: a zip of two files, an empty zip, and binary files (another compression, a
/// picture) are refused in one line naming the file and what is valid (exit 2), for the
/// navigation and the observation side alike.
#[test]
fn issue_16_unsupported_archives_are_refused_in_one_line_naming_the_file() {
    let dir = temp_dir("refused");
    let nav = std::fs::read(rinex("07590920.05n")).expect("shared file");
    let obs = rinex("07590920.05o");
    let two = write(
        &dir,
        "two.zip",
        &zip(&[("a.05n", &nav), ("b.05n", &nav)], true),
    );
    let empty = write(&dir, "empty.zip", &zip(&[], true));
    let xz = write(
        &dir,
        "nav.xz",
        b"\xfd7zXZ\0\0\x04\xe6\xd6\xb4\x46\x02\0!\x01",
    );
    let png = write(&dir, "nav.png", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR");
    for (path, says) in [
        (
            &two,
            "zip archive of 2 files (a.05n, b.05n): one RINEX/SP3 file expected",
        ),
        (
            &empty,
            "zip archive of 0 files: one RINEX/SP3 file expected",
        ),
        (&xz, "unsupported compression (xz)"),
        (&png, "unsupported compression or not a RINEX/SP3 text file"),
    ] {
        for run in [solve(&obs, path), solve(path, &rinex("07590920.05n"))] {
            let err = String::from_utf8_lossy(&run.stderr);
            assert_eq!(run.status.code(), Some(2), "{path}: {err}");
            assert_eq!(err.lines().count(), 1, "{path}: {err}");
            assert!(
                err.contains(path.as_str()) && err.contains(says),
                "{path}: {err}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
