//! Training a model from labelled windows, without leakage: grouped CV grid
//! search (groups are runs, or contiguous blocks when there are too few runs),
//! the posterior calibration and the filter selection, and the final fit on
//! every labelled window. Used by `terraind train` and by the reports.
//!
//! **Calibration and filter selection** (issue #13 items 3 and 4; the
//! default, [`FilterProtocol::OutOfFold`]): the grid search's grouped CV
//! already gives an out-of-fold posterior of *every* training window (each
//! from the fold that held its run out). A [`TemperatureScaling`] is fitted
//! on them ([`calibrate`]); the calibrated posteriors then go to
//! [`select_filter`] on natural paths of all training runs (whole runs end
//! to end, [`DEFAULT_NATURAL_RERUNS`] run orders) with the candidates
//! static, w = 2..32, adaptive and the expected-dwell scheme with D from
//! the training runs ([`expected_dwell`]), scored by
//! [`SelectionCriterion::TprAndCoherence`] ([`choose_filter_out_of_fold`];
//! the filter experiment runs the same function per fold, with the CV inside
//! the fold's training runs, [`out_of_fold_filter`]). Nothing is refitted
//! for it, and every run counts, not the third of each class's runs that
//! the dissertation's split left (issue #13: with few runs per class that
//! split estimated on one or two runs and picked the weakest filter). The
//! dissertation's §3.4 protocol ([`FilterProtocol::Split`]: a 2/3 : 1/3
//! split by runs, artificial paths, the TPR; [`choose_filter`]) stays for
//! the reproduction.
//!
//! The z-score normaliser is fitted inside every fold on that fold's training
//! rows only (ALGORITHMS.md §1.7: fit on the training data), with the sd floor
//! of [`ZScoreParams::CLASSIFICATION`] (issue 12).
//!
//! **When CV cannot see drive-to-drive shift** (one recording, or a class with
//! fewer than three runs; [`DriveShiftCheck`]) the outcome carries a
//! [`DriveShiftWarning`] and, by default ([`BlindCvRule::RobustDefault`]), the
//! hyper-parameters are the kind's documented defaults
//! ([`ClassifierKind::default_params`]; for the SVM C = 10 and γ = 1/d, which
//! is scikit-learn's `gamma="scale"` on z-scored features) rather than the
//! grid's choice: CV inside one drive picks the point that best fits that
//! drive (issue 12: C = 10, γ = 0.01, CV 0.81, next drive 0.65 where
//! `SVC(C=10, gamma="scale")` gave 0.83). The measurement behind the rule is in
//! `docs/results/transfer.md`. The grid is still searched, so that its choice,
//! its CV score and any grid edge are reported.

use std::time::Instant;

use terrain_dsp::{ZScore, ZScoreParams};
use terrain_eval::dataset::WindowSet;
use terrain_eval::metrics::{DEFAULT_RELIABILITY_BINS, ReliabilityDiagram, per_class_tpr};
use thiserror::Error;

use crate::bayes_filter::{
    BayesFilterParams, CoherenceWeights, DEFAULT_NATURAL_RERUNS, EstimationPaths, FilterChoice,
    FilterError, SelectionCriterion, SelectionParams, ThresholdSplitParams, TransitionScheme,
    select_filter, threshold_split,
};
use crate::calibration::{CalibrationError, TemperatureFitParams, TemperatureScaling};
use crate::classifier::{PosteriorClassifier, TrainingSet};
use crate::error::ClassifierError;
use crate::model::{CalibrationSummary, ClassifierKind, ClassifierModel, ClassifierParams, Grid};
use crate::model_selection::{
    DriveShiftCheck, DriveShiftWarning, GridEdge, MIN_RUNS_PER_CLASS, contiguous_block_groups,
    cross_validate, grid_edges, grid_search, grouped_k_fold, runs_per_class,
};

/// How the filter is chosen (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum FilterProtocol {
    /// On the calibrated out-of-fold posteriors of all training runs, on
    /// natural paths, by TPR and coherence (the default).
    #[default]
    OutOfFold,
    /// The dissertation's §3.4: a 2/3 : 1/3 split by runs, artificial
    /// paths, the TPR ([`choose_filter`]); the posteriors of the 1/3 are
    /// calibrated with the model's map.
    Split,
}

/// How hyper-parameters are chosen when the CV cannot see drive-to-drive
/// shift (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum BlindCvRule {
    /// The kind's documented defaults (the default).
    #[default]
    RobustDefault,
    /// The grid's choice, as when the CV sees whole runs.
    Grid,
}

/// Errors of training.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TrainError {
    /// The data cannot train a model.
    #[error("training data: {0}")]
    Data(String),
    /// A classifier failed.
    #[error(transparent)]
    Classifier(#[from] ClassifierError),
    /// Filter selection failed.
    #[error(transparent)]
    Filter(#[from] FilterError),
    /// Calibration failed.
    #[error("calibration: {0}")]
    Calibration(#[from] CalibrationError),
}

/// Options of [`train`]; see [`TrainOptions::new`] for the defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOptions {
    /// The classifier.
    pub kind: ClassifierKind,
    /// The grid to search (default [`Grid::Default`]).
    pub grid: Grid,
    /// Explicit grid points instead of `grid` (e.g. one fixed configuration).
    pub points: Option<Vec<ClassifierParams>>,
    /// Grouped CV folds (default 5).
    pub folds: usize,
    /// Seed of folds, fits and filter selection (default 0).
    pub seed: u64,
    /// Block length in windows when runs are too few to act as groups (default 60,
    /// one minute at one window per second). Halved, down to [`MIN_BLOCK`],
    /// while there are fewer than twice `folds` blocks or a class lies in
    /// fewer than two blocks.
    pub block: usize,
    /// Run the §3.4 filter selection (default true); otherwise the filter uses
    /// the static scheme with the default threshold.
    pub select_filter: bool,
    /// The normaliser's options (default [`ZScoreParams::CLASSIFICATION`]).
    pub normaliser: ZScoreParams,
    /// Runs per class below which the CV is blind to drive shift (default
    /// [`MIN_RUNS_PER_CLASS`] = 3).
    pub min_runs_per_class: usize,
    /// The choice of hyper-parameters then (default
    /// [`BlindCvRule::RobustDefault`]). Explicit [`TrainOptions::points`]
    /// are searched as given either way.
    pub blind_rule: BlindCvRule,
    /// Fit a [`TemperatureScaling`] of the posteriors on the grouped
    /// out-of-fold posteriors of the chosen point (default true); otherwise
    /// the identity.
    pub calibrate: bool,
    /// The calibration fit's bracket and tolerance (defaults of
    /// [`TemperatureFitParams`]).
    pub calibration: TemperatureFitParams,
    /// How the filter is chosen (default [`FilterProtocol::OutOfFold`]).
    pub filter_protocol: FilterProtocol,
    /// Natural paths of [`FilterProtocol::OutOfFold`] (default
    /// [`DEFAULT_NATURAL_RERUNS`] = 20).
    pub natural_reruns: usize,
    /// Its criterion's weights (default [`CoherenceWeights::default`]).
    pub coherence_weights: CoherenceWeights,
}

impl TrainOptions {
    /// The defaults for a classifier kind.
    pub fn new(kind: ClassifierKind) -> Self {
        TrainOptions {
            kind,
            grid: Grid::Default,
            points: None,
            folds: 5,
            seed: 0,
            block: 60,
            select_filter: true,
            normaliser: ZScoreParams::CLASSIFICATION,
            min_runs_per_class: MIN_RUNS_PER_CLASS,
            blind_rule: BlindCvRule::RobustDefault,
            calibrate: true,
            calibration: TemperatureFitParams::default(),
            filter_protocol: FilterProtocol::OutOfFold,
            natural_reruns: DEFAULT_NATURAL_RERUNS,
            coherence_weights: CoherenceWeights::default(),
        }
    }
}

/// What [`train`] produced.
#[derive(Debug, Clone)]
pub struct TrainOutcome {
    /// Normaliser fitted on every labelled window.
    pub normaliser: ZScore,
    /// The chosen hyper-parameters.
    pub params: ClassifierParams,
    /// The classifier fitted on every labelled window.
    pub classifier: ClassifierModel,
    /// The filter to run.
    pub filter: BayesFilterParams,
    /// The filter selection, if run.
    pub filter_choice: Option<FilterChoice>,
    /// The posterior calibration (the identity unless
    /// [`TrainOptions::calibrate`]).
    pub calibration: TemperatureScaling,
    /// How it was fitted, if it was.
    pub calibration_summary: Option<CalibrationSummary>,
    /// Every grid point with its cross-validated TPR.
    pub scores: Vec<(ClassifierParams, f64)>,
    /// Cross-validated TPR of the chosen point.
    pub cv_tpr: f64,
    /// Its per-class TPRs (class order; NaN for a class without windows).
    pub cv_per_class: Vec<f64>,
    /// Out-of-fold predicted class of every training window (in `rows` order).
    pub cv_predicted: Vec<u32>,
    /// The labelled rows of the window set that were used.
    pub rows: Vec<usize>,
    /// Their labels.
    pub labels: Vec<u32>,
    /// What the groups were.
    pub groups: String,
    /// Set when the CV cannot see drive-to-drive shift.
    pub drive_shift: Option<DriveShiftWarning>,
    /// The grid's own best point and its CV TPR (equal to `params` and
    /// `cv_tpr` unless [`BlindCvRule::RobustDefault`] replaced it).
    pub grid_best: (ClassifierParams, f64),
    /// Coordinates of the grid's best point on an edge of the grid.
    pub grid_edges: Vec<GridEdge>,
    /// Seconds spent in the grid search, the calibration and filter
    /// selection, and the final fit.
    pub seconds: [f64; 3],
}

/// A labelled feature matrix with the group of each row: what the fits of a
/// grid search draw their training and test rows from.
#[derive(Debug, Clone, Copy)]
pub struct LabelledRows<'a> {
    /// Row-major features, `labels.len() × d`.
    pub x: &'a [f64],
    /// Feature dimension.
    pub d: usize,
    /// Class of each row.
    pub labels: &'a [u32],
    /// Group (run or block) of each row.
    pub groups: &'a [u32],
    /// Number of classes.
    pub n_classes: usize,
}

impl LabelledRows<'_> {
    fn gather(&self, rows: &[usize]) -> Vec<f64> {
        let d = self.d;
        rows.iter()
            .flat_map(|&i| self.x[i * d..(i + 1) * d].iter().copied())
            .collect()
    }

    /// Fits the z-score (with the classification sd floor,
    /// [`ZScoreParams::CLASSIFICATION`]) and the classifier on `rows`.
    pub fn fit(
        &self,
        rows: &[usize],
        params: &ClassifierParams,
        seed: u64,
    ) -> Result<(ZScore, ClassifierModel), ClassifierError> {
        self.fit_with(rows, params, &ZScoreParams::CLASSIFICATION, seed)
    }

    /// [`LabelledRows::fit`] with the normaliser options `normaliser`.
    pub fn fit_with(
        &self,
        rows: &[usize],
        params: &ClassifierParams,
        normaliser: &ZScoreParams,
        seed: u64,
    ) -> Result<(ZScore, ClassifierModel), ClassifierError> {
        let mut train = self.gather(rows);
        let z = ZScore::fit_with(&train, self.d, normaliser).map_err(zscore_error)?;
        z.transform(&mut train).map_err(zscore_error)?;
        let y: Vec<u32> = rows.iter().map(|&i| self.labels[i]).collect();
        let g: Vec<u32> = rows.iter().map(|&i| self.groups[i]).collect();
        let ts = TrainingSet::new(&train, self.d, &y, &g, self.n_classes)?;
        Ok((z, params.fit(&ts, seed)?))
    }

    /// Posteriors (`rows.len() × k`) of `rows` under a fitted normaliser and classifier.
    pub fn predict(
        &self,
        rows: &[usize],
        z: &ZScore,
        model: &dyn PosteriorClassifier,
    ) -> Result<Vec<f64>, ClassifierError> {
        let mut test = self.gather(rows);
        z.transform(&mut test).map_err(zscore_error)?;
        model.predict_batch(&test)
    }
}

fn zscore_error(e: terrain_dsp::DspError) -> ClassifierError {
    ClassifierError::Numerical {
        what: "z-score",
        detail: e.to_string(),
    }
}

/// The §3.4 filter selection inside the training rows `train` of `data`
/// (the evaluation protocol of training and of the filter experiment, in one
/// place): the rows are split 2/3 : 1/3 per class by runs
/// ([`threshold_split`]; `runs[i]` is the run of row `i` of `data`), the
/// normaliser and the classifier `params` are fitted on the 2/3, their
/// posteriors of the 1/3 are checked once, and [`select_filter`] chooses the
/// scheme and threshold on estimation paths over them. `seed` seeds the
/// split, the fit and the paths; every other option is at its default
/// ([`ThresholdSplitParams`], [`SelectionParams`]). The chosen filter is
/// [`FilterChoice::params`]; each scheme's best threshold,
/// [`FilterChoice::params_for`].
///
/// # Errors
///
/// [`TrainError::Filter`] for a split or selection that fails (too few
/// windows or runs per class), [`TrainError::Classifier`] for a fit.
pub fn choose_filter(
    data: &LabelledRows<'_>,
    runs: &[u32],
    train: &[usize],
    params: &ClassifierParams,
    seed: u64,
) -> Result<FilterChoice, TrainError> {
    choose_filter_with(
        data,
        runs,
        train,
        params,
        &ZScoreParams::CLASSIFICATION,
        seed,
    )
}

/// [`choose_filter`] with the normaliser options `normaliser`.
pub fn choose_filter_with(
    data: &LabelledRows<'_>,
    runs: &[u32],
    train: &[usize],
    params: &ClassifierParams,
    normaliser: &ZScoreParams,
    seed: u64,
) -> Result<FilterChoice, TrainError> {
    choose_filter_calibrated(
        data,
        runs,
        train,
        params,
        normaliser,
        TemperatureScaling::IDENTITY,
        seed,
    )
}

/// [`choose_filter_with`] on posteriors calibrated by `calibration`.
pub fn choose_filter_calibrated(
    data: &LabelledRows<'_>,
    runs: &[u32],
    train: &[usize],
    params: &ClassifierParams,
    normaliser: &ZScoreParams,
    calibration: TemperatureScaling,
    seed: u64,
) -> Result<FilterChoice, TrainError> {
    let tr_labels: Vec<u32> = train.iter().map(|&i| data.labels[i]).collect();
    let tr_runs: Vec<u32> = train.iter().map(|&i| runs[i]).collect();
    let split = threshold_split(
        &tr_labels,
        &tr_runs,
        &ThresholdSplitParams {
            seed,
            ..ThresholdSplitParams::default()
        },
    )?;
    let fit_rows: Vec<usize> = split.training().iter().map(|&i| train[i]).collect();
    let est_rows: Vec<usize> = split.estimation().iter().map(|&i| train[i]).collect();
    let (z, model) = data.fit_with(&fit_rows, params, normaliser, seed)?;
    let posteriors =
        calibration.apply_rows(&data.predict(&est_rows, &z, &model)?, data.n_classes)?;
    let est_labels: Vec<u32> = est_rows.iter().map(|&i| data.labels[i]).collect();
    Ok(select_filter(
        &posteriors,
        data.n_classes,
        &est_labels,
        split.estimation_groups(),
        &SelectionParams {
            seed,
            ..SelectionParams::default()
        },
    )?)
}

/// Options of [`choose_filter_out_of_fold`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutOfFoldSelection {
    /// Natural paths (run orders); ≥ 1.
    pub reruns: usize,
    /// The criterion's weights.
    pub weights: CoherenceWeights,
    /// Seed of the paths.
    pub seed: u64,
}

impl Default for OutOfFoldSelection {
    fn default() -> Self {
        OutOfFoldSelection {
            reruns: DEFAULT_NATURAL_RERUNS,
            weights: CoherenceWeights::default(),
            seed: 0,
        }
    }
}

/// The expected dwell D of the expected-dwell scheme, in windows, from
/// training windows `labels` with runs `runs` (time order): the mean length
/// of the maximal stretches of one label within one run, rounded, at least
/// 2. BorealTC's runs are single-terrain, so this is their mean length
/// (about 70 windows); a mixed drive gives its mean segment length.
pub fn expected_dwell(labels: &[u32], runs: &[u32]) -> usize {
    let n = labels.len();
    let stretches = (1..n)
        .filter(|&i| labels[i] != labels[i - 1] || runs[i] != runs[i - 1])
        .count()
        + usize::from(n > 0);
    ((n as f64 / stretches.max(1) as f64).round() as usize).max(2)
}

/// The candidates of the out-of-fold selection: the dissertation's
/// ([`TransitionScheme::CANDIDATES`]) and the expected-dwell scheme with
/// D = `dwell`.
pub fn out_of_fold_schemes(dwell: usize) -> Vec<TransitionScheme> {
    let mut schemes = TransitionScheme::CANDIDATES.to_vec();
    schemes.push(TransitionScheme::ExpectedDwell(dwell.max(2)));
    schemes
}

/// The filter selection of [`FilterProtocol::OutOfFold`] (module docs):
/// `posteriors` are out-of-fold posteriors of windows `labels`/`runs` (time
/// order within a run), calibrated here by `calibration`; the candidates are
/// [`out_of_fold_schemes`] with D = [`expected_dwell`], every threshold of
/// the grid, on `options.reruns` natural paths, by
/// [`SelectionCriterion::TprAndCoherence`].
///
/// # Errors
///
/// [`TrainError::Calibration`] for a matrix of the wrong shape,
/// [`TrainError::Filter`] for a selection that fails.
pub fn choose_filter_out_of_fold(
    posteriors: &[f64],
    n_classes: usize,
    labels: &[u32],
    runs: &[u32],
    calibration: TemperatureScaling,
    options: &OutOfFoldSelection,
) -> Result<FilterChoice, TrainError> {
    let calibrated = calibration.apply_rows(posteriors, n_classes)?;
    let params = SelectionParams {
        schemes: out_of_fold_schemes(expected_dwell(labels, runs)),
        paths: EstimationPaths::Natural {
            reruns: options.reruns,
        },
        criterion: SelectionCriterion::TprAndCoherence(options.weights),
        seed: options.seed,
        ..SelectionParams::default()
    };
    Ok(select_filter(
        &calibrated,
        n_classes,
        labels,
        runs,
        &params,
    )?)
}

/// What [`out_of_fold_filter`] chose for one set of training rows.
#[derive(Debug, Clone)]
pub struct OutOfFoldFilter {
    /// The calibration fitted on the out-of-fold posteriors.
    pub calibration: CalibrationSummary,
    /// The filter chosen on them, calibrated.
    pub choice: FilterChoice,
}

/// Calibration and filter selection inside the training rows `train` of
/// `data` (the per-fold protocol of the filter experiment, as [`train`]
/// does it on all rows): grouped `folds`-fold CV by `runs` inside `train`
/// gives out-of-fold posteriors of the classifier `params`, [`calibrate`]
/// fits the temperature on them, and [`choose_filter_out_of_fold`] chooses
/// the filter.
///
/// # Errors
///
/// As the folds, fits, calibration and selection.
#[allow(clippy::too_many_arguments)]
pub fn out_of_fold_filter(
    data: &LabelledRows<'_>,
    runs: &[u32],
    train: &[usize],
    params: &ClassifierParams,
    normaliser: &ZScoreParams,
    folds: usize,
    calibration: &TemperatureFitParams,
    options: &OutOfFoldSelection,
) -> Result<OutOfFoldFilter, TrainError> {
    let tr_labels: Vec<u32> = train.iter().map(|&i| data.labels[i]).collect();
    let tr_runs: Vec<u32> = train.iter().map(|&i| runs[i]).collect();
    let inner = grouped_k_fold(&tr_runs, &tr_labels, &tr_runs, folds, options.seed)?;
    let cv = cross_validate(&inner, &tr_labels, data.n_classes, |fit, test| {
        let fit: Vec<usize> = fit.iter().map(|&i| train[i]).collect();
        let test: Vec<usize> = test.iter().map(|&i| train[i]).collect();
        let (z, model) = data.fit_with(&fit, params, normaliser, options.seed)?;
        data.predict(&test, &z, &model)
    })?;
    let summary = calibrate(&cv.posteriors, data.n_classes, &tr_labels, calibration)?;
    let choice = choose_filter_out_of_fold(
        &cv.posteriors,
        data.n_classes,
        &tr_labels,
        &tr_runs,
        summary.fit.scaling,
        options,
    )?;
    Ok(OutOfFoldFilter {
        calibration: summary,
        choice,
    })
}

/// Fits [`TemperatureScaling`] on out-of-fold `posteriors` (`labels.len() ×
/// n_classes`) and measures the expected calibration error of those
/// posteriors before and after ([`DEFAULT_RELIABILITY_BINS`] = 15 bins).
///
/// # Errors
///
/// [`TrainError::Calibration`] for a fit that fails (bad shape or rows),
/// [`TrainError::Data`] for an ECE that cannot be computed.
pub fn calibrate(
    posteriors: &[f64],
    n_classes: usize,
    labels: &[u32],
    params: &TemperatureFitParams,
) -> Result<CalibrationSummary, TrainError> {
    let fit = TemperatureScaling::fit(posteriors, n_classes, labels, params)?;
    let ece = |p: &[f64]| {
        ReliabilityDiagram::new(p, n_classes, labels, DEFAULT_RELIABILITY_BINS)
            .map(|r| r.ece())
            .map_err(|e| TrainError::Data(format!("expected calibration error: {e}")))
    };
    let calibrated = fit.scaling.apply_rows(posteriors, n_classes)?;
    Ok(CalibrationSummary {
        fit,
        ece_bins: DEFAULT_RELIABILITY_BINS,
        ece_before: ece(posteriors)?,
        ece_after: ece(&calibrated)?,
    })
}

/// The shortest CV block [`train`] shortens `TrainOptions::block` to on a
/// short drive: 10 windows (10 s), well beyond the one-window overlap that
/// the purge of neighbouring rows removes.
pub const MIN_BLOCK: usize = 10;

fn count_groups(groups: &[u32]) -> usize {
    let mut g = groups.to_vec();
    g.sort_unstable();
    g.dedup();
    g.len()
}

/// Trains a model on the labelled windows of `set`. `progress(done, total)`
/// reports the grid search.
pub fn train(
    set: &WindowSet,
    opts: &TrainOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<TrainOutcome, TrainError> {
    let k = set.class_names.len();
    if k < 2 {
        return Err(TrainError::Data(format!(
            "{k} terrain classes in the labels; at least 2 are needed"
        )));
    }
    // The rule of the model file, before the grid search: a label the daemon
    // could not publish fails here, not after training.
    crate::model::check_class_names(&set.class_names)
        .map_err(|e| TrainError::Data(format!("the labels' class names: {e}")))?;
    let rows: Vec<usize> = (0..set.len()).filter(|&i| set.label[i].is_some()).collect();
    if rows.is_empty() {
        return Err(TrainError::Data("no labelled windows".into()));
    }
    let d = set.dim();
    // Compact matrices of the labelled rows, so that row indices below are 0..n.
    let x: Vec<f64> = rows
        .iter()
        .flat_map(|&i| set.row(i).iter().copied())
        .collect();
    let labels: Vec<u32> = rows.iter().filter_map(|&i| set.label[i]).collect();
    let runs: Vec<u32> = rows.iter().map(|&i| set.run[i]).collect();
    let mut distinct = runs.clone();
    distinct.dedup();
    let (groups, group_text) = if distinct.len() >= 2 * opts.folds {
        (runs.clone(), format!("{} runs", distinct.len()))
    } else {
        // A short drive has fewer blocks of `opts.block` windows than twice
        // the folds, or a class in one block only (then the fold that tests
        // it trains without it): shorter blocks then, so that it still trains
        // (its CV is blind to drive shift either way, and the warning says so).
        let mut block = opts.block.max(1);
        let mut groups = contiguous_block_groups(&runs, block)?;
        let too_few = |groups: &[u32]| {
            count_groups(groups) < 2 * opts.folds
                || runs_per_class(&labels, groups, k).iter().any(|&g| g < 2)
        };
        while block > MIN_BLOCK && too_few(&groups) {
            block = (block / 2).max(MIN_BLOCK);
            groups = contiguous_block_groups(&runs, block)?;
        }
        (
            groups,
            format!("blocks of {block} windows ({} runs)", distinct.len()),
        )
    };
    let folds = grouped_k_fold(&groups, &labels, &runs, opts.folds, opts.seed)?;
    let data = LabelledRows {
        x: &x,
        d,
        labels: &labels,
        groups: &groups,
        n_classes: k,
    };
    let points = match &opts.points {
        Some(p) => p.clone(),
        None => opts.kind.grid(opts.grid),
    };

    let t0 = Instant::now();
    let fit_predict = |p: &ClassifierParams, train: &[usize], test: &[usize]| {
        let (z, model) = data.fit_with(train, p, &opts.normaliser, opts.seed)?;
        data.predict(test, &z, &model)
    };
    let result = grid_search(&points, &folds, &labels, k, fit_predict, progress)?;
    let grid_best = (points[result.best].clone(), result.best_cv.tpr);
    let coordinates: Vec<_> = points.iter().map(ClassifierParams::coordinates).collect();
    let edges = grid_edges(&coordinates, result.best);
    let robust = opts.kind.default_params();
    let rule = match (opts.blind_rule, &opts.points) {
        (BlindCvRule::RobustDefault, None) => format!(
            "the documented defaults of {} ({}), not the grid's choice ({}, CV {:.4})",
            opts.kind,
            robust.summary(),
            grid_best.0.summary(),
            grid_best.1
        ),
        _ => format!("the grid's choice ({})", grid_best.0.summary()),
    };
    let check = DriveShiftCheck {
        min_runs: opts.min_runs_per_class,
    };
    let drive_shift = check.check(&labels, &runs, &set.class_names, &rule);
    let scores = result.scores;
    let (params, best_cv) = match (&drive_shift, opts.blind_rule, &opts.points) {
        (Some(_), BlindCvRule::RobustDefault, None) if robust != grid_best.0 => {
            let r = grid_search(
                std::slice::from_ref(&robust),
                &folds,
                &labels,
                k,
                fit_predict,
                &|_, _| {},
            )?;
            (robust, r.best_cv)
        }
        _ => (grid_best.0.clone(), result.best_cv),
    };
    let t1 = Instant::now();
    let cv_predicted: Vec<u32> = best_cv
        .posteriors
        .chunks_exact(k)
        .map(|p| terrain_dsp::log_space::argmax(p) as u32)
        .collect();
    let mut cv_per_class = vec![f64::NAN; k];
    for r in per_class_tpr(&labels, &cv_predicted).map_err(|e| TrainError::Data(e.to_string()))? {
        cv_per_class[r.class as usize] = r.recall;
    }

    let (calibration, calibration_summary) = if opts.calibrate {
        let s = calibrate(&best_cv.posteriors, k, &labels, &opts.calibration)?;
        (s.fit.scaling, Some(s))
    } else {
        (TemperatureScaling::IDENTITY, None)
    };

    let (filter, filter_choice) = if opts.select_filter {
        let choice = match opts.filter_protocol {
            FilterProtocol::OutOfFold => choose_filter_out_of_fold(
                &best_cv.posteriors,
                k,
                &labels,
                &runs,
                calibration,
                &OutOfFoldSelection {
                    reruns: opts.natural_reruns,
                    weights: opts.coherence_weights,
                    seed: opts.seed,
                },
            )?,
            // §3.4: fit on 2/3 of each class's runs, choose on the rest.
            FilterProtocol::Split => {
                let all: Vec<usize> = (0..labels.len()).collect();
                choose_filter_calibrated(
                    &data,
                    &runs,
                    &all,
                    &params,
                    &opts.normaliser,
                    calibration,
                    opts.seed,
                )?
            }
        };
        (choice.params(), Some(choice))
    } else {
        (BayesFilterParams::new(k), None)
    };
    let t2 = Instant::now();
    let all: Vec<usize> = (0..labels.len()).collect();
    let (normaliser, classifier) = data.fit_with(&all, &params, &opts.normaliser, opts.seed)?;
    let t3 = Instant::now();
    Ok(TrainOutcome {
        normaliser,
        params,
        classifier,
        filter,
        filter_choice,
        calibration,
        calibration_summary,
        scores,
        cv_tpr: best_cv.tpr,
        cv_per_class,
        cv_predicted,
        rows,
        labels,
        groups: group_text,
        drive_shift,
        grid_best,
        grid_edges: edges,
        seconds: [
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t2).as_secs_f64(),
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_dsp::FeatureConfig;

    /// Four labelled windows of two classes named `names`.
    fn set(names: &[&str]) -> WindowSet {
        WindowSet {
            config: FeatureConfig::default(),
            columns: vec!["az.lb0".into()],
            features: vec![0.0, 1.0, 0.1, 1.1],
            start_ns: vec![0, 1, 2, 3],
            end_ns: vec![1, 2, 3, 4],
            run: vec![0, 1, 2, 3],
            label: vec![Some(0), Some(1), Some(0), Some(1)],
            run_ids: vec!["r0".into(), "r1".into(), "r2".into(), "r3".into()],
            class_names: names.iter().map(|s| s.to_string()).collect(),
            resets: vec![0; 4],
            checks: vec![Default::default(); 4],
        }
    }

    #[test]
    fn class_names_the_daemon_cannot_publish_are_refused_before_fitting() {
        let opts = TrainOptions::new(ClassifierKind::Gmm);
        let long = "x".repeat(70_000);
        for (names, says) in [
            (["grass", "gravel,wet"], "','"),
            (["grass", "Kies\u{f6}"], "'\u{f6}'"),
            (["grass", "a\0b"], "'\\0'"),
            (["grass", long.as_str()], "70000 bytes"),
        ] {
            match train(&set(&names), &opts, &|_, _| {}) {
                Err(TrainError::Data(e)) => {
                    assert!(e.contains("class names") && e.contains(says), "{e}");
                }
                other => panic!("{names:?} gave {:?}", other.map(|_| ())),
            }
        }
    }

    #[test]
    fn the_expected_dwell_is_the_mean_stretch_of_one_label_in_one_run() {
        // Runs 0 (labels 0 ×6, 1 ×4) and 1 (label 1 ×5): stretches 6, 4, 5.
        let labels = [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1];
        let runs = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1];
        assert_eq!(expected_dwell(&labels, &runs), 5);
        // A new label every window: at least 2 (D = 1 forbids staying).
        assert_eq!(expected_dwell(&[0, 1, 0, 1], &[0; 4]), 2);
        assert_eq!(expected_dwell(&[], &[]), 2);
        let schemes = out_of_fold_schemes(70);
        assert_eq!(schemes.len(), TransitionScheme::CANDIDATES.len() + 1);
        assert_eq!(schemes.last(), Some(&TransitionScheme::ExpectedDwell(70)));
    }
}
