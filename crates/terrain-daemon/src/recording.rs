//! What the daemon records, and how it becomes MCAP messages.
//!
//! The engine thread pushes small fixed-size [`RecordItem`]s into the
//! `terrain_log::Recorder` queue (no allocation; a full queue drops the item
//! and counts it). The writer thread turns them into messages with a
//! [`RecordContext`], which knows the class names and feature columns and
//! builds the JSON records. Replay writes its MCAP output through the same
//! context, without the queue.
//!
//! IMU samples are `sensor_msgs/msg/Imu` with `header.stamp` = the sample
//! timestamp; a part without its valid flag gets covariance element 0 = -1
//! (the ROS convention for "no estimate"), which [`imu_sample_of`] reads back.
//! Values are written as received, NaN included, so that a replay sees
//! exactly what the live checks saw.
//!
//! Wheel readings are `sensor_msgs/msg/JointState` on `/joint_states`
//! (`terrain_log::wheel`: joint names `left_wheel`, `right_wheel`, or
//! `front_left_wheel` … `rear_right_wheel`; `velocity` or `effort` empty when
//! not valid), at their receive time, with `header.stamp` = the reading's
//! timestamp. [`wheel_state_of`] reads them back.

use terrain_log::cdr::{Imu, Time};
use terrain_log::{
    EstimateRecord, FeaturesRecord, LogError, LogWriter, NamedValues, Recorder, StatusRecord,
    WheelRecord, WheelStatus,
};
use terrain_msgs::{ImuSample, Status, TerrainEstimate, WheelState};

/// Feature values per [`RecordItem::Features`] chunk; longer vectors take
/// several items, reassembled by [`RecordContext`].
pub const FEATURE_CHUNK: usize = 32;

/// One item of the recorder queue. `log_time_ns` is the MCAP log time.
#[derive(Debug, Clone, Copy)]
pub enum RecordItem {
    /// An IMU sample as received.
    Imu {
        /// Log time (receive time).
        log_time_ns: u64,
        /// The sample.
        sample: ImuSample,
    },
    /// A wheel-service reading as received.
    Wheel {
        /// Log time (receive time).
        log_time_ns: u64,
        /// The reading.
        state: WheelState,
    },
    /// Part of a window's feature vector.
    Features {
        /// Log time (of the window's last sample).
        log_time_ns: u64,
        /// First sample of the window, ns.
        window_start_ns: u64,
        /// Last sample of the window, ns.
        window_end_ns: u64,
        /// Index of `values[0]` in the vector.
        offset: u16,
        /// Length of the whole vector.
        total: u16,
        /// Values used in `values`.
        len: u8,
        /// The values.
        values: [f64; FEATURE_CHUNK],
    },
    /// An estimate.
    Estimate {
        /// Log time (of the window's last sample).
        log_time_ns: u64,
        /// The estimate as published.
        estimate: TerrainEstimate,
    },
    /// A status.
    Status {
        /// Log time.
        log_time_ns: u64,
        /// The status as published.
        status: Status,
        /// The wheel counters (when subscribed), which `Status.v1` has no
        /// field for: they go to the JSON record only.
        wheel: Option<WheelStatus>,
    },
}

/// Turns [`RecordItem`]s into log messages; see the module docs.
#[derive(Debug, Clone)]
pub struct RecordContext {
    class_names: Vec<String>,
    columns: Vec<String>,
    frame_id: String,
    features: Vec<f64>,
    features_window: Option<(u64, u64)>,
    features_next: usize,
}

impl RecordContext {
    /// A context for a model's class names and feature column names.
    pub fn new(class_names: Vec<String>, columns: Vec<String>) -> Self {
        let dim = columns.len();
        RecordContext {
            class_names,
            columns,
            frame_id: "imu_link".to_string(),
            features: vec![0.0; dim],
            features_window: None,
            features_next: 0,
        }
    }

    /// The class names.
    pub fn class_names(&self) -> &[String] {
        &self.class_names
    }

    /// Writes one item.
    pub fn write(&mut self, w: &mut LogWriter, item: RecordItem) -> Result<(), LogError> {
        match item {
            RecordItem::Imu {
                log_time_ns,
                sample,
            } => self.write_imu(w, log_time_ns, &sample),
            RecordItem::Wheel { log_time_ns, state } => {
                w.write_wheel_reading(&wheel_record_of(&state, log_time_ns))
            }
            RecordItem::Features {
                log_time_ns,
                window_start_ns,
                window_end_ns,
                offset,
                total,
                len,
                values,
            } => {
                let (offset, total, len) =
                    (usize::from(offset), usize::from(total), usize::from(len));
                let window = (window_start_ns, window_end_ns);
                if offset == 0 {
                    self.features_window = Some(window);
                    self.features_next = 0;
                }
                if total != self.columns.len()
                    || self.features_window != Some(window)
                    || offset != self.features_next
                    || offset + len > total
                    || len > FEATURE_CHUNK
                {
                    self.features_window = None;
                    return Err(LogError::InvalidRecord {
                        topic: terrain_log::FEATURES_TOPIC.to_string(),
                        reason: format!(
                            "feature chunk {offset}+{len} of {total} for window {window_start_ns}..{window_end_ns} does not continue the vector (a chunk was dropped?)"
                        ),
                    });
                }
                self.features[offset..offset + len].copy_from_slice(&values[..len]);
                self.features_next = offset + len;
                if self.features_next < total {
                    return Ok(());
                }
                self.features_window = None;
                self.write_features(w, log_time_ns, window_start_ns, window_end_ns)
            }
            RecordItem::Estimate {
                log_time_ns,
                estimate,
            } => w.write_record(log_time_ns, &self.estimate_record(&estimate)),
            RecordItem::Status {
                log_time_ns,
                status,
                wheel,
            } => w.write_record(log_time_ns, &status_record(&status, wheel)),
        }
    }

    /// Writes an IMU sample (see the module docs for the flags).
    pub fn write_imu(
        &mut self,
        w: &mut LogWriter,
        log_time_ns: u64,
        s: &ImuSample,
    ) -> Result<(), LogError> {
        // A time no ROS stamp carries is written as the largest stamp, which
        // the sample checks reject like the original (TIMESTAMP_LIMIT_NS), so
        // the sample and its fault survive into the replay.
        let stamp = Time::from_ns(s.timestamp_ns.min(terrain_dsp::TIMESTAMP_LIMIT_NS)).ok_or(
            LogError::TimestampOutOfRange {
                timestamp_ns: s.timestamp_ns,
            },
        )?;
        let mut msg = Imu::from_reading(stamp, &self.frame_id, s.accel, s.gyro);
        if !s.accel_valid() {
            msg.linear_acceleration_covariance[0] = -1.0;
        }
        if !s.gyro_valid() {
            msg.angular_velocity_covariance[0] = -1.0;
        }
        w.write_imu(log_time_ns, &msg)
    }

    /// Writes the features of a window, `values` in column order.
    pub fn write_features_values(
        &mut self,
        w: &mut LogWriter,
        log_time_ns: u64,
        window_start_ns: u64,
        window_end_ns: u64,
        values: &[f64],
    ) -> Result<(), LogError> {
        let n = values.len().min(self.features.len());
        self.features[..n].copy_from_slice(&values[..n]);
        self.write_features(w, log_time_ns, window_start_ns, window_end_ns)
    }

    fn write_features(
        &mut self,
        w: &mut LogWriter,
        log_time_ns: u64,
        window_start_ns: u64,
        window_end_ns: u64,
    ) -> Result<(), LogError> {
        let record = FeaturesRecord {
            window_start_ns,
            window_end_ns,
            features: NamedValues::from_pairs(&self.columns, &self.features),
        };
        w.write_record(log_time_ns, &record)
    }

    /// The JSON record of an estimate (classes by name).
    pub fn estimate_record(&self, e: &TerrainEstimate) -> EstimateRecord {
        let name = |i: u32| {
            self.class_names
                .get(i as usize)
                .cloned()
                .unwrap_or_else(|| format!("class{i}"))
        };
        EstimateRecord {
            window_start_ns: e.window_start_ns,
            window_end_ns: e.window_end_ns,
            class: name(e.class),
            filtered_class: name(e.filtered_class),
            confidence: e.confidence,
            posterior: NamedValues::from_pairs(&self.class_names, e.posterior()),
            filtered: NamedValues::from_pairs(&self.class_names, e.filtered()),
            window_size: e.window_size,
            msprt_switched: e.msprt_switched(),
            degraded: e.degraded(),
        }
    }
}

/// Queues a window's features as [`RecordItem::Features`] chunks; returns
/// how many chunks the full queue refused.
pub fn push_features(
    recorder: &mut Recorder<RecordItem>,
    log_time_ns: u64,
    window_start_ns: u64,
    window_end_ns: u64,
    features: &[f64],
) -> u64 {
    let total = u16::try_from(features.len()).unwrap_or(u16::MAX);
    let mut dropped = 0;
    for (i, chunk) in features.chunks(FEATURE_CHUNK).enumerate() {
        let mut values = [0.0; FEATURE_CHUNK];
        values[..chunk.len()].copy_from_slice(chunk);
        let item = RecordItem::Features {
            log_time_ns,
            window_start_ns,
            window_end_ns,
            offset: u16::try_from(i * FEATURE_CHUNK).unwrap_or(u16::MAX),
            total,
            len: chunk.len() as u8,
            values,
        };
        if recorder.push(item).is_err() {
            dropped += 1;
        }
    }
    dropped
}

/// The JSON record of a status (same fields), with the wheel counters.
pub fn status_record(s: &Status, wheel: Option<WheelStatus>) -> StatusRecord {
    StatusRecord {
        timestamp_ns: s.timestamp_ns,
        seq: s.seq,
        uptime_ns: s.uptime_ns,
        model_id: s.model_id,
        samples_in: s.samples_in,
        samples_accepted: s.samples_accepted,
        windows: s.windows,
        estimates_out: s.estimates_out,
        estimates_degraded: s.estimates_degraded,
        fault_non_finite: s.fault_non_finite,
        fault_time_backwards: s.fault_time_backwards,
        fault_duplicate: s.fault_duplicate,
        fault_gap: s.fault_gap,
        fault_rate_drift: s.fault_rate_drift,
        fault_invalid_flags: s.fault_invalid_flags,
        fault_seq_lost: s.fault_seq_lost,
        fault_publish: s.fault_publish,
        fault_recorder_queue_full: s.fault_recorder_queue_full,
        fault_recorder_write: s.fault_recorder_write,
        framer_resets: s.framer_resets,
        ingest_batch_hwm: s.ingest_batch_hwm,
        recorder_queue_hwm: s.recorder_queue_hwm,
        recorder_queue_capacity: s.recorder_queue_capacity,
        window_time_p50_ns: s.window_time_p50_ns,
        window_time_p99_ns: s.window_time_p99_ns,
        window_time_max_ns: s.window_time_max_ns,
        latency_p50_ns: s.latency_p50_ns,
        latency_p99_ns: s.latency_p99_ns,
        latency_max_ns: s.latency_max_ns,
        interval_windows: s.interval_windows,
        flags: s.flags,
        wheel,
    }
}

/// The log record of a wheel reading received at `log_time_ns`.
pub fn wheel_record_of(w: &WheelState, log_time_ns: u64) -> WheelRecord {
    WheelRecord {
        timestamp_ns: w.timestamp_ns,
        log_time_ns,
        velocity: w.velocity,
        effort: w.effort,
        n_wheels: w.n_wheels,
        velocity_valid: w.velocity_valid(),
        effort_valid: w.effort_valid(),
        by_name: true,
    }
}

/// The wheel reading of a decoded `/joint_states` record, `seq` given.
pub fn wheel_state_of(r: &WheelRecord, seq: u64) -> WheelState {
    let mut flags = 0;
    if r.velocity_valid {
        flags |= WheelState::VELOCITY_VALID;
    }
    if r.effort_valid {
        flags |= WheelState::EFFORT_VALID;
    }
    WheelState {
        timestamp_ns: r.timestamp_ns,
        seq,
        velocity: r.velocity,
        effort: r.effort,
        n_wheels: r.n_wheels,
        flags,
    }
}

/// The IMU sample of a decoded `sensor_msgs/msg/Imu`: flags from covariance
/// element 0 (-1: that part has no measurement), `seq` given.
pub fn imu_sample_of(msg: &Imu<'_>, timestamp_ns: u64, seq: u64) -> ImuSample {
    let mut flags = 0;
    if msg.linear_acceleration_covariance[0] != -1.0 {
        flags |= ImuSample::ACCEL_VALID;
    }
    if msg.angular_velocity_covariance[0] != -1.0 {
        flags |= ImuSample::GYRO_VALID;
    }
    ImuSample {
        timestamp_ns,
        seq,
        accel: msg.linear_acceleration,
        gyro: msg.angular_velocity,
        flags,
        reserved: 0,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn items_stay_small() {
        // The queue holds `capacity` of these: keep the daemon's RSS small.
        assert!(
            size_of::<RecordItem>() <= 344,
            "{}",
            size_of::<RecordItem>()
        );
    }

    #[test]
    fn wheel_readings_survive_the_log_record() {
        for flags in [1, 2, 3] {
            let w = WheelState {
                timestamp_ns: 9,
                seq: 4,
                velocity: [0.5, -0.5, 0.25, 0.0],
                effort: [1.0, 2.0, 3.0, 0.0],
                n_wheels: 3,
                flags,
            };
            let r = wheel_record_of(&w, 11);
            assert_eq!((r.timestamp_ns, r.log_time_ns), (9, 11));
            assert_eq!(wheel_state_of(&r, 4), w);
        }
    }

    #[test]
    fn flags_survive_the_covariance_convention() {
        let mut s = ImuSample::new(5, 0, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
        s.flags = ImuSample::ACCEL_VALID;
        let mut msg = Imu::from_reading(Time::from_ns(5).unwrap(), "imu", s.accel, s.gyro);
        msg.angular_velocity_covariance[0] = -1.0;
        let back = imu_sample_of(&msg, 5, 0);
        assert_eq!(back, s);
    }
}
