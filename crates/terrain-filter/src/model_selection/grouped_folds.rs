//! Grouped k-fold splits: whole runs are held out together, never individual
//! windows (ALGORITHMS.md A5: consecutive windows share 28 samples, so a
//! shuffled split tests on near-copies of training windows).
//!
//! Runs are dealt to folds class by class (by each run's majority label) after
//! a seeded shuffle, so every fold holds about 1/k of each class's runs. When
//! groups are contiguous blocks of one long recording rather than runs, the
//! windows next to a test block (same run, adjacent row) are also removed from
//! that fold's training rows ("purged"), because they overlap a test window.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::error::{ClassifierError, invalid};

/// One train/test split of the rows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fold {
    /// Training rows, ascending.
    pub train: Vec<usize>,
    /// Test rows, ascending.
    pub test: Vec<usize>,
}

/// Cuts each run into contiguous blocks of `block` windows that act as groups
/// (DESIGN.md: a single labelled drive still gets an honest split). Returns one
/// group id per row; rows must be run-major in time order, as a
/// `terrain_eval::dataset::WindowSet` is.
pub fn contiguous_block_groups(runs: &[u32], block: usize) -> Result<Vec<u32>, ClassifierError> {
    if block == 0 {
        return Err(invalid("block", 0, "a block holds at least one window"));
    }
    let mut out = Vec::with_capacity(runs.len());
    let mut group = 0u32;
    let mut in_block = 0usize;
    for (i, &r) in runs.iter().enumerate() {
        if i > 0 && (r != runs[i - 1] || in_block == block) {
            group += 1;
            in_block = 0;
        }
        out.push(group);
        in_block += 1;
    }
    Ok(out)
}

/// `k` grouped folds over rows with the given `groups` and `labels`.
///
/// `runs` gives each row's recording, so that rows adjacent in time to a test
/// row (same run, index ±1) can be purged from training when a group is only a
/// part of a run. Every group lands in exactly one test fold.
pub fn grouped_k_fold(
    groups: &[u32],
    labels: &[u32],
    runs: &[u32],
    k: usize,
    seed: u64,
) -> Result<Vec<Fold>, ClassifierError> {
    crate::error::check_len("labels", labels.len(), groups.len())?;
    crate::error::check_len("runs", runs.len(), groups.len())?;
    if k < 2 {
        return Err(invalid("folds", k, "at least 2 folds"));
    }
    // Distinct groups with their majority label, in first-seen order.
    let mut ids: Vec<u32> = groups.to_vec();
    ids.sort_unstable();
    ids.dedup();
    if ids.len() < k {
        return Err(invalid(
            "folds",
            k,
            "more folds than groups (runs); use contiguous blocks as groups",
        ));
    }
    let n_classes = labels.iter().max().map_or(0, |m| *m as usize + 1);
    let mut votes = vec![vec![0usize; n_classes]; ids.len()];
    for (&g, &l) in groups.iter().zip(labels) {
        if let Ok(gi) = ids.binary_search(&g) {
            votes[gi][l as usize] += 1;
        }
    }
    let majority: Vec<usize> = votes
        .iter()
        .map(|v| terrain_dsp::log_space::argmax(&v.iter().map(|&c| c as f64).collect::<Vec<_>>()))
        .collect();

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fold_of = vec![0usize; ids.len()];
    // Deal each class's groups round-robin, continuing where the last class
    // stopped so that fold sizes stay even across classes.
    let mut next = 0usize;
    for class in 0..n_classes {
        let mut members: Vec<usize> = (0..ids.len()).filter(|&g| majority[g] == class).collect();
        members.shuffle(&mut rng);
        for g in members {
            fold_of[g] = next % k;
            next += 1;
        }
    }

    let row_fold: Vec<usize> = groups
        .iter()
        .map(|g| ids.binary_search(g).map_or(0, |gi| fold_of[gi]))
        .collect();
    let mut folds = Vec::with_capacity(k);
    for f in 0..k {
        let test: Vec<usize> = (0..groups.len()).filter(|&i| row_fold[i] == f).collect();
        let near_test = |i: usize| {
            let before = i > 0 && runs[i - 1] == runs[i] && row_fold[i - 1] == f;
            let after = i + 1 < runs.len() && runs[i + 1] == runs[i] && row_fold[i + 1] == f;
            before || after
        };
        let train: Vec<usize> = (0..groups.len())
            .filter(|&i| row_fold[i] != f && !near_test(i))
            .collect();
        folds.push(Fold { train, test });
    }
    Ok(folds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_runs_are_held_out_and_classes_spread() {
        // 10 runs of 5 windows, classes 0,0,0,0,0,1,1,1,1,1 by run.
        let runs: Vec<u32> = (0..50).map(|i| i / 5).collect();
        let labels: Vec<u32> = runs.iter().map(|r| u32::from(*r >= 5)).collect();
        let folds = grouped_k_fold(&runs, &labels, &runs, 5, 7).unwrap();
        let mut seen = [0; 50];
        for f in &folds {
            for &i in &f.test {
                seen[i] += 1;
                // No run is on both sides.
                assert!(f.train.iter().all(|&j| runs[j] != runs[i]));
            }
            assert_eq!(
                f.train.len() + f.test.len(),
                50,
                "runs as groups need no purge"
            );
            // Each fold tests one run of each class.
            assert!(f.test.iter().any(|&i| labels[i] == 0));
            assert!(f.test.iter().any(|&i| labels[i] == 1));
        }
        assert!(seen.iter().all(|&s| s == 1));
        assert_eq!(folds, grouped_k_fold(&runs, &labels, &runs, 5, 7).unwrap());
        assert_ne!(folds, grouped_k_fold(&runs, &labels, &runs, 5, 8).unwrap());
    }

    #[test]
    fn blocks_of_one_recording_are_purged_at_their_edges() {
        let runs = vec![0u32; 40];
        let labels: Vec<u32> = (0..40).map(|i| u32::from(i >= 20)).collect();
        let groups = contiguous_block_groups(&runs, 10).unwrap();
        assert_eq!(groups[9], 0);
        assert_eq!(groups[10], 1);
        assert_eq!(groups[39], 3);
        let folds = grouped_k_fold(&groups, &labels, &runs, 2, 1).unwrap();
        for f in &folds {
            for &i in &f.test {
                assert!(!f.train.contains(&(i + 1)) && (i == 0 || !f.train.contains(&(i - 1))));
            }
        }
    }

    #[test]
    fn block_groups_restart_at_run_changes() {
        let runs = [0, 0, 0, 1, 1, 1, 1];
        assert_eq!(
            contiguous_block_groups(&runs, 2).unwrap(),
            [0, 0, 1, 2, 2, 3, 3]
        );
        assert!(contiguous_block_groups(&runs, 0).is_err());
    }

    #[test]
    fn bad_arguments() {
        let g = [0, 1, 2];
        assert!(grouped_k_fold(&g, &[0, 1, 0], &g, 1, 0).is_err());
        assert!(grouped_k_fold(&g, &[0, 1, 0], &g, 4, 0).is_err());
        assert!(grouped_k_fold(&g, &[0, 1], &g, 2, 0).is_err());
    }
}
