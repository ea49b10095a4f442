//! Fault injection around recording and start-up, with real processes:
//! SIGKILL of a recording daemon then `terraind log recover`, and a second
//! daemon on the same services. Unique service names, a watchdog, and every
//! assertion is about counts, never timings.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use terrain_daemon::config::{ServiceLimits, ServiceNames};
use terrain_daemon::services::{self, ListeningSubscriber};
use terrain_log::{LogError, LogReader, ReadOptions};
use terrain_msgs::Status;
use terrain_tests::*;

const LIMIT: Duration = Duration::from_secs(25);

/// A daemon with the default flush interval (the one under test).
fn daemon(base: &str, model: &Path, record: Option<&Path>, wd: &Watchdog) -> Proc {
    let mut cmd = Command::new(terraind_bin());
    cmd.arg("--model").arg(model).args([
        "--service-base",
        base,
        "--status-period-ms",
        "100",
        "--wait",
        "busy-poll",
    ]);
    match record {
        Some(dir) => cmd.arg("--record-dir").arg(dir),
        None => cmd.arg("--no-record"),
    };
    Proc::spawn(cmd, "terraind", wd)
}

/// The first status received that satisfies `until`.
fn first_status(sub: &ListeningSubscriber<Status>, until: impl Fn(&Status) -> bool) -> Status {
    let start = std::time::Instant::now();
    while start.elapsed() < LIMIT {
        while let Some(s) = sub.try_receive().unwrap() {
            if until(&s) {
                return s;
            }
        }
        sub.wait(Duration::from_millis(20)).unwrap();
    }
    panic!("no status satisfied the condition");
}

fn lenient() -> ReadOptions {
    ReadOptions {
        allow_truncated: true,
        ..ReadOptions::default()
    }
}

fn imu_count(path: &Path, options: &ReadOptions) -> u64 {
    LogReader::open(path, options)
        .unwrap()
        .imu(None)
        .unwrap()
        .filter(Result::is_ok)
        .count() as u64
}

#[test]
fn a_sigkilled_recording_loses_at_most_a_flush_interval_and_recovers_into_a_finished_file() {
    require_python("mcap, mcap_ros2");
    let wd = Watchdog::new(Duration::from_secs(120));
    let dir = scratch("recording-sigkill");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("rec-kill");
    let rec = dir.join("rec");
    let d = daemon(&base, &model, Some(&rec), &wd);
    let node = services::node("test-rec-kill-status").unwrap();
    let status = status_subscriber(&node, &base);

    const RATE_HZ: u64 = 1000;
    const SAMPLES: u64 = 3000;
    let mut cmd = Command::new(imu_publisher_bin());
    cmd.args(["--base", &base, "--csv"]).arg(snow_run()).args([
        "--rate",
        &RATE_HZ.to_string(),
        "--to",
        &SAMPLES.to_string(),
    ]);
    let out = Proc::spawn(cmd, "imu-publisher", &wd).wait();
    assert!(out.status.success());
    let published: u64 = String::from_utf8_lossy(&out.stdout)
        .trim()
        .strip_prefix("published ")
        .and_then(|n| n.parse().ok())
        .expect("imu-publisher prints `published N`");
    assert_eq!(published, SAMPLES);
    // Every sample has reached the daemon (so any loss below is the
    // recording's), then SIGKILL: the daemon is still recording (status
    // every 100 ms), its file has no summary.
    let s = latest_status(&status, |s| s.samples_in >= published);
    assert_eq!(s.samples_in, published, "{s:?}");
    assert_eq!(s.fault_recorder_queue_full, 0, "{s:?}");
    d.signal("KILL");
    let _ = d.wait();

    let files = mcap_files(&rec);
    assert_eq!(files.len(), 1, "{files:?}");
    let killed = &files[0];
    match LogReader::open(killed, &ReadOptions::default()) {
        Err(e @ LogError::Truncated { .. }) => {
            assert!(e.to_string().contains("terraind log recover"), "{e}");
        }
        other => panic!("a killed recording is unfinished: {other:?}"),
    }
    // The complete chunks, counted by two independent linear readers.
    let in_chunks = imu_count(killed, &lenient());
    let stream: serde_json::Value =
        serde_json::from_str(&python_read_mcap(killed, "partial")).unwrap();
    assert_eq!(
        stream["topics"]["/imu/data"].as_u64().unwrap_or(0),
        in_chunks,
        "{stream}"
    );

    let recovered = dir.join("recovered.mcap");
    let run = |force: bool| {
        let mut cmd = Command::new(terraind_bin());
        cmd.args(["log", "recover"]).arg(killed).arg(&recovered);
        if force {
            cmd.arg("--force");
        }
        cmd.output().unwrap()
    };
    let o = run(false);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("messages"));
    // An existing OUT is refused without --force.
    let o = run(false);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert!(run(true).status.success());

    // The Python default reader (make_reader + get_summary, CRCs) opens it.
    let full: serde_json::Value =
        serde_json::from_str(&python_read_mcap(&recovered, "complete")).unwrap();
    assert!(full["error"].is_null(), "{full}");
    let recovered_imu = full["topics"]["/imu/data"].as_u64().unwrap_or(0);
    assert_eq!(recovered_imu, in_chunks, "{full}");
    assert_eq!(
        imu_count(&recovered, &ReadOptions::default()),
        in_chunks,
        "our strict reader"
    );
    // At most 0.2 s of samples lost (the default flush interval), plus the
    // recorder thread's idle wait (2 ms) of slack.
    let lost = published - recovered_imu;
    let bound = RATE_HZ * 200 / 1000 + RATE_HZ * 2 / 1000 + 1;
    eprintln!("published {published}, recovered {recovered_imu}, lost {lost} (bound {bound})");
    assert!(lost <= bound, "lost {lost} samples > {bound}");

    // --replay and terrain-cluster open the recovered file without a flag or
    // a warning, and the killed one with a warning and the same exit code.
    for (file, warned) in [(&recovered, false), (killed, true)] {
        let o = Command::new(terraind_bin())
            .arg("--replay")
            .arg(file)
            .arg("--model")
            .arg(&model)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert_eq!(err.contains("truncated"), warned, "{err}");
    }
    wd.disarm();
}

#[test]
fn a_second_daemon_on_the_same_services_is_refused_until_the_first_is_killed() {
    let wd = Watchdog::new(Duration::from_secs(120));
    let dir = scratch("single-instance");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("single");
    let a = daemon(&base, &model, None, &wd);
    let node = services::node("test-single-status").unwrap();
    let status = status_subscriber(&node, &base);
    latest_status(&status, |s| s.seq >= 20);

    // B on the same names: refused, naming A (node name and pid).
    let b = daemon(&base, &model, None, &wd).wait();
    let err = String::from_utf8_lossy(&b.stderr);
    assert!(!b.status.success(), "a second daemon started:\n{err}");
    assert!(
        err.contains(&format!("terraind-{}", a.pid())) && err.contains(&format!("pid {}", a.pid())),
        "{err}"
    );
    assert!(err.contains("allow_second_instance"), "{err}");

    // Allowed by configuration, it starts.
    let cfg = dir.join("second.toml");
    std::fs::write(&cfg, "[services]\nallow_second_instance = true\n").unwrap();
    let mut cmd = Command::new(terraind_bin());
    cmd.arg("--config")
        .arg(&cfg)
        .arg("--model")
        .arg(&model)
        .args(["--service-base", &base, "--no-record"]);
    let allowed = Proc::spawn(cmd, "terraind (allowed)", &wd);
    // It serves: a status with a low sequence number can only be its own
    // (A's has passed 20 by now).
    first_status(&status, |s| s.seq < 5);
    allowed.signal("TERM");
    let o = allowed.wait();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );

    // A SIGKILLed daemon's dead node does not block a new one.
    a.signal("KILL");
    let _ = a.wait();
    // Both earlier daemons have exited: what they sent is in the buffer now.
    while status.try_receive().unwrap().is_some() {}
    let c = daemon(&base, &model, None, &wd);
    first_status(&status, |_| true);
    c.signal("TERM");
    let o = c.wait();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    wd.disarm();
}

#[test]
fn a_timestamp_no_ros_stamp_carries_is_one_fault_live_and_in_the_replay_of_the_recording() {
    let wd = Watchdog::new(Duration::from_secs(120));
    let dir = scratch("recording-far-stamp");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("far-stamp");
    let rec = dir.join("rec");
    let d = daemon(&base, &model, Some(&rec), &wd);
    let node = services::node("test-far-stamp-status").unwrap();
    let status = status_subscriber(&node, &base);
    let mut cmd = Command::new(imu_publisher_bin());
    cmd.args(["--base", &base, "--csv"])
        .arg(snow_run())
        .args(["--rate", "3000", "--to", "3000", "--faults", "far:1000"]);
    let out = Proc::spawn(cmd, "imu-publisher", &wd).wait();
    assert!(out.status.success());
    let live = latest_status(&status, |s| s.samples_in >= 3000);
    assert_eq!(live.samples_in, 3000, "{live:?}");
    assert_eq!(live.samples_in - live.samples_accepted, 1, "{live:?}");
    assert_eq!(live.fault_time_backwards, 0, "{live:?}");
    assert_eq!(
        live.fault_recorder_write, 0,
        "the sample is recorded: {live:?}"
    );
    assert!(live.estimates_degraded >= 1, "{live:?}");
    d.signal("TERM");
    let o = d.wait();
    assert_eq!(o.status.code(), Some(0));

    let files = mcap_files(&rec);
    assert_eq!(files.len(), 1, "{files:?}");
    assert_eq!(imu_count(&files[0], &ReadOptions::default()), 3000);
    let replayed = dir.join("replay.mcap");
    let o = replay_to(&files[0], &model, &replayed);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("time out of range"), "{err}");
    let recorded = estimates_of(&files[0]);
    let again = estimates_of(&replayed);
    let degraded = |v: &[terrain_log::EstimateRecord]| v.iter().filter(|e| e.degraded).count();
    eprintln!(
        "live: {} windows, {} degraded; replay: {} windows, {} degraded",
        recorded.len(),
        degraded(&recorded),
        again.len(),
        degraded(&again)
    );
    assert_eq!(recorded.len() as u64, live.estimates_out);
    assert_eq!(degraded(&recorded) as u64, live.estimates_degraded);
    assert_eq!(recorded, again, "the replay repeats every live estimate");
    wd.disarm();
}

#[test]
fn a_subscriber_that_never_reads_does_not_hold_back_the_estimates_of_one_that_does() {
    let wd = Watchdog::new(Duration::from_secs(120));
    let dir = scratch("stuck-subscriber");
    let model = train_model(&dir, "az,ax");
    let base = unique_base("stuck-sub");
    let d = daemon(&base, &model, None, &wd);
    let node = services::node("test-stuck-subscriber").unwrap();
    let names = ServiceNames::with_base(&base);
    let limits = ServiceLimits::default();
    let open = |buffer| {
        wait_for(LIMIT, || {
            services::estimate_subscriber(&node, &names, &limits, buffer).ok()
        })
        .expect("the daemon creates the estimate service")
        .0
    };
    // Connected, buffer 2, never read while the drive runs.
    let stuck = open(2);
    let reader = open(64);
    let status = status_subscriber(&node, &base);

    let mut cmd = Command::new(imu_publisher_bin());
    cmd.args(["--base", &base, "--csv"])
        .arg(snow_run())
        .args(["--rate", "3000", "--to", "3000"]);
    assert!(
        Proc::spawn(cmd, "imu-publisher", &wd)
            .wait()
            .status
            .success()
    );
    let s = latest_status(&status, |s| s.samples_in >= 3000);
    assert_eq!(s.samples_in, 3000, "{s:?}");
    let expected = s.estimates_out;
    assert_eq!(expected, (3000 - 128) / 100 + 1, "{s:?}");
    assert_eq!(s.fault_publish, 0, "{s:?}");

    let mut got = Vec::new();
    let start = std::time::Instant::now();
    while (got.len() as u64) < expected && start.elapsed() < LIMIT {
        match reader.try_receive().unwrap() {
            Some(e) => got.push(e),
            None => reader.wait(Duration::from_millis(20)).unwrap(),
        }
    }
    assert_eq!(
        got.len() as u64,
        expected,
        "the reading subscriber got every estimate"
    );
    let seqs: Vec<u64> = got.iter().map(|e| e.seq).collect();
    assert_eq!(seqs, (0..expected).collect::<Vec<_>>());
    // The stuck one kept only its newest few (safe overflow), the rest were
    // overwritten rather than waited for.
    let mut kept = Vec::new();
    while let Some(e) = stuck.try_receive().unwrap() {
        kept.push(e.seq);
    }
    assert!(
        !kept.is_empty() && kept.len() < expected as usize,
        "stuck subscriber holds {kept:?}"
    );
    assert_eq!(kept.last(), Some(&(expected - 1)), "{kept:?}");
    d.signal("TERM");
    assert_eq!(d.wait().status.code(), Some(0));
    wd.disarm();
}
