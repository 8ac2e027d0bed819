//! The rows of `monitor`'s residuals.csv as data: one [`ResidualRow`] per line of sight and
//! epoch, its columns listed once ([`Columns::cells`]) for the CSV writer and the Python
//! package's DataFrame (docs/monitor.md: the columns and their units).

use obs::TimeSystem;
use pvt::monitor::Residual;

use crate::rows::{Cell, Columns};

/// One residual of `monitor` (a line of sight at an epoch).
pub struct ResidualRow<'a>(pub &'a Residual);

impl Columns for ResidualRow<'_> {
    fn cells(&self) -> Vec<(&'static str, Cell)> {
        let r = self.0;
        vec![
            (
                "time_gpst",
                Cell::Text(r.time.to_system(TimeSystem::Gpst).iso8601()),
            ),
            ("sat", Cell::Text(r.sat.to_string())),
            (
                "elevation_deg",
                Cell::Fixed(r.elevation_rad.to_degrees(), 3),
            ),
            ("azimuth_deg", Cell::Fixed(r.azimuth_rad.to_degrees(), 3)),
            ("k", Cell::Int(i64::from(r.k))),
            ("residual_m", Cell::Fixed(r.residual_m, 4)),
            ("sigma_m", Cell::Fixed(r.sigma_m, 4)),
            ("normalised", Cell::Fixed(r.normalised(), 3)),
            ("alarm", Cell::Flag(r.alarm)),
            ("sigma_smoothed_m", Cell::Fixed(r.sigma_smoothed_m, 4)),
            ("sigma_sis_m", Cell::Fixed(r.sigma_sis_m, 4)),
            ("sigma_tropo_m", Cell::Fixed(r.sigma_tropo_m, 4)),
            ("sigma_iono_m", Cell::Fixed(r.sigma_iono_m, 4)),
            ("sigma_clock_m", Cell::Fixed(r.sigma_clock_m, 4)),
            ("clock_lines", Cell::Int(r.clock_lines as i64)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use obs::{Constellation, Epoch, Sat};

    use super::*;
    use crate::rows::{csv_header, csv_line};

    #[test]
    fn a_row_as_residuals_csv_writes_it() {
        let r = Residual {
            time: Epoch::from_ns(1_356_566_400_000_000_000, TimeSystem::Gpst),
            sat: Sat::new(Constellation::Galileo, 7),
            elevation_rad: 30f64.to_radians(),
            azimuth_rad: (-12.5f64).to_radians(),
            k: 42,
            residual_m: -0.123_456,
            residual_nobias_m: 9.0,
            sigma_m: 0.5,
            sigma_smoothed_m: 0.25,
            sigma_sis_m: 0.3,
            sigma_tropo_m: 0.05,
            sigma_iono_m: 0.0,
            sigma_clock_m: 0.1,
            clock_lines: 6,
            slow_share: 0.5,
            correlation_samples: 3.0,
            alarm: true,
        };
        let names: Vec<&str> = ResidualRow(&r)
            .cells()
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        assert_eq!(
            csv_header(&names).unwrap(),
            "time_gpst,sat,elevation_deg,azimuth_deg,k,residual_m,sigma_m,normalised,alarm,\
             sigma_smoothed_m,sigma_sis_m,sigma_tropo_m,sigma_iono_m,sigma_clock_m,clock_lines\n"
        );
        assert_eq!(
            csv_line(&ResidualRow(&r)).unwrap(),
            format!(
                "{},E07,30.000,-12.500,42,-0.1235,0.5000,-0.247,1,0.2500,0.3000,0.0500,0.0000,\
                 0.1000,6\n",
                r.time.iso8601()
            )
        );
    }
}
