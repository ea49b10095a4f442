//! Fold assignment of the internal cross-validation that yields the decision
//! values for a pair's Platt sigmoid ([`PlattFolds`]).

use rand::Rng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::params::PlattFolds;

/// The split the internal CV of a pair actually used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CvSplit {
    /// Whole groups (runs) per fold ([`PlattFolds::ByGroup`]).
    Groups,
    /// Contiguous time blocks per class: the [`PlattFolds::ByGroup`] fallback
    /// when the pair has fewer groups than folds or a group split would leave a
    /// class out of some fold's training part.
    ContiguousBlocks,
    /// LIBSVM's shuffled rows ([`PlattFolds::Shuffled`]).
    Shuffled,
}

/// The fold (`< n_folds`) of each of a pair's rows. `positive` marks the rows of
/// the pair's first class, `groups` gives each row's run; rows are in time
/// order within each class.
pub(crate) fn assign_folds(
    scheme: PlattFolds,
    n_folds: usize,
    positive: &[bool],
    groups: &[u32],
    rng: &mut ChaCha8Rng,
) -> (Vec<usize>, CvSplit) {
    match scheme {
        PlattFolds::Shuffled => (shuffled(n_folds, positive.len(), rng), CvSplit::Shuffled),
        PlattFolds::ByGroup => match by_group(n_folds, positive, groups, rng) {
            Some(f) => (f, CvSplit::Groups),
            None => (contiguous(n_folds, positive), CvSplit::ContiguousBlocks),
        },
    }
}

/// LIBSVM: a Fisher–Yates shuffle (position i swaps with a uniform position in
/// i..n), then fold f holds positions [f·n/F, (f+1)·n/F).
fn shuffled(n_folds: usize, n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut perm: Vec<usize> = (0..n).collect();
    for i in 0..n {
        let j = i + rng.random_range(0..n - i);
        perm.swap(i, j);
    }
    let mut folds = vec![0; n];
    for f in 0..n_folds {
        for &row in &perm[f * n / n_folds..(f + 1) * n / n_folds] {
            folds[row] = f;
        }
    }
    folds
}

/// Groups in a seeded random order, each to the fold with the fewest rows so far
/// (ties to the lowest fold). `None` when there are fewer groups than folds or
/// some fold's training part would lack a class.
fn by_group(
    n_folds: usize,
    positive: &[bool],
    groups: &[u32],
    rng: &mut ChaCha8Rng,
) -> Option<Vec<usize>> {
    let mut ids: Vec<u32> = groups.to_vec();
    ids.sort_unstable();
    ids.dedup();
    if ids.len() < n_folds {
        return None;
    }
    let mut size = vec![0usize; ids.len()];
    for g in groups {
        if let Ok(i) = ids.binary_search(g) {
            size[i] += 1;
        }
    }
    let mut order: Vec<usize> = (0..ids.len()).collect();
    order.shuffle(rng);
    let mut fold_rows = vec![0usize; n_folds];
    let mut fold_of_group = vec![0usize; ids.len()];
    for g in order {
        let mut best = 0;
        for f in 1..n_folds {
            if fold_rows[f] < fold_rows[best] {
                best = f;
            }
        }
        fold_of_group[g] = best;
        fold_rows[best] += size[g];
    }
    let folds: Vec<usize> = groups
        .iter()
        .map(|g| ids.binary_search(g).map_or(0, |i| fold_of_group[i]))
        .collect();
    // Every fold's training part (the other folds) must hold both classes.
    let mut pos_in = vec![0usize; n_folds];
    let mut neg_in = vec![0usize; n_folds];
    for (&f, &p) in folds.iter().zip(positive) {
        if p {
            pos_in[f] += 1;
        } else {
            neg_in[f] += 1;
        }
    }
    let (n_pos, n_neg) = (pos_in.iter().sum::<usize>(), neg_in.iter().sum::<usize>());
    let ok = (0..n_folds).all(|f| pos_in[f] < n_pos && neg_in[f] < n_neg);
    ok.then_some(folds)
}

/// Each class's rows, in time order, cut into `n_folds` contiguous blocks of
/// (nearly) equal size; block f of every class is fold f.
fn contiguous(n_folds: usize, positive: &[bool]) -> Vec<usize> {
    let n_pos = positive.iter().filter(|&&p| p).count();
    let n_neg = positive.len() - n_pos;
    let (mut seen_pos, mut seen_neg) = (0usize, 0usize);
    positive
        .iter()
        .map(|&p| {
            if p {
                seen_pos += 1;
                (seen_pos - 1) * n_folds / n_pos
            } else {
                seen_neg += 1;
                (seen_neg - 1) * n_folds / n_neg
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    fn rng() -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(7)
    }

    #[test]
    fn groups_never_straddle_folds_and_folds_are_balanced() {
        // Class 0: runs 0..4 (sizes 10, 20, 30, 40), class 1: runs 4..8.
        let mut positive = Vec::new();
        let mut groups = Vec::new();
        for g in 0..8u32 {
            let n = 10 * (g as usize % 4 + 1);
            positive.extend(std::iter::repeat_n(g < 4, n));
            groups.extend(std::iter::repeat_n(g, n));
        }
        let (folds, split) = assign_folds(PlattFolds::ByGroup, 5, &positive, &groups, &mut rng());
        assert_eq!(split, CvSplit::Groups);
        for g in 0..8u32 {
            let f: Vec<usize> = (0..groups.len())
                .filter(|&t| groups[t] == g)
                .map(|t| folds[t])
                .collect();
            assert!(f.iter().all(|&x| x == f[0]), "group {g} straddles folds");
        }
        let mut sizes = [0usize; 5];
        folds.iter().for_each(|&f| sizes[f] += 1);
        assert!(sizes.iter().all(|&s| s > 0 && s <= 80), "{sizes:?}");
    }

    #[test]
    fn too_few_groups_fall_back_to_contiguous_blocks_per_class() {
        let positive: Vec<bool> = (0..30).map(|t| t < 12).collect();
        let groups: Vec<u32> = (0..30).map(|t| if t < 12 { 0 } else { 1 }).collect();
        let (folds, split) = assign_folds(PlattFolds::ByGroup, 5, &positive, &groups, &mut rng());
        assert_eq!(split, CvSplit::ContiguousBlocks);
        // Non-decreasing within each class, every fold holds both classes.
        assert!(folds[..12].windows(2).all(|w| w[0] <= w[1]));
        assert!(folds[12..].windows(2).all(|w| w[0] <= w[1]));
        for f in 0..5 {
            assert!(folds[..12].contains(&f) && folds[12..].contains(&f));
        }
    }

    #[test]
    fn a_class_in_one_group_falls_back() {
        // Class 0 is one run, class 1 is six runs: a group split would train
        // one fold without class 0.
        let positive: Vec<bool> = (0..70).map(|t| t < 10).collect();
        let groups: Vec<u32> = (0..70)
            .map(|t| if t < 10 { 0 } else { 1 + t / 10 })
            .collect();
        let (_, split) = assign_folds(PlattFolds::ByGroup, 5, &positive, &groups, &mut rng());
        assert_eq!(split, CvSplit::ContiguousBlocks);
    }

    #[test]
    fn shuffled_folds_have_libsvm_sizes_and_depend_on_the_seed() {
        let positive = vec![true; 23];
        let groups = vec![0; 23];
        let (a, split) = assign_folds(PlattFolds::Shuffled, 5, &positive, &groups, &mut rng());
        assert_eq!(split, CvSplit::Shuffled);
        let mut sizes = [0usize; 5];
        a.iter().for_each(|&f| sizes[f] += 1);
        // ⌊(f+1)·23/5⌋ − ⌊f·23/5⌋
        assert_eq!(sizes, [4, 5, 4, 5, 5]);
        let (b, _) = assign_folds(PlattFolds::Shuffled, 5, &positive, &groups, &mut rng());
        assert_eq!(a, b);
        let mut other = ChaCha8Rng::seed_from_u64(8);
        let (c, _) = assign_folds(PlattFolds::Shuffled, 5, &positive, &groups, &mut other);
        assert_ne!(a, c);
    }
}
