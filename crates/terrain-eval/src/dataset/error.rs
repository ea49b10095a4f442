//! Errors of the data-set readers: each names the file and, where there is one,
//! the line, the column and the offending value.

use std::path::PathBuf;

use thiserror::Error;

use crate::limits::Excerpt;

/// Everything that can be wrong with an input file or folder.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DataError {
    /// The file or folder could not be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The CSV layer failed (ragged row, bad UTF-8 in the header …).
    #[error("{}:{line}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// What the CSV reader said.
        message: String,
    },
    /// A required column is absent from the header.
    #[error("{}: no column {wanted} in header [{}]", path.display(), Excerpt::plain(header))]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The accepted names, e.g. `"time (or t, t_s, timestamp)"`.
        wanted: String,
        /// The header as read.
        header: String,
    },
    /// A cell does not hold a valid value.
    #[error("{}:{line}: column {column}: value {} {reason}", path.display(), Excerpt::quoted(value))]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The column's name.
        column: String,
        /// The cell as written.
        value: String,
        /// What is wrong ("is not a number", "is not finite", …).
        reason: &'static str,
    },
    /// A line or record is longer than the readers accept
    /// ([`crate::limits::MAX_LINE_BYTES`]).
    #[error("{}:{line}: a line or record is longer than {limit} bytes", path.display())]
    LineTooLong {
        /// The file.
        path: PathBuf,
        /// 1-based line where the long line starts.
        line: u64,
        /// The limit, bytes.
        limit: usize,
    },
    /// The header has more columns than the readers accept
    /// ([`crate::limits::MAX_HEADER_FIELDS`]).
    #[error("{}: the header has {columns} columns, more than the {limit} accepted", path.display())]
    TooManyColumns {
        /// The file.
        path: PathBuf,
        /// Columns in the header.
        columns: usize,
        /// The limit.
        limit: usize,
    },
    /// Two header columns have the same name (case-insensitively).
    #[error(
        "{}: column {} appears twice in the header, at positions {first} and {second}",
        path.display(),
        Excerpt::quoted(name)
    )]
    DuplicateColumn {
        /// The file.
        path: PathBuf,
        /// The name as written in the second column.
        name: String,
        /// 1-based position of the first column with the name.
        first: usize,
        /// 1-based position of the second.
        second: usize,
    },
    /// Time does not strictly increase.
    #[error(
        "{}:{line}: column {column}: time {value} s does not increase (previous row: {previous} s)",
        path.display()
    )]
    TimeNotIncreasing {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// The time column's name.
        column: String,
        /// This row's time, s.
        value: f64,
        /// The previous row's time, s.
        previous: f64,
    },
    /// The file has a header but no data rows.
    #[error("{}: no data rows", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A requested channel needs a column the recording does not have.
    #[error("{}: channel {channel} needs column {column}, which the file does not have", path.display())]
    MissingChannel {
        /// The file.
        path: PathBuf,
        /// The channel's name.
        channel: String,
        /// The column it needs.
        column: &'static str,
    },
    /// The feature configuration has wheel features, and a recording has no
    /// wheel-service data to compute them from.
    #[error(
        "{}: the features include wheel features (wheel.cur_l …), but this recording has no wheel-service data (a BorealTC run needs its runs.csv pro_file, a CSV file a .wheel.csv beside it); use IMU-only features or give the wheel data",
        path.display()
    )]
    NoWheelData {
        /// The recording's file.
        path: PathBuf,
    },
    /// A data set folder or list is inconsistent.
    #[error("{}: {reason}", path.display())]
    Layout {
        /// The folder or index file.
        path: PathBuf,
        /// What is wrong, with the values involved.
        reason: String,
    },
    /// The feature configuration is invalid.
    #[error("feature configuration: {0}")]
    Features(#[from] terrain_dsp::DspError),
}
