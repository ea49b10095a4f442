//! The error type of `terrain-math`.

use thiserror::Error;

use crate::check::CheckError;

/// Everything that can go wrong in k-means or the nearest-neighbour search.
///
/// Parameter and input errors are a [`CheckError`]; the rest carry the
/// numbers that make them reproducible. Nothing here panics on data.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum MathError {
    /// A parameter or an input failed a check.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// Fewer rows than the algorithm needs for this k.
    #[error("{got} rows are too few for {what} with k = {k}: at least {needed} are needed")]
    TooFewRows {
        /// Which algorithm or step.
        what: &'static str,
        /// Rows given.
        got: usize,
        /// Rows needed.
        needed: usize,
        /// The number of clusters (or neighbours) asked for.
        k: usize,
    },
    /// Fewer distinct rows than clusters.
    #[error("degenerate features: {what} has {got} distinct values, at least {needed} are needed")]
    Degenerate {
        /// What was degenerate (`"feature rows"`).
        what: &'static str,
        /// How many distinct values there were.
        got: usize,
        /// How many are needed.
        needed: usize,
    },
    /// A numerical step gave a non-finite result.
    #[error("{what} failed: {detail}")]
    Numerical {
        /// Which step.
        what: &'static str,
        /// Numbers that say why.
        detail: String,
    },
}
