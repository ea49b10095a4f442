//! Wheel fusion end to end: the engine's streamed wheel features equal the
//! batch windowing's rows (`extract_windows`), a wheel model without wheel
//! readings degrades and counts instead of stalling, `terraind train` and
//! `terraind features` take `--wheel on`, and input without wheel data is
//! refused with a message that says so.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::sync::Arc;

use common::*;
use terrain_dsp::{Channel, Compression, FeatureConfig, RawSample, WheelFeatureParams};
use terrain_eval::dataset::{Dataset, WindowSet, extract_windows, open};
use terrain_filter::bayes_filter::BayesFilterParams;
use terrain_filter::model::{ClassifierKind, Model};
use terrain_filter::training::LabelledRows;
use terrain_filter::{Engine, EngineParams};

fn wheel_config() -> FeatureConfig {
    FeatureConfig {
        channels: Channel::SIX_AXES.to_vec(),
        compression: Compression::LOG,
        wheel: Some(WheelFeatureParams::default()),
        ..FeatureConfig::default()
    }
}

fn engine_for(data: &Dataset, config: &FeatureConfig) -> (Engine, WindowSet) {
    let set = extract_windows(data, config).unwrap();
    let labels = set.labels().unwrap();
    let rows = LabelledRows {
        x: &set.features,
        d: set.dim(),
        labels: &labels,
        groups: &set.run,
        n_classes: set.class_names.len(),
    };
    let all: Vec<usize> = (0..labels.len()).collect();
    let (z, model) = rows
        .fit(&all, &ClassifierKind::Gmm.default_params(), 0)
        .unwrap();
    let engine = Engine::new(
        config.clone(),
        z,
        Arc::new(model),
        BayesFilterParams::new(set.class_names.len()),
        EngineParams::default(),
    )
    .unwrap();
    (engine, set)
}

#[test]
fn streamed_wheel_features_equal_the_batch_rows() {
    let data = open(&[mini()]).unwrap();
    let (mut engine, set) = engine_for(&data, &wheel_config());
    assert!(engine.needs_wheel());
    for (r, rec) in data.recordings.iter().enumerate() {
        engine.reset();
        let mut wheel = rec.wheel.iter().peekable();
        let mut rows: Vec<Vec<f64>> = vec![];
        for (i, s) in rec.samples.iter().enumerate() {
            // The wheel service reports between IMU samples, as live.
            while let Some(w) = wheel.next_if(|w| w.timestamp_ns <= s.timestamp_ns) {
                engine.push_wheel(w).unwrap();
            }
            let raw = RawSample {
                reading: *s,
                seq: Some(i as u64),
                accel_valid: true,
                gyro_valid: rec.has_gyro,
            };
            if let Some(e) = engine.push(&raw).unwrap().estimate() {
                assert!(
                    !e.degraded,
                    "{} window at {}",
                    rec.run_id, e.window_start_ns
                );
                rows.push(engine.window_features().to_vec());
            }
        }
        let range = set.rows_of_run(r as u32);
        assert_eq!(rows.len(), range.len(), "{}", rec.run_id);
        for (row, i) in rows.iter().zip(range) {
            assert_eq!(row.as_slice(), set.row(i), "{} row {i}", rec.run_id);
        }
    }
    let c = engine.counters();
    assert_eq!((c.wheel_stale, c.degraded), (0, 0));
    let w = engine.wheel_counters();
    // Every reading up to each run's last IMU sample was offered and kept.
    let total: usize = data
        .recordings
        .iter()
        .map(|r| {
            let end = r.samples.last().unwrap().timestamp_ns;
            r.wheel.iter().filter(|w| w.timestamp_ns <= end).count()
        })
        .sum();
    assert_eq!(w.accepted as usize, total);
}

#[test]
fn a_wheel_model_without_wheel_readings_degrades_and_counts() {
    let data = open(&[mini()]).unwrap();
    let (mut engine, _) = engine_for(&data, &wheel_config());
    let rec = &data.recordings[0];
    let mut windows = 0u64;
    let cut = rec.samples.len() / 2;
    let mut wheel = rec.wheel.iter().peekable();
    for (i, s) in rec.samples.iter().enumerate() {
        // Wheel data for the first half only: then the stream stops.
        while let Some(w) = wheel.next_if(|w| i < cut && w.timestamp_ns <= s.timestamp_ns) {
            engine.push_wheel(w).unwrap();
        }
        if engine
            .push(&RawSample::from(*s))
            .unwrap()
            .estimate()
            .is_some()
        {
            windows += 1;
            let f = engine.window_features();
            assert!(f.iter().all(|v| v.is_finite()), "{f:?}");
        }
    }
    let c = engine.counters();
    assert!(windows > 20);
    assert!(c.wheel_stale > 0 && c.wheel_stale < windows, "{c:?}");
    assert_eq!(
        c.degraded, c.wheel_stale,
        "only the stale windows are degraded"
    );
}

#[test]
fn train_and_features_take_the_wheel_option() {
    let dir = scratch("wheel-cli");
    let out = dir.join("wheel.json");
    let o = train_small("all")
        .args(["--wheel", "on", "--input"])
        .arg(mini())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("44 features"), "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        json["features"]["wheel"],
        serde_json::json!({"max_age_ms": 1000.0}),
        "{text:.600}"
    );
    let model = Model::load(&out).unwrap();
    assert!(model.features.needs_wheel());
    assert_eq!(model.features.column_names()[43], "wheel.cur_per_speed");
    let again = Model::from_json(&serde_json::to_string(&model).unwrap(), &out).unwrap();
    assert_eq!(again, model, "the model file round-trips");
    let engine = model.engine(EngineParams::default()).unwrap();
    assert!(engine.needs_wheel());
    // The wheel files it read are among the hashed inputs.
    let hashed = json["provenance"]["inputs"].to_string();
    assert!(
        hashed.contains("pro_00.csv") && hashed.contains("imu_00.csv"),
        "{hashed:.300}"
    );

    let feat = dir.join("features.csv");
    let o = terraind()
        .args(["features", "--channels", "az", "--wheel", "on", "--input"])
        .arg(mini())
        .arg("--out")
        .arg(&feat)
        .output()
        .unwrap();
    ok(&o);
    let header = std::fs::read_to_string(&feat).unwrap();
    let header = header.lines().next().unwrap();
    assert!(
        header.ends_with("az.lb5,wheel.cur_l,wheel.cur_r,wheel.cur_sd,wheel.vel_l,wheel.vel_r,wheel.turn,wheel.speed,wheel.cur_per_speed"),
        "{header}"
    );

    // An IMU-only CSV (no .wheel.csv beside it): refused, saying why.
    let imu_only = dir.join("drive.csv");
    std::fs::copy(mini().join("SNOW/imu_01.csv"), &imu_only).unwrap();
    let o = terraind()
        .args(["features", "--wheel", "on", "--input"])
        .arg(&imu_only)
        .arg("--out")
        .arg(dir.join("x.csv"))
        .output()
        .unwrap();
    let err = fails(&o);
    assert!(
        err.contains("drive.csv") && err.contains("no wheel-service data"),
        "{err}"
    );
    let o = train_small("az")
        .args(["--wheel", "on", "--input"])
        .arg(&imu_only)
        .arg("--out")
        .arg(dir.join("m.json"))
        .output()
        .unwrap();
    let err = fails(&o);
    assert!(err.contains("no wheel-service data"), "{err}");

    // Replay: the demo drive with its drive.wheel.csv beside it, and the
    // same IMU file without one (refused, saying why), as CSV and as MCAP.
    let o = replay(&root().join("data/demo/drive.csv"), &out, &[]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("wheel readings from the wheel CSV: 786 read, 786 kept"),
        "{err}"
    );
    let o = replay(&imu_only, &out, &[]);
    let err = fails(&o);
    assert!(
        err.contains("drive.csv") && err.contains("no wheel-service data"),
        "{err}"
    );
    let log = dir.join("imu_only.mcap");
    let imu_model = common::model(&dir, "all");
    let o = replay(&imu_only, &imu_model, &["--out", log.to_str().unwrap()]);
    ok(&o);
    let o = replay(&log, &out, &[]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("JointState topic has no message: every estimate is degraded"),
        "{err}"
    );
}
