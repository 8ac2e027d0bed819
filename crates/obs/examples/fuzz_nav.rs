//! Mutation fuzzer for the navigation reader `obs::nav::read` (stable Rust, no nightly: a seeded
//! random mutator, every input run under `catch_unwind`).
//!
//! Seeds are the real navigation files of `$PVT_DATA_DIR` (RINEX 2 GPS, RINEX 3 merged IGS
//! `BRDC` files, RINEX 4 DLR `BRD4`), gunzipped. Each input is the seed's header followed by a
//! random window of its body (so every part of a 100 000-line file is reached), then 1-8
//! mutations: bit flips, truncation, line deletion, duplication and swap, digit changes, inserted
//! bytes (blanks, line ends, `>`, `D`, signs, NUL, 0xff), long digit runs, multi-byte UTF-8, CRLF
//! line ends. One input in ten is instead a gzip seed cut at a random byte, and one in ten of
//! the rest a mutated window wrapped in gzip, bzip2, zip or Unix compress and maybe damaged
//! (`fuzz/wrap.rs`; an undamaged wrap must decompress to the window exactly), read through
//! `obs::decompress`. The result is checked: every skipped record names a line inside the input,
//! and every decoded value is finite. Errors are fine; a panic is a finding: the input is saved.
//!
//! Run with overflow checks so that integer overflow is a finding too:
//! `CARGO_PROFILE_RELEASE_OVERFLOW_CHECKS=true cargo run --release -p obs --example fuzz_nav --
//! [seconds] [seed] [findings-dir]` (defaults: 60 s, seed 1, `$TMPDIR/nav-fuzz-findings`);
//! `-- replay FILE...` runs saved inputs again.

use std::io::Cursor;

mod fuzz;

use obs::nav::{Ephemeris, IonoCoefficients};

const SEEDS: &[&str] = &[
    "rinex/cbw10010.21n.gz",
    "rinex/07590920.05n",
    "rinex/BRDC00IGS_R_20230010000_01D_MN.rnx.gz",
    "rinex/BRDC00IGS_R_20240010000_01D_MN.rnx.gz",
    "rinex/KMS300DNK_R_20221591000_01H_MN.rnx.gz",
    "rinex/BRD400DLR_S_20230710000_01D_MN.rnx.gz",
];

fn finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Reads one input and checks what came out. Returns the ephemerides read.
fn run(input: Vec<u8>, compressed: bool) -> usize {
    let lines = input.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
    let nav = if compressed {
        let Ok(text) = obs::decompress(Cursor::new(input)) else {
            return 0;
        };
        obs::nav::read(text)
    } else {
        obs::nav::read(&input[..])
    };
    let Ok(nav) = nav else {
        return 0;
    };
    for s in &nav.skipped {
        assert!(s.line >= 1, "skip without a line: {s}");
        assert!(compressed || s.line <= lines, "skip past the end: {s}");
    }
    for e in &nav.ephemerides {
        match e {
            Ephemeris::Kepler(k) => {
                assert!(
                    finite(&[
                        k.af0_s,
                        k.af1_s_per_s,
                        k.af2_s_per_s2,
                        k.crs_m,
                        k.delta_n_rad_per_s,
                        k.m0_rad,
                        k.cuc_rad,
                        k.e,
                        k.cus_rad,
                        k.sqrt_a_sqrt_m,
                        k.toe_sow_s,
                        k.cic_rad,
                        k.omega0_rad,
                        k.cis_rad,
                        k.i0_rad,
                        k.crc_m,
                        k.omega_rad,
                        k.omega_dot_rad_per_s,
                        k.idot_rad_per_s,
                        k.tgd_s,
                        k.fit_interval_s,
                        k.tgd2_s.unwrap_or(0.0),
                        k.accuracy_m.unwrap_or(0.0),
                    ]),
                    "non-finite Kepler value: {k:?}"
                );
                assert!(k.sqrt_a_sqrt_m > 0.0 && (0.0..1.0).contains(&k.e));
                assert!(k.fit_interval_s > 0.0);
            }
            Ephemeris::Glonass(g) => {
                let mut v = vec![g.minus_tau_n_s, g.gamma_n, g.age_days];
                v.extend(g.pos_m);
                v.extend(g.vel_m_per_s);
                v.extend(g.acc_m_per_s2);
                v.push(g.group_delay_l1_l2_s.unwrap_or(0.0));
                assert!(finite(&v), "non-finite GLONASS value: {g:?}");
            }
        }
    }
    for m in &nav.ionosphere {
        let ok = match &m.coefficients {
            IonoCoefficients::Klobuchar { alpha, beta } => finite(alpha) && finite(beta),
            IonoCoefficients::NequickG { ai, .. } => finite(ai),
            IonoCoefficients::Bdgim { alpha } => finite(alpha),
            _ => true,
        };
        assert!(ok, "non-finite ionosphere coefficients: {m:?}");
    }
    for t in &nav.time_offsets {
        assert!(finite(&[t.a0_s, t.a1_s_per_s, t.a2_s_per_s2]), "{t:?}");
    }
    for e in &nav.earth_orientation {
        assert!(finite(&e.xp_arcsec) && finite(&e.yp_arcsec) && finite(&e.dut1_s));
        assert!(e.reference_sow_s.is_finite());
    }
    nav.ephemerides.len()
}

fn main() {
    fuzz::main(fuzz::Target {
        name: "nav",
        seeds: SEEDS,
        header: fuzz::HeaderEnd::Through(b"END OF HEADER"),
        special: b" \n\r>-+.0123456789EDdG\t\x00\xff",
        noun: "ephemerides",
        run,
    });
}
