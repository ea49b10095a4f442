//! MCAP logs of the terrain daemon, shared by `terraind` (recording, replay)
//! and the `terrain-cluster` command of `terrain-cluster-cli` (reading drives,
//! writing cluster labels); the clustering library `terrain-cluster` itself
//! does not read files.
//!
//! **Channels we write** (profile `ros2`, zstd chunks, message and chunk
//! indexes, statistics, summary):
//!
//! | topic | schema (encoding) | messages |
//! |---|---|---|
//! | `/imu/data` | `sensor_msgs/msg/Imu` (`ros2msg`, the full rosbag2 text) | `cdr`, little endian |
//! | `/joint_states` | `sensor_msgs/msg/JointState` (`ros2msg`, the full rosbag2 text) | `cdr`, little endian; wheel readings, see [`wheel`] |
//! | `/terrain/features` | `terrain.Features.v1` (`jsonschema`) | `json`, [`FeaturesRecord`] |
//! | `/terrain/estimate` | `terrain.Estimate.v1` (`jsonschema`) | `json`, [`EstimateRecord`] |
//! | `/terrain/status` | `terrain.Status.v1` (`jsonschema`) | `json`, [`StatusRecord`] |
//! | `/terrain/label` | `terrain.Label.v1` (`jsonschema`) | `json`, [`LabelRecord`] |
//! | `/terrain/cluster` | `terrain.Cluster.v1` (`jsonschema`) | `json`, [`ClusterRecord`] |
//!
//! Because the IMU and wheel channels have the rosbag2 layout, Foxglove, ROS 2
//! tools and [`LogReader`] read our logs and rosbag2 bags alike. Units: times
//! in ns, accelerations m/s², angular rates rad/s, wheel velocities m/s,
//! wheel efforts A (motor current) or N·m.
//!
//! - [`LogWriter`]: writing, rotation by size and by log-time span, chunk
//!   flushes on a timer so that a crash loses at most about a second.
//! - [`Recorder`]: a [`LogWriter`] on its own thread behind a bounded
//!   lock-free SPSC queue; a full queue is counted, never waited on.
//! - [`LogReader`]: streaming, log-time ordered reading of our logs and of
//!   rosbag2 MCAP files, with errors that name file, topic, record offset and
//!   value: IMU readings ([`ImuMessages`]), wheel readings ([`WheelMessages`]),
//!   both merged in one pass ([`SensorMessages`]), JSON records;
//!   [`log_files`] lists the files of a rosbag2 bag directory.
//! - [`recover`]: rewrites the complete chunks of a killed recording into a
//!   new, finished file that every MCAP reader opens.
//! - [`cdr`]: the hand-written CDR codecs of `sensor_msgs/msg/Imu` and
//!   `sensor_msgs/msg/JointState`.
//! - [`wheel`]: wheel readings as JointState: the joint names we write, and
//!   the mapping of any robot's JointState to [`WheelRecord`] (by name).
//!
//! ```
//! use terrain_log::{LogReader, LogWriter, LogWriterParams, ReadOptions};
//! let dir = std::env::temp_dir().join(format!("terrain-log-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let mut log = LogWriter::create(LogWriterParams { dir: dir.clone(), ..Default::default() })?;
//! for i in 0..100u64 {
//!     log.write_imu_reading(i * 10_000_000, [0.0, 0.0, 9.81], [0.0, 0.0, 0.01])?;
//! }
//! let files = log.finish()?;
//! let reader = LogReader::open(&files[0], &ReadOptions::default())?;
//! let readings: Vec<_> = reader.imu(None)?.collect::<Result<_, _>>()?;
//! assert_eq!(readings.len(), 100);
//! assert_eq!(readings[99].timestamp_ns, 990_000_000);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), terrain_log::LogError>(())
//! ```

#![deny(missing_docs)]

pub mod cdr;
mod error;
mod reader;
mod recorder;
mod records;
mod recover;
mod schema;
pub mod wheel;
mod writer;

pub use error::{LogError, RecordLocation};
pub use reader::{
    ChannelInfo, ImuMessages, ImuRecord, JsonMessages, LogReader, MessageCursor, MessageRef,
    ReadOptions, SensorMessages, SensorRecord, WheelMessages, is_mcap_file, log_files,
};
pub use recorder::{Recorder, RecorderParams, RecorderReport, RecorderStats};
pub use records::{
    ClusterRecord, EstimateRecord, FeaturesRecord, JsonRecord, LabelRecord, NamedValues,
    StatusRecord, WheelStatus,
};
pub use recover::{RecoverOptions, RecoverReport, recover};
pub use schema::{
    CDR_ENCODING, CLUSTER_TOPIC, ESTIMATE_TOPIC, FEATURES_TOPIC, IMU_SCHEMA_NAME, IMU_SCHEMA_TEXT,
    IMU_TOPIC, JOINT_STATE_SCHEMA_NAME, JOINT_STATE_SCHEMA_TEXT, JSON_ENCODING,
    JSONSCHEMA_ENCODING, LABEL_TOPIC, PROFILE, ROS2MSG_ENCODING, STATUS_TOPIC, WHEEL_TOPIC,
};
pub use wheel::{WheelError, WheelRecord};
pub use writer::{Compression, LogWriter, LogWriterParams, LogWriterStats};
