//! The documented limits (docs/limits.md) as a user meets them: the
//! reproducers of issue #15 (a fuzz campaign against the binaries) give a
//! clean error exit (code 1, the field named), never a panic or an abort;
//! values at the limits work.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::*;
use terrain_log::{IMU_SCHEMA_NAME, IMU_SCHEMA_TEXT, IMU_TOPIC};

fn snow() -> PathBuf {
    mini().join("SNOW/imu_01.csv")
}

/// One trained model (az,ax LB) for every test of this binary, as JSON.
fn model_json() -> &'static (PathBuf, serde_json::Value) {
    static MODEL: OnceLock<(PathBuf, serde_json::Value)> = OnceLock::new();
    MODEL.get_or_init(|| {
        let dir = scratch("limits");
        let path = model(&dir, "az,ax");
        let json = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        (dir, json)
    })
}

/// The model with `edit` applied, written as `name`.
fn edited(name: &str, edit: impl Fn(&mut serde_json::Value)) -> PathBuf {
    let (dir, json) = model_json();
    let mut v = json.clone();
    edit(&mut v);
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    path
}

/// The daemon started with `model`: it must exit by itself (the model is
/// refused before any service exists); killed after two minutes otherwise.
fn daemon_start(model: &Path) -> Output {
    let base = format!("terrain-test-limits-{}", std::process::id());
    let mut child = terraind()
        .args(["--no-record", "--service-base", &base, "--model"])
        .arg(model)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(120) {
            child.kill().unwrap();
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

/// Issue #15 rows 2 and 3: `features.window` of 2^62 (capacity overflow) and
/// of 1e8 … 1.1e12 (allocation abort) in a model file, for replay, replay
/// --out and the daemon.
#[test]
fn a_model_with_an_absurd_window_is_refused_naming_the_field() {
    let (dir, _) = model_json();
    for (window, features) in [
        (1u64 << 62, "le:6"),
        (1u64 << 62, "ld"),
        (100_000_000, "lb"),
        (1_100_000_000_000, "le:64"),
    ] {
        let m = edited(&format!("window-{window}-{features}.json"), |v| {
            v["features"]["window"] = window.into();
            v["features"]["features"] = features.into();
        });
        let want = format!("`window` = {window}");
        let err = fails(&replay(&snow(), &m, &[]));
        assert!(err.contains("features") && err.contains(&want), "{err}");
        let out = dir.join(format!("est-{window}.csv"));
        let err = fails(&replay(&snow(), &m, &["--out", out.to_str().unwrap()]));
        assert!(err.contains(&want), "{err}");
        assert!(!out.exists(), "no output for a refused model");
    }
    let m = edited("window-2p62-daemon.json", |v| {
        v["features"]["window"] = (1u64 << 62).into();
        v["features"]["features"] = "le:6".into();
    });
    let err = fails(&daemon_start(&m));
    assert!(err.contains("`window` = 4611686018427387904"), "{err}");
}

/// Issue #15 row 3: the same windows as flags of `terraind features`.
#[test]
fn feature_flags_beyond_the_limits_are_refused() {
    let (dir, _) = model_json();
    let run = |args: &[&str]| {
        terraind()
            .arg("features")
            .args(args)
            .arg("--input")
            .arg(snow())
            .arg("--out")
            .arg(dir.join("f.csv"))
            .output()
            .unwrap()
    };
    let err = fails(&run(&["--features", "le:64", "--window", "1000000000000"]));
    assert!(err.contains("`window` = 1000000000000"), "{err}");
    let err = fails(&run(&["--sample-rate", "1e-300"]));
    assert!(err.contains("sample_rate_hz"), "{err}");
    let err = fails(&run(&[
        "--channels",
        "az,ax,ay",
        "--features",
        "das",
        "--window",
        "8192",
    ]));
    assert!(err.contains("at most 4096 columns"), "{err}");
    // The longest window is fine (no window completes in 33 s of data).
    ok(&run(&["--features", "le:64", "--window", "65536"]));
}

/// Issue #15 row 4: `--rate 1e-300` (Duration::from_secs_f64 panicked) and
/// `--rate 1e-21` (the instant overflowed).
#[test]
fn a_replay_rate_out_of_range_is_refused() {
    let m = edited("rate.json", |_| {});
    for rate in ["1e-300", "1e-21", "0.0009", "1e7", "inf", "NaN"] {
        let err = fails(&replay(&snow(), &m, &["--rate", rate]));
        assert!(
            err.contains("rate") && err.contains("between 0.001 and 1000000"),
            "{rate}: {err}"
        );
    }
}

/// Issue #15 rows 1 and 14: a 70 000-byte class name (a format width
/// panic), non-ASCII, NUL and comma names (accepted by replay, refused by
/// the daemon) are refused by every command that loads a model.
#[test]
fn class_names_outside_the_rule_are_refused_by_replay_and_daemon() {
    let long = "x".repeat(70_000);
    for (i, (name, says)) in [
        (long.as_str(), "70000 bytes"),
        ("Schnee\u{e9}", "'\u{e9}'"),
        ("a\0b", "'\\0'"),
        ("gravel,wet", "','"),
    ]
    .into_iter()
    .enumerate()
    {
        let m = edited(&format!("name-{i}.json"), |v| {
            v["class_names"][0] = name.into()
        });
        let err = fails(&replay(&snow(), &m, &[]));
        assert!(
            err.contains("class_names") && err.contains("class 0") && err.contains(says),
            "{err}"
        );
        assert!(err.len() < 2000, "a long name is quoted shortly");
        if i < 2 {
            let err = fails(&daemon_start(&m));
            assert!(err.contains("class_names") && err.contains(says), "{err}");
        }
    }
}

/// Names at the limits replay, print in the timeline and publish on
/// iceoryx2 (the daemon's attribute path): 64-byte names joined to 256 bytes.
#[test]
fn class_names_at_the_limits_replay_and_publish() {
    let names: Vec<String> = [('A', 64), ('B', 64), ('C', 64), ('D', 30), ('E', 30)]
        .iter()
        .map(|&(c, n)| {
            let mut s = c.to_string().repeat(n);
            s.replace_range(1..2, " ");
            s
        })
        .collect();
    assert_eq!(names.join(",").len(), 256);
    let m = edited("names-at-limit.json", |v| {
        assert_eq!(v["class_names"].as_array().unwrap().len(), names.len());
        v["class_names"] = serde_json::json!(names);
    });
    let base = format!("terrain-test-limits-publish-{}", std::process::id());
    let out = ok(&replay(
        &snow(),
        &m,
        &["--publish", "--service-base", &base],
    ));
    assert!(
        names
            .iter()
            .any(|n| out.lines().any(|l| l.contains(n.as_str()))),
        "{out}"
    );
}

/// Issue #15 row 9: a log whose IMU messages all fail to decode replayed
/// "0 samples" with exit 0; now an error naming the file and the count.
#[test]
fn a_log_without_one_decodable_imu_message_is_an_error() {
    let (dir, _) = model_json();
    let m = edited("undecodable.json", |_| {});
    let log = dir.join("garbage-cdr.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&log).unwrap(),
    ))
    .unwrap();
    let s = w
        .add_schema(IMU_SCHEMA_NAME, "ros2msg", IMU_SCHEMA_TEXT.as_bytes())
        .unwrap();
    let c = w
        .add_channel(s, IMU_TOPIC, "cdr", &BTreeMap::new())
        .unwrap();
    for i in 0..1300u32 {
        let t = u64::from(i) * 10_000_000;
        let header = mcap::records::MessageHeader {
            channel_id: c,
            sequence: i,
            log_time: t,
            publish_time: t,
        };
        // Too short for an Imu and not a CDR header.
        w.write_to_known_channel(&header, &[0xde, 0xad, 0xbe, 0xef, i as u8])
            .unwrap();
    }
    w.finish().unwrap();
    drop(w);

    let err = fails(&replay(&log, &m, &[]));
    assert!(
        err.contains("garbage-cdr.mcap")
            && err.contains("none of the 1300 IMU messages")
            && err.contains(IMU_TOPIC),
        "{err}"
    );
}
