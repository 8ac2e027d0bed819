//! The pictures and reports of a run, as functions from data to text and files: SVG charts
//! ([`plot`]), the self-contained HTML report with its Markdown subset ([`html`]), what each
//! command puts into its report ([`figures`]) and the map and receiver exports of a solution
//! ([`export`]: KML, GeoJSON, GPX, NMEA).
//!
//! It formats what the pipeline and the numerical crates computed; it computes no statistic and
//! no GNSS quantity of its own (those live in `pipeline::stats` and `pvt`), parses no
//! argument but its own report options, writes files only atomically
//! (`pipeline::output::write_atomically`), never over an input, and prints nothing but the path
//! of a written report ([`figures::finish`], on stderr).

pub mod compare;
pub mod export;
pub mod figures;
pub mod html;
mod markup;
pub mod monitor;
pub mod plot;
pub mod solve;
