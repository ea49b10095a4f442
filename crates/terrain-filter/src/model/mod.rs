//! The classifier registry and the model file.

mod class_names;
mod file;
mod registry;

pub use class_names::{
    ClassNameError, MAX_CLASS_NAME_BYTES, MAX_CLASS_NAMES_BYTES, check_class_names,
};
pub use file::{
    CalibrationSummary, CvSummary, InputFile, MAX_MODEL_BYTES, MODEL_FORMAT, MODEL_VERSION, Model,
    ModelError, Provenance,
};
pub use registry::{ClassifierKind, ClassifierModel, ClassifierParams, Grid, linspace_pow10};
