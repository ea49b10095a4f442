//! `terraind.toml`: every option of the daemon, with its default, as plain
//! data (serde, unknown fields refused). The committed `terraind.toml` at the
//! repository root lists them all and is tested to parse; every option also
//! has a command-line flag, which overrides the file.
//!
//! ```
//! let cfg = terrain_daemon::Config::from_toml_str(r#"
//! model = "models/default.json"
//! [wait]
//! strategy = "busy-poll"
//! "#).unwrap();
//! assert_eq!(cfg.wait.strategy, terrain_daemon::WaitStrategy::BusyPoll);
//! assert_eq!(cfg.services.imu, "terrain/imu");
//! cfg.validate().unwrap();
//! ```

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::Error;

/// The whole configuration. See the field types for the defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The model file (`terraind train --out`). Required to run the daemon.
    pub model: Option<PathBuf>,
    /// iceoryx2 service names.
    pub services: ServiceNames,
    /// iceoryx2 service limits.
    pub limits: ServiceLimits,
    /// How the daemon waits for IMU samples.
    pub wait: WaitConfig,
    /// Sample checks.
    pub ingest: IngestConfig,
    /// The wheel service.
    pub wheel: WheelConfig,
    /// MCAP recording.
    pub record: RecordConfig,
    /// Period of the `Status` message, ms (default 1000).
    pub status_period_ms: u64,
    /// Log filter for `tracing` (`RUST_LOG` syntax; the `RUST_LOG` environment
    /// variable wins when set). Default `info`.
    pub log: String,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            model: None,
            services: ServiceNames::default(),
            limits: ServiceLimits::default(),
            wait: WaitConfig::default(),
            ingest: IngestConfig::default(),
            wheel: WheelConfig::default(),
            record: RecordConfig::default(),
            status_period_ms: 1000,
            log: "info".to_string(),
        }
    }
}

/// iceoryx2 service names (defaults from `terrain_msgs`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServiceNames {
    /// IMU samples in (default `terrain/imu`).
    pub imu: String,
    /// Event service of IMU publishers (default `terrain/imu/event`).
    pub imu_event: String,
    /// Estimates out (default `terrain/estimate`).
    pub estimate: String,
    /// Event service notified after each estimate (default `terrain/estimate/event`).
    pub estimate_event: String,
    /// Status out (default `terrain/status`).
    pub status: String,
    /// Event service notified after each status (default `terrain/status/event`).
    pub status_event: String,
    /// Wheel readings in (default `terrain/wheel`; see [`WheelConfig`]).
    pub wheel: String,
    /// Event service of wheel publishers (default `terrain/wheel/event`).
    pub wheel_event: String,
    /// Start even when another daemon already publishes on the estimate
    /// service (default false: the second one exits with an error naming the
    /// first, since clients would otherwise receive every estimate twice).
    pub allow_second_instance: bool,
}

impl Default for ServiceNames {
    fn default() -> Self {
        ServiceNames {
            imu: terrain_msgs::IMU_SERVICE.to_string(),
            imu_event: terrain_msgs::IMU_EVENT_SERVICE.to_string(),
            estimate: terrain_msgs::ESTIMATE_SERVICE.to_string(),
            estimate_event: terrain_msgs::ESTIMATE_EVENT_SERVICE.to_string(),
            status: terrain_msgs::STATUS_SERVICE.to_string(),
            status_event: terrain_msgs::STATUS_EVENT_SERVICE.to_string(),
            wheel: terrain_msgs::WHEEL_SERVICE.to_string(),
            wheel_event: terrain_msgs::WHEEL_EVENT_SERVICE.to_string(),
            allow_second_instance: false,
        }
    }
}

impl ServiceNames {
    /// Derives all eight names from one base (`<base>/imu`, `<base>/imu/event`, …),
    /// as tests and benchmarks do to stay apart.
    pub fn with_base(base: &str) -> Self {
        ServiceNames {
            imu: format!("{base}/imu"),
            imu_event: format!("{base}/imu/event"),
            estimate: format!("{base}/estimate"),
            estimate_event: format!("{base}/estimate/event"),
            status: format!("{base}/status"),
            status_event: format!("{base}/status/event"),
            wheel: format!("{base}/wheel"),
            wheel_event: format!("{base}/wheel/event"),
            allow_second_instance: false,
        }
    }
}

/// Limits of the services the daemon creates. iceoryx2 fixes them at
/// creation: a client that opens a service must ask for no more than these.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServiceLimits {
    /// Buffer of the daemon's IMU subscriber, samples (default 2048: 2 s at
    /// 1 kHz, so a daemon stalled by the scheduler loses nothing). When it
    /// overflows the oldest samples are dropped (safe overflow), never the
    /// publisher blocked; the loss shows as `fault_seq_lost`.
    pub imu_buffer: usize,
    /// Publishers on the IMU service (default 4: the IMU process, a restarted
    /// one whose dead predecessor is not yet cleaned, and tools).
    pub imu_max_publishers: usize,
    /// Subscribers on the IMU service (default 4: the daemon and monitors).
    pub imu_max_subscribers: usize,
    /// Estimates kept for late-joining subscribers (default 8).
    pub estimate_history: usize,
    /// Largest buffer a subscriber of estimates or status may ask for (default 64).
    pub subscriber_buffer: usize,
    /// Subscribers on the estimate and status services (default 16).
    pub max_subscribers: usize,
    /// Nodes per service (default 32).
    pub max_nodes: usize,
}

impl Default for ServiceLimits {
    fn default() -> Self {
        ServiceLimits {
            imu_buffer: 2048,
            imu_max_publishers: 4,
            imu_max_subscribers: 4,
            estimate_history: 8,
            subscriber_buffer: 64,
            max_subscribers: 16,
            max_nodes: 32,
        }
    }
}

/// How the daemon waits for samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum WaitStrategy {
    /// Spin on `receive()`: lowest latency, one core at 100 %.
    BusyPoll,
    /// Poll, sleeping [`WaitConfig::sleep_us`] when nothing came.
    Sleep,
    /// Block in a WaitSet on the IMU event service; publishers notify after
    /// each send. A fallback tick ([`WaitConfig::fallback_ms`]) also polls, for
    /// publishers that do not notify.
    Event,
}

impl std::str::FromStr for WaitStrategy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "busy-poll" | "busy" => Ok(WaitStrategy::BusyPoll),
            "sleep" => Ok(WaitStrategy::Sleep),
            "event" => Ok(WaitStrategy::Event),
            other => Err(format!(
                "{other:?} is not a wait strategy (busy-poll, sleep, event)"
            )),
        }
    }
}

impl std::fmt::Display for WaitStrategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            WaitStrategy::BusyPoll => "busy-poll",
            WaitStrategy::Sleep => "sleep",
            WaitStrategy::Event => "event",
        })
    }
}

/// Waiting for samples.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WaitConfig {
    /// The strategy (default `event`: on the 2-vCPU test machine, publish of
    /// the window-completing sample → estimate received took p50 23 µs /
    /// p99 58 µs with a polling client (76 / 214 µs when the client blocks
    /// on the estimate event too), against 4 / 6 µs for `busy-poll`, which
    /// costs a whole core, and 287 / 437 µs for `sleep`; `e2e_latency`
    /// in `benches/`).
    pub strategy: WaitStrategy,
    /// Sleep of the `sleep` strategy when nothing came, µs (default 200).
    pub sleep_us: u64,
    /// Fallback poll tick of the `event` strategy, ms (default 10).
    pub fallback_ms: u64,
}

impl Default for WaitConfig {
    fn default() -> Self {
        WaitConfig {
            strategy: WaitStrategy::Event,
            sleep_us: 200,
            fallback_ms: 10,
        }
    }
}

/// Sample checks ([`crate::SampleChecker`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IngestConfig {
    /// Largest relative deviation of the measured sample period from the
    /// model's before `fault_rate_drift` counts (default 0.05).
    pub drift_tolerance: f64,
    /// Gap-free sample intervals averaged per drift check (default 500).
    pub drift_samples: u32,
    /// Consecutive samples earlier than the last accepted one after which
    /// their clock is taken as a new time base (a restarted publisher);
    /// before that they are rejected (default 8).
    pub resync_after: u32,
    /// A gap longer than this also resets the Bayes filter, s (default 5).
    pub filter_reset_after_s: f64,
}

impl Default for IngestConfig {
    fn default() -> Self {
        IngestConfig {
            drift_tolerance: 0.05,
            drift_samples: 500,
            resync_after: 8,
            filter_reset_after_s: 5.0,
        }
    }
}

/// When the daemon subscribes to the wheel service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum WheelMode {
    /// When the model uses wheel data (default); see [`subscribe_wheel`].
    Auto,
    /// Always (to record the wheel stream with an IMU-only model).
    On,
    /// Never.
    Off,
}

impl std::str::FromStr for WheelMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(WheelMode::Auto),
            "on" => Ok(WheelMode::On),
            "off" => Ok(WheelMode::Off),
            other => Err(format!("{other:?} is not a wheel mode (auto, on, off)")),
        }
    }
}

impl std::fmt::Display for WheelMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            WheelMode::Auto => "auto",
            WheelMode::On => "on",
            WheelMode::Off => "off",
        })
    }
}

/// The rule of [`WheelConfig::enabled`]: whether the daemon subscribes to the
/// wheel service, given whether the model needs wheel data.
pub fn subscribe_wheel(mode: WheelMode, model_needs_wheel: bool) -> bool {
    match mode {
        WheelMode::Auto => model_needs_wheel,
        WheelMode::On => true,
        WheelMode::Off => false,
    }
}

/// The wheel service (`terrain_msgs::WheelState`; names in [`ServiceNames`]).
/// A wheel stream that is absent, stops or fails never holds up the IMU
/// path: the daemon drains it without blocking on every wake-up.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelConfig {
    /// `auto` (default): subscribe when the model uses wheel data; `on`:
    /// always (the readings are recorded and given to the engine); `off`.
    pub enabled: WheelMode,
    /// Buffer of the daemon's wheel subscriber, readings (default 256: 2.5 s
    /// at 100 Hz, the fastest wheel service expected). Overflow drops the
    /// oldest (counted by `seq`), never blocks the wheel process.
    pub buffer: usize,
    /// Publishers on the wheel service (default 2: the wheel process and a
    /// restarted one whose dead predecessor is not yet cleaned).
    pub max_publishers: usize,
}

impl Default for WheelConfig {
    fn default() -> Self {
        WheelConfig {
            enabled: WheelMode::Auto,
            buffer: 256,
            max_publishers: 2,
        }
    }
}

/// Chunk compression of recordings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Compression {
    /// zstd (default).
    Zstd,
    /// lz4.
    Lz4,
    /// None.
    None,
}

impl std::str::FromStr for Compression {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "zstd" => Ok(Compression::Zstd),
            "lz4" => Ok(Compression::Lz4),
            "none" => Ok(Compression::None),
            other => Err(format!("{other:?} is not a compression (zstd, lz4, none)")),
        }
    }
}

impl From<Compression> for terrain_log::Compression {
    fn from(c: Compression) -> Self {
        match c {
            Compression::Zstd => terrain_log::Compression::Zstd,
            Compression::Lz4 => terrain_log::Compression::Lz4,
            Compression::None => terrain_log::Compression::None,
        }
    }
}

/// MCAP recording of the daemon.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordConfig {
    /// Directory of the recordings; created if missing. No recording when absent.
    pub dir: Option<PathBuf>,
    /// File name prefix (`<prefix>_<UTC time>_<seq>.mcap`, default `terraind`).
    pub prefix: String,
    /// Start a new file after this many MiB; 0: never (default 1024).
    pub rotate_mb: u64,
    /// Start a new file after this many seconds of log time; 0: never (default 3600).
    pub rotate_s: u64,
    /// Close the open chunk at least this often, ms: a crash (SIGKILL, power
    /// loss after the page cache is written) loses at most about this much
    /// (default 200). Each close costs a chunk record and its index entry
    /// (about 100 bytes) and a `write` syscall; 200 ms keeps that under
    /// 1 KiB/s. `terraind log recover` turns the killed file into a finished one.
    pub flush_ms: u64,
    /// Uncompressed chunk size, KiB (default 1024).
    pub chunk_kb: u64,
    /// Chunk compression (default zstd).
    pub compression: Compression,
    /// Recorder queue capacity, items (default 8192: 80 s at 100 Hz). A full
    /// queue drops the item and counts it, never delays an estimate.
    pub queue_capacity: usize,
    /// Record IMU samples (default true).
    pub imu: bool,
    /// Record wheel readings on `/joint_states`, when subscribed (default true).
    pub wheel: bool,
    /// Record window features (default true).
    pub features: bool,
    /// Record estimates (default true).
    pub estimates: bool,
    /// Record status (default true).
    pub status: bool,
}

impl Default for RecordConfig {
    fn default() -> Self {
        RecordConfig {
            dir: None,
            prefix: "terraind".to_string(),
            rotate_mb: 1024,
            rotate_s: 3600,
            flush_ms: 200,
            chunk_kb: 1024,
            compression: Compression::Zstd,
            queue_capacity: 8192,
            imu: true,
            wheel: true,
            features: true,
            estimates: true,
            status: true,
        }
    }
}

impl RecordConfig {
    /// The writer parameters (without checking them).
    pub fn writer_params(&self, dir: &Path) -> terrain_log::LogWriterParams {
        terrain_log::LogWriterParams {
            dir: dir.to_path_buf(),
            prefix: self.prefix.clone(),
            rotate_bytes: (self.rotate_mb > 0).then(|| self.rotate_mb.saturating_mul(1 << 20)),
            rotate_after: (self.rotate_s > 0).then(|| Duration::from_secs(self.rotate_s)),
            flush_interval: Duration::from_millis(self.flush_ms),
            chunk_bytes: self.chunk_kb.saturating_mul(1024),
            compression: self.compression.into(),
            ..terrain_log::LogWriterParams::default()
        }
    }

    /// The recorder parameters.
    pub fn recorder_params(&self) -> terrain_log::RecorderParams {
        terrain_log::RecorderParams {
            capacity: self.queue_capacity,
            ..terrain_log::RecorderParams::default()
        }
    }
}

fn invalid(field: &'static str, reason: String) -> Error {
    Error::Config { field, reason }
}

fn check_range<T: PartialOrd + std::fmt::Display>(
    field: &'static str,
    v: T,
    lo: T,
    hi: T,
    unit: &str,
) -> Result<(), Error> {
    if v < lo || v > hi {
        return Err(invalid(field, format!("{v} must be in {lo}..={hi}{unit}")));
    }
    Ok(())
}

impl Config {
    /// Parses TOML text (without validating it).
    pub fn from_toml_str(text: &str) -> Result<Config, toml::de::Error> {
        toml::from_str(text)
    }

    /// Reads and parses a TOML file (without validating it).
    pub fn load(path: &Path) -> Result<Config, Error> {
        let text = terrain_eval::input_file::read_regular_to_string(path).map_err(|e| {
            Error::ConfigFile {
                path: path.to_path_buf(),
                detail: e.to_string(),
            }
        })?;
        Config::from_toml_str(&text).map_err(|e| Error::ConfigFile {
            path: path.to_path_buf(),
            detail: e.to_string().trim_end().to_string(),
        })
    }

    /// Checks every value; the error names the field as in the file.
    pub fn validate(&self) -> Result<(), Error> {
        let s = &self.services;
        let names: [(&'static str, &str); 8] = [
            ("services.imu", &s.imu),
            ("services.imu_event", &s.imu_event),
            ("services.estimate", &s.estimate),
            ("services.estimate_event", &s.estimate_event),
            ("services.status", &s.status),
            ("services.status_event", &s.status_event),
            ("services.wheel", &s.wheel),
            ("services.wheel_event", &s.wheel_event),
        ];
        for (i, (field, name)) in names.iter().enumerate() {
            if iceoryx2::prelude::ServiceName::new(name).is_err() {
                return Err(invalid(
                    field,
                    format!("{name:?} is not a valid iceoryx2 service name"),
                ));
            }
            if let Some((other, _)) = names[..i].iter().find(|(_, n)| n == name) {
                return Err(invalid(field, format!("{name:?} is also {other}")));
            }
        }
        let l = &self.limits;
        check_range("limits.imu_buffer", l.imu_buffer, 16, 1 << 16, " samples")?;
        check_range("limits.imu_max_publishers", l.imu_max_publishers, 1, 64, "")?;
        check_range(
            "limits.imu_max_subscribers",
            l.imu_max_subscribers,
            1,
            64,
            "",
        )?;
        check_range("limits.estimate_history", l.estimate_history, 0, 1024, "")?;
        check_range("limits.subscriber_buffer", l.subscriber_buffer, 1, 4096, "")?;
        check_range("limits.max_subscribers", l.max_subscribers, 1, 256, "")?;
        check_range("limits.max_nodes", l.max_nodes, 2, 1024, "")?;
        if l.estimate_history > l.subscriber_buffer {
            return Err(invalid(
                "limits.estimate_history",
                format!(
                    "{} is larger than limits.subscriber_buffer {}, so late joiners could not take it",
                    l.estimate_history, l.subscriber_buffer
                ),
            ));
        }
        check_range("wheel.buffer", self.wheel.buffer, 2, 1 << 16, " readings")?;
        check_range("wheel.max_publishers", self.wheel.max_publishers, 1, 64, "")?;
        let w = &self.wait;
        check_range("wait.sleep_us", w.sleep_us, 1, 100_000, " µs")?;
        check_range("wait.fallback_ms", w.fallback_ms, 1, 1000, " ms")?;
        let g = &self.ingest;
        if !(g.drift_tolerance.is_finite() && g.drift_tolerance > 0.0 && g.drift_tolerance < 1.0) {
            return Err(invalid(
                "ingest.drift_tolerance",
                format!("{} must be in (0, 1)", g.drift_tolerance),
            ));
        }
        check_range("ingest.drift_samples", g.drift_samples, 10, 1_000_000, "")?;
        check_range("ingest.resync_after", g.resync_after, 1, 1_000_000, "")?;
        if !(g.filter_reset_after_s.is_finite() && g.filter_reset_after_s > 0.0) {
            return Err(invalid(
                "ingest.filter_reset_after_s",
                format!(
                    "{} must be a positive number of seconds",
                    g.filter_reset_after_s
                ),
            ));
        }
        check_range("status_period_ms", self.status_period_ms, 10, 60_000, " ms")?;
        if self.log.trim().is_empty() {
            return Err(invalid("log", "is empty (use e.g. \"info\")".to_string()));
        }
        let r = &self.record;
        check_range(
            "record.queue_capacity",
            r.queue_capacity,
            16,
            1 << 24,
            " items",
        )?;
        check_range("record.chunk_kb", r.chunk_kb, 1, 64 << 10, " KiB")?;
        check_range("record.flush_ms", r.flush_ms, 1, 60_000, " ms")?;
        if r.rotate_mb != 0 && r.rotate_mb > 1 << 20 {
            return Err(invalid(
                "record.rotate_mb",
                format!(
                    "{} must be at most 1048576 (1 TiB), or 0 for never",
                    r.rotate_mb
                ),
            ));
        }
        if r.rotate_s != 0 && r.rotate_s < 1 {
            return Err(invalid(
                "record.rotate_s",
                format!("{} must be ≥ 1", r.rotate_s),
            ));
        }
        // The writer's own rules (prefix, sizes) with its messages.
        let dir = r.dir.clone().unwrap_or_else(|| PathBuf::from("."));
        r.writer_params(&dir).validate().map_err(|e| match e {
            terrain_log::LogError::InvalidParams { field, reason } => Error::Config {
                field: match field {
                    "prefix" => "record.prefix",
                    "chunk_bytes" => "record.chunk_kb",
                    "rotate_bytes" => "record.rotate_mb",
                    "rotate_after" => "record.rotate_s",
                    "flush_interval" => "record.flush_ms",
                    _ => "record",
                },
                reason,
            },
            other => Error::Config {
                field: "record",
                reason: other.to_string(),
            },
        })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn field_of(text: &str) -> &'static str {
        let cfg = Config::from_toml_str(text).unwrap();
        match cfg.validate() {
            Err(Error::Config { field, .. }) => field,
            other => panic!("{text}: {other:?}"),
        }
    }

    #[test]
    fn defaults_are_valid_and_empty_file_is_default() {
        Config::default().validate().unwrap();
        assert_eq!(Config::from_toml_str("").unwrap(), Config::default());
    }

    #[test]
    fn unknown_fields_are_refused_with_their_name() {
        let e = Config::from_toml_str("[wait]\nstrategy = \"event\"\nsleep = 3\n").unwrap_err();
        assert!(e.to_string().contains("sleep"), "{e}");
        let e = Config::from_toml_str("modle = \"m.json\"\n").unwrap_err();
        assert!(e.to_string().contains("modle"), "{e}");
        let e = Config::from_toml_str("[wait]\nstrategy = \"spin\"\n").unwrap_err();
        assert!(e.to_string().contains("spin"), "{e}");
    }

    #[test]
    fn every_rule_names_its_field() {
        let cases = [
            ("[services]\nimu = \"\"", "services.imu"),
            ("[services]\nstatus = \"terrain/imu\"", "services.status"),
            ("[limits]\nimu_buffer = 4", "limits.imu_buffer"),
            (
                "[limits]\nimu_max_publishers = 0",
                "limits.imu_max_publishers",
            ),
            (
                "[limits]\nimu_max_subscribers = 0",
                "limits.imu_max_subscribers",
            ),
            (
                "[limits]\nestimate_history = 2000",
                "limits.estimate_history",
            ),
            ("[limits]\nestimate_history = 65", "limits.estimate_history"),
            (
                "[limits]\nsubscriber_buffer = 0",
                "limits.subscriber_buffer",
            ),
            ("[limits]\nmax_subscribers = 0", "limits.max_subscribers"),
            ("[limits]\nmax_nodes = 1", "limits.max_nodes"),
            ("[wait]\nsleep_us = 0", "wait.sleep_us"),
            ("[wait]\nfallback_ms = 0", "wait.fallback_ms"),
            ("[ingest]\ndrift_tolerance = 0.0", "ingest.drift_tolerance"),
            ("[ingest]\ndrift_tolerance = nan", "ingest.drift_tolerance"),
            ("[ingest]\ndrift_samples = 2", "ingest.drift_samples"),
            ("[ingest]\nresync_after = 0", "ingest.resync_after"),
            (
                "[ingest]\nfilter_reset_after_s = -1.0",
                "ingest.filter_reset_after_s",
            ),
            ("status_period_ms = 1", "status_period_ms"),
            ("log = \" \"", "log"),
            ("[record]\nqueue_capacity = 1", "record.queue_capacity"),
            ("[record]\nchunk_kb = 0", "record.chunk_kb"),
            ("[record]\nflush_ms = 0", "record.flush_ms"),
            ("[record]\nrotate_mb = 2000000", "record.rotate_mb"),
            ("[record]\nrotate_mb = 0\nprefix = \"a/b\"", "record.prefix"),
            ("[services]\nwheel = \"terrain/imu\"", "services.wheel"),
            ("[services]\nwheel_event = \"\"", "services.wheel_event"),
            ("[wheel]\nbuffer = 1", "wheel.buffer"),
            ("[wheel]\nmax_publishers = 0", "wheel.max_publishers"),
        ];
        for (text, field) in cases {
            assert_eq!(field_of(text), field, "{text}");
        }
    }

    #[test]
    fn the_wheel_rule_and_its_mode_names() {
        for needs in [false, true] {
            assert_eq!(subscribe_wheel(WheelMode::Auto, needs), needs);
            assert!(subscribe_wheel(WheelMode::On, needs));
            assert!(!subscribe_wheel(WheelMode::Off, needs));
        }
        let cfg = Config::from_toml_str("[wheel]\nenabled = \"on\"\n").unwrap();
        assert_eq!(cfg.wheel.enabled, WheelMode::On);
        assert_eq!(Config::default().wheel.enabled, WheelMode::Auto);
        let e = Config::from_toml_str("[wheel]\nenabled = \"yes\"\n").unwrap_err();
        assert!(e.to_string().contains("yes"), "{e}");
        for m in [WheelMode::Auto, WheelMode::On, WheelMode::Off] {
            assert_eq!(m.to_string().parse::<WheelMode>(), Ok(m));
        }
        let names = ServiceNames::with_base("t/1");
        assert_eq!(
            (names.wheel.as_str(), names.wheel_event.as_str()),
            ("t/1/wheel", "t/1/wheel/event")
        );
    }

    #[test]
    fn record_params_follow_the_config() {
        let r = RecordConfig {
            rotate_mb: 0,
            rotate_s: 60,
            ..RecordConfig::default()
        };
        let p = r.writer_params(Path::new("/tmp"));
        assert_eq!(p.rotate_bytes, None);
        assert_eq!(p.rotate_after, Some(Duration::from_secs(60)));
        assert_eq!(p.chunk_bytes, 1 << 20);
        assert_eq!(r.recorder_params().capacity, 8192);
    }
}
