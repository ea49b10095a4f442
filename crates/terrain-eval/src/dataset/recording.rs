//! In-memory recordings and data sets.

use std::path::PathBuf;

use terrain_dsp::{ImuReading, WheelReading};

/// Terrain labels of a recording's samples (class indices into
/// [`Dataset::class_names`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Labels {
    /// No label information.
    None,
    /// Every sample has this class (a BorealTC run).
    Constant(u32),
    /// One optional label per sample (a CSV label column; empty cells are `None`).
    PerSample(Vec<Option<u32>>),
}

/// One contiguous recording: one run of the BorealTC layout, or one CSV file.
/// Its samples are in file order: time strictly increasing, unless read with
/// [`FaultyRows::Keep`](super::FaultyRows::Keep), which keeps faulty samples (a
/// non-finite value, a time that does not increase) for the sample checks of
/// the windowing to reject and count.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Run id, the group of grouped splits (BorealTC `run_id`, or the CSV file stem).
    pub run_id: String,
    /// The file it was read from.
    pub path: PathBuf,
    /// The samples. Angular rates are NaN when the file has no gyro columns
    /// ([`Recording::has_gyro`]).
    pub samples: Vec<ImuReading>,
    /// Whether the file had angular-rate columns.
    pub has_gyro: bool,
    /// Per-sample terrain labels.
    pub labels: Labels,
    /// Wheel-service readings on the samples' clock, in file order (empty
    /// when the recording has none: a BorealTC run without `pro_file`, a CSV
    /// file without a `.wheel.csv` beside it). See `csv_wheel`.
    pub wheel: Vec<WheelReading>,
}

impl Recording {
    /// The label of sample `i`.
    pub fn label(&self, i: usize) -> Option<u32> {
        match &self.labels {
            Labels::None => None,
            Labels::Constant(c) => Some(*c),
            Labels::PerSample(v) => v.get(i).copied().flatten(),
        }
    }

    /// The majority label of samples `range` (A4: a transition window takes the
    /// label of most of its samples; ties go to the lowest class index, A2).
    /// Unlabelled samples do not vote, but more than half of the window must be
    /// labelled, else the window is unlabelled.
    pub fn majority_label(&self, range: std::ops::Range<usize>, n_classes: usize) -> Option<u32> {
        self.majority(range, n_classes)
    }

    /// [`majority_label`](Self::majority_label) of the samples with indices
    /// `samples` (a window that the sample checks kept some samples out of).
    pub fn majority_label_of(&self, samples: &[usize], n_classes: usize) -> Option<u32> {
        self.majority(samples.iter().copied(), n_classes)
    }

    fn majority(
        &self,
        samples: impl ExactSizeIterator<Item = usize>,
        n_classes: usize,
    ) -> Option<u32> {
        match &self.labels {
            Labels::None => None,
            Labels::Constant(c) => Some(*c),
            Labels::PerSample(v) => {
                let len = samples.len();
                let mut counts = vec![0usize; n_classes];
                let mut labelled = 0;
                for i in samples {
                    // A sample past the end makes the window unlabelled.
                    if let Some(l) = v.get(i)?
                        && let Some(c) = counts.get_mut(*l as usize)
                    {
                        *c += 1;
                        labelled += 1;
                    }
                }
                if 2 * labelled <= len {
                    return None;
                }
                let mut best = 0;
                for (i, &c) in counts.iter().enumerate() {
                    if c > counts[best] {
                        best = i;
                    }
                }
                Some(best as u32)
            }
        }
    }
}

/// A set of recordings sharing one class-name list.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dataset {
    /// Class names, sorted; a label `c` means `class_names[c]`.
    pub class_names: Vec<String>,
    /// The recordings, each its own time sequence.
    pub recordings: Vec<Recording>,
    /// Where it was read from (a BorealTC folder, or the CSV files).
    pub sources: Vec<PathBuf>,
}

impl Dataset {
    /// Total number of samples.
    pub fn samples(&self) -> usize {
        self.recordings.iter().map(|r| r.samples.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(labels: Labels, n: usize) -> Recording {
        Recording {
            run_id: "r".into(),
            path: PathBuf::from("r.csv"),
            samples: vec![ImuReading::default(); n],
            has_gyro: true,
            labels,
            wheel: vec![],
        }
    }

    #[test]
    fn majority_votes_and_ties() {
        let r = rec(
            Labels::PerSample(vec![Some(2), Some(1), Some(1), Some(2), None, Some(0)]),
            6,
        );
        assert_eq!(
            r.majority_label(0..4, 3),
            Some(1),
            "tie 2:2 goes to the lower index"
        );
        assert_eq!(r.majority_label(0..3, 3), Some(1));
        // Three of four labelled: more than half.
        assert_eq!(r.majority_label(2..6, 3), Some(0));
        assert_eq!(r.majority_label(4..6, 3), None, "only half labelled");
        assert_eq!(r.majority_label(4..9, 3), None, "out of range");
        assert_eq!(rec(Labels::Constant(4), 3).majority_label(0..3, 5), Some(4));
        assert_eq!(rec(Labels::None, 3).majority_label(0..3, 5), None);
        // Indices: the window without sample 2 (a rejected one).
        assert_eq!(r.majority_label_of(&[0, 1, 3], 3), Some(2), "2:1");
        assert_eq!(r.majority_label_of(&[1, 4, 5], 3), Some(0), "tie 1:1");
        assert_eq!(r.majority_label_of(&[4, 5], 3), None, "only half labelled");
        assert_eq!(r.majority_label_of(&[0, 9], 3), None, "out of range");
    }
}
