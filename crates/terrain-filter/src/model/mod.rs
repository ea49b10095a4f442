//! The classifier registry and the model file.

mod file;
mod registry;

pub use file::{
    CvSummary, InputFile, MAX_MODEL_BYTES, MODEL_FORMAT, MODEL_VERSION, Model, ModelError,
    Provenance,
};
pub use registry::{ClassifierKind, ClassifierModel, ClassifierParams, Grid, linspace_pow10};
