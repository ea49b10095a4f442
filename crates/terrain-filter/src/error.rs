//! Errors of the classifiers.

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

pub(crate) fn invalid(
    field: &'static str,
    value: impl ToString,
    reason: &'static str,
) -> ClassifierError {
    ClassifierError::InvalidParam {
        field,
        value: value.to_string(),
        reason,
    }
}

pub(crate) fn check_len(
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), ClassifierError> {
    if got == expected {
        Ok(())
    } else {
        Err(ClassifierError::Length {
            what,
            got,
            expected,
        })
    }
}
