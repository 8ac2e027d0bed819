//! The per-age table of the restarted-filter check of `compare` and its sentences.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use pipeline::compare::{AgeRatio, AgeRow};
use smooth::{OVER_BOUND_RATIO, UNDER_BOUND_RATIO};

/// `1.02 ± 0.05 [34] ok`, `-` without a ratio; not judged: `(not judged)`.
fn age_ratio_text(r: Option<&AgeRatio>) -> String {
    let Some(r) = r else { return "-".into() };
    let Some(x) = r.ratio else { return "-".into() };
    let se = r.ratio_se.map_or(String::new(), |s| format!(" ± {s:.2}"));
    let verdict = if r.judged {
        r.verdict.unwrap_or("-")
    } else {
        "not judged"
    };
    format!("{x:.2}{se} [{}] {verdict}", r.arcs)
}

/// The per-age table and its sentences, every one generated from the table's numbers.
pub fn age_md(rows: &[AgeRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| model | age k | samples | propagated: ratio ± se [arcs] | elevation-only: ratio ± se [arcs] |\n|---|---|---|---|---|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            r.model,
            r.age_class,
            r.propagated.samples,
            age_ratio_text(Some(&r.propagated)),
            age_ratio_text(r.elevation.as_ref())
        );
    }
    let _ = writeln!(s);
    let models: Vec<&str> = {
        let mut m: Vec<&str> = rows.iter().map(|r| r.model.as_str()).collect();
        m.dedup();
        m
    };
    for model in models {
        let of: Vec<&AgeRow> = rows.iter().filter(|r| r.model == model).collect();
        let mut parts = Vec::new();
        for (name, pick) in [
            (
                "propagated",
                (|r: &AgeRow| Some(r.propagated)) as fn(&AgeRow) -> Option<AgeRatio>,
            ),
            ("elevation-only", |r: &AgeRow| r.elevation),
        ] {
            let mut by: BTreeMap<&str, Vec<String>> = BTreeMap::new();
            let mut unjudged = Vec::new();
            for r in &of {
                let Some(a) = pick(r) else { continue };
                let Some(x) = a.ratio else { continue };
                if a.judged {
                    by.entry(a.verdict.unwrap_or("-"))
                        .or_default()
                        .push(format!("k = {} ({x:.2})", r.age_class));
                } else {
                    unjudged.push(format!("k = {}", r.age_class));
                }
            }
            let mut said = Vec::new();
            for (verdict, what) in [
                (
                    "ok",
                    format!("is within [{OVER_BOUND_RATIO:.2}, {UNDER_BOUND_RATIO:.2}]"),
                ),
                (
                    "under-bound",
                    format!("under-bounds (ratio > {UNDER_BOUND_RATIO:.2})"),
                ),
                (
                    "over-bound",
                    format!("over-bounds (ratio < {OVER_BOUND_RATIO:.2})"),
                ),
            ] {
                if let Some(list) = by.get(verdict) {
                    said.push(format!("{what} at {}", list.join(", ")));
                }
            }
            if !unjudged.is_empty() {
                said.push(format!("is not judged at {}", unjudged.join(", ")));
            }
            if !said.is_empty() {
                parts.push(format!("the {name} σ {}", said.join("; ")));
            }
        }
        if !parts.is_empty() {
            let _ = writeln!(s, "{model}: {}.\n", parts.join("; "));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn age(ratio: f64, arcs: u64, judged: bool) -> AgeRatio {
        AgeRatio {
            samples: 1000,
            arcs,
            ratio: Some(ratio),
            ratio_se: Some(0.05),
            judged,
            verdict: Some(smooth::Verdict::of(ratio).as_str()),
        }
    }

    #[test]
    fn issue_20_age_text_follows_the_verdicts_of_each_model() {
        let rows = vec![
            AgeRow {
                model: "G C1W+C2W iono-free".into(),
                age_class: "1".into(),
                propagated: age(1.02, 40, true),
                elevation: Some(age(3.10, 40, true)),
            },
            AgeRow {
                model: "G C1W+C2W iono-free".into(),
                age_class: ">10".into(),
                propagated: age(0.70, 40, true),
                elevation: Some(age(0.95, 12, false)),
            },
        ];
        let text = age_md(&rows);
        assert!(
            text.contains("the propagated σ is within [0.80, 1.15] at k = 1 (1.02); over-bounds (ratio < 0.80) at k = >10 (0.70)"),
            "{text}"
        );
        assert!(
            text.contains("the elevation-only σ under-bounds (ratio > 1.15) at k = 1 (3.10); is not judged at k = >10"),
            "{text}"
        );
        assert!(text.contains("| G C1W+C2W iono-free | 1 | 1000 | 1.02 ± 0.05 [40] ok | 3.10 ± 0.05 [40] under-bound |"), "{text}");
        assert!(text.contains("0.95 ± 0.05 [12] not judged"), "{text}");
        // The other way round: the propagated σ under-bounds, the elevation-only one is ok.
        let swapped: Vec<AgeRow> = rows
            .iter()
            .map(|r| AgeRow {
                propagated: r.elevation.expect("elevation"),
                elevation: Some(r.propagated),
                ..r.clone()
            })
            .collect();
        let text = age_md(&swapped);
        assert!(text.contains("the propagated σ under-bounds (ratio > 1.15) at k = 1 (3.10); is not judged at k = >10"), "{text}");
        assert!(
            text.contains("the elevation-only σ is within [0.80, 1.15] at k = 1 (1.02)"),
            "{text}"
        );
    }
}
