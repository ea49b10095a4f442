//! The error type of the evaluation metrics.

use thiserror::Error;

/// Why an evaluation metric could not be computed.
///
/// Every metric checks its inputs before use and reports bad data here instead of
/// panicking (STYLE.md §7).
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum MetricsError {
    /// A labelling has no samples; every metric needs at least one.
    ///
    /// scikit-learn returns 1.0 for empty labellings; an empty evaluation set is
    /// a caller error here.
    #[error("labelling is empty: the metrics need at least one sample")]
    Empty,
    /// The truth and the prediction label different numbers of samples.
    #[error("truth has {truth} labels but prediction has {pred}")]
    LengthMismatch {
        /// Number of truth labels.
        truth: usize,
        /// Number of predicted labels.
        pred: usize,
    },
    /// More samples than the exact integer pair counts support.
    #[error("{n_samples} samples exceed the supported maximum of {max}")]
    TooManySamples {
        /// Number of samples given.
        n_samples: usize,
        /// Largest supported number of samples, [`MAX_SAMPLES`](super::MAX_SAMPLES).
        max: usize,
    },
    /// The purity threshold of the aggregation is not a finite number in [0, 1).
    #[error("purity threshold must be finite and in [0, 1), got {value}")]
    InvalidPurityThreshold {
        /// The rejected threshold.
        value: f64,
    },
    /// A parameter of the coherence measures is out of range.
    #[error("coherence parameter {field} = {value}: {reason}")]
    InvalidCoherenceParameter {
        /// The field of [`CoherenceParams`](super::CoherenceParams).
        field: &'static str,
        /// Its value.
        value: usize,
        /// What it must be.
        reason: &'static str,
    },
    /// A window time of the coherence measures is not finite or goes back.
    #[error(
        "window time {index} is {value} s, not finite or before the previous window's {previous} s"
    )]
    InvalidWindowTime {
        /// Index of the window.
        index: usize,
        /// Its time, s.
        value: f64,
        /// The previous window's time, s (its own for the first).
        previous: f64,
    },
    /// An input of the calibration measures is out of range: a bin count of
    /// 0, a posterior row with a non-finite or negative entry, or a label not
    /// below the number of classes.
    #[error("calibration input {what} at index {index} is {value}: {reason}")]
    InvalidCalibrationInput {
        /// Which input (`bins`, `posterior`, `label`, `n_classes`).
        what: &'static str,
        /// The row (0 for `bins` and `n_classes`).
        index: usize,
        /// The rejected value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_carry_the_numbers() {
        let e = MetricsError::LengthMismatch { truth: 10, pred: 9 };
        assert_eq!(e.to_string(), "truth has 10 labels but prediction has 9");
        let e = MetricsError::TooManySamples {
            n_samples: 5_000_000_000,
            max: 4_294_967_295,
        };
        assert_eq!(
            e.to_string(),
            "5000000000 samples exceed the supported maximum of 4294967295"
        );
        let e = MetricsError::InvalidPurityThreshold { value: 1.5 };
        assert_eq!(
            e.to_string(),
            "purity threshold must be finite and in [0, 1), got 1.5"
        );
        assert!(MetricsError::Empty.to_string().contains("empty"));
    }
}
