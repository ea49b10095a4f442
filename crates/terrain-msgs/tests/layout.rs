//! Freezes the v1 wire layout: sizes, alignments, every field offset, type
//! names and service names. A failure here means a wire-format change: bump
//! the type name to `.v2` instead of editing the expectations.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::*;
use iceoryx2::service::static_config::message_type_details::{TypeDetail, TypeVariant};
use terrain_msgs::{
    ESTIMATE_EVENT_SERVICE, ESTIMATE_SERVICE, FieldLayout, IMU_EVENT_SERVICE, IMU_SERVICE,
    ImuSample, MAX_CLASSES, MAX_WHEELS, STATUS_EVENT_SERVICE, STATUS_SERVICE, Status,
    TerrainEstimate, WHEEL_EVENT_SERVICE, WHEEL_SERVICE, WheelState,
};

#[test]
fn imu_sample_layout_is_frozen() {
    assert_eq!(size_of::<ImuSample>(), 72);
    assert_eq!(align_of::<ImuSample>(), 8);
    assert_eq!(offset_of!(ImuSample, timestamp_ns), 0);
    assert_eq!(offset_of!(ImuSample, seq), 8);
    assert_eq!(offset_of!(ImuSample, accel), 16);
    assert_eq!(offset_of!(ImuSample, gyro), 40);
    assert_eq!(offset_of!(ImuSample, flags), 64);
    assert_eq!(offset_of!(ImuSample, reserved), 68);
    assert_eq!(ImuSample::FIELDS.len(), 6);
}

#[test]
fn terrain_estimate_layout_is_frozen() {
    assert_eq!(size_of::<TerrainEstimate>(), 328);
    assert_eq!(align_of::<TerrainEstimate>(), 8);
    assert_eq!(offset_of!(TerrainEstimate, window_start_ns), 0);
    assert_eq!(offset_of!(TerrainEstimate, window_end_ns), 8);
    assert_eq!(offset_of!(TerrainEstimate, seq), 16);
    assert_eq!(offset_of!(TerrainEstimate, model_id), 24);
    assert_eq!(offset_of!(TerrainEstimate, latency_ns), 32);
    assert_eq!(offset_of!(TerrainEstimate, n_classes), 40);
    assert_eq!(offset_of!(TerrainEstimate, class), 44);
    assert_eq!(offset_of!(TerrainEstimate, filtered_class), 48);
    assert_eq!(offset_of!(TerrainEstimate, window_size), 52);
    assert_eq!(offset_of!(TerrainEstimate, flags), 56);
    assert_eq!(offset_of!(TerrainEstimate, reserved), 60);
    assert_eq!(offset_of!(TerrainEstimate, confidence), 64);
    assert_eq!(offset_of!(TerrainEstimate, posterior), 72);
    assert_eq!(offset_of!(TerrainEstimate, filtered), 200);
    assert_eq!(MAX_CLASSES, 16);
    assert_eq!(TerrainEstimate::FIELDS.len(), 14);
}

#[test]
fn wheel_state_layout_is_frozen() {
    assert_eq!(size_of::<WheelState>(), 88);
    assert_eq!(align_of::<WheelState>(), 8);
    assert_eq!(offset_of!(WheelState, timestamp_ns), 0);
    assert_eq!(offset_of!(WheelState, seq), 8);
    assert_eq!(offset_of!(WheelState, velocity), 16);
    assert_eq!(offset_of!(WheelState, effort), 48);
    assert_eq!(offset_of!(WheelState, n_wheels), 80);
    assert_eq!(offset_of!(WheelState, flags), 84);
    assert_eq!(MAX_WHEELS, 4);
    assert_eq!(WheelState::FIELDS.len(), 6);
    assert_eq!(WheelState::FIELDS[2].ty.to_string(), "f64[4]");
    assert_eq!(
        (WheelState::VELOCITY_VALID, WheelState::EFFORT_VALID),
        (1, 2)
    );
}

#[test]
fn status_layout_is_frozen() {
    assert_eq!(size_of::<Status>(), 248);
    assert_eq!(align_of::<Status>(), 8);
    let expected: [(&str, usize); 32] = [
        ("timestamp_ns", offset_of!(Status, timestamp_ns)),
        ("seq", offset_of!(Status, seq)),
        ("uptime_ns", offset_of!(Status, uptime_ns)),
        ("model_id", offset_of!(Status, model_id)),
        ("samples_in", offset_of!(Status, samples_in)),
        ("samples_accepted", offset_of!(Status, samples_accepted)),
        ("windows", offset_of!(Status, windows)),
        ("estimates_out", offset_of!(Status, estimates_out)),
        ("estimates_degraded", offset_of!(Status, estimates_degraded)),
        ("fault_non_finite", offset_of!(Status, fault_non_finite)),
        (
            "fault_time_backwards",
            offset_of!(Status, fault_time_backwards),
        ),
        ("fault_duplicate", offset_of!(Status, fault_duplicate)),
        ("fault_gap", offset_of!(Status, fault_gap)),
        ("fault_rate_drift", offset_of!(Status, fault_rate_drift)),
        (
            "fault_invalid_flags",
            offset_of!(Status, fault_invalid_flags),
        ),
        ("fault_seq_lost", offset_of!(Status, fault_seq_lost)),
        ("fault_publish", offset_of!(Status, fault_publish)),
        (
            "fault_recorder_queue_full",
            offset_of!(Status, fault_recorder_queue_full),
        ),
        (
            "fault_recorder_write",
            offset_of!(Status, fault_recorder_write),
        ),
        ("framer_resets", offset_of!(Status, framer_resets)),
        ("ingest_batch_hwm", offset_of!(Status, ingest_batch_hwm)),
        ("recorder_queue_hwm", offset_of!(Status, recorder_queue_hwm)),
        (
            "recorder_queue_capacity",
            offset_of!(Status, recorder_queue_capacity),
        ),
        ("window_time_p50_ns", offset_of!(Status, window_time_p50_ns)),
        ("window_time_p99_ns", offset_of!(Status, window_time_p99_ns)),
        ("window_time_max_ns", offset_of!(Status, window_time_max_ns)),
        ("latency_p50_ns", offset_of!(Status, latency_p50_ns)),
        ("latency_p99_ns", offset_of!(Status, latency_p99_ns)),
        ("latency_max_ns", offset_of!(Status, latency_max_ns)),
        ("interval_windows", offset_of!(Status, interval_windows)),
        ("flags", offset_of!(Status, flags)),
        ("reserved", offset_of!(Status, reserved)),
    ];
    // The frozen numbers: 30 u64 counters back to back, then flags and reserved.
    for (i, (name, offset)) in expected.iter().enumerate().take(30) {
        assert_eq!(*offset, 8 * i, "Status::{name}");
    }
    assert_eq!(expected[30].1, 240);
    assert_eq!(expected[31].1, 244);
    let table: Vec<(&str, usize)> = Status::FIELDS.iter().map(|f| (f.name, f.offset)).collect();
    assert_eq!(table, expected.to_vec());
}

/// The field tables tile each struct exactly: no overlap, no hidden padding,
/// nothing past the end.
fn check_tiling(name: &str, fields: &[FieldLayout], size: usize) {
    let mut end = 0;
    for f in fields {
        assert_eq!(f.offset, end, "{name}::{} starts after a gap", f.name);
        assert_eq!(
            f.offset % f.ty.scalar.size(),
            0,
            "{name}::{} misaligned",
            f.name
        );
        end = f.offset + f.ty.size();
    }
    assert_eq!(end, size, "{name} has tail padding or overruns");
}

#[test]
fn field_tables_tile_the_structs() {
    check_tiling("ImuSample", ImuSample::FIELDS, size_of::<ImuSample>());
    check_tiling(
        "TerrainEstimate",
        TerrainEstimate::FIELDS,
        size_of::<TerrainEstimate>(),
    );
    check_tiling("Status", Status::FIELDS, size_of::<Status>());
    check_tiling("WheelState", WheelState::FIELDS, size_of::<WheelState>());
    assert_eq!(ImuSample::FIELDS[2].ty.to_string(), "f64[3]");
    assert_eq!(TerrainEstimate::FIELDS[13].ty.to_string(), "f64[16]");
    assert_eq!(Status::FIELDS[31].ty.to_string(), "u32");
}

#[test]
fn iceoryx2_sees_the_versioned_type_names() {
    let detail = |d: TypeDetail| (d.type_name().to_string(), d.size(), d.alignment());
    assert_eq!(
        detail(TypeDetail::new::<ImuSample>(TypeVariant::FixedSize)),
        (ImuSample::TYPE_NAME.to_string(), 72, 8)
    );
    assert_eq!(
        detail(TypeDetail::new::<TerrainEstimate>(TypeVariant::FixedSize)),
        (TerrainEstimate::TYPE_NAME.to_string(), 328, 8)
    );
    assert_eq!(
        detail(TypeDetail::new::<Status>(TypeVariant::FixedSize)),
        (Status::TYPE_NAME.to_string(), 248, 8)
    );
    assert_eq!(
        detail(TypeDetail::new::<WheelState>(TypeVariant::FixedSize)),
        (WheelState::TYPE_NAME.to_string(), 88, 8)
    );
    assert_eq!(WheelState::TYPE_NAME, "terrain.WheelState.v1");
    assert_eq!(ImuSample::TYPE_NAME, "terrain.ImuSample.v1");
    assert_eq!(TerrainEstimate::TYPE_NAME, "terrain.TerrainEstimate.v1");
    assert_eq!(Status::TYPE_NAME, "terrain.Status.v1");
}

#[test]
fn service_names_are_valid_and_distinct() {
    let names = [
        IMU_SERVICE,
        IMU_EVENT_SERVICE,
        ESTIMATE_SERVICE,
        ESTIMATE_EVENT_SERVICE,
        STATUS_SERVICE,
        STATUS_EVENT_SERVICE,
        WHEEL_SERVICE,
        WHEEL_EVENT_SERVICE,
    ];
    assert_eq!(
        names,
        [
            "terrain/imu",
            "terrain/imu/event",
            "terrain/estimate",
            "terrain/estimate/event",
            "terrain/status",
            "terrain/status/event",
            "terrain/wheel",
            "terrain/wheel/event"
        ]
    );
    for name in names {
        let _: ServiceName = name.try_into().expect(name);
    }
}

#[test]
fn payloads_travel_through_a_process_local_service() {
    // local::Service keeps everything inside this process: no shared-memory files.
    set_log_level(LogLevel::Error);
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<local::Service>()
        .unwrap();
    let name: ServiceName = format!("terrain-msgs-test/{}", std::process::id())
        .as_str()
        .try_into()
        .unwrap();
    let service = node
        .service_builder(&name)
        .publish_subscribe::<TerrainEstimate>()
        .create()
        .unwrap();
    assert_eq!(
        service
            .static_config()
            .message_type_details()
            .payload
            .type_name()
            .to_string(),
        "terrain.TerrainEstimate.v1"
    );
    let publisher = service.publisher_builder().create().unwrap();
    let subscriber = service.subscriber_builder().create().unwrap();
    let mut estimate = TerrainEstimate {
        window_end_ns: 1_280_000_000,
        seq: 3,
        n_classes: 2,
        class: 1,
        filtered_class: 1,
        flags: TerrainEstimate::DEGRADED,
        confidence: 0.75,
        ..TerrainEstimate::default()
    };
    estimate.posterior[..2].copy_from_slice(&[0.4, 0.6]);
    estimate.filtered[..2].copy_from_slice(&[0.25, 0.75]);
    publisher.send_copy(estimate).unwrap();
    let got = *subscriber.receive().unwrap().unwrap();
    assert_eq!(got, estimate);
    assert_eq!(got.posterior(), &[0.4, 0.6]);
    assert!(got.degraded() && !got.msprt_switched());
}

#[test]
fn a_wheel_state_travels_through_a_process_local_service() {
    set_log_level(LogLevel::Error);
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<local::Service>()
        .unwrap();
    let name: ServiceName = format!("terrain-msgs-test/wheel/{}", std::process::id())
        .as_str()
        .try_into()
        .unwrap();
    let service = node
        .service_builder(&name)
        .publish_subscribe::<WheelState>()
        .create()
        .unwrap();
    let publisher = service.publisher_builder().create().unwrap();
    let subscriber = service.subscriber_builder().create().unwrap();
    let w = WheelState {
        timestamp_ns: 1_500_000_000,
        seq: 9,
        velocity: [0.25, -0.5, 0.75, -1.0],
        effort: [1.5, 2.5, 3.5, 4.5],
        n_wheels: 4,
        flags: WheelState::VELOCITY_VALID,
    };
    publisher.send_copy(w).unwrap();
    let got = *subscriber.receive().unwrap().unwrap();
    assert_eq!(got, w);
    assert_eq!(got.velocities(), &[0.25, -0.5, 0.75, -1.0]);
    assert!(got.velocity_valid() && !got.effort_valid());
}

#[test]
fn accessors_never_index_out_of_range() {
    let e = TerrainEstimate {
        n_classes: 1000,
        ..TerrainEstimate::default()
    };
    assert_eq!(e.posterior().len(), MAX_CLASSES);
    let s = ImuSample {
        flags: ImuSample::GYRO_VALID,
        ..ImuSample::default()
    };
    assert!(!s.accel_valid() && s.gyro_valid());
    let w = WheelState {
        n_wheels: 1000,
        ..WheelState::two_sided(0, 0, [1.0, 2.0], [3.0, 4.0])
    };
    assert_eq!(w.velocities().len(), MAX_WHEELS);
    assert_eq!(w.efforts(), &[3.0, 4.0, 0.0, 0.0]);
    let two = WheelState::two_sided(5, 1, [1.0, 2.0], [3.0, 4.0]);
    assert_eq!(two.velocities(), &[1.0, 2.0]);
    assert!(two.velocity_valid() && two.effort_valid());
}
