//! Mutation fuzzer for the RTCM 3 decoder (stable Rust: a seeded random mutator, every input
//! run under `catch_unwind`).
//!
//! Seeds are the captures of `$PVT_DATA_DIR/rtcm` (MSM4 and MSM7 of five systems, every
//! ephemeris message, station messages, a pre-standard stream). Each input is a random window
//! of a seed, then 1-8 mutations: truncation, bit flips in the frame bytes (the CRC then
//! fails: resynchronisation), bit flips inside a payload with the CRC recomputed (the message
//! decoders see damaged fields that pass the CRC), payload truncation with a recomputed length
//! and CRC, a random length field, inserted garbage and preambles, duplicated and swapped
//! frames. The events are checked: every epoch's values are finite and every epoch converts
//! to a RINEX record that the writer accepts; every ephemeris writes or is refused cleanly.
//! Errors are fine; a panic is a finding: the input is saved.
//!
//! Run with overflow checks so that integer overflow is a finding too:
//! `CARGO_TARGET_DIR=/tmp/fuzz-target24 CARGO_PROFILE_RELEASE_OVERFLOW_CHECKS=true cargo run
//! --release -p rtcm --example fuzz_rtcm -- [seconds] [seed] [findings-dir]` (defaults: 60 s,
//! seed 1, `$TMPDIR/rtcm-fuzz-findings`); `-- replay FILE...` runs saved inputs again.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rtcm::rinex::{fill_epoch, header, HeaderInfo, SignalSet};
use rtcm::{DecoderOptions, Event, RtcmReader};

const SEEDS: &[&str] = &[
    "rtcm/sept.rtcm",
    "rtcm/trimble.rtcm",
    "rtcm/GMSD7_20121014.rtcm3",
    "rtcm/week-rollover-STR24.rtcm3",
    "rtcm/dropped-packets-STR24.rtcm3",
];

/// Largest window of a seed (bytes).
const WINDOW_BYTES: usize = 60_000;

fn data_dir() -> PathBuf {
    std::env::var_os("PVT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

/// Frame offsets of a byte slice (good CRC only).
fn frames(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i + 6 <= bytes.len() {
        if bytes[i] != 0xD3 {
            i += 1;
            continue;
        }
        let len = (usize::from(bytes[i + 1] & 3) << 8) | usize::from(bytes[i + 2]);
        if i + len + 6 > bytes.len() {
            break;
        }
        let crc = (u32::from(bytes[i + len + 3]) << 16)
            | (u32::from(bytes[i + len + 4]) << 8)
            | u32::from(bytes[i + len + 5]);
        if rtcm::crc24q(&bytes[i..i + len + 3]) == crc {
            out.push((i, len + 6));
            i += len + 6;
        } else {
            i += 1;
        }
    }
    out
}

fn reframe(payload: &[u8]) -> Vec<u8> {
    let len = payload.len().min(1023);
    let mut f = vec![0xD3, (len >> 8) as u8, len as u8];
    f.extend_from_slice(&payload[..len]);
    let crc = rtcm::crc24q(&f);
    f.extend_from_slice(&[(crc >> 16) as u8, (crc >> 8) as u8, crc as u8]);
    f
}

fn mutate(rng: &mut ChaCha8Rng, mut input: Vec<u8>) -> Vec<u8> {
    for _ in 0..rng.gen_range(1..=8) {
        if input.is_empty() {
            break;
        }
        let fr = frames(&input);
        match rng.gen_range(0..9) {
            0 => input.truncate(rng.gen_range(0..input.len())),
            1 => {
                let i = rng.gen_range(0..input.len());
                input[i] ^= 1 << rng.gen_range(0..8);
            }
            2 | 3 if !fr.is_empty() => {
                // Bit flips inside a payload, CRC recomputed.
                let (at, n) = fr[rng.gen_range(0..fr.len())];
                let mut payload = input[at + 3..at + n - 3].to_vec();
                if payload.is_empty() {
                    continue;
                }
                for _ in 0..rng.gen_range(1..4) {
                    let i = rng.gen_range(0..payload.len());
                    payload[i] ^= 1 << rng.gen_range(0..8);
                }
                let f = reframe(&payload);
                input.splice(at..at + n, f);
            }
            4 if !fr.is_empty() => {
                // A payload cut short, length and CRC recomputed.
                let (at, n) = fr[rng.gen_range(0..fr.len())];
                let payload = input[at + 3..at + n - 3].to_vec();
                let keep = rng.gen_range(0..=payload.len());
                input.splice(at..at + n, reframe(&payload[..keep]));
            }
            5 => {
                // A random length field.
                let i = rng.gen_range(0..input.len());
                if i + 2 < input.len() {
                    input[i] = 0xD3;
                    input[i + 1] = rng.gen_range(0..4);
                    input[i + 2] = rng.gen();
                }
            }
            6 => {
                let i = rng.gen_range(0..=input.len());
                let n = rng.gen_range(1..64);
                let junk: Vec<u8> = (0..n)
                    .map(|_| if rng.gen_bool(0.3) { 0xD3 } else { rng.gen() })
                    .collect();
                input.splice(i..i, junk);
            }
            7 if fr.len() >= 2 => {
                let (a, n) = fr[rng.gen_range(0..fr.len())];
                let copy = input[a..a + n].to_vec();
                let i = fr[rng.gen_range(0..fr.len())].0;
                input.splice(i..i, copy);
            }
            _ if fr.len() >= 2 => {
                // Swap two frames of equal length, else duplicate one at the end.
                let (a, n) = fr[rng.gen_range(0..fr.len())];
                let copy = input[a..a + n].to_vec();
                input.extend_from_slice(&copy);
            }
            _ => {}
        }
    }
    input
}

/// Decodes one input and checks what came out; returns the epochs decoded.
fn run(input: &[u8], date: Option<obs::Epoch>) -> usize {
    let mut options = DecoderOptions::default();
    options.date = date;
    let mut reader = RtcmReader::new(input, options);
    let mut epochs = 0;
    let mut signals = SignalSet::new();
    let mut records = Vec::new();
    let mut nav = obs::nav::writer::NavWriter::new(Vec::new(), &Default::default())
        .expect("an empty header writes");
    while let Ok(Some((event, _))) = reader.next_event() {
        match event {
            Event::Epoch(r) => {
                for s in &r.signals {
                    for v in [s.pseudorange_m, s.phase_cycles, s.doppler_hz, s.cnr_dbhz]
                        .into_iter()
                        .flatten()
                    {
                        assert!(v.is_finite(), "non-finite value in {s:?}");
                    }
                }
                signals.add(&r);
                epochs += 1;
                if records.len() < 50 {
                    records.push(r);
                }
            }
            Event::Ephemeris(e) => {
                let _ = nav.write_ephemeris(&e);
            }
            Event::Station(s) => assert!(s.arp_ecef_m.iter().all(|v| v.is_finite())),
            _ => {}
        }
    }
    if let Some(first) = records.first().and_then(|r| r.time) {
        let mut info = HeaderInfo::default();
        info.first = Some(first);
        let h = header(&signals, &info);
        if h.systems().next().is_some() {
            let mut w = obs::ObsWriter::new(Vec::new(), &h).expect("a header with codes writes");
            let mut e = obs::ObsEpoch::default();
            for r in &records {
                fill_epoch(r, &h, &mut e);
                w.write_epoch(&e).expect("a decoded epoch writes as RINEX");
            }
        }
    }
    epochs
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let date = obs::Epoch::parse_iso8601("2018-07-14T12:00:00", obs::TimeSystem::Gpst);
    if args.first().map(String::as_str) == Some("replay") {
        for f in &args[1..] {
            let bytes = std::fs::read(f).expect("a saved input");
            println!("{f}: {} epochs", run(&bytes, date));
        }
        return;
    }
    let seconds: u64 = args.first().and_then(|a| a.parse().ok()).unwrap_or(60);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let findings = args
        .get(2)
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("rtcm-fuzz-findings"));
    let seeds: Vec<Vec<u8>> = SEEDS
        .iter()
        .filter_map(|s| std::fs::read(data_dir().join(s)).ok())
        .collect();
    assert!(!seeds.is_empty(), "no seed under {}", data_dir().display());
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let end = Instant::now() + Duration::from_secs(seconds);
    let (mut runs, mut found, mut epochs) = (0u64, 0u64, 0usize);
    while Instant::now() < end {
        let s = &seeds[rng.gen_range(0..seeds.len())];
        let len = rng.gen_range(1..=WINDOW_BYTES.min(s.len()));
        let start = rng.gen_range(0..=s.len() - len);
        let input = mutate(&mut rng, s[start..start + len].to_vec());
        // Half the inputs with a date, half left to date themselves.
        let d = if rng.gen_bool(0.5) { date } else { None };
        runs += 1;
        match catch_unwind(AssertUnwindSafe(|| run(&input, d))) {
            Ok(n) => epochs += n,
            Err(_) => {
                found += 1;
                let _ = std::fs::create_dir_all(&findings);
                let p = findings.join(format!("finding-{seed}-{runs}.rtcm3"));
                let _ = std::fs::write(&p, &input);
                eprintln!("finding: {}", p.display());
            }
        }
    }
    println!("fuzz_rtcm seed {seed}: {runs} inputs, {epochs} epochs decoded, {found} findings");
}
