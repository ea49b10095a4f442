//! Errors of the classifiers.

use terrain_math::{CheckError, MathError};
use thiserror::Error;

/// Everything that can go wrong fitting or applying a classifier.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ClassifierError {
    /// A hyper-parameter is outside its valid range.
    #[error("invalid parameter `{field}` = {value}: {reason}")]
    InvalidParam {
        /// The field's name in its `XxxParams`.
        field: &'static str,
        /// The value, printed.
        value: String,
        /// The valid range.
        reason: &'static str,
    },
    /// A buffer or matrix has the wrong size.
    #[error("{what} has {got} values, expected {expected}")]
    Length {
        /// Which buffer.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// A value that must be finite is not.
    #[error("{what} holds a non-finite value {value} at index {index}")]
    NonFinite {
        /// Which buffer.
        what: &'static str,
        /// Index of the first bad value.
        index: usize,
        /// The value.
        value: f64,
    },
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

// Conversions are functions, not `From` impls: a second `From` source for
// this enum would leave `?` in closures of this crate without an inferable
// error type.

/// A shared check's error as a [`ClassifierError`], with the variant (and
/// message) of this enum.
pub(crate) fn from_check(e: CheckError) -> ClassifierError {
    {
        match e {
            CheckError::InvalidParam {
                field,
                value,
                reason,
            } => ClassifierError::InvalidParam {
                field,
                value,
                reason,
            },
            CheckError::Length {
                what,
                got,
                expected,
            } => ClassifierError::Length {
                what,
                got,
                expected,
            },
            CheckError::NonFinite {
                what, index, value, ..
            } => ClassifierError::NonFinite { what, index, value },
            // Per-class row counts are `TooFewRows`; a row count of a whole
            // buffer has no variant of its own here.
            other => ClassifierError::Numerical {
                what: "input check",
                detail: other.to_string(),
            },
        }
    }
}

/// A terrain-math error as a [`ClassifierError`].
pub(crate) fn from_math(e: MathError) -> ClassifierError {
    {
        match e {
            MathError::Check(c) => from_check(c),
            MathError::Numerical { what, detail } => ClassifierError::Numerical { what, detail },
            other => ClassifierError::Numerical {
                what: "terrain-math",
                detail: other.to_string(),
            },
        }
    }
}

/// A [`ClassifierError::InvalidParam`]: `field` = `value` breaks `reason`.
pub(crate) fn invalid(
    field: &'static str,
    value: impl ToString,
    reason: &'static str,
) -> ClassifierError {
    from_check(terrain_math::check::invalid(field, value, reason))
}

/// Checks that buffer `what` has length `expected`.
pub(crate) fn check_len(
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), ClassifierError> {
    terrain_math::check::check_len(what, got, expected).map_err(from_check)
}

/// Checks that every value of `v` is finite (the first bad one named by its
/// index).
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), ClassifierError> {
    terrain_math::check::check_finite(what, v, 1).map_err(from_check)
}
