//! The model file (DESIGN.md "Formats"): versioned JSON holding the feature
//! configuration, the normaliser, the classifier kind, hyper-parameters and
//! fitted state, the filter scheme and MSPRT threshold, the class names, and
//! where it was trained from.
//!
//! Floats round-trip exactly (serde_json's `float_roundtrip`), so a model
//! saved and loaded predicts bit-identically. Loading checks the format and
//! version before anything else, then every part and their agreement, and the
//! error says exactly what is wrong.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use terrain_dsp::{FeatureConfig, ZScore};
use thiserror::Error;

use super::class_names::check_class_names;
use super::registry::{ClassifierModel, ClassifierParams};
use crate::bayes_filter::{BayesFilterParams, FilterChoice};
use crate::calibration::{TemperatureFit, TemperatureScaling};
use crate::classifier::PosteriorClassifier;
use crate::engine::{Engine, EngineError, EngineParams};
use crate::model_selection::{DriveShiftWarning, GridEdge};

/// The `format` field of every model file.
pub const MODEL_FORMAT: &str = "terraind-model";
/// The version this build writes and reads.
pub const MODEL_VERSION: u32 = 1;
/// Model files larger than this are refused before parsing (a kNN model of all
/// of BorealTC's DAS features is about 40 MB).
pub const MAX_MODEL_BYTES: u64 = 512 << 20;

/// What can be wrong with a model file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// Reading or writing the file failed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The file is larger than [`MAX_MODEL_BYTES`].
    #[error("{}: {bytes} bytes is more than the {max} a model file may have", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
        /// The limit.
        max: u64,
    },
    /// Not JSON, or a field has the wrong type.
    #[error("{}: {detail}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// serde_json's message, with line and column.
        detail: String,
    },
    /// `format` is not [`MODEL_FORMAT`].
    #[error("{}: field format is {found:?}, expected {MODEL_FORMAT:?}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What it says.
        found: String,
    },
    /// `version` is one this build does not know.
    #[error("{}: model version {found} is not supported (this build reads version {MODEL_VERSION})", path.display())]
    Version {
        /// The file.
        path: PathBuf,
        /// What it says.
        found: u64,
    },
    /// A part is invalid or the parts disagree.
    #[error("{}: {field}: {detail}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The field (`normaliser`, `classifier.state`, `class_names` …).
        field: &'static str,
        /// What is wrong, with numbers.
        detail: String,
    },
}

/// One input file a model was trained from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputFile {
    /// Its path as given.
    pub path: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Lowercase hex SHA-256 of its contents.
    pub sha256: String,
}

impl InputFile {
    /// Hashes a file.
    pub fn hash(path: &Path) -> Result<InputFile, ModelError> {
        let data = std::fs::read(path).map_err(|error| ModelError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Ok(InputFile {
            path: path.display().to_string(),
            bytes: data.len() as u64,
            sha256: hex(&Sha256::digest(&data)),
        })
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// How the hyper-parameters were chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CvSummary {
    /// Number of grouped folds.
    pub folds: usize,
    /// What the groups were (`"runs"` or `"blocks of N windows"`).
    pub groups: String,
    /// Grid name (`default`, `full`).
    pub grid: String,
    /// Grid points searched.
    pub points: usize,
    /// Cross-validated average per-class TPR of the chosen point.
    pub tpr: f64,
    /// Its per-class TPRs, in class order.
    pub per_class_tpr: Vec<f64>,
    /// Seed of the folds and the fits.
    pub seed: u64,
    /// Set when the CV could not see drive-to-drive shift (one recording, or
    /// a class with fewer than three runs), with how the hyper-parameters
    /// were chosen then. Absent in files written before it existed.
    #[serde(default)]
    pub drive_shift: Option<DriveShiftWarning>,
    /// Coordinates of the grid's best point that lie on an edge of the grid.
    /// Absent in files written before it existed.
    #[serde(default)]
    pub grid_edges: Vec<GridEdge>,
}

/// Where a model came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// `terraind <version>`.
    pub tool: String,
    /// Seconds since the Unix epoch when it was trained.
    pub created_unix_s: u64,
    /// The command line that trained it.
    pub command: String,
    /// The input files with their hashes.
    pub inputs: Vec<InputFile>,
    /// Training windows.
    pub windows: usize,
    /// Model selection, if a grid search was run.
    pub cv: Option<CvSummary>,
    /// Filter selection (§3.4), if it was run.
    pub filter_selection: Option<FilterChoice>,
    /// How [`Model::calibration`] was fitted, if it was. Absent in files
    /// written before it existed.
    #[serde(default)]
    pub calibration: Option<CalibrationSummary>,
}

/// How the calibration map was fitted: on the grouped out-of-fold
/// posteriors of the training windows (`terraind train`), with the
/// expected calibration error on those windows before and after
/// ([`terrain_eval::metrics::ReliabilityDiagram`], `ece_bins` equal-width
/// bins on the largest posterior entry). The after value is measured on the
/// windows T was fitted on, so it is optimistic; the held-out numbers are in
/// `docs/results/filter.md`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSummary {
    /// The fit (T, NLL before and after, windows).
    pub fit: TemperatureFit,
    /// Bins of the ECE.
    pub ece_bins: usize,
    /// ECE of the out-of-fold posteriors.
    pub ece_before: f64,
    /// ECE of the calibrated out-of-fold posteriors.
    pub ece_after: f64,
}

/// A trained terrain model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// Always [`MODEL_VERSION`] when written by this build.
    pub version: u32,
    /// Class names; class `i` is entry `i` of every posterior.
    pub class_names: Vec<String>,
    /// The window features.
    pub features: FeatureConfig,
    /// The z-score normaliser of those features.
    pub normaliser: ZScore,
    /// The classifier's hyper-parameters.
    pub hyper_parameters: ClassifierParams,
    /// The fitted classifier.
    pub classifier: ClassifierModel,
    /// The Bayes filter and MSPRT threshold.
    pub filter: BayesFilterParams,
    /// The calibration of the classifier's posteriors, applied before the
    /// filter. Absent in files written before it existed: the identity (T = 1).
    #[serde(default)]
    pub calibration: TemperatureScaling,
    /// Where it was trained from.
    pub provenance: Provenance,
}

impl Model {
    /// Checks every part and that they agree; `path` only labels the error.
    pub fn validate(&self, path: &Path) -> Result<(), ModelError> {
        let bad = |field: &'static str, detail: String| ModelError::Invalid {
            path: path.to_path_buf(),
            field,
            detail,
        };
        if self.format != MODEL_FORMAT {
            return Err(ModelError::Format {
                path: path.to_path_buf(),
                found: self.format.clone(),
            });
        }
        if self.version != MODEL_VERSION {
            return Err(ModelError::Version {
                path: path.to_path_buf(),
                found: u64::from(self.version),
            });
        }
        let k = self.class_names.len();
        if k < 2 {
            return Err(bad(
                "class_names",
                format!("{k} classes, at least 2 are needed"),
            ));
        }
        // Length and alphabet (the daemon publishes them), no name twice.
        check_class_names(&self.class_names).map_err(|e| bad("class_names", e.to_string()))?;
        self.features
            .validate()
            .map_err(|e| bad("features", e.to_string()))?;
        let d = self.features.dim();
        self.normaliser
            .validate()
            .map_err(|e| bad("normaliser", e.to_string()))?;
        if self.normaliser.dim() != d {
            return Err(bad(
                "normaliser",
                format!(
                    "{} columns, but the feature configuration has {d}",
                    self.normaliser.dim()
                ),
            ));
        }
        self.hyper_parameters
            .validate()
            .map_err(|e| bad("hyper_parameters", e.to_string()))?;
        if self.hyper_parameters.kind() != self.classifier.kind() {
            return Err(bad(
                "classifier",
                format!(
                    "kind {} but hyper_parameters are for {}",
                    self.classifier.kind(),
                    self.hyper_parameters.kind()
                ),
            ));
        }
        self.classifier
            .validate()
            .map_err(|e| bad("classifier.state", e.to_string()))?;
        if self.classifier.dim() != d {
            return Err(bad(
                "classifier.state",
                format!(
                    "dimension {}, but the feature configuration has {d}",
                    self.classifier.dim()
                ),
            ));
        }
        if self.classifier.n_classes() != k {
            return Err(bad(
                "classifier.state",
                format!(
                    "{} classes, but class_names has {k}",
                    self.classifier.n_classes()
                ),
            ));
        }
        self.filter
            .validate()
            .map_err(|e| bad("filter", e.to_string()))?;
        if self.filter.n_classes != k {
            return Err(bad(
                "filter",
                format!("{} classes, but class_names has {k}", self.filter.n_classes),
            ));
        }
        self.calibration
            .validate()
            .map_err(|e| bad("calibration", e.to_string()))?;
        Ok(())
    }

    /// The model as pretty JSON.
    pub fn to_json(&self) -> Result<String, ModelError> {
        serde_json::to_string_pretty(self).map_err(|e| ModelError::Json {
            path: PathBuf::from("<model>"),
            detail: e.to_string(),
        })
    }

    /// Writes the model to `path` (through a temporary file, so that a crash
    /// never leaves half a model).
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        self.validate(path)?;
        let json = self.to_json()?;
        let tmp = path.with_extension("json.tmp");
        let io = |error| ModelError::Io {
            path: path.to_path_buf(),
            error,
        };
        std::fs::write(&tmp, json.as_bytes()).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Parses and validates a model from JSON text; `path` labels errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Model, ModelError> {
        // Format and version first, so that a future file gets a version error
        // rather than a confusing field error.
        #[derive(Deserialize)]
        struct Header {
            format: Option<serde_json::Value>,
            version: Option<serde_json::Value>,
        }
        let json_err = |e: serde_json::Error| ModelError::Json {
            path: path.to_path_buf(),
            detail: e.to_string(),
        };
        let header: Header = serde_json::from_str(text).map_err(json_err)?;
        match header.format.as_ref().and_then(|v| v.as_str()) {
            Some(MODEL_FORMAT) => {}
            other => {
                return Err(ModelError::Format {
                    path: path.to_path_buf(),
                    found: other.map_or_else(|| format!("{:?}", header.format), str::to_string),
                });
            }
        }
        match header.version.as_ref().and_then(serde_json::Value::as_u64) {
            Some(v) if v == u64::from(MODEL_VERSION) => {}
            Some(v) => {
                return Err(ModelError::Version {
                    path: path.to_path_buf(),
                    found: v,
                });
            }
            None => {
                return Err(ModelError::Invalid {
                    path: path.to_path_buf(),
                    field: "version",
                    detail: format!("missing or not an integer: {:?}", header.version),
                });
            }
        }
        let model: Model = serde_json::from_str(text).map_err(json_err)?;
        model.validate(path)?;
        Ok(model)
    }

    /// Reads and validates a model file.
    pub fn load(path: &Path) -> Result<Model, ModelError> {
        let io = |error| ModelError::Io {
            path: path.to_path_buf(),
            error,
        };
        let bytes = std::fs::metadata(path).map_err(io)?.len();
        if bytes > MAX_MODEL_BYTES {
            return Err(ModelError::TooLarge {
                path: path.to_path_buf(),
                bytes,
                max: MAX_MODEL_BYTES,
            });
        }
        let text = terrain_eval::input_file::read_regular_to_string(path).map_err(io)?;
        Model::from_json(&text, path)
    }

    /// A 64-bit id of the model: the first 8 bytes (little endian) of the
    /// SHA-256 of its JSON. Travels with every estimate.
    pub fn id(&self) -> u64 {
        let json = serde_json::to_vec(self).unwrap_or_default();
        let digest = Sha256::digest(&json);
        let mut b = [0u8; 8];
        b.copy_from_slice(&digest[..8]);
        u64::from_le_bytes(b)
    }

    /// An engine running this model: sample checks and framer of its
    /// features, its normaliser and classifier, its calibration and filter
    /// (the engine of the daemon and `--replay`).
    pub fn engine(&self, params: EngineParams) -> Result<Engine, EngineError> {
        Engine::new(
            self.features.clone(),
            self.normaliser.clone(),
            Arc::new(self.classifier.clone()),
            self.filter,
            params,
        )?
        .with_calibration(self.calibration)
    }
}
