//! Reads observation files (any of plain, gzip, CRINEX, detected by content), prints the first
//! epochs of each and a summary of what it holds.
//!
//! `cargo run --release -p obs --example read_obs -- [--epochs N] [FILE...]`
//!
//! Without a file it reads the shared TLSE CRINEX file (`$PVT_DATA_DIR`, default
//! `../shared/data` beside the workspace): `rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz`.
//! `--epochs N` prints the first N epoch records (default 3; 0 for the summary only).
//!
//! Output, per file (the test `tests/examples.rs` reads these lines):
//!
//! ```text
//! FILE: header RINEX 3.04 TLSE time system GPS, systems G R E C I S
//! FILE: epoch 2024-01-01T12:00:00 GPS flag 0: 44 satellites C05 C11 C19 ... S36 S47 S58
//! FILE: 900 epochs, 40720 satellite records, 592419 values, 0 skipped, 41780 lines in 0.044 s
//! ```

use std::path::{Path, PathBuf};

/// The shared-data file read when no file is given.
const DEFAULT_FILE: &str = "rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz";

fn main() {
    let mut print_epochs = 3usize;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--epochs" {
            match args.next().map(|n| n.parse::<usize>()) {
                Some(Ok(n)) => print_epochs = n,
                _ => {
                    eprintln!("read_obs: --epochs needs a count");
                    std::process::exit(2);
                }
            }
        } else {
            files.push(PathBuf::from(arg));
        }
    }
    if files.is_empty() {
        files.push(data_dir().join(DEFAULT_FILE));
    }
    let mut failed = false;
    for path in &files {
        if let Err(e) = show(path, print_epochs) {
            println!("{}: {e}", path.display());
            failed = true;
        }
    }
    if failed {
        std::process::exit(1);
    }
}

/// `$PVT_DATA_DIR`, else `shared/data` beside the workspace.
fn data_dir() -> PathBuf {
    match std::env::var_os("PVT_DATA_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    }
}

fn show(path: &Path, print_epochs: usize) -> Result<(), obs::Error> {
    let name = path.display();
    let start = std::time::Instant::now();
    let mut reader = obs::open(path)?;
    let h = reader.header();
    let systems: Vec<String> = h.systems().map(|s| s.letter().to_string()).collect();
    println!(
        "{name}: header RINEX {:.2} {} time system {}, systems {}",
        h.version,
        h.marker_name,
        h.time_system,
        systems.join(" ")
    );
    let (mut epochs, mut sats, mut values) = (0u64, 0u64, 0u64);
    let mut printed = 0;
    let mut e = obs::ObsEpoch::default();
    while reader.next_epoch(&mut e)? {
        if printed < print_epochs {
            printed += 1;
            let list: Vec<String> = e.sats().iter().map(|s| s.to_string()).collect();
            println!(
                "{name}: epoch {} flag {}: {} satellites {}",
                e.epoch(),
                e.flag().digit(),
                e.len(),
                list.join(" ")
            );
        }
        if e.flag().is_observation() {
            epochs += 1;
            sats += e.len() as u64;
            values += e.all_obs().iter().filter(|o| o.value.is_some()).count() as u64;
        }
    }
    println!(
        "{name}: {epochs} epochs, {sats} satellite records, {values} values, {} skipped, {} lines in {:.3} s",
        reader.skipped_count(),
        reader.lines_read(),
        start.elapsed().as_secs_f64()
    );
    for s in reader.skipped().iter().take(5) {
        println!("{name}:   line {}: {}", s.line, s.reason);
    }
    Ok(())
}
