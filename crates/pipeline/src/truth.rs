//! Truth coordinates: `--truth X,Y,Z` or the shared station CSV, plus the antenna offset.

use std::path::Path;

use anyhow::{bail, Context};

/// One row of `station_coordinates_at_obs_epoch.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct StationRow {
    /// Four-character station name (upper case).
    pub station: String,
    /// Date the coordinates were moved to (`YYYY-MM-DD`).
    pub date: String,
    /// Marker position (ECEF, m).
    pub ecef_m: [f64; 3],
}

/// Parses `X,Y,Z` (m).
pub fn parse_xyz(text: &str) -> anyhow::Result<[f64; 3]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("expected X,Y,Z in metres, got {text:?}");
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .with_context(|| format!("cannot read {p:?} as a coordinate in metres"))?;
        if !o.is_finite() {
            bail!("coordinate {p:?} is not finite");
        }
    }
    Ok(out)
}

/// Lowest and highest ellipsoidal heights of a truth point (m): the Dead Sea shore with its
/// geoid undulation is about -0.5 km, the highest summits below 9 km.
pub const TRUTH_HEIGHT_RANGE_M: (f64, f64) = (-1_000.0, 10_000.0);

/// Refuses a truth point that is not near the Earth's surface (`0,0,0`, a coordinate in km, a
/// sign lost): its errors would be meaningless, or NaN.
pub fn check_near_surface(ecef_m: [f64; 3]) -> anyhow::Result<()> {
    let (lo, hi) = TRUTH_HEIGHT_RANGE_M;
    let radius_m = ecef_m.iter().map(|v| v * v).sum::<f64>().sqrt();
    // The geodetic height is only asked of points near the ellipsoid (radius within 6.3-6.4
    // thousand km, which the height range lies inside).
    let height_m = (6.3e6..6.4e6)
        .contains(&radius_m)
        .then(|| pvt::geodesy::ecef_to_geodetic(ecef_m).height_m)
        .filter(|h| h.is_finite());
    match height_m {
        Some(h) if (lo..=hi).contains(&h) => Ok(()),
        Some(h) => bail!(
            "{:.3},{:.3},{:.3} is {h:.0} m from the WGS-84 ellipsoid: a truth point must be \
             within {lo} m and {hi} m of it",
            ecef_m[0],
            ecef_m[1],
            ecef_m[2]
        ),
        None => bail!(
            "{:.3},{:.3},{:.3} is {:.0} km from the Earth's centre: a truth point must be near \
             the surface (ECEF in metres, within {lo} m and {hi} m of the WGS-84 ellipsoid)",
            ecef_m[0],
            ecef_m[1],
            ecef_m[2],
            radius_m / 1000.0
        ),
    }
}

/// Reads the station CSV (header `station,obs_date,X_m,Y_m,Z_m,...`).
pub fn read_station_csv(path: &Path) -> anyhow::Result<Vec<StationRow>> {
    crate::output::protect([path]);
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if i == 0 || line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 5 {
            bail!(
                "{}: line {}: expected at least 5 comma-separated fields",
                path.display(),
                i + 1
            );
        }
        let xyz = parse_xyz(&f[2..5].join(","))
            .and_then(|p| check_near_surface(p).map(|()| p))
            .with_context(|| format!("{}: line {}", path.display(), i + 1))?;
        rows.push(StationRow {
            station: f[0].trim().to_uppercase(),
            date: f[1].trim().to_string(),
            ecef_m: xyz,
        });
    }
    Ok(rows)
}

/// The row for a marker name (first four characters, case-insensitive) and a date `YYYY-MM-DD`.
pub fn find_station<'a>(
    rows: &'a [StationRow],
    marker: &str,
    date: &str,
) -> Option<&'a StationRow> {
    let key: String = marker
        .trim()
        .chars()
        .take(4)
        .collect::<String>()
        .to_uppercase();
    rows.iter().find(|r| r.station == key && r.date == date)
}

/// The row for the station-day of an observation header (its marker and the date of its first
/// epoch), or why there is none.
pub fn row_for<'a>(
    rows: &'a [StationRow],
    header: &obs::ObsHeader,
) -> Result<&'a StationRow, String> {
    let first = header
        .time_of_first_obs
        .ok_or("the header has no TIME OF FIRST OBS to match the truth date")?;
    let c = first.calendar();
    let date = format!("{:04}-{:02}-{:02}", c.year, c.month, c.day);
    find_station(rows, &header.marker_name, &date).ok_or_else(|| {
        format!(
            "no row for marker {:?} on {date}",
            header.marker_name.trim()
        )
    })
}

/// Marker position plus the antenna offset `ANTENNA: DELTA H/E/N` (m), giving the antenna
/// reference point that the observations refer to.
pub fn add_antenna_delta(marker_ecef_m: [f64; 3], delta_hen_m: [f64; 3]) -> [f64; 3] {
    let g = pvt_geodetic(marker_ecef_m);
    let (sl, cl) = g.0.sin_cos();
    let (so, co) = g.1.sin_cos();
    let [h, e, n] = delta_hen_m;
    // ENU → ECEF: columns e, n, u.
    let east = [-so, co, 0.0];
    let north = [-sl * co, -sl * so, cl];
    let up = [cl * co, cl * so, sl];
    let mut out = marker_ecef_m;
    for k in 0..3 {
        out[k] += e * east[k] + n * north[k] + h * up[k];
    }
    out
}

/// Geodetic latitude and longitude (rad) of an ECEF point (spherical longitude, geodetic
/// latitude by iteration; enough for rotating an antenna offset).
fn pvt_geodetic(p: [f64; 3]) -> (f64, f64) {
    let a = 6_378_137.0;
    let f = 1.0 / 298.257_223_563;
    let e2 = f * (2.0 - f);
    let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
    let mut lat = p[2].atan2(r * (1.0 - e2));
    for _ in 0..8 {
        let n = a / (1.0 - e2 * lat.sin().powi(2)).sqrt();
        let h = r / lat.cos() - n;
        lat = p[2].atan2(r * (1.0 - e2 * n / (n + h)));
    }
    (lat, p[1].atan2(p[0]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn antenna_height_goes_up() {
        // TLSE: 1.053 m up; the offset must be 1.053 m long and along the local vertical.
        let m = [4_627_851.591, 119_640.382, 4_372_993.762];
        let arp = add_antenna_delta(m, [1.053, 0.0, 0.0]);
        let d: Vec<f64> = (0..3).map(|k| arp[k] - m[k]).collect();
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        assert!((len - 1.053).abs() < 1e-9);
        let radial = (m[0] * d[0] + m[1] * d[1] + m[2] * d[2])
            / (m.iter().map(|v| v * v).sum::<f64>().sqrt() * len);
        assert!(radial > 0.999, "offset points up: cos = {radial}");
    }

    #[test]
    fn xyz_parsing_rejects_garbage() {
        assert_eq!(parse_xyz("1,2,3").expect("valid"), [1.0, 2.0, 3.0]);
        assert!(parse_xyz("1,2").is_err());
        assert!(parse_xyz("1,x,3").is_err());
        assert!(parse_xyz("1,NaN,3").is_err());
    }
}
