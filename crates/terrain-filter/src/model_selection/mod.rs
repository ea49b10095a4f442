//! Honest model selection: grouped k-fold cross-validation (groups are runs,
//! or contiguous blocks of one long recording), grid search scored by the
//! average per-class TPR (ALGORITHMS.md A5, A12), the check of whether that
//! CV can see drive-to-drive shift, and the grid-edge report.

mod drive_shift;
mod grid_edges;
mod grid_search;
mod grouped_folds;

pub use drive_shift::{DriveShiftCheck, DriveShiftWarning, MIN_RUNS_PER_CLASS, runs_per_class};
pub use grid_edges::{GridEdge, grid_edges};
pub use grid_search::{CvResult, GridSearchResult, cross_validate, grid_search};
pub use grouped_folds::{Fold, contiguous_block_groups, grouped_k_fold};
