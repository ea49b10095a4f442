//! Honest model selection: grouped k-fold cross-validation (groups are runs,
//! or contiguous blocks of one long recording) and grid search scored by the
//! average per-class TPR (ALGORITHMS.md A5, A12).

mod grid_search;
mod grouped_folds;

pub use grid_search::{CvResult, GridSearchResult, cross_validate, grid_search};
pub use grouped_folds::{Fold, contiguous_block_groups, grouped_k_fold};
