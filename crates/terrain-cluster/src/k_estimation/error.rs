//! The error type of the k-estimation methods, and the checks they share.

use terrain_dsp::DspError;
use terrain_eval::metrics::MetricsError;
use terrain_math::{CheckError, MathError};
use thiserror::Error;

use crate::ClusterError;
use crate::feature_selection::SelectionError;

/// Everything that can go wrong when estimating the number of clusters.
///
/// Parameter errors name the field of the `XxxParams` struct; data errors carry
/// the numbers. Nothing in [`k_estimation`](super) panics on data: a candidate
/// k whose model cannot be fitted is scored −∞ and counted, and only a method
/// with no usable candidate at all fails.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum KError {
    /// A parameter is outside its valid range, a buffer has the wrong
    /// length, a value that must be finite is NaN or ±∞, or there are too few
    /// rows for the method or test.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// The consensus methods need the spectra of the diversified
    /// representations (§9.5), which were not given.
    #[error(
        "{method} needs the DAS spectra of the windows (KInput::spectra) for its representations"
    )]
    MissingSpectra {
        /// The method's name.
        method: &'static str,
    },
    /// No candidate k could be fitted.
    #[error("{method}: all {candidates} candidates failed; first error: {first}")]
    AllCandidatesFailed {
        /// The method's name.
        method: &'static str,
        /// Number of candidates tried.
        candidates: usize,
        /// The first candidate's error.
        first: Box<KError>,
    },
    /// A clustering model (k-means, GMM-EM, the init) failed.
    #[error("clustering: {0}")]
    Cluster(#[from] ClusterError),
    /// A representation or pipeline of the consensus methods failed.
    #[error("feature selection: {0}")]
    Selection(#[from] SelectionError),
    /// A `terrain-dsp` stage refused its input.
    #[error("terrain-dsp: {0}")]
    Dsp(#[from] DspError),
    /// An agreement metric refused its input.
    #[error("metrics: {0}")]
    Metrics(#[from] MetricsError),
}

impl From<MathError> for KError {
    /// As when k-means lived in terrain-cluster: a clustering error.
    fn from(e: MathError) -> Self {
        KError::Cluster(e.into())
    }
}

/// A [`CheckError::InvalidParam`] as a [`KError`].
pub(crate) fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> KError {
    terrain_math::check::invalid(field, value, reason).into()
}

/// Checks a row-major `n × d` matrix (d ≥ 1, length a multiple of d, finite)
/// and returns n.
pub(crate) fn check_matrix(x: &[f64], d: usize) -> Result<usize, KError> {
    Ok(terrain_math::check::check_matrix("feature matrix", x, d)?)
}

/// Checks that buffer `what` has length `expected`.
pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), KError> {
    Ok(terrain_math::check::check_len(what, got, expected)?)
}

/// Checks 1 ≤ k_min ≤ k_max.
pub(crate) fn check_range(k_min: usize, k_max: usize) -> Result<(), KError> {
    if k_min == 0 {
        return Err(invalid("k_min", 0, "must be at least 1"));
    }
    if k_max < k_min || u32::try_from(k_max).is_err() {
        return Err(invalid(
            "k_max",
            k_max,
            "must be at least k_min and fit in u32",
        ));
    }
    Ok(())
}

/// The first maximum of `scores` (ties to the earlier entry, i.e. the smaller
/// k); `None` if no score is finite.
pub(crate) fn argmax_first(scores: &[(usize, f64)]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for &(k, s) in scores {
        if s.is_finite() && best.is_none_or(|(_, b)| s > b) {
            best = Some((k, s));
        }
    }
    best.map(|(k, _)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers() {
        assert_eq!(check_matrix(&[1.0, 2.0], 1).unwrap(), 2);
        assert!(check_matrix(&[1.0, 2.0, 3.0], 2).is_err());
        assert!(check_matrix(&[f64::INFINITY], 1).is_err());
        assert!(check_range(1, 10).is_ok());
        assert!(matches!(
            check_range(0, 3),
            Err(KError::Check(CheckError::InvalidParam {
                field: "k_min",
                ..
            }))
        ));
        assert!(matches!(
            check_range(4, 3),
            Err(KError::Check(CheckError::InvalidParam {
                field: "k_max",
                ..
            }))
        ));
        assert_eq!(argmax_first(&[(1, 2.0), (2, 5.0), (3, 5.0)]), Some(2));
        assert_eq!(argmax_first(&[(1, f64::NEG_INFINITY)]), None);
        let e = KError::from(CheckError::TooFewRows {
            what: "Anderson–Darling",
            got: 3,
            needed: 8,
        });
        assert_eq!(
            e.to_string(),
            "Anderson–Darling needs at least 8 rows, got 3"
        );
    }
}
