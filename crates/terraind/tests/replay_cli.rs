//! `terraind --replay` as a user runs it: CSV, our MCAP logs, rosbag2 bags
//! written by the Python `rosbags` library; outputs read back by the Python
//! `mcap` reader; bad inputs give a clear error or a counted fault.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;
use terrain_log::cdr::{Imu, Time};
use terrain_log::{LogWriter, LogWriterParams};

fn snow() -> PathBuf {
    mini().join("SNOW/imu_01.csv")
}

#[test]
fn csv_replay_prints_a_timeline_and_writes_the_estimate_csv() {
    let dir = scratch("replay-csv");
    let model = model(&dir, "az,ax");
    let out = ok(&replay(&snow(), &model, &[]));
    assert!(out.contains("terrain timeline of"), "{out}");
    assert!(out.contains("33 windows"), "{out}");
    assert!(out.lines().any(|l| l.contains("SNOW")), "{out}");

    let csv = dir.join("est.csv");
    let o = replay(&snow(), &model, &["--out", csv.to_str().unwrap()]);
    ok(&o);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let names = ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"];
    let mut header = "window_start_ns,window_end_ns,class,filtered_class,confidence".to_string();
    for p in ["p", "f"] {
        for n in names {
            header.push_str(&format!(",{p}_{n}"));
        }
    }
    assert_eq!(lines.next().unwrap(), header);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 33);
    for r in &rows {
        assert_eq!(r.len(), 15);
        assert!(names.contains(&r[2]) && names.contains(&r[3]), "{r:?}");
        let p: f64 = r[5..10].iter().map(|v| v.parse::<f64>().unwrap()).sum();
        let f: f64 = r[10..15].iter().map(|v| v.parse::<f64>().unwrap()).sum();
        assert!((p - 1.0).abs() < 1e-9 && (f - 1.0).abs() < 1e-9, "{r:?}");
    }
    assert_eq!(rows[1][0], "1000000000");
}

#[test]
fn mcap_output_is_read_by_python_and_replays_to_the_same_estimates() {
    let dir = scratch("replay-mcap");
    let model = model(&dir, "az,ax");
    let log = dir.join("drive.mcap");
    ok(&replay(&snow(), &model, &["--out", log.to_str().unwrap()]));
    let report = python_mcap(&log, "complete");
    assert!(report["error"].is_null(), "{}", report["error"]);
    assert_eq!(report["topics"]["/imu/data"], 3333);
    assert_eq!(report["topics"]["/terrain/features"], 33);
    assert_eq!(report["topics"]["/terrain/estimate"], 33);
    let imu = &report["imu"]["/imu/data"][100];
    assert_eq!(imu[0], 1_000_000_000u64, "stamp of sample 100");

    // CSV → estimates equals CSV → MCAP → estimates, byte for byte.
    let (a, b) = (dir.join("a.csv"), dir.join("b.csv"));
    ok(&replay(&snow(), &model, &["--out", a.to_str().unwrap()]));
    ok(&replay(&log, &model, &["--out", b.to_str().unwrap()]));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // The estimates in the log are those of the CSV.
    let est = &report["json"]["/terrain/estimate"];
    let csv = std::fs::read_to_string(&a).unwrap();
    for (i, line) in csv.lines().skip(1).enumerate() {
        let cols: Vec<&str> = line.split(',').collect();
        assert_eq!(
            est[i]["window_end_ns"].as_u64().unwrap().to_string(),
            cols[1]
        );
        assert_eq!(est[i]["filtered_class"], cols[3]);
        assert_eq!(
            est[i]["confidence"].as_f64().unwrap(),
            cols[4].parse::<f64>().unwrap()
        );
    }
    // --rate paces by the timestamps: 10 s of data at 100× takes ≥ 0.1 s.
    let short = dir.join("short.csv");
    let text = std::fs::read_to_string(snow()).unwrap();
    std::fs::write(
        &short,
        text.lines().take(1001).collect::<Vec<_>>().join("\n"),
    )
    .unwrap();
    let t = std::time::Instant::now();
    ok(&replay(&short, &model, &["--rate", "100"]));
    assert!(t.elapsed().as_secs_f64() >= 0.09);
}

/// A log of our format with 2000 samples at 100 Hz, and `edit` applied to
/// (index, timestamp, accel).
fn write_log(
    dir: &Path,
    name: &str,
    chunk: u64,
    edit: impl Fn(u64, &mut u64, &mut [f64; 3]),
) -> PathBuf {
    let sub = dir.join(name);
    std::fs::create_dir_all(&sub).unwrap();
    let mut w = LogWriter::create(LogWriterParams {
        dir: sub.clone(),
        chunk_bytes: chunk,
        ..LogWriterParams::default()
    })
    .unwrap();
    let data = terrain_eval::dataset::read_imu_csv(&snow()).unwrap();
    for (i, s) in data.samples.iter().take(2000).enumerate() {
        let (mut t, mut a) = (s.timestamp_ns, s.accel);
        edit(i as u64, &mut t, &mut a);
        // Log time keeps the order (as the daemon's receive time does); the
        // edited stamp is what the checks see.
        let msg = Imu::from_reading(Time::from_ns(t).unwrap(), "imu_link", a, s.gyro);
        w.write_imu(s.timestamp_ns, &msg).unwrap();
    }
    let files = w.finish().unwrap();
    files[0].clone()
}

#[test]
fn faulty_samples_in_a_log_are_counted_and_degrade() {
    let dir = scratch("replay-faults");
    let model = model(&dir, "az,ax");
    let clean = write_log(&dir, "clean", 1 << 20, |_, _, _| {});
    let faulty = write_log(&dir, "faulty", 1 << 20, |i, t, a| {
        match i {
            300..=309 => a[2] = f64::NAN, // a burst of NaN
            500 => a[0] = f64::INFINITY,
            700..=1000 => *t += 5_000_000_000, // a jump ahead: a gap, then backwards
            _ => {}
        }
    });
    let err = String::from_utf8_lossy(&replay(&clean, &model, &[]).stderr).into_owned();
    assert!(
        err.contains("19 windows (0 degraded)") && err.contains("faults: none"),
        "{err}"
    );
    let o = replay(&faulty, &model, &[]);
    let out = ok(&o);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(err.contains("11 non-finite"), "{err}");
    assert!(err.contains("time backwards"), "{err}");
    assert!(err.contains("gaps"), "{err}");
    assert!(!err.contains("(0 degraded)"), "{err}");
    assert!(out.contains("terrain timeline"), "{out}");
}

#[test]
fn damaged_logs_and_wrong_topics_give_clear_errors() {
    let dir = scratch("replay-damage");
    let model = model(&dir, "az,ax");
    let log = write_log(&dir, "small-chunks", 4096, |_, _, _| {});
    let bytes = std::fs::read(&log).unwrap();

    // Truncated (a killed recording): the complete chunks, with a warning.
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = replay(&cut, &model, &[]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning") && err.contains("truncated"),
        "{err}"
    );

    // Corrupt chunk: the error names the file and the record.
    let bad = dir.join("corrupt.mcap");
    let mut b = bytes.clone();
    let mid = b.len() / 3;
    for x in &mut b[mid..mid + 64] {
        *x ^= 0x5a;
    }
    std::fs::write(&bad, &b).unwrap();
    let err = fails(&replay(&bad, &model, &[]));
    assert!(err.contains("corrupt.mcap"), "{err}");

    // An oversized record length: refused before anything is allocated.
    let big = dir.join("oversized.mcap");
    let mut b = bytes.clone();
    let mut pos = 8;
    while b[pos] != 0x06 {
        let len = u64::from_le_bytes(b[pos + 1..pos + 9].try_into().unwrap());
        pos += 9 + len as usize;
    }
    b[pos + 1..pos + 9].copy_from_slice(&(1u64 << 40).to_le_bytes());
    std::fs::write(&big, &b).unwrap();
    let err = fails(&replay(&big, &model, &[]));
    assert!(err.contains("over the limit"), "{err}");

    // A topic of another schema, a missing topic.
    let err = fails(&replay(&log, &model, &["--topic", "/terrain/estimate"]));
    assert!(
        err.contains("/terrain/estimate") && err.contains("sensor_msgs/msg/Imu"),
        "{err}"
    );
    let err = fails(&replay(&log, &model, &["--topic", "/nope"]));
    assert!(err.contains("no topic /nope"), "{err}");

    // Not a log, not a CSV.
    let junk = dir.join("junk.bin");
    std::fs::write(&junk, b"\x00\x01\x02 not a csv\n").unwrap();
    fails(&replay(&junk, &model, &[]));
    // A missing file.
    let err = fails(&replay(&dir.join("missing.mcap"), &model, &[]));
    assert!(err.contains("missing.mcap"), "{err}");
    // An output of an unknown kind.
    let err = fails(&replay(&log, &model, &["--out", "x.txt"]));
    assert!(err.contains(".csv") && err.contains(".mcap"), "{err}");
    let err = fails(&replay(&log, &model, &["--rate=-1"]));
    assert!(err.contains("rate"), "{err}");
}

#[test]
fn a_model_for_other_features_is_refused() {
    let dir = scratch("replay-model");
    // A model of angular rates, on a CSV without them.
    let gyro_model = model(&dir, "gz");
    let no_gyro = dir.join("no_gyro.csv");
    let text = std::fs::read_to_string(snow()).unwrap();
    let mut out = String::from("time,ax,ay,az\n");
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        out.push_str(&format!("{},{},{},{}\n", c[0], c[4], c[5], c[6]));
    }
    std::fs::write(&no_gyro, out).unwrap();
    let err = fails(&replay(&no_gyro, &gyro_model, &[]));
    assert!(err.contains("angular rates") && err.contains("gz"), "{err}");

    // A model file whose parts disagree (the normaliser of other features).
    let good = model(&dir, "az,ax");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    m["features"]["channels"] = serde_json::json!(["az"]);
    let bad = dir.join("mismatch.json");
    std::fs::write(&bad, serde_json::to_string(&m).unwrap()).unwrap();
    let err = fails(&replay(&snow(), &bad, &[]));
    assert!(err.contains("mismatch.json"), "{err}");
    // Not a model at all.
    let err = fails(&replay(&snow(), &no_gyro, &[]));
    assert!(err.contains("no_gyro.csv"), "{err}");
}

#[test]
fn a_rosbag2_bag_from_python_rosbags_replays() {
    let dir = scratch("replay-rosbag");
    let model = model(&dir, "az,ax");
    let bag = dir.join("bag");
    let o = Command::new("python3")
        .arg("-B")
        .arg(root().join("crates/terrain-log/tests/python/write_rosbag.py"))
        .arg(&bag)
        .output()
        .expect("python3 with rosbags (pip install -r scripts/requirements-test.txt)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Two Imu topics: the replay will not guess.
    let err = fails(&replay(&bag, &model, &[]));
    assert!(
        err.contains("/imu, /imu_alt") && err.contains("choose"),
        "{err}"
    );
    let err = fails(&replay(&bag, &model, &["--topic", "/chatter"]));
    assert!(err.contains("std_msgs/msg/String"), "{err}");
    let csv = dir.join("bag.csv");
    let o = replay(
        &bag,
        &model,
        &["--topic", "/imu", "--out", csv.to_str().unwrap()],
    );
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    // 3000 samples at 100 Hz: (3000 - 128) / 100 + 1 windows.
    assert!(err.contains("replayed 3000 samples, 29 windows"), "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 29);
    // The bag's header stamps (not its later log times) frame the windows.
    let first: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(first[0], "1700000000000000000");
}
