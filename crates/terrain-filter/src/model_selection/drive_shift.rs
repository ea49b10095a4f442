//! When grouped cross-validation cannot see drive-to-drive shift (issue 12).
//!
//! Folds of contiguous blocks of one recording test on windows of the same
//! drive as the training windows: the same tilt of the sensor, the same tyre
//! pressure, the same stretch of road. A model that leans on what only that
//! drive has (the gravity bin of one drive: sd 0.68 around 1256) scores well
//! there and fails on the next drive (issue 12: CV 0.81, next drive 0.65).
//! Even with whole runs as groups, a class with fewer than three runs leaves
//! at most one other run of it in a fold's training part, which cannot tell
//! what varies between drives. [`DriveShiftCheck::check`] finds these cases;
//! training then warns and chooses hyper-parameters by a rule that does not
//! trust that CV (`training::BlindCvRule`).

use serde::{Deserialize, Serialize};

/// The default least number of runs per class for a CV that sees
/// drive-to-drive shift: with 3 runs, every fold that holds one out still
/// trains on two different drives of the class.
pub const MIN_RUNS_PER_CLASS: usize = 3;

/// Why a cross-validation cannot see drive-to-drive shift: stored in the model
/// file and printed by `terraind train`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveShiftWarning {
    /// Distinct recordings (runs) in the training data.
    pub recordings: usize,
    /// The classes with fewer than `min_runs` runs: `(name, runs)`.
    pub short_classes: Vec<(String, usize)>,
    /// The threshold used.
    pub min_runs: usize,
    /// How the hyper-parameters were chosen because of it.
    pub rule: String,
}

impl DriveShiftWarning {
    /// The message `terraind train` prints.
    pub fn message(&self) -> String {
        let classes: Vec<String> = self
            .short_classes
            .iter()
            .map(|(n, r)| format!("{n} ({r} run{})", if *r == 1 { "" } else { "s" }))
            .collect();
        format!(
            "cross-validation cannot see drive-to-drive shift: {} recording{} in the training data, fewer than {} runs of {}; its TPR is that of the training drive{}, not of a new drive. Hyper-parameters: {}",
            self.recordings,
            if self.recordings == 1 { "" } else { "s" },
            self.min_runs,
            classes.join(", "),
            if self.recordings == 1 { "" } else { "s" },
            self.rule
        )
    }
}

/// The check of [`DriveShiftWarning`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriveShiftCheck {
    /// Least number of runs per class (default [`MIN_RUNS_PER_CLASS`]).
    pub min_runs: usize,
}

impl Default for DriveShiftCheck {
    fn default() -> Self {
        DriveShiftCheck {
            min_runs: MIN_RUNS_PER_CLASS,
        }
    }
}

impl DriveShiftCheck {
    /// Runs per class of labelled rows (`labels[i]` in `0..names.len()`,
    /// `runs[i]` the recording of row i), and the warning if some class has
    /// fewer than `min_runs` or there is only one recording. `rule` goes into
    /// the warning. A class without rows counts 0 runs.
    pub fn check(
        &self,
        labels: &[u32],
        runs: &[u32],
        names: &[String],
        rule: &str,
    ) -> Option<DriveShiftWarning> {
        let per_class = runs_per_class(labels, runs, names.len());
        let mut all: Vec<u32> = runs.to_vec();
        all.sort_unstable();
        all.dedup();
        let short_classes: Vec<(String, usize)> = names
            .iter()
            .zip(&per_class)
            .filter(|(_, r)| **r < self.min_runs)
            .map(|(n, r)| (n.clone(), *r))
            .collect();
        if all.len() > 1 && short_classes.is_empty() {
            return None;
        }
        Some(DriveShiftWarning {
            recordings: all.len(),
            short_classes,
            min_runs: self.min_runs,
            rule: rule.to_string(),
        })
    }
}

/// The number of distinct runs holding rows of each class.
pub fn runs_per_class(labels: &[u32], runs: &[u32], n_classes: usize) -> Vec<usize> {
    let mut pairs: Vec<(u32, u32)> = labels.iter().copied().zip(runs.iter().copied()).collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut out = vec![0; n_classes];
    for (l, _) in pairs {
        if let Some(c) = out.get_mut(l as usize) {
            *c += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["grass", "gravel", "snow"].map(String::from).to_vec()
    }

    #[test]
    fn one_recording_and_short_classes_are_caught() {
        // One recording of three classes.
        let labels = [0, 0, 1, 1, 2, 2];
        let w = DriveShiftCheck::default()
            .check(&labels, &[0; 6], &names(), "r")
            .unwrap();
        assert_eq!(w.recordings, 1);
        assert_eq!(
            w.short_classes,
            vec![
                ("grass".into(), 1),
                ("gravel".into(), 1),
                ("snow".into(), 1)
            ]
        );
        let m = w.message();
        assert!(
            m.contains("1 recording in") && m.contains("gravel (1 run)"),
            "{m}"
        );
        // Three runs of grass and gravel, two of snow.
        let labels = [0, 0, 0, 1, 1, 1, 2, 2];
        let runs = [0, 1, 2, 3, 4, 5, 6, 7];
        let w = DriveShiftCheck::default()
            .check(&labels, &runs, &names(), "r")
            .unwrap();
        assert_eq!(w.recordings, 8);
        assert_eq!(w.short_classes, vec![("snow".into(), 2)]);
        assert!(w.message().contains("snow (2 runs)"));
        // Three runs of each: no warning.
        let labels = [0, 0, 0, 1, 1, 1, 2, 2, 2];
        let runs = [0, 1, 2, 3, 4, 5, 6, 7, 8];
        assert!(
            DriveShiftCheck::default()
                .check(&labels, &runs, &names(), "r")
                .is_none()
        );
        // A run holding two classes counts for both.
        assert_eq!(
            runs_per_class(&[0, 1, 0, 1], &[0, 0, 1, 1], 3),
            vec![2, 2, 0]
        );
    }
}
