//! `pipeline::solve::solve_rows`, the library entry point of one solve (the Python package's):
//! the rows as data on the shared TLSE file, against the file's known extent, the station's
//! truth and the CSV that the same options write.

use std::path::PathBuf;

use pipeline::argv::parse;
use pipeline::rows::csv_line;
use pipeline::solve::{solve_file, solve_to_vec, RowLayout, SolveArgs};

fn data() -> PathBuf {
    std::env::var_os("PVT_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

fn args(extra: &[&str]) -> SolveArgs {
    let d = data();
    let obs = d.join("rinex/TLSE00FRA_R_20240011200_15M_01S_MO.crx.gz");
    let nav = d.join("rinex/BRDC00IGS_R_20240010000_01D_MN.rnx.gz");
    let truth = d.join("truth/station_coordinates_at_obs_epoch.csv");
    let mut argv: Vec<String> = vec!["--obs".into()];
    argv.push(obs.display().to_string());
    argv.push("--nav".into());
    argv.push(nav.display().to_string());
    argv.push("--truth-csv".into());
    argv.push(truth.display().to_string());
    argv.extend(extra.iter().map(|s| s.to_string()));
    parse("solve", &argv).expect("the options parse")
}

#[test]
fn issue_21_solve_rows_gives_every_epoch_of_tlse_as_data() {
    let (rows, solution) = solve_to_vec(&args(&[])).expect("solved");
    // The file: 2024-01-01 12:00-12:15 at 1 Hz, 900 epochs (data/README.md).
    assert_eq!(rows.len(), 900);
    assert_eq!(rows[0].time_gpst, "2024-01-01T12:00:00.000");
    assert_eq!(rows[899].time_gpst, "2024-01-01T12:14:59.000");
    // Monday 2024-01-01 12:00 GPST: GPS week 2295, day 1 of the week.
    assert_eq!(rows[0].week, 2295);
    assert_eq!(rows[0].tow_s, 86_400.0 + 12.0 * 3600.0);
    let solved = rows.iter().filter(|r| r.solution.is_some()).count();
    assert_eq!(solution.summary.epochs, 900);
    assert_eq!(solution.summary.solved, solved);
    assert!(solved > 850, "{solved} solved");
    // Against the station's truth: broadcast iono-free single points, metres.
    let mut h: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.error_enu_m)
        .map(|e| e[0].hypot(e[1]))
        .collect();
    assert_eq!(h.len(), solved);
    h.sort_by(f64::total_cmp);
    let h95 = h[(h.len() * 95).div_ceil(100) - 1];
    assert!(h95 < 5.0, "h95 {h95} m");
    let accuracy = solution.summary.accuracy.flatten().expect("with truth");
    assert!(
        (accuracy.h95_m - h95).abs() < 1e-3,
        "{} vs {h95}",
        accuracy.h95_m
    );
}

#[test]
fn issue_21_solve_rows_are_the_rows_that_solve_writes() {
    let a = args(&["--elevation-mask-deg", "15"]);
    let (rows, _) = solve_to_vec(&a).expect("solved");
    let out = std::env::temp_dir().join(format!("pipeline-solve-rows-{}.csv", std::process::id()));
    let run = a.single_run(a.run.obs.clone()).expect("one file");
    solve_file(
        &a,
        run,
        &mut |run| {
            let sink = pipeline::output::Sink::open(Some(&out))?;
            let layout = RowLayout::new("csv", run, &sink);
            Ok(vec![(Box::new(layout), sink)])
        },
        &mut |_| {},
        &mut |_, _| Ok(()),
        false,
    )
    .expect("solved into a file");
    let written = std::fs::read_to_string(&out).expect("the CSV");
    let _ = std::fs::remove_file(&out);
    let lines: Vec<&str> = written.lines().collect();
    assert_eq!(lines.len(), rows.len() + 1, "header and one line a row");
    for (row, line) in rows.iter().zip(&lines[1..]) {
        assert_eq!(csv_line(row).expect("a line").trim_end(), *line);
    }
}
