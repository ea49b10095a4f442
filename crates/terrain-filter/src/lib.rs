//! Terrain posteriors over time: classifiers that output class posteriors
//! (ALGORITHMS.md §2), their grouped model selection, the posterior Bayes
//! filter with MSPRT and its §3.4 selection, training, the model file, and the
//! [`Engine`] that runs a model on IMU samples (sample checks → framer →
//! features → normaliser → posterior → [`FilterStage`] → estimate), used live,
//! by `--replay`, and through its [`FilterStage`] by training's filter
//! selection and the filter experiment.
//!
//! Class indices are `usize`/`u32` indices into the model's class-name list.
//! Every probability goes through [`terrain_dsp::log_space`].

#![deny(missing_docs)]

pub mod bayes_filter;
pub mod calibration;
pub mod classifier;
pub mod classifiers;
pub mod engine;
pub mod error;
pub mod filter_stage;
pub mod model;
pub mod model_selection;
pub mod training;

pub use classifier::{Fit, PosteriorClassifier, TrainingSet, check_input};
pub use engine::{Engine, EngineCounters, EngineError, EngineParams, EngineStep, Estimate};
pub use error::ClassifierError;
pub use filter_stage::FilterStage;
pub use terrain_math::CheckError;
