//! [`LogReader`]: reads our logs and rosbag2 MCAP files.

mod bag;
mod chunk;
mod context;
mod scan;

use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::fs::File;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::de::DeserializeOwned;

pub use self::bag::{is_mcap_file, log_files};
use self::chunk::{DecodedSegment, decode_segment};
use self::context::Ctx;
use self::scan::scan;
use crate::cdr::{decode_imu, decode_joint_state};
use crate::error::{LogError, RecordLocation};
use crate::records::JsonRecord;
use crate::schema::{
    CDR_ENCODING, IMU_SCHEMA_NAME, JOINT_STATE_SCHEMA_NAME, JSON_ENCODING, WHEEL_TOPIC,
};
use crate::wheel::{WheelRecord, wheel_record};

/// Options of [`LogReader::open`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadOptions {
    /// Largest record accepted, bytes: a top-level record's length and a
    /// chunk's uncompressed size. Larger ones (or corrupt lengths) are
    /// [`LogError::RecordTooLarge`] before anything is allocated. Default 256 MiB.
    pub max_record_bytes: u64,
    /// Read a file that was cut or whose writer was killed, up to its last
    /// complete record (chunk), instead of failing with [`LogError::Truncated`];
    /// [`LogReader::truncation`] then says what was missing. Default false.
    pub allow_truncated: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            max_record_bytes: 256 << 20,
            allow_truncated: false,
        }
    }
}

/// A channel of the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding (`cdr`, `json`, …).
    pub message_encoding: String,
    /// Schema name (empty without a schema).
    pub schema_name: String,
    /// Schema encoding (`ros2msg`, `jsonschema`, …).
    pub schema_encoding: String,
    /// Number of messages, from the summary's statistics when present.
    pub message_count: Option<u64>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum SegmentKind {
    Chunk { compression: String },
    Message,
}

/// A top-level unit of messages: a chunk, or a message outside chunks.
#[derive(Debug, Clone)]
struct Segment {
    offset: u64,
    record_len: u64,
    kind: SegmentKind,
    start_time: u64,
    end_time: u64,
    /// Channels with messages in it, from the message indexes; `None`: unknown.
    channels: Option<Vec<u16>>,
}

/// Reads an MCAP file without loading it: messages stream in log-time order,
/// a chunk at a time.
///
/// Opening checks the magic, reads the footer and summary when present, and
/// scans the top-level records (reading only record and chunk headers). A
/// file without a summary (a killed recording, with
/// [`ReadOptions::allow_truncated`]) is read up to its last complete chunk;
/// its chunks are decoded once at open to find the channels.
///
/// Messages come in log-time order even when chunks overlap in time: chunks
/// are loaded in order of their first log time and merged, so memory holds the
/// chunks that overlap, not the file. Equal log times keep file order.
///
/// **IMU timestamps.** [`ImuRecord::timestamp_ns`] is `header.stamp`: the time
/// the sensor took the sample, which is what spectra and the sample-period
/// checks need. The log time is when the recorder received the message
/// (rosbag2) and carries transport jitter and batching; it is kept as
/// [`ImuRecord::log_time_ns`]. Our writer sets both to the sample time.
///
/// **Wheel readings** (`sensor_msgs/msg/JointState`, [`Self::wheels`]) come
/// the same way, with `header.stamp` as [`WheelRecord::timestamp_ns`];
/// [`Self::sensors`] yields IMU and wheel records of one file merged in
/// log-time order (one pass over the chunks), for a replay that interleaves
/// them as they arrived.
///
/// ```no_run
/// use terrain_log::{LogReader, ReadOptions};
/// let log = LogReader::open("drive.mcap", &ReadOptions::default())?;
/// for imu in log.imu(None)? {
///     let imu = imu?;
///     println!("{} {:?}", imu.timestamp_ns, imu.accel);
/// }
/// # Ok::<(), terrain_log::LogError>(())
/// ```
#[derive(Debug)]
pub struct LogReader {
    path: PathBuf,
    file: File,
    file_len: u64,
    options: ReadOptions,
    channels: BTreeMap<u16, Arc<ChannelInfo>>,
    /// Sorted by (start_time, offset).
    segments: Vec<Segment>,
    truncation: Option<LogError>,
    has_summary: bool,
}

impl LogReader {
    /// Opens `path` (an `.mcap` file; for a rosbag2 directory see [`crate::log_files`]).
    pub fn open(path: impl AsRef<Path>, options: &ReadOptions) -> Result<Self, LogError> {
        let path = path.as_ref().to_path_buf();
        let io = |op, error| LogError::Io {
            path: path.clone(),
            op,
            error,
        };
        // Only a regular file is opened: opening a FIFO blocks until a
        // writer comes (`is_mcap_file` and `log_files` check the same).
        let meta = std::fs::metadata(&path).map_err(|e| io("stat", e))?;
        if !meta.is_file() {
            let e = std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a regular file (a FIFO or a device is not read)",
            );
            return Err(io("open", e));
        }
        let file = File::open(&path).map_err(|e| io("open", e))?;
        let file_len = file.metadata().map_err(|e| io("stat", e))?.len();
        let ctx = Ctx {
            file: &file,
            path: &path,
            file_len,
            options,
        };
        let found = scan(&ctx)?;
        if let Some(t) = found
            .truncation
            .as_ref()
            .filter(|_| !options.allow_truncated)
        {
            return Err(t.to_error(&path));
        }
        let truncation = found.truncation.map(|t| t.to_error(&path));
        let mut segments = found.segments;
        segments.sort_by_key(|s| (s.start_time, s.offset));
        Ok(Self {
            path,
            file,
            file_len,
            options: options.clone(),
            channels: found.channels,
            segments,
            truncation,
            has_summary: found.has_summary,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Every channel, by id.
    pub fn channels(&self) -> impl Iterator<Item = &ChannelInfo> {
        self.channels.values().map(|c| c.as_ref())
    }

    /// The channel of `topic`.
    pub fn channel(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels().find(|c| c.topic == topic)
    }

    /// Whether the file had a summary section (a cleanly finished file).
    pub fn has_summary(&self) -> bool {
        self.has_summary
    }

    /// What was missing when the file was opened with
    /// [`ReadOptions::allow_truncated`] and was incomplete.
    pub fn truncation(&self) -> Option<&LogError> {
        self.truncation.as_ref()
    }

    /// Number of chunks (and top-level messages) in the file.
    pub fn segment_count(&self) -> usize {
        self.segments.len()
    }

    /// Smallest and largest message log time, ns.
    pub fn time_range(&self) -> Option<(u64, u64)> {
        let start = self.segments.iter().map(|s| s.start_time).min()?;
        let end = self.segments.iter().map(|s| s.end_time).max()?;
        Some((start, end))
    }

    fn topics_list(&self) -> String {
        let names: Vec<String> = self
            .channels()
            .map(|c| {
                format!(
                    "{} ({})",
                    c.topic,
                    if c.schema_name.is_empty() {
                        "no schema"
                    } else {
                        &c.schema_name
                    }
                )
            })
            .collect();
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        }
    }

    fn find_topic(&self, topic: &str) -> Result<&ChannelInfo, LogError> {
        self.channel(topic).ok_or_else(|| LogError::TopicNotFound {
            path: self.path.clone(),
            topic: topic.to_string(),
            available: self.topics_list(),
        })
    }

    fn require(&self, c: &ChannelInfo, schema: &str, encoding: &str) -> Result<(), LogError> {
        if c.message_encoding == encoding && (schema.is_empty() || c.schema_name == schema) {
            return Ok(());
        }
        let expected = if schema.is_empty() {
            format!("message encoding {encoding:?}")
        } else {
            format!("schema {schema:?} with message encoding {encoding:?}")
        };
        Err(LogError::WrongSchema {
            path: self.path.clone(),
            topic: c.topic.clone(),
            expected,
            found: format!(
                "schema {:?} ({:?}) with message encoding {:?}",
                c.schema_name, c.schema_encoding, c.message_encoding
            ),
        })
    }

    /// The channels whose schema is `schema`, in channel order.
    fn channels_with_schema(&self, schema: &str) -> Vec<&ChannelInfo> {
        self.channels()
            .filter(|c| c.schema_name == schema)
            .collect()
    }

    /// The IMU channel: `topic` if given (it must carry `sensor_msgs/msg/Imu`
    /// in `cdr`), else the only channel whose schema is `sensor_msgs/msg/Imu`.
    pub fn imu_channel(&self, topic: Option<&str>) -> Result<&ChannelInfo, LogError> {
        let c = match topic {
            Some(topic) => self.find_topic(topic)?,
            None => {
                let found = self.channels_with_schema(IMU_SCHEMA_NAME);
                match found.as_slice() {
                    [] => {
                        return Err(LogError::NoImuTopic {
                            path: self.path.clone(),
                            available: self.topics_list(),
                        });
                    }
                    [one] => *one,
                    many => {
                        let names: Vec<&str> = many.iter().map(|c| c.topic.as_str()).collect();
                        return Err(LogError::AmbiguousImuTopic {
                            path: self.path.clone(),
                            candidates: names.join(", "),
                        });
                    }
                }
            }
        };
        self.require(c, IMU_SCHEMA_NAME, CDR_ENCODING)?;
        Ok(c)
    }

    /// The wheel channel: `topic` if given (it must carry
    /// `sensor_msgs/msg/JointState` in `cdr`); else [`WHEEL_TOPIC`]
    /// (`/joint_states`) when it carries JointState, else the only channel
    /// that does; `None` when no channel does (an IMU-only log).
    pub fn wheel_channel(&self, topic: Option<&str>) -> Result<Option<&ChannelInfo>, LogError> {
        let c = match topic {
            Some(topic) => self.find_topic(topic)?,
            None => {
                let found = self.channels_with_schema(JOINT_STATE_SCHEMA_NAME);
                match found.as_slice() {
                    [] => return Ok(None),
                    [one] => *one,
                    many => match many.iter().find(|c| c.topic == WHEEL_TOPIC) {
                        Some(c) => *c,
                        None => {
                            let names: Vec<&str> = many.iter().map(|c| c.topic.as_str()).collect();
                            return Err(LogError::AmbiguousWheelTopic {
                                path: self.path.clone(),
                                candidates: names.join(", "),
                            });
                        }
                    },
                }
            }
        };
        self.require(c, JOINT_STATE_SCHEMA_NAME, CDR_ENCODING)?;
        Ok(Some(c))
    }

    /// Wheel readings of the wheel channel (see [`Self::wheel_channel`];
    /// an error when there is none), in log-time order.
    pub fn wheels(&self, topic: Option<&str>) -> Result<WheelMessages<'_>, LogError> {
        let Some(channel) = self.wheel_channel(topic)? else {
            return Err(LogError::TopicNotFound {
                path: self.path.clone(),
                topic: WHEEL_TOPIC.to_string(),
                available: self.topics_list(),
            });
        };
        Ok(WheelMessages {
            cursor: MessageCursor::new(self, Some(vec![channel.id])),
        })
    }

    /// IMU readings ([`Self::imu_channel`] of `imu_topic`) and, when the file
    /// has one, wheel readings ([`Self::wheel_channel`] of `wheel_topic`),
    /// merged in log-time order in one pass.
    pub fn sensors(
        &self,
        imu_topic: Option<&str>,
        wheel_topic: Option<&str>,
    ) -> Result<SensorMessages<'_>, LogError> {
        let imu = self.imu_channel(imu_topic)?.id;
        let wheel = self.wheel_channel(wheel_topic)?.map(|c| c.id);
        let ids = std::iter::once(imu).chain(wheel).collect();
        Ok(SensorMessages {
            cursor: MessageCursor::new(self, Some(ids)),
            imu,
        })
    }

    /// Every message of every channel, in log-time order.
    pub fn messages(&self) -> MessageCursor<'_> {
        MessageCursor::new(self, None)
    }

    /// The messages of `topics`, in log-time order.
    pub fn messages_on(&self, topics: &[&str]) -> Result<MessageCursor<'_>, LogError> {
        let ids = topics
            .iter()
            .map(|t| self.find_topic(t).map(|c| c.id))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(MessageCursor::new(self, Some(ids)))
    }

    /// IMU readings of the IMU channel (see [`Self::imu_channel`]), in log-time order.
    pub fn imu(&self, topic: Option<&str>) -> Result<ImuMessages<'_>, LogError> {
        let channel = self.imu_channel(topic)?;
        Ok(ImuMessages {
            cursor: MessageCursor::new(self, Some(vec![channel.id])),
        })
    }

    /// The records of `R`'s channel ([`JsonRecord::TOPIC`]), which must carry
    /// schema [`JsonRecord::SCHEMA_NAME`] in `json`.
    pub fn records<R: JsonRecord>(&self) -> Result<JsonMessages<'_, R>, LogError> {
        let c = self.find_topic(R::TOPIC)?;
        self.require(c, R::SCHEMA_NAME, JSON_ENCODING)?;
        Ok(JsonMessages {
            cursor: MessageCursor::new(self, Some(vec![c.id])),
            _t: PhantomData,
        })
    }

    /// JSON messages of any `topic` with `json` encoding, parsed as `T`.
    pub fn json<T: DeserializeOwned>(&self, topic: &str) -> Result<JsonMessages<'_, T>, LogError> {
        let c = self.find_topic(topic)?;
        self.require(c, "", JSON_ENCODING)?;
        Ok(JsonMessages {
            cursor: MessageCursor::new(self, Some(vec![c.id])),
            _t: PhantomData,
        })
    }

    fn ctx(&self) -> Ctx<'_> {
        Ctx {
            file: &self.file,
            path: &self.path,
            file_len: self.file_len,
            options: &self.options,
        }
    }
}

/// One message, borrowed from the reader's current chunk.
#[derive(Debug, Clone, Copy)]
pub struct MessageRef<'a> {
    /// Its channel.
    pub channel: &'a ChannelInfo,
    /// Log time, ns.
    pub log_time: u64,
    /// Publish time, ns.
    pub publish_time: u64,
    /// Sequence number.
    pub sequence: u32,
    /// The encoded message.
    pub data: &'a [u8],
    /// Where it is in the file.
    pub location: RecordLocation,
}

/// Streams messages in log-time order, one chunk (or the few chunks that
/// overlap in time) in memory. Call [`Self::next_message`] until `None`; after
/// an error it returns `None`.
pub struct MessageCursor<'r> {
    reader: &'r LogReader,
    wanted: Option<Vec<u16>>,
    next_segment: usize,
    slots: Vec<DecodedSegment>,
    free: Vec<usize>,
    /// Head of each loaded segment: (log time, file offset, entry index, slot).
    heap: BinaryHeap<Reverse<(u64, u64, usize, usize)>>,
    release: Option<usize>,
    done: bool,
}

impl<'r> MessageCursor<'r> {
    fn new(reader: &'r LogReader, wanted: Option<Vec<u16>>) -> Self {
        Self {
            reader,
            wanted,
            next_segment: 0,
            slots: Vec::new(),
            free: Vec::new(),
            heap: BinaryHeap::new(),
            release: None,
            done: false,
        }
    }

    fn load(&mut self, index: usize) -> Result<(), LogError> {
        let seg = &self.reader.segments[index];
        if let (Some(wanted), Some(has)) = (&self.wanted, &seg.channels)
            && !has.iter().any(|c| wanted.contains(c))
        {
            return Ok(());
        }
        let slot = self.free.pop().unwrap_or_else(|| {
            self.slots.push(DecodedSegment::default());
            self.slots.len() - 1
        });
        let out = &mut self.slots[slot];
        if let Err(e) = decode_segment(&self.reader.ctx(), seg, self.wanted.as_deref(), out, None) {
            self.free.push(slot);
            return Err(e);
        }
        match out.entries.first() {
            Some(first) => self
                .heap
                .push(Reverse((first.log_time, out.offset, 0, slot))),
            None => self.free.push(slot),
        }
        Ok(())
    }

    /// The next message, or `None` at the end (or after an error).
    pub fn next_message(&mut self) -> Option<Result<MessageRef<'_>, LogError>> {
        if let Some(slot) = self.release.take() {
            self.free.push(slot);
        }
        if self.done {
            return None;
        }
        let segments = &self.reader.segments;
        while self.next_segment < segments.len()
            && self
                .heap
                .peek()
                .is_none_or(|Reverse((t, ..))| segments[self.next_segment].start_time <= *t)
        {
            let index = self.next_segment;
            self.next_segment += 1;
            if let Err(e) = self.load(index) {
                self.done = true;
                return Some(Err(e));
            }
        }
        let Some(Reverse((_, _, index, slot))) = self.heap.pop() else {
            self.done = true;
            return None;
        };
        let seg = &mut self.slots[slot];
        let entry = seg.entries[index];
        if let Some(next) = seg.entries.get(index + 1) {
            self.heap
                .push(Reverse((next.log_time, seg.offset, index + 1, slot)));
        } else {
            self.release = Some(slot);
        }
        let location = RecordLocation {
            offset: seg.offset,
            in_chunk: entry.in_chunk,
        };
        let Some(channel) = self.reader.channels.get(&entry.channel_id) else {
            self.done = true;
            return Some(Err(LogError::Corrupt {
                path: self.reader.path.clone(),
                location,
                detail: format!(
                    "message on channel id {}, which no channel record defines",
                    entry.channel_id
                ),
            }));
        };
        let seg = &self.slots[slot];
        Some(Ok(MessageRef {
            channel,
            log_time: entry.log_time,
            publish_time: entry.publish_time,
            sequence: entry.sequence,
            data: &seg.data[entry.start..entry.start + entry.len],
            location,
        }))
    }
}

/// An IMU reading decoded from `sensor_msgs/msg/Imu`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuRecord {
    /// `header.stamp`, ns: when the sample was taken (see [`LogReader`]).
    pub timestamp_ns: u64,
    /// MCAP log time, ns: when it was recorded.
    pub log_time_ns: u64,
    /// `linear_acceleration` x, y, z, m/s².
    pub accel: [f64; 3],
    /// `angular_velocity` x, y, z, rad/s.
    pub gyro: [f64; 3],
    /// `linear_acceleration_covariance[0]` is not -1 (the ROS convention
    /// for "this part has no measurement").
    pub accel_valid: bool,
    /// `angular_velocity_covariance[0]` is not -1.
    pub gyro_valid: bool,
}

fn imu_of(path: &Path, m: &MessageRef<'_>) -> Result<ImuRecord, LogError> {
    let imu = decode_imu(m.data).map_err(|error| LogError::Cdr {
        path: path.to_path_buf(),
        topic: m.channel.topic.clone(),
        location: m.location,
        log_time_ns: m.log_time,
        error,
    })?;
    let timestamp_ns = imu.stamp.to_ns().ok_or_else(|| LogError::BadStamp {
        path: path.to_path_buf(),
        topic: m.channel.topic.clone(),
        location: m.location,
        sec: imu.stamp.sec,
        nanosec: imu.stamp.nanosec,
    })?;
    Ok(ImuRecord {
        timestamp_ns,
        log_time_ns: m.log_time,
        accel: imu.linear_acceleration,
        gyro: imu.angular_velocity,
        accel_valid: imu.linear_acceleration_covariance[0] != -1.0,
        gyro_valid: imu.angular_velocity_covariance[0] != -1.0,
    })
}

fn wheel_of(path: &Path, m: &MessageRef<'_>) -> Result<WheelRecord, LogError> {
    let js = decode_joint_state(m.data).map_err(|error| LogError::Cdr {
        path: path.to_path_buf(),
        topic: m.channel.topic.clone(),
        location: m.location,
        log_time_ns: m.log_time,
        error,
    })?;
    let timestamp_ns = js.stamp.to_ns().ok_or_else(|| LogError::BadStamp {
        path: path.to_path_buf(),
        topic: m.channel.topic.clone(),
        location: m.location,
        sec: js.stamp.sec,
        nanosec: js.stamp.nanosec,
    })?;
    wheel_record(&js, timestamp_ns, m.log_time).map_err(|error| LogError::Wheel {
        path: path.to_path_buf(),
        topic: m.channel.topic.clone(),
        location: m.location,
        log_time_ns: m.log_time,
        error,
    })
}

/// Iterator over the wheel readings of one channel ([`LogReader::wheels`]).
///
/// A message that does not decode or is not a wheel reading
/// ([`LogError::Cdr`], [`LogError::BadStamp`], [`LogError::Wheel`]) is one
/// `Err` item and the stream goes on; damage to the file ends it.
pub struct WheelMessages<'r> {
    cursor: MessageCursor<'r>,
}

impl Iterator for WheelMessages<'_> {
    type Item = Result<WheelRecord, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        let path = &self.cursor.reader.path;
        Some(match self.cursor.next_message()? {
            Ok(m) => wheel_of(path, &m),
            Err(e) => Err(e),
        })
    }
}

/// One record of [`SensorMessages`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorRecord {
    /// An IMU reading.
    Imu(ImuRecord),
    /// A wheel reading.
    Wheel(WheelRecord),
}

impl SensorRecord {
    /// Its MCAP log time, ns.
    pub fn log_time_ns(&self) -> u64 {
        match self {
            SensorRecord::Imu(r) => r.log_time_ns,
            SensorRecord::Wheel(r) => r.log_time_ns,
        }
    }
}

/// IMU and wheel readings merged in log-time order ([`LogReader::sensors`]);
/// bad messages are `Err` items as in [`ImuMessages`] and [`WheelMessages`]
/// (the error names the topic), damage to the file ends the stream.
pub struct SensorMessages<'r> {
    cursor: MessageCursor<'r>,
    imu: u16,
}

impl Iterator for SensorMessages<'_> {
    type Item = Result<SensorRecord, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        let path = &self.cursor.reader.path;
        let imu = self.imu;
        Some(match self.cursor.next_message()? {
            Ok(m) if m.channel.id == imu => imu_of(path, &m).map(SensorRecord::Imu),
            Ok(m) => wheel_of(path, &m).map(SensorRecord::Wheel),
            Err(e) => Err(e),
        })
    }
}

/// Iterator over the IMU readings of one channel ([`LogReader::imu`]).
///
/// A message that does not decode ([`LogError::Cdr`], [`LogError::BadStamp`])
/// is one `Err` item and the stream goes on, so a caller may count and skip
/// it; damage to the file itself ([`LogError::Corrupt`], [`LogError::Io`])
/// ends the stream.
pub struct ImuMessages<'r> {
    cursor: MessageCursor<'r>,
}

impl Iterator for ImuMessages<'_> {
    type Item = Result<ImuRecord, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        let path = &self.cursor.reader.path;
        Some(match self.cursor.next_message()? {
            Ok(m) => imu_of(path, &m),
            Err(e) => Err(e),
        })
    }
}

/// Iterator over the JSON records of one channel: `(log time ns, record)`.
///
/// A message that does not parse ([`LogError::Json`]) is one `Err` item and
/// the stream goes on; damage to the file ends it.
pub struct JsonMessages<'r, T> {
    cursor: MessageCursor<'r>,
    _t: PhantomData<fn() -> T>,
}

impl<T: DeserializeOwned> Iterator for JsonMessages<'_, T> {
    type Item = Result<(u64, T), LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        let path = &self.cursor.reader.path;
        let m = match self.cursor.next_message()? {
            Ok(m) => m,
            Err(e) => return Some(Err(e)),
        };
        Some(
            serde_json::from_slice(m.data)
                .map(|record| (m.log_time, record))
                .map_err(|e| LogError::Json {
                    path: path.clone(),
                    topic: m.channel.topic.clone(),
                    location: m.location,
                    log_time_ns: m.log_time,
                    detail: e.to_string(),
                }),
        )
    }
}
