//! `--continuous`: consecutive files of one session as one stream.

mod common;

use common::{data, pvt_app, truth_csv};

fn brux(name: &str) -> String {
    data().join("stations").join(name).display().to_string()
}

/// Filter ages k per (time, satellite) of `monitor`'s residual table over `obs`.
fn ages(obs: &[&str], extra: &[&str], tag: &str) -> Vec<(String, String, u32)> {
    let dir = std::env::temp_dir().join(format!("pvt-cont-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.display().to_string();
    let nav = brux("brdc350a.12p");
    let truth = truth_csv();
    let mut args = vec!["monitor", "--obs"];
    args.extend_from_slice(obs);
    args.extend_from_slice(&[
        "--nav",
        &nav,
        "--systems",
        "G",
        "--truth-csv",
        &truth,
        "--out",
        &out,
    ]);
    args.extend_from_slice(extra);
    let o = pvt_app(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(dir.join("residuals.csv")).expect("residuals.csv");
    let _ = std::fs::remove_dir_all(&dir);
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect("column");
    let (t, sat, k) = (col("time_gpst"), col("sat"), col("k"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[t].to_string(),
                f[sat].to_string(),
                f[k].parse().expect("k"),
            )
        })
        .collect()
}

#[test]
fn filters_carry_on_across_the_file_boundary() {
    let (a, b) = (brux("brux350a00.12o"), brux("brux350a15.12o"));
    let joined = ages(&[&a, &b], &["--continuous"], "joined");
    let second = ages(&[&b], &[], "second");
    let at_boundary = |rows: &[(String, String, u32)]| -> Vec<u32> {
        rows.iter()
            .filter(|(t, _, _)| t == "2012-12-15T00:15:00")
            .map(|r| r.2)
            .collect()
    };
    let (j, s) = (at_boundary(&joined), at_boundary(&second));
    assert!(!j.is_empty() && j.len() == s.len(), "{j:?} {s:?}");
    // Alone, the second file starts every filter; joined, they continue from the first file.
    assert!(s.iter().all(|&k| k == 1), "{s:?}");
    // (Some restarted a few epochs before on BRUX's loss-of-lock flags; those tracked since
    // the first file's start are at k = 31.)
    assert!(j.iter().filter(|&&k| k > 1).count() * 2 > j.len(), "{j:?}");
    assert_eq!(j.iter().max(), Some(&31), "{j:?}");
    // Both files' epochs are in the joined run.
    let epochs: std::collections::BTreeSet<&str> = joined.iter().map(|r| r.0.as_str()).collect();
    assert_eq!(epochs.len(), 60);
}

#[test]
fn files_of_another_station_or_out_of_order_are_refused() {
    let (a, b) = (brux("brux350a00.12o"), brux("brux350a15.12o"));
    let text = std::fs::read_to_string(&b).expect("second file");
    let renamed: String = text
        .lines()
        .map(|l| {
            if l.contains("MARKER NAME") {
                format!("{:<60}MARKER NAME", "OTHR")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let other = std::env::temp_dir().join(format!("pvt-cont-{}-othr.12o", std::process::id()));
    std::fs::write(&other, renamed + "\n").expect("write");
    let other_text = other.display().to_string();
    let nav = brux("brdc350a.12p");
    let out = std::env::temp_dir().join(format!("pvt-cont-{}-x.csv", std::process::id()));
    let out_text = out.display().to_string();
    for (files, expect) in [
        (vec![a.as_str(), other_text.as_str()], "marker"),
        (vec![b.as_str(), a.as_str()], "time order"),
    ] {
        let mut args = vec!["solve", "--continuous", "--obs"];
        args.extend_from_slice(&files);
        args.extend_from_slice(&["--nav", &nav, "--out", &out_text]);
        let o = pvt_app(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains(expect) && stderr.contains("--continuous"),
            "{stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let _ = std::fs::remove_file(&other);
    let _ = std::fs::remove_file(&out);
}
