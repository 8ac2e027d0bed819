//! Mutation fuzzer for the SP3 reader `obs::sp3::read` (stable Rust, no nightly: a seeded random
//! mutator, every input run under `catch_unwind`).
//!
//! The seed is the CODE MGEX final orbit of 2023-01-01 (`COD0MGXFIN...SP3.gz`, gunzipped). Each
//! input is its header followed by a random window of its body (epoch and position records of any
//! part of the day), then 1-8 mutations: bit flips, truncation, line deletion, duplication and
//! swap, digit changes, inserted bytes (blanks, line ends, `*`, `P`, `V`, signs, NUL, 0xff), long
//! digit runs, multi-byte UTF-8, CRLF line ends. One input in ten is instead the gzip file cut at
//! a random byte, and one in ten of the rest a mutated window wrapped in gzip, bzip2, zip or
//! Unix compress and maybe damaged (`fuzz/wrap.rs`; an undamaged wrap must decompress to the
//! window exactly), read through `obs::decompress`. The result is checked: every skipped record
//! names a line inside the input, every series is one point per epoch, positions and clocks are
//! finite. Errors are fine; a panic is a finding: the input is saved.
//!
//! Run with overflow checks so that integer overflow is a finding too:
//! `CARGO_PROFILE_RELEASE_OVERFLOW_CHECKS=true cargo run --release -p obs --example fuzz_sp3 --
//! [seconds] [seed] [findings-dir]` (defaults: 60 s, seed 1, `$TMPDIR/sp3-fuzz-findings`);
//! `-- replay FILE...` runs saved inputs again.

use std::io::Cursor;

mod fuzz;

const SEEDS: &[&str] = &["rinex/COD0MGXFIN_20230010000_01D_05M_ORB.SP3.gz"];

/// Reads one input and checks what came out. Returns the points read.
fn run(input: Vec<u8>, compressed: bool) -> usize {
    let lines = input.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
    let sp3 = if compressed {
        let Ok(text) = obs::decompress(Cursor::new(input)) else {
            return 0;
        };
        obs::sp3::read(text)
    } else {
        obs::sp3::read(&input[..])
    };
    let Ok(sp3) = sp3 else {
        return 0;
    };
    for s in &sp3.skipped {
        assert!(s.line >= 1, "skip without a line: {s}");
        assert!(compressed || s.line <= lines, "skip past the end: {s}");
    }
    assert!(sp3.interval_s.is_finite(), "interval {}", sp3.interval_s);
    let mut points = 0;
    let sats: Vec<obs::Sat> = sp3.satellites().collect();
    for sat in sats {
        let series = sp3.series(sat).expect("listed satellite has a series");
        assert_eq!(series.len(), sp3.epochs.len(), "one point per epoch");
        for p in series {
            if let Some(pos) = p.pos_m {
                assert!(pos.iter().all(|x| x.is_finite()), "{sat}: {pos:?}");
                points += 1;
            }
            assert!(p.clock_s.map_or(true, f64::is_finite));
        }
    }
    points
}

fn main() {
    fuzz::main(fuzz::Target {
        name: "sp3",
        seeds: SEEDS,
        header: fuzz::HeaderEnd::Before(b"*"),
        special: b" \n\r*-+.0123456789PVEG%#\t\x00\xff",
        noun: "points",
        run,
    });
}
