//! Public-API tests of `terrain_eval::paths`: the invariants every construction
//! promises (ALGORITHMS.md §1.2, A5–A8), checked on hand-made and random pools
//! against independent re-computations, plus the mixed-run timeline reader on a
//! CSV written by the test.

// Test and bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use proptest::prelude::*;
use terrain_eval::paths::{
    ArtificialPathParams, Construction, DEFAULT_HOP_S, Dwell, MixedTimeline, NaturalPathParams,
    Path, PathError, VarPathParams, WindowPool, artificial_path, natural_path, rerun_seeds, reruns,
    var_path,
};

// ---------------------------------------------------------------------------------
// Fixtures and independent checkers
// ---------------------------------------------------------------------------------

/// A data set built from runs; each run is a list of (class, windows) pieces, so a
/// run may change label (a generic labelled recording) or not (BorealTC).
struct Data {
    labels: Vec<u32>,
    runs: Vec<u32>,
}

impl Data {
    fn new(runs: &[Vec<(u32, usize)>]) -> Self {
        let mut labels = Vec::new();
        let mut run_ids = Vec::new();
        for (run, pieces) in runs.iter().enumerate() {
            for &(class, len) in pieces {
                labels.extend(std::iter::repeat_n(class, len));
                run_ids.extend(std::iter::repeat_n(run as u32, len));
            }
        }
        Self {
            labels,
            runs: run_ids,
        }
    }

    fn all(&self) -> Vec<usize> {
        (0..self.labels.len()).collect()
    }
}

/// Five single-terrain runs over three classes, of uneven lengths.
fn three_class_data() -> Data {
    Data::new(&[
        vec![(0, 23)],
        vec![(1, 17)],
        vec![(2, 30)],
        vec![(0, 11)],
        vec![(1, 9)],
    ])
}

/// Maximal stretches (first window, len, class, run) of consecutive pool windows
/// of one class and one run, recomputed naively.
fn stretches(data: &Data, pool: &[usize]) -> Vec<(usize, usize, u32, u32)> {
    let mut out: Vec<(usize, usize, u32, u32)> = Vec::new();
    for &w in pool {
        let (c, r) = (data.labels[w], data.runs[w]);
        match out.last_mut() {
            Some(s) if s.0 + s.1 == w && s.2 == c && s.3 == r => s.1 += 1,
            _ => out.push((w, 1, c, r)),
        }
    }
    out
}

fn classes(data: &Data, pool: &[usize]) -> BTreeSet<u32> {
    pool.iter().map(|&w| data.labels[w]).collect()
}

/// Invariants shared by every construction: patches partition the path in order,
/// each patch is consecutive windows of one class and one run, labels are the true
/// labels, every window is from the pool and none is used twice.
fn check_common(data: &Data, pool: &[usize], path: &Path) {
    assert_eq!(path.windows().len(), path.labels().len());
    assert_eq!(path.len(), path.windows().len());
    let mut expected_start = 0;
    for p in path.patches() {
        assert_eq!(p.start, expected_start, "patches must tile the path");
        assert!(p.len >= 1);
        let windows = &path.windows()[p.range()];
        for (k, &w) in windows.iter().enumerate() {
            assert_eq!(w, windows[0] + k, "patch {p:?} is not consecutive");
            assert_eq!(data.labels[w], p.class, "patch {p:?} mixes classes");
            assert_eq!(data.runs[w], p.run, "patch {p:?} mixes runs");
        }
        expected_start = p.end();
    }
    assert_eq!(expected_start, path.len());
    for (&w, &label) in path.windows().iter().zip(path.labels()) {
        assert_eq!(label, data.labels[w], "labels must be the true labels");
    }
    let pool_set: BTreeSet<usize> = pool.iter().copied().collect();
    let mut seen = BTreeSet::new();
    for &w in path.windows() {
        assert!(pool_set.contains(&w), "window {w} is not in the pool");
        assert!(seen.insert(w), "window {w} is used twice");
    }
    let transitions = path.labels().windows(2).filter(|w| w[0] != w[1]).count();
    assert_eq!(path.transitions(), transitions);
}

/// Rounds invariants: every round holds one patch of each class.
fn check_rounds(path: &Path, n_classes: usize) {
    assert_eq!(path.patches().len() % n_classes, 0, "incomplete round");
    for round in path.patches().chunks(n_classes) {
        let classes: BTreeSet<u32> = round.iter().map(|p| p.class).collect();
        assert_eq!(
            classes.len(),
            n_classes,
            "a round repeats a class: {round:?}"
        );
        for pair in round.windows(2) {
            assert_ne!(pair[0].class, pair[1].class);
        }
    }
}

/// Number of complete δ-blocks of each class (A7 oracle).
fn blocks_per_class(data: &Data, pool: &[usize], delta: usize) -> BTreeMap<u32, usize> {
    let mut counts: BTreeMap<u32, usize> =
        classes(data, pool).into_iter().map(|c| (c, 0)).collect();
    for (_, len, class, _) in stretches(data, pool) {
        *counts.entry(class).or_default() += len / delta;
    }
    counts
}

/// Free intervals (lengths) per class left after `path`: maximal stretches of
/// unused consecutive pool windows of one class and one run.
fn unused_stretch_lens(data: &Data, pool: &[usize], path: &Path) -> BTreeMap<u32, Vec<usize>> {
    let used: BTreeSet<usize> = path.windows().iter().copied().collect();
    let unused: Vec<usize> = pool.iter().copied().filter(|w| !used.contains(w)).collect();
    let mut out: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (_, len, class, _) in stretches(data, &unused) {
        out.entry(class).or_default().push(len);
    }
    out
}

fn var_lens(params: &VarPathParams, round: usize) -> usize {
    params.base << (round % params.cycle_len)
}

/// A unique scratch directory under the system temp dir.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "terrain-eval-paths-{name}-{}-{nanos}",
            std::process::id()
        ));
        if let Err(err) = std::fs::create_dir_all(&dir) {
            panic!("cannot create {}: {err}", dir.display());
        }
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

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

/// The Segments rule: segment s has lengths[s mod len] windows, or fewer only when
/// it ends its run's stretch; consecutive segments differ in class; at the end
/// fewer than two classes have windows left.
fn check_natural_segments(data: &Data, pool: &[usize], path: &Path, lengths: &[usize]) {
    check_common(data, pool, path);
    let pool_set: BTreeSet<usize> = pool.iter().copied().collect();
    for (s, p) in path.patches().iter().enumerate() {
        let target = lengths[s % lengths.len()];
        assert!(p.len <= target, "segment {s} is longer than {target}");
        if p.len < target {
            let next = path.windows()[p.end() - 1] + 1;
            let continues = pool_set.contains(&next)
                && data.labels[next] == p.class
                && data.runs[next] == p.run;
            assert!(
                !continues,
                "segment {s} is short although its run continues"
            );
        }
    }
    for pair in path.patches().windows(2) {
        assert_ne!(pair[0].class, pair[1].class);
    }
    let left = unused_stretch_lens(data, pool, path);
    assert!(left.len() < 2, "stopped with {} classes left", left.len());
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
// Mixed-run timeline
// ---------------------------------------------------------------------------------

const SMALL_MIXED_CSV: &str = "\
time,curL,curR,velL,velR,terrain
0.0,0.59,0.59,0.0,0.0,
1.0,0.59,0.59,0.1,0.1,FLOORING
2.0,0.59,0.59,0.1,0.1,FLOORING
3.0,0.59,0.59,0.1,0.1,FLOORING
4.0,0.59,0.59,0.1,0.1,ASPHALT
5.0,0.59,0.59,0.1,0.1,ASPHALT
6.0,0.59,0.59,0.0,0.0,
7.0,0.59,0.59,0.2,0.2,SNOW
8.0,0.59,0.59,0.2,0.2,SNOW
9.0,0.59,0.59,0.2,0.2,SNOW
10.0,0.59,0.59,0.2,0.2,SNOW
11.0,0.59,0.59,0.2,0.2,ASPHALT
";

#[test]
fn mixed_timeline_reads_a_small_file_into_segments_and_dwell_lengths() {
    let dir = TempDir::new("mixed");
    let file = dir.0.join("MIXED").join("pro_00.csv");
    std::fs::create_dir_all(file.parent().unwrap()).unwrap();
    std::fs::write(&file, SMALL_MIXED_CSV).unwrap();

    let timeline = MixedTimeline::read_borealtc(&dir.0).unwrap();
    assert_eq!(timeline, MixedTimeline::read(&file).unwrap());
    let got: Vec<(&str, f64, f64, usize)> = timeline
        .segments()
        .iter()
        .map(|s| (s.terrain.as_str(), s.start_s, s.duration_s, s.samples))
        .collect();
    assert_eq!(
        got,
        vec![
            ("FLOORING", 1.0, 3.0, 3),
            ("ASPHALT", 4.0, 2.0, 2),
            ("SNOW", 7.0, 4.0, 4),
            ("ASPHALT", 11.0, 1.0, 1),
        ]
    );
    assert_eq!(
        timeline.lengths_in_windows(DEFAULT_HOP_S).unwrap(),
        vec![3, 2, 4, 1]
    );
    // 3 s at a 2 s hop is 1.5 windows, rounded to 2; 1 s rounds to 1 (min 1).
    assert_eq!(timeline.lengths_in_windows(2.0).unwrap(), vec![2, 1, 2, 1]);
    assert!(matches!(
        timeline.lengths_in_windows(0.0),
        Err(PathError::InvalidParameter { field: "hop_s", .. })
    ));

    // The lengths drive a natural path.
    let dwell = timeline.dwell(DEFAULT_HOP_S).unwrap();
    assert_eq!(dwell, Dwell::Segments(vec![3, 2, 4, 1]));
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let path = natural_path(&view, &NaturalPathParams { dwell, seed: 3 }).unwrap();
    check_natural_segments(&data, &pool, &path, &[3, 2, 4, 1]);
}

#[test]
fn mixed_timeline_errors_name_file_line_column_and_value() {
    let dir = TempDir::new("mixed-errors");
    let write = |name: &str, text: &str| {
        let file = dir.0.join(name);
        std::fs::write(&file, text).unwrap();
        file
    };

    let file = write("no_terrain.csv", "time,curL,curR,velL,velR\n0.0,0,0,0,0\n");
    let err = MixedTimeline::read(&file).unwrap_err();
    assert!(matches!(
        err,
        PathError::MissingColumn {
            column: "terrain",
            ..
        }
    ));
    assert!(err.to_string().contains("no_terrain.csv"), "{err}");

    let file = write(
        "bad_time.csv",
        "time,curL,curR,velL,velR,terrain\n0.0,0,0,0,0,\nx1,0,0,0,0,SNOW\n",
    );
    let err = MixedTimeline::read(&file).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(
        err,
        PathError::NotANumber {
            line: 3,
            column: "time",
            ..
        }
    ));
    assert!(
        msg.contains("bad_time.csv") && msg.contains("line 3") && msg.contains("x1"),
        "{msg}"
    );

    let file = write(
        "backwards.csv",
        "time,curL,curR,velL,velR,terrain\n1.0,0,0,0,0,\n0.5,0,0,0,0,\n",
    );
    let err = MixedTimeline::read(&file).unwrap_err();
    assert!(matches!(
        err,
        PathError::TimeNotIncreasing {
            line: 3,
            previous: 1.0,
            time: 0.5,
            ..
        }
    ));
    assert!(err.to_string().contains("backwards.csv"));

    let missing = dir.0.join("absent.csv");
    assert!(matches!(
        MixedTimeline::read(&missing),
        Err(PathError::Io { .. })
    ));
}

/// The real BorealTC timeline (README: 1151.8 s, 15 labelled segments of 9–84 s,
/// FLOORING first, then ASPHALT/SNOW). Runs only where the shared data exists:
/// `BOREALTC_DIR`, else `../../../shared/data/borealtc` from this crate. The
/// required coverage of the reader is the temp-file tests above.
#[test]
fn mixed_timeline_of_the_real_file_when_present() {
    let root = std::env::var_os("BOREALTC_DIR").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/borealtc"),
        PathBuf::from,
    );
    if !root
        .join(terrain_eval::paths::BOREALTC_MIXED_TIMELINE)
        .is_file()
    {
        eprintln!("skipping: no BorealTC data at {}", root.display());
        return;
    }
    let timeline = MixedTimeline::read_borealtc(&root).unwrap();
    let segments = timeline.segments();
    assert_eq!(segments.len(), 15);
    assert_eq!(segments[0].terrain, "FLOORING");
    for s in &segments[1..] {
        assert!(s.terrain == "ASPHALT" || s.terrain == "SNOW", "{s:?}");
    }
    for s in segments {
        assert!((9.0..=85.0).contains(&s.duration_s), "{s:?}");
    }
    let lengths = timeline.lengths_in_windows(DEFAULT_HOP_S).unwrap();
    assert_eq!(lengths.len(), 15);
    assert_eq!(lengths[0], 31); // FLOORING from 41.8 s for 31.2 s
    assert_eq!(lengths[1], 84); // the longest, ASPHALT for 84.3 s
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
