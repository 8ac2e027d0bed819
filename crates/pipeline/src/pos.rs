//! RTKLIB's `.pos` layout (rnx2rtkp's header and its ECEF solution lines), so RTKPLOT and
//! pos2kml read `solve --format pos`.

use std::fmt::Write as _;

use obs::TimeSystem;

use crate::run::{Row, RunArgs, RunMeta};

/// RTKLIB .pos header as rnx2rtkp writes it (program, input files, first and last solved
/// epoch, options, the column header; ECEF, Q = 5 single), so RTKPLOT and pos2kml read the file.
pub fn header(
    meta: &RunMeta,
    run: &RunArgs,
    start: Option<obs::Epoch>,
    end: Option<obs::Epoch>,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "% program   : pvt-app {}", env!("CARGO_PKG_VERSION"));
    for p in run
        .obs
        .iter()
        .chain(&run.nav)
        .chain(&run.sp3)
        .chain(&run.clk)
    {
        let _ = writeln!(s, "% inp file  : {}", p.display());
    }
    let marker = meta.header.marker_name.trim();
    if !marker.is_empty() {
        let _ = writeln!(s, "% marker    : {marker}");
    }
    for (label, t) in [("obs start", start), ("obs end  ", end)] {
        if let Some(t) = t {
            let t = t.to_system(TimeSystem::Gpst);
            let c = t.calendar();
            let (week, tow) = t.gps_week_tow_s();
            let _ = writeln!(
                s,
                "% {label} : {:04}/{:02}/{:02} {:02}:{:02}:{:04.1} GPST (week{week:04} {tow:8.1}s)",
                c.year,
                c.month,
                c.day,
                c.hour,
                c.minute,
                c.nanos_of_minute as f64 / 1e9
            );
        }
    }
    let _ = writeln!(
        s,
        "% pos mode  : single (carrier-smoothed, {})",
        run.combination
    );
    let _ = writeln!(s, "% elev mask : {:.1} deg", run.elevation_mask_deg);
    let iono = match run.combination.as_str() {
        "iono-free" => "iono-free LC",
        _ => "broadcast",
    };
    let _ = writeln!(s, "% ionos opt : {iono}");
    let _ = writeln!(s, "% tropo opt : saastamoinen");
    let eph = if run.sp3.is_some() {
        "precise"
    } else {
        "broadcast"
    };
    let _ = writeln!(s, "% ephemeris : {eph}");
    let systems: Vec<&str> = meta
        .signals
        .iter()
        .map(|(sys, _)| match sys.letter() {
            'G' => "gps",
            'R' => "glonass",
            'E' => "galileo",
            'C' => "beidou",
            'J' => "qzss",
            _ => "other",
        })
        .collect();
    let _ = writeln!(s, "% navi sys  : {}", systems.join(" "));
    let _ = writeln!(s, "%");
    let _ = writeln!(
        s,
        "% (x/y/z-ecef=WGS84,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp,ns=# of satellites)"
    );
    let _ = writeln!(
        s,
        "%  GPST                      x-ecef(m)      y-ecef(m)      z-ecef(m)   Q  ns   sdx(m)   sdy(m)   sdz(m)  sdxy(m)  sdyz(m)  sdzx(m) age(s)  ratio"
    );
    s
}

/// One RTKLIB .pos line; epochs without a solution are left out, as RTKLIB does.
pub fn line(row: &Row) -> String {
    let mut s = String::new();
    let Some(sol) = &row.result.solution else {
        return s;
    };
    let t = row.result.time.to_system(TimeSystem::Gpst);
    let c = t.calendar();
    let sec = c.nanos_of_minute as f64 / 1e9;
    let cov = enu_to_ecef_cov(sol.geodetic.lat_rad, sol.geodetic.lon_rad, &sol.cov_enu_m2);
    let sd = |v: f64| v.signum() * v.abs().sqrt();
    let _ = writeln!(
        s,
        "{:04}/{:02}/{:02} {:02}:{:02}:{:06.3} {:14.4} {:14.4} {:14.4} {:3} {:3} {:8.4} {:8.4} {:8.4} {:8.4} {:8.4} {:8.4} {:6.2} {:6.1}",
        c.year,
        c.month,
        c.day,
        c.hour,
        c.minute,
        sec,
        sol.pos_ecef_m[0],
        sol.pos_ecef_m[1],
        sol.pos_ecef_m[2],
        5,
        sol.used.len(),
        cov[0][0].max(0.0).sqrt(),
        cov[1][1].max(0.0).sqrt(),
        cov[2][2].max(0.0).sqrt(),
        sd(cov[0][1]),
        sd(cov[1][2]),
        sd(cov[2][0]),
        0.0,
        0.0
    );
    s
}

/// The ECEF position covariance from the ENU one: Rᵀ C R.
pub fn enu_to_ecef_cov(lat_rad: f64, lon_rad: f64, c: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let r = pvt::geodesy::enu_rotation(lat_rad, lon_rad);
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let mut acc = 0.0;
            for a in 0..3 {
                for b in 0..3 {
                    acc += r[a][i] * c[a][b] * r[b][j];
                }
            }
            *v = acc;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ecef_covariance_keeps_the_trace_and_the_up_axis() {
        // At lat 0, lon 0 the up axis is ECEF x, east is y, north is z.
        let mut cov = [[1.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 9.0]];
        let c = enu_to_ecef_cov(0.0, 0.0, &cov);
        assert!((c[0][0] - 9.0).abs() < 1e-12);
        assert!((c[1][1] - 1.0).abs() < 1e-12);
        assert!((c[2][2] - 4.0).abs() < 1e-12);
        // A rotation keeps the trace, away from the equator too.
        cov[0][1] = 0.5;
        cov[1][0] = 0.5;
        let c = enu_to_ecef_cov(0.7, -1.9, &cov);
        assert!((c[0][0] + c[1][1] + c[2][2] - 14.0).abs() < 1e-12);
        assert!((c[0][1] - c[1][0]).abs() < 1e-12);
    }
}
