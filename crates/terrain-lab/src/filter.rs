//! `terrain-lab filter`: the dissertation's Tables 4.3, 4.4 and
//! 5.5 on BorealTC with runs held out — single-observation vs filtered TPR per
//! travel distance (patches of 2..32 windows) and per scheme (static, w =
//! 2..32, adaptive), and the mean adaptive window size per distance, per
//! classifier; with SVG plots and a plain statement of whether each claim of
//! chapter 4 holds.
//!
//! Protocol, per classifier: grouped k-fold by run. In each fold the training
//! runs go through training's own filter selection
//! ([`choose_filter`]: split 2/3 : 1/3 per class by runs (§3.4), the
//! classifier fitted on the 2/3 gives posteriors on the 1/3, on which every
//! scheme's MSPRT threshold is chosen); the classifier fitted on all training
//! runs then gives the posteriors of the held-out runs, and the evaluation
//! paths are built from those held-out runs only, each filtered by the
//! engine's [`FilterStage`]. Nothing of a held-out run is seen in training or
//! threshold choice.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use terrain_cli::Progress;
use terrain_cli::choices::{ClassifierItem, classifiers_of};
use terrain_dsp::FeatureConfig;
use terrain_dsp::log_space::argmax;
use terrain_eval::dataset::{Dataset, extract_windows, open};
use terrain_eval::metrics::average_tpr;
use terrain_eval::paths::{
    ArtificialPathParams, Construction, Dwell, GOLDEN_GAMMA, MixedTimeline, NaturalPathParams,
    Path as EvalPath, VarPathParams, WindowPool, artificial_path, natural_path, reruns, var_path,
};
use terrain_filter::FilterStage;
use terrain_filter::bayes_filter::{
    BayesFilterParams, DEFAULT_SUM_TOLERANCE, Posteriors, TransitionScheme,
};
use terrain_filter::model::ClassifierKind;
use terrain_filter::model_selection::grouped_k_fold;
use terrain_filter::training::choose_filter;

use crate::classifiers::labelled_rows;
use crate::clustering::PathArgs;
use crate::plots::{Axes, Series, class_timeline, line_chart};
use crate::report::{check_report, create_parent, report_head, write_report};

/// Arguments of `terrain-lab filter`.
#[derive(Debug, Args)]
pub struct FilterArgs {
    /// Input, reruns, seed, features and report.
    #[command(flatten)]
    pub common: PathArgs,
    /// Classifiers, comma-separated, or `all` for every kind.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "svm")]
    pub classifier: Vec<ClassifierItem>,
    /// Which evaluation paths.
    #[arg(long, value_enum, default_value_t = Paths::Artificial)]
    pub paths: Paths,
    /// Folds of the leave-runs-out evaluation.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
}

/// The travel distances of Tables 4.3/4.4, as patch lengths in windows.
pub const PATCH_LENS: [usize; 5] = [2, 4, 8, 16, 32];

/// Which evaluation paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Paths {
    /// Constant patch lengths 2..32.
    Artificial,
    /// Patch lengths cycling 2, 4, 8, 16, 32.
    Var,
    /// Held-out runs joined end to end, cut to the MIXED timeline's dwell times
    /// when the input folder has it.
    Natural,
}

struct Fold {
    test: Vec<usize>,
    /// Held-out posteriors, row `j` for window `test[j]`, checked once.
    posteriors: Posteriors,
    /// Each scheme of `TransitionScheme::CANDIDATES` at its best threshold.
    filters: Vec<BayesFilterParams>,
}

/// Mean results of one path setting for one classifier.
#[derive(Debug, Clone)]
pub struct Row {
    /// Label of the setting (`8`, `var`, `natural`).
    pub setting: String,
    /// Patch length for artificial paths.
    pub patch_len: Option<usize>,
    /// Single-observation TPR.
    pub single: f64,
    /// Filtered TPR per scheme, in `TransitionScheme::CANDIDATES` order.
    pub filtered: Vec<f64>,
    /// Mean adaptive window size.
    pub adaptive_window: f64,
    /// Paths evaluated.
    pub paths: usize,
}

fn scheme_name(s: TransitionScheme) -> String {
    match s {
        TransitionScheme::Static => "static".into(),
        TransitionScheme::ConstantWindow(w) => format!("w={w}"),
        TransitionScheme::AdaptiveWindow => "adaptive".into(),
    }
}

fn folds_for(
    data: &Dataset,
    config: &FeatureConfig,
    kind: ClassifierKind,
    n_folds: usize,
    seed: u64,
) -> Result<(Vec<u32>, Vec<u32>, Vec<Fold>)> {
    let set = extract_windows(data, config)?;
    let labels = set.labels()?;
    let k = set.class_names.len();
    let rows = labelled_rows(&set, &labels);
    let params = kind.default_params();
    let mut out = vec![];
    for f in grouped_k_fold(&set.run, &labels, &set.run, n_folds, seed)? {
        let choice = choose_filter(&rows, &set.run, &f.train, &params, seed)?;
        let filters = TransitionScheme::CANDIDATES
            .iter()
            .map(|&s| choice.params_for(s))
            .collect();
        let (z, m) = rows.fit(&f.train, &params, seed)?;
        let posteriors = Posteriors::new(rows.predict(&f.test, &z, &m)?, k, DEFAULT_SUM_TOLERANCE)?;
        out.push(Fold {
            test: f.test,
            posteriors,
            filters,
        });
    }
    Ok((labels, set.run.clone(), out))
}

struct PathResult {
    single: f64,
    filtered: Vec<f64>,
    adaptive_window: f64,
    classes: Option<(Vec<u32>, Vec<u32>, Vec<u32>)>,
}

fn run_path(
    path: &EvalPath,
    fold: &Fold,
    pos: &[usize],
    k: usize,
    keep: bool,
) -> Result<PathResult> {
    let truth = path.labels();
    // Rows of the fold's posterior matrix, in path order.
    let rows: Vec<usize> = path.windows().iter().map(|&w| pos[w]).collect();
    let single: Vec<u32> = rows
        .iter()
        .map(|&j| argmax(&fold.posteriors.as_slice()[j * k..(j + 1) * k]) as u32)
        .collect();
    let mut filtered = vec![];
    let mut adaptive_window = 0.0;
    let mut adaptive_classes = vec![];
    for params in &fold.filters {
        let mut stage = FilterStage::new(*params)?;
        let mut classes = Vec::with_capacity(path.len());
        let mut wsum = 0usize;
        stage.run_path(&fold.posteriors, &rows, |step| {
            classes.push(step.filtered_class as u32);
            wsum += step.window_size;
        })?;
        filtered.push(average_tpr(truth, &classes)?);
        if params.scheme == TransitionScheme::AdaptiveWindow {
            adaptive_window = wsum as f64 / path.len().max(1) as f64;
            adaptive_classes = classes;
        }
    }
    Ok(PathResult {
        single: average_tpr(truth, &single)?,
        filtered,
        adaptive_window,
        classes: keep.then(|| (truth.to_vec(), single, adaptive_classes)),
    })
}

/// Runs the experiment and writes its report with the plots beside it.
pub fn run(a: &FilterArgs) -> Result<()> {
    check_report(&a.common.report, a.common.force, &a.common.input)?;
    let kinds = classifiers_of(&a.classifier)?;
    let config = a.common.feature.config()?;
    let data = open(std::slice::from_ref(&a.common.input))?;
    create_parent(&a.common.report)?;
    let md = experiment(
        &data,
        &a.common.input,
        &config,
        &kinds,
        a.paths,
        a.common.reruns,
        a.folds,
        a.common.seed,
        &a.common.report,
    )?;
    write_report(&a.common.report, &md, a.common.force, &a.common.input)
}

/// Runs the experiment for each classifier, writes the plots beside
/// `report` and returns the report.
#[allow(clippy::too_many_arguments)]
fn experiment(
    data: &Dataset,
    input: &Path,
    config: &FeatureConfig,
    kinds: &[ClassifierKind],
    paths: Paths,
    n_reruns: usize,
    n_folds: usize,
    seed: u64,
    report: &Path,
) -> Result<String> {
    let k = data.class_names.len();
    let dir = report.parent().unwrap_or(Path::new("."));
    let stem = report
        .file_stem()
        .map_or("filter".into(), |s| s.to_string_lossy().into_owned());
    let settings: Vec<(String, Option<usize>)> = match paths {
        Paths::Artificial => PATCH_LENS
            .iter()
            .map(|&d| (d.to_string(), Some(d)))
            .collect(),
        Paths::Var => vec![("var".into(), None)],
        Paths::Natural => vec![("natural".into(), None)],
    };
    let dwell = match MixedTimeline::read_borealtc(input) {
        Ok(t) => t.dwell(1.0).unwrap_or(Dwell::WholeRuns),
        Err(_) => Dwell::WholeRuns,
    };
    let schemes: Vec<String> = TransitionScheme::CANDIDATES
        .iter()
        .map(|s| scheme_name(*s))
        .collect();
    let mut md = report_head("Temporally coherent filtering on BorealTC, runs held out");
    let _ = writeln!(
        md,
        "Features: {} of channels {}. Protocol: {n_folds}-fold grouped CV by run (seed {seed}); \
         per fold, the training runs are split 2/3 : 1/3 per class by runs, the classifier \
         fitted on 2/3 gives the posteriors on which each scheme's MSPRT threshold is chosen \
         (grid 0.51..0.96, estimation paths with patches 2..32), and the classifier fitted on \
         all training runs classifies the held-out runs. Evaluation paths are built from the \
         held-out runs only; {n_reruns} random reruns per setting and fold; TPR is the average \
         per-class TPR of a path, averaged over paths. Classifiers use their default \
         hyper-parameters. Caveat (data README): BorealTC runs are single-terrain, so every \
         transition in these paths is an artificial join of two runs.\n",
        config.features,
        config.channel_list()
    );
    let bar = Progress::bar((kinds.len() * settings.len()) as u64, "filter experiment");
    let mut done = 0;
    for &kind in kinds {
        let (labels, runs, folds) = folds_for(data, config, kind, n_folds, seed)
            .with_context(|| format!("{kind}: fitting the folds"))?;
        let mut rows = vec![];
        let mut example: Option<(Vec<u32>, Vec<u32>, Vec<u32>)> = None;
        let mut skipped = 0usize;
        for (setting, patch_len) in &settings {
            let results = reruns(n_reruns, seed, |r, rseed| -> Vec<Result<PathResult>> {
                folds
                    .iter()
                    .enumerate()
                    .filter_map(|(fi, fold)| {
                        let pool = WindowPool::new(&labels, &runs, &fold.test).ok()?;
                        let pseed = rseed ^ (fi as u64).wrapping_mul(GOLDEN_GAMMA);
                        let path = match (paths, patch_len) {
                            (Paths::Artificial, Some(d)) => artificial_path(
                                &pool,
                                &ArtificialPathParams {
                                    patch_len: *d,
                                    construction: Construction::Rounds,
                                    seed: pseed,
                                },
                            ),
                            (Paths::Var, _) => var_path(
                                &pool,
                                &VarPathParams {
                                    seed: pseed,
                                    ..VarPathParams::default()
                                },
                            ),
                            _ => natural_path(
                                &pool,
                                &NaturalPathParams {
                                    dwell: dwell.clone(),
                                    seed: pseed,
                                },
                            ),
                        };
                        // A fold whose held-out runs cannot supply a patch of
                        // this length for every class is skipped and counted.
                        let path = path.ok()?;
                        let mut pos = vec![usize::MAX; labels.len()];
                        for (j, &w) in fold.test.iter().enumerate() {
                            pos[w] = j;
                        }
                        Some(run_path(&path, fold, &pos, k, r == 0 && fi == 0))
                    })
                    .collect()
            });
            let mut n = 0usize;
            let mut single = 0.0;
            let mut filtered = vec![0.0; schemes.len()];
            let mut window = 0.0;
            for r in results.into_iter().flatten() {
                let r = r?;
                n += 1;
                single += r.single;
                window += r.adaptive_window;
                for (a, b) in filtered.iter_mut().zip(&r.filtered) {
                    *a += b;
                }
                // The example path plotted: δ = 8 for artificial paths; var
                // and natural paths have one setting (no patch length).
                if example.is_none() && matches!(patch_len, Some(8) | None) {
                    example = r.classes;
                }
            }
            skipped += n_reruns * folds.len() - n;
            let nn = n.max(1) as f64;
            rows.push(Row {
                setting: setting.clone(),
                patch_len: *patch_len,
                single: single / nn,
                filtered: filtered.iter().map(|v| v / nn).collect(),
                adaptive_window: window / nn,
                paths: n,
            });
            done += 1;
            bar.set(done);
        }
        write_classifier_section(&mut md, kind, &rows, &schemes, skipped, paths);
        if paths == Paths::Artificial {
            let idx = |name: &str| schemes.iter().position(|s| s == name).unwrap_or(0);
            let series = vec![
                Series {
                    label: "single observation".into(),
                    points: rows
                        .iter()
                        .map(|r| (r.patch_len.unwrap_or(1) as f64, r.single))
                        .collect(),
                    colour: None,
                },
                Series {
                    label: "static".into(),
                    points: rows
                        .iter()
                        .map(|r| (r.patch_len.unwrap_or(1) as f64, r.filtered[idx("static")]))
                        .collect(),
                    colour: None,
                },
                Series {
                    label: "w=8".into(),
                    points: rows
                        .iter()
                        .map(|r| (r.patch_len.unwrap_or(1) as f64, r.filtered[idx("w=8")]))
                        .collect(),
                    colour: None,
                },
                Series {
                    label: "adaptive".into(),
                    points: rows
                        .iter()
                        .map(|r| (r.patch_len.unwrap_or(1) as f64, r.filtered[idx("adaptive")]))
                        .collect(),
                    colour: None,
                },
            ];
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
            )?;
            let _ = writeln!(
                md,
                "![TPR against distance, {kind}]({stem}_{kind}_tpr.svg)\n"
            );
        }
        if let Some((truth, single, filtered)) = &example {
            let svg = dir.join(format!("{stem}_{kind}_path.svg"));
            class_timeline(
                &svg,
                &format!(
                    "{kind}: one held-out path ({})",
                    settings
                        .iter()
                        .find(|s| s.1 == Some(8))
                        .map_or(settings[0].0.clone(), |s| s.0.clone())
                ),
                &data.class_names,
                &[
                    ("true", truth),
                    ("single observation", single),
                    ("filtered (adaptive)", filtered),
                ],
            )?;
            let _ = writeln!(md, "![A filtered path, {kind}]({stem}_{kind}_path.svg)\n");
        }
    }
    bar.finish();
    Ok(md)
}

fn write_classifier_section(
    md: &mut String,
    kind: ClassifierKind,
    rows: &[Row],
    schemes: &[String],
    skipped: usize,
    paths: Paths,
) {
    let _ = writeln!(md, "## {kind}\n");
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
        let f: Vec<String> = r.filtered.iter().map(|v| format!("{v:.3}")).collect();
        let _ = writeln!(
            md,
            "| {} | {:.3} | {} | {:.1} | {} |",
            r.setting,
            r.single,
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
    if paths != Paths::Artificial {
        let _ = writeln!(md);
        return;
    }
    let ai = schemes.iter().position(|s| s == "adaptive").unwrap_or(0);
    // Settings no fold could build a path for say nothing about the claims.
    let rows: Vec<Row> = rows.iter().filter(|r| r.paths > 0).cloned().collect();
    let rows = rows.as_slice();
    let fixed: Vec<usize> = (0..schemes.len())
        .filter(|&i| schemes[i].starts_with("w="))
        .collect();
    let holds = |b: bool| if b { "holds" } else { "does not hold" };
    let from4: Vec<&Row> = rows
        .iter()
        .filter(|r| r.patch_len.unwrap_or(0) >= 4)
        .collect();
    let c1 = from4.iter().all(|r| r.filtered[ai] > r.single);
    let gaps: Vec<f64> = rows
        .iter()
        .map(|r| {
            fixed
                .iter()
                .map(|&i| r.filtered[i])
                .fold(f64::NEG_INFINITY, f64::max)
                - r.filtered[ai]
        })
        .collect();
    let max_gap = gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let c3 = rows
        .windows(2)
        .all(|w| w[1].filtered[ai] >= w[0].filtered[ai] - 1e-9);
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
            .map(|r| format!("{}: {:+.3}", r.setting, r.filtered[ai] - r.single))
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
            .map(|r| format!("{:.3}", r.filtered[ai]))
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
