//! The one error type of `terrain-cluster`.

use terrain_dsp::DspError;
use terrain_math::{CheckError, MathError};
use thiserror::Error;

/// Everything that can go wrong when configuring or running a clustering
/// algorithm.
///
/// Parameter errors name the field of the `XxxParams` struct; data errors carry
/// the numbers that make them reproducible (rows, k, iteration, component). No
/// algorithm of this crate panics on data: empty clusters are re-seeded
/// ([`KMeans`](crate::KMeans)), non-convergence is reported through a
/// `converged` flag, and what cannot be handled is one of these variants.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ClusterError {
    /// A parameter is outside its valid range, a buffer has the wrong length
    /// (the feature matrix is not `n × d`, the sequence lengths do not add up
    /// to n, a given model has the wrong shape), or the feature matrix (or a
    /// value derived from it) holds NaN or ±∞.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// Fewer windows (rows) than the algorithm needs for this k.
    #[error("{got} windows are too few for {what} with k = {k}: at least {needed} are needed")]
    TooFewWindows {
        /// Which algorithm or step.
        what: &'static str,
        /// Rows given.
        got: usize,
        /// Rows needed.
        needed: usize,
        /// The number of clusters asked for (or the neighbour count of a k-NN step).
        k: usize,
    },
    /// The data cannot support the model: fewer distinct rows than clusters, a
    /// zero-spread MCD subset, no cluster left that can be split.
    #[error("degenerate features: {what} has {got} distinct values, at least {needed} are needed")]
    DegenerateFeatures {
        /// What was degenerate (`"feature rows"`, `"MCD h-subset"` …).
        what: &'static str,
        /// How many distinct values (rows, weights, splittable clusters) there were.
        got: usize,
        /// How many are needed.
        needed: usize,
    },
    /// A covariance matrix is not positive definite even after the ridge.
    #[error(
        "covariance of component {component} is not positive definite at iteration {iteration} \
         (d = {dim}, ridge {ridge:e})"
    )]
    SingularCovariance {
        /// Component index (0-based).
        component: usize,
        /// EM iteration (0 = the initial model).
        iteration: usize,
        /// Feature dimension d.
        dim: usize,
        /// The ridge that was added.
        ridge: f64,
    },
    /// A mixture component lost (numerically) all of its responsibility mass,
    /// so that its mean is undefined.
    #[error("component {component} has total weight {weight:e} at iteration {iteration}")]
    EmptyComponent {
        /// Component index (0-based).
        component: usize,
        /// EM iteration at whose M-step the component was empty.
        iteration: usize,
        /// Its total weight Σ_i w_ij.
        weight: f64,
    },
    /// A numerical step of a shared building block failed (a k-NN rotation
    /// that is not finite).
    #[error("{what} failed: {detail}")]
    Numerical {
        /// Which step.
        what: &'static str,
        /// Numbers that say why.
        detail: String,
    },
    /// A `terrain-dsp` building block (PCA, Gaussian) refused its input.
    #[error("terrain-dsp: {0}")]
    Dsp(#[from] DspError),
}

impl From<MathError> for ClusterError {
    /// k-means and k-NN errors keep the variants they had when k-means lived
    /// in this crate.
    fn from(e: MathError) -> Self {
        match e {
            MathError::Check(c) => ClusterError::Check(c),
            MathError::TooFewRows {
                what,
                got,
                needed,
                k,
            } => ClusterError::TooFewWindows {
                what,
                got,
                needed,
                k,
            },
            MathError::Degenerate { what, got, needed } => {
                ClusterError::DegenerateFeatures { what, got, needed }
            }
            MathError::Numerical { what, detail } => ClusterError::Numerical { what, detail },
            other => ClusterError::Numerical {
                what: "terrain-math",
                detail: other.to_string(),
            },
        }
    }
}

/// A [`CheckError::InvalidParam`] as a [`ClusterError`].
pub(crate) fn invalid(
    field: &'static str,
    value: impl ToString,
    reason: &'static str,
) -> ClusterError {
    terrain_math::check::invalid(field, value, reason).into()
}

/// Checks a row-major `n × d` feature matrix: `d ≥ 1`, length a multiple of d,
/// every value finite. Returns n.
pub(crate) fn check_matrix(x: &[f64], d: usize) -> Result<usize, ClusterError> {
    Ok(terrain_math::check::check_matrix("feature matrix", x, d)?)
}

/// Checks that buffer `what` has length `expected`.
pub(crate) fn check_len(
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), ClusterError> {
    Ok(terrain_math::check::check_len(what, got, expected)?)
}

/// Checks sequence lengths against n: every length ≥ 1 and the sum equal to n.
pub(crate) fn check_sequences(sequence_lengths: &[usize], n: usize) -> Result<(), ClusterError> {
    if let Some(i) = sequence_lengths.iter().position(|&l| l == 0) {
        return Err(invalid(
            "sequence_lengths",
            format!("[{i}] = 0"),
            "every sequence must hold at least one window",
        ));
    }
    let total: usize = sequence_lengths.iter().sum();
    if total != n {
        return check_len("sequence lengths (sum)", total, n);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_carry_the_numbers() {
        let e = ClusterError::TooFewWindows {
            what: "k-means",
            got: 3,
            needed: 5,
            k: 5,
        };
        assert_eq!(
            e.to_string(),
            "3 windows are too few for k-means with k = 5: at least 5 are needed"
        );
        let e = ClusterError::SingularCovariance {
            component: 2,
            iteration: 7,
            dim: 6,
            ridge: 1e-6,
        };
        assert!(e.to_string().contains("component 2") && e.to_string().contains("iteration 7"));
    }

    #[test]
    fn matrix_checks() {
        assert!(matches!(
            check_matrix(&[1.0, 2.0, 3.0], 2),
            Err(ClusterError::Check(CheckError::Length { .. }))
        ));
        assert!(matches!(
            check_matrix(&[1.0], 0),
            Err(ClusterError::Check(CheckError::InvalidParam {
                field: "d",
                ..
            }))
        ));
        let e = check_matrix(&[1.0, 2.0, 3.0, f64::NAN], 2).unwrap_err();
        assert!(matches!(
            e,
            ClusterError::Check(CheckError::NonFinite {
                index: 3,
                width: 2,
                ..
            })
        ));
        assert!(e.to_string().contains("row 1, column 1"), "{e}");
        assert_eq!(check_matrix(&[1.0, 2.0, 3.0, 4.0], 2).unwrap(), 2);
        assert!(check_sequences(&[2, 3], 5).is_ok());
        assert!(check_sequences(&[2, 2], 5).is_err());
        assert!(check_sequences(&[0, 5], 5).is_err());
    }
}
