//! One module per subcommand: a validated job type and its `run`.

pub mod features;
pub mod log;
pub mod train;
