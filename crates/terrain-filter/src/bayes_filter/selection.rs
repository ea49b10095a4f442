//! Joint selection of the transition scheme, its window and the MSPRT threshold
//! (dissertation §4.4.2, §5.4.1; ALGORITHMS.md §3.4, A26).
//!
//! **Input.** Held-out classifier posteriors of the threshold-estimation windows
//! (`n × k`, row-major, e.g. from a classifier trained on
//! [`ThresholdSplit::training`](super::ThresholdSplit::training)), their labels
//! and runs, windows `0..n` in time order; two windows are consecutive in time
//! iff they are neighbours with the same run id (as in
//! [`WindowPool`](terrain_eval::paths::WindowPool); for a compacted estimation
//! set pass [`ThresholdSplit::estimation_groups`](super::ThresholdSplit::estimation_groups)).
//! The selection only sees posteriors, so it works with any classifier.
//!
//! **Paths** ([`EstimationPaths`]). By default, artificial constant-distance
//! paths ([`artificial_path`]) over the estimation windows with patch lengths of
//! 2, 4, 8, 16 and 32 windows (§4.4.2: "from d = 2 m up to d = 32 m"), 10 paths
//! per length. Path `r` of the `l`-th patch length uses seed
//! `rerun_seeds(seed, L·R)[l·R + r]` ([`rerun_seeds`], L lengths, R paths per
//! length). A patch length for which some class has no run of that many
//! consecutive windows is skipped and reported in
//! [`FilterChoice::skipped_patch_lens`]. [`EstimationPaths::AsGiven`] uses the
//! estimation windows in their given order as one path (the 3-class experiment:
//! "concatenate the class groups"). [`EstimationPaths::Natural`] (issue #13,
//! training's default) joins the runs whole, end to end, in a random order
//! ([`natural_path`] with [`Dwell::WholeRuns`]), `reruns` times, path `r`
//! with seed `rerun_seeds(seed, reruns)[r]`: the windows at their real dwell,
//! as a drive would show them.
//!
//! **Criterion.** For every candidate (scheme, T) of `schemes × thresholds`, the
//! filter runs over every path from a fresh start; by default
//! ([`SelectionCriterion::Tpr`]) the score is the path mean of the average
//! per-class TPR ([`average_tpr`]) of the filtered predictions `ã`. The highest
//! score wins; ties go to the smallest T (A26, [`ThresholdTie::Smallest`]), then
//! to the scheme listed first. [`SelectionCriterion::TprAndCoherence`] also
//! counts the filtered segments against the true ones, and keeps a candidate
//! below the single observation and a static scheme that does not measurably
//! win from being chosen (see `criterion.rs`). Candidates are scored in
//! parallel (rayon) and compared in list order, so the choice depends only on
//! the inputs and the seed, not on the number of threads.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use terrain_eval::metrics::{Coherence, CoherenceParams, average_tpr, per_class_tpr};
use terrain_eval::paths::{
    ArtificialPathParams, Construction, Dwell, NaturalPathParams, PathError, WindowPool,
    artificial_path, natural_path, rerun_seeds,
};

pub use super::criterion::ThresholdTie;
use super::criterion::{Scored, SelectionCriterion, StaticVerdict, choose};
use super::params::{
    DEFAULT_MAX_WINDOW, DEFAULT_SUM_TOLERANCE, check_max_window, check_n_classes, check_scheme,
    check_sum_tolerance, check_threshold,
};
use super::{
    BayesFilterParams, FilterError, MsprtScope, Posteriors, TransitionScheme, WindowReading,
};
use crate::filter_stage::FilterStage;

/// Default patch lengths of the estimation paths, in windows.
pub const DEFAULT_PATCH_LENS: [usize; 5] = [2, 4, 8, 16, 32];
/// Default number of estimation paths per patch length.
pub const DEFAULT_PATHS_PER_PATCH_LEN: usize = 10;
/// Default seed of the estimation paths.
pub const DEFAULT_SELECTION_SEED: u64 = 0;

/// The dissertation's threshold grid T ∈ {0.51, 0.56, …, 0.96} (§4.4.2: [0.51,
/// 0.96], step 0.05), computed as `(51 + 5i)/100` so that every value is the
/// nearest f64 to its decimal.
pub fn threshold_grid() -> Vec<f64> {
    (0..10).map(|i| f64::from(51 + 5 * i) / 100.0).collect()
}

/// Which paths the candidates are scored on.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum EstimationPaths {
    /// Artificial constant-distance paths over the estimation windows (the
    /// 5-class experiment).
    Artificial {
        /// Patch lengths δ in windows; each ≥ 1.
        patch_lens: Vec<usize>,
        /// Paths per patch length; ≥ 1.
        paths_per_patch_len: usize,
        /// Patch order (A8).
        construction: Construction,
    },
    /// The estimation windows in their given order, as one path (the 3-class
    /// experiment).
    AsGiven,
    /// Whole runs joined end to end in a random order, `reruns` paths
    /// (natural paths, issue #13).
    Natural {
        /// Paths; ≥ 1.
        reruns: usize,
    },
}

/// Default reruns of [`EstimationPaths::Natural`] in training: 20 run
/// orders (every path holds every window; the orders differ in the joins).
pub const DEFAULT_NATURAL_RERUNS: usize = 20;

impl Default for EstimationPaths {
    fn default() -> Self {
        EstimationPaths::Artificial {
            patch_lens: DEFAULT_PATCH_LENS.to_vec(),
            paths_per_patch_len: DEFAULT_PATHS_PER_PATCH_LEN,
            construction: Construction::default(),
        }
    }
}

/// Parameters of [`select_filter`].
///
/// | field | default | rule checked by [`SelectionParams::validate`] |
/// |---|---|---|
/// | `schemes` | [`TransitionScheme::CANDIDATES`]: static, w = 2, 4, 8, 16, 32, adaptive | non-empty, each valid |
/// | `thresholds` | [`threshold_grid`]: 0.51, 0.56, …, 0.96 | non-empty, each in (0, 1) |
/// | `paths` | artificial, patch lengths [`DEFAULT_PATCH_LENS`], 10 per length, rounds | lengths non-empty and ≥ 1, ≥ 1 path per length |
/// | `threshold_tie` (A26) | [`ThresholdTie::Smallest`] | – |
/// | `window_reading` (A24) | [`WindowReading::Deque`] | – |
/// | `msprt_scope` (A25) | [`MsprtScope::AllSchemes`] | – |
/// | `max_window` | 4096 | as [`BayesFilterParams`] |
/// | `sum_tolerance` | 1e-6 | as [`BayesFilterParams`] |
/// | `seed` | 0 | – |
/// | `criterion` | [`SelectionCriterion::Tpr`] (§3.4) | weights finite, ≥ 0 |
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SelectionParams {
    /// Candidate transition schemes, in tie-break order.
    pub schemes: Vec<TransitionScheme>,
    /// Candidate MSPRT thresholds.
    pub thresholds: Vec<f64>,
    /// The estimation paths.
    pub paths: EstimationPaths,
    /// A26: the tie rule for thresholds.
    pub threshold_tie: ThresholdTie,
    /// A24, used by every candidate filter.
    pub window_reading: WindowReading,
    /// A25, used by every candidate filter.
    pub msprt_scope: MsprtScope,
    /// Cap on the adaptive window.
    pub max_window: usize,
    /// Accepted |Σ P − 1| of an input posterior.
    pub sum_tolerance: f64,
    /// Seed of the estimation paths.
    pub seed: u64,
    /// What is maximised.
    pub criterion: SelectionCriterion,
}

impl Default for SelectionParams {
    fn default() -> Self {
        Self {
            schemes: TransitionScheme::CANDIDATES.to_vec(),
            thresholds: threshold_grid(),
            paths: EstimationPaths::default(),
            threshold_tie: ThresholdTie::default(),
            window_reading: WindowReading::default(),
            msprt_scope: MsprtScope::default(),
            max_window: DEFAULT_MAX_WINDOW,
            sum_tolerance: DEFAULT_SUM_TOLERANCE,
            seed: DEFAULT_SELECTION_SEED,
            criterion: SelectionCriterion::Tpr,
        }
    }
}

impl SelectionParams {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`FilterError::InvalidParameter`] naming `schemes` (empty, or a constant
    /// window out of range), `thresholds` (empty, or a value not in (0, 1)),
    /// `patch_lens` (empty or a 0), `paths_per_patch_len` (0), `max_window` or
    /// `sum_tolerance`.
    pub fn validate(&self) -> Result<(), FilterError> {
        if self.schemes.is_empty() {
            return Err(FilterError::invalid(
                "schemes",
                "[]",
                "needs at least one candidate scheme",
            ));
        }
        for &scheme in &self.schemes {
            check_scheme(scheme).map_err(|_| {
                FilterError::invalid(
                    "schemes",
                    scheme,
                    "every constant window must be in 1..=1048576",
                )
            })?;
        }
        if self.thresholds.is_empty() {
            return Err(FilterError::invalid(
                "thresholds",
                "[]",
                "needs at least one candidate threshold",
            ));
        }
        for &t in &self.thresholds {
            check_threshold("thresholds", t)?;
        }
        if let EstimationPaths::Artificial {
            patch_lens,
            paths_per_patch_len,
            ..
        } = &self.paths
        {
            if patch_lens.is_empty() || patch_lens.contains(&0) {
                return Err(FilterError::invalid(
                    "patch_lens",
                    format!("{patch_lens:?}"),
                    "needs at least one patch length, each ≥ 1 window",
                ));
            }
            if *paths_per_patch_len == 0 {
                return Err(FilterError::invalid(
                    "paths_per_patch_len",
                    0,
                    "needs at least one path per patch length",
                ));
            }
        }
        if self.paths == (EstimationPaths::Natural { reruns: 0 }) {
            return Err(FilterError::invalid(
                "reruns",
                0,
                "needs at least one natural path",
            ));
        }
        self.criterion.validate()?;
        check_max_window(self.max_window)?;
        check_sum_tolerance(self.sum_tolerance)
    }
}

/// The score of one candidate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CandidateScore {
    /// The transition scheme.
    pub scheme: TransitionScheme,
    /// The MSPRT threshold T.
    pub threshold: f64,
    /// The criterion: for [`SelectionCriterion::Tpr`] the mean over the
    /// paths of the average per-class TPR of `ã`, in [0, 1].
    pub score: f64,
    /// The mean filtered TPR (absent in files written before it existed).
    #[serde(default)]
    pub tpr: Option<f64>,
    /// Filtered segments over true segments, pooled over the paths (absent
    /// in files written before it existed).
    #[serde(default)]
    pub segments_per_true: Option<f64>,
}

/// The coherence of the chosen filter and of the single observation on the
/// selection's paths (issue #13), and how the criterion's rules went.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChoiceCoherence {
    /// Mean filtered TPR of the chosen filter.
    pub tpr: f64,
    /// Mean TPR of the single observation.
    pub single_tpr: f64,
    /// Filtered segments ÷ true segments, pooled over the paths.
    pub segments_per_true: f64,
    /// The single observation's segments ÷ true segments.
    pub single_segments_per_true: f64,
    /// Median detection delay of the chosen filter, windows (`None` if
    /// censored or no change).
    pub median_delay_windows: Option<usize>,
    /// The single observation's.
    pub single_median_delay_windows: Option<usize>,
    /// True segments over all paths.
    pub true_segments: usize,
    /// Whether any candidate reached the single observation's TPR.
    pub eligible: bool,
    /// How the static rule went.
    pub verdict: StaticVerdict,
}

/// The chosen candidate's TPR for one class.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClassScore {
    /// The class index.
    pub class: u32,
    /// Mean TPR of the class over the paths it occurs in, in [0, 1].
    pub tpr: f64,
}

/// The result of [`select_filter`], stored in the model file: the filter to
/// deploy ([`FilterChoice::params`]) and the evidence for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilterChoice {
    /// Number of classes k.
    pub n_classes: usize,
    /// The chosen transition scheme.
    pub scheme: TransitionScheme,
    /// The chosen MSPRT threshold T.
    pub threshold: f64,
    /// Its score under [`FilterChoice::criterion`]; for
    /// [`SelectionCriterion::Tpr`] the mean over the paths of the average
    /// per-class TPR of `ã`.
    pub score: f64,
    /// The same for the unfiltered predictions `a_t` (single observation);
    /// the estimated gain of the filter is `score − single_observation_score`.
    pub single_observation_score: f64,
    /// The chosen candidate's per-class TPR.
    pub per_class: Vec<ClassScore>,
    /// The chosen candidate's mean window size `|W|` over all path windows
    /// (Tables 4.2/4.4; 0 for the static scheme).
    pub mean_window_size: f64,
    /// A24 as used in the selection.
    pub window_reading: WindowReading,
    /// A25 as used in the selection.
    pub msprt_scope: MsprtScope,
    /// The adaptive window cap used in the selection.
    pub max_window: usize,
    /// Number of estimation paths scored.
    pub n_paths: usize,
    /// Patch lengths that produced paths (empty for [`EstimationPaths::AsGiven`]).
    pub patch_lens: Vec<usize>,
    /// Patch lengths skipped because some class had no run that long.
    pub skipped_patch_lens: Vec<usize>,
    /// Every candidate's score, schemes in the given order, thresholds within.
    pub grid: Vec<CandidateScore>,
    /// The criterion (absent in files written before it existed: the TPR).
    #[serde(default)]
    pub criterion: SelectionCriterion,
    /// The paths' kind (absent in files written before it existed).
    #[serde(default)]
    pub paths: Option<EstimationPaths>,
    /// Coherence of the choice (absent in files written before it existed).
    #[serde(default)]
    pub coherence: Option<ChoiceCoherence>,
}

impl FilterChoice {
    /// The parameters of the chosen filter (input tolerance at its default).
    pub fn params(&self) -> BayesFilterParams {
        BayesFilterParams {
            n_classes: self.n_classes,
            scheme: self.scheme,
            threshold: self.threshold,
            window_reading: self.window_reading,
            msprt_scope: self.msprt_scope,
            max_window: self.max_window,
            sum_tolerance: DEFAULT_SUM_TOLERANCE,
        }
    }

    /// The best threshold of `scheme` on the estimation paths: that of its
    /// highest-scoring entry of [`grid`](Self::grid), ties to the first in
    /// grid order (the smallest T for the ascending default thresholds, A26);
    /// `None` if the grid has no entry for it with a comparable score.
    pub fn best_threshold(&self, scheme: TransitionScheme) -> Option<f64> {
        let mut best: Option<(f64, f64)> = None;
        for c in self.grid.iter().filter(|c| c.scheme == scheme) {
            if c.score > best.map_or(f64::NEG_INFINITY, |b| b.0) {
                best = Some((c.score, c.threshold));
            }
        }
        best.map(|b| b.1)
    }

    /// The filter of `scheme` at its [best threshold](Self::best_threshold)
    /// (the per-scheme comparison of Tables 4.3/4.4), options as in
    /// [`params`](Self::params); the default threshold
    /// [`DEFAULT_THRESHOLD`](super::DEFAULT_THRESHOLD) if the grid has none
    /// for it.
    pub fn params_for(&self, scheme: TransitionScheme) -> BayesFilterParams {
        let defaults = BayesFilterParams::new(self.n_classes);
        BayesFilterParams {
            scheme,
            threshold: self.best_threshold(scheme).unwrap_or(defaults.threshold),
            ..self.params()
        }
    }

    /// Checks that the stored choice describes a valid filter (for a model file
    /// read from disk).
    ///
    /// # Errors
    ///
    /// As [`BayesFilterParams::validate`].
    pub fn validate(&self) -> Result<(), FilterError> {
        self.params().validate()
    }
}

/// A path to score: windows (indices into the posterior matrix) and labels.
struct ScoringPath {
    windows: Vec<usize>,
    labels: Vec<u32>,
    true_segments: usize,
}

impl ScoringPath {
    fn new(windows: Vec<usize>, labels: Vec<u32>) -> Self {
        let true_segments = segments_of(&labels);
        ScoringPath {
            windows,
            labels,
            true_segments,
        }
    }
}

/// What one candidate achieved over all paths.
struct Evaluation {
    /// Average per-class TPR per path.
    tpr: Vec<f64>,
    /// Filtered segments per path.
    segments: Vec<usize>,
    /// Per class: (class, sum of TPRs, number of paths it occurs in); only
    /// computed for the chosen candidate.
    per_class: Vec<(u32, f64, usize)>,
    /// Pooled coherence; only for the chosen candidate.
    coherence: Option<Coherence>,
    window_sum: usize,
    windows: usize,
}

fn segments_of(x: &[u32]) -> usize {
    1 + x.windows(2).filter(|w| w[0] != w[1]).count()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Σ segments / Σ true segments.
fn pooled_ratio(segments: &[usize], paths: &[ScoringPath]) -> f64 {
    let truth: usize = paths.iter().map(|p| p.true_segments).sum();
    segments.iter().sum::<usize>() as f64 / truth.max(1) as f64
}

/// Chooses the transition scheme and MSPRT threshold that maximise the mean
/// per-class TPR of the filtered predictions on estimation paths (module docs).
///
/// `posteriors` is row-major `n × n_classes`, one classifier posterior per
/// window; `labels[i] < n_classes` and `runs[i]` describe window `i`.
///
/// # Errors
///
/// [`FilterError::InvalidParameter`] for bad `params` or `n_classes`;
/// [`FilterError::LengthMismatch`], [`FilterError::Empty`],
/// [`FilterError::LabelOutOfRange`] for inconsistent input;
/// [`FilterError::AtWindow`] for a posterior that is not a finite distribution;
/// [`FilterError::NoEstimationPath`] if no patch length yields a path;
/// [`FilterError::Path`] for other path-construction failures.
pub fn select_filter(
    posteriors: &[f64],
    n_classes: usize,
    labels: &[u32],
    runs: &[u32],
    params: &SelectionParams,
) -> Result<FilterChoice, FilterError> {
    params.validate()?;
    check_n_classes(n_classes)?;
    let k = n_classes;
    let n = labels.len();
    if n == 0 {
        return Err(FilterError::Empty);
    }
    if runs.len() != n {
        return Err(FilterError::LengthMismatch {
            what: "runs",
            got: runs.len(),
            expected: n,
        });
    }
    if posteriors.len() != n * k {
        return Err(FilterError::LengthMismatch {
            what: "posteriors",
            got: posteriors.len(),
            expected: n * k,
        });
    }
    for (window, &label) in labels.iter().enumerate() {
        if label as usize >= k {
            return Err(FilterError::LabelOutOfRange {
                window,
                label,
                n_classes: k,
            });
        }
    }
    // Checked once here; the candidates' filters take the rows as they are.
    let checked = Posteriors::new(posteriors, k, params.sum_tolerance)?;

    let PathSet {
        paths,
        used: patch_lens,
        skipped: skipped_patch_lens,
    } = build_paths(labels, runs, params)?;

    let filter_params = |scheme: TransitionScheme, threshold: f64| BayesFilterParams {
        n_classes: k,
        scheme,
        threshold,
        window_reading: params.window_reading,
        msprt_scope: params.msprt_scope,
        max_window: params.max_window,
        sum_tolerance: params.sum_tolerance,
    };
    let candidates: Vec<(TransitionScheme, f64)> = params
        .schemes
        .iter()
        .flat_map(|&s| params.thresholds.iter().map(move |&t| (s, t)))
        .collect();
    let evaluations: Vec<Evaluation> = candidates
        .par_iter()
        .map(|&(s, t)| evaluate(filter_params(s, t), &checked, &paths, false))
        .collect::<Result<_, _>>()?;

    // The single observation on the same paths.
    let mut single_eval = Evaluation {
        tpr: vec![],
        segments: vec![],
        per_class: vec![],
        coherence: None,
        window_sum: 0,
        windows: 0,
    };
    let coherence_params = CoherenceParams::default();
    for path in &paths {
        let single: Vec<u32> = path
            .windows
            .iter()
            .map(|&w| terrain_dsp::log_space::argmax(&posteriors[w * k..(w + 1) * k]) as u32)
            .collect();
        single_eval.tpr.push(average_tpr(&path.labels, &single)?);
        single_eval.segments.push(segments_of(&single));
        let c = path_coherence(&path.labels, &single, &coherence_params)?;
        match &mut single_eval.coherence {
            Some(pooled) => pooled.merge(&c),
            None => single_eval.coherence = Some(c),
        }
    }
    let criterion = params.criterion;
    let path_scores = |e: &Evaluation| -> Vec<f64> {
        e.tpr
            .iter()
            .zip(&e.segments)
            .zip(&paths)
            .map(|((&t, &s), p)| criterion.path_score(t, s, p.true_segments))
            .collect()
    };
    let scored: Vec<Scored> = candidates
        .iter()
        .zip(&evaluations)
        .map(|(&(scheme, threshold), e)| Scored {
            scheme,
            threshold,
            path_scores: path_scores(e),
            tpr: mean(&e.tpr),
        })
        .collect();
    let single_tpr = mean(&single_eval.tpr);
    let (best, eligible, verdict) = choose(&criterion, params.threshold_tie, &scored, single_tpr);
    let (scheme, threshold) = candidates[best];
    // Runs the winner once more for its per-class TPRs and coherence
    // (deterministic: the same score and window sizes).
    let chosen = evaluate(filter_params(scheme, threshold), &checked, &paths, true)?;
    let delay = |e: &Evaluation| {
        e.coherence
            .as_ref()
            .and_then(|c| c.delay_quantiles().median_windows)
    };
    let coherence = ChoiceCoherence {
        tpr: mean(&chosen.tpr),
        single_tpr,
        segments_per_true: pooled_ratio(&chosen.segments, &paths),
        single_segments_per_true: pooled_ratio(&single_eval.segments, &paths),
        median_delay_windows: delay(&chosen),
        single_median_delay_windows: delay(&single_eval),
        true_segments: paths.iter().map(|p| p.true_segments).sum(),
        eligible,
        verdict,
    };

    Ok(FilterChoice {
        n_classes: k,
        scheme,
        threshold,
        score: scored[best].score(),
        single_observation_score: mean(&path_scores(&single_eval)),
        per_class: chosen
            .per_class
            .iter()
            .filter(|(_, _, count)| *count > 0)
            .map(|&(class, sum, count)| ClassScore {
                class,
                tpr: sum / count as f64,
            })
            .collect(),
        mean_window_size: chosen.window_sum as f64 / chosen.windows.max(1) as f64,
        window_reading: params.window_reading,
        msprt_scope: params.msprt_scope,
        max_window: params.max_window,
        n_paths: paths.len(),
        patch_lens,
        skipped_patch_lens,
        grid: scored
            .iter()
            .zip(&evaluations)
            .map(|(c, e)| CandidateScore {
                scheme: c.scheme,
                threshold: c.threshold,
                score: c.score(),
                tpr: Some(c.tpr),
                segments_per_true: Some(pooled_ratio(&e.segments, &paths)),
            })
            .collect(),
        criterion,
        paths: Some(params.paths.clone()),
        coherence: Some(coherence),
    })
}

/// The coherence measures of one path, window times in windows.
fn path_coherence(
    truth: &[u32],
    pred: &[u32],
    params: &CoherenceParams,
) -> Result<Coherence, FilterError> {
    let times: Vec<f64> = (0..truth.len()).map(|i| i as f64).collect();
    Coherence::new(truth, pred, &times, params).map_err(FilterError::from)
}

/// The estimation paths, the patch lengths used and those skipped.
struct PathSet {
    paths: Vec<ScoringPath>,
    used: Vec<usize>,
    skipped: Vec<usize>,
}

/// Builds the estimation paths of `params.paths`.
fn build_paths(
    labels: &[u32],
    runs: &[u32],
    params: &SelectionParams,
) -> Result<PathSet, FilterError> {
    let indices: Vec<usize> = (0..labels.len()).collect();
    let (patch_lens, paths_per_patch_len, construction) = match &params.paths {
        EstimationPaths::Artificial {
            patch_lens,
            paths_per_patch_len,
            construction,
        } => (patch_lens, paths_per_patch_len, construction),
        EstimationPaths::AsGiven => {
            return Ok(PathSet {
                paths: vec![ScoringPath::new(indices, labels.to_vec())],
                used: Vec::new(),
                skipped: Vec::new(),
            });
        }
        EstimationPaths::Natural { reruns } => {
            let pool = WindowPool::new(labels, runs, &indices)?;
            let paths = rerun_seeds(params.seed, *reruns)
                .par_iter()
                .map(|&seed| {
                    let p = NaturalPathParams {
                        dwell: Dwell::WholeRuns,
                        seed,
                    };
                    natural_path(&pool, &p).map(|p| {
                        let (windows, labels, _) = p.into_parts();
                        ScoringPath::new(windows, labels)
                    })
                })
                .collect::<Result<Vec<_>, PathError>>()?;
            return Ok(PathSet {
                paths,
                used: Vec::new(),
                skipped: Vec::new(),
            });
        }
    };
    let pool = WindowPool::new(labels, runs, &indices)?;
    let per_len = *paths_per_patch_len;
    let seeds = rerun_seeds(params.seed, patch_lens.len() * per_len);
    let mut paths = Vec::new();
    let (mut used, mut skipped) = (Vec::new(), Vec::new());
    for (l, &patch_len) in patch_lens.iter().enumerate() {
        let built: Result<Vec<ScoringPath>, PathError> = seeds[l * per_len..(l + 1) * per_len]
            .par_iter()
            .map(|&seed| {
                let path_params = ArtificialPathParams {
                    patch_len,
                    construction: *construction,
                    seed,
                };
                artificial_path(&pool, &path_params).map(|p| {
                    let (windows, labels, _) = p.into_parts();
                    ScoringPath::new(windows, labels)
                })
            })
            .collect();
        match built {
            Ok(built) => {
                used.push(patch_len);
                paths.extend(built.into_iter().filter(|p| !p.windows.is_empty()));
            }
            // Block availability does not depend on the seed: skip the length.
            Err(PathError::NoCompleteBlock { .. }) => skipped.push(patch_len),
            Err(e) => return Err(e.into()),
        }
    }
    if paths.is_empty() {
        return Err(FilterError::NoEstimationPath {
            patch_lens: patch_lens.clone(),
        });
    }
    Ok(PathSet {
        paths,
        used,
        skipped,
    })
}

/// Runs one candidate filter over every path, through the engine's
/// [`FilterStage`].
fn evaluate(
    params: BayesFilterParams,
    posteriors: &Posteriors<&[f64]>,
    paths: &[ScoringPath],
    with_details: bool,
) -> Result<Evaluation, FilterError> {
    let k = params.n_classes;
    let mut stage = FilterStage::new(params)?;
    let mut predictions: Vec<u32> = Vec::new();
    let mut e = Evaluation {
        tpr: Vec::with_capacity(paths.len()),
        segments: Vec::with_capacity(paths.len()),
        per_class: (0..k as u32).map(|c| (c, 0.0, 0)).collect(),
        coherence: None,
        window_sum: 0,
        windows: 0,
    };
    let coherence_params = CoherenceParams::default();
    for path in paths {
        predictions.clear();
        let mut window_sum = 0;
        stage.run_path(posteriors, &path.windows, |step| {
            predictions.push(step.filtered_class as u32);
            window_sum += step.window_size;
        })?;
        e.window_sum += window_sum;
        e.windows += path.windows.len();
        e.tpr.push(average_tpr(&path.labels, &predictions)?);
        e.segments.push(segments_of(&predictions));
        if with_details {
            for recall in per_class_tpr(&path.labels, &predictions)? {
                if let Some(entry) = e.per_class.get_mut(recall.class as usize) {
                    entry.1 += recall.recall;
                    entry.2 += 1;
                }
            }
            let c = path_coherence(&path.labels, &predictions, &coherence_params)?;
            match &mut e.coherence {
                Some(pooled) => pooled.merge(&c),
                None => e.coherence = Some(c),
            }
        }
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(p: &SelectionParams) -> &'static str {
        match p.validate() {
            Err(FilterError::InvalidParameter { field, .. }) => field,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn grid_is_the_dissertations() {
        let g = threshold_grid();
        assert_eq!(
            g,
            [0.51, 0.56, 0.61, 0.66, 0.71, 0.76, 0.81, 0.86, 0.91, 0.96]
        );
        let p = SelectionParams::default();
        p.validate().unwrap();
        assert_eq!(p.schemes.len() * p.thresholds.len(), 70);
    }

    #[test]
    fn schemes_must_be_non_empty_and_valid() {
        let mut p = SelectionParams {
            schemes: vec![],
            ..Default::default()
        };
        assert_eq!(field_of(&p), "schemes");
        p.schemes = vec![
            TransitionScheme::Static,
            TransitionScheme::ConstantWindow(0),
        ];
        assert_eq!(field_of(&p), "schemes");
    }

    #[test]
    fn thresholds_must_be_non_empty_and_in_range() {
        let mut p = SelectionParams {
            thresholds: vec![],
            ..Default::default()
        };
        assert_eq!(field_of(&p), "thresholds");
        p.thresholds = vec![0.6, 1.0];
        assert_eq!(field_of(&p), "thresholds");
    }

    #[test]
    fn paths_must_have_lengths_and_counts() {
        let mut p = SelectionParams {
            paths: EstimationPaths::Artificial {
                patch_lens: vec![],
                paths_per_patch_len: 3,
                construction: Construction::Rounds,
            },
            ..Default::default()
        };
        assert_eq!(field_of(&p), "patch_lens");
        p.paths = EstimationPaths::Artificial {
            patch_lens: vec![2, 0],
            paths_per_patch_len: 3,
            construction: Construction::Rounds,
        };
        assert_eq!(field_of(&p), "patch_lens");
        p.paths = EstimationPaths::Artificial {
            patch_lens: vec![2],
            paths_per_patch_len: 0,
            construction: Construction::Rounds,
        };
        assert_eq!(field_of(&p), "paths_per_patch_len");
        p.paths = EstimationPaths::AsGiven;
        p.validate().unwrap();
    }

    #[test]
    fn filter_options_are_checked() {
        let mut p = SelectionParams {
            max_window: 0,
            ..Default::default()
        };
        assert_eq!(field_of(&p), "max_window");
        p.max_window = 16;
        p.sum_tolerance = 0.0;
        assert_eq!(field_of(&p), "sum_tolerance");
    }

    #[test]
    fn params_are_plain_serde_data() {
        let p: SelectionParams = serde_json::from_str("{}").unwrap();
        assert_eq!(p, SelectionParams::default());
        let p: SelectionParams =
            serde_json::from_str(r#"{"paths": "AsGiven", "threshold_tie": "Largest"}"#).unwrap();
        assert_eq!(
            (p.paths, p.threshold_tie),
            (EstimationPaths::AsGiven, ThresholdTie::Largest)
        );
        assert!(serde_json::from_str::<SelectionParams>(r#"{"seeed": 1}"#).is_err());
    }

    #[test]
    fn per_scheme_thresholds_take_the_first_best() {
        let entry = |scheme, threshold, score| CandidateScore {
            scheme,
            threshold,
            score,
            tpr: None,
            segments_per_true: None,
        };
        let (s, a) = (TransitionScheme::Static, TransitionScheme::AdaptiveWindow);
        let choice = FilterChoice {
            n_classes: 3,
            scheme: a,
            threshold: 0.61,
            score: 0.9,
            single_observation_score: 0.8,
            per_class: vec![],
            mean_window_size: 4.0,
            window_reading: WindowReading::BareInteger,
            msprt_scope: MsprtScope::default(),
            max_window: 64,
            n_paths: 1,
            patch_lens: vec![2],
            skipped_patch_lens: vec![],
            grid: vec![
                entry(s, 0.51, 0.7),
                entry(s, 0.56, 0.8),
                entry(s, 0.61, 0.8),
                entry(a, 0.51, f64::NAN),
                entry(a, 0.61, 0.9),
            ],
            criterion: SelectionCriterion::Tpr,
            paths: None,
            coherence: None,
        };
        assert_eq!(choice.best_threshold(s), Some(0.56));
        assert_eq!(choice.best_threshold(a), Some(0.61));
        assert_eq!(
            choice.best_threshold(TransitionScheme::ConstantWindow(4)),
            None
        );
        let p = choice.params_for(s);
        assert_eq!((p.scheme, p.threshold, p.max_window), (s, 0.56, 64));
        assert_eq!(p.window_reading, WindowReading::BareInteger);
        let none = choice.params_for(TransitionScheme::ConstantWindow(4));
        assert_eq!(none.threshold, crate::bayes_filter::DEFAULT_THRESHOLD);
    }

    #[test]
    fn input_is_checked() {
        let p = SelectionParams::default();
        let post = [0.5, 0.5, 0.9, 0.1];
        assert!(matches!(
            select_filter(&post, 1, &[0, 0], &[0, 0], &p),
            Err(FilterError::InvalidParameter {
                field: "n_classes",
                ..
            })
        ));
        assert!(matches!(
            select_filter(&post, 2, &[], &[], &p),
            Err(FilterError::Empty)
        ));
        assert!(matches!(
            select_filter(&post, 2, &[0, 0], &[0], &p),
            Err(FilterError::LengthMismatch { what: "runs", .. })
        ));
        assert!(matches!(
            select_filter(&post[..3], 2, &[0, 0], &[0, 0], &p),
            Err(FilterError::LengthMismatch {
                what: "posteriors",
                ..
            })
        ));
        assert!(matches!(
            select_filter(&post, 2, &[0, 2], &[0, 0], &p),
            Err(FilterError::LabelOutOfRange {
                window: 1,
                label: 2,
                ..
            })
        ));
        let bad = [0.5, 0.5, f64::NAN, 0.1];
        let err = select_filter(&bad, 2, &[0, 1], &[0, 0], &p).unwrap_err();
        assert!(
            matches!(err, FilterError::AtWindow { window: 1, .. }),
            "{err}"
        );
        // Two windows cannot make a patch of 2 per class: no path at all.
        let err = select_filter(&post, 2, &[0, 1], &[0, 0], &p).unwrap_err();
        assert!(matches!(err, FilterError::NoEstimationPath { .. }), "{err}");
    }
}
