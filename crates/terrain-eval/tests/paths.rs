//! Public-API tests of `terrain_eval::paths`: the invariants every construction
//! promises (ALGORITHMS.md §1.2, A5–A8), checked on hand-made and random pools
//! against independent re-computations (in `path_checks`). The mixed-run
//! timeline reader has its own file, `mixed_timeline.rs`.

// Test and bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod path_checks;

use std::collections::{BTreeMap, BTreeSet};

use path_checks::{
    Data, blocks_per_class, check_common, check_natural_segments, check_rounds, classes, stretches,
    three_class_data, unused_stretch_lens, var_lens,
};
use proptest::prelude::*;
use terrain_eval::paths::{
    ArtificialPathParams, Construction, Dwell, NaturalPathParams, PathError, VarPathParams,
    WindowPool, artificial_path, natural_path, rerun_seeds, reruns, var_path,
};

// ---------------------------------------------------------------------------------
// WindowPool
// ---------------------------------------------------------------------------------

#[test]
fn pool_constructor_validates_its_inputs() {
    let labels = [0, 1, 1];
    let runs = [0, 0, 1];
    assert!(matches!(
        WindowPool::new(&labels, &runs[..2], &[0]),
        Err(PathError::LengthMismatch { labels: 3, runs: 2 })
    ));
    assert!(matches!(
        WindowPool::new(&labels, &runs, &[]),
        Err(PathError::EmptyPool)
    ));
    assert!(matches!(
        WindowPool::new(&labels, &runs, &[0, 3]),
        Err(PathError::IndexOutOfRange { index: 3, .. })
    ));
    assert!(matches!(
        WindowPool::new(&labels, &runs, &[1, 1]),
        Err(PathError::PoolNotAscending { position: 1, .. })
    ));
    let pool = WindowPool::new(&labels, &runs, &[0, 2]).unwrap();
    assert_eq!(pool.len(), 2);
    assert!(!pool.is_empty());
    assert_eq!(pool.classes(), vec![0, 1]);
    assert_eq!(pool.indices(), &[0, 2]);
    assert_eq!(pool.labels(), &labels);
    assert_eq!(pool.runs(), &runs);
}

// ---------------------------------------------------------------------------------
// Artificial constant-distance paths (A7, A8)
// ---------------------------------------------------------------------------------

#[test]
fn artificial_rounds_patches_are_delta_consecutive_windows_and_balanced() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    for delta in [1, 2, 4, 5, 8] {
        for seed in 0..5 {
            let params = ArtificialPathParams {
                patch_len: delta,
                construction: Construction::Rounds,
                seed,
            };
            let path = artificial_path(&view, &params).unwrap();
            check_common(&data, &pool, &path);
            assert!(path.patches().iter().all(|p| p.len == delta));
            check_rounds(&path, 3);
            // Stop when any class runs out: rounds = the smallest block count.
            let rounds = *blocks_per_class(&data, &pool, delta)
                .values()
                .min()
                .unwrap();
            assert_eq!(path.patches().len(), 3 * rounds, "δ = {delta}");
            assert_eq!(path.len(), 3 * rounds * delta);
        }
    }
}

#[test]
fn artificial_patches_never_span_two_runs() {
    // Class 0 has two runs of 3 windows each, adjacent in index space: with δ = 2
    // a block 2..4 would join them; A7 drops each run's tail instead.
    let data = Data::new(&[vec![(0, 3)], vec![(0, 3)], vec![(1, 4)]]);
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = ArtificialPathParams {
        patch_len: 2,
        construction: Construction::GlobalShuffle,
        seed: 1,
    };
    let path = artificial_path(&view, &params).unwrap();
    check_common(&data, &pool, &path);
    let used: BTreeSet<usize> = path.windows().iter().copied().collect();
    assert_eq!(used, BTreeSet::from([0, 1, 3, 4, 6, 7, 8, 9]));
}

#[test]
fn artificial_global_shuffle_uses_every_block() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = ArtificialPathParams {
        patch_len: 4,
        construction: Construction::GlobalShuffle,
        seed: 11,
    };
    let path = artificial_path(&view, &params).unwrap();
    check_common(&data, &pool, &path);
    let blocks = blocks_per_class(&data, &pool, 4);
    let mut got: BTreeMap<u32, usize> = BTreeMap::new();
    for p in path.patches() {
        assert_eq!(p.len, 4);
        *got.entry(p.class).or_default() += 1;
    }
    assert_eq!(got, blocks);
}

#[test]
fn artificial_global_shuffle_allows_same_class_neighbours() {
    // The reading A8 rejects: some seed puts two patches of one class side by side.
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let found = (0..20).any(|seed| {
        let params = ArtificialPathParams {
            patch_len: 2,
            construction: Construction::GlobalShuffle,
            seed,
        };
        let path = artificial_path(&view, &params).unwrap();
        path.patches().windows(2).any(|w| w[0].class == w[1].class)
    });
    assert!(found);
}

#[test]
fn artificial_class_without_complete_block_names_class_and_delta() {
    let data = Data::new(&[vec![(0, 10)], vec![(3, 4)], vec![(3, 2)]]);
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = ArtificialPathParams {
        patch_len: 5,
        ..Default::default()
    };
    let err = artificial_path(&view, &params).unwrap_err();
    assert!(
        matches!(
            err,
            PathError::NoCompleteBlock {
                class: 3,
                patch_len: 5,
                windows: 6,
                longest: 4
            }
        ),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("class 3") && msg.contains("5"), "{msg}");
}

#[test]
fn artificial_invalid_patch_len_is_rejected() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = ArtificialPathParams {
        patch_len: 0,
        ..Default::default()
    };
    let err = artificial_path(&view, &params).unwrap_err();
    assert!(matches!(
        err,
        PathError::InvalidParameter {
            field: "patch_len",
            ..
        }
    ));
}

#[test]
fn artificial_same_seed_same_path_different_seed_different_path() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    for construction in [Construction::Rounds, Construction::GlobalShuffle] {
        let params = ArtificialPathParams {
            patch_len: 3,
            construction,
            seed: 42,
        };
        let a = artificial_path(&view, &params).unwrap();
        let b = artificial_path(&view, &params).unwrap();
        assert_eq!(a, b);
        let c = artificial_path(&view, &params.clone().with_seed(43)).unwrap();
        assert_ne!(a.windows(), c.windows());
    }
}

#[test]
fn artificial_path_is_pinned_for_a_seed() {
    // Regression pin (not an oracle): ChaCha8 seeded from u64 is the same on every
    // platform, so this exact path must not change unless the construction does.
    let data = Data::new(&[vec![(0, 6)], vec![(1, 4)], vec![(2, 4)]]);
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = ArtificialPathParams {
        patch_len: 2,
        construction: Construction::Rounds,
        seed: 2024,
    };
    let path = artificial_path(&view, &params).unwrap();
    check_common(&data, &pool, &path);
    assert_eq!(path.windows(), PINNED_ARTIFICIAL);
}

const PINNED_ARTIFICIAL: &[usize] = &[6, 7, 12, 13, 4, 5, 10, 11, 2, 3, 8, 9];

// ---------------------------------------------------------------------------------
// var paths
// ---------------------------------------------------------------------------------

#[test]
fn var_lengths_cycle_2_4_8_16_32_and_rounds_are_balanced() {
    // Each class has plenty of windows in several runs: more than one full cycle.
    let data = Data::new(&[
        vec![(0, 70)],
        vec![(1, 50)],
        vec![(1, 40)],
        vec![(2, 64)],
        vec![(0, 33)],
        vec![(2, 64)],
    ]);
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = VarPathParams::default();
    assert_eq!(params.patch_lens().unwrap(), vec![2, 4, 8, 16, 32]);
    let path = var_path(&view, &params).unwrap();
    check_common(&data, &pool, &path);
    check_rounds(&path, 3);
    let rounds = path.patches().len() / 3;
    assert!(
        rounds > 5,
        "the fixture should cover a full cycle, got {rounds} rounds"
    );
    for (r, round) in path.patches().chunks(3).enumerate() {
        let expected = [2, 4, 8, 16, 32][r % 5];
        assert!(
            round.iter().all(|p| p.len == expected),
            "round {r}: {round:?}"
        );
    }
    // Stop rule: some class cannot supply a patch of the next round's length.
    let next = var_lens(&params, rounds);
    let free = unused_stretch_lens(&data, &pool, &path);
    assert!(
        [0u32, 1, 2].iter().any(|c| free
            .get(c)
            .is_none_or(|lens| lens.iter().all(|&l| l < next))),
        "the path stopped although every class could supply {next} windows"
    );
}

#[test]
fn var_same_seed_same_path_different_seed_different_path() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = VarPathParams {
        base: 1,
        cycle_len: 3,
        seed: 5,
    };
    let a = var_path(&view, &params).unwrap();
    assert_eq!(a, var_path(&view, &params).unwrap());
    let b = var_path(&view, &params.clone().with_seed(6)).unwrap();
    assert_ne!(a.windows(), b.windows());
}

#[test]
fn var_invalid_params_are_rejected() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    for (params, field) in [
        (
            VarPathParams {
                base: 0,
                ..Default::default()
            },
            "base",
        ),
        (
            VarPathParams {
                cycle_len: 0,
                ..Default::default()
            },
            "cycle_len",
        ),
        (
            VarPathParams {
                base: 1,
                cycle_len: 200,
                ..Default::default()
            },
            "cycle_len",
        ),
    ] {
        match var_path(&view, &params) {
            Err(PathError::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{params:?}: {other:?}"),
        }
    }
}

#[test]
fn var_class_too_short_for_the_first_round_is_an_error() {
    let data = Data::new(&[vec![(0, 10)], vec![(1, 1)]]);
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    assert!(matches!(
        var_path(&view, &VarPathParams::default()),
        Err(PathError::NoCompleteBlock {
            class: 1,
            patch_len: 2,
            ..
        })
    ));
}

// ---------------------------------------------------------------------------------
// Natural paths
// ---------------------------------------------------------------------------------

#[test]
fn natural_whole_runs_use_every_pool_window_once_runs_intact() {
    let data = three_class_data();
    // Hold out runs 0, 2 and 4 only (a leave-runs-out split).
    let pool: Vec<usize> = (0..data.labels.len())
        .filter(|&w| [0, 2, 4].contains(&data.runs[w]))
        .collect();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let mut orders = BTreeSet::new();
    for seed in 0..10 {
        let params = NaturalPathParams {
            dwell: Dwell::WholeRuns,
            seed,
        };
        let path = natural_path(&view, &params).unwrap();
        check_common(&data, &pool, &path);
        let mut windows = path.windows().to_vec();
        windows.sort_unstable();
        assert_eq!(windows, pool, "every pool window exactly once");
        // Each run appears as one contiguous block, in time order.
        let run_order: Vec<u32> = path.patches().iter().map(|p| p.run).collect();
        assert_eq!(run_order.len(), 3);
        for p in path.patches() {
            let expected: Vec<usize> = pool
                .iter()
                .copied()
                .filter(|&w| data.runs[w] == p.run)
                .collect();
            assert_eq!(&path.windows()[p.range()], &expected[..]);
        }
        assert_eq!(path.transitions(), 2);
        orders.insert(run_order);
    }
    assert!(orders.len() > 1, "the run order must depend on the seed");
}

#[test]
fn natural_segments_respect_lengths_and_alternate_classes() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let lengths = vec![5, 2, 7];
    for seed in 0..10 {
        let params = NaturalPathParams {
            dwell: Dwell::Segments(lengths.clone()),
            seed,
        };
        let path = natural_path(&view, &params).unwrap();
        check_natural_segments(&data, &pool, &path, &lengths);
    }
}

#[test]
fn natural_segments_same_seed_same_path_different_seed_different_path() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = NaturalPathParams {
        dwell: Dwell::Segments(vec![3]),
        seed: 1,
    };
    let a = natural_path(&view, &params).unwrap();
    assert_eq!(a, natural_path(&view, &params).unwrap());
    let b = natural_path(&view, &params.clone().with_seed(2)).unwrap();
    assert_ne!(a.labels(), b.labels());
    let whole = NaturalPathParams::default();
    assert_eq!(
        natural_path(&view, &whole).unwrap(),
        natural_path(&view, &whole).unwrap()
    );
}

#[test]
fn natural_invalid_params_are_rejected() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    for dwell in [Dwell::Segments(vec![]), Dwell::Segments(vec![4, 0])] {
        let params = NaturalPathParams { dwell, seed: 0 };
        assert!(matches!(
            natural_path(&view, &params),
            Err(PathError::InvalidParameter { field: "dwell", .. })
        ));
    }
    let one_class = Data::new(&[vec![(2, 5)], vec![(2, 5)]]);
    let pool = one_class.all();
    let view = WindowPool::new(&one_class.labels, &one_class.runs, &pool).unwrap();
    let params = NaturalPathParams {
        dwell: Dwell::Segments(vec![2]),
        seed: 0,
    };
    assert!(matches!(
        natural_path(&view, &params),
        Err(PathError::TooFewClasses { classes: 1, .. })
    ));
}

// ---------------------------------------------------------------------------------
// Reruns
// ---------------------------------------------------------------------------------

#[test]
fn reruns_are_parallel_ordered_and_deterministic() {
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let params = ArtificialPathParams {
        patch_len: 2,
        ..Default::default()
    };
    let run = || {
        reruns(50, 123, |i, seed| {
            (
                i,
                artificial_path(&view, &params.clone().with_seed(seed))
                    .map(|p| p.windows().to_vec()),
            )
        })
    };
    let first = run();
    assert_eq!(first.len(), 50);
    let seeds = rerun_seeds(123, 50);
    for (k, (i, path)) in first.iter().enumerate() {
        assert_eq!(*i, k);
        let expected = artificial_path(&view, &params.clone().with_seed(seeds[k])).unwrap();
        assert_eq!(path.as_ref().unwrap(), expected.windows());
    }
    let second = run();
    assert_eq!(
        first
            .iter()
            .map(|(i, p)| (*i, p.as_ref().ok().cloned()))
            .collect::<Vec<_>>(),
        second
            .iter()
            .map(|(i, p)| (*i, p.as_ref().ok().cloned()))
            .collect::<Vec<_>>()
    );
    let distinct: BTreeSet<Vec<usize>> = first.into_iter().filter_map(|(_, p)| p.ok()).collect();
    assert!(
        distinct.len() > 40,
        "reruns must differ: {} distinct paths",
        distinct.len()
    );
}

// ---------------------------------------------------------------------------------
// Property tests over random pools
// ---------------------------------------------------------------------------------

/// Random data sets: 1–7 runs, each of 1–3 pieces (a run may change label) of
/// 1–30 windows over classes 0..4, and a random pool keeping each window with
/// probability ~0.85 (gaps inside runs).
fn arb_case() -> impl Strategy<Value = (Vec<Vec<(u32, usize)>>, Vec<bool>)> {
    let piece = (0u32..4, 1usize..30);
    let run = prop::collection::vec(piece, 1..=3);
    prop::collection::vec(run, 1..=7).prop_flat_map(|runs| {
        let n: usize = runs.iter().flatten().map(|&(_, len)| len).sum();
        let keep = prop::collection::vec(prop::bool::weighted(0.85), n);
        (Just(runs), keep)
    })
}

fn build(runs: &[Vec<(u32, usize)>], keep: &[bool]) -> (Data, Vec<usize>) {
    let data = Data::new(runs);
    let pool: Vec<usize> = (0..data.labels.len()).filter(|&w| keep[w]).collect();
    (data, pool)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn prop_artificial_invariants(
        (runs, keep) in arb_case(),
        delta in 1usize..6,
        seed in any::<u64>(),
        global in any::<bool>(),
    ) {
        let (data, pool) = build(&runs, &keep);
        prop_assume!(!pool.is_empty());
        let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
        let construction = if global { Construction::GlobalShuffle } else { Construction::Rounds };
        let params = ArtificialPathParams { patch_len: delta, construction, seed };
        let blocks = blocks_per_class(&data, &pool, delta);
        match artificial_path(&view, &params) {
            Ok(path) => {
                check_common(&data, &pool, &path);
                prop_assert!(path.patches().iter().all(|p| p.len == delta));
                if global {
                    prop_assert_eq!(path.patches().len(), blocks.values().sum::<usize>());
                } else {
                    check_rounds(&path, blocks.len());
                    let rounds = *blocks.values().min().unwrap();
                    prop_assert_eq!(path.patches().len(), rounds * blocks.len());
                }
                prop_assert_eq!(path, artificial_path(&view, &params).unwrap());
            }
            Err(PathError::NoCompleteBlock { class, patch_len, .. }) => {
                prop_assert_eq!(patch_len, delta);
                prop_assert_eq!(blocks.get(&class), Some(&0));
            }
            Err(other) => prop_assert!(false, "unexpected error {other:?}"),
        }
    }

    #[test]
    fn prop_var_invariants(
        (runs, keep) in arb_case(),
        base in 1usize..4,
        cycle_len in 1usize..6,
        seed in any::<u64>(),
    ) {
        let (data, pool) = build(&runs, &keep);
        prop_assume!(!pool.is_empty());
        let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
        let params = VarPathParams { base, cycle_len, seed };
        let n_classes = classes(&data, &pool).len();
        match var_path(&view, &params) {
            Ok(path) => {
                check_common(&data, &pool, &path);
                check_rounds(&path, n_classes);
                let rounds = path.patches().len() / n_classes;
                for (r, round) in path.patches().chunks(n_classes).enumerate() {
                    prop_assert!(round.iter().all(|p| p.len == var_lens(&params, r)));
                }
                let next = var_lens(&params, rounds);
                let free = unused_stretch_lens(&data, &pool, &path);
                let blocked = classes(&data, &pool).iter().any(|c| {
                    free.get(c).is_none_or(|lens| lens.iter().all(|&l| l < next))
                });
                prop_assert!(blocked, "stopped although every class could supply {}", next);
                prop_assert_eq!(path, var_path(&view, &params).unwrap());
            }
            Err(PathError::NoCompleteBlock { class, patch_len, longest, .. }) => {
                prop_assert_eq!(patch_len, base);
                prop_assert!(longest < base);
                let real_longest = stretches(&data, &pool)
                    .iter()
                    .filter(|s| s.2 == class)
                    .map(|s| s.1)
                    .max();
                prop_assert_eq!(real_longest, Some(longest));
            }
            Err(other) => prop_assert!(false, "unexpected error {other:?}"),
        }
    }

    #[test]
    fn prop_natural_invariants(
        (runs, keep) in arb_case(),
        lengths in prop::collection::vec(1usize..12, 1..5),
        seed in any::<u64>(),
    ) {
        let (data, pool) = build(&runs, &keep);
        prop_assume!(!pool.is_empty());
        let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();

        let whole = natural_path(&view, &NaturalPathParams { dwell: Dwell::WholeRuns, seed }).unwrap();
        check_common(&data, &pool, &whole);
        let mut windows = whole.windows().to_vec();
        windows.sort_unstable();
        prop_assert_eq!(&windows, &pool);
        // Runs stay contiguous: a run id never reappears after another run.
        let mut seen_runs = BTreeSet::new();
        let mut previous = None;
        for p in whole.patches() {
            if previous != Some(p.run) {
                prop_assert!(seen_runs.insert(p.run), "run {} is split", p.run);
            }
            previous = Some(p.run);
        }

        let params = NaturalPathParams { dwell: Dwell::Segments(lengths.clone()), seed };
        match natural_path(&view, &params) {
            Ok(path) => {
                check_natural_segments(&data, &pool, &path, &lengths);
                prop_assert_eq!(path, natural_path(&view, &params).unwrap());
            }
            Err(PathError::TooFewClasses { classes: c, needed: 2 }) => {
                prop_assert_eq!(c, classes(&data, &pool).len());
                prop_assert!(c < 2);
            }
            Err(other) => prop_assert!(false, "unexpected error {other:?}"),
        }
    }
}
