//! `pvt-app satpos`: satellite positions and clocks at one time, from navigation files (and SP3)
//! ([`pipeline::satpos`]; here: the CSV).
//!
//! Prints CSV `sat,x_m,y_m,z_m,clock_s,healthy`: ECEF at the given GPS time taken as transmit time
//! (no light time), clock with the relativistic term and without group delays. One row per
//! satellite with a usable ephemeris (healthy or not: the `healthy` column tells), sorted by
//! satellite. With `--sp3`, satellites the SP3 covers at that time come from it (Lagrange
//! interpolation, `healthy` = true unless the broadcast says otherwise).

use std::io::Write;

/// Options of `satpos`.
pub use pipeline::satpos::SatposArgs as Args;

/// Runs `satpos`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let positions = pipeline::satpos::satpos(&args)?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    writeln!(out, "sat,x_m,y_m,z_m,clock_s,healthy")?;
    for p in positions {
        let [x, y, z] = p.pos_ecef_m;
        writeln!(
            out,
            "{},{x:.3},{y:.3},{z:.3},{:.12e},{}",
            p.sat, p.clock_s, p.healthy
        )?;
    }
    out.flush()?;
    Ok(())
}
