//! Mutation fuzzer for the observation reader, the CRINEX decoder and the writer (stable Rust,
//! no nightly: a seeded random mutator, every input run under `catch_unwind`).
//!
//! Seeds are real files of `$PVT_DATA_DIR` (plain RINEX 2/3/4, CRINEX 1/3, and the bad files),
//! cut to a random number of lines. Each input gets 1-8 mutations: bit flips, truncation, line
//! deletion, duplication and swap, digit changes, inserted bytes (blanks, line ends, `>`, `&`,
//! signs), long digit runs, CRLF line ends. One input in eight is then wrapped in a compression
//! (gzip, bzip2, zip, Unix compress; see `fuzz/wrap.rs`) and half of those damaged (cut, bytes
//! flipped); an undamaged wrap must decompress to the input exactly. It is then decoded
//! (`obs::decode`: compression/CRINEX detection), read to the end, and what was read is written
//! back with `ObsWriter`. Errors are fine; a panic is a finding: the input is saved and counted.
//!
//! `cargo run --release -p obs --example fuzz_obs -- [seconds] [seed] [findings-dir]`
//! (defaults: 60 s, seed 1, `$TMPDIR/obs-fuzz-findings`).

use std::io::{Cursor, Read};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use obs::{ObsEpoch, ObsReader, ObsWriter};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// The mutator and the compression wrapper are the record fuzzers' (`fuzz/mod.rs`); the
// loop here differs (whole-file seeds, RINEX/CRINEX cut at random lines).
#[allow(dead_code)]
mod fuzz;

use fuzz::{data_dir, wrap};

/// Bytes the mutator inserts: RINEX 3 epoch and CRINEX markers among them.
const SPECIAL: &[u8] = b" \n\r>&-+.0123456789ED\t\x00\xff";

const SEEDS: &[&str] = &[
    "rinex/tlse001b.23o",
    "rinex/07590920.05o",
    "rinex/zimm0010.21o",
    "rinex/KMS300DNK_R_20221591000_01H_30S_MO.crx",
    "rinex/TLSE00FRA_R_20230010100_10S_01S_MO.crx.gz",
    "golden/TLSE00FRA_R_20230010100_10S_01S_MO.rnx",
    "golden/KMS300DNK_R_20221591000_01H_30S_MO.rnx",
    "bad/14601736.18o",
    "bad/badtime.10o",
    "bad/blank3.10o",
    "bad/junk_time_obs3.10o",
    "bad/wrong_obs2_count.10o",
];

/// Runs one input through decode → read → write. Returns the records read.
fn run(input: Vec<u8>) -> usize {
    let Ok(text) = obs::decode(Cursor::new(input)) else {
        return 0;
    };
    let Ok(mut reader) = ObsReader::new(text) else {
        return 0;
    };
    let header = reader.header().clone();
    let mut writer = ObsWriter::new(Vec::new(), &header).ok();
    let mut e = ObsEpoch::default();
    let mut n = 0;
    while let Ok(true) = reader.next_epoch(&mut e) {
        n += 1;
        // Every value is finite; offsets are consistent.
        for s in e.iter() {
            assert_eq!(
                s.obs.len(),
                header.codes(s.sat.system).len(),
                "record length"
            );
            for o in s.obs {
                assert!(o.value.map_or(true, f64::is_finite), "non-finite value");
            }
        }
        if let Some(w) = writer.as_mut() {
            if w.write_epoch(&e).is_err() {
                writer = None;
            }
        }
    }
    for k in reader.skipped() {
        assert!(k.line >= 1, "skip without a line");
    }
    n
}

/// A seed cut to its first `lines` lines (at least the header and a few records).
fn cut_lines(bytes: &[u8], lines: usize) -> Vec<u8> {
    let mut seen = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            seen += 1;
            if seen == lines {
                return bytes[..=i].to_vec();
            }
        }
    }
    bytes.to_vec()
}

fn main() {
    let mut args = std::env::args().skip(1);
    let seconds: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(60);
    let seed: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(1);
    let findings = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("obs-fuzz-findings"));
    let mut seeds = Vec::new();
    for rel in SEEDS {
        let path = data_dir().join(rel);
        match std::fs::read(&path) {
            Ok(mut b) => {
                // gzip seeds are mutated after gunzip too (the compressed bytes rarely survive).
                if b.starts_with(&[0x1f, 0x8b]) {
                    let mut plain = Vec::new();
                    if flate2::read::MultiGzDecoder::new(&b[..])
                        .read_to_end(&mut plain)
                        .is_ok()
                    {
                        seeds.push(plain);
                    }
                }
                b.truncate(4 << 20);
                seeds.push(b);
            }
            Err(e) => eprintln!("seed {rel}: {e}"),
        }
    }
    assert!(
        !seeds.is_empty(),
        "no seed files under {}",
        data_dir().display()
    );
    // Silence the default panic message; keep the last one for the report.
    let last_panic = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    {
        let last = last_panic.clone();
        std::panic::set_hook(Box::new(move |info| {
            if let Ok(mut l) = last.lock() {
                *l = info.to_string();
            }
        }));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = Instant::now();
    let limit = Duration::from_secs(seconds);
    let (mut execs, mut panics, mut records, mut compressed) = (0u64, 0u64, 0u64, 0u64);
    let mut slowest = Duration::ZERO;
    let mut next_report = Duration::from_secs(60);
    while start.elapsed() < limit {
        let base = &seeds[rng.gen_range(0..seeds.len())];
        let mut input = cut_lines(base, rng.gen_range(5..600));
        for _ in 0..rng.gen_range(1..=8) {
            fuzz::mutate(&mut rng, &mut input, SPECIAL);
        }
        // One input in eight is then compressed (and maybe damaged): issue 16's readers.
        let mut intact = None;
        if rng.gen_bool(0.125) {
            compressed += 1;
            let w = wrap::wrap(&mut rng, &input);
            intact = w.intact;
            input = w.bytes;
        }
        let t = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            if let Some(plain) = &intact {
                wrap::check_roundtrip(&input, plain);
            }
            run(input.clone())
        }));
        let took = t.elapsed();
        if took > slowest {
            slowest = took;
            let _ = std::fs::create_dir_all(&findings);
            let _ = std::fs::write(findings.join(format!("slowest-{seed}.bin")), &input);
        }
        execs += 1;
        match outcome {
            Ok(n) => records += n as u64,
            Err(_) => {
                panics += 1;
                let msg = last_panic.lock().map(|m| m.clone()).unwrap_or_default();
                let _ = std::fs::create_dir_all(&findings);
                let path = findings.join(format!("panic-{seed}-{execs}.bin"));
                let _ = std::fs::write(&path, &input);
                println!(
                    "PANIC #{panics} at exec {execs}: {msg} (input: {})",
                    path.display()
                );
            }
        }
        if start.elapsed() >= next_report {
            println!(
                "{:>6.0} s: {execs} execs ({compressed} wrapped), {panics} panics, {records} records read, slowest {:.1} ms",
                start.elapsed().as_secs_f64(),
                slowest.as_secs_f64() * 1e3
            );
            next_report += Duration::from_secs(60);
        }
    }
    println!(
        "done: seed {seed}, {:.0} s, {execs} execs ({compressed} wrapped in a compression), {panics} panics, {records} records read, slowest input {:.1} ms",
        start.elapsed().as_secs_f64(),
        slowest.as_secs_f64() * 1e3
    );
}
