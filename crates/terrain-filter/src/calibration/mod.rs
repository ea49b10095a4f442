//! Posterior calibration (issue #13 item 3): a map from a classifier's
//! posterior to one whose confidence matches its accuracy, fitted on
//! grouped out-of-fold posteriors of the training runs, stored in the model
//! file and applied by [`FilterStage::step`](crate::FilterStage::step)
//! before the Bayes filter, so that live, replayed and evaluated estimates
//! are calibrated alike.
//!
//! - [`TemperatureScaling`] (`temperature_scaling.rs`): one temperature T on
//!   the floored log-posteriors, fitted by golden-section search on ln T
//!   for each floor of a short grid.
//!
//! How well-calibrated posteriors are is measured by
//! [`terrain_eval::metrics::ReliabilityDiagram`] (the expected calibration
//! error).

mod temperature_scaling;

use thiserror::Error;

pub use temperature_scaling::{
    DEFAULT_FLOORS, DEFAULT_LOG_TEMPERATURE_TOLERANCE, DEFAULT_MAX_TEMPERATURE,
    DEFAULT_MIN_TEMPERATURE, TemperatureFit, TemperatureFitParams, TemperatureScaling,
};

/// Errors of calibration.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// A parameter is out of range.
    #[error("calibration parameter {field} = {value}: {reason}")]
    InvalidParameter {
        /// The field.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        reason: &'static str,
    },
    /// The posterior matrix does not have the expected shape.
    #[error("posterior matrix of {len} values is not {rows} rows × {n_classes} classes")]
    Shape {
        /// Its length.
        len: usize,
        /// Classes.
        n_classes: usize,
        /// Rows expected (labels), or the rows it would have.
        rows: usize,
    },
    /// A row cannot be fitted on.
    #[error("posterior row {row}: {detail}")]
    BadRow {
        /// The row.
        row: usize,
        /// What is wrong, with the value.
        detail: String,
    },
}

impl CalibrationError {
    pub(crate) fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> Self {
        CalibrationError::InvalidParameter {
            field,
            value: value.to_string(),
            reason,
        }
    }
}
