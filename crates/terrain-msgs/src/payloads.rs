//! The v1 payloads. Field order and types are the wire format: see the crate
//! docs before touching anything here.

use iceoryx2::prelude::ZeroCopySend;

use crate::layout::payload;

/// Most classes a [`TerrainEstimate`] can carry; entries past `n_classes` are 0.
pub const MAX_CLASSES: usize = 16;

payload! {
    /// One IMU reading, published by the IMU process on `terrain/imu`.
    ///
    /// Layout (`terrain.ImuSample.v1`, 72 bytes, align 8): `timestamp_ns` @0,
    /// `seq` @8, `accel` @16, `gyro` @40, `flags` @64, `reserved` @68.
    #[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
    #[type_name("terrain.ImuSample.v1")]
    #[repr(C)]
    pub struct ImuSample {
        /// Time the sample was taken, ns (the IMU's clock; must increase).
        pub timestamp_ns: u64,
        /// Publisher's sequence number, +1 per sample; a jump means samples were lost.
        pub seq: u64,
        /// Specific force (gravity included), body frame x, y, z (z up), m/s².
        pub accel: [f64; 3],
        /// Angular rate about body x, y, z, rad/s.
        pub gyro: [f64; 3],
        /// Bit 0 ([`ImuSample::ACCEL_VALID`]): `accel` valid; bit 1
        /// ([`ImuSample::GYRO_VALID`]): `gyro` valid; other bits 0.
        pub flags: u32,
        /// Always 0 (explicit padding).
        pub reserved: u32,
    }
}

impl ImuSample {
    /// The iceoryx2 type name (also `#[type_name]` of the derive).
    pub const TYPE_NAME: &'static str = "terrain.ImuSample.v1";
    /// `flags` bit: `accel` holds a measurement.
    pub const ACCEL_VALID: u32 = 1 << 0;
    /// `flags` bit: `gyro` holds a measurement.
    pub const GYRO_VALID: u32 = 1 << 1;

    /// A sample with both `accel` and `gyro` marked valid.
    pub const fn new(timestamp_ns: u64, seq: u64, accel: [f64; 3], gyro: [f64; 3]) -> Self {
        Self {
            timestamp_ns,
            seq,
            accel,
            gyro,
            flags: Self::ACCEL_VALID | Self::GYRO_VALID,
            reserved: 0,
        }
    }

    /// Whether bit [`Self::ACCEL_VALID`] is set.
    pub const fn accel_valid(&self) -> bool {
        self.flags & Self::ACCEL_VALID != 0
    }

    /// Whether bit [`Self::GYRO_VALID`] is set.
    pub const fn gyro_valid(&self) -> bool {
        self.flags & Self::GYRO_VALID != 0
    }
}

payload! {
    /// The terrain estimate for one window, published by the daemon on
    /// `terrain/estimate`. Class names and the model id travel as service
    /// attributes ([`crate::ATTRIBUTE_CLASS_NAMES`], [`crate::ATTRIBUTE_MODEL_ID`]).
    ///
    /// Layout (`terrain.TerrainEstimate.v1`, 328 bytes, align 8):
    /// `window_start_ns` @0, `window_end_ns` @8, `seq` @16, `model_id` @24,
    /// `latency_ns` @32, `n_classes` @40, `class` @44, `filtered_class` @48,
    /// `window_size` @52, `flags` @56, `reserved` @60, `confidence` @64,
    /// `posterior` @72, `filtered` @200.
    #[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
    #[type_name("terrain.TerrainEstimate.v1")]
    #[repr(C)]
    pub struct TerrainEstimate {
        /// Timestamp of the window's first sample, ns.
        pub window_start_ns: u64,
        /// Timestamp of the window's last sample, ns.
        pub window_end_ns: u64,
        /// Estimate sequence number, +1 per published estimate.
        pub seq: u64,
        /// Id of the model that produced the estimate.
        pub model_id: u64,
        /// Time from receiving the window's last sample to publishing this estimate, ns.
        pub latency_ns: u64,
        /// Number of classes; `posterior` and `filtered` use the first `n_classes` entries.
        pub n_classes: u32,
        /// Class of this window alone (arg max of `posterior`).
        pub class: u32,
        /// Class after the temporal filter (and MSPRT), the one to act on.
        pub filtered_class: u32,
        /// Number of samples in the window.
        pub window_size: u32,
        /// Bit 0 ([`TerrainEstimate::MSPRT_SWITCHED`]): MSPRT switched class at this
        /// window; bit 1 ([`TerrainEstimate::DEGRADED`]): degraded input (gap, bad samples).
        pub flags: u32,
        /// Always 0 (explicit padding).
        pub reserved: u32,
        /// Filtered posterior of `filtered_class`.
        pub confidence: f64,
        /// Per-window class posterior (sums to 1 over the first `n_classes` entries).
        pub posterior: [f64; 16],
        /// Filtered class posterior (sums to 1 over the first `n_classes` entries).
        pub filtered: [f64; 16],
    }
}

impl TerrainEstimate {
    /// The iceoryx2 type name (also `#[type_name]` of the derive).
    pub const TYPE_NAME: &'static str = "terrain.TerrainEstimate.v1";
    /// `flags` bit: the MSPRT switched class at this window.
    pub const MSPRT_SWITCHED: u32 = 1 << 0;
    /// `flags` bit: the input was degraded (a gap, bad samples) in or before this window.
    pub const DEGRADED: u32 = 1 << 1;

    /// Number of used class entries: `n_classes`, capped at [`MAX_CLASSES`].
    pub fn used_classes(&self) -> usize {
        (self.n_classes as usize).min(MAX_CLASSES)
    }

    /// The used part of `posterior`.
    pub fn posterior(&self) -> &[f64] {
        &self.posterior[..self.used_classes()]
    }

    /// The used part of `filtered`.
    pub fn filtered(&self) -> &[f64] {
        &self.filtered[..self.used_classes()]
    }

    /// Whether bit [`Self::MSPRT_SWITCHED`] is set.
    pub const fn msprt_switched(&self) -> bool {
        self.flags & Self::MSPRT_SWITCHED != 0
    }

    /// Whether bit [`Self::DEGRADED`] is set.
    pub const fn degraded(&self) -> bool {
        self.flags & Self::DEGRADED != 0
    }
}

payload! {
    /// Health of the daemon, published on `terrain/status` once per second.
    ///
    /// Counters count from daemon start and never decrease. The `*_p50_ns`,
    /// `*_p99_ns` and `*_max_ns` fields describe the windows processed since
    /// the previous `Status` (`interval_windows` of them; all 0 when none).
    /// High-water marks are since daemon start.
    ///
    /// Layout (`terrain.Status.v1`, 248 bytes, align 8): 30 `u64` fields from
    /// `timestamp_ns` @0 to `interval_windows` @232 in the order below, then
    /// `flags` @240 and `reserved` @244.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
    #[type_name("terrain.Status.v1")]
    #[repr(C)]
    pub struct Status {
        /// Wall-clock time this status was produced, ns since the UNIX epoch.
        pub timestamp_ns: u64,
        /// Status sequence number, +1 per published status.
        pub seq: u64,
        /// Time since the daemon started, ns.
        pub uptime_ns: u64,
        /// Id of the loaded model (0: none).
        pub model_id: u64,
        /// Samples received on the IMU service.
        pub samples_in: u64,
        /// Samples that passed every check and went into the framer.
        pub samples_accepted: u64,
        /// Windows completed by the framer.
        pub windows: u64,
        /// Estimates published.
        pub estimates_out: u64,
        /// Estimates published with the degraded flag.
        pub estimates_degraded: u64,
        /// Samples with a NaN or infinite value (rejected).
        pub fault_non_finite: u64,
        /// Samples whose timestamp is earlier than the previous one (rejected).
        pub fault_time_backwards: u64,
        /// Samples with the same timestamp as the previous one (rejected).
        pub fault_duplicate: u64,
        /// Gaps longer than one sample period (the framer was reset).
        pub fault_gap: u64,
        /// Sample-rate drift beyond tolerance (measured rate vs configured).
        pub fault_rate_drift: u64,
        /// Samples without both the accel and gyro valid flags (rejected).
        pub fault_invalid_flags: u64,
        /// Samples missing according to `ImuSample::seq` jumps (lost before ingest).
        pub fault_seq_lost: u64,
        /// Estimates or statuses that could not be published (loan or send failed).
        pub fault_publish: u64,
        /// Items dropped because the recorder queue was full.
        pub fault_recorder_queue_full: u64,
        /// Recorder write failures (I/O errors).
        pub fault_recorder_write: u64,
        /// Framer resets (gaps, bad samples).
        pub framer_resets: u64,
        /// Most samples taken from the IMU service in one wake-up.
        pub ingest_batch_hwm: u64,
        /// Highest recorder queue occupancy seen, items.
        pub recorder_queue_hwm: u64,
        /// Recorder queue capacity, items.
        pub recorder_queue_capacity: u64,
        /// Per-window processing time (features → estimate), median, ns.
        pub window_time_p50_ns: u64,
        /// Per-window processing time, 99th percentile, ns.
        pub window_time_p99_ns: u64,
        /// Per-window processing time, maximum, ns.
        pub window_time_max_ns: u64,
        /// Latency (last sample received → estimate published), median, ns.
        pub latency_p50_ns: u64,
        /// Latency, 99th percentile, ns.
        pub latency_p99_ns: u64,
        /// Latency, maximum, ns.
        pub latency_max_ns: u64,
        /// Number of windows the percentiles above were taken over.
        pub interval_windows: u64,
        /// Bit 0 ([`Status::RECORDING`]): a recording is being written; bit 1
        /// ([`Status::DEGRADED`]): the input is degraded right now.
        pub flags: u32,
        /// Always 0 (explicit padding).
        pub reserved: u32,
    }
}

impl Status {
    /// The iceoryx2 type name (also `#[type_name]` of the derive).
    pub const TYPE_NAME: &'static str = "terrain.Status.v1";
    /// `flags` bit: a recording is being written.
    pub const RECORDING: u32 = 1 << 0;
    /// `flags` bit: the input is degraded right now.
    pub const DEGRADED: u32 = 1 << 1;
}

/// Most wheels (or sides) a [`WheelState`] carries.
pub const MAX_WHEELS: usize = 4;

payload! {
    /// One wheel-service reading (odometry and motor effort of the drive
    /// wheels), published by the robot's wheel process on `terrain/wheel` at
    /// its own rate (5–100 Hz), not synchronised with the IMU.
    ///
    /// Order of the entries: left first. Two entries (`n_wheels` 2) are the
    /// two sides of a skid-steer robot, `[left, right]`; four are
    /// `[front_left, front_right, rear_left, rear_right]`, so an even index
    /// is always a left wheel and an odd one a right wheel. Entries past
    /// `n_wheels` are 0.
    ///
    /// Layout (`terrain.WheelState.v1`, 88 bytes, align 8): `timestamp_ns` @0,
    /// `seq` @8, `velocity` @16, `effort` @48, `n_wheels` @80, `flags` @84.
    #[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
    #[type_name("terrain.WheelState.v1")]
    #[repr(C)]
    pub struct WheelState {
        /// Time of the reading, ns, on the IMU's clock (the daemon aligns the
        /// readings to IMU windows by it; must increase).
        pub timestamp_ns: u64,
        /// Publisher's sequence number, +1 per reading; a jump means readings were lost.
        pub seq: u64,
        /// Velocity of each side or wheel, m/s, left first (see above).
        pub velocity: [f64; 4],
        /// Motor current (A) or torque (N·m) of each, same order.
        pub effort: [f64; 4],
        /// Entries used: 2 for the two sides of a skid-steer robot, at most 4.
        pub n_wheels: u32,
        /// Bit 0 ([`WheelState::VELOCITY_VALID`]): `velocity` valid; bit 1
        /// ([`WheelState::EFFORT_VALID`]): `effort` valid; other bits 0.
        pub flags: u32,
    }
}

impl WheelState {
    /// The iceoryx2 type name (also `#[type_name]` of the derive).
    pub const TYPE_NAME: &'static str = "terrain.WheelState.v1";
    /// `flags` bit: `velocity` holds measurements.
    pub const VELOCITY_VALID: u32 = 1 << 0;
    /// `flags` bit: `effort` holds measurements.
    pub const EFFORT_VALID: u32 = 1 << 1;

    /// A two-sided (skid-steer) reading, `[left, right]`, both parts valid.
    pub const fn two_sided(
        timestamp_ns: u64,
        seq: u64,
        velocity: [f64; 2],
        effort: [f64; 2],
    ) -> Self {
        Self {
            timestamp_ns,
            seq,
            velocity: [velocity[0], velocity[1], 0.0, 0.0],
            effort: [effort[0], effort[1], 0.0, 0.0],
            n_wheels: 2,
            flags: Self::VELOCITY_VALID | Self::EFFORT_VALID,
        }
    }

    /// Number of used entries: `n_wheels`, capped at [`MAX_WHEELS`].
    pub fn used_wheels(&self) -> usize {
        (self.n_wheels as usize).min(MAX_WHEELS)
    }

    /// The used part of `velocity`.
    pub fn velocities(&self) -> &[f64] {
        &self.velocity[..self.used_wheels()]
    }

    /// The used part of `effort`.
    pub fn efforts(&self) -> &[f64] {
        &self.effort[..self.used_wheels()]
    }

    /// Whether bit [`Self::VELOCITY_VALID`] is set.
    pub const fn velocity_valid(&self) -> bool {
        self.flags & Self::VELOCITY_VALID != 0
    }

    /// Whether bit [`Self::EFFORT_VALID`] is set.
    pub const fn effort_valid(&self) -> bool {
        self.flags & Self::EFFORT_VALID != 0
    }
}

// Compile-time freeze; the tests check every offset as well.
const _: () = {
    assert!(size_of::<ImuSample>() == 72 && align_of::<ImuSample>() == 8);
    assert!(size_of::<TerrainEstimate>() == 328 && align_of::<TerrainEstimate>() == 8);
    assert!(size_of::<Status>() == 248 && align_of::<Status>() == 8);
    assert!(size_of::<WheelState>() == 88 && align_of::<WheelState>() == 8);
};
