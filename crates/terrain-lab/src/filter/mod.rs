//! `terrain-lab filter`: temporally coherent filtering on BorealTC with runs
//! held out. First, as the primary evaluation, **natural paths** (ALGORITHMS.md
//! §1.2): the held-out runs of a fold joined end to end in a random order at
//! their real lengths, many reruns, each filtered by every scheme; reported
//! are the filtered and single-observation TPR and the coherence measures of
//! [`Coherence`] (segments against the true ones, short wrong windows,
//! detection delay). Then the dissertation's Tables 4.3, 4.4 and 5.5 as a
//! reproduction: single-observation vs filtered TPR per travel distance
//! (artificial patches of 2..32 windows) and per scheme (static, w = 2..32,
//! adaptive), the mean adaptive window size per distance, and a plain
//! statement of whether each claim of chapter 4 holds; with SVG plots.
//!
//! Protocol, per classifier: grouped k-fold by run. In each fold the training
//! runs go through training's own calibration and filter selection
//! ([`out_of_fold_filter`], issue #13: grouped CV by run inside the training
//! runs gives out-of-fold posteriors of all of them, a temperature is fitted
//! on those, and scheme and threshold are chosen on natural paths of the
//! calibrated posteriors by TPR and segments); the dissertation's selection
//! ([`choose_filter`]: split 2/3 : 1/3 per class by runs (§3.4), the
//! classifier fitted on the 2/3 gives posteriors on the 1/3, on which every
//! scheme's MSPRT threshold is chosen) runs beside it for the uncalibrated
//! rows and the reproduction. The classifier fitted on all training runs
//! then gives the posteriors of the held-out runs (and, through the fold's
//! temperature, their calibrated posteriors), and the evaluation paths are
//! built from those held-out runs only, each filtered by the engine's
//! [`FilterStage`]. Nothing of a held-out run is seen in training,
//! calibration or threshold choice.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use terrain_cli::Progress;
use terrain_cli::choices::{ClassifierItem, classifiers_of};
use terrain_dsp::FeatureConfig;
use terrain_dsp::ZScoreParams;
use terrain_dsp::log_space::argmax;
use terrain_eval::dataset::{Dataset, extract_windows, open};
use terrain_eval::metrics::{
    Coherence, CoherenceParams, DEFAULT_HOLD, DEFAULT_RELIABILITY_BINS, DEFAULT_SHORT_SEGMENT,
    average_tpr,
};
use terrain_eval::paths::{
    ArtificialPathParams, Construction, Dwell, GOLDEN_GAMMA, MixedTimeline, NaturalPathParams,
    Path as EvalPath, VarPathParams, WindowPool, artificial_path, natural_path, reruns, var_path,
};
use terrain_filter::FilterStage;
use terrain_filter::bayes_filter::{
    BayesFilterParams, DEFAULT_SUM_TOLERANCE, Posteriors, TransitionScheme,
};
use terrain_filter::calibration::TemperatureFitParams;
use terrain_filter::model::ClassifierKind;
use terrain_filter::model_selection::grouped_k_fold;
use terrain_filter::training::{
    OutOfFoldFilter, OutOfFoldSelection, choose_filter, out_of_fold_filter,
};

mod sklearn_line;
mod tables;

use self::sklearn_line::sklearn_line;
use self::tables::{
    tpr_plot, write_calibration, write_classifier_section, write_coherence_grid,
    write_coherence_table, write_selection_table, write_summary_row,
};
use crate::classifiers::labelled_rows;
use crate::clustering::PathArgs;
use crate::plots::class_timeline;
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
    /// Which evaluation paths, comma-separated, in report order.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "natural,artificial"
    )]
    pub paths: Vec<Paths>,
    /// Folds of the leave-runs-out evaluation.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Coherence: a wrong segment shorter than this many windows is flicker.
    #[arg(long, default_value_t = DEFAULT_SHORT_SEGMENT)]
    pub short_segment: usize,
    /// Coherence: windows the estimate must hold a new class to detect a change.
    #[arg(long, default_value_t = DEFAULT_HOLD)]
    pub hold: usize,
    /// Add the plain scikit-learn line on natural paths: held-out posteriors
    /// of `SVC(probability=True)` on the same features and folds
    /// (scripts/sklearn_posteriors.py), filtered by the adaptive and the
    /// expected-dwell scheme at the fixed threshold 0.6.
    #[arg(long)]
    pub sklearn: bool,
    /// The Python of `--sklearn`.
    #[arg(long, default_value = "python3")]
    pub python: String,
    /// w of the out-of-fold selection's criterion: TPR per unit of extra
    /// segments (as `terraind train --segment-weight`).
    #[arg(long, default_value_t = terrain_filter::bayes_filter::DEFAULT_SEGMENT_WEIGHT)]
    pub segment_weight: f64,
}

/// The travel distances of Tables 4.3/4.4, as patch lengths in windows.
pub const PATCH_LENS: [usize; 5] = [2, 4, 8, 16, 32];

/// Which evaluation paths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Paths {
    /// Held-out runs joined end to end in a random order, at their real
    /// lengths (the primary evaluation).
    Natural,
    /// Held-out runs cut to the dwell times of BorealTC's MIXED timeline.
    Mixed,
    /// Constant patch lengths 2..32 (Tables 4.3/4.4).
    Artificial,
    /// Patch lengths cycling 2, 4, 8, 16, 32.
    Var,
}

impl Paths {
    fn title(self) -> &'static str {
        match self {
            Paths::Natural => "Natural paths: held-out runs end to end",
            Paths::Mixed => "Held-out runs cut to the MIXED timeline's dwell times",
            Paths::Artificial => {
                "Artificial paths: the dissertation's Tables 4.3/4.4 (reproduction)"
            }
            Paths::Var => "Var paths: patches of 2, 4, 8, 16, 32 windows in turn",
        }
    }

    fn name(self) -> &'static str {
        match self {
            Paths::Natural => "natural",
            Paths::Mixed => "mixed",
            Paths::Artificial => "artificial",
            Paths::Var => "var",
        }
    }
}

struct Fold {
    test: Vec<usize>,
    /// Held-out posteriors, row `j` for window `test[j]`, checked once.
    posteriors: Posteriors,
    /// The same, calibrated by the fold's temperature.
    calibrated: Posteriors,
    /// The filters, with whether they run on the calibrated posteriors: each
    /// scheme of `TransitionScheme::CANDIDATES` at its best threshold of
    /// the dissertation's selection, then the expected-dwell scheme (see
    /// [`dwell_filter`]), on the raw posteriors ([`N_RAW`]); then the same
    /// schemes at their best thresholds of the out-of-fold selection, on the
    /// calibrated posteriors; then the out-of-fold selection's choice.
    filters: Vec<(BayesFilterParams, bool)>,
    /// D of the expected-dwell scheme, windows.
    dwell: usize,
    /// The out-of-fold calibration and selection of the fold (none for the
    /// scikit-learn line's folds).
    selection: Option<OutOfFoldFilter>,
}

/// Filters on the raw posteriors: the 7 candidates and the dwell scheme.
const N_RAW: usize = 8;

/// Index of the selected filter in [`Fold::filters`].
const SELECTED: usize = 2 * N_RAW;

/// The expected-dwell scheme of a fold (issue #13 item 5, beyond the
/// dissertation's candidates, so not in training's selection): D is the mean
/// length in windows of the fold's training runs (BorealTC runs are
/// single-terrain, so a run is a dwell), at least 2; the MSPRT threshold is
/// the one the selection chose for the adaptive scheme on the same training
/// runs. Nothing of the held-out runs goes into either.
fn dwell_filter(
    adaptive: BayesFilterParams,
    runs: &[u32],
    train: &[usize],
) -> (BayesFilterParams, usize) {
    let mut ids: Vec<u32> = train.iter().map(|&i| runs[i]).collect();
    ids.sort_unstable();
    ids.dedup();
    let d = ((train.len() as f64 / ids.len().max(1) as f64).round() as usize).max(2);
    (adaptive.with_scheme(TransitionScheme::ExpectedDwell(d)), d)
}

/// One estimate (single observation or a scheme) over the paths of a setting.
#[derive(Debug, Clone)]
struct Scores {
    /// TPR per path.
    tpr: Vec<f64>,
    /// Coherence measures, pooled over the paths.
    coherence: Option<Coherence>,
}

impl Scores {
    fn new() -> Self {
        Scores {
            tpr: vec![],
            coherence: None,
        }
    }

    fn add(&mut self, e: &Estimate) {
        self.tpr.push(e.tpr);
        match &mut self.coherence {
            Some(c) => c.merge(&e.coherence),
            None => self.coherence = Some(e.coherence.clone()),
        }
    }

    fn mean(&self) -> f64 {
        self.tpr.iter().sum::<f64>() / self.tpr.len().max(1) as f64
    }

    fn sd(&self) -> f64 {
        let m = self.mean();
        let n = self.tpr.len();
        if n < 2 {
            return 0.0;
        }
        (self.tpr.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    }
}

/// Results of one path setting for one classifier.
#[derive(Debug, Clone)]
struct Row {
    /// Label of the setting (`8`, `var`, `natural`).
    setting: String,
    /// Patch length for artificial paths.
    patch_len: Option<usize>,
    /// Single observation.
    single: Scores,
    /// Per filter, in [`Fold::filters`] order.
    filtered: Vec<Scores>,
    /// Per fold: the single observation and the selected filter.
    per_fold: Vec<(Scores, Scores)>,
    /// Mean adaptive window size.
    adaptive_window: f64,
    /// Paths evaluated.
    paths: usize,
}

fn scheme_name(s: TransitionScheme) -> String {
    match s {
        TransitionScheme::Static => "static".into(),
        TransitionScheme::ConstantWindow(w) => format!("w={w}"),
        TransitionScheme::AdaptiveWindow => "adaptive".into(),
        TransitionScheme::ExpectedDwell(_) => "dwell".into(),
    }
}

fn folds_for(
    data: &Dataset,
    config: &FeatureConfig,
    kind: ClassifierKind,
    eval: &Evaluation,
) -> Result<(Vec<u32>, Vec<u32>, Vec<Fold>)> {
    let (n_folds, seed) = (eval.n_folds, eval.seed);
    let set = extract_windows(data, config)?;
    let labels = set.labels()?;
    let k = set.class_names.len();
    let rows = labelled_rows(&set, &labels);
    let params = kind.default_params();
    let mut out = vec![];
    for f in grouped_k_fold(&set.run, &labels, &set.run, n_folds, seed)? {
        let choice = choose_filter(&rows, &set.run, &f.train, &params, seed)?;
        let mut filters: Vec<(BayesFilterParams, bool)> = TransitionScheme::CANDIDATES
            .iter()
            .map(|&s| (choice.params_for(s), false))
            .collect();
        let (dwell_params, dwell) = dwell_filter(
            choice.params_for(TransitionScheme::AdaptiveWindow),
            &set.run,
            &f.train,
        );
        filters.push((dwell_params, false));
        // Issue #13: the same folds (n_folds, by run) inside the training runs.
        let selection = out_of_fold_filter(
            &rows,
            &set.run,
            &f.train,
            &params,
            &ZScoreParams::CLASSIFICATION,
            n_folds,
            &TemperatureFitParams::default(),
            &OutOfFoldSelection {
                seed,
                weights: terrain_filter::bayes_filter::CoherenceWeights {
                    segment_weight: eval.segment_weight,
                    ..Default::default()
                },
                ..OutOfFoldSelection::default()
            },
        )?;
        let oof = &selection.choice;
        let oof_dwell = oof
            .grid
            .iter()
            .find_map(|c| match c.scheme {
                TransitionScheme::ExpectedDwell(d) => Some(d),
                _ => None,
            })
            .unwrap_or(dwell);
        for &s in TransitionScheme::CANDIDATES
            .iter()
            .chain([TransitionScheme::ExpectedDwell(oof_dwell)].iter())
        {
            filters.push((oof.params_for(s), true));
        }
        filters.push((oof.params(), true));
        let (z, m) = rows.fit(&f.train, &params, seed)?;
        let raw = rows.predict(&f.test, &z, &m)?;
        let temperature = selection.calibration.fit.scaling;
        let calibrated =
            Posteriors::new(temperature.apply_rows(&raw, k)?, k, DEFAULT_SUM_TOLERANCE)?;
        let posteriors = Posteriors::new(raw, k, DEFAULT_SUM_TOLERANCE)?;
        out.push(Fold {
            test: f.test,
            posteriors,
            calibrated,
            filters,
            dwell,
            selection: Some(selection),
        });
    }
    Ok((labels, set.run.clone(), out))
}

/// One estimate of one path.
struct Estimate {
    tpr: f64,
    coherence: Coherence,
}

/// The classes of an example path: truth, single observation, adaptive.
type Example = (Vec<u32>, Vec<u32>, Vec<u32>);

struct PathResult {
    single: Estimate,
    filtered: Vec<Estimate>,
    adaptive_window: f64,
    classes: Option<Example>,
}

/// Filters `path` with every scheme of `fold`; the window times of the
/// coherence measures are the positions × `hop_s` (a joined path has no
/// common clock).
/// `example` is the filter whose classes the example path keeps.
fn run_path(
    path: &EvalPath,
    fold: &Fold,
    pos: &[usize],
    k: usize,
    eval: &Evaluation,
    keep: bool,
    example: usize,
) -> Result<PathResult> {
    let truth = path.labels();
    let times: Vec<f64> = (0..path.len()).map(|i| i as f64 * eval.hop_s).collect();
    let estimate = |classes: &[u32]| -> Result<Estimate> {
        Ok(Estimate {
            tpr: average_tpr(truth, classes)?,
            coherence: Coherence::new(truth, classes, &times, &eval.coherence)?,
        })
    };
    // Rows of the fold's posterior matrix, in path order.
    let rows: Vec<usize> = path.windows().iter().map(|&w| pos[w]).collect();
    let single: Vec<u32> = rows
        .iter()
        .map(|&j| argmax(&fold.posteriors.as_slice()[j * k..(j + 1) * k]) as u32)
        .collect();
    let mut filtered = vec![];
    let mut adaptive_window = 0.0;
    let mut example_classes = vec![];
    for (i, (params, calibrated)) in fold.filters.iter().enumerate() {
        let mut stage = FilterStage::new(*params)?;
        let mut classes = Vec::with_capacity(path.len());
        let mut wsum = 0usize;
        let posteriors = if *calibrated {
            &fold.calibrated
        } else {
            &fold.posteriors
        };
        stage.run_path(posteriors, &rows, |step| {
            classes.push(step.filtered_class as u32);
            wsum += step.window_size;
        })?;
        filtered.push(estimate(&classes)?);
        if i < N_RAW && params.scheme == TransitionScheme::AdaptiveWindow {
            adaptive_window = wsum as f64 / path.len().max(1) as f64;
        }
        if i == example {
            example_classes = classes;
        }
    }
    Ok(PathResult {
        single: estimate(&single)?,
        filtered,
        adaptive_window,
        classes: keep.then(|| (truth.to_vec(), single, example_classes)),
    })
}

/// What is fixed for the whole experiment.
struct Evaluation {
    n_reruns: usize,
    n_folds: usize,
    seed: u64,
    /// Seconds per window step (hop / sample rate).
    hop_s: f64,
    coherence: CoherenceParams,
    /// w of the out-of-fold selection.
    segment_weight: f64,
}

/// Runs the experiment and writes its report with the plots beside it.
pub fn run(a: &FilterArgs) -> Result<()> {
    check_report(&a.common.report, a.common.force, &a.common.input)?;
    let kinds = classifiers_of(&a.classifier)?;
    let config = a.common.feature.config()?;
    let coherence = CoherenceParams {
        short_segment: a.short_segment,
        hold: a.hold,
    };
    coherence.validate()?;
    let data = open(std::slice::from_ref(&a.common.input))?;
    create_parent(&a.common.report)?;
    let eval = Evaluation {
        n_reruns: a.common.reruns,
        n_folds: a.folds,
        seed: a.common.seed,
        hop_s: config.hop as f64 / config.sample_rate_hz,
        coherence,
        segment_weight: a.segment_weight,
    };
    if !(a.segment_weight.is_finite() && a.segment_weight >= 0.0) {
        anyhow::bail!(
            "--segment-weight {}: must be finite and at least 0",
            a.segment_weight
        );
    }
    let mut paths = a.paths.clone();
    paths.dedup();
    let sklearn = a.sklearn.then_some(a.python.as_str());
    let md = experiment(
        &data,
        &a.common.input,
        &config,
        &kinds,
        &paths,
        &eval,
        &a.common.report,
        sklearn,
    )?;
    write_report(&a.common.report, &md, a.common.force, &a.common.input)
}

/// Builds the path of one (setting, fold, rerun).
fn build_path(
    pool: &WindowPool<'_>,
    paths: Paths,
    patch_len: Option<usize>,
    mixed: Option<&Dwell>,
    seed: u64,
) -> Result<EvalPath, terrain_eval::paths::PathError> {
    match (paths, patch_len, mixed) {
        (Paths::Artificial, Some(d), _) => artificial_path(
            pool,
            &ArtificialPathParams {
                patch_len: d,
                construction: Construction::Rounds,
                seed,
            },
        ),
        (Paths::Var, _, _) => var_path(
            pool,
            &VarPathParams {
                seed,
                ..VarPathParams::default()
            },
        ),
        (Paths::Mixed, _, Some(dwell)) => natural_path(
            pool,
            &NaturalPathParams {
                dwell: dwell.clone(),
                seed,
            },
        ),
        _ => natural_path(
            pool,
            &NaturalPathParams {
                dwell: Dwell::WholeRuns,
                seed,
            },
        ),
    }
}

/// Runs every setting of `paths` on the folds of one classifier. Returns
/// the rows, the paths skipped, and the example path (rerun 0, fold 0; δ = 8
/// for artificial paths).
#[allow(clippy::too_many_arguments)]
fn evaluate(
    labels: &[u32],
    runs: &[u32],
    folds: &[Fold],
    k: usize,
    paths: Paths,
    mixed: Option<&Dwell>,
    eval: &Evaluation,
    bar: &dyn Fn(),
) -> Result<(Vec<Row>, usize, Option<Example>)> {
    let settings: Vec<(String, Option<usize>)> = match paths {
        Paths::Artificial => PATCH_LENS
            .iter()
            .map(|&d| (d.to_string(), Some(d)))
            .collect(),
        p => vec![(p.name().into(), None)],
    };
    let n_schemes = folds.first().map_or(0, |f| f.filters.len());
    // The example path shows the reproduction's adaptive scheme on
    // artificial paths, the selected filter on the others.
    let example_filter = match paths {
        Paths::Artificial => TransitionScheme::CANDIDATES
            .iter()
            .position(|&s| s == TransitionScheme::AdaptiveWindow)
            .unwrap_or(0),
        _ => SELECTED,
    };
    let mut rows = vec![];
    let mut example = None;
    let mut skipped = 0usize;
    for (setting, patch_len) in &settings {
        let keep_setting = matches!(patch_len, Some(8) | None);
        let results = reruns(
            eval.n_reruns,
            eval.seed,
            |r, rseed| -> Vec<(usize, Result<PathResult>)> {
                folds
                    .iter()
                    .enumerate()
                    .filter_map(|(fi, fold)| {
                        let pool = WindowPool::new(labels, runs, &fold.test).ok()?;
                        let pseed = rseed ^ (fi as u64).wrapping_mul(GOLDEN_GAMMA);
                        // A fold whose held-out runs cannot supply a patch of
                        // this length for every class is skipped and counted.
                        let path = build_path(&pool, paths, *patch_len, mixed, pseed).ok()?;
                        let mut pos = vec![usize::MAX; labels.len()];
                        for (j, &w) in fold.test.iter().enumerate() {
                            pos[w] = j;
                        }
                        let keep = keep_setting && r == 0 && fi == 0;
                        Some((
                            fi,
                            run_path(&path, fold, &pos, k, eval, keep, example_filter),
                        ))
                    })
                    .collect()
            },
        );
        let mut n = 0usize;
        let mut single = Scores::new();
        let mut filtered = vec![Scores::new(); n_schemes];
        let mut window = 0.0;
        let mut per_fold = vec![(Scores::new(), Scores::new()); folds.len()];
        for (fi, r) in results.into_iter().flatten() {
            let r = r?;
            n += 1;
            per_fold[fi].0.add(&r.single);
            if let Some(selected) = r.filtered.get(SELECTED) {
                per_fold[fi].1.add(selected);
            }
            single.add(&r.single);
            window += r.adaptive_window;
            for (a, b) in filtered.iter_mut().zip(&r.filtered) {
                a.add(b);
            }
            if example.is_none() {
                example = r.classes;
            }
        }
        skipped += eval.n_reruns * folds.len() - n;
        rows.push(Row {
            setting: setting.clone(),
            patch_len: *patch_len,
            single,
            filtered,
            per_fold,
            adaptive_window: window / n.max(1) as f64,
            paths: n,
        });
        bar();
    }
    Ok((rows, skipped, example))
}

/// Runs the experiment for each classifier, writes the plots beside
/// `report` and returns the report; `sklearn` is the Python of the
/// scikit-learn line, if asked for.
#[allow(clippy::too_many_arguments)]
fn experiment(
    data: &Dataset,
    input: &Path,
    config: &FeatureConfig,
    kinds: &[ClassifierKind],
    paths: &[Paths],
    eval: &Evaluation,
    report: &Path,
    sklearn: Option<&str>,
) -> Result<String> {
    let k = data.class_names.len();
    let dir = report.parent().unwrap_or(Path::new("."));
    let stem = report
        .file_stem()
        .map_or("filter".into(), |s| s.to_string_lossy().into_owned());
    let mixed = if paths.contains(&Paths::Mixed) {
        let t = MixedTimeline::read_borealtc(input).with_context(|| {
            format!("{}: the MIXED timeline for --paths mixed", input.display())
        })?;
        Some(t.dwell(eval.hop_s)?)
    } else {
        None
    };
    let raw: Vec<String> = TransitionScheme::CANDIDATES
        .iter()
        .map(|s| scheme_name(*s))
        .chain(["dwell".to_string()])
        .collect();
    let schemes: Vec<String> = raw
        .iter()
        .cloned()
        .chain(raw.iter().map(|s| format!("cal. {s}")))
        .chain(["selected".to_string()])
        .collect();
    let (n_folds, n_reruns, seed) = (eval.n_folds, eval.n_reruns, eval.seed);
    let segment_weight = eval.segment_weight;
    let CoherenceParams {
        short_segment,
        hold,
    } = eval.coherence;
    let mut md = report_head("Temporally coherent filtering on BorealTC, runs held out");
    let _ = writeln!(
        md,
        "Features: {} of channels {}. Protocol: {n_folds}-fold grouped CV by run (seed {seed}); \
         the classifier fitted on all training runs of a fold classifies its held-out runs. \
         Evaluation paths are built from the held-out runs only; {n_reruns} random reruns per \
         setting and fold; TPR is the average per-class TPR of a path over the classes on it. \
         Classifiers use their default hyper-parameters. Caveat (data README): BorealTC runs are \
         single-terrain, so every transition in these paths is a join of two runs.\n\n\
         Two filter protocols, both inside the training runs of each fold:\n\n\
         - **selected** (issue #13 items 3 and 4, what `terraind train` now does): grouped \
         {n_folds}-fold CV by run inside the training runs gives an out-of-fold posterior of \
         every training window; a temperature T is fitted on them (temperature scaling of the \
         log-posteriors, golden-section search on ln T minimising the NLL); on the calibrated \
         posteriors, scheme and MSPRT threshold are chosen among static, w = 2..32, adaptive and \
         the expected-dwell scheme (D = mean length of the training runs' one-terrain \
         stretches), thresholds 0.51..0.96, on 20 natural paths of all training runs, by \
         TPR − {segment_weight}·max(0, segments ÷ true segments − 1), no candidate below the single \
         observation's TPR, the static scheme only when it wins by more than 0.005 and 2 \
         standard errors (`SelectionCriterion::TprAndCoherence`). The held-out posteriors are \
         calibrated with the fold's T. Rows *cal. <scheme>* are each scheme at its best \
         threshold under that criterion on the same calibrated posteriors.\n\
         - the dissertation's §3.4 (rows without a prefix, and the artificial-path tables): the \
         training runs are split 2/3 : 1/3 per class by runs, the classifier fitted on 2/3 gives \
         the raw posteriors on which each scheme's MSPRT threshold is chosen by TPR (estimation \
         paths with patches 2..32). *dwell* there is the expected-dwell HMM filter \
         (`TransitionScheme::ExpectedDwell`, issue #13 item 5) with D the mean length in windows \
         of the fold's training runs, at the threshold chosen for the adaptive scheme.\n",
        config.features,
        config.channel_list()
    );
    let _ = writeln!(
        md,
        "Coherence measures (`terrain_eval::metrics::Coherence`), pooled over all paths of a \
         setting: *segments* are maximal stretches of one class (of the estimate, and of the \
         truth; two joined runs of the same class make one true segment); *short wrong* is the \
         share of windows that are wrong and lie in an estimate segment shorter than \
         N = {short_segment} windows (flicker); the *delay* at a true change is the number of \
         windows until the estimate first shows the new class for H = {hold} windows in a row, \
         *censored* if that never happens before the next true change; median and 90th \
         percentile by nearest rank over all changes, censored ones counted as longer than any \
         (\"cens.\" when the quantile falls on one); seconds are windows × the hop \
         ({:.2} s).\n",
        eval.hop_s
    );
    let n_settings: usize = paths
        .iter()
        .map(|p| {
            if *p == Paths::Artificial {
                PATCH_LENS.len()
            } else {
                1
            }
        })
        .sum();
    let bar = Progress::bar(
        (kinds.len() * n_settings + usize::from(sklearn.is_some())) as u64,
        "filter experiment",
    );
    let done = std::cell::Cell::new(0u64);
    let tick = || {
        done.set(done.get() + 1);
        bar.set(done.get());
    };
    // One section per path kind, in the order asked; in each, a summary
    // (natural-style kinds) and one subsection per classifier.
    let mut sections: Vec<(String, String, String)> = paths
        .iter()
        .map(|p| {
            (
                format!("## {}\n\n", p.title()),
                String::new(),
                String::new(),
            )
        })
        .collect();
    let mut calibration_md = String::new();
    for &kind in kinds {
        let (labels, runs, folds) = folds_for(data, config, kind, eval)
            .with_context(|| format!("{kind}: fitting the folds"))?;
        write_calibration(&mut calibration_md, dir, &stem, kind, &labels, &folds, k)?;
        for (pi, &p) in paths.iter().enumerate() {
            let (rows, skipped, example) =
                evaluate(&labels, &runs, &folds, k, p, mixed.as_ref(), eval, &tick)?;
            let (_, summary, body) = &mut sections[pi];
            if p == Paths::Artificial {
                // The reproduction: the dissertation's protocol only.
                let rows: Vec<Row> = rows
                    .iter()
                    .map(|r| Row {
                        filtered: r.filtered[..N_RAW].to_vec(),
                        ..r.clone()
                    })
                    .collect();
                let schemes = &raw;
                write_classifier_section(body, kind, &rows, schemes, skipped);
                write_coherence_grid(body, &rows, schemes);
                tpr_plot(dir, &stem, kind, &rows, schemes)?;
                let _ = writeln!(
                    body,
                    "![TPR against distance, {kind}]({stem}_{kind}_tpr.svg)\n"
                );
            } else if let Some(row) = rows.first() {
                write_summary_row(summary, kind, row, &schemes);
                let _ = writeln!(body, "### {kind}\n");
                write_selection_table(body, kind, row, &folds);
                write_coherence_table(body, row, &schemes, eval.coherence);
                let _ = writeln!(
                    body,
                    "dwell: D per fold = {} windows.\n",
                    folds
                        .iter()
                        .map(|f| f.dwell.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                if skipped > 0 {
                    let _ = writeln!(
                        body,
                        "{skipped} (fold, rerun) paths could not be built and were skipped.\n"
                    );
                }
            }
            if let Some((truth, single, filtered)) = &example {
                let (file, what) = match p {
                    Paths::Artificial => {
                        (format!("{stem}_{kind}_path.svg"), "δ = 8 path".to_string())
                    }
                    p => (
                        format!("{stem}_{kind}_{}.svg", p.name()),
                        format!("{} path", p.name()),
                    ),
                };
                let filtered_label = if p == Paths::Artificial {
                    "filtered (adaptive)"
                } else {
                    "filtered (selected, calibrated)"
                };
                class_timeline(
                    &dir.join(&file),
                    &format!("{kind}: one held-out {what} (fold 0, rerun 0)"),
                    &data.class_names,
                    &[
                        ("true", truth),
                        ("single observation", single),
                        (filtered_label, filtered),
                    ],
                )?;
                let _ = writeln!(body, "![A filtered {what}, {kind}]({file})\n");
            }
        }
    }
    if let (Some(python), Some(pi)) = (sklearn, paths.iter().position(|&p| p == Paths::Natural)) {
        let md = sklearn_line(data, config, eval, python, &tick)?;
        sections[pi].2.push_str(&md);
    }
    bar.finish();
    let calibration_section = format!(
        "## Calibration of the posteriors\n\n\
         Temperature scaling (`terrain_filter::calibration::TemperatureScaling`): p̃ ∝ \
         max(p, ε)^(1/T), one (T, ε) per fold, fitted on the grouped out-of-fold posteriors of \
         the fold's training runs: for each floor ε of 1e-300, 1e-6, 1e-4, 1e-3, 1e-2, T by \
         golden-section search on ln T in [ln 0.05, ln 100] (the NLL is convex in 1/T, so \
         unimodal in ln T), the pair with the lowest NLL kept (the floor keeps a hard zero of \
         a tree from costing 690 nats and driving T to the bracket's end). The expected calibration error is \
         Σ_b (n_b/n)·|accuracy_b − confidence_b| over {DEFAULT_RELIABILITY_BINS} equal-width bins \
         of the largest posterior entry (Guo et al. 2017); *inner* is on the out-of-fold \
         posteriors T was fitted on (optimistic after), *held-out* on the fold's held-out runs \
         with the fold's T (honest). The argmax, hence the single observation, is unchanged.\n\n{calibration_md}"
    );
    let mut calibration_section = Some(calibration_section);
    if !paths.contains(&Paths::Natural) {
        md.push_str(&calibration_section.take().unwrap_or_default());
    }
    for (p, (title, summary, body)) in paths.iter().zip(sections) {
        md.push_str(&title);
        if *p == Paths::Natural {
            let _ = writeln!(
                md,
                "Each path is all held-out runs of one fold, each run whole, in a random order \
                 (`Dwell::WholeRuns`): the {} paths per classifier are the {} folds' window sets, \
                 each in {} run orders, so the spread over paths is mostly between folds. A short \
                 median delay with many segments means an estimate that switches readily, to the \
                 right class and to wrong ones alike: read the delay beside the segments.\n",
                n_folds * n_reruns,
                n_folds,
                n_reruns
            );
        }
        if *p != Paths::Artificial && !summary.is_empty() {
            let _ = writeln!(
                md,
                "Per classifier: the single observation beside the selected filter (the \
                 out-of-fold selection's choice per fold, on calibrated posteriors: what \
                 `terraind train` deploys), the row with the highest held-out filtered TPR (picked \
                 on the test paths, so an optimistic reference, not a protocol) and the \
                 dissertation's adaptive scheme (ALGORITHMS.md's default); Δ is filtered minus \
                 single TPR, segments are per path against the true segments per path.\n"
            );
            let _ = writeln!(
                md,
                "| classifier | single TPR | single segments | true segments | selected TPR | Δ | selected segments | selected median delay | best row | its TPR | Δ | its segments | its median delay | adaptive TPR | Δ | adaptive segments | adaptive median delay |"
            );
            let _ = writeln!(
                md,
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
            );
            md.push_str(&summary);
            md.push('\n');
        }
        md.push_str(&body);
        if *p == Paths::Natural {
            md.push_str(&calibration_section.take().unwrap_or_default());
        }
    }
    Ok(md)
}
