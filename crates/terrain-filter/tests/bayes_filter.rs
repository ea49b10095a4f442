//! Public-API tests of the posterior Bayes filter, the MSPRT hold and the
//! threshold and scheme selection (ALGORITHMS.md §3, §12 "Bayes filter").
//!
//! - a brute-force forward filter in matrix form (explicit k × k matrices,
//!   `p_t ∝ P_t ⊙ (M p_{t−1})`, a `Vec` window transcribed from the pseudo-code
//!   of §3.3) against the streaming filter, for every scheme and both A24
//!   readings, over random posterior sequences;
//! - properties (proptest): filtered posteriors sum to 1, the static scheme with
//!   T = 0.5 is the single-observation argmax, correct posteriors keep the filter
//!   on the true class;
//! - hand-checked 3-class sequences for every branch of Fig. 4.2 (exact values
//!   from rational arithmetic, `fractions.Fraction`, see `toy_sequences`);
//! - determinism.
//!
//! The threshold and scheme selection has its own file, `selection.rs`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrain_filter::bayes_filter::{
    BayesFilterParams, DEFAULT_SUM_TOLERANCE, FilterError, FilterStep, MsprtDecision, Posterior,
    PosteriorBayesFilter, TransitionScheme, WindowReading,
};

// ---------------------------------------------------------------------------
// The oracle: §3.3 transcribed with explicit matrices and a Vec window.
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, PartialEq)]
struct OracleStep {
    filtered: Vec<f64>,
    filtered_class: usize,
    window_size: usize,
    branch: &'static str,
}

fn argmax(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate() {
        if x > v[best] {
            best = i;
        }
    }
    best
}

/// Explicit k × k matrix `m[i][j] = p(c_t = i | c_{t−1} = j)`.
fn matrix(scheme: TransitionScheme, window: &[usize], k: usize) -> Vec<Vec<f64>> {
    if scheme == TransitionScheme::Static {
        return vec![vec![1.0 / k as f64; k]; k];
    }
    if let TransitionScheme::ExpectedDwell(d) = scheme {
        // m_ii = 1 − 1/D, the rest shared alike by the other classes.
        let stay = 1.0 - 1.0 / d as f64;
        return (0..k)
            .map(|i| {
                (0..k)
                    .map(|j| {
                        if i == j {
                            stay
                        } else {
                            (1.0 - stay) / (k as f64 - 1.0)
                        }
                    })
                    .collect()
            })
            .collect();
    }
    let len = window.len() as f64;
    let diag: Vec<f64> = (0..k)
        .map(|j| (window.iter().filter(|&&a| a == j).count() as f64 + 1.0) / (len + k as f64))
        .collect();
    (0..k)
        .map(|i| {
            (0..k)
                .map(|j| {
                    if i == j {
                        diag[j]
                    } else {
                        (1.0 - diag[j]) / (k as f64 - 1.0)
                    }
                })
                .collect()
        })
        .collect()
}

fn oracle(
    posteriors: &[Vec<f64>],
    scheme: TransitionScheme,
    threshold: f64,
    reading: WindowReading,
) -> Vec<OracleStep> {
    let k = posteriors[0].len();
    let adaptive = scheme == TransitionScheme::AdaptiveWindow;
    let bare = adaptive && reading == WindowReading::BareInteger;
    let mut p = posteriors[0].clone();
    let mut held = argmax(&posteriors[0]);
    let mut window = vec![held];
    let mut w = 1usize; // Algorithm 1's bare integer
    let size = |window: &Vec<usize>| {
        if matches!(
            scheme,
            TransitionScheme::Static | TransitionScheme::ExpectedDwell(_)
        ) {
            0
        } else {
            window.len()
        }
    };
    let mut out = vec![OracleStep {
        filtered: p.clone(),
        filtered_class: held,
        window_size: size(&window),
        branch: "initial",
    }];
    for big_p in &posteriors[1..] {
        let a = argmax(big_p);
        window.push(a);
        if let TransitionScheme::ConstantWindow(cw) = scheme {
            let excess = window.len().saturating_sub(cw);
            window.drain(..excess);
        }
        if bare {
            let excess = window.len().saturating_sub(w);
            window.drain(..excess);
        }
        let m = matrix(scheme, &window, k);
        let u: Vec<f64> = (0..k)
            .map(|i| big_p[i] * (0..k).map(|j| m[i][j] * p[j]).sum::<f64>())
            .collect();
        let s: f64 = u.iter().sum();
        p = u.iter().map(|x| x / s).collect();
        let c_max = argmax(&p);
        let branch;
        let mut action = "grow";
        if c_max != held {
            if p[c_max] > threshold {
                held = c_max;
                branch = "switch";
                action = "reset";
            } else {
                branch = "rejected";
                action = "halve";
            }
        } else if a != held {
            branch = "disagrees";
            action = "halve";
        } else {
            branch = "confirmed";
        }
        let used = size(&window);
        if adaptive {
            if bare {
                w = match action {
                    "reset" => 1,
                    "halve" => w.div_ceil(2),
                    _ => w + 1,
                };
            } else {
                let keep = match action {
                    "reset" => 1,
                    "halve" => window.len().div_ceil(2),
                    _ => window.len(),
                };
                let excess = window.len() - keep;
                window.drain(..excess);
            }
        }
        out.push(OracleStep {
            filtered: p.clone(),
            filtered_class: held,
            window_size: used,
            branch,
        });
    }
    out
}

fn branch_name(d: MsprtDecision) -> &'static str {
    match d {
        MsprtDecision::Initial => "initial",
        MsprtDecision::Switch => "switch",
        MsprtDecision::HoldRejected => "rejected",
        MsprtDecision::HoldUnfilteredDisagrees => "disagrees",
        MsprtDecision::HoldConfirmed => "confirmed",
    }
}

/// A posterior checked as the engine checks the classifier's.
fn post(p: &[f64]) -> Posterior<'_> {
    Posterior::new(p, p.len(), DEFAULT_SUM_TOLERANCE).unwrap()
}

fn run(params: BayesFilterParams, posteriors: &[Vec<f64>]) -> Vec<FilterStep> {
    let mut f = PosteriorBayesFilter::new(params).unwrap();
    posteriors
        .iter()
        .map(|p| f.step(post(p)).unwrap())
        .collect()
}

fn normalised(mut row: Vec<f64>) -> Vec<f64> {
    let s: f64 = row.iter().sum();
    if s > 0.0 {
        row.iter_mut().for_each(|x| *x /= s);
    } else {
        let u = 1.0 / row.len() as f64;
        row.iter_mut().for_each(|x| *x = u);
    }
    row
}

/// A random posterior sequence: peaked and flat rows, some exact zeros, and runs
/// of one dominant class, so that every Fig. 4.2 branch occurs.
fn random_sequence(rng: &mut ChaCha8Rng, k: usize, n: usize) -> Vec<Vec<f64>> {
    let mut dominant = rng.random_range(0..k);
    (0..n)
        .map(|_| {
            if rng.random_bool(0.1) {
                dominant = rng.random_range(0..k);
            }
            let peak = rng.random_range(0.0..6.0);
            let row: Vec<f64> = (0..k)
                .map(|i| {
                    if rng.random_bool(0.1) {
                        0.0
                    } else {
                        let base: f64 = rng.random_range(0.01..1.0);
                        if i == dominant { base + peak } else { base }
                    }
                })
                .collect();
            normalised(row)
        })
        .collect()
}

fn schemes() -> Vec<TransitionScheme> {
    vec![
        TransitionScheme::Static,
        TransitionScheme::ConstantWindow(1),
        TransitionScheme::ConstantWindow(2),
        TransitionScheme::ConstantWindow(5),
        TransitionScheme::ConstantWindow(32),
        TransitionScheme::AdaptiveWindow,
        TransitionScheme::ExpectedDwell(2),
        TransitionScheme::ExpectedDwell(10),
        TransitionScheme::ExpectedDwell(300),
    ]
}

#[test]
fn filter_matches_the_matrix_form_oracle() {
    let mut rng = ChaCha8Rng::seed_from_u64(20120);
    let mut branches = std::collections::BTreeMap::<&str, usize>::new();
    for case in 0..200 {
        let k = 2 + case % 15;
        let n = rng.random_range(1..150);
        let seq = random_sequence(&mut rng, k, n);
        let threshold = rng.random_range(0.3..0.97);
        for scheme in schemes() {
            for reading in [WindowReading::Deque, WindowReading::BareInteger] {
                let mut params = BayesFilterParams::new(k)
                    .with_scheme(scheme)
                    .with_threshold(threshold);
                params.window_reading = reading;
                let got = run(params, &seq);
                let want = oracle(&seq, scheme, threshold, reading);
                for (t, (g, w)) in got.iter().zip(&want).enumerate() {
                    let ctx = format!("case {case}, k {k}, {scheme:?}, {reading:?}, t {t}");
                    for (gi, wi) in g.filtered().iter().zip(&w.filtered) {
                        assert!((gi - wi).abs() <= 1e-12, "{ctx}: {gi} vs {wi}");
                    }
                    assert_eq!(g.filtered_class, w.filtered_class, "{ctx}");
                    assert_eq!(g.window_size, w.window_size, "{ctx}");
                    assert_eq!(branch_name(g.decision), w.branch, "{ctx}");
                    *branches.entry(w.branch).or_default() += 1;
                }
            }
        }
    }
    // Every branch was exercised many times.
    for b in ["initial", "switch", "rejected", "disagrees", "confirmed"] {
        assert!(
            branches.get(b).copied().unwrap_or(0) > 100,
            "{b}: {branches:?}"
        );
    }
}

// ---------------------------------------------------------------------------
// Hand-checked 3-class toy sequences, adaptive scheme, deque reading.
//
// Four windows of P = (0.8, 0.1, 0.1) build W = [0, 0, 0, 0]; window 5 decides the
// branch. E.g. window 2 by hand: W = [0, 0], n = (2, 0, 0), |W| + k = 5, so
// m_00 = 3/5 and m_11 = m_22 = 1/5; column 0 is (3/5, 1/5, 1/5), columns 1 and 2
// are (2/5, 2/5, 1/5) and (2/5, 1/5, 2/5). M p = (0.56, 0.22, 0.22), u = P ⊙ M p
// = (0.448, 0.022, 0.022), p_2 = (112/123, 11/246, 11/246). Windows 3 to 6 as
// exact fractions (Python `fractions.Fraction`, the same recursion).
// ---------------------------------------------------------------------------

const P0: [f64; 3] = [0.8, 0.1, 0.1];
const P_ONE: [f64; 3] = [0.05, 0.9, 0.05];

fn toy(threshold: f64, fifth: [f64; 3]) -> Vec<FilterStep> {
    let params = BayesFilterParams::new(3).with_threshold(threshold);
    let seq: Vec<Vec<f64>> = [P0, P0, P0, P0, fifth, P_ONE]
        .iter()
        .map(|p| p.to_vec())
        .collect();
    run(params, &seq)
}

fn assert_close(got: &[f64], want: &[(f64, f64)]) {
    for (g, &(num, den)) in got.iter().zip(want) {
        let w = num / den;
        assert!(
            (g - w).abs() <= 4.0 * f64::EPSILON,
            "{g} vs {num}/{den} = {w}"
        );
    }
}

fn common_prefix(steps: &[FilterStep]) {
    use MsprtDecision::*;
    assert_close(steps[0].filtered(), &[(4.0, 5.0), (1.0, 10.0), (1.0, 10.0)]);
    assert_close(
        steps[1].filtered(),
        &[(112.0, 123.0), (11.0, 246.0), (11.0, 246.0)],
    );
    assert_close(
        steps[2].filtered(),
        &[(2536.0, 2711.0), (175.0, 5422.0), (175.0, 5422.0)],
    );
    assert_close(
        steps[3].filtered(),
        &[(26410.0, 27853.0), (1443.0, 55706.0), (1443.0, 55706.0)],
    );
    let head: Vec<_> = steps[..4]
        .iter()
        .map(|s| (s.decision, s.filtered_class, s.window_size))
        .collect();
    assert_eq!(
        head,
        [
            (Initial, 0, 1),
            (HoldConfirmed, 0, 2),
            (HoldConfirmed, 0, 3),
            (HoldConfirmed, 0, 4)
        ]
    );
}

#[test]
fn toy_switch_resets_the_window() {
    // p_5(1) = 3137994/3854957 ≈ 0.814 > T = 0.5: switch, W = [1].
    let steps = toy(0.5, P_ONE);
    common_prefix(&steps);
    let s = &steps[4];
    assert_close(
        s.filtered(),
        &[
            (546959.0, 3854957.0),
            (3137994.0, 3854957.0),
            (170004.0, 3854957.0),
        ],
    );
    assert_eq!((s.max_class, s.single_class, s.filtered_class), (1, 1, 1));
    assert_eq!((s.decision, s.window_size), (MsprtDecision::Switch, 5));
    assert!(s.msprt_switched);
    // Reset to [1]; the next push makes [1, 1].
    let s = &steps[5];
    assert_eq!(
        (s.decision, s.window_size),
        (MsprtDecision::HoldConfirmed, 2)
    );
    assert_close(
        s.filtered(),
        &[
            (4024961.0, 203689221.0),
            (65087448.0, 67896407.0),
            (16364.0, 757209.0),
        ],
    );
}

#[test]
fn toy_rejected_change_holds_and_halves() {
    // The same window 5, T = 0.9: 0.814 ≤ T, hold class 0, keep ⌈5/2⌉ = 3.
    let steps = toy(0.9, P_ONE);
    common_prefix(&steps);
    let s = &steps[4];
    assert_close(
        s.filtered(),
        &[
            (546959.0, 3854957.0),
            (3137994.0, 3854957.0),
            (170004.0, 3854957.0),
        ],
    );
    assert_eq!((s.max_class, s.filtered_class), (1, 0));
    assert_eq!(
        (s.decision, s.window_size),
        (MsprtDecision::HoldRejected, 5)
    );
    assert!(!s.msprt_switched);
    // W = [0, 0, 1] + push = 4; p_6(1) = 198322416/214289203 ≈ 0.925 > 0.9.
    let s = &steps[5];
    assert_eq!(
        (s.decision, s.window_size, s.filtered_class),
        (MsprtDecision::Switch, 4, 1)
    );
    assert_close(
        s.filtered(),
        &[
            (8426877.0, 214289203.0),
            (198322416.0, 214289203.0),
            (7539910.0, 214289203.0),
        ],
    );
}

#[test]
fn toy_unfiltered_disagreement_holds_and_halves() {
    // P_5 = (0.4, 0.5, 0.1): a_5 = 1, but c_max = 0 = ã_4 (p_5(0) ≈ 0.677).
    let steps = toy(0.5, [0.4, 0.5, 0.1]);
    common_prefix(&steps);
    let s = &steps[4];
    assert_close(
        s.filtered(),
        &[
            (2187836.0, 3229505.0),
            (174333.0, 645901.0),
            (170004.0, 3229505.0),
        ],
    );
    assert_eq!((s.single_class, s.max_class, s.filtered_class), (1, 0, 0));
    assert_eq!(
        (s.decision, s.window_size),
        (MsprtDecision::HoldUnfilteredDisagrees, 5)
    );
    // Halved to [0, 0, 1], + push = 4.
    let s = &steps[5];
    assert_eq!(
        (s.decision, s.window_size, s.filtered_class),
        (MsprtDecision::Switch, 4, 1)
    );
    assert_close(
        s.filtered(),
        &[
            (4408425.0, 75059039.0),
            (67506111.0, 75059039.0),
            (3144503.0, 75059039.0),
        ],
    );
}

#[test]
fn toy_agreement_holds_and_grows() {
    let steps = toy(0.5, P0);
    common_prefix(&steps);
    let s = &steps[4];
    assert_close(
        s.filtered(),
        &[
            (2616168.0, 2734795.0),
            (118627.0, 5469590.0),
            (118627.0, 5469590.0),
        ],
    );
    assert_eq!(
        (s.decision, s.window_size),
        (MsprtDecision::HoldConfirmed, 5)
    );
    // Grown: [0, 0, 0, 0, 0] + push = 6.
    let s = &steps[5];
    assert_eq!(
        (s.decision, s.window_size, s.filtered_class),
        (MsprtDecision::Switch, 6, 1)
    );
    assert_close(
        s.filtered(),
        &[
            (21522479.0, 129833888.0),
            (12840399.0, 16229236.0),
            (5588217.0, 129833888.0),
        ],
    );
}

#[test]
fn toy_bare_integer_reading_is_one_smaller() {
    // A24 alternative: w = 1 at window 2, then w + 1 per agreement.
    let mut params = BayesFilterParams::new(3).with_threshold(0.5);
    params.window_reading = WindowReading::BareInteger;
    let seq: Vec<Vec<f64>> = [P0, P0, P0, P0, P_ONE, P_ONE, P_ONE]
        .iter()
        .map(|p| p.to_vec())
        .collect();
    let steps = run(params, &seq);
    let sizes: Vec<usize> = steps.iter().map(|s| s.window_size).collect();
    let decisions: Vec<MsprtDecision> = steps.iter().map(|s| s.decision).collect();
    use MsprtDecision::*;
    assert_eq!(
        decisions,
        [
            Initial,
            HoldConfirmed,
            HoldConfirmed,
            HoldConfirmed,
            Switch,
            HoldConfirmed,
            HoldConfirmed
        ]
    );
    // After the switch w = 1: the window is only the current prediction.
    assert_eq!(sizes, [1, 1, 2, 3, 4, 1, 2]);
}

#[test]
fn constant_and_static_windows_ignore_fig_4_2() {
    // The flow chart's window column is adaptive only; the hold applies to all (A25).
    let seq: Vec<Vec<f64>> = [P0, P0, P0, P_ONE, P0, P0]
        .iter()
        .map(|p| p.to_vec())
        .collect();
    let steps = run(
        BayesFilterParams::new(3)
            .with_scheme(TransitionScheme::ConstantWindow(4))
            .with_threshold(0.9),
        &seq,
    );
    let sizes: Vec<usize> = steps.iter().map(|s| s.window_size).collect();
    assert_eq!(sizes, [1, 2, 3, 4, 4, 4]);
    assert_eq!(steps[3].decision, MsprtDecision::HoldRejected);
    let steps = run(
        BayesFilterParams::new(3)
            .with_scheme(TransitionScheme::Static)
            .with_threshold(0.85),
        &seq,
    );
    assert!(steps.iter().all(|s| s.window_size == 0));
    // p_4 = P_4 and 0.9 > 0.85: the static scheme follows the classifier.
    assert_eq!(steps[3].filtered(), &P_ONE);
    assert_eq!(steps[3].decision, MsprtDecision::Switch);
}

// ---------------------------------------------------------------------------
// Properties.
// ---------------------------------------------------------------------------

fn sequence_strategy() -> impl Strategy<Value = (usize, Vec<Vec<f64>>)> {
    (2usize..=16).prop_flat_map(|k| {
        let row = prop::collection::vec(
            prop_oneof![1 => Just(0.0), 4 => 0.0f64..1.0, 1 => 1e-300f64..1e-200],
            k,
        )
        .prop_map(normalised);
        (Just(k), prop::collection::vec(row, 1..80))
    })
}

fn scheme_strategy() -> impl Strategy<Value = TransitionScheme> {
    prop_oneof![
        Just(TransitionScheme::Static),
        (1usize..40).prop_map(TransitionScheme::ConstantWindow),
        Just(TransitionScheme::AdaptiveWindow),
        (2usize..400).prop_map(TransitionScheme::ExpectedDwell),
    ]
}

proptest! {
    // No regression files: failures print their minimal input.
    #![proptest_config(ProptestConfig {
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn filtered_posteriors_are_distributions(
        (k, seq) in sequence_strategy(),
        scheme in scheme_strategy(),
        threshold in 0.01f64..0.99,
        bare in any::<bool>(),
        max_window in 1usize..50,
    ) {
        let mut params = BayesFilterParams::new(k).with_scheme(scheme).with_threshold(threshold);
        params.max_window = max_window;
        if bare {
            params.window_reading = WindowReading::BareInteger;
        }
        for s in run(params, &seq) {
            let sum: f64 = s.filtered().iter().sum();
            prop_assert!((sum - 1.0).abs() <= 4.0 * k as f64 * f64::EPSILON, "sum {}", sum);
            prop_assert!(s.filtered().iter().all(|p| (0.0..=1.0).contains(p)));
            prop_assert!(s.filtered[k..].iter().all(|&p| p == 0.0));
            prop_assert!(s.filtered_class < k && s.single_class < k && s.max_class < k);
            let cap = match scheme {
                TransitionScheme::Static | TransitionScheme::ExpectedDwell(_) => 0,
                TransitionScheme::ConstantWindow(w) => w,
                TransitionScheme::AdaptiveWindow => max_window,
            };
            prop_assert!(s.window_size <= cap);
            prop_assert_eq!(s.msprt_switched, s.decision == MsprtDecision::Switch);
        }
    }

    #[test]
    fn static_with_half_threshold_is_the_single_observation(
        (k, seq) in sequence_strategy(),
        boost in 0.0f64..5.0,
    ) {
        // Make every row's maximum exceed 1/2: then p_max > T = 0.5 always and the
        // hold never binds.
        let seq: Vec<Vec<f64>> = seq
            .into_iter()
            .map(|mut row| {
                let m = argmax(&row);
                row[m] += 1.0 + boost;
                normalised(row)
            })
            .collect();
        let params = BayesFilterParams::new(k)
            .with_scheme(TransitionScheme::Static)
            .with_threshold(0.5);
        for (s, p) in run(params, &seq).iter().zip(&seq) {
            // p_t = P_t up to the renormalisation of the input.
            for (f, q) in s.filtered().iter().zip(p) {
                prop_assert!((f - q).abs() <= 4.0 * k as f64 * f64::EPSILON);
            }
            prop_assert_eq!(s.filtered_class, argmax(p));
            prop_assert_eq!(s.filtered_class, s.single_class);
        }
    }

    #[test]
    fn static_with_half_threshold_is_the_argmax_for_two_classes(
        seq in prop::collection::vec(0.0f64..1.0, 1..100),
    ) {
        // For k = 2 the maximum is ≥ 1/2; only an exact tie could be held.
        let seq: Vec<Vec<f64>> = seq.into_iter().filter(|&x| x != 0.5).map(|x| vec![x, 1.0 - x]).collect();
        prop_assume!(!seq.is_empty());
        let params = BayesFilterParams::new(2)
            .with_scheme(TransitionScheme::Static)
            .with_threshold(0.5);
        for (s, p) in run(params, &seq).iter().zip(&seq) {
            prop_assert_eq!(s.filtered_class, argmax(p));
        }
    }

    #[test]
    fn correct_posteriors_never_leave_the_true_class(
        (k, seq) in sequence_strategy(),
        class_seed in any::<u64>(),
        scheme in scheme_strategy(),
        threshold in 0.01f64..0.99,
        bare in any::<bool>(),
    ) {
        // A one-class path on which every classifier posterior is right (its
        // maximum is the true class by a margin): ã_t is the true class throughout.
        let class = (class_seed % k as u64) as usize;
        let seq: Vec<Vec<f64>> = seq
            .into_iter()
            .map(|mut row| {
                let m = row.iter().copied().fold(0.0, f64::max);
                row[class] = m + 1e-3;
                normalised(row)
            })
            .collect();
        let mut params = BayesFilterParams::new(k).with_scheme(scheme).with_threshold(threshold);
        if bare {
            params.window_reading = WindowReading::BareInteger;
        }
        for s in run(params, &seq) {
            prop_assert_eq!(s.filtered_class, class);
            prop_assert_eq!(s.max_class, class);
        }
    }

    #[test]
    fn adaptive_filter_stays_once_it_reaches_the_true_class(
        k in 2usize..=8,
        patches in prop::collection::vec((0usize..8, 1usize..20), 1..10),
        noise_seed in any::<u64>(),
        threshold in 0.01f64..0.99,
    ) {
        // A path of patches with correct posteriors: once the adaptive filter
        // switches to a patch's class (or starts on it), its window holds only
        // that class and the filtered argmax is that class, so it keeps the class
        // until the patch ends (the argument of the one-class property).
        let mut rng = ChaCha8Rng::seed_from_u64(noise_seed);
        let mut labels = Vec::new();
        let mut seq = Vec::new();
        for &(c, len) in &patches {
            for _ in 0..len {
                let c = c % k;
                let mut row: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..1.0)).collect();
                row[c] = row.iter().copied().fold(0.0, f64::max) + 1e-3;
                seq.push(normalised(row));
                labels.push(c);
            }
        }
        let params = BayesFilterParams::new(k).with_threshold(threshold);
        let steps = run(params, &seq);
        let mut reached = false;
        for t in 0..steps.len() {
            if t > 0 && labels[t] != labels[t - 1] {
                reached = false;
            }
            if reached {
                prop_assert_eq!(steps[t].filtered_class, labels[t], "left at t = {}", t);
            }
            let entered = matches!(steps[t].decision, MsprtDecision::Switch | MsprtDecision::Initial);
            reached |= entered && steps[t].filtered_class == labels[t];
        }
    }
}

#[test]
fn non_finite_or_unnormalised_input_is_an_error_not_a_nan() {
    for scheme in schemes() {
        let mut f =
            PosteriorBayesFilter::new(BayesFilterParams::new(3).with_scheme(scheme)).unwrap();
        f.step(post(&[0.2, 0.3, 0.5])).unwrap();
        for bad in [
            [f64::NAN, 0.5, 0.5],
            [0.5, f64::NEG_INFINITY, 0.5],
            [0.3, 0.3, 0.3],
            [1.1, -0.1, 0.0],
            [0.0, 0.0, 0.0],
        ] {
            // Refused where the posterior is made, before any filter sees it.
            assert!(
                Posterior::new(&bad, 3, DEFAULT_SUM_TOLERANCE).is_err(),
                "{scheme:?}: {bad:?}"
            );
        }
        assert!(matches!(
            f.step(post(&[0.5, 0.5])),
            Err(FilterError::PosteriorLength { .. })
        ));
        let s = f.step(post(&[0.1, 0.1, 0.8])).unwrap();
        assert!(s.filtered().iter().all(|p| p.is_finite()));
    }
}

#[test]
fn the_filter_is_deterministic() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let seq = random_sequence(&mut rng, 5, 500);
    for scheme in schemes() {
        let params = BayesFilterParams::new(5)
            .with_scheme(scheme)
            .with_threshold(0.7);
        let a = run(params, &seq);
        let b = run(params, &seq);
        assert_eq!(a, b, "{scheme:?}");
        // A reset filter replays a sequence bit for bit.
        let mut f = PosteriorBayesFilter::new(params).unwrap();
        for p in &seq[..100] {
            f.step(post(p)).unwrap();
        }
        f.reset();
        let c: Vec<FilterStep> = seq.iter().map(|p| f.step(post(p)).unwrap()).collect();
        assert_eq!(a, c, "{scheme:?} after reset");
    }
}
