//! Errors of the classifiers.

use terrain_math::{CheckError, MathError};
use thiserror::Error;

/// Everything that can go wrong fitting or applying a classifier.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ClassifierError {
    /// A hyper-parameter is outside its valid range, a buffer or matrix has
    /// the wrong size, or a value that must be finite is not.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// A label is not below the number of classes.
    #[error("label {label} at row {row} is not below the number of classes {n_classes}")]
    BadLabel {
        /// The row.
        row: usize,
        /// The label.
        label: u32,
        /// Number of classes.
        n_classes: usize,
    },
    /// A class has fewer training rows than the method needs.
    #[error("class {class} has {got} training rows, at least {needed} are needed")]
    TooFewRows {
        /// The class index.
        class: usize,
        /// Rows of that class.
        got: usize,
        /// Rows needed.
        needed: usize,
    },
    /// A numerical step failed (singular matrix, no convergence …).
    #[error("{what} failed: {detail}")]
    Numerical {
        /// Which step.
        what: &'static str,
        /// Numbers that say why.
        detail: String,
    },
}

impl From<MathError> for ClassifierError {
    /// Checks stay checks; a failed numerical step keeps its words; the rest
    /// (too few rows for k, degenerate rows) is a numerical failure here.
    fn from(e: MathError) -> Self {
        match e {
            MathError::Check(c) => ClassifierError::Check(c),
            MathError::Numerical { what, detail } => ClassifierError::Numerical { what, detail },
            other => ClassifierError::Numerical {
                what: "terrain-math",
                detail: other.to_string(),
            },
        }
    }
}

/// A [`CheckError::InvalidParam`] as a [`ClassifierError`]: `field` =
/// `value` breaks `reason`.
pub(crate) fn invalid(
    field: &'static str,
    value: impl ToString,
    reason: &'static str,
) -> ClassifierError {
    terrain_math::check::invalid(field, value, reason).into()
}

/// The shared length and finiteness checks; `?` turns their [`CheckError`]
/// into a [`ClassifierError`].
pub(crate) use terrain_math::check::{check_at_most, check_finite, check_len};
