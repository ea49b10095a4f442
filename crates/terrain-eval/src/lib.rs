//! Data sets, path generation and evaluation metrics for terrain discrimination.
//!
//! - [`dataset`]: IMU recordings from the BorealTC folder layout (`runs.csv` +
//!   `<CLASS>/imu_XX.csv`) and from generic CSV files, cut into windows whose
//!   features come from `terrain-dsp`. Every window keeps the id of the run it
//!   came from, so that splits can hold out whole runs (ALGORITHMS.md A5).
//! - [`paths`]: the dissertation's evaluation paths (§2.2, ALGORITHMS.md §1.2):
//!   natural paths of held-out runs, artificial constant-distance paths made of
//!   patches of δ consecutive windows, and "var" paths; all seeded.
//! - [`metrics`]: average per-class TPR, Hungarian-matched TPR, RI, ARI, NMI and
//!   AMI with geometric (sqrt) normalisation, purity-0.95 aggregation and Split
//!   (ALGORITHMS.md §10).
//! - [`limits`]: the bounds of the CSV readers (line length, header width,
//!   how much of a bad value an error quotes).
//! - [`output_file`]: output files that refuse to replace an existing file
//!   unless asked, refuse to be an input, and appear only when complete.
//!
//! Class indices are `u32` indices into a class-name list that is sorted
//! alphabetically (BorealTC: ASPHALT, FLOORING, ICE, SANDY_LOAM, SNOW).

pub mod dataset;
pub mod input_file;
pub mod limits;
pub mod metrics;
pub mod output_file;
pub mod paths;
