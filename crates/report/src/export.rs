//! Map and receiver-style exports of a solution (`solve --format kml|geojson|gpx|nmea`):
//! positions with their protection levels and status, streamed epoch by epoch (a header, one
//! piece a solved epoch, a footer; memory flat in the file's length). Epochs without a
//! solution are left out, as in the `.pos` output.
//!
//! - KML 2.2: a placemark a solved epoch (time stamp, HPL/VPL/status in `ExtendedData`), its
//!   children in the order of the OGC schema (TimeStamp, styleUrl, ExtendedData, Point).
//! - GeoJSON (RFC 7946): a `FeatureCollection` of `Point` features, longitude, latitude,
//!   ellipsoidal height, the CSV's columns as properties.
//! - GPX 1.1: one track segment; HDOP/VDOP/PDOP and satellites in their elements, HPL/VPL and
//!   status in `extensions` (namespace `https://pvt-engine.invalid/gpx/1`, its schema
//!   `apps/pvt-app/schemas/pvt-gpx-1.xsd`). Both XML formats are validated against the official
//!   schemas (OGC `ogckml22.xsd`, Topografix `gpx.xsd`) in `tests/issue_22.rs`.
//! - NMEA 0183: GGA, RMC and GST sentences an epoch, UTC, checksummed. Heights: NMEA's
//!   altitude is above the geoid; no geoid model is applied here, so the altitude is the
//!   ellipsoidal height and the geoid separation field is 0.0.

use std::fmt::Write as _;

use obs::TimeSystem;

use pipeline::run::Row;

/// The export formats.
pub const FORMATS: [&str; 4] = ["kml", "geojson", "gpx", "nmea"];

/// An export being written.
pub struct Exporter {
    format: &'static str,
    written: usize,
}

impl Exporter {
    /// An exporter of `format` (one of [`FORMATS`]), `None` for other formats.
    pub fn new(format: &str) -> Option<Exporter> {
        FORMATS.iter().find(|f| **f == format).map(|f| Exporter {
            format: f,
            written: 0,
        })
    }

    /// The file extension.
    pub fn extension(&self) -> &'static str {
        self.format
    }

    /// What the file starts with; `name` names the track (the station).
    pub fn header(&self, name: &str) -> String {
        let name = crate::markup::escape(name);
        match self.format {
            "kml" => format!(
                "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
                 <kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n<name>{name}</name>\n\
                 <Style id=\"ok\"><IconStyle><scale>0.5</scale></IconStyle></Style>\n"
            ),
            "geojson" => "{\"type\":\"FeatureCollection\",\"features\":[\n".to_string(),
            "gpx" => format!(
                "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
                 <gpx version=\"1.1\" creator=\"pvt-app {}\" xmlns=\"http://www.topografix.com/GPX/1/1\" \
                 xmlns:pvt=\"https://pvt-engine.invalid/gpx/1\" \
                 xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" \
                 xsi:schemaLocation=\"http://www.topografix.com/GPX/1/1 http://www.topografix.com/GPX/1/1/gpx.xsd\">\n<trk>\n<name>{name}</name>\n<trkseg>\n",
                env!("CARGO_PKG_VERSION")
            ),
            _ => String::new(),
        }
    }

    /// The piece of one epoch (empty without a solution).
    pub fn row(&mut self, row: &Row) -> String {
        let Some(sol) = &row.result.solution else {
            return String::new();
        };
        let lat = sol.geodetic.lat_rad.to_degrees();
        let lon = sol.geodetic.lon_rad.to_degrees();
        let h = sol.geodetic.height_m;
        if !(lat.is_finite() && lon.is_finite() && h.is_finite()) {
            return String::new();
        }
        let gpst = row.result.time.to_system(TimeSystem::Gpst);
        let utc = row.result.time.to_system(TimeSystem::Utc).calendar();
        let utc_iso = format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:06.3}Z",
            utc.year,
            utc.month,
            utc.day,
            utc.hour,
            utc.minute,
            utc.nanos_of_minute as f64 / 1e9
        );
        let status = row.result.status.word();
        let n = sol.used.len();
        let first = self.written == 0;
        self.written += 1;
        let mut s = String::new();
        match self.format {
            "kml" => {
                let _ = write!(
                    s,
                    "<Placemark><TimeStamp><when>{utc_iso}</when></TimeStamp><styleUrl>#ok</styleUrl>\
                     <ExtendedData><Data name=\"time_gpst\"><value>{}</value></Data>\
                     <Data name=\"status\"><value>{status}</value></Data>\
                     <Data name=\"hpl_m\"><value>{:.3}</value></Data>\
                     <Data name=\"vpl_m\"><value>{:.3}</value></Data>\
                     <Data name=\"n_sats\"><value>{n}</value></Data></ExtendedData>\
                     <Point><altitudeMode>absolute</altitudeMode><coordinates>{lon:.9},{lat:.9},{h:.4}</coordinates></Point></Placemark>\n",
                    gpst.iso8601(),
                    finite(sol.hpl_m),
                    finite(sol.vpl_m)
                );
            }
            "geojson" => {
                let _ = write!(
                    s,
                    "{}{{\"type\":\"Feature\",\"geometry\":{{\"type\":\"Point\",\"coordinates\":[{lon:.9},{lat:.9},{h:.4}]}},\
                     \"properties\":{{\"time_gpst\":\"{}\",\"time_utc\":\"{utc_iso}\",\"status\":\"{status}\",\
                     \"hpl_m\":{:.3},\"vpl_m\":{:.3},\"n_sats\":{n},\"hdop\":{:.3},\"vdop\":{:.3}}}}}\n",
                    if first { "" } else { "," },
                    gpst.iso8601(),
                    finite(sol.hpl_m),
                    finite(sol.vpl_m),
                    finite(sol.hdop),
                    finite(sol.vdop)
                );
            }
            "gpx" => {
                let _ = write!(
                    s,
                    "<trkpt lat=\"{lat:.9}\" lon=\"{lon:.9}\"><ele>{h:.4}</ele><time>{utc_iso}</time>\
                     <fix>3d</fix><sat>{n}</sat><hdop>{:.3}</hdop><vdop>{:.3}</vdop><pdop>{:.3}</pdop>\
                     <extensions><pvt:hpl_m>{:.3}</pvt:hpl_m><pvt:vpl_m>{:.3}</pvt:vpl_m>\
                     <pvt:status>{status}</pvt:status></extensions></trkpt>\n",
                    finite(sol.hdop),
                    finite(sol.vdop),
                    finite(sol.pdop),
                    finite(sol.hpl_m),
                    finite(sol.vpl_m)
                );
            }
            _ => {
                let sec = utc.nanos_of_minute as f64 / 1e9;
                let hms = format!("{:02}{:02}{:05.2}", utc.hour, utc.minute, sec);
                let (lat_t, ns) = nmea_angle(lat, 2, 'N', 'S');
                let (lon_t, ew) = nmea_angle(lon, 3, 'E', 'W');
                s.push_str(&sentence(&format!(
                    "GPGGA,{hms},{lat_t},{ns},{lon_t},{ew},1,{:02},{:.1},{h:.3},M,0.0,M,,",
                    n.min(99),
                    finite(sol.hdop)
                )));
                s.push_str(&sentence(&format!(
                    "GPRMC,{hms},A,{lat_t},{ns},{lon_t},{ew},,,{:02}{:02}{:02},,,A",
                    utc.day,
                    utc.month,
                    utc.year.rem_euclid(100)
                )));
                let c = &sol.cov_enu_m2;
                let [se, sn, su] = sol.sigma_enu_m();
                let e = pvt::error_ellipse(c);
                let (major, minor, orient) = (
                    finite(e.semi_major_m),
                    finite(e.semi_minor_m),
                    finite(e.orientation_deg),
                );
                s.push_str(&sentence(&format!(
                    "GPGST,{hms},,{major:.3},{minor:.3},{orient:.1},{:.3},{:.3},{:.3}",
                    finite(sn),
                    finite(se),
                    finite(su)
                )));
            }
        }
        s
    }

    /// What the file ends with.
    pub fn footer(&self) -> String {
        match self.format {
            "kml" => "</Document>\n</kml>\n".into(),
            "geojson" => "]}\n".into(),
            "gpx" => "</trkseg>\n</trk>\n</gpx>\n".into(),
            _ => String::new(),
        }
    }
}

/// A number for an output: never NaN or infinite (0 in their place, which no statistic here
/// takes: they are DOPs and protection levels of a solved epoch, finite by construction).
fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// `ddmm.mmmmmm` (latitude, `deg_digits` 2) or `dddmm.mmmmmm` (longitude, 3) and hemisphere.
fn nmea_angle(deg: f64, deg_digits: usize, pos: char, neg: char) -> (String, char) {
    let a = deg.abs();
    let mut d = a.floor();
    let mut m = (a - d) * 60.0;
    // Rounding to 6 decimals may make 60.000000 minutes.
    if (m * 1e6).round() >= 60e6 {
        d += 1.0;
        m = 0.0;
    }
    (
        format!("{:0w$}{:09.6}", d as u32, m, w = deg_digits),
        if deg < 0.0 { neg } else { pos },
    )
}

/// `$BODY*CS\r\n` with the XOR checksum of the body.
pub fn sentence(body: &str) -> String {
    let cs = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{cs:02X}\r\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nmea_checksum_and_angles() {
        // The checksum of a textbook GGA sentence.
        let s = sentence("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,");
        assert_eq!(
            s,
            "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n"
        );
        assert_eq!(nmea_angle(48.1173, 2, 'N', 'S').0, "4807.038000");
        assert_eq!(nmea_angle(-1.5, 3, 'E', 'W'), ("00130.000000".into(), 'W'));
    }
}
