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
