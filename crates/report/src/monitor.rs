//! The text and plots of `monitor`: the per-satellite, per-constellation and per-bin table
//! printed on stdout, summary.json, and the plots (normalised residual against time, its
//! histogram against the unit normal, the sky plot by |normalised|, the range-domain
//! Stanford-ESA diagram). The numbers are `pipeline::monitor`'s and `pvt::monitor`'s.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use obs::{Constellation, Sat};
use pipeline::monitor::{Monitored, Spilled, Summary};
use pipeline::stats::{unit_normal_pdf, DensityHistogram};
use pvt::monitor::FAR_Z;
use stochastic::ModelParams;

use crate::plot::{Axis, Chart, Frame, Series, SkyPlot, Stanford};

/// Satellites per time-series chart (one palette colour each, the ±K band takes the next).
const SATS_PER_CHART: usize = 5;
/// Histogram bin width of the normalised residual.
const HISTOGRAM_BIN: f64 = 0.25;
/// Histogram range ±.
const HISTOGRAM_HALF_RANGE: f64 = 8.0;

/// The per-satellite table printed on stdout.
pub fn table(summary: &Summary, k_alarm: f64) -> String {
    let mut s = String::new();
    // With code biases, the mean before the correction beside the mean after it.
    let nobias = summary.code_biases;
    let _ = writeln!(
        s,
        "sat      n   mean_m{}  std_m  sigma_m  mean_n  std_n  exp_std  p99.9|n|  alarms  far",
        if nobias { " nobias_m" } else { "" }
    );
    for p in &summary.per_satellite {
        let m = &p.moments;
        let before = if nobias {
            format!(" {:>8.3}", p.mean_nobias_m)
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "{:<4} {:>6} {:>8.3}{before} {:>6.3} {:>8.3} {:>7.2} {:>6.2} {:>8.2} {:>9.2} {:>7}  {}",
            p.sat,
            m.count,
            m.mean_m,
            m.std_m,
            m.mean_sigma_m,
            m.mean,
            m.std,
            p.expected_std,
            m.p999_abs,
            m.alarms,
            p.far_reason
        );
    }
    let _ = writeln!(
        s,
        "\nsys      n   mean_m  std_m  mean_n  std_n  p99.9|n|  share|n|>5.33  alarms(K={k_alarm})  corr_model_s  corr_measured_s"
    );
    for c in &summary.per_constellation {
        let m = &c.moments;
        let _ = writeln!(
            s,
            "{:<4} {:>6} {:>8.3} {:>6.3} {:>7.2} {:>6.2} {:>9.2} {:>14.2e} {:>15}  {:>12.0}  {:>15.0}",
            c.system,
            m.count,
            m.mean_m,
            m.std_m,
            m.mean,
            m.std,
            m.p999_abs,
            m.share_above_5_33,
            m.alarms,
            c.correlation_model_s,
            c.correlation_measured_s
        );
    }
    let _ = writeln!(
        s,
        "\nbin           n   mean_m  std_m  sigma_m  mean_n  std_n  p99.9|n|  alarms"
    );
    for b in summary
        .per_elevation_bin
        .iter()
        .map(|b| (format!("{} deg", b.bin), b))
        .chain(summary.per_filter_age.iter().map(|b| (b.bin.clone(), b)))
    {
        let m = &b.1.moments;
        let _ = writeln!(
            s,
            "{:<10} {:>6} {:>8.3} {:>6.3} {:>8.3} {:>7.2} {:>6.2} {:>9.2} {:>7}",
            b.0, m.count, m.mean_m, m.std_m, m.mean_sigma_m, m.mean, m.std, m.p999_abs, m.alarms
        );
    }
    let _ = writeln!(s);
    for c in &summary.per_constellation {
        let _ = writeln!(
            s,
            "{}: per-satellite mean residuals RMS {:.2} m{}, model slow σ {:.2} m; \
             Σ(mean/se)² = {:.1} for {} satellites (limit {:.1}): {}",
            c.system,
            c.rms_sat_mean_m,
            if nobias {
                format!(" ({:.2} m before the code biases)", c.rms_sat_mean_nobias_m)
            } else {
                String::new()
            },
            c.model_slow_sigma_m,
            c.sat_mean_chi2,
            c.sat_mean_dof,
            c.sat_mean_chi2_limit,
            if c.sat_means_far {
                "biases larger than the model allows"
            } else {
                "consistent"
            }
        );
    }
    let _ = writeln!(
        s,
        "far from the model (|mean| > {FAR_Z} se or |std - expected| > {FAR_Z} se): {}",
        if summary.far_from_model.is_empty() {
            "none".to_string()
        } else {
            summary.far_from_model.join(" ")
        }
    );
    s
}

/// summary.json of monitor run `m` over observation file `obs` with combination
/// `combination`.
pub fn summary_json(m: &Monitored, obs: &Path, combination: &str) -> serde_json::Value {
    let meta = &m.run.meta;
    serde_json::json!({
        "format": "pvt-monitor/1",
        "observation_file": obs.display().to_string(),
        "marker": meta.header.marker_name.trim(),
        "truth_arp_ecef_m": m.truth_ecef_m,
        "signals": meta.signals.iter().map(|(s, l)| format!("{}: {l}", s.letter())).collect::<Vec<_>>(),
        "combination": combination,
        "k_alarm": m.settings.k_alarm,
        "interval_s": m.interval_s,
        "epochs": m.run.epochs,
        "residuals": m.run.spilled.count,
        "skipped_lines": m.run.skips,
        "normalised_percentile_of": "|normalised|",
        "far_rule": format!(
            "|mean| > {FAR_Z} se_mean or |std - expected_std| > {FAR_Z} se_std (docs/monitor.md)"
        ),
        "summary": m.summary,
    })
}

/// Normalised residual against clock time (five satellites a chart), histogram against the
/// unit normal (log density: integrity lives in the tails), sky plot by class of
/// |normalised|, the range-domain Stanford-ESA diagram (|residual| against K·σ).
pub fn plots(
    dir: &Path,
    spilled: &mut Spilled,
    models: &BTreeMap<Constellation, Vec<ModelParams>>,
    dt_s: f64,
    (k_alarm, alert_limit_m): (f64, f64),
    frame: &Frame,
) -> anyhow::Result<()> {
    let Some(t0) = spilled.t0 else {
        return Ok(());
    };
    let mut by_sys: BTreeMap<Constellation, Vec<Sat>> = BTreeMap::new();
    for sat in spilled.sats() {
        by_sys.entry(sat.system).or_default().push(sat);
    }
    for (sys, sats) in &by_sys {
        for (part, chunk_sats) in sats.chunks(SATS_PER_CHART).enumerate() {
            // Five satellites' points at a time.
            let mut chunk: Vec<(Sat, Vec<(f64, f64)>)> = Vec::new();
            for &sat in chunk_sats {
                let mut pts = Vec::new();
                spilled.of_sat(sat, models, dt_s, &mut |r| {
                    pts.push((r.time.seconds_since(t0), r.normalised()));
                })?;
                chunk.push((sat, pts));
            }
            let (x0, x1) = chunk
                .iter()
                .flat_map(|(_, p)| p.iter().map(|q| q.0))
                .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
            let mut series: Vec<Series> = chunk
                .iter()
                .enumerate()
                .map(|(j, (sat, pts))| Series::points(sat.to_string(), pts.clone()).index(j + 1))
                .collect();
            // The ±K band: two dashed lines, one legend entry.
            series.push(
                Series::dashed(
                    format!("±K = {k_alarm}"),
                    vec![(x0, k_alarm), (x1, k_alarm)],
                )
                .index(0),
            );
            series.push(Series::dashed("", vec![(x0, -k_alarm), (x1, -k_alarm)]).index(0));
            Chart::new(
                &format!(
                    "Normalised smoothed-range residual, {} to {}",
                    chunk[0].0,
                    chunk[chunk.len() - 1].0
                ),
                frame,
                frame.clock_axis(),
                Axis::linear("normalised residual r/σ (1)"),
            )
            .series(series)
            .write(&dir.join(format!(
                "normalised_{}_{}.svg",
                sys.letter(),
                part + 1
            )))?;
        }
    }
    // Sky plot classes, least severe first (the rarest drawn last, on top).
    let classes: [(String, f64, f64); 4] = [
        ("|r/σ| < 1".to_string(), 0.0, 1.0),
        ("1 ≤ |r/σ| < 3".to_string(), 1.0, 3.0),
        (format!("3 ≤ |r/σ| ≤ K = {k_alarm}"), 3.0, k_alarm),
        (format!("|r/σ| > K = {k_alarm}"), k_alarm, f64::INFINITY),
    ];
    let names: Vec<String> = classes.iter().map(|c| c.0.clone()).collect();
    let mut sky = SkyPlot::new(&names);
    let mut stanford = Stanford::new(alert_limit_m);
    // Histogram as a density, against N(0, 1).
    let mut histogram = DensityHistogram::new(HISTOGRAM_HALF_RANGE, HISTOGRAM_BIN);
    spilled.for_each(models, dt_s, &mut |r| {
        let z = r.normalised();
        histogram.add(z);
        let a = z.abs();
        let class = classes
            .iter()
            .position(|(_, lo, hi)| {
                if *hi == f64::INFINITY {
                    a > *lo
                } else {
                    a >= *lo && a < *hi
                }
            })
            .unwrap_or(classes.len() - 1);
        sky.add(class, &r.sat.to_string(), r.azimuth_rad, r.elevation_rad);
        stanford.add(k_alarm * r.sigma_m, r.residual_m.abs());
    })?;
    let n_residuals = histogram.total();
    let total = n_residuals as f64 * HISTOGRAM_BIN;
    let density = histogram.density();
    // The unit normal down to a tenth of one residual's density (the lowest drawable bin).
    let floor = 0.1 / total.max(1.0);
    let pdf: Vec<(f64, f64)> = (0..=400)
        .map(|i| {
            let x = -HISTOGRAM_HALF_RANGE + i as f64 * (2.0 * HISTOGRAM_HALF_RANGE / 400.0);
            (x, unit_normal_pdf(x))
        })
        .filter(|p| p.1 >= floor)
        .collect();
    Chart::new(
        "Normalised residual against the unit normal",
        frame,
        Axis::linear("normalised residual r/σ (1)")
            .range(-HISTOGRAM_HALF_RANGE, HISTOGRAM_HALF_RANGE),
        Axis::log("density (1/unit of r/σ, log scale)"),
    )
    .series(vec![
        Series::points(
            format!("residuals (n = {n_residuals}), bins of {HISTOGRAM_BIN}"),
            density,
        )
        .index(2),
        Series::dashed("N(0, 1)", pdf).index(0),
    ])
    .write(&dir.join("histogram.svg"))?;
    sky.write(
        &dir.join("skyplot.svg"),
        "Sky plot by |normalised residual|",
        frame,
    )?;
    stanford.write(
        &dir.join("stanford_range.svg"),
        "Stanford-ESA diagram, range domain (every line of sight and epoch)",
        frame,
        &format!("K·σ, K = {k_alarm} (m)"),
        "|smoothed-range residual| (m)",
        "range AL",
    )
}
