//! `terraind train --exclude-runs`: the named runs are left out of training
//! (their files are not among the model's hashed inputs), and an id that
//! names no run is refused rather than silently ignored.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;

#[test]
fn excluded_runs_are_left_out_and_unknown_ids_refused() {
    let dir = scratch("exclude-runs");
    let out = dir.join("m.json");
    let o = train_small("az")
        .args(["--exclude-runs", "ASPHALT/04,SNOW/16", "--input"])
        .arg(mini())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("left out 2 runs: ASPHALT/04, SNOW/16"),
        "{err}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let hashed = json["provenance"]["inputs"].to_string();
    assert!(
        !hashed.contains("ASPHALT/imu_04.csv") && !hashed.contains("SNOW/imu_16.csv"),
        "{hashed:.400}"
    );
    assert!(hashed.contains("ASPHALT/imu_00.csv"), "{hashed:.400}");

    let o = train_small("az")
        .args(["--exclude-runs", "ASPHALT/99", "--input"])
        .arg(mini())
        .arg("--out")
        .arg(dir.join("x.json"))
        .output()
        .unwrap();
    let err = fails(&o);
    assert!(
        err.contains("--exclude-runs ASPHALT/99: no run of the input has this id"),
        "{err}"
    );
    assert!(!dir.join("x.json").exists());
}
