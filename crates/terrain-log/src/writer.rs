//! [`LogWriter`]: our MCAP logs, with rotation and periodic chunk flushes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime};

use mcap::records::MessageHeader;

use crate::cdr::{Imu, JointStateOut, Time, encode_imu, encode_joint_state};
use crate::error::LogError;
use crate::records::{
    ClusterRecord, EstimateRecord, FeaturesRecord, JsonRecord, LabelRecord, StatusRecord,
};
use crate::schema::{
    CDR_ENCODING, IMU_SCHEMA_NAME, IMU_SCHEMA_TEXT, IMU_TOPIC, JOINT_STATE_SCHEMA_NAME,
    JOINT_STATE_SCHEMA_TEXT, JSON_ENCODING, JSONSCHEMA_ENCODING, PROFILE, ROS2MSG_ENCODING,
    WHEEL_TOPIC,
};
use crate::wheel::{MAX_WHEELS, WheelRecord, wheel_joint_names};

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Compression {
    /// zstd (the default): about 5.5× on IMU logs.
    #[default]
    Zstd,
    /// lz4: faster, about 4×.
    Lz4,
    /// No compression.
    None,
}

/// Parameters of a [`LogWriter`]. Defaults in [`Default`]; [`Self::validate`]
/// names the field that is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct LogWriterParams {
    /// Directory of the log files; must exist. Default `.`.
    pub dir: PathBuf,
    /// File name prefix: files are `<prefix>_<YYYYMMDDTHHMMSSZ>_<seq>.mcap`
    /// (UTC wall clock at creation, `seq` counting files from 0). Default `terraind`.
    pub prefix: String,
    /// Topic of the IMU channel. Default [`IMU_TOPIC`] (`/imu/data`).
    pub imu_topic: String,
    /// `header.frame_id` of IMU messages written by [`LogWriter::write_imu_reading`].
    /// Default `imu_link`.
    pub frame_id: String,
    /// Topic of the wheel channel (`sensor_msgs/msg/JointState`). Default
    /// [`WHEEL_TOPIC`] (`/joint_states`).
    pub wheel_topic: String,
    /// `header.frame_id` of the wheel messages. Default `base_link`.
    pub wheel_frame_id: String,
    /// Start a new file once the current one reaches this many bytes. Default 1 GiB.
    pub rotate_bytes: Option<u64>,
    /// Start a new file once the log times in the current one span this long
    /// (log time, not wall clock, so replays rotate like live runs). Default 1 h.
    pub rotate_after: Option<Duration>,
    /// Close the open chunk at least this often (wall clock), so a crash loses
    /// at most about this much. Default 1 s.
    pub flush_interval: Duration,
    /// Target uncompressed chunk size, bytes. Default 1 MiB.
    pub chunk_bytes: u64,
    /// Chunk compression. Default zstd.
    pub compression: Compression,
    /// Compression level; 0 is the codec's default. Default 0.
    pub compression_level: u32,
}

impl Default for LogWriterParams {
    fn default() -> Self {
        Self {
            dir: PathBuf::from("."),
            prefix: "terraind".to_string(),
            imu_topic: IMU_TOPIC.to_string(),
            frame_id: "imu_link".to_string(),
            wheel_topic: WHEEL_TOPIC.to_string(),
            wheel_frame_id: "base_link".to_string(),
            rotate_bytes: Some(1 << 30),
            rotate_after: Some(Duration::from_secs(3600)),
            flush_interval: Duration::from_secs(1),
            chunk_bytes: 1 << 20,
            compression: Compression::Zstd,
            compression_level: 0,
        }
    }
}

fn invalid(field: &'static str, reason: String) -> LogError {
    LogError::InvalidParams { field, reason }
}

impl LogWriterParams {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), LogError> {
        let p = &self.prefix;
        if p.is_empty() || p.contains(['/', '\\', '\0']) {
            return Err(invalid(
                "prefix",
                format!("{p:?} must be non-empty and contain no path separator"),
            ));
        }
        if !self.imu_topic.starts_with('/') || self.imu_topic.len() < 2 {
            return Err(invalid(
                "imu_topic",
                format!("{:?} must start with '/' and name a topic", self.imu_topic),
            ));
        }
        if self.frame_id.contains('\0') || self.frame_id.len() > 255 {
            return Err(invalid(
                "frame_id",
                format!("{:?} must have no NUL and at most 255 bytes", self.frame_id),
            ));
        }
        if !self.wheel_topic.starts_with('/')
            || self.wheel_topic.len() < 2
            || self.wheel_topic == self.imu_topic
        {
            return Err(invalid(
                "wheel_topic",
                format!(
                    "{:?} must start with '/', name a topic, and differ from imu_topic",
                    self.wheel_topic
                ),
            ));
        }
        if self.wheel_frame_id.contains('\0') || self.wheel_frame_id.len() > 255 {
            return Err(invalid(
                "wheel_frame_id",
                format!(
                    "{:?} must have no NUL and at most 255 bytes",
                    self.wheel_frame_id
                ),
            ));
        }
        if !(1024..=64 << 20).contains(&self.chunk_bytes) {
            return Err(invalid(
                "chunk_bytes",
                format!("{} must be in 1 KiB..=64 MiB", self.chunk_bytes),
            ));
        }
        if let Some(bytes) = self.rotate_bytes
            && bytes < 64 << 10
        {
            return Err(invalid(
                "rotate_bytes",
                format!("{bytes} must be at least 64 KiB"),
            ));
        }
        if let Some(span) = self.rotate_after
            && span < Duration::from_secs(1)
        {
            return Err(invalid(
                "rotate_after",
                format!("{span:?} must be at least 1 s"),
            ));
        }
        if self.flush_interval.is_zero() || self.flush_interval > Duration::from_secs(60) {
            return Err(invalid(
                "flush_interval",
                format!("{:?} must be in (0, 60 s]", self.flush_interval),
            ));
        }
        let max_level = match self.compression {
            Compression::Zstd => 22,
            Compression::Lz4 => 12,
            Compression::None => 0,
        };
        if self.compression_level > max_level {
            return Err(invalid(
                "compression_level",
                format!(
                    "{} is above {max_level} for {:?}",
                    self.compression_level, self.compression
                ),
            ));
        }
        Ok(())
    }
}

/// A `Write + Seek` file that knows its length without a syscall.
struct CountingFile {
    inner: BufWriter<File>,
    pos: u64,
    len: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.len.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for CountingFile {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.inner.seek(to)?;
        Ok(self.pos)
    }
}

/// Channel ids of one file.
#[derive(Debug, Clone, Copy)]
struct Channels {
    imu: u16,
    features: u16,
    estimate: u16,
    status: u16,
    label: u16,
    cluster: u16,
    wheel: u16,
}

struct OpenFile {
    path: PathBuf,
    len: Arc<AtomicU64>,
    mcap: mcap::Writer<CountingFile>,
    channels: Channels,
    first_log_time: Option<u64>,
    unflushed: u64,
}

/// What a [`LogWriter`] has done so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LogWriterStats {
    /// Files opened.
    pub files: u64,
    /// Messages written.
    pub messages: u64,
    /// Chunk flushes (timer, explicit, rotation).
    pub flushes: u64,
    /// Write failures (each abandons the current file; the next write opens a new one).
    pub failures: u64,
}

/// Writes our MCAP logs: `/imu/data` as `sensor_msgs/msg/Imu` and
/// `/joint_states` as `sensor_msgs/msg/JointState` (CDR, `ros2msg` schemas,
/// profile `ros2`), the JSON channels of [`JsonRecord`]s; zstd
/// chunks with message indexes, chunk indexes, statistics and summary.
///
/// Rotation: a new file when the current one reaches
/// [`LogWriterParams::rotate_bytes`] or spans [`LogWriterParams::rotate_after`]
/// of log time. Crash safety: the mcap writer closes a chunk only when a
/// message arrives after the chunk is full, so `LogWriter` also closes the open
/// chunk when [`LogWriterParams::flush_interval`] has passed — on every write
/// and on [`Self::flush_if_due`], which an idle caller calls on a timer. After
/// SIGKILL, every closed chunk is readable.
///
/// After a failed write the file is abandoned and the next write opens a new
/// one (at most once per second), so a transient error costs one file, not the
/// rest of the drive.
///
/// ```no_run
/// use terrain_log::{LogWriter, LogWriterParams};
/// let mut log = LogWriter::create(LogWriterParams { dir: "/var/log/terrain".into(), ..Default::default() })?;
/// log.write_imu_reading(1_000_000_000, [0.0, 0.0, 9.81], [0.0; 3])?;
/// let files = log.finish()?;
/// # Ok::<(), terrain_log::LogError>(())
/// ```
pub struct LogWriter {
    params: LogWriterParams,
    current: Option<OpenFile>,
    closed: Vec<PathBuf>,
    next_seq: u64,
    sequences: [u32; 7],
    last_flush: Instant,
    retry_after: Option<Instant>,
    scratch: Vec<u8>,
    stats: LogWriterStats,
}

impl LogWriter {
    /// Validates `params` and opens the first file.
    pub fn create(params: LogWriterParams) -> Result<Self, LogError> {
        params.validate()?;
        let mut w = Self {
            params,
            current: None,
            closed: Vec::new(),
            next_seq: 0,
            sequences: [0; 7],
            last_flush: Instant::now(),
            retry_after: None,
            scratch: Vec::with_capacity(512),
            stats: LogWriterStats::default(),
        };
        w.open_next()?;
        Ok(w)
    }

    /// The parameters in use.
    pub fn params(&self) -> &LogWriterParams {
        &self.params
    }

    /// The file being written, if one is open.
    pub fn current_path(&self) -> Option<&Path> {
        self.current.as_ref().map(|f| f.path.as_path())
    }

    /// Files finished so far (summary written), in order.
    pub fn closed_files(&self) -> &[PathBuf] {
        &self.closed
    }

    /// Counters.
    pub fn stats(&self) -> LogWriterStats {
        self.stats
    }

    fn open_next(&mut self) -> Result<(), LogError> {
        let stamp = utc_stamp(SystemTime::now());
        let (path, file) = loop {
            let name = format!("{}_{}_{:04}.mcap", self.params.prefix, stamp, self.next_seq);
            self.next_seq += 1;
            let path = self.params.dir.join(name);
            match File::options().write(true).create_new(true).open(&path) {
                Ok(file) => break (path, file),
                Err(e)
                    if e.kind() == std::io::ErrorKind::AlreadyExists && self.next_seq < 100_000 =>
                {
                    continue;
                }
                Err(error) => {
                    return Err(LogError::Io {
                        path,
                        op: "create log file",
                        error,
                    });
                }
            }
        };
        let len = Arc::new(AtomicU64::new(0));
        let counting = CountingFile {
            inner: BufWriter::with_capacity(256 << 10, file),
            pos: 0,
            len: Arc::clone(&len),
        };
        let mcap_err = |op: &'static str, path: &Path| {
            let path = path.to_path_buf();
            move |e: mcap::McapError| LogError::Mcap {
                path,
                op,
                detail: e.to_string(),
            }
        };
        let p = &self.params;
        let options = mcap::WriteOptions::new()
            .compression(match p.compression {
                Compression::Zstd => Some(mcap::Compression::Zstd),
                Compression::Lz4 => Some(mcap::Compression::Lz4),
                Compression::None => None,
            })
            .compression_level(p.compression_level)
            // One thread: zstdmt stalls the caller up to 2.7 ms per chunk (NOTES §4).
            .compression_threads(0)
            .chunk_size(Some(p.chunk_bytes))
            .profile(PROFILE)
            .library(concat!("terrain-log/", env!("CARGO_PKG_VERSION")));
        let mut mcap = options
            .create(counting)
            .map_err(mcap_err("create writer", &path))?;
        let none = BTreeMap::new();
        let json =
            |mcap: &mut mcap::Writer<CountingFile>, name: &str, schema: &str, topic: &str| {
                let id = mcap
                    .add_schema(name, JSONSCHEMA_ENCODING, schema.as_bytes())
                    .map_err(mcap_err("add schema", &path))?;
                mcap.add_channel(id, topic, JSON_ENCODING, &none)
                    .map_err(mcap_err("add channel", &path))
            };
        let imu_schema = mcap
            .add_schema(
                IMU_SCHEMA_NAME,
                ROS2MSG_ENCODING,
                IMU_SCHEMA_TEXT.as_bytes(),
            )
            .map_err(mcap_err("add schema", &path))?;
        let imu = mcap
            .add_channel(imu_schema, &p.imu_topic, CDR_ENCODING, &none)
            .map_err(mcap_err("add channel", &path))?;
        let wheel_schema = mcap
            .add_schema(
                JOINT_STATE_SCHEMA_NAME,
                ROS2MSG_ENCODING,
                JOINT_STATE_SCHEMA_TEXT.as_bytes(),
            )
            .map_err(mcap_err("add schema", &path))?;
        let wheel = mcap
            .add_channel(wheel_schema, &p.wheel_topic, CDR_ENCODING, &none)
            .map_err(mcap_err("add channel", &path))?;
        let channels = Channels {
            imu,
            wheel,
            features: json(
                &mut mcap,
                FeaturesRecord::SCHEMA_NAME,
                FeaturesRecord::SCHEMA,
                FeaturesRecord::TOPIC,
            )?,
            estimate: json(
                &mut mcap,
                EstimateRecord::SCHEMA_NAME,
                EstimateRecord::SCHEMA,
                EstimateRecord::TOPIC,
            )?,
            status: json(
                &mut mcap,
                StatusRecord::SCHEMA_NAME,
                StatusRecord::SCHEMA,
                StatusRecord::TOPIC,
            )?,
            label: json(
                &mut mcap,
                LabelRecord::SCHEMA_NAME,
                LabelRecord::SCHEMA,
                LabelRecord::TOPIC,
            )?,
            cluster: json(
                &mut mcap,
                ClusterRecord::SCHEMA_NAME,
                ClusterRecord::SCHEMA,
                ClusterRecord::TOPIC,
            )?,
        };
        self.current = Some(OpenFile {
            path,
            len,
            mcap,
            channels,
            first_log_time: None,
            unflushed: 0,
        });
        self.stats.files += 1;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Finishes the current file (summary, index, fsync) and starts the next one.
    pub fn rotate(&mut self) -> Result<(), LogError> {
        self.close_current()?;
        self.open_next()
    }

    fn close_current(&mut self) -> Result<(), LogError> {
        let Some(mut f) = self.current.take() else {
            return Ok(());
        };
        let path = f.path.clone();
        f.mcap.finish().map_err(|e| LogError::Mcap {
            path: path.clone(),
            op: "finish",
            detail: e.to_string(),
        })?;
        let mut file = f.mcap.into_inner().inner;
        let synced = file.flush().and_then(|()| file.get_ref().sync_all());
        synced.map_err(|error| LogError::Io {
            path: path.clone(),
            op: "flush and sync log file",
            error,
        })?;
        self.closed.push(path);
        Ok(())
    }

    /// Ensures a file is open and rotation rules hold before a message at `log_time`.
    fn prepare(&mut self, log_time: u64) -> Result<(), LogError> {
        if self.current.is_none() {
            if let Some(at) = self.retry_after
                && Instant::now() < at
            {
                return Err(LogError::Mcap {
                    path: self.params.dir.clone(),
                    op: "write",
                    detail:
                        "no open log file since the last failure (retrying at most once per second)"
                            .to_string(),
                });
            }
            self.retry_after = Some(Instant::now() + Duration::from_secs(1));
            self.open_next()?;
            self.retry_after = None;
        }
        let rotate = self.current.as_ref().is_some_and(|f| {
            let by_size = self
                .params
                .rotate_bytes
                .is_some_and(|limit| f.mcap_len() >= limit);
            let by_time = match (self.params.rotate_after, f.first_log_time) {
                (Some(span), Some(first)) => {
                    u128::from(log_time.saturating_sub(first)) >= span.as_nanos()
                }
                _ => false,
            };
            by_size || by_time
        });
        if rotate {
            self.rotate()?;
        }
        Ok(())
    }

    /// Writes `self.scratch` as one message of channel `slot` at `log_time`.
    fn write_scratch(&mut self, slot: usize, log_time: u64) -> Result<(), LogError> {
        self.prepare(log_time)?;
        let Some(f) = self.current.as_mut() else {
            return Ok(());
        };
        let c = f.channels;
        let channel_id = [
            c.imu, c.features, c.estimate, c.status, c.label, c.cluster, c.wheel,
        ][slot];
        let sequence = self.sequences[slot];
        self.sequences[slot] = sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time,
            publish_time: log_time,
        };
        if let Err(e) = f.mcap.write_to_known_channel(&header, &self.scratch) {
            let path = f.path.clone();
            self.abandon();
            return Err(LogError::Mcap {
                path,
                op: "write message",
                detail: e.to_string(),
            });
        }
        f.first_log_time.get_or_insert(log_time);
        f.unflushed += 1;
        self.stats.messages += 1;
        self.flush_if_due(Instant::now())?;
        Ok(())
    }

    /// Drops the current file after a failure (the mcap writer's drop tries to
    /// finish it; if that fails too, the file stays readable with
    /// `ReadOptions::allow_truncated` up to its last chunk); the next write
    /// opens a new one.
    fn abandon(&mut self) {
        self.stats.failures += 1;
        self.current = None;
    }

    /// Writes one IMU message at `log_time_ns`.
    pub fn write_imu(&mut self, log_time_ns: u64, msg: &Imu<'_>) -> Result<(), LogError> {
        encode_imu(msg, &mut self.scratch);
        self.write_scratch(0, log_time_ns)
    }

    /// Writes an IMU reading as `sensor_msgs/msg/Imu`: `header.stamp` and log
    /// time are `timestamp_ns`, frame id [`LogWriterParams::frame_id`], no
    /// orientation estimate, unknown covariances.
    pub fn write_imu_reading(
        &mut self,
        timestamp_ns: u64,
        accel: [f64; 3],
        gyro: [f64; 3],
    ) -> Result<(), LogError> {
        let stamp =
            Time::from_ns(timestamp_ns).ok_or(LogError::TimestampOutOfRange { timestamp_ns })?;
        let mut scratch = std::mem::take(&mut self.scratch);
        encode_imu(
            &Imu::from_reading(stamp, &self.params.frame_id, accel, gyro),
            &mut scratch,
        );
        self.scratch = scratch;
        self.write_scratch(0, timestamp_ns)
    }

    /// Writes one JointState message on the wheel channel at `log_time_ns`.
    pub fn write_joint_state(
        &mut self,
        log_time_ns: u64,
        msg: &JointStateOut<'_>,
    ) -> Result<(), LogError> {
        encode_joint_state(msg, &mut self.scratch);
        self.write_scratch(6, log_time_ns)
    }

    /// Writes a wheel reading as `sensor_msgs/msg/JointState` on the wheel
    /// channel at `r.log_time_ns`: `header.stamp` `r.timestamp_ns`, frame id
    /// [`LogWriterParams::wheel_frame_id`], the joint names of
    /// [`crate::wheel::wheel_joint_names`], `velocity` and `effort` in the
    /// reading's order (each empty when not valid), `position` empty. A
    /// reading with `n_wheels` outside `1..=4` is written with no joint, so
    /// that a reader sees (and refuses) it as the live checks did. Values are
    /// written as they are, NaN included. No allocation once the scratch
    /// buffer has grown.
    pub fn write_wheel_reading(&mut self, r: &WheelRecord) -> Result<(), LogError> {
        let stamp = Time::from_ns(r.timestamp_ns).ok_or(LogError::TimestampOutOfRange {
            timestamp_ns: r.timestamp_ns,
        })?;
        let names = wheel_joint_names(r.n_wheels as usize);
        let n = names.len().min(MAX_WHEELS);
        let mut scratch = std::mem::take(&mut self.scratch);
        encode_joint_state(
            &JointStateOut {
                stamp,
                frame_id: &self.params.wheel_frame_id,
                name: names,
                position: &[],
                velocity: if r.velocity_valid {
                    &r.velocity[..n]
                } else {
                    &[]
                },
                effort: if r.effort_valid { &r.effort[..n] } else { &[] },
            },
            &mut scratch,
        );
        self.scratch = scratch;
        self.write_scratch(6, r.log_time_ns)
    }

    /// Writes a JSON record on its channel at `log_time_ns`, after
    /// [`JsonRecord::check`].
    pub fn write_record<R: JsonRecord>(
        &mut self,
        log_time_ns: u64,
        record: &R,
    ) -> Result<(), LogError> {
        let slot = match R::TOPIC {
            t if t == FeaturesRecord::TOPIC => 1,
            t if t == EstimateRecord::TOPIC => 2,
            t if t == StatusRecord::TOPIC => 3,
            t if t == LabelRecord::TOPIC => 4,
            t if t == ClusterRecord::TOPIC => 5,
            t => {
                return Err(LogError::InvalidRecord {
                    topic: t.to_string(),
                    reason: "not a channel of this writer".to_string(),
                });
            }
        };
        record.check().map_err(|reason| LogError::InvalidRecord {
            topic: R::TOPIC.to_string(),
            reason,
        })?;
        self.scratch.clear();
        serde_json::to_writer(&mut self.scratch, record).map_err(|e| LogError::InvalidRecord {
            topic: R::TOPIC.to_string(),
            reason: e.to_string(),
        })?;
        self.write_scratch(slot, log_time_ns)
    }

    /// Closes the open chunk now, so that everything written so far survives a crash.
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.last_flush = Instant::now();
        let Some(f) = self.current.as_mut() else {
            return Ok(());
        };
        if f.unflushed == 0 {
            return Ok(());
        }
        if let Err(e) = f.mcap.flush() {
            let path = f.path.clone();
            self.abandon();
            return Err(LogError::Mcap {
                path,
                op: "flush",
                detail: e.to_string(),
            });
        }
        f.unflushed = 0;
        self.stats.flushes += 1;
        Ok(())
    }

    /// Flushes if [`LogWriterParams::flush_interval`] has passed since the last
    /// flush. Returns whether it flushed. Call it on a timer while idle.
    pub fn flush_if_due(&mut self, now: Instant) -> Result<bool, LogError> {
        if now.duration_since(self.last_flush) < self.params.flush_interval {
            return Ok(false);
        }
        let pending = self.current.as_ref().is_some_and(|f| f.unflushed > 0);
        self.flush()?;
        Ok(pending)
    }

    /// Finishes the current file and returns every file written, in order.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, LogError> {
        self.close_current()?;
        Ok(std::mem::take(&mut self.closed))
    }
}

impl OpenFile {
    /// Bytes in the file so far (the open chunk streams into it as it compresses).
    fn mcap_len(&self) -> u64 {
        self.len.load(Ordering::Relaxed)
    }
}

impl Drop for LogWriter {
    /// Finishes the current file (errors are lost here; call
    /// [`LogWriter::finish`] to see them).
    fn drop(&mut self) {
        let _ = self.close_current();
    }
}

/// `YYYYMMDDTHHMMSSZ` of `t` in UTC (civil-from-days, H. Hinnant's algorithm).
fn utc_stamp(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn utc_stamps() {
        let at = |s: u64| utc_stamp(SystemTime::UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "19700101T000000Z");
        assert_eq!(at(951_782_400), "20000229T000000Z");
        assert_eq!(at(1_700_000_000), "20231114T221320Z");
        assert_eq!(at(4_102_444_799), "20991231T235959Z");
    }

    #[test]
    fn every_parameter_rule_names_its_field() {
        let ok = LogWriterParams::default();
        assert!(ok.validate().is_ok());
        let cases: Vec<(&str, LogWriterParams)> = vec![
            (
                "prefix",
                LogWriterParams {
                    prefix: String::new(),
                    ..ok.clone()
                },
            ),
            (
                "prefix",
                LogWriterParams {
                    prefix: "a/b".into(),
                    ..ok.clone()
                },
            ),
            (
                "imu_topic",
                LogWriterParams {
                    imu_topic: "imu".into(),
                    ..ok.clone()
                },
            ),
            (
                "frame_id",
                LogWriterParams {
                    frame_id: "a\0".into(),
                    ..ok.clone()
                },
            ),
            (
                "wheel_topic",
                LogWriterParams {
                    wheel_topic: "joint_states".into(),
                    ..ok.clone()
                },
            ),
            (
                "wheel_topic",
                LogWriterParams {
                    wheel_topic: IMU_TOPIC.into(),
                    ..ok.clone()
                },
            ),
            (
                "wheel_frame_id",
                LogWriterParams {
                    wheel_frame_id: "x".repeat(256),
                    ..ok.clone()
                },
            ),
            (
                "chunk_bytes",
                LogWriterParams {
                    chunk_bytes: 10,
                    ..ok.clone()
                },
            ),
            (
                "chunk_bytes",
                LogWriterParams {
                    chunk_bytes: 1 << 30,
                    ..ok.clone()
                },
            ),
            (
                "rotate_bytes",
                LogWriterParams {
                    rotate_bytes: Some(100),
                    ..ok.clone()
                },
            ),
            (
                "rotate_after",
                LogWriterParams {
                    rotate_after: Some(Duration::from_millis(10)),
                    ..ok.clone()
                },
            ),
            (
                "flush_interval",
                LogWriterParams {
                    flush_interval: Duration::ZERO,
                    ..ok.clone()
                },
            ),
            (
                "flush_interval",
                LogWriterParams {
                    flush_interval: Duration::from_secs(61),
                    ..ok.clone()
                },
            ),
            (
                "compression_level",
                LogWriterParams {
                    compression_level: 23,
                    ..ok.clone()
                },
            ),
            (
                "compression_level",
                LogWriterParams {
                    compression: Compression::None,
                    compression_level: 1,
                    ..ok.clone()
                },
            ),
        ];
        for (field, params) in cases {
            match params.validate() {
                Err(LogError::InvalidParams { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
