//! The daemon as it runs on a vehicle: real processes over iceoryx2. An IMU
//! publisher process (`imu-publisher`) → `terraind` → subscriber processes
//! (this test process in Rust, and a Python client through
//! `terrain_msgs.py`); recordings read back by the Python `mcap` reader and
//! replayed; faults, a restarted publisher, SIGTERM and SIGKILL.
//!
//! Every test uses its own service names and runs its children under a
//! watchdog; no assertion is about timing.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use terrain_daemon::config::{ServiceLimits, ServiceNames};
use terrain_daemon::services::{self, ListeningSubscriber, ModelAttributes};
use terrain_log::{LogReader, ReadOptions};
use terrain_msgs::TerrainEstimate;
use terrain_tests::*;

const LIMIT: Duration = Duration::from_secs(25);

fn daemon(base: &str, model: &Path, record: Option<&Path>, wd: &Watchdog, extra: &[&str]) -> Proc {
    let mut cmd = Command::new(terraind_bin());
    cmd.arg("--model")
        .arg(model)
        .args([
            "--service-base",
            base,
            "--status-period-ms",
            "200",
            "--flush-ms",
            "200",
        ])
        .args(extra);
    match record {
        Some(dir) => cmd.arg("--record-dir").arg(dir),
        None => cmd.arg("--no-record"),
    };
    Proc::spawn(cmd, "terraind", wd)
}

fn publisher(base: &str, wd: &Watchdog, extra: &[&str]) -> Proc {
    let mut cmd = Command::new(imu_publisher_bin());
    cmd.args(["--base", base, "--csv"])
        .arg(snow_run())
        .args(extra);
    Proc::spawn(cmd, "imu-publisher", wd)
}

/// Opens the estimate subscriber once the daemon has created the service.
fn subscribe(
    node: &iceoryx2::node::Node<services::Ipc>,
    base: &str,
) -> (ListeningSubscriber<TerrainEstimate>, ModelAttributes) {
    let names = ServiceNames::with_base(base);
    let limits = ServiceLimits::default();
    wait_for(LIMIT, || {
        services::estimate_subscriber(node, &names, &limits, 64).ok()
    })
    .map(|(s, a)| {
        (
            s,
            a.expect("the estimate service carries the model attributes"),
        )
    })
    .expect("the daemon creates the estimate service")
}

/// Receives estimates until `done()` says so (or the limit).
fn collect(
    sub: &ListeningSubscriber<TerrainEstimate>,
    out: &mut Vec<TerrainEstimate>,
    mut done: impl FnMut(&[TerrainEstimate]) -> bool,
) {
    let start = std::time::Instant::now();
    while !done(out) && start.elapsed() < LIMIT {
        match sub.try_receive().unwrap() {
            Some(e) => out.push(e),
            None => sub.wait(Duration::from_millis(20)).unwrap(),
        }
    }
}

fn stop(d: Proc) -> String {
    stop_with(d, "TERM")
}

/// Stops the daemon with SIGTERM or SIGINT: it must drain, finish and exit 0.
fn stop_with(d: Proc, signal: &str) -> String {
    d.signal(signal);
    let out = d.wait();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(0),
        "terraind after SIG{signal}:\n{err}"
    );
    err
}

#[test]
fn live_estimates_reach_rust_and_python_and_a_replay_reproduces_them() {
    require_python("iceoryx2, mcap, mcap_ros2");
    let wd = Watchdog::new(Duration::from_secs(60));
    let dir = scratch("daemon-live");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("live");
    let rec = dir.join("rec");
    let d = daemon(&base, &model, Some(&rec), &wd, &["--wait", "event"]);
    let node = services::node("test-live-subscriber").unwrap();
    let (sub, attrs) = subscribe(&node, &base);
    assert_eq!(
        attrs.class_names,
        ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"]
    );

    // The Python client, through terrain_msgs.py.
    let ready = dir.join("python-ready");
    let py = Proc::spawn(
        {
            let mut c = Command::new("python3");
            c.arg("-B")
                .arg(workspace_root().join("tests/python/subscribe_estimates.py"))
                .args([&base, "33", "40"])
                .arg(&ready);
            c
        },
        "python subscriber",
        &wd,
    );
    assert!(
        wait_for(LIMIT, || ready.exists().then_some(())).is_some(),
        "python subscriber ready"
    );

    let p = publisher(&base, &wd, &["--rate", "2000"]);
    let mut got = Vec::new();
    collect(&sub, &mut got, |e| e.len() >= 33);
    let out = p.wait();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "published 3333"
    );
    assert_eq!(got.len(), 33, "SNOW/01: (3333 - 128) / 100 + 1 windows");
    for (i, e) in got.iter().enumerate() {
        assert_eq!(e.seq, i as u64);
        assert_eq!(e.model_id, attrs.model_id);
        assert_eq!(e.n_classes, 5);
        assert!(!e.degraded());
        assert!(e.latency_ns > 0);
        assert_eq!(e.window_end_ns - e.window_start_ns, 127 * 10_000_000);
    }

    let py = py.wait();
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    let py: serde_json::Value = serde_json::from_slice(&py.stdout).unwrap();
    let py = py.as_array().unwrap();
    assert_eq!(py.len(), 33);
    for (e, p) in got.iter().zip(py) {
        assert_eq!(p["window_end_ns"].as_u64().unwrap(), e.window_end_ns);
        assert_eq!(
            p["filtered_class"].as_u64().unwrap(),
            u64::from(e.filtered_class)
        );
        assert_eq!(p["confidence"].as_f64().unwrap(), e.confidence);
        assert_eq!(p["model_id"].as_u64().unwrap(), attrs.model_id);
    }

    let err = stop(d);
    assert!(err.contains("terraind stopped"), "{err}");

    // The recording: read by the Python reader, CRCs and summary included.
    let files = mcap_files(&rec);
    assert_eq!(files.len(), 1, "{files:?}");
    let report: serde_json::Value =
        serde_json::from_str(&python_read_mcap(&files[0], "complete")).unwrap();
    assert!(report["error"].is_null(), "{}", report["error"]);
    assert_eq!(report["topics"]["/imu/data"], 3333);
    assert_eq!(report["topics"]["/terrain/features"], 33);
    assert_eq!(report["topics"]["/terrain/estimate"], 33);
    assert!(report["topics"]["/terrain/status"].as_u64().unwrap() >= 2);
    let last_status = report["json"]["/terrain/status"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    assert_eq!(last_status["samples_in"], 3333);
    assert_eq!(last_status["estimates_out"], 33);
    assert_eq!(last_status["fault_recorder_queue_full"], 0);

    // Replaying the recording with the same model reproduces every live
    // estimate exactly (all fields, floats bit for bit).
    let replayed = dir.join("replay.mcap");
    let o = replay_to(&files[0], &model, &replayed);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let live = estimates_of(&files[0]);
    let again = estimates_of(&replayed);
    assert_eq!(live.len(), 33);
    assert_eq!(live, again);
    for (r, e) in live.iter().zip(&got) {
        assert_eq!(r.window_start_ns, e.window_start_ns);
        assert_eq!(r.confidence, e.confidence);
        assert_eq!(
            r.filtered_class,
            attrs.class_names[e.filtered_class as usize]
        );
        assert_eq!(r.posterior.values().collect::<Vec<_>>(), e.posterior());
    }
    let report: serde_json::Value =
        serde_json::from_str(&python_read_mcap(&replayed, "complete")).unwrap();
    assert!(report["error"].is_null(), "{}", report["error"]);
    wd.disarm();
}

#[test]
fn bad_samples_are_counted_degrade_the_estimate_and_never_wedge_the_daemon() {
    let wd = Watchdog::new(Duration::from_secs(60));
    let dir = scratch("daemon-faults");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("faults");
    let d = daemon(&base, &model, None, &wd, &["--wait", "sleep"]);
    let node = services::node("test-faults-subscriber").unwrap();
    let (sub, _) = subscribe(&node, &base);
    let status = status_subscriber(&node, &base);

    let faults = "nan:400-420,dup:900,back:1200,gap:1500-1800,noflags:2000";
    let p = publisher(
        &base,
        &wd,
        &["--rate", "3000", "--to", "3000", "--faults", faults],
    );
    let out = p.wait();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let published: u64 = String::from_utf8_lossy(&out.stdout)
        .trim()
        .trim_start_matches("published ")
        .parse()
        .unwrap();
    assert_eq!(published, 3000 - 301);
    let s = latest_status(&status, |s| s.samples_in == published);
    assert_eq!(s.fault_non_finite, 21);
    assert_eq!(s.fault_duplicate, 1);
    assert_eq!(s.fault_time_backwards, 1);
    assert_eq!(s.fault_invalid_flags, 1);
    assert_eq!(s.fault_seq_lost, 301);
    assert!(s.fault_gap >= 3, "{s:?}");
    assert_eq!(s.samples_accepted, published - 24);
    assert!(
        s.estimates_degraded >= 1 && s.estimates_out > s.estimates_degraded,
        "{s:?}"
    );
    let mut got = Vec::new();
    collect(&sub, &mut got, |e| e.len() as u64 >= s.estimates_out);
    assert!(got.iter().any(TerrainEstimate::degraded));

    // Still serving: a clean stream that continues the clock gives estimates.
    let before = got.len();
    let p = publisher(
        &base,
        &wd,
        &[
            "--rate",
            "3000",
            "--to",
            "1000",
            "--seq-start",
            "5000",
            "--time-offset-ns",
            "40000000000",
        ],
    );
    collect(&sub, &mut got, |e| e.len() >= before + 9);
    assert!(p.wait().status.success());
    assert!(
        got.len() >= before + 9,
        "{} estimates after the faults",
        got.len() - before
    );
    assert!(d.child.is_some());
    stop_with(d, "INT");
    wd.disarm();
}

#[test]
fn a_restarted_publisher_is_picked_up_and_a_killed_daemon_leaves_readable_chunks() {
    require_python("mcap, mcap_ros2");
    let wd = Watchdog::new(Duration::from_secs(90));
    let dir = scratch("daemon-restart");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("restart");
    let rec = dir.join("rec");
    let d = daemon(&base, &model, Some(&rec), &wd, &["--wait", "busy-poll"]);
    let node = services::node("test-restart-subscriber").unwrap();
    let (sub, _) = subscribe(&node, &base);
    let mut got = Vec::new();

    // The first IMU process dies (SIGKILL) in the middle of the drive...
    let p1 = publisher(&base, &wd, &["--rate", "1000"]);
    collect(&sub, &mut got, |e| e.len() >= 5);
    p1.signal("KILL");
    let _ = p1.wait();
    assert!(got.len() >= 5);
    // ... and a new one starts over (seq and clock from zero): picked up
    // without restarting the daemon.
    let before = got.len();
    let p2 = publisher(&base, &wd, &["--rate", "2000"]);
    collect(&sub, &mut got, |e| e.len() >= before + 20);
    assert!(p2.wait().status.success());
    assert!(
        got.len() >= before + 20,
        "{} estimates after the restart",
        got.len() - before
    );
    assert!(
        got[before..]
            .iter()
            .any(|e| e.window_start_ns < got[before - 1].window_start_ns)
    );

    // SIGKILL the daemon: the recording has no summary, but every complete
    // chunk (flushed every 200 ms) reads with the Python reader.
    d.signal("KILL");
    let _ = d.wait();
    let files = mcap_files(&rec);
    assert_eq!(files.len(), 1);
    let report: serde_json::Value =
        serde_json::from_str(&python_read_mcap(&files[0], "partial")).unwrap();
    let imu = report["topics"]["/imu/data"].as_u64().unwrap_or(0);
    assert!(imu > 1000, "{} IMU messages survived: {report}", imu);
    let error = report["error"].as_str().unwrap_or("").to_lowercase();
    assert!(!error.contains("crc"), "{error}");
    // Every complete chunk: what our reader finds in them, Python reads too.
    let ours = LogReader::open(
        &files[0],
        &ReadOptions {
            allow_truncated: true,
            ..ReadOptions::default()
        },
    )
    .unwrap()
    .imu(None)
    .unwrap()
    .filter(Result::is_ok)
    .count() as u64;
    assert_eq!(imu, ours, "IMU messages in the complete chunks");
    // Our replay reads the complete chunks too, with a warning.
    let o = Command::new(terraind_bin())
        .arg("--replay")
        .arg(&files[0])
        .arg("--model")
        .arg(&model)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("truncated"));

    // A new daemon on the same services starts: the dead one's resources
    // are cleaned, and it serves.
    let d2 = daemon(&base, &model, None, &wd, &["--wait", "event"]);
    let before = got.len();
    let started = wait_for(LIMIT, || {
        let p = publisher(&base, &wd, &["--rate", "3000", "--to", "1500"]);
        let ok = p.wait().status.success();
        collect(&sub, &mut got, |e| e.len() >= before + 5);
        (ok && got.len() >= before + 5).then_some(())
    });
    assert!(started.is_some(), "the second daemon serves");
    let err = stop(d2);
    assert!(err.contains("terraind started"), "{err}");
    wd.disarm();
}

#[test]
fn a_replay_with_publish_sends_its_estimates_over_iceoryx2() {
    let wd = Watchdog::new(Duration::from_secs(60));
    let dir = scratch("replay-publish");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("replay-publish");
    let mut cmd = Command::new(terraind_bin());
    cmd.arg("--replay")
        .arg(snow_run())
        .arg("--model")
        .arg(&model)
        .args(["--publish", "--rate", "20", "--service-base", &base]);
    let r = Proc::spawn(cmd, "terraind --replay --publish", &wd);
    let node = services::node("test-replay-subscriber").unwrap();
    let (sub, attrs) = subscribe(&node, &base);
    assert_eq!(attrs.class_names.len(), 5);
    let mut got = Vec::new();
    // Late joiners get the last estimates as history, then the live ones.
    collect(&sub, &mut got, |e| e.last().is_some_and(|e| e.seq == 32));
    let out = r.wait();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        got.last().map(|e| e.seq),
        Some(32),
        "{} estimates",
        got.len()
    );
    assert!(got.windows(2).all(|w| w[1].seq > w[0].seq));
    assert!(String::from_utf8_lossy(&out.stdout).contains("33 windows"));
    wd.disarm();
}
