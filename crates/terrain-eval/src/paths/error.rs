//! The error type of path generation and of the mixed-run timeline reader.

use std::path::PathBuf;

/// Everything that can go wrong while building evaluation paths, validating their
/// parameters or reading a label timeline.
///
/// Messages carry the offending numbers (and, for files, the file, line, column and
/// value), so that a report can be acted on without a debugger.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PathError {
    /// `labels` and `runs` describe different numbers of windows.
    #[error("labels has {labels} entries but runs has {runs}: both need one entry per window")]
    LengthMismatch {
        /// Length of the label slice.
        labels: usize,
        /// Length of the run-id slice.
        runs: usize,
    },
    /// The pool holds no window, so no path can be built from it.
    #[error("the window pool is empty")]
    EmptyPool,
    /// A pool entry does not name a window of the data set.
    #[error(
        "pool entry {position} is window {index}, but the data set has only {n_windows} windows"
    )]
    IndexOutOfRange {
        /// Position of the entry in the pool.
        position: usize,
        /// The window index found there.
        index: usize,
        /// Number of windows in the data set.
        n_windows: usize,
    },
    /// The pool is not strictly ascending (it is unsorted or repeats a window).
    #[error(
        "pool entry {position} is window {index}, which does not come after window {previous}: \
         the pool must be strictly ascending"
    )]
    PoolNotAscending {
        /// Position of the entry in the pool.
        position: usize,
        /// The window index at `position - 1`.
        previous: usize,
        /// The window index at `position`.
        index: usize,
    },
    /// A parameter is out of its valid range.
    #[error("invalid path parameter `{field}` = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's field name, e.g. `patch_len`.
        field: &'static str,
        /// The rejected value, formatted.
        value: String,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A class of the pool has windows but cannot supply a single patch: none of its
    /// stretches of consecutive windows (within one run) is as long as a patch.
    #[error(
        "class {class} has {windows} windows in the pool, but its longest stretch of consecutive \
         windows within one run has {longest}, fewer than the patch length {patch_len}"
    )]
    NoCompleteBlock {
        /// The class index.
        class: u32,
        /// The patch length δ (windows) that could not be met.
        patch_len: usize,
        /// Number of windows of this class in the pool.
        windows: usize,
        /// Length of its longest stretch of consecutive windows.
        longest: usize,
    },
    /// The construction needs more classes than the pool has.
    #[error("this path construction needs at least {needed} classes in the pool, found {classes}")]
    TooFewClasses {
        /// Number of distinct classes in the pool.
        classes: usize,
        /// Minimum number required.
        needed: usize,
    },
    /// A file could not be opened or read.
    #[error("cannot read {}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A CSV file is malformed (e.g. a row with the wrong number of fields).
    #[error("{}, line {line}: malformed CSV: {message}", file.display())]
    Csv {
        /// The file.
        file: PathBuf,
        /// 1-based line number (the header is line 1), 0 if unknown.
        line: u64,
        /// The CSV reader's description.
        message: String,
    },
    /// A required column is absent from a CSV header.
    #[error("{}: the header has no column `{column}`", file.display())]
    MissingColumn {
        /// The file.
        file: PathBuf,
        /// The missing column's name.
        column: &'static str,
    },
    /// A numeric field is not a finite number.
    #[error(
        "{}, line {line}, column `{column}`: {} is not a finite number",
        file.display(),
        crate::limits::Excerpt::quoted(value)
    )]
    NotANumber {
        /// The file.
        file: PathBuf,
        /// 1-based line number (the header is line 1).
        line: u64,
        /// The column's name.
        column: &'static str,
        /// The field as written.
        value: String,
    },
    /// Sample times do not strictly increase.
    #[error(
        "{}, line {line}, column `time`: {time} s does not come after the previous sample's {previous} s",
        file.display()
    )]
    TimeNotIncreasing {
        /// The file.
        file: PathBuf,
        /// 1-based line number (the header is line 1).
        line: u64,
        /// Time of the previous sample (s).
        previous: f64,
        /// Time of this sample (s).
        time: f64,
    },
}

impl PathError {
    /// Shorthand for [`PathError::InvalidParameter`].
    pub(crate) fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> Self {
        Self::InvalidParameter {
            field,
            value: value.to_string(),
            reason,
        }
    }
}
