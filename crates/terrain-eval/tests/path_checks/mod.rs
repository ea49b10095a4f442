//! The pools the path tests build and the independent checkers of the
//! invariants every construction promises (ALGORITHMS.md §1.2, A5–A8), shared by
//! `paths.rs` and `mixed_timeline.rs`.

// Each test binary uses a part of these.
#![allow(dead_code)]

use std::collections::{BTreeMap, BTreeSet};

use terrain_eval::paths::{Path, VarPathParams};

/// A data set built from runs; each run is a list of (class, windows) pieces, so a
/// run may change label (a generic labelled recording) or not (BorealTC).
pub struct Data {
    pub labels: Vec<u32>,
    pub runs: Vec<u32>,
}

impl Data {
    pub fn new(runs: &[Vec<(u32, usize)>]) -> Self {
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

    pub fn all(&self) -> Vec<usize> {
        (0..self.labels.len()).collect()
    }
}

/// Five single-terrain runs over three classes, of uneven lengths.
pub fn three_class_data() -> Data {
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
pub fn stretches(data: &Data, pool: &[usize]) -> Vec<(usize, usize, u32, u32)> {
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

pub fn classes(data: &Data, pool: &[usize]) -> BTreeSet<u32> {
    pool.iter().map(|&w| data.labels[w]).collect()
}

/// Invariants shared by every construction: patches partition the path in order,
/// each patch is consecutive windows of one class and one run, labels are the true
/// labels, every window is from the pool and none is used twice.
pub fn check_common(data: &Data, pool: &[usize], path: &Path) {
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
pub fn check_rounds(path: &Path, n_classes: usize) {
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
pub fn blocks_per_class(data: &Data, pool: &[usize], delta: usize) -> BTreeMap<u32, usize> {
    let mut counts: BTreeMap<u32, usize> =
        classes(data, pool).into_iter().map(|c| (c, 0)).collect();
    for (_, len, class, _) in stretches(data, pool) {
        *counts.entry(class).or_default() += len / delta;
    }
    counts
}

/// Free intervals (lengths) per class left after `path`: maximal stretches of
/// unused consecutive pool windows of one class and one run.
pub fn unused_stretch_lens(data: &Data, pool: &[usize], path: &Path) -> BTreeMap<u32, Vec<usize>> {
    let used: BTreeSet<usize> = path.windows().iter().copied().collect();
    let unused: Vec<usize> = pool.iter().copied().filter(|w| !used.contains(w)).collect();
    let mut out: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (_, len, class, _) in stretches(data, &unused) {
        out.entry(class).or_default().push(len);
    }
    out
}

pub fn var_lens(params: &VarPathParams, round: usize) -> usize {
    params.base << (round % params.cycle_len)
}

/// The Segments rule: segment s has lengths[s mod len] windows, or fewer only when
/// it ends its run's stretch; consecutive segments differ in class; at the end
/// fewer than two classes have windows left.
pub fn check_natural_segments(data: &Data, pool: &[usize], path: &Path, lengths: &[usize]) {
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
