//! Shared-memory payloads of the terrain daemon and the names of its services.
//!
//! Four `#[repr(C)]` payload types travel over iceoryx2 publish-subscribe
//! services, each with an explicit, versioned iceoryx2 type name:
//!
//! | type | type name | service | companion event service |
//! |---|---|---|---|
//! | [`ImuSample`] | `terrain.ImuSample.v1` | [`IMU_SERVICE`] `terrain/imu` | [`IMU_EVENT_SERVICE`] |
//! | [`TerrainEstimate`] | `terrain.TerrainEstimate.v1` | [`ESTIMATE_SERVICE`] `terrain/estimate` | [`ESTIMATE_EVENT_SERVICE`] |
//! | [`Status`] | `terrain.Status.v1` | [`STATUS_SERVICE`] `terrain/status` | [`STATUS_EVENT_SERVICE`] |
//! | [`WheelState`] | `terrain.WheelState.v1` | [`WHEEL_SERVICE`] `terrain/wheel` | [`WHEEL_EVENT_SERVICE`] |
//!
//! Publish-subscribe has no wake-up of its own in iceoryx2: a publisher that
//! wants its subscribers woken also notifies the companion event service after
//! `send()`, and a subscriber waits on a listener of that service (directly or
//! in a WaitSet). Any event id means "new data"; [`NEW_DATA_EVENT_ID`] is the one
//! the terrain processes send.
//!
//! Units: timestamps are `u64` nanoseconds (the IMU's clock, passed through
//! unchanged), accelerations m/s² (specific force, gravity included, body
//! frame, z up), angular rates rad/s, wheel velocities m/s, wheel efforts A
//! (motor current) or N·m (torque), all values `f64`.
//!
//! The layout is frozen: every type has a fixed size, alignment 8 and tested
//! field offsets ([`ImuSample::FIELDS`] and friends list them); adding or
//! changing a field means a new type name (`.v2`), never a silent change.
//! `include/terrain_msgs.h` (C) and `python/terrain_msgs.py` (ctypes) mirror
//! the same layout and are checked against it by this crate's tests.
//!
//! ```
//! use terrain_msgs::{ImuSample, TerrainEstimate};
//! let s = ImuSample::new(1_000_000, 7, [0.1, 0.0, 9.81], [0.0, 0.0, 0.02]);
//! assert!(s.accel_valid() && s.gyro_valid());
//! assert_eq!(ImuSample::TYPE_NAME, "terrain.ImuSample.v1");
//! assert_eq!(size_of::<ImuSample>(), 72);
//!
//! let mut e = TerrainEstimate::default();
//! e.n_classes = 3;
//! e.posterior[..3].copy_from_slice(&[0.7, 0.2, 0.1]);
//! assert_eq!(e.posterior(), &[0.7, 0.2, 0.1]);
//! ```

#![deny(missing_docs)]

mod layout;
mod payloads;

pub use layout::{FieldLayout, FieldType, Scalar};
pub use payloads::{ImuSample, MAX_CLASSES, MAX_WHEELS, Status, TerrainEstimate, WheelState};

/// Publish-subscribe service of [`ImuSample`]s (IMU process → daemon).
pub const IMU_SERVICE: &str = "terrain/imu";
/// Event service paired with [`IMU_SERVICE`] for wake-ups.
pub const IMU_EVENT_SERVICE: &str = "terrain/imu/event";
/// Publish-subscribe service of [`TerrainEstimate`]s (daemon → clients), one per window.
pub const ESTIMATE_SERVICE: &str = "terrain/estimate";
/// Event service paired with [`ESTIMATE_SERVICE`] for wake-ups.
pub const ESTIMATE_EVENT_SERVICE: &str = "terrain/estimate/event";
/// Publish-subscribe service of [`Status`] (daemon → clients), 1 Hz.
pub const STATUS_SERVICE: &str = "terrain/status";
/// Event service paired with [`STATUS_SERVICE`] for wake-ups.
pub const STATUS_EVENT_SERVICE: &str = "terrain/status/event";
/// Publish-subscribe service of [`WheelState`]s (wheel process → daemon).
pub const WHEEL_SERVICE: &str = "terrain/wheel";
/// Event service paired with [`WHEEL_SERVICE`] for wake-ups.
pub const WHEEL_EVENT_SERVICE: &str = "terrain/wheel/event";

/// Event id that terrain publishers notify with after sending; listeners treat
/// any id as "new data".
pub const NEW_DATA_EVENT_ID: usize = 1;

/// Service attribute on [`ESTIMATE_SERVICE`]: the model id, 16 lower-case hex
/// digits (the same number as [`TerrainEstimate::model_id`]).
pub const ATTRIBUTE_MODEL_ID: &str = "terrain.model_id";
/// Service attribute on [`ESTIMATE_SERVICE`]: the class names in class-index
/// order, separated by `,` (names never contain a comma).
pub const ATTRIBUTE_CLASS_NAMES: &str = "terrain.class_names";
