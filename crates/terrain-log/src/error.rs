//! The error type of the crate.

use std::path::PathBuf;

use crate::cdr::CdrError;
use crate::wheel::WheelError;

/// Where in a file a record sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecordLocation {
    /// File offset of the top-level record (a chunk, or the record itself).
    pub offset: u64,
    /// Offset inside the chunk's uncompressed records, when the record is in a chunk.
    pub in_chunk: Option<u64>,
}

impl std::fmt::Display for RecordLocation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.in_chunk {
            Some(inner) => write!(
                f,
                "record at byte {inner} of the chunk at file offset {}",
                self.offset
            ),
            None => write!(f, "record at file offset {}", self.offset),
        }
    }
}

/// Errors of MCAP reading and writing. Every variant names the file; numbers
/// are in the message. Details of underlying errors are part of the message
/// (there is no separate `source`, so nothing is printed twice).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// An I/O operation failed.
    #[error("{path}: {op} failed: {error}")]
    Io {
        /// File or directory.
        path: PathBuf,
        /// What was being done.
        op: &'static str,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path}: not an MCAP file (first bytes {found:02x?}, expected the MCAP magic)")]
    NotMcap {
        /// File.
        path: PathBuf,
        /// The first bytes (up to 8).
        found: Vec<u8>,
    },
    /// A file of a rosbag2 bag folder is refused: `metadata.yaml` names a
    /// path outside the folder, or the file is not a regular file.
    #[error("{}: bag file {entry:?} {reason}", bag.display())]
    BagFile {
        /// The bag folder.
        bag: PathBuf,
        /// The entry as `metadata.yaml` (or the folder) names it, cut to 64
        /// characters.
        entry: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The file ends inside a record: a recording that was killed or cut.
    #[error(
        "{path}: truncated: the {record} record at file offset {offset} needs {needed} bytes but the file ends at {file_len} \
         ({complete_chunks} complete chunks before it; `terraind log recover` rewrites them into a finished file)"
    )]
    Truncated {
        /// File.
        path: PathBuf,
        /// Offset of the incomplete record.
        offset: u64,
        /// Record kind (`chunk`, `message`, `footer`, …).
        record: &'static str,
        /// Bytes the record needs from `offset` (`u64::MAX` for an unfinished chunk).
        needed: u64,
        /// File length.
        file_len: u64,
        /// Complete chunks before the incomplete record.
        complete_chunks: usize,
    },
    /// A record is larger than the configured limit.
    #[error(
        "{path}: {what} of the {record} record at file offset {offset} is {len} bytes, over the limit of {limit} bytes"
    )]
    RecordTooLarge {
        /// File.
        path: PathBuf,
        /// Offset of the record.
        offset: u64,
        /// Record kind.
        record: &'static str,
        /// Which length (`length`, `uncompressed size`).
        what: &'static str,
        /// The length found.
        len: u64,
        /// The limit ([`crate::ReadOptions::max_record_bytes`]).
        limit: u64,
    },
    /// The file is damaged: bad CRC, undecodable chunk, malformed record.
    #[error("{path}: corrupt {location}: {detail}")]
    Corrupt {
        /// File.
        path: PathBuf,
        /// Where.
        location: RecordLocation,
        /// What is wrong, with the values found.
        detail: String,
    },
    /// A topic does not carry the schema or encoding required.
    #[error("{path}: topic {topic} has {found}; expected {expected}")]
    WrongSchema {
        /// File.
        path: PathBuf,
        /// Topic.
        topic: String,
        /// What is required, e.g. `schema "sensor_msgs/msg/Imu" with message encoding "cdr"`.
        expected: String,
        /// What the channel has, in the same form (with the schema encoding).
        found: String,
    },
    /// The topic asked for is not in the file.
    #[error("{path}: no topic {topic} (topics: {available})")]
    TopicNotFound {
        /// File.
        path: PathBuf,
        /// Topic asked for.
        topic: String,
        /// Topics present, comma-separated.
        available: String,
    },
    /// No channel carries `sensor_msgs/msg/Imu`.
    #[error("{path}: no topic with schema sensor_msgs/msg/Imu (topics: {available})")]
    NoImuTopic {
        /// File.
        path: PathBuf,
        /// Topics present with their schema names.
        available: String,
    },
    /// Several channels carry `sensor_msgs/msg/Imu` and none was chosen.
    #[error("{path}: several topics carry sensor_msgs/msg/Imu ({candidates}); choose one")]
    AmbiguousImuTopic {
        /// File.
        path: PathBuf,
        /// The candidate topics, comma-separated.
        candidates: String,
    },
    /// Several channels carry `sensor_msgs/msg/JointState`, none is
    /// `/joint_states`, and none was chosen.
    #[error(
        "{path}: several topics carry sensor_msgs/msg/JointState ({candidates}) and none is /joint_states; choose one"
    )]
    AmbiguousWheelTopic {
        /// File.
        path: PathBuf,
        /// The candidate topics, comma-separated.
        candidates: String,
    },
    /// A JointState message is valid CDR but not a wheel reading.
    #[error("{path}: topic {topic}, {location}, log time {log_time_ns} ns: {error}")]
    Wheel {
        /// File.
        path: PathBuf,
        /// Topic.
        topic: String,
        /// Where.
        location: RecordLocation,
        /// Message log time.
        log_time_ns: u64,
        /// What is wrong with it.
        error: WheelError,
    },
    /// An IMU or JointState message is not valid CDR.
    #[error("{path}: topic {topic}, {location}, log time {log_time_ns} ns: {error}")]
    Cdr {
        /// File.
        path: PathBuf,
        /// Topic.
        topic: String,
        /// Where.
        location: RecordLocation,
        /// Message log time.
        log_time_ns: u64,
        /// The decoding error.
        error: CdrError,
    },
    /// A header stamp (IMU or JointState) cannot be a `u64` ns timestamp
    /// (negative, or nanosec ≥ 1e9).
    #[error(
        "{path}: topic {topic}, {location}: header.stamp sec {sec} nanosec {nanosec} is not a valid time"
    )]
    BadStamp {
        /// File.
        path: PathBuf,
        /// Topic.
        topic: String,
        /// Where.
        location: RecordLocation,
        /// Seconds found.
        sec: i32,
        /// Nanoseconds found.
        nanosec: u32,
    },
    /// A JSON message does not parse as the expected record.
    #[error(
        "{path}: topic {topic}, {location}, log time {log_time_ns} ns: invalid JSON record: {detail}"
    )]
    Json {
        /// File.
        path: PathBuf,
        /// Topic.
        topic: String,
        /// Where.
        location: RecordLocation,
        /// Message log time.
        log_time_ns: u64,
        /// What serde_json said.
        detail: String,
    },
    /// A record to write is invalid (non-finite number, inconsistent times, …).
    #[error("invalid {topic} record: {reason}")]
    InvalidRecord {
        /// Topic.
        topic: String,
        /// What is wrong.
        reason: String,
    },
    /// A timestamp cannot be written (ROS 2 time has int32 seconds).
    #[error("timestamp {timestamp_ns} ns does not fit a ROS 2 header stamp (int32 seconds)")]
    TimestampOutOfRange {
        /// The timestamp.
        timestamp_ns: u64,
    },
    /// A parameter is invalid.
    #[error("invalid parameter {field}: {reason}")]
    InvalidParams {
        /// Parameter name.
        field: &'static str,
        /// Why, with the value.
        reason: String,
    },
    /// The MCAP library failed while writing.
    #[error("{path}: MCAP {op} failed: {detail}")]
    Mcap {
        /// File.
        path: PathBuf,
        /// What was being done.
        op: &'static str,
        /// The library's error.
        detail: String,
    },
    /// The recorder thread could not be started or ended abnormally.
    #[error("recorder thread: {detail}")]
    Recorder {
        /// What happened.
        detail: String,
    },
}
