//! The error type of the posterior Bayes filter, its parameters, the threshold
//! split and the threshold and scheme selection.

use terrain_eval::metrics::MetricsError;
use terrain_eval::paths::PathError;
use thiserror::Error;

/// Everything that can go wrong building or running the Bayes filter, or
/// selecting its scheme and MSPRT threshold.
///
/// Messages carry the offending numbers, so that a report can be acted on without
/// a debugger (STYLE.md §6). Bad data never panics and never leaves a NaN in the
/// filter state (STYLE.md §7).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum FilterError {
    /// A parameter is outside its valid range.
    #[error("invalid Bayes filter parameter `{field}` = {value}: {reason}")]
    InvalidParameter {
        /// The field's name in its `XxxParams`, e.g. `threshold`.
        field: &'static str,
        /// The rejected value, formatted.
        value: String,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A classifier posterior has the wrong number of entries.
    #[error("posterior has {got} entries, expected one per class ({expected})")]
    PosteriorLength {
        /// Its length.
        got: usize,
        /// The number of classes k.
        expected: usize,
    },
    /// A classifier posterior holds NaN or ±∞.
    #[error("posterior entry {index} is {value}, not a finite probability")]
    NonFinitePosterior {
        /// Class index of the entry.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A classifier posterior holds a negative entry.
    #[error("posterior entry {index} is {value}, a probability must be ≥ 0")]
    NegativePosterior {
        /// Class index of the entry.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A classifier posterior does not sum to 1.
    #[error("posterior sums to {sum}, which is not within {tolerance} of 1")]
    NotNormalised {
        /// The sum of its entries.
        sum: f64,
        /// The accepted deviation from 1 (`sum_tolerance`).
        tolerance: f64,
    },
    /// The filter update produced no valid distribution (cannot happen for valid
    /// input with the Laplace-smoothed transition matrices; reported instead of
    /// storing a NaN state). The filter has been reset.
    #[error("the filtered posterior sums to {sum}; the filter was reset")]
    Degenerate {
        /// The sum of the unnormalised filtered posterior.
        sum: f64,
    },
    /// An input of a batch function is bad at one window.
    #[error("window {window}: {source}")]
    AtWindow {
        /// Position of the window in the input.
        window: usize,
        /// What is wrong with it.
        #[source]
        source: Box<FilterError>,
    },
    /// A label is not below the number of classes.
    #[error("window {window} has label {label}, not below the number of classes {n_classes}")]
    LabelOutOfRange {
        /// Position of the window.
        window: usize,
        /// The label.
        label: u32,
        /// The number of classes k.
        n_classes: usize,
    },
    /// Two inputs that describe the same windows have different lengths.
    #[error("{what} has {got} entries, expected {expected}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// A batch input has no window.
    #[error("no windows were given")]
    Empty,
    /// A class cannot be split into a training and an estimation part.
    #[error(
        "class {class} has {windows} windows in a single run, at least {needed} are needed to \
         split it in time (training, {guard} guard windows, estimation)"
    )]
    TooFewWindows {
        /// The class.
        class: u32,
        /// Its number of windows.
        windows: usize,
        /// The minimum number of windows.
        needed: usize,
        /// The guard windows dropped at the cut.
        guard: usize,
    },
    /// No estimation path could be built for any patch length.
    #[error(
        "no estimation path could be built: some class has no run of consecutive windows as long \
         as any patch length in {patch_lens:?}"
    )]
    NoEstimationPath {
        /// The patch lengths tried, in windows.
        patch_lens: Vec<usize>,
    },
    /// Building an estimation path failed.
    #[error(transparent)]
    Path(#[from] PathError),
    /// Scoring an estimation path failed.
    #[error(transparent)]
    Metrics(#[from] MetricsError),
}

impl FilterError {
    /// Shorthand for [`FilterError::InvalidParameter`].
    pub(crate) fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> Self {
        Self::InvalidParameter {
            field,
            value: value.to_string(),
            reason,
        }
    }

    /// Wraps `self` as the error of input window `window`.
    pub(crate) fn at_window(self, window: usize) -> Self {
        Self::AtWindow {
            window,
            source: Box::new(self),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_carry_the_numbers() {
        let e = FilterError::invalid("threshold", 1.5, "must be in (0, 1)");
        assert_eq!(
            e.to_string(),
            "invalid Bayes filter parameter `threshold` = 1.5: must be in (0, 1)"
        );
        let e = FilterError::NotNormalised {
            sum: 0.9,
            tolerance: 1e-6,
        }
        .at_window(7);
        assert_eq!(
            e.to_string(),
            "window 7: posterior sums to 0.9, which is not within 0.000001 of 1"
        );
        let e = FilterError::PosteriorLength {
            got: 3,
            expected: 5,
        };
        assert!(e.to_string().contains("3 entries") && e.to_string().contains("(5)"));
        let e = FilterError::TooFewWindows {
            class: 2,
            windows: 2,
            needed: 3,
            guard: 1,
        };
        assert!(e.to_string().contains("class 2 has 2 windows"), "{e}");
    }
}
