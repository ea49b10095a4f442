//! The error type of the feature-selection algorithms, and the input checks
//! they share.

use terrain_dsp::DspError;
use terrain_eval::metrics::MetricsError;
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
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{field}` = {value}: {reason}")]
    InvalidParam {
        /// The field's name in its `XxxParams` struct.
        field: &'static str,
        /// The offending value, printed.
        value: String,
        /// What the valid range is.
        reason: &'static str,
    },
    /// A buffer has the wrong length.
    #[error("{what} has {got} values, expected {expected}")]
    Length {
        /// Which buffer.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// A matrix holds NaN or ±∞.
    #[error("{what} holds a non-finite value {value} at row {row}, column {col}")]
    NonFinite {
        /// Which matrix.
        what: &'static str,
        /// Row of the first non-finite value.
        row: usize,
        /// Column of the first non-finite value.
        col: usize,
        /// The value.
        value: f64,
    },
    /// Too few rows (windows) for the estimator.
    #[error("{what} needs at least {needed} rows, got {got}")]
    TooFewRows {
        /// Which estimator or step.
        what: &'static str,
        /// Rows given (after dropping unusable ones, where that applies).
        got: usize,
        /// Rows needed.
        needed: usize,
    },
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

pub(crate) fn invalid(
    field: &'static str,
    value: impl ToString,
    reason: &'static str,
) -> SelectionError {
    SelectionError::InvalidParam {
        field,
        value: value.to_string(),
        reason,
    }
}

/// Checks a row-major `n × d` matrix (d ≥ 1, length a multiple of d, finite
/// values) and returns n.
pub(crate) fn check_matrix(
    what: &'static str,
    x: &[f64],
    d: usize,
) -> Result<usize, SelectionError> {
    if d == 0 {
        return Err(invalid("d", 0, "the feature dimension must be at least 1"));
    }
    if !x.len().is_multiple_of(d) {
        return Err(SelectionError::Length {
            what,
            got: x.len(),
            expected: (x.len() / d + 1) * d,
        });
    }
    if let Some((i, v)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(SelectionError::NonFinite {
            what,
            row: i / d,
            col: i % d,
            value: *v,
        });
    }
    Ok(x.len() / d)
}

/// Checks that `got` equals `expected`.
pub(crate) fn check_len(
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), SelectionError> {
    if got == expected {
        Ok(())
    } else {
        Err(SelectionError::Length {
            what,
            got,
            expected,
        })
    }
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
        let e = SelectionError::TooFewRows {
            what: "KSG",
            got: 3,
            needed: 4,
        };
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
            Err(SelectionError::NonFinite { row: 1, col: 0, .. })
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
