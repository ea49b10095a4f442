//! Helpers shared by the integration tests: scratch directories, test data,
//! and the Python reference reader.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use terrain_log::{
    EstimateRecord, FeaturesRecord, LabelRecord, LogWriter, LogWriterParams, NamedValues,
    StatusRecord,
};

/// The exact install line the tests need (also in the README's test command).
pub const PIP_INSTALL: &str = "pip install mcap==1.6.0 mcap-ros2-support==0.6.0 rosbags==0.11.9";

/// A fresh, empty directory under the target's tmp dir.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("terrain-log")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn python_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python")
}

/// Fails (never skips) when the Python packages are missing.
pub fn require_python_packages() {
    let out = Command::new("python3")
        .args(["-c", "import mcap, mcap_ros2, rosbags, numpy"])
        .output()
        .unwrap_or_else(|e| {
            panic!("python3 is needed for this test ({e}); then run: {PIP_INSTALL}")
        });
    assert!(
        out.status.success(),
        "the Python packages for the reference reader are missing ({}); run: {PIP_INSTALL}",
        String::from_utf8_lossy(&out.stderr).trim()
    );
}

/// Runs `check_mcap.py` on `path` (`complete` or `partial`) and returns its report.
pub fn python_read(path: &Path, mode: &str) -> Value {
    require_python_packages();
    let out = Command::new("python3")
        .arg("-B")
        .arg(python_dir().join("check_mcap.py"))
        .arg(path)
        .arg(mode)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "check_mcap.py failed on {}:\n{}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `python_read(.., "complete")`, which must report no error.
pub fn python_validates(path: &Path) -> Value {
    let report = python_read(path, "complete");
    assert!(
        report["error"].is_null(),
        "Python mcap rejected {}: {}",
        path.display(),
        report["error"]
    );
    report
}

/// IMU test values: sample `i` at 100 Hz from t0 = 1.7e18 ns.
pub fn reading(i: u64) -> (u64, [f64; 3], [f64; 3]) {
    let x = i as f64;
    (
        1_700_000_000_000_000_000 + i * 10_000_000,
        [0.01 * x - 3.0, -0.02 * x + 0.125, 9.81 + 0.001 * x],
        [0.5 - 0.003 * x, 0.0625 * x, -0.25],
    )
}

/// How far status log times lag the IMU stream in [`write_drive`].
pub const STATUS_LAG_NS: u64 = 2_000_000_000;

pub const CLASSES: [&str; 3] = ["asphalt", "grass", "gravel"];

pub fn estimate(w: u64) -> EstimateRecord {
    let (end, ..) = reading(w * 100 + 127);
    let p = 0.1 + 0.001 * w as f64;
    EstimateRecord {
        window_start_ns: end - 1_270_000_000,
        window_end_ns: end,
        class: CLASSES[(w % 3) as usize].to_string(),
        filtered_class: CLASSES[0].to_string(),
        confidence: 1.0 - 2.0 * p,
        posterior: NamedValues::from_pairs(&CLASSES, &[p, 1.0 - 2.0 * p, p]),
        filtered: NamedValues::from_pairs(&CLASSES, &[1.0 - 2.0 * p, p, p]),
        window_size: 128,
        msprt_switched: w.is_multiple_of(5),
        degraded: w == 3,
    }
}

pub fn features(w: u64) -> FeaturesRecord {
    let e = estimate(w);
    let names = ["az.lb0", "az.lb1", "ax.lb0"];
    FeaturesRecord {
        window_start_ns: e.window_start_ns,
        window_end_ns: e.window_end_ns,
        features: NamedValues::from_pairs(&names, &[w as f64 * 0.5, -1.25, 1e-300]),
    }
}

pub fn status(s: u64) -> StatusRecord {
    StatusRecord {
        timestamp_ns: reading(s * 100).0,
        seq: s,
        samples_in: s * 100,
        windows: s,
        fault_gap: s / 3,
        window_time_p99_ns: 12_345 + s,
        recorder_queue_capacity: 16_384,
        flags: 1,
        wheel: s.is_multiple_of(2).then_some(terrain_log::WheelStatus {
            readings_in: 7 * s,
            accepted: 7 * s - s / 4,
            invalid: s / 4,
            ..Default::default()
        }),
        ..StatusRecord::default()
    }
}

/// Writes `n` IMU samples, an estimate and features every 100 samples, a
/// status every 100 samples and a label every 1000, interleaved as the
/// daemon would (estimate log time = window end, which lags the IMU stream).
pub fn write_drive(params: LogWriterParams, n: u64) -> Vec<PathBuf> {
    let mut log = LogWriter::create(params).unwrap();
    for i in 0..n {
        let (t, a, g) = reading(i);
        log.write_imu_reading(t, a, g).unwrap();
        if i.is_multiple_of(1000) {
            let label = LabelRecord {
                start_ns: t,
                end_ns: None,
                label: CLASSES[(i / 1000 % 3) as usize].to_string(),
            };
            log.write_record(t, &label).unwrap();
        }
        if i >= 127 && (i - 127) % 100 == 0 {
            let w = (i - 127) / 100;
            let e = estimate(w);
            log.write_record(e.window_end_ns, &features(w)).unwrap();
            log.write_record(e.window_end_ns, &e).unwrap();
        }
        if i % 100 == 50 && t >= STATUS_LAG_NS {
            // Log time 2 s behind the IMU stream: spans several chunks, so the
            // reader's merge (not just a per-chunk sort) must restore order.
            log.write_record(t - STATUS_LAG_NS, &status(i / 100))
                .unwrap();
        }
    }
    log.finish().unwrap()
}

/// A rosbag2 bag (`<scratch name>/bag`, MCAP storage) written by the Python
/// `rosbags` library (`tests/python/write_rosbag.py`: /imu and /imu_alt).
pub fn rosbags_bag(name: &str) -> PathBuf {
    rosbags_bag_with(name, &[])
}

/// [`rosbags_bag`] with the script's options (`--wheels`: also
/// `/joint_states`, see write_rosbag.py).
pub fn rosbags_bag_with(name: &str, args: &[&str]) -> PathBuf {
    require_python_packages();
    let bag = scratch(name).join("bag");
    let out = Command::new("python3")
        .arg("-B")
        .arg(python_dir().join("write_rosbag.py"))
        .arg(&bag)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "write_rosbag.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    bag
}
