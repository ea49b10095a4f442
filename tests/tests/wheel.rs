//! The wheel service end to end, with real processes: a publisher process
//! (`imu-publisher --wheel-every`) sends `WheelState` and `ImuSample`,
//! `terraind --wheel on` records, and the recording's `/joint_states` is
//! read by our reader and by the Python `mcap` + `mcap-ros2-support`
//! packages, then replayed; a wheel stream that stops does not stall the
//! IMU path; a rosbag2 bag with JointState (written by `rosbags`) replays.
//! Unique service names, a watchdog, no assertion about timing.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use terrain_daemon::services;
use terrain_log::{LogReader, ReadOptions, SensorRecord, StatusRecord, WHEEL_TOPIC};
use terrain_tests::*;

fn daemon(base: &str, model: &Path, record: Option<&Path>, wd: &Watchdog) -> Proc {
    let mut cmd = Command::new(terraind_bin());
    cmd.arg("--model").arg(model).args([
        "--service-base",
        base,
        "--status-period-ms",
        "100",
        "--wheel",
        "on",
        "--wait",
        "event",
    ]);
    match record {
        Some(dir) => cmd.arg("--record-dir").arg(dir),
        None => cmd.arg("--no-record"),
    };
    Proc::spawn(cmd, "terraind", wd)
}

/// Runs the publisher to the end; returns (IMU samples, wheel readings) sent.
fn publish(base: &str, wd: &Watchdog, extra: &[&str]) -> (u64, u64) {
    let mut cmd = Command::new(imu_publisher_bin());
    cmd.args(["--base", base, "--csv"])
        .arg(snow_run())
        .args(extra);
    let out = Proc::spawn(cmd, "imu-publisher", wd).wait();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let number = |prefix: &str| -> u64 {
        text.lines()
            .find_map(|l| l.strip_prefix(prefix))
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or_else(|| panic!("no `{prefix}N` in {text:?}"))
    };
    (number("published "), number("wheel "))
}

fn stop(d: Proc) -> String {
    d.signal("TERM");
    let out = d.wait();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(0), "terraind after SIGTERM:\n{err}");
    err
}

#[test]
fn wheel_readings_are_recorded_on_joint_states_read_by_both_readers_and_replayed() {
    require_python("mcap, mcap_ros2");
    let wd = Watchdog::new(Duration::from_secs(120));
    let dir = scratch("wheel-record");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("wheel-rec");
    let rec = dir.join("rec");
    let d = daemon(&base, &model, Some(&rec), &wd);
    let node = services::node("test-wheel-rec-status").unwrap();
    let status = status_subscriber(&node, &base);
    // 3000 samples, a wheel reading after every 10th; reading 50 has a NaN.
    let (samples, readings) = publish(
        &base,
        &wd,
        &[
            "--rate",
            "2000",
            "--to",
            "3000",
            "--wheel-every",
            "10",
            "--wheel-nan",
            "50",
        ],
    );
    assert_eq!((samples, readings), (3000, 300));
    let live = latest_status(&status, |s| s.samples_in >= samples);
    assert_eq!(live.samples_in, 3000, "{live:?}");
    assert_eq!(live.estimates_out, (3000 - 128) / 100 + 1, "{live:?}");
    let err = stop(d);
    assert!(err.contains("wheel_readings=300"), "{err}");

    let files = mcap_files(&rec);
    assert_eq!(files.len(), 1, "{files:?}");
    let log = LogReader::open(&files[0], &ReadOptions::default()).unwrap();
    let imu_times: Vec<u64> = terrain_eval::dataset::read_imu_csv(&snow_run())
        .unwrap()
        .samples
        .iter()
        .map(|r| r.timestamp_ns)
        .collect();
    let wheels: Vec<_> = log
        .wheels(None)
        .unwrap()
        .collect::<Result<Vec<_>, _>>()
        .unwrap();
    assert_eq!(wheels.len(), 300);
    for (k, w) in wheels.iter().enumerate() {
        let sent = wheel_reading(k as u64, imu_times[10 * k] + 1_000_000);
        assert_eq!(w.timestamp_ns, sent.timestamp_ns, "reading {k}");
        assert_eq!(
            (w.n_wheels, w.velocity_valid, w.effort_valid),
            (2, true, true)
        );
        assert_eq!(w.effort, sent.effort, "reading {k}");
        if k == 50 {
            assert!(w.velocity[0].is_nan() && w.velocity[1] == sent.velocity[1]);
        } else {
            assert_eq!(w.velocity, sent.velocity, "reading {k}");
        }
    }
    // One stream in the daemon's handling order (log time): readings
    // interleaved with the samples, none lost.
    let merged: Vec<SensorRecord> = log
        .sensors(None, None)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(merged.len(), 3300);
    assert!(
        merged
            .windows(2)
            .all(|p| p[0].log_time_ns() <= p[1].log_time_ns())
    );
    let first_wheel = merged
        .iter()
        .position(|r| matches!(r, SensorRecord::Wheel(_)))
        .unwrap();
    assert!(
        first_wheel < 100,
        "the first reading is logged at {first_wheel}"
    );
    // The last status record carries the wheel counters (Status.v1 cannot).
    let statuses: Vec<StatusRecord> = log
        .json::<StatusRecord>(terrain_log::STATUS_TOPIC)
        .unwrap()
        .map(|r| r.unwrap().1)
        .collect();
    let w = statuses
        .last()
        .and_then(|s| s.wheel)
        .expect("wheel counters");
    assert_eq!(
        (
            w.readings_in,
            w.accepted,
            w.invalid,
            w.time_faults,
            w.seq_lost
        ),
        (300, 299, 1, 0, 0),
        "{w:?}"
    );

    // The independent reader: every message, our joint names, the values.
    let py: serde_json::Value =
        serde_json::from_str(&python_read_mcap(&files[0], "complete")).unwrap();
    assert!(py["error"].is_null(), "{py}");
    assert_eq!(py["topics"][WHEEL_TOPIC], 300);
    let rows = py["joint_states"][WHEEL_TOPIC].as_array().unwrap();
    for (k, row) in rows.iter().enumerate() {
        let sent = wheel_reading(k as u64, imu_times[10 * k] + 1_000_000);
        assert_eq!(row[0], sent.timestamp_ns);
        assert_eq!(row[3], serde_json::json!(["left_wheel", "right_wheel"]));
        let v0 = if k == 50 {
            serde_json::json!("NaN")
        } else {
            serde_json::json!(sent.velocity[0])
        };
        assert_eq!(row[5], serde_json::json!([v0, sent.velocity[1]]), "{row}");
        assert_eq!(row[6], serde_json::json!(&sent.effort[..2]), "{row}");
    }

    // The replay reads /joint_states with the IMU, repeats every estimate,
    // and writes the readings again.
    let replayed = dir.join("replay.mcap");
    let o = replay_to(&files[0], &model, &replayed);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("wheel readings on /joint_states: 300 read, 299 kept by the engine"),
        "{err}"
    );
    assert!(
        err.contains("wheel reading 51") && err.contains("velocity[0] is NaN"),
        "{err}"
    );
    assert_eq!(estimates_of(&files[0]), estimates_of(&replayed));
    let again = LogReader::open(&replayed, &ReadOptions::default()).unwrap();
    assert_eq!(again.wheels(None).unwrap().count(), 300);
    wd.disarm();
}

#[test]
fn a_wheel_stream_that_stops_never_stalls_the_imu_path() {
    let wd = Watchdog::new(Duration::from_secs(120));
    let dir = scratch("wheel-stops");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("wheel-stops");
    let d = daemon(&base, &model, None, &wd);
    let node = services::node("test-wheel-stops-status").unwrap();
    let status = status_subscriber(&node, &base);
    // The wheel process "dies" at sample 1000; the IMU runs on to 3000.
    let (samples, readings) = publish(
        &base,
        &wd,
        &[
            "--rate",
            "3000",
            "--to",
            "3000",
            "--wheel-every",
            "10",
            "--wheel-until",
            "1000",
        ],
    );
    assert_eq!((samples, readings), (3000, 100));
    let s = latest_status(&status, |s| s.samples_in >= samples);
    assert_eq!(s.samples_in, 3000, "{s:?}");
    assert_eq!(s.samples_accepted, 3000, "{s:?}");
    assert_eq!(s.estimates_out, (3000 - 128) / 100 + 1, "{s:?}");
    let err = stop(d);
    assert!(
        err.contains("wheel_readings=100") && err.contains("wheel_accepted=100"),
        "{err}"
    );
    wd.disarm();
}

#[test]
fn a_rosbag2_bag_with_joint_states_replays_with_its_wheel_readings() {
    require_python("rosbags, numpy");
    let dir = scratch("wheel-rosbag");
    let model = train_model(&dir, "az,ax");
    let bag = dir.join("bag");
    let o = Command::new("python3")
        .arg("-B")
        .arg(workspace_root().join("crates/terrain-log/tests/python/write_rosbag.py"))
        .arg(&bag)
        .arg("--wheels")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = dir.join("bag.csv");
    let o = Command::new(terraind_bin())
        .arg("--replay")
        .arg(&bag)
        .arg("--model")
        .arg(&model)
        .args(["--topic", "/imu", "--out"])
        .arg(&csv)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("replayed 3000 samples, 29 windows"), "{err}");
    // 600 messages: 3 are not wheel readings (skipped, the first named),
    // one has a NaN (the engine refuses it, named by field).
    assert!(
        err.contains("wheel readings on /joint_states: 597 read, 596 kept by the engine"),
        "{err}"
    );
    assert!(err.contains("3 wheel messages skipped"), "{err}");
    assert!(err.contains("1 wheel readings refused"), "{err}");
    assert!(
        err.contains("velocity and effort are both empty") && err.contains("/joint_states"),
        "{err}"
    );
    assert!(err.contains("velocity[0] is NaN"), "{err}");
}

/// `publish_wheels.py` reading `k` (the same arithmetic, exact in binary).
fn python_reading(k: u64) -> ([f64; 4], [f64; 4], u64) {
    let x = k as f64;
    (
        [0.5 + x / 64.0, 0.25 - x / 128.0, 1.0 + x / 32.0, -x / 16.0],
        [2.0 + x / 8.0, 3.0 + x / 8.0, 4.0 + x / 8.0, 5.0 + x / 8.0],
        1_000_000_000 + k * 50_000_000,
    )
}

#[test]
fn a_python_wheel_process_publishes_through_the_ctypes_mirror() {
    require_python("iceoryx2");
    let wd = Watchdog::new(Duration::from_secs(120));
    let dir = scratch("wheel-python");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("wheel-py");
    let rec = dir.join("rec");
    let d = daemon(&base, &model, Some(&rec), &wd);
    let mut cmd = Command::new("python3");
    cmd.arg("-B")
        .arg(workspace_root().join("tests/python/publish_wheels.py"))
        .args([&base, "40", "40"]);
    let out = Proc::spawn(cmd, "python wheel publisher", &wd).wait();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "sent 40");
    let err = stop(d);
    assert!(err.contains("wheel_readings=40"), "{err}");
    let files = mcap_files(&rec);
    let log = LogReader::open(&files[0], &ReadOptions::default()).unwrap();
    let wheels: Vec<_> = log
        .wheels(None)
        .unwrap()
        .collect::<Result<Vec<_>, _>>()
        .unwrap();
    assert_eq!(wheels.len(), 40);
    for (k, w) in wheels.iter().enumerate() {
        let (velocity, effort, t) = python_reading(k as u64);
        assert_eq!((w.timestamp_ns, w.n_wheels, w.by_name), (t, 4, true), "{k}");
        assert_eq!((w.velocity, w.effort), (velocity, effort), "reading {k}");
    }
    wd.disarm();
}
