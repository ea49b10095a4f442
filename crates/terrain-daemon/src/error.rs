//! The error type of the daemon library.

use std::path::PathBuf;

/// Errors of the daemon, replay and configuration. Each names what failed
/// with the values involved; underlying errors are part of the message.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An output is refused (it exists, or is the input) or cannot be written.
    #[error(transparent)]
    Output(#[from] terrain_eval::output_file::OutputError),
    /// The configuration file cannot be read or parsed.
    #[error("{}: {detail}", path.display())]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// What went wrong (TOML parser messages name line and column).
        detail: String,
    },
    /// A configuration value is invalid.
    #[error("invalid configuration: {field}: {reason}")]
    Config {
        /// The field, as in the TOML file (`wait.sleep_us`).
        field: &'static str,
        /// Why, with the value.
        reason: String,
    },
    /// The model file cannot be loaded, or does not fit the input.
    #[error(transparent)]
    Model(#[from] terrain_filter::model::ModelError),
    /// The engine cannot be built from the model.
    #[error("model {}: {detail}", path.display())]
    Engine {
        /// The model file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// The input does not fit the model (missing channels, too many classes).
    #[error("{}: {detail}", path.display())]
    Incompatible {
        /// The input or model file.
        path: PathBuf,
        /// What does not fit.
        detail: String,
    },
    /// An iceoryx2 operation failed.
    #[error("iceoryx2: {op} {name:?} failed: {detail}")]
    Ipc {
        /// What was being done (`create node`, `open service`, …).
        op: &'static str,
        /// The service or port name.
        name: String,
        /// The library's error.
        detail: String,
    },
    /// Reading or writing an MCAP log failed.
    #[error(transparent)]
    Log(#[from] terrain_log::LogError),
    /// Reading a CSV input failed.
    #[error(transparent)]
    Data(#[from] terrain_eval::dataset::DataError),
    /// A file operation failed.
    #[error("{}: {op} failed: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        op: &'static str,
        /// The I/O error.
        error: std::io::Error,
    },
    /// Something that cannot fail with valid constants did.
    #[error("internal error: {detail}")]
    Internal {
        /// What.
        detail: String,
    },
    /// Installing the signal handlers failed.
    #[error("cannot install the SIGINT/SIGTERM handlers: {0}")]
    Signals(std::io::Error),
}

impl Error {
    /// An [`Error::Ipc`] from any displayable iceoryx2 error.
    pub(crate) fn ipc(op: &'static str, name: &str, e: impl std::fmt::Debug) -> Self {
        Error::Ipc {
            op,
            name: name.to_string(),
            detail: format!("{e:?}"),
        }
    }
}
