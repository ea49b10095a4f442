//! A FIFO or a device given as an input (IMU CSV, model, configuration,
//! training data) is refused with a message naming it, instead of blocking
//! in `open()` until a writer comes (issue 15 item 7: before this, `terraind
//! --replay pipe.csv` hung until killed, deaf to SIGTERM's clean stop).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::*;

fn fifo(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    let made = Command::new("mkfifo").arg(&p).status().unwrap();
    assert!(made.success(), "mkfifo {}", p.display());
    p
}

/// Runs `cmd`; a run still going after a minute is killed and fails the
/// test as a hang (the bound is far above the fraction of a second a
/// refusal takes; it only keeps a regression from hanging the suite).
fn run_bounded(mut cmd: Command) -> Output {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("{cmd:?} hung on a FIFO input");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn fifo_inputs_are_refused_not_waited_on() {
    let dir = scratch("special-files");
    let model = model(&dir, "az");
    let csv = fifo(&dir, "pipe.csv");
    let json = fifo(&dir, "pipe.json");
    let toml = fifo(&dir, "pipe.toml");
    let drive = mini().join("ASPHALT/imu_00.csv");

    let mut c = terraind();
    c.arg("--replay").arg(&csv).arg("--model").arg(&model);
    let err = fails(&run_bounded(c));
    assert!(
        err.contains("pipe.csv") && err.contains("not a regular file"),
        "{err}"
    );

    let mut c = terraind();
    c.arg("--replay").arg(&drive).arg("--model").arg(&json);
    let err = fails(&run_bounded(c));
    assert!(
        err.contains("pipe.json") && err.contains("not a regular file"),
        "{err}"
    );

    let mut c = terraind();
    c.arg("--config")
        .arg(&toml)
        .arg("--replay")
        .arg(&drive)
        .arg("--model")
        .arg(&model);
    let err = fails(&run_bounded(c));
    assert!(
        err.contains("pipe.toml") && err.contains("not a regular file"),
        "{err}"
    );

    let mut c = train_small("az");
    c.arg("--input")
        .arg(&csv)
        .arg("--out")
        .arg(dir.join("m.json"));
    let err = fails(&run_bounded(c));
    assert!(
        err.contains("pipe.csv") && err.contains("not a regular file"),
        "{err}"
    );

    let mut c = terraind();
    c.args(["features", "--input"])
        .arg(&csv)
        .arg("--out")
        .arg(dir.join("f.csv"));
    let err = fails(&run_bounded(c));
    assert!(
        err.contains("pipe.csv") && err.contains("not a regular file"),
        "{err}"
    );
}
