//! One module per subcommand: a validated job type and its `run`.

pub mod eval;
pub mod eval_classifiers;
pub mod eval_filter;
pub mod features;
pub mod train;
