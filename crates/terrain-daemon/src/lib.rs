//! The terrain daemon as a library: configuration, sample checks, the
//! engine pipeline, iceoryx2 services, recording, the daemon loop and
//! replay. The `terraind` binary is a thin command line over it; the
//! integration tests and the benchmarks run the same code.
//!
//! ```text
//! IMU process ──iceoryx2 "terrain/imu" (ImuSample)──▶ ingest ──▶ engine ──▶ "terrain/estimate" (TerrainEstimate)
//! wheel process ─"terrain/wheel" (WheelState)──────────┤  (merge)   │
//!                                                       └──SPSC──▶ recorder ──▶ MCAP (imu, joint_states, features, estimate, status)
//! ```
//!
//! - [`config`]: `terraind.toml` ([`Config`]), validated with errors that name the field.
//! - [`ingest`]: [`SampleChecker`], the per-sample checks of DESIGN.md (NaN/Inf,
//!   time backwards, duplicates, gaps, rate drift, flags) and their fault
//!   counters, re-exported from `terrain_dsp` (the batch tools run them too).
//! - [`pipeline`]: [`Pipeline`], `terrain_filter::Engine` (checks included), producing
//!   `terrain_msgs::TerrainEstimate`s; the daemon and replay run this one type,
//!   so a replay of a live recording reproduces the live estimates exactly.
//! - [`services`]: the iceoryx2 services with deliberate limits, and small
//!   publisher/subscriber helpers for clients, tests and benchmarks.
//! - [`wheel_merge`]: [`wheel_merge::WheelMerge`], when a wheel-service
//!   reading reaches the engine relative to the IMU samples (live and replay).
//! - [`recording`]: what the daemon queues for `terrain_log::Recorder` and how
//!   it becomes MCAP messages.
//! - [`daemon`]: [`Daemon`], ingest → engine → publish → record, with the
//!   wait strategies and the 1 Hz `Status`.
//! - [`replay`]: `terraind --replay`: CSV, our MCAP logs and rosbag2 bags
//!   through the same pipeline, to CSV, MCAP or a timeline.
//!
//! Units: timestamps ns (the IMU's clock), accelerations m/s², angular rates rad/s.
//! Class indices index the model's `class_names`.
//!
//! **Recorded times.** The daemon records each IMU message with `header.stamp`
//! = the sample's timestamp and MCAP log time = when the daemon received it
//! (wall clock, never decreasing), as rosbag2 does. Log time therefore keeps
//! the arrival order, faulty samples included, and replay feeds the engine in
//! exactly that order. Features and estimates are logged at the log time of
//! the sample that completed their window. Wheel readings (`/joint_states`)
//! get their receive time on the same never-decreasing clock, so the log
//! also keeps how they interleaved with the IMU samples, and replay (through
//! the same [`wheel_merge`] rule) gives the engine what it got live.

#![deny(missing_docs)]

pub mod config;
pub mod daemon;
mod error;
pub mod ingest;
pub mod pipeline;
pub mod recording;
pub mod replay;
pub mod services;
pub mod wheel_merge;

pub use config::{Config, WaitStrategy, WheelMode};
pub use daemon::{Daemon, DaemonReport};
pub use error::Error;
pub use ingest::{CheckParams, Fault, IngestCounters, SampleChecker};
pub use pipeline::{Pipeline, Step};
