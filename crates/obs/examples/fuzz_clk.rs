//! Mutation fuzzer for the RINEX clock reader `obs::clk::read` (stable Rust, no nightly: a
//! seeded random mutator, every input run under `catch_unwind`).
//!
//! The seed is the WUM MGEX final 30 s clock file of 2023-01-01 (`WUM0MGXFIN...CLK.gz`,
//! gunzipped). Each input is its header followed by a random window of its body, then 1-8
//! mutations (bit flips, truncation, line deletion, duplication and swap, digit changes,
//! inserted bytes, long digit runs, multi-byte UTF-8, CRLF line ends). One input in ten is
//! instead the gzip file cut at a random byte, read through `obs::decompress`. The result is
//! checked: every skipped record names a line inside the input, every series is strictly
//! increasing in time, every value is finite and below `obs::clk::MAX_CLOCK_S`. Errors are fine;
//! a panic is a finding: the input is saved.
//!
//! `CARGO_PROFILE_RELEASE_OVERFLOW_CHECKS=true cargo run --release -p obs --example fuzz_clk --
//! [seconds] [seed] [findings-dir]` (defaults: 60 s, seed 1, `$TMPDIR/clk-fuzz-findings`);
//! `-- replay FILE...` runs saved inputs again.

use std::io::Cursor;

mod fuzz;

const SEEDS: &[&str] = &["products/WUM0MGXFIN_20230010000_01D_30S_CLK.CLK.gz"];

/// Reads one input and checks what came out. Returns the clock values read.
fn run(input: Vec<u8>, from_gzip: bool) -> usize {
    let lines = input.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
    let clk = if from_gzip {
        let Ok(text) = obs::decompress(Cursor::new(input)) else {
            return 0;
        };
        obs::clk::read(text)
    } else {
        obs::clk::read(&input[..])
    };
    let Ok(clk) = clk else {
        return 0;
    };
    for s in &clk.skipped {
        assert!(s.line >= 1, "skip without a line: {s}");
        assert!(from_gzip || s.line <= lines, "skip past the end: {s}");
    }
    assert!(clk.interval_s.map_or(true, |x| x.is_finite() && x > 0.0));
    let mut values = 0;
    let sats: Vec<obs::Sat> = clk.satellites().collect();
    for sat in sats {
        let series = clk.series(sat).expect("listed satellite has a series");
        for w in series.windows(2) {
            assert!(w[1].time.ns_since(w[0].time) > 0, "{sat}: not increasing");
        }
        for s in series {
            assert!(s.bias_s.is_finite() && s.bias_s.abs() < obs::clk::MAX_CLOCK_S);
            assert!(s.sigma_s.map_or(true, f64::is_finite));
            values += 1;
        }
    }
    let _ = clk.sampling_ns();
    values
}

fn main() {
    fuzz::main(fuzz::Target {
        name: "clk",
        seeds: SEEDS,
        header: fuzz::HeaderEnd::Through(b"END OF HEADER"),
        special: b" \n\r-+.0123456789ASRCDEGJDe\t\x00\xff",
        noun: "clock values",
        run,
    });
}
