//! Public-API tests of the threshold and scheme selection (ALGORITHMS.md §3.4,
//! §12 "Bayes filter") on synthetic problems with known answers: the chosen
//! filter against the criterion recomputed from scratch (fresh filters on the
//! documented artificial paths), tie rules, reproducibility across seeds and
//! thread counts, skipped patch lengths, and the threshold split end to end.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrain_eval::metrics::average_tpr;
use terrain_eval::paths::{ArtificialPathParams, WindowPool, artificial_path, rerun_seeds};
use terrain_filter::bayes_filter::{
    BayesFilterParams, DEFAULT_SUM_TOLERANCE, EstimationPaths, FilterChoice, MsprtScope, Posterior,
    PosteriorBayesFilter, SelectionParams, ThresholdTie, TransitionScheme, select_filter,
    threshold_grid,
};

/// Synthetic estimation set: `k` classes, `runs_per_class` single-class runs of
/// `run_len` windows. Every window's posterior puts `confidence` on a class; with
/// probability `error_rate` (never twice in a row) that class is a random wrong
/// one, else the true one.
struct Synthetic {
    k: usize,
    posteriors: Vec<f64>,
    labels: Vec<u32>,
    runs: Vec<u32>,
}

fn synthetic(
    k: usize,
    runs_per_class: usize,
    run_len: usize,
    confidence: f64,
    error_rate: f64,
    seed: u64,
) -> Synthetic {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut posteriors, mut labels, mut runs) = (Vec::new(), Vec::new(), Vec::new());
    let rest = (1.0 - confidence) / (k - 1) as f64;
    for run in 0..k * runs_per_class {
        let class = run % k;
        let mut previous_wrong = false;
        for _ in 0..run_len {
            let wrong = !previous_wrong && rng.random_bool(error_rate);
            previous_wrong = wrong;
            let shown = if wrong {
                (class + rng.random_range(1..k)) % k
            } else {
                class
            };
            posteriors.extend((0..k).map(|i| if i == shown { confidence } else { rest }));
            labels.push(class as u32);
            runs.push(run as u32);
        }
    }
    Synthetic {
        k,
        posteriors,
        labels,
        runs,
    }
}

/// The default selection on `paths_per_patch_len` artificial paths per patch
/// length (default construction).
fn artificial_paths(patch_lens: Vec<usize>, paths_per_patch_len: usize) -> SelectionParams {
    SelectionParams {
        paths: EstimationPaths::Artificial {
            patch_lens,
            paths_per_patch_len,
            construction: Default::default(),
        },
        ..Default::default()
    }
}

/// The best score of `scheme` over the threshold grid.
fn best_score_of(choice: &FilterChoice, scheme: TransitionScheme) -> f64 {
    choice
        .grid
        .iter()
        .filter(|c| c.scheme == scheme)
        .map(|c| c.score)
        .fold(0.0, f64::max)
}

fn select(data: &Synthetic, params: &SelectionParams) -> FilterChoice {
    select_filter(&data.posteriors, data.k, &data.labels, &data.runs, params).unwrap()
}

/// The criterion of §3.4 recomputed independently: the documented paths, a fresh
/// filter per path, the mean average TPR.
fn brute_force_scores(data: &Synthetic, params: &SelectionParams) -> Vec<f64> {
    let (patch_lens, paths_per_patch_len, construction) = match &params.paths {
        EstimationPaths::Artificial {
            patch_lens,
            paths_per_patch_len,
            construction,
        } => (patch_lens, *paths_per_patch_len, *construction),
        other => panic!("artificial paths expected, got {other:?}"),
    };
    let indices: Vec<usize> = (0..data.labels.len()).collect();
    let pool = WindowPool::new(&data.labels, &data.runs, &indices).unwrap();
    let seeds = rerun_seeds(params.seed, patch_lens.len() * paths_per_patch_len);
    let mut paths = Vec::new();
    for (l, &patch_len) in patch_lens.iter().enumerate() {
        for r in 0..paths_per_patch_len {
            let p = ArtificialPathParams {
                patch_len,
                construction,
                seed: seeds[l * paths_per_patch_len + r],
            };
            paths.push(artificial_path(&pool, &p).unwrap());
        }
    }
    let k = data.k;
    let mut scores = Vec::new();
    for &scheme in &params.schemes {
        for &threshold in &params.thresholds {
            let mut sum = 0.0;
            for path in &paths {
                let mut f = PosteriorBayesFilter::new(
                    BayesFilterParams::new(k)
                        .with_scheme(scheme)
                        .with_threshold(threshold),
                )
                .unwrap();
                let pred: Vec<u32> = path
                    .windows()
                    .iter()
                    .map(|&w| {
                        let p = &data.posteriors[w * k..(w + 1) * k];
                        f.step(Posterior::new(p, k, DEFAULT_SUM_TOLERANCE).unwrap())
                            .unwrap()
                            .filtered_class as u32
                    })
                    .collect();
                sum += average_tpr(path.labels(), &pred).unwrap();
            }
            scores.push(sum / paths.len() as f64);
        }
    }
    scores
}

#[test]
fn selection_filters_isolated_confident_errors_with_a_window() {
    // 20 % isolated errors, as confident as the correct windows (0.6 of 3
    // classes), on patches of 16 and 32 windows: the static scheme cannot tell an
    // error from a transition, so at best it follows the classifier (TPR ≈ 0.8);
    // a window of mostly the true class outweighs the likelihood ratio
    // 0.6/0.2 = 3 of an isolated error, at a lag of a few windows per transition.
    let data = synthetic(3, 3, 96, 0.6, 0.2, 1);
    let params = artificial_paths(vec![16, 32], 10);
    let choice = select(&data, &params);
    assert_ne!(choice.scheme, TransitionScheme::Static, "{choice:?}");
    let best_static = best_score_of(&choice, TransitionScheme::Static);
    assert!(
        choice.score > best_static + 0.05,
        "{} vs {best_static}",
        choice.score
    );
    assert!(choice.score > choice.single_observation_score + 0.05);
    assert_eq!(choice.n_paths, 20);
    assert_eq!(choice.patch_lens, vec![16, 32]);
    assert!(choice.skipped_patch_lens.is_empty());
    assert_eq!(choice.per_class.len(), 3);
    assert!(choice.mean_window_size > 1.0);

    // The grid equals the criterion recomputed from scratch, and the choice is
    // its maximum with ties to the smallest T, then the earlier scheme.
    let scores = brute_force_scores(&data, &params);
    let grid: Vec<f64> = choice.grid.iter().map(|c| c.score).collect();
    assert_eq!(grid, scores);
    let max = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let first = choice
        .grid
        .iter()
        .filter(|c| c.score == max)
        .min_by(|a, b| a.threshold.total_cmp(&b.threshold))
        .unwrap();
    assert_eq!(
        (choice.scheme, choice.threshold),
        (first.scheme, first.threshold)
    );
    assert_eq!(choice.score, max);
}

#[test]
fn selection_prefers_the_static_scheme_for_a_perfect_classifier() {
    // Every posterior is right with p = 0.52 and patches are short. The static
    // scheme is memoryless, so for T < 0.52 it follows the classifier with no
    // delay and reaches the maximum score 1; a scheme can at most tie, and ties
    // go to the smallest T, then to the scheme listed first (static). Windows
    // still vote for the old class at a transition: most of them lag (w = 2
    // happens to tie here).
    let data = synthetic(3, 3, 40, 0.52, 0.0, 2);
    let params = artificial_paths(vec![2, 3], 5);
    let choice = select(&data, &params);
    assert_eq!(
        (choice.scheme, choice.threshold, choice.score),
        (TransitionScheme::Static, 0.51, 1.0),
        "{choice:?}"
    );
    let best_of = |scheme| best_score_of(&choice, scheme);
    for scheme in [
        TransitionScheme::ConstantWindow(4),
        TransitionScheme::ConstantWindow(32),
        TransitionScheme::AdaptiveWindow,
    ] {
        assert!(best_of(scheme) < 0.9, "{scheme}: {}", best_of(scheme));
    }
    // T ≥ 0.56 exceeds every posterior: the static filter never leaves ã_1.
    let held = choice
        .grid
        .iter()
        .find(|c| c.scheme == TransitionScheme::Static && c.threshold == 0.56)
        .unwrap();
    assert!(held.score < 0.5);
}

#[test]
fn threshold_ties_follow_a26_and_its_alternative() {
    // A perfect, confident classifier: the static scheme scores 1 at every T.
    let data = synthetic(3, 2, 30, 0.99, 0.0, 3);
    let mut params = SelectionParams {
        schemes: vec![TransitionScheme::Static],
        paths: EstimationPaths::AsGiven,
        ..Default::default()
    };
    let choice = select(&data, &params);
    assert_eq!((choice.threshold, choice.score), (0.51, 1.0));
    assert_eq!(choice.n_paths, 1);
    assert!(choice.patch_lens.is_empty());
    assert_eq!(choice.single_observation_score, 1.0);
    params.threshold_tie = ThresholdTie::Largest;
    let choice = select(&data, &params);
    assert_eq!((choice.threshold, choice.score), (0.96, 1.0));
}

#[test]
fn selection_is_reproducible_and_thread_independent() {
    let data = synthetic(5, 3, 50, 0.8, 0.1, 4);
    let params = SelectionParams {
        seed: 11,
        ..artificial_paths(vec![2, 4, 8, 16, 32], 3)
    };
    let in_pool = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| select(&data, &params))
    };
    let a = in_pool(1);
    let b = in_pool(3);
    assert_eq!(a, b);
    assert_eq!(select(&data, &params), a);
    // Another seed draws other paths.
    let other = select(
        &data,
        &SelectionParams {
            seed: 12,
            ..params.clone()
        },
    );
    assert_ne!(other.grid, a.grid);
    // The choice is plain data for the model file, and describes a valid filter.
    let json = serde_json::to_string(&a).unwrap();
    let back: FilterChoice = serde_json::from_str(&json).unwrap();
    assert_eq!(back, a);
    back.validate().unwrap();
    let params = back.params();
    assert_eq!((params.scheme, params.threshold), (a.scheme, a.threshold));
    assert_eq!(params.msprt_scope, MsprtScope::AllSchemes);
    assert_eq!(threshold_grid().len(), 10);
}

#[test]
fn selection_skips_patch_lengths_no_class_can_fill() {
    // Runs of 10 windows: patches of 16 and 32 cannot be built.
    let data = synthetic(3, 4, 10, 0.8, 0.1, 5);
    let choice = select(&data, &SelectionParams::default());
    assert_eq!(choice.patch_lens, vec![2, 4, 8]);
    assert_eq!(choice.skipped_patch_lens, vec![16, 32]);
    assert_eq!(choice.n_paths, 30);
}

#[test]
fn split_then_select_end_to_end() {
    use terrain_filter::bayes_filter::{ThresholdSplitParams, threshold_split};
    let data = synthetic(3, 6, 40, 0.85, 0.1, 6);
    let split =
        threshold_split(&data.labels, &data.runs, &ThresholdSplitParams::default()).unwrap();
    // Two of six runs per class estimate.
    assert_eq!(split.estimation().len(), 3 * 2 * 40);
    let k = data.k;
    let posteriors: Vec<f64> = split
        .estimation()
        .iter()
        .flat_map(|&w| data.posteriors[w * k..(w + 1) * k].iter().copied())
        .collect();
    let labels: Vec<u32> = split.estimation().iter().map(|&w| data.labels[w]).collect();
    let choice = select_filter(
        &posteriors,
        k,
        &labels,
        split.estimation_groups(),
        &SelectionParams::default(),
    )
    .unwrap();
    assert!(
        choice.score >= choice.single_observation_score,
        "{choice:?}"
    );
}

/// Natural paths and the TPR-and-coherence criterion (issue #13 item 4).
fn natural(schemes: Vec<TransitionScheme>, reruns: usize) -> SelectionParams {
    use terrain_filter::bayes_filter::{CoherenceWeights, SelectionCriterion};
    SelectionParams {
        schemes,
        paths: EstimationPaths::Natural { reruns },
        criterion: SelectionCriterion::TprAndCoherence(CoherenceWeights::default()),
        ..Default::default()
    }
}

fn with_dwell(d: usize) -> Vec<TransitionScheme> {
    let mut s = TransitionScheme::CANDIDATES.to_vec();
    s.push(TransitionScheme::ExpectedDwell(d));
    s
}

/// The criterion recomputed independently on the documented natural paths:
/// per path TPR − 0.01·max(0, segments/true segments − 1), the mean.
fn brute_force_natural(data: &Synthetic, params: &SelectionParams) -> Vec<f64> {
    use terrain_eval::paths::{Dwell, NaturalPathParams, natural_path};
    let EstimationPaths::Natural { reruns } = params.paths else {
        panic!("natural paths expected")
    };
    let indices: Vec<usize> = (0..data.labels.len()).collect();
    let pool = WindowPool::new(&data.labels, &data.runs, &indices).unwrap();
    let paths: Vec<_> = rerun_seeds(params.seed, reruns)
        .into_iter()
        .map(|seed| {
            natural_path(
                &pool,
                &NaturalPathParams {
                    dwell: Dwell::WholeRuns,
                    seed,
                },
            )
            .unwrap()
        })
        .collect();
    let segments = |x: &[u32]| 1 + x.windows(2).filter(|w| w[0] != w[1]).count();
    let k = data.k;
    let mut scores = vec![];
    for &scheme in &params.schemes {
        for &threshold in &params.thresholds {
            let mut sum = 0.0;
            for path in &paths {
                let mut f = PosteriorBayesFilter::new(
                    BayesFilterParams::new(k)
                        .with_scheme(scheme)
                        .with_threshold(threshold),
                )
                .unwrap();
                let pred: Vec<u32> = path
                    .windows()
                    .iter()
                    .map(|&w| {
                        let p = &data.posteriors[w * k..(w + 1) * k];
                        f.step(Posterior::new(p, k, DEFAULT_SUM_TOLERANCE).unwrap())
                            .unwrap()
                            .filtered_class as u32
                    })
                    .collect();
                let ratio = segments(&pred) as f64 / segments(path.labels()) as f64;
                sum += average_tpr(path.labels(), &pred).unwrap() - 0.01 * (ratio - 1.0).max(0.0);
            }
            scores.push(sum / paths.len() as f64);
        }
    }
    scores
}

#[test]
fn long_dwell_and_noisy_posteriors_choose_a_temporal_scheme() {
    use terrain_filter::bayes_filter::StaticVerdict;
    // Runs of 150 windows, 30 % isolated errors as confident as the truth
    // (0.9): the single observation flickers; a temporal filter holds.
    let data = synthetic(3, 3, 150, 0.9, 0.3, 21);
    let params = natural(with_dwell(150), 8);
    let choice = select(&data, &params);
    assert_ne!(choice.scheme, TransitionScheme::Static, "{choice:?}");
    let c = choice.coherence.unwrap();
    assert_eq!(c.verdict, StaticVerdict::Temporal);
    assert!(c.eligible);
    assert!(c.tpr > c.single_tpr + 0.05, "{c:?}");
    assert!(
        c.segments_per_true * 5.0 < c.single_segments_per_true,
        "{c:?}"
    );
    assert!(choice.score > choice.single_observation_score + 0.1);
    assert_eq!(choice.n_paths, 8);
    // Every path holds every window once; 9 runs of 3 classes in random
    // order make 9 true segments less the joins of equal classes.
    assert!(c.true_segments <= 8 * 9);

    // The grid is the criterion recomputed from scratch.
    let scores = brute_force_natural(&data, &params);
    let grid: Vec<f64> = choice.grid.iter().map(|c| c.score).collect();
    assert_eq!(grid.len(), scores.len());
    for (g, s) in grid.iter().zip(&scores) {
        assert!((g - s).abs() < 1e-12, "{g} vs {s}");
    }
    // The static scheme's best is measurably below the choice.
    assert!(best_score_of(&choice, TransitionScheme::Static) < choice.score - 0.05);
}

#[test]
fn labels_independent_from_window_to_window_choose_the_static_scheme() {
    use terrain_filter::bayes_filter::StaticVerdict;
    // A new terrain every window, drawn at random; the classifier is right
    // 85 % of the time, at a confidence drawn from [0.55, 0.95]. Nothing
    // persists, so a temporal model can only pull a window towards its
    // predecessors' class, and on the less confident windows it does: the
    // static scheme (which follows the posterior for T < 0.55) must win,
    // and measurably.
    let (k, n) = (3, 1200);
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let (mut posteriors, mut labels, mut runs) = (vec![], vec![], vec![]);
    for i in 0..n {
        let class = rng.random_range(0..k);
        let shown = if rng.random_bool(0.15) {
            (class + rng.random_range(1..k)) % k
        } else {
            class
        };
        let confidence = rng.random_range(0.55..0.95);
        let rest = (1.0 - confidence) / (k - 1) as f64;
        posteriors.extend((0..k).map(|j| if j == shown { confidence } else { rest }));
        labels.push(class as u32);
        runs.push((i / 100) as u32);
    }
    let data = Synthetic {
        k,
        posteriors,
        labels,
        runs,
    };
    // Every scheme with a memory (w ≥ 4, adaptive, the dwell scheme with the
    // D = 2 that such labels give) is measurably worse.
    let schemes = vec![
        TransitionScheme::Static,
        TransitionScheme::ConstantWindow(4),
        TransitionScheme::ConstantWindow(16),
        TransitionScheme::AdaptiveWindow,
        TransitionScheme::ExpectedDwell(2),
    ];
    let choice = select(&data, &natural(schemes.clone(), 6));
    let c = choice.coherence.unwrap();
    assert_eq!(choice.scheme, TransitionScheme::Static, "{choice:?}");
    // Each of them falls below the single observation's TPR, so none is even
    // eligible, and the static one has nothing to beat.
    assert_eq!(c.verdict, StaticVerdict::NoContest);
    for &scheme in &schemes[1..] {
        let best = best_score_of(&choice, scheme);
        assert!(best < choice.score - 0.005, "{scheme:?}: {best}");
        let tpr = choice
            .grid
            .iter()
            .filter(|g| g.scheme == scheme)
            .map(|g| g.tpr.unwrap())
            .fold(0.0, f64::max);
        assert!(tpr < c.single_tpr, "{scheme:?}: {tpr}");
    }
    assert!((c.tpr - c.single_tpr).abs() < 1e-12, "{c:?}");
    // With every candidate, w = 2 behaves exactly as the static scheme here
    // (its two-prediction window carries no persistence to speak of): a tie
    // is not a measurable win, so it is kept, and it costs nothing, since
    // its estimates are the static scheme's.
    let all = select(&data, &natural(with_dwell(2), 6));
    let c_all = all.coherence.unwrap();
    assert_eq!(all.score, best_score_of(&all, TransitionScheme::Static));
    assert_eq!(c_all.tpr, c.tpr);
    assert_eq!(c_all.verdict, StaticVerdict::Temporal);
}
