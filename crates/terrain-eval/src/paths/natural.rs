//! Natural paths (§2.2.1 of the dissertation, ALGORITHMS.md §1.2): contiguous
//! traversals built from held-out single-terrain runs.
//!
//! BorealTC has no natural transitions in its IMU data (its README, caveat 1), so a
//! natural path is a splice of whole runs or of pieces of runs. Every join between
//! runs is artificial; say so when reporting results on these paths.
//!
//! **[`Dwell::WholeRuns`]** (default): the pool's distinct runs are put in ascending
//! run-id order and shuffled with the seed; each run contributes all its pool
//! windows in time order. Every pool window is used exactly once. A run's windows
//! form one patch per maximal stretch of consecutive windows of one class (so one
//! patch per run for single-terrain runs, more if the pool has gaps inside a run or
//! a run changes label).
//!
//! **[`Dwell::Segments`]`(lengths)`**: every class keeps a queue of its stretches
//! (maximal runs of consecutive windows of one class and one run) shuffled with the
//! seed, and a cursor into the current one. Segment `s = 0, 1, …` has target length
//! `L = lengths[s mod lengths.len()]` and is built as follows:
//!
//! 1. If fewer than two classes have windows left, stop. (The leftover windows of
//!    the last class are not used: appending them would end the path with a dwell
//!    the profile did not ask for.)
//! 2. Choose the class uniformly among the classes with windows left, excluding the
//!    previous segment's class (none is excluded for segment 0). Because step 1
//!    leaves at least two classes, there is always a candidate.
//! 3. The segment is the next `min(L, w)` windows of that class's current stretch,
//!    where `w` is the number of windows the stretch has left: a segment never
//!    crosses from one run into another, so if the current run has fewer than `L`
//!    windows left the segment is the rest of it (and the next segment of this class
//!    starts the class's next stretch). Each segment is one [`Patch`](super::Patch).
//!
//! Consecutive segments therefore always differ in class, and a class resumes where
//! it stopped, as a robot returning to the same surface would. This needs at least
//! two classes in the pool.
//!
//! Random numbers come from one `ChaCha8Rng::seed_from_u64(seed)`: for `WholeRuns`
//! the run shuffle; for `Segments` the per-class stretch shuffles (ascending class),
//! then one class choice per segment.

use std::collections::BTreeMap;

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::pool::Stretch;
use super::{Dwell, NaturalPathParams, Path, PathError, WindowPool};

/// Builds a natural path from the pool's runs (see the module docs for the rules).
///
/// # Errors
///
/// - [`PathError::InvalidParameter`] if `params` does not validate;
/// - [`PathError::TooFewClasses`] for [`Dwell::Segments`] if the pool has fewer
///   than two classes.
pub fn natural_path(pool: &WindowPool<'_>, params: &NaturalPathParams) -> Result<Path, PathError> {
    params.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    match &params.dwell {
        Dwell::WholeRuns => Ok(whole_runs(pool, &mut rng)),
        Dwell::Segments(lengths) => segments(pool, lengths, &mut rng),
    }
}

fn whole_runs(pool: &WindowPool<'_>, rng: &mut ChaCha8Rng) -> Path {
    let mut by_run: BTreeMap<u32, Vec<Stretch>> = BTreeMap::new();
    for s in pool.stretches() {
        by_run.entry(s.run).or_default().push(s);
    }
    let mut runs: Vec<Vec<Stretch>> = by_run.into_values().collect();
    runs.shuffle(rng);
    let mut path = Path::with_capacity(pool.len());
    for stretch in runs.into_iter().flatten() {
        path.push(stretch);
    }
    path
}

/// A class's queue of stretches and how far it has been consumed.
struct ClassQueue {
    stretches: Vec<Stretch>,
    /// Index of the current stretch.
    current: usize,
    /// Windows of the current stretch already used.
    used: usize,
    /// Windows left over all stretches.
    left: usize,
}

impl ClassQueue {
    /// Takes up to `len` windows from the current stretch (never crossing into the
    /// next one). Returns `None` only if the class has no window left.
    fn take(&mut self, len: usize) -> Option<Stretch> {
        while let Some(s) = self.stretches.get(self.current) {
            if self.used < s.len {
                let n = len.min(s.len - self.used);
                let taken = Stretch {
                    first: s.first + self.used,
                    len: n,
                    class: s.class,
                    run: s.run,
                };
                self.used += n;
                self.left -= n;
                return Some(taken);
            }
            self.current += 1;
            self.used = 0;
        }
        None
    }
}

fn segments(
    pool: &WindowPool<'_>,
    lengths: &[usize],
    rng: &mut ChaCha8Rng,
) -> Result<Path, PathError> {
    let groups = pool.stretches_by_class();
    if groups.len() < 2 {
        return Err(PathError::TooFewClasses {
            classes: groups.len(),
            needed: 2,
        });
    }
    let mut queues: Vec<ClassQueue> = groups
        .into_iter()
        .map(|g| {
            let left = g.windows();
            let mut stretches = g.stretches;
            stretches.shuffle(rng);
            ClassQueue {
                stretches,
                current: 0,
                used: 0,
                left,
            }
        })
        .collect();
    let mut path = Path::with_capacity(pool.len());
    let mut previous: Option<usize> = None;
    let mut candidates: Vec<usize> = Vec::with_capacity(queues.len());
    for segment in 0usize.. {
        if queues.iter().filter(|q| q.left > 0).count() < 2 {
            break;
        }
        candidates.clear();
        candidates.extend((0..queues.len()).filter(|&c| queues[c].left > 0 && Some(c) != previous));
        if candidates.is_empty() {
            // Unreachable: at least two classes have windows and one is excluded.
            break;
        }
        let class = candidates[rng.random_range(0..candidates.len())];
        let len = lengths[segment % lengths.len()];
        match queues[class].take(len) {
            Some(stretch) => path.push(stretch),
            // Unreachable: the class has windows left.
            None => break,
        }
        previous = Some(class);
    }
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs (run id: class, length): 0: (0, 4), 1: (1, 3), 2: (0, 2), 3: (2, 5).
    fn data() -> (Vec<u32>, Vec<u32>) {
        let mut labels = Vec::new();
        let mut runs = Vec::new();
        for (run, (class, len)) in [(0u32, 4usize), (1, 3), (0, 2), (2, 5)]
            .into_iter()
            .enumerate()
        {
            labels.extend(std::iter::repeat_n(class, len));
            runs.extend(std::iter::repeat_n(run as u32, len));
        }
        (labels, runs)
    }

    #[test]
    fn whole_runs_keep_runs_intact_and_use_every_window() {
        let (labels, runs) = data();
        let indices: Vec<usize> = (0..labels.len()).collect();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let path = natural_path(&pool, &NaturalPathParams::default()).unwrap();
        let mut windows = path.windows().to_vec();
        windows.sort_unstable();
        assert_eq!(windows, indices);
        assert_eq!(path.patches().len(), 4);
        let run_lens: BTreeMap<u32, usize> =
            path.patches().iter().map(|p| (p.run, p.len)).collect();
        assert_eq!(run_lens, BTreeMap::from([(0, 4), (1, 3), (2, 2), (3, 5)]));
    }

    #[test]
    fn whole_runs_split_at_pool_gaps() {
        let (labels, runs) = data();
        // Drop window 1 from run 0: its windows 0 and 2, 3 are no longer consecutive.
        let indices: Vec<usize> = (0..labels.len()).filter(|&w| w != 1).collect();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let path = natural_path(&pool, &NaturalPathParams::default()).unwrap();
        assert_eq!(path.patches().len(), 5);
        assert_eq!(path.len(), indices.len());
    }

    #[test]
    fn segments_alternate_classes_and_respect_lengths() {
        let (labels, runs) = data();
        let indices: Vec<usize> = (0..labels.len()).collect();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let lengths = vec![3, 1];
        for seed in 0..20 {
            let params = NaturalPathParams {
                dwell: Dwell::Segments(lengths.clone()),
                seed,
            };
            let path = natural_path(&pool, &params).unwrap();
            for (s, pair) in path.patches().windows(2).enumerate() {
                assert_ne!(pair[0].class, pair[1].class, "seed {seed}, segment {s}");
            }
            for (s, p) in path.patches().iter().enumerate() {
                assert!(p.len <= lengths[s % 2], "seed {seed}, segment {s}");
            }
        }
    }

    #[test]
    fn segments_need_two_classes() {
        let labels = [0, 0, 0];
        let runs = [0, 0, 1];
        let indices = [0, 1, 2];
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let params = NaturalPathParams {
            dwell: Dwell::Segments(vec![1]),
            seed: 0,
        };
        assert!(matches!(
            natural_path(&pool, &params),
            Err(PathError::TooFewClasses {
                classes: 1,
                needed: 2
            })
        ));
        // Whole runs work with one class.
        let path = natural_path(&pool, &NaturalPathParams::default()).unwrap();
        assert_eq!(path.len(), 3);
    }

    #[test]
    fn class_queue_never_crosses_a_stretch() {
        let mut q = ClassQueue {
            stretches: vec![
                Stretch {
                    first: 10,
                    len: 3,
                    class: 0,
                    run: 1,
                },
                Stretch {
                    first: 0,
                    len: 2,
                    class: 0,
                    run: 0,
                },
            ],
            current: 0,
            used: 0,
            left: 5,
        };
        let taken: Vec<(usize, usize)> = std::iter::from_fn(|| q.take(2))
            .map(|s| (s.first, s.len))
            .collect();
        assert_eq!(taken, vec![(10, 2), (12, 1), (0, 2)]);
        assert_eq!(q.left, 0);
    }

    #[test]
    fn invalid_params_are_rejected_before_use() {
        let (labels, runs) = data();
        let indices: Vec<usize> = (0..labels.len()).collect();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let params = NaturalPathParams {
            dwell: Dwell::Segments(vec![0]),
            seed: 0,
        };
        assert!(matches!(
            natural_path(&pool, &params),
            Err(PathError::InvalidParameter { field: "dwell", .. })
        ));
    }
}
