//! The 2/3 : 1/3 split of the training data into a reduced training set and a
//! threshold-estimation set (dissertation §4.4.2; ALGORITHMS.md §3.4, A5).
//!
//! **Per class, by groups.** For each class, its windows are grouped by run
//! (group id). If the class occurs in two or more runs, whole runs go to one
//! side: the runs are shuffled with the seed and the shortest prefix of the
//! shuffled order whose window count is closest to `estimation_fraction` of the
//! class's windows becomes the estimation part (at least one run on each side).
//! So no estimation window is adjacent in time to a training window of its class
//! (A5: consecutive windows share 28 samples).
//!
//! **A class in a single run** (e.g. one continuous recording cut into blocks
//! that act as groups, DESIGN.md) is cut in time, as the dissertation's 3-class
//! experiment does: the first windows train, the last `round(fraction·n)` windows
//! estimate, and the `guard_windows` windows before the cut are dropped from
//! both, so the two parts share no samples.
//!
//! Classes are processed in ascending order, all shuffles draw from one
//! `ChaCha8Rng::seed_from_u64(seed)`, so a seed fixes the split on every
//! platform.
//!
//! A run that holds several classes may have windows on both sides (one class's
//! windows train, another's estimate); their boundary windows overlap in time.
//! BorealTC's runs are single-terrain, where this cannot happen.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::FilterError;

/// Default share of each class's windows that goes to threshold estimation.
pub const DEFAULT_ESTIMATION_FRACTION: f64 = 1.0 / 3.0;
/// Default number of windows dropped at a cut inside a run (one window overlaps
/// the next by 28 of 128 samples).
pub const DEFAULT_GUARD_WINDOWS: usize = 1;
/// Default seed of the run shuffles.
pub const DEFAULT_SPLIT_SEED: u64 = 0;

/// Parameters of [`threshold_split`].
///
/// | field | default | rule |
/// |---|---|---|
/// | `estimation_fraction` | 1/3 (§4.4.2) | finite, in (0, 1) |
/// | `guard_windows` | 1 | – |
/// | `seed` | 0 | – |
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ThresholdSplitParams {
    /// Share of each class's windows for the estimation set.
    pub estimation_fraction: f64,
    /// Windows dropped before the cut when a class has a single run.
    pub guard_windows: usize,
    /// Seed of the run shuffles.
    pub seed: u64,
}

impl Default for ThresholdSplitParams {
    fn default() -> Self {
        Self {
            estimation_fraction: DEFAULT_ESTIMATION_FRACTION,
            guard_windows: DEFAULT_GUARD_WINDOWS,
            seed: DEFAULT_SPLIT_SEED,
        }
    }
}

impl ThresholdSplitParams {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`FilterError::InvalidParameter`] naming `estimation_fraction` unless it
    /// is finite and in (0, 1).
    pub fn validate(&self) -> Result<(), FilterError> {
        let f = self.estimation_fraction;
        if !(f.is_finite() && f > 0.0 && f < 1.0) {
            return Err(FilterError::invalid(
                "estimation_fraction",
                f,
                "the estimation share must be in (0, 1)",
            ));
        }
        Ok(())
    }
}

/// The result of [`threshold_split`]: window indices of the reduced training set
/// and of the threshold-estimation set, each ascending (time order).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ThresholdSplit {
    training: Vec<usize>,
    estimation: Vec<usize>,
    estimation_groups: Vec<u32>,
}

impl ThresholdSplit {
    /// Windows for training the classifier, ascending.
    pub fn training(&self) -> &[usize] {
        &self.training
    }

    /// Windows for threshold and scheme selection, ascending.
    pub fn estimation(&self) -> &[usize] {
        &self.estimation
    }

    /// A group id per estimation window such that two estimation windows that are
    /// neighbours in [`estimation`](Self::estimation) share an id iff they are in
    /// the same run and adjacent in the original numbering: the `runs` argument
    /// of [`select_filter`](super::select_filter) for the compacted estimation
    /// set. Ids count up from 0.
    pub fn estimation_groups(&self) -> &[u32] {
        &self.estimation_groups
    }
}

/// Splits windows `0..n` (class `labels[i]`, run `runs[i]`, time order) per class
/// into a reduced training and a threshold-estimation part (module docs).
///
/// # Errors
///
/// [`FilterError::InvalidParameter`] if `params` does not validate,
/// [`FilterError::LengthMismatch`] if `runs` and `labels` differ in length,
/// [`FilterError::Empty`] for no windows, [`FilterError::TooFewWindows`] for a
/// class in a single run with fewer than `guard_windows + 2` windows.
pub fn threshold_split(
    labels: &[u32],
    runs: &[u32],
    params: &ThresholdSplitParams,
) -> Result<ThresholdSplit, FilterError> {
    params.validate()?;
    if runs.len() != labels.len() {
        return Err(FilterError::LengthMismatch {
            what: "runs",
            got: runs.len(),
            expected: labels.len(),
        });
    }
    if labels.is_empty() {
        return Err(FilterError::Empty);
    }
    // class → run → windows (ascending).
    let mut by_class: BTreeMap<u32, BTreeMap<u32, Vec<usize>>> = BTreeMap::new();
    for (i, (&label, &run)) in labels.iter().zip(runs).enumerate() {
        by_class
            .entry(label)
            .or_default()
            .entry(run)
            .or_default()
            .push(i);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut training = Vec::with_capacity(labels.len());
    let mut estimation = Vec::with_capacity(labels.len() / 2);
    for (class, by_run) in by_class {
        let n: usize = by_run.values().map(Vec::len).sum();
        let target = params.estimation_fraction * n as f64;
        if by_run.len() >= 2 {
            let mut order: Vec<&Vec<usize>> = by_run.values().collect();
            order.shuffle(&mut rng);
            let mut best = (f64::INFINITY, 1);
            let mut cumulative = 0;
            for (m, windows) in order.iter().enumerate().take(order.len() - 1) {
                cumulative += windows.len();
                let distance = (cumulative as f64 - target).abs();
                if distance < best.0 {
                    best = (distance, m + 1);
                }
            }
            for (m, windows) in order.iter().enumerate() {
                let side = if m < best.1 {
                    &mut estimation
                } else {
                    &mut training
                };
                side.extend_from_slice(windows);
            }
        } else {
            let windows: Vec<usize> = by_run.into_values().flatten().collect();
            let guard = params.guard_windows;
            let needed = guard.saturating_add(2);
            if n < needed {
                return Err(FilterError::TooFewWindows {
                    class,
                    windows: n,
                    needed,
                    guard,
                });
            }
            let n_est = (target.round() as usize).clamp(1, n - guard - 1);
            let cut = n - n_est;
            training.extend_from_slice(&windows[..cut - guard]);
            estimation.extend_from_slice(&windows[cut..]);
        }
    }
    training.sort_unstable();
    estimation.sort_unstable();
    let estimation_groups = contiguous_groups(&estimation, runs);
    Ok(ThresholdSplit {
        training,
        estimation,
        estimation_groups,
    })
}

/// Group ids for the ascending windows `indices`: a new id wherever the run
/// changes or the index is not the previous one plus 1.
fn contiguous_groups(indices: &[usize], runs: &[u32]) -> Vec<u32> {
    let mut groups = Vec::with_capacity(indices.len());
    let mut id = 0u32;
    for (p, &w) in indices.iter().enumerate() {
        if p > 0 {
            let prev = indices[p - 1];
            if w != prev + 1 || runs[w] != runs[prev] {
                id += 1;
            }
        }
        groups.push(id);
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_runs_go_to_one_side_per_class() {
        // Class 0: runs 0, 1, 2 with 30, 30, 30 windows; class 1: runs 3..=5.
        let mut labels = Vec::new();
        let mut runs = Vec::new();
        for run in 0..6u32 {
            labels.extend(std::iter::repeat_n(u32::from(run >= 3), 30));
            runs.extend(std::iter::repeat_n(run, 30));
        }
        let split = threshold_split(&labels, &runs, &ThresholdSplitParams::default()).unwrap();
        assert_eq!(split.training().len(), 120);
        assert_eq!(split.estimation().len(), 60);
        for class in 0..2 {
            let est_runs: Vec<u32> = split
                .estimation()
                .iter()
                .filter(|&&w| labels[w] == class)
                .map(|&w| runs[w])
                .collect();
            assert_eq!(est_runs.len(), 30, "one run of class {class}");
            assert!(est_runs.iter().all(|&r| r == est_runs[0]));
            assert!(split.training().iter().all(|&w| runs[w] != est_runs[0]));
        }
        // Two whole runs: two groups.
        assert_eq!(split.estimation_groups().first(), Some(&0));
        assert_eq!(split.estimation_groups().last(), Some(&1));
        // Seeded: the same split again, and ascending.
        assert_eq!(
            threshold_split(&labels, &runs, &ThresholdSplitParams::default()).unwrap(),
            split
        );
        assert!(split.estimation().windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn a_single_run_is_cut_in_time_with_a_guard() {
        let labels = [0u32; 10];
        let runs = [4u32; 10];
        let split = threshold_split(&labels, &runs, &ThresholdSplitParams::default()).unwrap();
        // round(10/3) = 3 estimation windows, 1 guard window.
        assert_eq!(split.estimation(), &[7, 8, 9]);
        assert_eq!(split.training(), &[0, 1, 2, 3, 4, 5]);
        assert_eq!(split.estimation_groups(), &[0, 0, 0]);
    }

    #[test]
    fn too_few_windows_in_a_single_run() {
        let err = threshold_split(&[0, 0], &[0, 0], &ThresholdSplitParams::default()).unwrap_err();
        assert!(
            matches!(
                err,
                FilterError::TooFewWindows {
                    class: 0,
                    windows: 2,
                    needed: 3,
                    guard: 1
                }
            ),
            "{err}"
        );
        let no_guard = ThresholdSplitParams {
            guard_windows: 0,
            ..Default::default()
        };
        let split = threshold_split(&[0, 0], &[0, 0], &no_guard).unwrap();
        assert_eq!((split.training(), split.estimation()), (&[0][..], &[1][..]));
    }

    #[test]
    fn groups_break_at_gaps_and_runs() {
        let runs = [0, 0, 0, 0, 1, 1];
        assert_eq!(
            contiguous_groups(&[0, 1, 3, 4, 5], &runs),
            vec![0, 0, 1, 2, 2]
        );
    }

    #[test]
    fn estimation_fraction_must_be_in_open_unit_interval() {
        for f in [0.0, 1.0, -0.5, f64::NAN] {
            let p = ThresholdSplitParams {
                estimation_fraction: f,
                ..Default::default()
            };
            assert!(matches!(
                p.validate(),
                Err(FilterError::InvalidParameter {
                    field: "estimation_fraction",
                    ..
                })
            ));
        }
        ThresholdSplitParams::default().validate().unwrap();
    }

    #[test]
    fn input_shapes_are_checked() {
        let p = ThresholdSplitParams::default();
        assert!(matches!(
            threshold_split(&[0, 1], &[0], &p),
            Err(FilterError::LengthMismatch {
                got: 1,
                expected: 2,
                ..
            })
        ));
        assert!(matches!(
            threshold_split(&[], &[], &p),
            Err(FilterError::Empty)
        ));
    }
}
