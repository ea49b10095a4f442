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
    /// A parameter is outside its valid range, a buffer handed to a stage has
    /// the wrong length, a value that must be finite is NaN or ±∞, or a fit
    /// (z-score, PCA) was asked for with too few rows.
    #[error(transparent)]
    Check(#[from] CheckError),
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

/// A [`CheckError::InvalidParam`] as a [`DspError`]: `field` = `value`
/// breaks `reason`.
pub(crate) fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> DspError {
    terrain_math::check::invalid(field, value, reason).into()
}

/// Checks that buffer `what` has length `expected`.
pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), DspError> {
    Ok(terrain_math::check::check_len(what, got, expected)?)
}
