//! Prints what an RTCM 3 capture holds: one line per epoch (time, satellites, signals,
//! whether complete) and per ephemeris, then the decoder's report.
//!
//! `cargo run --release -p rtcm --example dump_rtcm -- FILE [YYYY-MM-DD]`

use std::io::BufReader;

use rtcm::{DecoderOptions, Event, RtcmReader};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: dump_rtcm FILE [YYYY-MM-DD]")?;
    let mut options = DecoderOptions::default();
    if let Some(d) = args.next() {
        options.date = obs::Epoch::parse_iso8601(&format!("{d}T00:00:00"), obs::TimeSystem::Gpst);
    }
    let file = std::fs::File::open(&path)?;
    let mut reader = RtcmReader::new(BufReader::new(file), options);
    while let Some((event, _)) = reader.next_event()? {
        match event {
            Event::Epoch(r) => {
                let mut sats: Vec<String> = r.signals.iter().map(|s| s.sat.to_string()).collect();
                sats.dedup();
                println!(
                    "epoch {} msgs {} sats {} signals {} complete {}",
                    r.time.map_or("?".into(), |t| t.iso8601()),
                    r.messages,
                    sats.len(),
                    r.signals.len(),
                    r.complete
                );
            }
            Event::Ephemeris(e) => println!(
                "eph {} ref {} tx {:?}",
                e.sat(),
                e.reference_time().iso8601(),
                e.transmission().map(|t| t.iso8601())
            ),
            other => println!("{other:?}"),
        }
    }
    println!("{:#?}", reader.decoder().report());
    println!("{:?}", reader.frame_stats());
    Ok(())
}
