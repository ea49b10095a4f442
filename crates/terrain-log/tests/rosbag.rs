//! A rosbag2 bag written by the Python `rosbags` library, read by `LogReader`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use terrain_log::{LogError, LogReader, ReadOptions, log_files};

const T0_NS: u64 = 1_700_000_000_000_000_000;

/// `value()` of write_rosbag.py, operation for operation.
fn value(topic: u64, i: u64, k: u64) -> f64 {
    (topic + 1) as f64 * 0.5 + i as f64 * 0.001 + k as f64 * 0.125
}

fn write_bag() -> std::path::PathBuf {
    rosbags_bag("rosbag")
}

#[test]
fn reads_a_rosbags_bag() {
    let bag = write_bag();
    let files = log_files(&bag).unwrap();
    assert_eq!(files, [bag.join("bag.mcap")]);
    let log = LogReader::open(&files[0], &ReadOptions::default()).unwrap();
    assert!(log.has_summary());

    // Two Imu topics: the reader will not guess.
    match log.imu_channel(None) {
        Err(e @ LogError::AmbiguousImuTopic { .. }) => {
            assert!(e.to_string().contains("/imu, /imu_alt"), "{e}");
        }
        other => panic!("{other:?}"),
    }

    let imu: Vec<_> = log
        .imu(Some("/imu"))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(imu.len(), 3000);
    for (i, r) in imu.iter().enumerate() {
        let i = i as u64;
        let stamp = T0_NS + i * 10_000_000;
        // Timestamp is header.stamp; the log time is the (later) receive time.
        assert_eq!((r.timestamp_ns, r.log_time_ns), (stamp, stamp + 500_000));
        assert_eq!(
            r.accel,
            [value(0, i, 25), value(0, i, 26), value(0, i, 27)],
            "sample {i}"
        );
        assert_eq!(
            r.gyro,
            [value(0, i, 13), value(0, i, 14), value(0, i, 15)],
            "sample {i}"
        );
    }
    let alt: Vec<_> = log
        .imu(Some("/imu_alt"))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(alt.len(), 300);
    assert_eq!(alt[7].accel[2], value(1, 7, 27));
    assert_eq!(alt[7].timestamp_ns, alt[7].log_time_ns);

    // A topic of another type is refused, naming what it is.
    let err = log.imu(Some("/chatter")).err().unwrap();
    let text = err.to_string();
    assert!(matches!(err, LogError::WrongSchema { .. }), "{err:?}");
    assert!(
        text.contains("/chatter")
            && text.contains("std_msgs/msg/String")
            && text.contains("sensor_msgs/msg/Imu"),
        "{text}"
    );
    assert!(matches!(
        log.imu(Some("/nope")),
        Err(LogError::TopicNotFound { .. })
    ));

    // Every message of all three topics, in log-time order.
    let mut cursor = log.messages();
    let (mut n, mut last) = (0, 0);
    while let Some(m) = cursor.next_message() {
        let m = m.unwrap();
        assert!(m.log_time >= last);
        last = m.log_time;
        n += 1;
    }
    assert_eq!(n, 3310);
}

/// `/joint_states` of a bag written by `rosbags` (write_rosbag.py
/// `--wheels`): the wheel records in the right order by name, the bad
/// messages as errors naming topic, place and field, and our encoder
/// repeating rosbags' bytes exactly.
#[test]
fn reads_the_joint_states_of_a_rosbags_bag() {
    use terrain_log::cdr::{JointStateOut, decode_joint_state, encode_joint_state};
    use terrain_log::{SensorRecord, WheelError};
    let bag = rosbags_bag_with("rosbag-wheels", &["--wheels"]);
    let files = log_files(&bag).unwrap();
    let log = LogReader::open(&files[0], &ReadOptions::default()).unwrap();
    assert_eq!(
        log.wheel_channel(None).unwrap().map(|c| c.topic.as_str()),
        Some("/joint_states")
    );
    let wheels: Vec<_> = log.wheels(None).unwrap().collect();
    assert_eq!(wheels.len(), 600);
    for (j, r) in wheels.iter().enumerate() {
        let j = j as u64;
        let stamp = T0_NS + j * 50_000_000 + 2_500_000;
        match (j, r) {
            (100, Err(LogError::Wheel { error, topic, .. })) => {
                assert_eq!(*error, WheelError::Empty);
                assert_eq!(topic, "/joint_states");
            }
            (200, Err(e @ LogError::Wheel { .. })) => {
                let text = e.to_string();
                assert!(
                    text.contains("/joint_states")
                        && text.contains("effort has 1 entries but name has 2")
                        && text.contains(&format!("log time {} ns", stamp + 1_000_000)),
                    "{text}"
                );
            }
            (300, Err(LogError::Wheel { error, .. })) => {
                assert_eq!(*error, WheelError::JointCount { joints: 5 });
            }
            (_, Ok(w)) => {
                assert!(![100, 200, 300].contains(&j), "message {j}: {w:?}");
                assert_eq!((w.timestamp_ns, w.log_time_ns), (stamp, stamp + 1_000_000));
                assert!(w.by_name && w.velocity_valid && w.effort_valid, "{w:?}");
                assert_eq!(w.n_wheels, 2);
                // Right first in the message, left first in the record.
                assert_eq!(w.effort, [value(2, j, 3), value(2, j, 2), 0.0, 0.0]);
                if j == 400 {
                    assert!(w.velocity[0].is_nan() && w.velocity[1] == value(2, j, 0));
                } else {
                    assert_eq!(w.velocity, [value(2, j, 1), value(2, j, 0), 0.0, 0.0]);
                }
            }
            (_, Err(e)) => panic!("message {j}: {e}"),
        }
    }

    // Every message re-encoded by us is rosbags' message, byte for byte.
    let mut cursor = log.messages_on(&["/joint_states"]).unwrap();
    let mut buf = Vec::new();
    let mut n = 0;
    while let Some(m) = cursor.next_message() {
        let m = m.unwrap();
        let js = decode_joint_state(m.data).unwrap();
        let names: Vec<&str> = js.name.iter().collect();
        let (p, v, e): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            js.position.iter().collect(),
            js.velocity.iter().collect(),
            js.effort.iter().collect(),
        );
        encode_joint_state(
            &JointStateOut {
                stamp: js.stamp,
                frame_id: js.frame_id,
                name: &names,
                position: &p,
                velocity: &v,
                effort: &e,
            },
            &mut buf,
        );
        assert_eq!(buf, m.data, "message {n}");
        n += 1;
    }
    assert_eq!(n, 600);

    // IMU and wheel records of one pass, in log-time order: a wheel
    // reading 3.5 ms after IMU sample 5j is between samples 5j and 5j + 1.
    let merged: Vec<SensorRecord> = log
        .sensors(Some("/imu"), None)
        .unwrap()
        .filter_map(Result::ok)
        .collect();
    assert_eq!(merged.len(), 3000 + 597);
    assert!(
        merged
            .windows(2)
            .all(|p| p[0].log_time_ns() <= p[1].log_time_ns())
    );
    let kinds: String = merged[..13]
        .iter()
        .map(|r| match r {
            SensorRecord::Imu(_) => 'i',
            SensorRecord::Wheel(_) => 'w',
        })
        .collect();
    assert_eq!(kinds, "iwiiiiiwiiiii");
}
