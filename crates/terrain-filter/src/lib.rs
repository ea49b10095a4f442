//! Terrain posteriors over time: classifiers that output class posteriors
//! (ALGORITHMS.md §2), and (later) their grouped model selection, the posterior
//! Bayes filter with MSPRT, and the model file.
//!
//! Class indices are `usize`/`u32` indices into the model's class-name list.
//! Every probability goes through [`terrain_dsp::log_space`].

#![deny(missing_docs)]

pub mod bayes_filter;
pub mod classifier;
pub mod classifiers;
pub mod engine;
pub mod error;
pub mod model;
pub mod model_selection;
pub mod training;

pub use classifier::{Fit, PosteriorClassifier, TrainingSet, check_input};
pub use engine::{Engine, EngineCounters, EngineError, EngineParams, Estimate};
pub use error::ClassifierError;
