//! The error type of the feature-selection algorithms, and the input checks
//! they share.

use terrain_dsp::DspError;
use terrain_eval::metrics::MetricsError;
use terrain_math::{CheckError, MathError};
use thiserror::Error;

use crate::ClusterError;

/// Everything that can go wrong in feature selection, MI estimation and the
/// feature transforms.
///
/// Parameter errors name the field of the `XxxParams` struct; data errors carry
/// the numbers that make them reproducible. Nothing in
/// [`feature_selection`](super) panics on data.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SelectionError {
    /// A parameter is outside its valid range, a buffer has the wrong
    /// length, a matrix holds NaN or ±∞, or there are too few rows (windows)
    /// for the estimator (after dropping unusable ones, where that applies).
    #[error(transparent)]
    Check(#[from] CheckError),
    /// A column index is outside the feature matrix or the feature configuration.
    #[error("column {column} is out of range: the {what} has {columns} columns")]
    ColumnOutOfRange {
        /// What the column indexes (`"feature matrix"`, `"feature configuration"`).
        what: &'static str,
        /// The offending index.
        column: usize,
        /// The number of columns.
        columns: usize,
    },
    /// A transform needs an input that was not given (e.g. LD needs the raw
    /// windows).
    #[error("the {transform} transform needs {what}, which was not given")]
    MissingInput {
        /// The transform.
        transform: &'static str,
        /// The missing input.
        what: &'static str,
    },
    /// A channel needs sensor columns that a recording does not have (a
    /// gyroscope channel of an accelerometer-only file).
    #[error("{}: channel {channel} needs angular rates, which the recording does not have", path.display())]
    MissingChannel {
        /// The recording's file.
        path: std::path::PathBuf,
        /// The channel's name.
        channel: &'static str,
    },
    /// Every candidate subset of a wrapper step failed to cluster.
    #[error(
        "all {candidates} candidate subsets of size {size} failed to cluster; first error: {first}"
    )]
    AllCandidatesFailed {
        /// Number of candidates tried.
        candidates: usize,
        /// The subset size of the step.
        size: usize,
        /// The first candidate's error.
        first: Box<SelectionError>,
    },
    /// A clustering step (z-score, init, GMM-EM, MRF-EM) failed.
    #[error("clustering: {0}")]
    Cluster(#[from] ClusterError),
    /// A `terrain-dsp` stage (z-score, PCA, LB, LE, LD) refused its input.
    #[error("terrain-dsp: {0}")]
    Dsp(#[from] DspError),
    /// An agreement metric (ARI, AMI) refused its input.
    #[error("metrics: {0}")]
    Metrics(#[from] MetricsError),
}

impl From<MathError> for SelectionError {
    /// As when k-means lived in terrain-cluster: a clustering error.
    fn from(e: MathError) -> Self {
        SelectionError::Cluster(e.into())
    }
}

/// A [`CheckError::InvalidParam`] as a [`SelectionError`].
pub(crate) fn invalid(
    field: &'static str,
    value: impl ToString,
    reason: &'static str,
) -> SelectionError {
    terrain_math::check::invalid(field, value, reason).into()
}

/// Checks a row-major `n × d` matrix (d ≥ 1, length a multiple of d, finite
/// values) and returns n.
pub(crate) fn check_matrix(
    what: &'static str,
    x: &[f64],
    d: usize,
) -> Result<usize, SelectionError> {
    Ok(terrain_math::check::check_matrix(what, x, d)?)
}

/// Checks the feature matrix and that the `target` number of columns is at
/// most d (`reason` says what the search does with them); returns n.
pub(crate) fn check_target(
    x: &[f64],
    d: usize,
    target: usize,
    reason: &'static str,
) -> Result<usize, SelectionError> {
    let n = check_matrix("feature matrix", x, d)?;
    if target > d {
        return Err(invalid("target", target, reason));
    }
    Ok(n)
}

/// Checks that `got` equals `expected`.
pub(crate) fn check_len(
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), SelectionError> {
    Ok(terrain_math::check::check_len(what, got, expected)?)
}

/// The columns `cols` of the row-major `n × d` matrix `x`, as a new
/// row-major `n × cols.len()` matrix. The caller has checked the indices.
pub(crate) fn gather_columns(x: &[f64], d: usize, cols: &[usize]) -> Vec<f64> {
    let mut out = Vec::with_capacity(x.len() / d * cols.len());
    for row in x.chunks_exact(d) {
        out.extend(cols.iter().map(|&c| row[c]));
    }
    out
}

/// Column `c` of the row-major `n × d` matrix `x`.
pub(crate) fn column(x: &[f64], d: usize, c: usize) -> Vec<f64> {
    x.iter().skip(c).step_by(d).copied().collect()
}

/// Checks that every index of `cols` is below `d` and that none repeats.
pub(crate) fn check_columns(
    what: &'static str,
    cols: &[usize],
    d: usize,
) -> Result<(), SelectionError> {
    let mut seen = vec![false; d];
    for &c in cols {
        if c >= d {
            return Err(SelectionError::ColumnOutOfRange {
                what,
                column: c,
                columns: d,
            });
        }
        if seen[c] {
            return Err(invalid("columns", c, "a column is listed twice"));
        }
        seen[c] = true;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_carry_the_numbers() {
        let e = SelectionError::from(CheckError::TooFewRows {
            what: "KSG",
            got: 3,
            needed: 4,
        });
        assert_eq!(e.to_string(), "KSG needs at least 4 rows, got 3");
        let e = SelectionError::ColumnOutOfRange {
            what: "feature matrix",
            column: 70,
            columns: 64,
        };
        assert!(e.to_string().contains("70") && e.to_string().contains("64"));
    }

    #[test]
    fn helpers() {
        assert_eq!(check_matrix("x", &[1.0, 2.0, 3.0, 4.0], 2).unwrap(), 2);
        assert!(check_matrix("x", &[1.0, 2.0, 3.0], 2).is_err());
        assert!(matches!(
            check_matrix("x", &[1.0, f64::NAN], 1),
            Err(SelectionError::Check(CheckError::NonFinite {
                index: 1,
                width: 1,
                ..
            }))
        ));
        assert!(check_matrix("x", &[1.0], 0).is_err());
        let x = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        assert_eq!(gather_columns(&x, 3, &[2, 0]), vec![3.0, 1.0, 6.0, 4.0]);
        assert_eq!(column(&x, 3, 1), vec![2.0, 5.0]);
        assert!(check_columns("x", &[0, 2], 3).is_ok());
        assert!(check_columns("x", &[0, 3], 3).is_err());
        assert!(check_columns("x", &[1, 1], 3).is_err());
        assert!(check_len("x", 2, 3).is_err());
    }
}
