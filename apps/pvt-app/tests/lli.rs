//! Loss-of-lock flags repeated on every epoch (BNC-written RINEX from RTCM lock-time
//! indicators): the filters keep smoothing when the slip tests see no jump, and restart on a
//! real slip inside such a run.

mod common;

use common::{data, pvt_app, truth_csv};

/// Filter ages k of GPS residuals in `monitor`'s residual table, and the run's stderr.
fn ages(obs: &str, nav: &str, lli: &str, tag: &str) -> (Vec<u32>, String) {
    let dir = std::env::temp_dir().join(format!("pvt-lli-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.display().to_string();
    let truth = truth_csv();
    let o = pvt_app(&[
        "monitor",
        "--obs",
        obs,
        "--nav",
        nav,
        "--systems",
        "G",
        "--lli",
        lli,
        "--truth-csv",
        &truth,
        "--out",
        &out,
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{stderr}");
    let table = std::fs::read_to_string(dir.join("residuals.csv")).expect("residuals.csv");
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = header.iter().position(|h| *h == "k").expect("k column");
    let k = lines
        .filter_map(|l| l.split(',').nth(col).and_then(|v| v.parse().ok()))
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    (k, stderr)
}

fn share_restarted(k: &[u32]) -> f64 {
    k.iter().filter(|&&k| k == 1).count() as f64 / k.len().max(1) as f64
}

#[test]
fn flags_on_every_epoch_do_not_stop_the_smoothing() {
    let stations = data().join("stations");
    let obs = stations.join("brux350a00.12o").display().to_string();
    let nav = stations.join("brdc350a.12p").display().to_string();
    let (every, _) = ages(&obs, &nav, "every-flag", "every");
    let (first, stderr) = ages(&obs, &nav, "first-of-run", "first");
    assert_eq!(every.len(), first.len(), "same residuals");
    // BRUX's converter flags G09, G15 and G18 L1C on all 30 epochs: under every-flag a third
    // of the GPS residuals come from filters restarted that epoch; under first-of-run what is
    // left are the first sights and the first flag of each run.
    let (e, f) = (share_restarted(&every), share_restarted(&first));
    assert!(
        e > 0.3 && f < 0.4 * e,
        "restarted shares: every-flag {e}, first-of-run {f}"
    );
    assert!(stderr.contains("loss-of-lock flag repeated"), "{stderr}");
    assert!(stderr.contains("G09 29"), "{stderr}");
}

#[test]
fn a_slip_inside_a_run_of_flags_still_restarts() {
    // BRUX with one L1 cycle (λ1 ≈ 0.19 m, in cycles in the file) added to G09's L1C phase
    // from the 15th epoch on: the geometry-free test catches it although every epoch is flagged.
    let stations = data().join("stations");
    let obs_path = stations.join("brux350a00.12o");
    let nav = stations.join("brdc350a.12p").display().to_string();
    let text = std::fs::read_to_string(&obs_path).expect("obs");
    let header_end = text.find("END OF HEADER").expect("header");
    let types_line = text[..header_end]
        .lines()
        .find(|l| l.starts_with("G ") && l.contains("SYS / # / OBS TYPES"))
        .expect("G types");
    let col = types_line[7..60]
        .split_whitespace()
        .position(|t| t == "L1C")
        .expect("L1C");
    let mut out = String::new();
    let mut epoch = 0;
    let mut past_header = false;
    for line in text.lines() {
        if past_header && line.starts_with('>') {
            epoch += 1;
        }
        if past_header && epoch >= 15 && line.starts_with("G09") {
            let start = 3 + 16 * col;
            let field = &line[start..start + 14];
            let cycles: f64 = field.trim().parse().expect("L1C value");
            out.push_str(&line[..start]);
            out.push_str(&format!("{:14.3}", cycles + 1.0));
            out.push_str(&line[start + 14..]);
        } else {
            out.push_str(line);
        }
        out.push('\n');
        past_header |= line.contains("END OF HEADER");
    }
    let path = std::env::temp_dir().join(format!("pvt-lli-{}-slip.12o", std::process::id()));
    std::fs::write(&path, out).expect("write");
    let (k, _) = ages(&path.display().to_string(), &nav, "first-of-run", "slip");
    let (k0, _) = ages(
        &obs_path.display().to_string(),
        &nav,
        "first-of-run",
        "noslip",
    );
    let _ = std::fs::remove_file(&path);
    assert_eq!(
        k.iter().filter(|&&k| k == 1).count(),
        k0.iter().filter(|&&k| k == 1).count() + 1,
        "one more restart: the slip"
    );
}
