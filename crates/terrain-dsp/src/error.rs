//! The one error type of `terrain-dsp`.

use terrain_math::CheckError;
use thiserror::Error;

/// Everything that can go wrong when configuring or running a DSP stage.
///
/// Construction errors name the parameter and the value; processing errors
/// name the buffer and both lengths. No DSP stage panics on data.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DspError {
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{field}` = {value}: {reason}")]
    InvalidParam {
        /// The parameter's name as in its `XxxParams` struct or on the command line.
        field: &'static str,
        /// The offending value, printed.
        value: String,
        /// What the valid range is.
        reason: &'static str,
    },
    /// A buffer handed to a stage has the wrong length.
    #[error("{what} has {got} values, expected {expected}")]
    Length {
        /// Which buffer (`"window"`, `"output"`, `"row"` …).
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length the stage was planned for.
        expected: usize,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what} holds a non-finite value {value} at index {index}")]
    NonFinite {
        /// Which buffer.
        what: &'static str,
        /// Index of the first non-finite value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A fit was asked for with too few rows.
    #[error("{what} needs at least {needed} rows, got {got}")]
    TooFewRows {
        /// Which fit (`"z-score"`, `"PCA"`).
        what: &'static str,
        /// Rows given.
        got: usize,
        /// Rows needed.
        needed: usize,
    },
    /// A name (channel or feature kind) could not be parsed.
    #[error("unknown {what} `{value}`; expected one of {expected}")]
    UnknownName {
        /// What kind of name (`"channel"`, `"feature kind"`).
        what: &'static str,
        /// The text given.
        value: String,
        /// The accepted spellings.
        expected: &'static str,
    },
    /// A feature configuration file could not be read, parsed or validated.
    #[error("feature file {path}: {reason}")]
    FeatureFile {
        /// The file.
        path: String,
        /// What is wrong (the TOML error with line and column, or the invalid field and value).
        reason: String,
    },
    /// The FFT library refused the buffers (cannot happen with planned sizes; kept
    /// so that no path panics).
    #[error("FFT failed: {0}")]
    Fft(String),
}

// Conversions are functions, not `From` impls: a second `From` source for
// this enum would leave `?` in closures without an inferable error type.

/// A shared check's error (terrain-math) as a [`DspError`], with the variant
/// and message of this enum.
pub(crate) fn from_check(e: CheckError) -> DspError {
    match e {
        CheckError::InvalidParam {
            field,
            value,
            reason,
        } => DspError::InvalidParam {
            field,
            value,
            reason,
        },
        CheckError::Length {
            what,
            got,
            expected,
        } => DspError::Length {
            what,
            got,
            expected,
        },
        CheckError::NonFinite {
            what, index, value, ..
        } => DspError::NonFinite { what, index, value },
        CheckError::TooFewRows { what, got, needed } => DspError::TooFewRows { what, got, needed },
        other => DspError::InvalidParam {
            field: "input",
            value: other.to_string(),
            reason: "failed a check",
        },
    }
}

/// A [`DspError::InvalidParam`]: `field` = `value` breaks `reason`.
pub(crate) fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> DspError {
    from_check(terrain_math::check::invalid(field, value, reason))
}

/// Checks that buffer `what` has length `expected`.
pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), DspError> {
    terrain_math::check::check_len(what, got, expected).map_err(from_check)
}
