//! The filter report's tables and figures: per classifier the summary row,
//! the coherence tables, the calibration section with its reliability
//! diagram, the per-fold selection table and the TPR plot.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use terrain_eval::metrics::{
    Coherence, CoherenceParams, DEFAULT_RELIABILITY_BINS, ReliabilityDiagram,
};
use terrain_filter::bayes_filter::TransitionScheme;
use terrain_filter::model::ClassifierKind;

use super::{Fold, Row, SELECTED, Scores, scheme_name};
use crate::plots::{Axes, Series, line_chart, reliability_diagram};

/// The calibration of one classifier's folds: T, ECE before and after on
/// the inner out-of-fold and on the held-out posteriors, and the
/// reliability diagram of the pooled held-out posteriors.
pub(super) fn write_calibration(
    md: &mut String,
    dir: &Path,
    stem: &str,
    kind: ClassifierKind,
    labels: &[u32],
    folds: &[Fold],
    k: usize,
) -> Result<()> {
    let _ = writeln!(md, "### {kind}\n");
    let _ = writeln!(
        md,
        "| fold | T | ε | inner ECE before | inner ECE after | held-out ECE before | held-out ECE after | held-out mean confidence before → after | held-out accuracy |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let (mut raw, mut cal, mut truth) = (vec![], vec![], vec![]);
    for (fi, f) in folds.iter().enumerate() {
        let y: Vec<u32> = f.test.iter().map(|&w| labels[w]).collect();
        let before =
            ReliabilityDiagram::new(f.posteriors.as_slice(), k, &y, DEFAULT_RELIABILITY_BINS)?;
        let after =
            ReliabilityDiagram::new(f.calibrated.as_slice(), k, &y, DEFAULT_RELIABILITY_BINS)?;
        let Some(selection) = &f.selection else {
            continue;
        };
        let c = &selection.calibration;
        let _ = writeln!(
            md,
            "| {fi} | {:.3}{} | {:.0e} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3} → {:.3} | {:.3} |",
            c.fit.scaling.temperature,
            if c.fit.at_bound { " (bound)" } else { "" },
            c.fit.scaling.floor,
            c.ece_before,
            c.ece_after,
            before.ece(),
            after.ece(),
            before.mean_confidence(),
            after.mean_confidence(),
            before.accuracy()
        );
        raw.extend_from_slice(f.posteriors.as_slice());
        cal.extend_from_slice(f.calibrated.as_slice());
        truth.extend(y);
    }
    let before = ReliabilityDiagram::new(&raw, k, &truth, DEFAULT_RELIABILITY_BINS)?;
    let after = ReliabilityDiagram::new(&cal, k, &truth, DEFAULT_RELIABILITY_BINS)?;
    let _ = writeln!(
        md,
        "| all | — | — | — | — | {:.4} | {:.4} | {:.3} → {:.3} | {:.3} |\n",
        before.ece(),
        after.ece(),
        before.mean_confidence(),
        after.mean_confidence(),
        before.accuracy()
    );
    let points = |r: &ReliabilityDiagram| -> Vec<(f64, f64)> {
        r.bins
            .iter()
            .filter(|b| b.count > 0)
            .map(|b| (b.confidence, b.accuracy))
            .collect()
    };
    let file = format!("{stem}_{kind}_reliability.svg");
    reliability_diagram(
        &dir.join(&file),
        &format!("{kind}: held-out posteriors, all folds"),
        &[
            Series {
                label: format!("raw (ECE {:.3})", before.ece()),
                points: points(&before),
                colour: None,
            },
            Series {
                label: format!("calibrated (ECE {:.3})", after.ece()),
                points: points(&after),
                colour: None,
            },
        ],
    )?;
    let _ = writeln!(md, "![Reliability diagram, {kind}]({file})\n");
    Ok(())
}

/// The out-of-fold selection per fold: what it chose, what it expected on
/// the training runs, and what the choice did on the held-out natural paths.
pub(super) fn write_selection_table(
    md: &mut String,
    kind: ClassifierKind,
    row: &Row,
    folds: &[Fold],
) {
    let _ = writeln!(
        md,
        "The out-of-fold selection per fold ({kind}): its choice, its estimate on the natural paths of the training runs' calibrated out-of-fold posteriors (criterion and TPR, chosen vs single observation), and the choice on this setting's held-out paths.\n"
    );
    let _ = writeln!(
        md,
        "| fold | T | chosen | MSPRT T | rule | est. criterion gain | est. TPR single → chosen | est. segments ÷ true single → chosen | held-out TPR single | held-out TPR selected | Δ | held-out segments ÷ true single → selected | held-out median delay |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut losers = vec![];
    for (fi, (f, (single, selected))) in folds.iter().zip(&row.per_fold).enumerate() {
        let Some(selection) = &f.selection else {
            continue;
        };
        let c = &selection.choice;
        let est = c.coherence;
        let ratio = |s: &Scores| {
            s.coherence.as_ref().map_or("—".to_string(), |c| {
                format!(
                    "{:.2}",
                    c.pred_segments() as f64 / c.true_segments().max(1) as f64
                )
            })
        };
        let median = selected.coherence.as_ref().map_or("—".to_string(), |c| {
            let q = c.delay_quantiles();
            delay(q.median_windows, q.median_seconds)
        });
        let gain = selected.mean() - single.mean();
        if selected.tpr.is_empty() {
            continue;
        }
        if gain < 0.0 {
            losers.push(format!("fold {fi} ({gain:+.3})"));
        }
        let _ = writeln!(
            md,
            "| {fi} | {:.2} | {} | {:.2} | {} | {:+.4} | {} | {} | {:.3} | {:.3} | {gain:+.3} | {} → {} | {median} |",
            selection.calibration.fit.scaling.temperature,
            scheme_label(c.scheme),
            c.threshold,
            est.map_or("—".to_string(), |e| if e.eligible {
                format!("{:?}", e.verdict)
            } else {
                format!("{:?}, none eligible", e.verdict)
            }),
            c.score - c.single_observation_score,
            est.map_or("—".to_string(), |e| format!(
                "{:.3} → {:.3}",
                e.single_tpr, e.tpr
            )),
            est.map_or("—".to_string(), |e| format!(
                "{:.2} → {:.2}",
                e.single_segments_per_true, e.segments_per_true
            )),
            single.mean(),
            selected.mean(),
            ratio(single),
            ratio(selected),
        );
    }
    let _ = writeln!(
        md,
        "\nNo selected filter below its own single observation on these held-out paths: **{}**.\n",
        if losers.is_empty() {
            "holds".to_string()
        } else {
            format!("does not hold ({})", losers.join(", "))
        }
    );
}

/// A scheme with its parameter (`dwell D=70`).
pub(super) fn scheme_label(s: TransitionScheme) -> String {
    match s {
        TransitionScheme::ExpectedDwell(d) => format!("dwell D={d}"),
        s => scheme_name(s),
    }
}

/// "2 (2.0 s)", or "cens." for a censored quantile.
pub(super) fn delay(w: Option<usize>, s: Option<f64>) -> String {
    match (w, s) {
        (Some(w), Some(s)) => format!("{w} ({s:.1} s)"),
        _ => "cens.".into(),
    }
}

pub(super) fn per_path(c: &Coherence, n: usize) -> f64 {
    n as f64 / c.sequences.max(1) as f64
}

pub(super) fn write_summary_row(
    md: &mut String,
    kind: ClassifierKind,
    row: &Row,
    schemes: &[String],
) {
    let Some(sc) = &row.single.coherence else {
        return;
    };
    // The best by held-out TPR among the fixed protocols' rows (an oracle's
    // pick, for reference), not the selection's own row.
    let best = (0..schemes.len().min(SELECTED))
        .max_by(|&a, &b| row.filtered[a].mean().total_cmp(&row.filtered[b].mean()))
        .unwrap_or(0);
    let ai = schemes.iter().position(|s| s == "adaptive").unwrap_or(0);
    let cell = |i: usize| -> String {
        let f = &row.filtered[i];
        let Some(c) = &f.coherence else {
            return "— | — | — | —".into();
        };
        let q = c.delay_quantiles();
        format!(
            "{:.3} | {:+.3} | {:.1} | {}",
            f.mean(),
            f.mean() - row.single.mean(),
            per_path(c, c.pred_segments()),
            delay(q.median_windows, q.median_seconds)
        )
    };
    let _ = writeln!(
        md,
        "| {kind} | {:.3} | {:.1} | {:.1} | {} | {} | {} | {} |",
        row.single.mean(),
        per_path(sc, sc.pred_segments()),
        per_path(sc, sc.true_segments()),
        cell(SELECTED),
        schemes[best],
        cell(best),
        cell(ai)
    );
}

/// The table of one natural-style setting: TPR and coherence of the single
/// observation and of each scheme, and the plain verdicts.
pub(super) fn write_coherence_table(
    md: &mut String,
    row: &Row,
    schemes: &[String],
    p: CoherenceParams,
) {
    let _ = writeln!(
        md,
        "| estimate | TPR (sd over paths) | Δ TPR | paths above single | segments / path | true segments / path | segments ÷ true | short wrong (N = {}) | median delay (H = {}) | p90 delay | censored changes |",
        p.short_segment, p.hold
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    let single_tpr = &row.single.tpr;
    let line = |name: &str, s: &Scores, is_single: bool| -> String {
        let Some(c) = &s.coherence else {
            return format!("| {name} | — | — | — | — | — | — | — | — | — | — |");
        };
        let q = c.delay_quantiles();
        let (gain, above) = if is_single {
            ("—".to_string(), "—".to_string())
        } else {
            let above = s.tpr.iter().zip(single_tpr).filter(|(f, o)| f > o).count();
            (
                format!("{:+.3}", s.mean() - row.single.mean()),
                format!("{above}/{}", s.tpr.len()),
            )
        };
        format!(
            "| {name} | {:.3} ({:.3}) | {gain} | {above} | {:.1} | {:.1} | {:.2}× | {:.1} % | {} | {} | {}/{} |",
            s.mean(),
            s.sd(),
            per_path(c, c.pred_segments()),
            per_path(c, c.true_segments()),
            c.pred_segments() as f64 / c.true_segments().max(1) as f64,
            100.0 * c.short_wrong_fraction(),
            delay(q.median_windows, q.median_seconds),
            delay(q.p90_windows, q.p90_seconds),
            q.censored,
            q.changes
        )
    };
    let _ = writeln!(md, "{}", line("single observation", &row.single, true));
    for (name, s) in schemes.iter().zip(&row.filtered) {
        let _ = writeln!(md, "{}", line(name, s, false));
    }
    let _ = writeln!(md, "\nOn {} paths:", row.paths);
    let losers: Vec<String> = schemes
        .iter()
        .zip(&row.filtered)
        .filter(|(_, s)| s.mean() < row.single.mean())
        .map(|(n, s)| format!("{n} ({:+.3})", s.mean() - row.single.mean()))
        .collect();
    let _ = writeln!(
        md,
        "- Schemes whose filtered TPR is below the single observation's: {}.",
        if losers.is_empty() {
            "none".to_string()
        } else {
            losers.join(", ")
        }
    );
    let meets = |pred: &dyn Fn(&Scores, &Coherence) -> bool| -> String {
        let v: Vec<&str> = schemes
            .iter()
            .zip(&row.filtered)
            .filter(|(_, s)| s.coherence.as_ref().is_some_and(|c| pred(s, c)))
            .map(|(n, _)| n.as_str())
            .collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    };
    let single = row.single.mean();
    let _ = writeln!(
        md,
        "- Issue #13 targets: filtered TPR ≥ single + 0.05: {}; segments ≤ 1.5 × true: {}; median delay ≤ 3 windows: {}.\n",
        meets(&|s, _| s.mean() >= single + 0.05),
        meets(&|_, c| c.pred_segments() as f64 <= 1.5 * c.true_segments() as f64),
        meets(&|_, c| c.delay_quantiles().median_windows.is_some_and(|d| d <= 3)),
    );
}

/// Artificial paths: segments ÷ true segments and median delay per patch
/// length and estimate.
pub(super) fn write_coherence_grid(md: &mut String, rows: &[Row], schemes: &[String]) {
    let _ = writeln!(
        md,
        "Coherence on these paths: estimate segments ÷ true segments, and the median delay in \
         windows (\"cens.\": more than half the changes never detected; a patch shorter than \
         the hold H is always censored).\n"
    );
    let _ = writeln!(md, "| patches | single | {} |", schemes.join(" | "));
    let _ = writeln!(md, "|---|---|{}", "---|".repeat(schemes.len()));
    let cell = |s: &Scores| -> String {
        let Some(c) = &s.coherence else {
            return "—".into();
        };
        let q = c.delay_quantiles();
        format!(
            "{:.2}× · {}",
            c.pred_segments() as f64 / c.true_segments().max(1) as f64,
            q.median_windows.map_or("cens.".into(), |d| d.to_string())
        )
    };
    for r in rows {
        let f: Vec<String> = r.filtered.iter().map(cell).collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            r.setting,
            cell(&r.single),
            f.join(" | ")
        );
    }
    let _ = writeln!(md);
}

pub(super) fn tpr_plot(
    dir: &Path,
    stem: &str,
    kind: ClassifierKind,
    rows: &[Row],
    schemes: &[String],
) -> Result<()> {
    let idx = |name: &str| schemes.iter().position(|s| s == name).unwrap_or(0);
    let x = |r: &Row| r.patch_len.unwrap_or(1) as f64;
    let mut series = vec![Series {
        label: "single observation".into(),
        points: rows
            .iter()
            .filter(|r| r.paths > 0)
            .map(|r| (x(r), r.single.mean()))
            .collect(),
        colour: None,
    }];
    for name in ["static", "w=8", "adaptive"] {
        series.push(Series {
            label: name.into(),
            points: rows
                .iter()
                .filter(|r| r.paths > 0)
                .map(|r| (x(r), r.filtered[idx(name)].mean()))
                .collect(),
            colour: None,
        });
    }
    let svg = dir.join(format!("{stem}_{kind}_tpr.svg"));
    line_chart(
        &svg,
        &format!("{kind}: TPR against travel distance"),
        &Axes {
            x_label: "patch length (windows ≈ s)",
            y_label: "average per-class TPR",
            y_range: (0.0, 1.0),
            log2_x: true,
            x_span: &[],
        },
        &series,
    )
}

pub(super) fn write_classifier_section(
    md: &mut String,
    kind: ClassifierKind,
    rows: &[Row],
    schemes: &[String],
    skipped: usize,
) {
    let _ = writeln!(md, "### {kind}\n");
    let _ = writeln!(
        md,
        "| patches | single | {} | mean adaptive |W| | paths |",
        schemes.join(" | ")
    );
    let _ = writeln!(md, "|---|---|{}---|---|", "---|".repeat(schemes.len()));
    for r in rows {
        if r.paths == 0 {
            let _ = writeln!(
                md,
                "| {} | — | {} | — | 0 |",
                r.setting,
                vec!["—"; schemes.len()].join(" | ")
            );
            continue;
        }
        let f: Vec<String> = r
            .filtered
            .iter()
            .map(|v| format!("{:.3}", v.mean()))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {:.3} | {} | {:.1} | {} |",
            r.setting,
            r.single.mean(),
            f.join(" | "),
            r.adaptive_window,
            r.paths
        );
    }
    if skipped > 0 {
        let _ = writeln!(
            md,
            "\n{skipped} (fold, rerun) paths were skipped because a fold's held-out runs could not supply a patch of that length for every class."
        );
    }
    let ai = schemes.iter().position(|s| s == "adaptive").unwrap_or(0);
    // Settings no fold could build a path for say nothing about the claims.
    let rows: Vec<&Row> = rows.iter().filter(|r| r.paths > 0).collect();
    let fixed: Vec<usize> = (0..schemes.len())
        .filter(|&i| schemes[i].starts_with("w="))
        .collect();
    let holds = |b: bool| if b { "holds" } else { "does not hold" };
    let from4: Vec<&&Row> = rows
        .iter()
        .filter(|r| r.patch_len.unwrap_or(0) >= 4)
        .collect();
    let c1 = from4
        .iter()
        .all(|r| r.filtered[ai].mean() > r.single.mean());
    let gaps: Vec<f64> = rows
        .iter()
        .map(|r| {
            fixed
                .iter()
                .map(|&i| r.filtered[i].mean())
                .fold(f64::NEG_INFINITY, f64::max)
                - r.filtered[ai].mean()
        })
        .collect();
    let max_gap = gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let c3 = rows
        .windows(2)
        .all(|w| w[1].filtered[ai].mean() >= w[0].filtered[ai].mean() - 1e-9);
    let c4 = rows
        .windows(2)
        .all(|w| w[1].adaptive_window >= w[0].adaptive_window);
    let _ = writeln!(
        md,
        "\nClaims of chapter 4 on these data ({kind}, adaptive scheme):\n"
    );
    let _ = writeln!(
        md,
        "- Filtered above single observation from 4-window patches on: **{}** (gains: {}).",
        holds(c1),
        from4
            .iter()
            .map(|r| format!(
                "{}: {:+.3}",
                r.setting,
                r.filtered[ai].mean() - r.single.mean()
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md,
        "- Adaptive window within about 1 point of the best fixed w: **{}** (best fixed minus adaptive, per distance: {}; worst {:+.3}).",
        holds(max_gap <= 0.01),
        rows.iter()
            .zip(&gaps)
            .map(|(r, g)| format!("{}: {g:+.3}", r.setting))
            .collect::<Vec<_>>()
            .join(", "),
        max_gap
    );
    let _ = writeln!(
        md,
        "- TPR rising with distance: **{}** ({}).",
        holds(c3),
        rows.iter()
            .map(|r| format!("{:.3}", r.filtered[ai].mean()))
            .collect::<Vec<_>>()
            .join(" → ")
    );
    let _ = writeln!(
        md,
        "- Adaptive window growing with distance: **{}** ({}).\n",
        holds(c4),
        rows.iter()
            .map(|r| format!("{:.1}", r.adaptive_window))
            .collect::<Vec<_>>()
            .join(" → ")
    );
}
