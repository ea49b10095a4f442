//! Model files written before issue 12's sd floor (`normaliser` without
//! `min_relative_sd`) and GMM variance floor (`hyper_parameters` without
//! `var_floor`) load, and replay to exactly the estimates main (0417ee7)
//! wrote for them (`tests/fixtures/old_models/README.md`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;

use common::*;
use terrain_filter::model::{ClassifierParams, Model};

fn fixtures() -> std::path::PathBuf {
    root().join("crates/terraind/tests/fixtures/old_models")
}

/// Replays SNOW/imu_01 with `model` and compares the estimate CSV with
/// `expected` cell by cell (exactly: floats round-trip).
fn replays_as_before(model: &Path, expected: &str) {
    let dir = scratch(&format!("old-models-{expected}"));
    let out = dir.join("estimates.csv");
    ok(&replay(
        &mini().join("SNOW/imu_01.csv"),
        model,
        &["--out", out.to_str().unwrap()],
    ));
    let got = std::fs::read_to_string(&out).unwrap();
    let want = std::fs::read_to_string(fixtures().join(expected)).unwrap();
    assert_eq!(got.lines().count(), want.lines().count());
    for (i, (g, w)) in got.lines().zip(want.lines()).enumerate() {
        assert_eq!(g, w, "line {} of {expected}", i + 1);
    }
}

#[test]
fn an_old_gmm_model_loads_with_no_floors_and_replays_unchanged() {
    let path = fixtures().join("gmm-az-ax-main-0417ee7.json");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(!text.contains("min_relative_sd") && !text.contains("var_floor"));
    let m = Model::load(&path).unwrap();
    assert_eq!(m.normaliser.min_relative_sd, 0.0);
    match &m.hyper_parameters {
        ClassifierParams::Gmm(p) => assert_eq!(p.var_floor, 0.0),
        other => panic!("{other:?}"),
    }
    let cv = m.provenance.cv.as_ref().unwrap();
    assert!(cv.drive_shift.is_none() && cv.grid_edges.is_empty());
    replays_as_before(&path, "gmm-az-ax-SNOW-imu_01.csv");
}

#[test]
fn the_default_model_of_main_replays_unchanged() {
    // A copy of models/default.json at 0417ee7, so that a new default model
    // does not turn this test into a comparison of two different models.
    let path = fixtures().join("default-main-0417ee7.json");
    Model::load(&path).unwrap();
    replays_as_before(&path, "default-json-SNOW-imu_01.csv");
}
