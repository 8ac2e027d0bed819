//! What the record-file fuzzers `fuzz_nav`, `fuzz_sp3` and `fuzz_clk` share: seeds split into header and
//! body lines, the mutator, the loop that runs inputs under `catch_unwind` and saves findings,
//! and `replay`. Each fuzzer gives its reader check (`run`), seeds, header rule and the bytes
//! its mutator inserts. `wrap` builds the compressed inputs; `fuzz_obs` uses the mutator and
//! `wrap` with its own loop.

use std::io::Read;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub mod wrap;

/// Where a seed's header ends.
#[derive(Clone, Copy)]
#[allow(dead_code)] // Each fuzzer, compiled on its own, uses one of them.
pub enum HeaderEnd {
    /// Through the first line holding this text (`END OF HEADER`).
    Through(&'static [u8]),
    /// Before the first line starting with this text (SP3's first epoch line `*`).
    Before(&'static [u8]),
}

/// One fuzzer.
pub struct Target {
    /// Short name, for the findings folder (`$TMPDIR/<name>-fuzz-findings`).
    pub name: &'static str,
    /// Seed files under the shared data folder (gzip ones are also fuzzed as cut streams).
    pub seeds: &'static [&'static str],
    /// Where a seed's header ends.
    pub header: HeaderEnd,
    /// Bytes the mutator inserts.
    pub special: &'static [u8],
    /// What `run` counts, for the reports (`ephemerides`, `points`).
    pub noun: &'static str,
    /// Reads one input (through `obs::decompress` when the flag says so: a compressed input),
    /// checks the result, returns the count.
    pub run: fn(Vec<u8>, bool) -> usize,
}

/// The shared GNSS data folder: `$PVT_DATA_DIR`, else `../shared/data` beside the project.
pub fn data_dir() -> PathBuf {
    std::env::var_os("PVT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

fn line_starts(b: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        b.iter()
            .enumerate()
            .filter(|(_, &c)| c == b'\n')
            .map(|(i, _)| i + 1),
    );
    v.retain(|&i| i < b.len());
    v
}

fn line_at(b: &[u8], starts: &[usize], k: usize) -> (usize, usize) {
    let a = starts[k];
    let e = starts.get(k + 1).copied().unwrap_or(b.len());
    (a, e)
}

/// A plain seed split into its header and the starts of its body lines.
struct Seed {
    text: Vec<u8>,
    header_end: usize,
    body_starts: Vec<usize>,
}

impl Seed {
    fn new(text: Vec<u8>, header: HeaderEnd) -> Seed {
        let starts = line_starts(&text);
        let mut header_end = 0;
        for (k, &a) in starts.iter().enumerate() {
            let (_, e) = line_at(&text, &starts, k);
            match header {
                HeaderEnd::Through(label)
                    if text[a..e].windows(label.len()).any(|w| w == label) =>
                {
                    header_end = e;
                    break;
                }
                HeaderEnd::Before(start) if text[a..e].starts_with(start) => {
                    header_end = a;
                    break;
                }
                _ => {}
            }
        }
        let body_starts = starts.into_iter().filter(|&a| a >= header_end).collect();
        Seed {
            text,
            header_end,
            body_starts,
        }
    }

    /// The header and a window of `len` body lines starting at a random body line.
    fn window(&self, rng: &mut ChaCha8Rng, len: usize) -> Vec<u8> {
        let mut out = self.text[..self.header_end].to_vec();
        if self.body_starts.is_empty() {
            return out;
        }
        let k = rng.gen_range(0..self.body_starts.len());
        let a = self.body_starts[k];
        let e = self
            .body_starts
            .get(k + len)
            .copied()
            .unwrap_or(self.text.len());
        out.extend_from_slice(&self.text[a..e]);
        out
    }
}

/// One random change of `b`: bit flips, truncation, line deletion/duplication/swap, digit changes,
/// inserted `special` bytes, long digit runs, multi-byte UTF-8, CRLF stretches.
pub fn mutate(rng: &mut ChaCha8Rng, b: &mut Vec<u8>, special: &[u8]) {
    if b.is_empty() {
        b.push(b' ');
    }
    match rng.gen_range(0..10) {
        0 => {
            let i = rng.gen_range(0..b.len());
            b[i] ^= 1 << rng.gen_range(0..8);
        }
        1 => {
            let i = rng.gen_range(0..=b.len());
            b.truncate(i);
        }
        2..=4 => {
            let starts = line_starts(b);
            if starts.is_empty() {
                return;
            }
            let k = rng.gen_range(0..starts.len());
            let (a, e) = line_at(b, &starts, k);
            match rng.gen_range(0..3) {
                0 => {
                    b.drain(a..e);
                }
                1 => {
                    let line = b[a..e].to_vec();
                    b.splice(a..a, line);
                }
                _ => {
                    let k2 = rng.gen_range(0..starts.len());
                    let (a2, e2) = line_at(b, &starts, k2);
                    if e <= a2 {
                        let l1 = b[a..e].to_vec();
                        let l2 = b[a2..e2].to_vec();
                        b.splice(a2..e2, l1);
                        b.splice(a..e, l2);
                    }
                }
            }
        }
        5..=6 => {
            // Change a digit (near a random place) into another digit, a blank or a sign.
            let start = rng.gen_range(0..b.len());
            if let Some(p) = (start..b.len()).find(|&i| b[i].is_ascii_digit()) {
                b[p] = match rng.gen_range(0..10) {
                    0 => b' ',
                    1 => b'-',
                    _ => b'0' + rng.gen_range(0..10),
                };
            }
        }
        7 => {
            let i = rng.gen_range(0..=b.len());
            let c = special[rng.gen_range(0..special.len())];
            b.insert(i, c);
        }
        8 if rng.gen_bool(0.3) => {
            const WIDE: &[&str] = &["é", "°", "€", "你", "\u{1F600}"];
            let i = rng.gen_range(0..=b.len());
            let w = WIDE[rng.gen_range(0..WIDE.len())].as_bytes().to_vec();
            b.splice(i..i, w);
        }
        8 => {
            let i = rng.gen_range(0..=b.len());
            let run: Vec<u8> = std::iter::repeat(b'9').take(rng.gen_range(1..40)).collect();
            b.splice(i..i, run);
        }
        _ => {
            let starts = line_starts(b);
            let k = rng.gen_range(0..starts.len().max(1));
            let from = starts.get(k).copied().unwrap_or(0);
            let mut out = b[..from].to_vec();
            for &c in &b[from..] {
                if c == b'\n' {
                    out.push(b'\r');
                }
                out.push(c);
            }
            *b = out;
        }
    }
}

/// `replay FILE...`: runs saved inputs again (compressed ones detected by their magic bytes);
/// exit status 1 when one still panics.
fn replay(target: &Target, files: impl Iterator<Item = String>) -> ! {
    let mut failed = false;
    for f in files {
        let input = std::fs::read(&f).unwrap_or_else(|e| panic!("{f}: {e}"));
        let gz = wrap::looks_compressed(&input);
        match catch_unwind(AssertUnwindSafe(|| (target.run)(input, gz))) {
            Ok(n) => println!("{f}: ok ({n} read)"),
            Err(_) => {
                failed = true;
                println!("{f}: PANIC");
            }
        }
    }
    std::process::exit(i32::from(failed))
}

/// The fuzzing loop for `target`: `[seconds] [seed] [findings-dir]` or `replay FILE...`.
pub fn main(target: Target) {
    if std::env::args().nth(1).as_deref() == Some("replay") {
        replay(&target, std::env::args().skip(2));
    }
    let mut args = std::env::args().skip(1);
    let seconds: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(60);
    let seed: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(1);
    let findings = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join(format!("{}-fuzz-findings", target.name)));
    let mut plain = Vec::new();
    let mut gzipped = Vec::new();
    for rel in target.seeds {
        let path = data_dir().join(rel);
        match std::fs::read(&path) {
            Ok(b) => {
                if b.starts_with(&[0x1f, 0x8b]) {
                    let mut text = Vec::new();
                    if flate2::read::MultiGzDecoder::new(&b[..])
                        .read_to_end(&mut text)
                        .is_ok()
                    {
                        plain.push(Seed::new(text, target.header));
                    }
                    gzipped.push(b);
                } else {
                    plain.push(Seed::new(b, target.header));
                }
            }
            Err(e) => eprintln!("seed {rel}: {e}"),
        }
    }
    assert!(
        !plain.is_empty(),
        "no seed files under {}",
        data_dir().display()
    );
    let last_panic = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    {
        let last = last_panic.clone();
        std::panic::set_hook(Box::new(move |info| {
            if let Ok(mut l) = last.lock() {
                *l = info.to_string();
            }
        }));
    }
    let noun = target.noun;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = Instant::now();
    let limit = Duration::from_secs(seconds);
    let (mut execs, mut panics, mut records, mut compressed) = (0u64, 0u64, 0u64, 0u64);
    let mut slowest = Duration::ZERO;
    let mut next_report = Duration::from_secs(60);
    while start.elapsed() < limit {
        let from_gzip = !gzipped.is_empty() && rng.gen_bool(0.1);
        // One input in ten (of the rest): a mutated window in a compression, maybe damaged.
        let wrapped = !from_gzip && rng.gen_bool(0.1);
        let mut intact = None;
        let input = if wrapped {
            let s = &plain[rng.gen_range(0..plain.len())];
            let len = rng.gen_range(1..300);
            let mut b = s.window(&mut rng, len);
            for _ in 0..rng.gen_range(0..=4) {
                mutate(&mut rng, &mut b, target.special);
            }
            let w = wrap::wrap(&mut rng, &b);
            intact = w.intact;
            w.bytes
        } else if from_gzip {
            let g = &gzipped[rng.gen_range(0..gzipped.len())];
            let mut b = g[..rng.gen_range(0..=g.len())].to_vec();
            if rng.gen_bool(0.3) && !b.is_empty() {
                let i = rng.gen_range(0..b.len());
                b[i] ^= 1 << rng.gen_range(0..8);
            }
            b
        } else {
            let s = &plain[rng.gen_range(0..plain.len())];
            let len = rng.gen_range(1..1500);
            let mut b = s.window(&mut rng, len);
            for _ in 0..rng.gen_range(1..=8) {
                mutate(&mut rng, &mut b, target.special);
            }
            b
        };
        let t = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            if let Some(plain) = &intact {
                wrap::check_roundtrip(&input, plain);
            }
            (target.run)(input.clone(), from_gzip || wrapped)
        }));
        let took = t.elapsed();
        if took > slowest {
            slowest = took;
            let _ = std::fs::create_dir_all(&findings);
            let _ = std::fs::write(findings.join(format!("slowest-{seed}.bin")), &input);
        }
        execs += 1;
        compressed += u64::from(wrapped);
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
                "{:>6.0} s: {execs} execs ({compressed} wrapped), {panics} panics, {records} {noun} read, slowest {:.1} ms",
                start.elapsed().as_secs_f64(),
                slowest.as_secs_f64() * 1e3
            );
            next_report += Duration::from_secs(60);
        }
    }
    println!(
        "done: seed {seed}, {:.0} s, {execs} execs ({compressed} wrapped in a compression), {panics} panics, {records} {noun} read, slowest input {:.1} ms",
        start.elapsed().as_secs_f64(),
        slowest.as_secs_f64() * 1e3
    );
}
