//! `--feature-config`: the feature file `terrain-cluster select` writes is
//! taken unchanged by `terraind features`, `train` and, through the model,
//! by the replayed engine; a bad file is refused with its name and field.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use terrain_dsp::{Channel, FeatureConfig, FeatureKind};

/// A selection of DAS bins of two channels, as `terrain-cluster select` writes it.
fn selection() -> FeatureConfig {
    FeatureConfig {
        channels: vec![Channel::Az, Channel::Gz],
        features: FeatureKind::Das,
        columns: Some(vec![3, 70, 12, 40, 127, 1]),
        ..FeatureConfig::default()
    }
}

#[test]
fn a_selection_file_drives_features_train_and_replay() {
    let dir = scratch("feature-file");
    let file = dir.join("features.toml");
    std::fs::write(&file, selection().to_toml_string("test selection").unwrap()).unwrap();

    // features: exactly the kept columns, in the file's order.
    let out = dir.join("f.csv");
    ok(&terraind()
        .args(["features", "--feature-config"])
        .arg(&file)
        .arg("--input")
        .arg(mini().join("SNOW/imu_01.csv"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap());
    let text = std::fs::read_to_string(&out).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.ends_with(",az.das3,gz.das6,az.das12,az.das40,gz.das63,az.das1"),
        "{header}"
    );
    // The same values as the full stack's columns.
    let full = dir.join("full.csv");
    ok(&terraind()
        .args([
            "features",
            "--channels",
            "az,gz",
            "--features",
            "das",
            "--input",
        ])
        .arg(mini().join("SNOW/imu_01.csv"))
        .arg("--out")
        .arg(&full)
        .output()
        .unwrap());
    let full_text = std::fs::read_to_string(&full).unwrap();
    let full_header: Vec<&str> = full_text.lines().next().unwrap().split(',').collect();
    let kept_header: Vec<&str> = header.split(',').collect();
    for (kept, all) in text.lines().zip(full_text.lines()).skip(1) {
        let kept: Vec<&str> = kept.split(',').collect();
        let all: Vec<&str> = all.split(',').collect();
        for (name, value) in kept_header.iter().zip(&kept) {
            let j = full_header.iter().position(|h| h == name).unwrap();
            assert_eq!(*value, all[j], "{name}");
        }
    }

    // train: the model keeps the columns; replay computes them.
    let model = dir.join("model.json");
    ok(&terraind()
        .args(["train", "--classifier", "gmm", "--no-filter-selection"])
        .arg("--feature-config")
        .arg(&file)
        .arg("--input")
        .arg(mini())
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(
        m["features"]["columns"],
        serde_json::json!([3, 70, 12, 40, 127, 1])
    );
    let estimates = dir.join("estimates.csv");
    ok(&terraind()
        .arg("--replay")
        .arg(mini().join("SNOW/imu_01.csv"))
        .arg("--model")
        .arg(&model)
        .arg("--out")
        .arg(&estimates)
        .output()
        .unwrap());
    let rows = std::fs::read_to_string(&estimates).unwrap().lines().count();
    assert_eq!(rows, text.lines().count(), "one estimate per window");
}

#[test]
fn a_bad_feature_file_names_the_file_and_field() {
    let dir = scratch("feature-file-bad");
    let good = selection().to_toml_string("").unwrap();
    for (name, text, expect) in [
        ("range.toml", good.replace("127", "128"), "128"),
        ("typo.toml", good.replace("columns", "colums"), "colums"),
        ("kind.toml", good.replace("\"das\"", "\"dass\""), "dass"),
    ] {
        let file = dir.join(name);
        std::fs::write(&file, text).unwrap();
        let err = fails(
            &terraind()
                .args(["features", "--feature-config"])
                .arg(&file)
                .arg("--input")
                .arg(mini().join("SNOW/imu_01.csv"))
                .args(["--out", "-"])
                .output()
                .unwrap(),
        );
        assert!(err.contains(name) && err.contains(expect), "{name}: {err}");
    }
    // The flags and a file together are refused by the parser.
    let o = terraind()
        .args(["features", "--channels", "az", "--feature-config", "x.toml"])
        .args(["--input", "x.csv", "--out", "-"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
