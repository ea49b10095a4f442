//! Write → read back, by `LogReader` and by the Python `mcap` package.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::{Duration, Instant};

use common::*;
use serde_json::Value;
use terrain_log::{
    ClusterRecord, Compression, EstimateRecord, FeaturesRecord, IMU_SCHEMA_NAME, IMU_TOPIC,
    JsonRecord, LabelRecord, LogError, LogReader, LogWriter, LogWriterParams, ReadOptions,
    Recorder, RecorderParams, StatusRecord,
};

fn params(dir: &std::path::Path) -> LogWriterParams {
    LogWriterParams {
        dir: dir.to_path_buf(),
        chunk_bytes: 16 << 10,
        ..LogWriterParams::default()
    }
}

fn imu_of(report: &Value, topic: &str) -> Vec<Value> {
    report["imu"][topic].as_array().cloned().unwrap_or_default()
}

#[test]
fn every_channel_round_trips_through_both_readers() {
    let dir = scratch("round-trip");
    let files = write_drive(params(&dir), 3000);
    assert_eq!(files.len(), 1);
    let log = LogReader::open(&files[0], &ReadOptions::default()).unwrap();
    assert!(log.has_summary() && log.truncation().is_none());
    assert!(
        log.segment_count() > 10,
        "small chunks: {}",
        log.segment_count()
    );

    let imu = log.imu_channel(None).unwrap();
    assert_eq!(
        (
            imu.topic.as_str(),
            imu.schema_name.as_str(),
            imu.schema_encoding.as_str(),
            imu.message_encoding.as_str()
        ),
        (IMU_TOPIC, IMU_SCHEMA_NAME, "ros2msg", "cdr")
    );
    assert_eq!(imu.message_count, Some(3000));
    let readings: Vec<_> = log.imu(None).unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(readings.len(), 3000);
    for (i, r) in readings.iter().enumerate() {
        let (t, a, g) = reading(i as u64);
        assert_eq!(
            (r.timestamp_ns, r.log_time_ns, r.accel, r.gyro),
            (t, t, a, g),
            "sample {i}"
        );
    }

    let estimates: Vec<(u64, EstimateRecord)> =
        log.records().unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(estimates.len(), 29);
    for (w, (log_time, e)) in estimates.iter().enumerate() {
        assert_eq!(e, &estimate(w as u64));
        assert_eq!(*log_time, e.window_end_ns);
    }
    let feats: Vec<(u64, FeaturesRecord)> =
        log.records().unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(
        feats.iter().map(|f| f.1.clone()).collect::<Vec<_>>(),
        (0..29).map(features).collect::<Vec<_>>()
    );
    assert_eq!(
        feats[2].1.features.names().collect::<Vec<_>>(),
        ["az.lb0", "az.lb1", "ax.lb0"]
    );
    let statuses: Vec<(u64, StatusRecord)> =
        log.records().unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(statuses.len(), 30);
    assert_eq!(statuses[0], (reading(50).0 - STATUS_LAG_NS, status(0)));
    let labels: Vec<(u64, LabelRecord)> = log.records().unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(
        labels
            .iter()
            .map(|l| l.1.label.as_str())
            .collect::<Vec<_>>(),
        ["asphalt", "grass", "gravel"]
    );
    let none: Vec<_> = log.records::<ClusterRecord>().unwrap().collect();
    assert!(none.is_empty());

    // All channels merged: globally in log-time order despite the lagging status.
    let mut all = log.messages();
    let (mut n, mut last) = (0, 0);
    while let Some(m) = all.next_message() {
        let m = m.unwrap();
        assert!(m.log_time >= last, "message {n} goes back in time");
        last = m.log_time;
        n += 1;
    }
    assert_eq!(n, 3000 + 29 * 2 + 30 + 3);

    // The independent reader agrees on every value.
    let py = python_validates(&files[0]);
    assert_eq!(py["messages"], n);
    let py_imu = imu_of(&py, IMU_TOPIC);
    assert_eq!(py_imu.len(), 3000);
    for (i, row) in py_imu.iter().enumerate() {
        let (t, a, g) = reading(i as u64);
        let f = |k: usize| row[k].as_f64().unwrap();
        assert_eq!(row[0].as_u64().unwrap(), t);
        assert_eq!([f(2), f(3), f(4)], a, "python accel {i}");
        assert_eq!([f(5), f(6), f(7)], g, "python gyro {i}");
        assert_eq!(row[8], "imu_link");
    }
    let py_est = py["json"][EstimateRecord::TOPIC].as_array().unwrap();
    for (w, v) in py_est.iter().enumerate() {
        assert_eq!(v, &serde_json::to_value(estimate(w as u64)).unwrap());
    }
    assert_eq!(py["topics"][StatusRecord::TOPIC], 30);
}

#[test]
fn rotation_by_size_splits_into_valid_files() {
    let dir = scratch("rotate-size");
    let files = write_drive(
        LogWriterParams {
            rotate_bytes: Some(64 << 10),
            chunk_bytes: 4 << 10,
            rotate_after: None,
            compression: Compression::Lz4,
            ..params(&dir)
        },
        6000,
    );
    assert!(files.len() >= 3, "{} files", files.len());
    let mut next = 0u64;
    for (k, f) in files.iter().enumerate() {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with("terraind_") && name.ends_with(&format!("_{k:04}.mcap")),
            "{name}"
        );
        // Past the limit by at most one chunk (4 KiB before lz4) and the
        // summary, which repeats every schema (the two ros2msg texts of Imu
        // and JointState are about 5 KiB of it): 20 KiB of slack.
        let size = std::fs::metadata(f).unwrap().len();
        assert!(size < (64 << 10) + (20 << 10), "{name} is {size} bytes");
        let log = LogReader::open(f, &ReadOptions::default()).unwrap();
        for r in log.imu(None).unwrap() {
            assert_eq!(r.unwrap().timestamp_ns, reading(next).0);
            next += 1;
        }
        let py = python_validates(f);
        assert_eq!(
            py["topics"][IMU_TOPIC],
            log.imu_channel(None).unwrap().message_count.unwrap()
        );
    }
    assert_eq!(next, 6000);
}

#[test]
fn rotation_by_log_time_span() {
    let dir = scratch("rotate-time");
    let files = write_drive(
        LogWriterParams {
            rotate_after: Some(Duration::from_secs(10)),
            rotate_bytes: None,
            compression: Compression::None,
            ..params(&dir)
        },
        5000,
    );
    assert_eq!(files.len(), 5);
    for (k, f) in files.iter().enumerate() {
        let log = LogReader::open(f, &ReadOptions::default()).unwrap();
        let ts: Vec<u64> = log
            .imu(None)
            .unwrap()
            .map(|r| r.unwrap().timestamp_ns)
            .collect();
        let k = k as u64;
        assert_eq!(
            ts,
            (1000 * k..1000 * (k + 1))
                .map(|i| reading(i).0)
                .collect::<Vec<_>>()
        );
        python_validates(f);
    }
}

#[test]
fn timer_flush_makes_written_data_durable_while_the_file_is_open() {
    let dir = scratch("flush-timer");
    let mut log = LogWriter::create(LogWriterParams {
        flush_interval: Duration::from_millis(50),
        ..params(&dir)
    })
    .unwrap();
    for i in 0..10 {
        let (t, a, g) = reading(i);
        log.write_imu_reading(t, a, g).unwrap();
    }
    let path = log.current_path().unwrap().to_path_buf();
    let snapshot = dir.join("snapshot-before.mcap");
    std::fs::copy(&path, &snapshot).unwrap();
    let truncated = ReadOptions {
        allow_truncated: true,
        ..ReadOptions::default()
    };
    // Nothing closed yet: the open chunk is not readable.
    let before = LogReader::open(&snapshot, &truncated).unwrap();
    assert_eq!(before.imu(None).map(|m| m.count()).unwrap_or(0), 0);

    std::thread::sleep(Duration::from_millis(60));
    assert!(log.flush_if_due(Instant::now()).unwrap());
    assert!(
        !log.flush_if_due(Instant::now()).unwrap(),
        "nothing due right after a flush"
    );
    let snapshot = dir.join("snapshot-after.mcap");
    std::fs::copy(&path, &snapshot).unwrap();
    match LogReader::open(&snapshot, &ReadOptions::default()) {
        Err(LogError::Truncated { .. }) => {}
        other => panic!("expected Truncated, got {other:?}"),
    }
    let after = LogReader::open(&snapshot, &truncated).unwrap();
    assert!(after.truncation().is_some());
    assert_eq!(after.imu(None).unwrap().count(), 10);
    let py = python_read(&snapshot, "partial");
    assert_eq!(imu_of(&py, IMU_TOPIC).len(), 10, "{py}");
    let files = log.finish().unwrap();
    assert_eq!(python_validates(&files[0])["messages"], 10);
}

#[derive(Debug, Clone, Copy)]
enum Item {
    Imu(u64),
    Estimate(u64),
}

fn handle(w: &mut LogWriter, item: Item) -> Result<(), LogError> {
    match item {
        Item::Imu(i) => {
            let (t, a, g) = reading(i);
            w.write_imu_reading(t, a, g)
        }
        Item::Estimate(k) => {
            let e = estimate(k);
            w.write_record(e.window_end_ns, &e)
        }
    }
}

#[test]
fn recorder_writes_everything_it_accepts() {
    let dir = scratch("recorder");
    let writer = LogWriter::create(params(&dir)).unwrap();
    let mut rec = Recorder::spawn(
        writer,
        RecorderParams {
            capacity: 256,
            ..RecorderParams::default()
        },
        handle,
    )
    .unwrap();
    for i in 0..5000 {
        let mut item = Item::Imu(i);
        // This producer may wait (a test); the daemon would drop and count instead.
        while let Err(back) = rec.push(item) {
            item = back;
            std::thread::yield_now();
        }
        if i % 100 == 99 {
            let _ = rec.push(Item::Estimate(i / 100));
        }
    }
    let stats = rec.stats();
    assert!(stats.high_water >= 1 && stats.high_water <= 256 && stats.capacity == 256);
    let pushed = stats.pushed;
    let report = rec.close().unwrap();
    assert_eq!(report.write_errors, 0, "{:?}", report.first_error);
    assert_eq!(report.written, pushed);
    let log = LogReader::open(&report.files[0], &ReadOptions::default()).unwrap();
    assert_eq!(log.imu(None).unwrap().count(), 5000);
    python_validates(&report.files[0]);
}

#[test]
fn a_full_recorder_queue_is_counted_and_never_blocks() {
    let dir = scratch("recorder-full");
    let writer = LogWriter::create(params(&dir)).unwrap();
    let slow = |w: &mut LogWriter, item: Item| {
        std::thread::sleep(Duration::from_millis(1));
        handle(w, item)
    };
    let mut rec = Recorder::spawn(
        writer,
        RecorderParams {
            capacity: 16,
            ..RecorderParams::default()
        },
        slow,
    )
    .unwrap();
    let mut refused = 0u64;
    for i in 0..2000 {
        if rec.push(Item::Imu(i)).is_err() {
            refused += 1;
        }
    }
    let stats = rec.stats();
    assert!(
        refused > 0,
        "a 16-slot queue behind a 1 ms handler must fill"
    );
    assert_eq!(stats.queue_full, refused);
    assert_eq!(stats.pushed + stats.queue_full, 2000);
    assert_eq!(stats.high_water, 16);
    let report = rec.close().unwrap();
    assert_eq!(
        report.written, stats.pushed,
        "everything accepted is written"
    );
    let log = LogReader::open(&report.files[0], &ReadOptions::default()).unwrap();
    assert_eq!(log.imu(None).unwrap().count() as u64, stats.pushed);
    assert_eq!(python_validates(&report.files[0])["messages"], stats.pushed);
}

#[test]
fn dropping_writer_and_recorder_finish_the_file() {
    let dir = scratch("drop");
    let path = {
        let mut log = LogWriter::create(params(&dir)).unwrap();
        let (t, a, g) = reading(0);
        log.write_imu_reading(t, a, g).unwrap();
        log.current_path().unwrap().to_path_buf()
    };
    let log = LogReader::open(&path, &ReadOptions::default()).unwrap();
    assert!(log.has_summary());
    assert_eq!(log.imu(None).unwrap().count(), 1);
    {
        let writer = LogWriter::create(LogWriterParams {
            prefix: "rec".into(),
            ..params(&dir)
        })
        .unwrap();
        let mut rec = Recorder::spawn(writer, RecorderParams::default(), handle).unwrap();
        rec.push(Item::Imu(0)).unwrap();
    }
    let files = terrain_log::log_files(&dir).unwrap();
    let rec_file = files
        .iter()
        .find(|f| f.file_name().unwrap().to_string_lossy().starts_with("rec_"))
        .unwrap();
    assert!(
        LogReader::open(rec_file, &ReadOptions::default())
            .unwrap()
            .has_summary()
    );
    assert_eq!(files.len(), 2);
    for f in &files {
        assert_eq!(python_validates(f)["messages"], 1);
    }
}

#[test]
fn invalid_records_are_refused_with_the_field() {
    let dir = scratch("invalid-records");
    let mut log = LogWriter::create(params(&dir)).unwrap();
    let mut e = estimate(0);
    e.posterior.0[1].1 = f64::NAN;
    let err = log.write_record(e.window_end_ns, &e).unwrap_err();
    assert_eq!(
        err.to_string(),
        "invalid /terrain/estimate record: posterior.grass is NaN, not a finite number"
    );
    let label = LabelRecord {
        start_ns: 10,
        end_ns: Some(5),
        label: "grass".into(),
    };
    assert!(matches!(
        log.write_record(10, &label),
        Err(LogError::InvalidRecord { .. })
    ));
    let err = log
        .write_imu_reading(u64::MAX, [0.0; 3], [0.0; 3])
        .unwrap_err();
    assert!(matches!(
        err,
        LogError::TimestampOutOfRange {
            timestamp_ns: u64::MAX
        }
    ));
    log.finish().unwrap();
}

#[test]
fn status_record_mirrors_the_shared_memory_status() {
    let shm: Vec<&str> = terrain_msgs::Status::FIELDS
        .iter()
        .map(|f| f.name)
        .filter(|n| *n != "reserved")
        .collect();
    assert_eq!(StatusRecord::FIELD_NAMES, shm.as_slice());
    let json = serde_json::to_value(StatusRecord::default()).unwrap();
    let keys: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    let mut names = shm.clone();
    names.sort_unstable();
    let mut keys = keys;
    keys.sort_unstable();
    assert_eq!(keys, names);
}

/// A tiny validator for the JSON Schema subset our schemas use (type,
/// properties, required, additionalProperties, items, minimum, maximum, minLength).
fn validate(schema: &Value, v: &Value, at: &str) -> Result<(), String> {
    let ty = schema["type"].as_str().unwrap_or("any");
    let ok = match ty {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "integer" => v.is_u64() || v.is_i64(),
        "number" => v.is_number(),
        _ => true,
    };
    if !ok {
        return Err(format!("{at}: {v} is not {ty}"));
    }
    if let (Some(min), Some(x)) = (schema["minimum"].as_f64(), v.as_f64())
        && x < min
    {
        return Err(format!("{at}: {x} < {min}"));
    }
    if let (Some(max), Some(x)) = (schema["maximum"].as_f64(), v.as_f64())
        && x > max
    {
        return Err(format!("{at}: {x} > {max}"));
    }
    if let (Some(min), Some(s)) = (schema["minLength"].as_u64(), v.as_str())
        && (s.len() as u64) < min
    {
        return Err(format!("{at}: too short"));
    }
    if let Some(obj) = v.as_object() {
        for r in schema["required"].as_array().into_iter().flatten() {
            let r = r.as_str().unwrap();
            if !obj.contains_key(r) {
                return Err(format!("{at}: missing required {r}"));
            }
        }
        for (k, x) in obj {
            match schema["properties"].get(k) {
                Some(s) => validate(s, x, &format!("{at}.{k}"))?,
                None => match schema.get("additionalProperties") {
                    Some(s) if s.is_object() => validate(s, x, &format!("{at}.{k}"))?,
                    _ if schema.get("properties").is_some() => {
                        return Err(format!("{at}: {k} is not in the schema"));
                    }
                    _ => {}
                },
            }
        }
    }
    if let (Some(items), Some(arr)) = (schema.get("items"), v.as_array()) {
        for (i, x) in arr.iter().enumerate() {
            validate(items, x, &format!("{at}[{i}]"))?;
        }
    }
    Ok(())
}

fn check_schema<R: JsonRecord>(record: &R) {
    let schema: Value = serde_json::from_str(R::SCHEMA).unwrap();
    assert_eq!(schema["title"], R::SCHEMA_NAME);
    let v = serde_json::to_value(record).unwrap();
    validate(&schema, &v, R::TOPIC).unwrap();
    // Every property the schema lists is one the record writes.
    for k in schema["properties"].as_object().unwrap().keys() {
        let optional = !schema["required"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r == k);
        assert!(
            v.get(k).is_some() || optional,
            "{}: schema property {k} never written",
            R::TOPIC
        );
    }
}

#[test]
fn records_validate_against_their_json_schemas() {
    check_schema(&estimate(3));
    check_schema(&features(1));
    check_schema(&status(4));
    check_schema(&LabelRecord {
        start_ns: 1,
        end_ns: Some(2),
        label: "grass".into(),
    });
    check_schema(&ClusterRecord {
        window_start_ns: 1,
        window_end_ns: 2,
        cluster: 3,
        posterior: Some(vec![0.25, 0.75]),
    });
    let mut bad = serde_json::to_value(estimate(0)).unwrap();
    bad["window_size"] = Value::from("128");
    let schema: Value = serde_json::from_str(EstimateRecord::SCHEMA).unwrap();
    assert!(
        validate(&schema, &bad, "estimate").is_err(),
        "the validator checks types"
    );
}

/// Wheel readings of 1, 2 and 4 wheels on `/joint_states`: read back by our
/// reader (the same records, merged with the IMU by log time) and by the
/// Python `mcap` + `mcap-ros2-support` decoder (names, stamps, values, NaN).
#[test]
fn wheel_readings_round_trip_through_both_readers() {
    use terrain_log::{JOINT_STATE_SCHEMA_NAME, SensorRecord, WHEEL_TOPIC, WheelRecord};
    let dir = scratch("wheel-round-trip");
    let mut log = LogWriter::create(params(&dir)).unwrap();
    let wheel = |k: u64| {
        let (t, ..) = reading(5 * k);
        let n = [2u32, 4, 1][(k % 3) as usize];
        let x = k as f64;
        let mut r = WheelRecord {
            timestamp_ns: t + 2_500_000,
            log_time_ns: t + 3_000_000,
            velocity: [0.0; 4],
            effort: [0.0; 4],
            n_wheels: n,
            velocity_valid: k % 7 != 3,
            // Never both invalid (such a reading is refused, tested in src).
            effort_valid: k % 11 != 5 || k % 7 == 3,
            by_name: n != 1,
        };
        for i in 0..n as usize {
            if r.velocity_valid {
                r.velocity[i] = 0.25 * x - i as f64;
            }
            if r.effort_valid {
                r.effort[i] = 10.0 + 0.5 * x + i as f64;
            }
        }
        if k == 16 {
            r.velocity[1] = f64::NAN;
        }
        r
    };
    for i in 0..500u64 {
        let (t, a, g) = reading(i);
        log.write_imu_reading(t, a, g).unwrap();
        if i.is_multiple_of(5) {
            log.write_wheel_reading(&wheel(i / 5)).unwrap();
        }
    }
    let files = log.finish().unwrap();
    let log = LogReader::open(&files[0], &ReadOptions::default()).unwrap();
    let c = log.wheel_channel(None).unwrap().unwrap();
    assert_eq!(
        (
            c.topic.as_str(),
            c.schema_name.as_str(),
            c.schema_encoding.as_str()
        ),
        (WHEEL_TOPIC, JOINT_STATE_SCHEMA_NAME, "ros2msg")
    );
    assert_eq!(c.message_count, Some(100));
    let back: Vec<WheelRecord> = log.wheels(None).unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(back.len(), 100);
    for (k, r) in back.iter().enumerate() {
        let w = wheel(k as u64);
        if k == 16 {
            assert!(r.velocity[1].is_nan());
            assert_eq!((r.velocity[0], r.effort), (w.velocity[0], w.effort));
        } else {
            assert_eq!(*r, w, "reading {k}");
        }
    }
    let merged: Vec<SensorRecord> = log
        .sensors(None, None)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(merged.len(), 600);
    assert!(matches!(merged[1], SensorRecord::Wheel(w) if w.timestamp_ns == wheel(0).timestamp_ns));
    assert!(matches!(merged[2], SensorRecord::Imu(r) if r.timestamp_ns == reading(1).0));

    let py = python_validates(&files[0]);
    assert_eq!(py["topics"][WHEEL_TOPIC], 100);
    let rows = py["joint_states"][WHEEL_TOPIC].as_array().unwrap();
    let names = |n: u32| -> Vec<&str> {
        match n {
            1 => vec!["wheel_0"],
            2 => vec!["left_wheel", "right_wheel"],
            _ => vec![
                "front_left_wheel",
                "front_right_wheel",
                "rear_left_wheel",
                "rear_right_wheel",
            ],
        }
    };
    for (k, row) in rows.iter().enumerate() {
        let w = wheel(k as u64);
        let n = w.n_wheels as usize;
        assert_eq!(row[0], w.timestamp_ns, "{row}");
        assert_eq!(row[1], w.log_time_ns, "{row}");
        assert_eq!(row[2], "base_link");
        assert_eq!(row[3], serde_json::json!(names(w.n_wheels)));
        assert_eq!(row[4], serde_json::json!([]));
        let want = |valid: bool, v: &[f64]| -> Value {
            if !valid {
                return serde_json::json!([]);
            }
            v[..n]
                .iter()
                .map(|x| {
                    if x.is_nan() {
                        serde_json::json!("NaN")
                    } else {
                        serde_json::json!(x)
                    }
                })
                .collect()
        };
        assert_eq!(row[5], want(w.velocity_valid, &w.velocity), "{row}");
        assert_eq!(row[6], want(w.effort_valid, &w.effort), "{row}");
    }
}
