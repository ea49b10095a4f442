//! `terraind train` on one labelled drive says that its cross-validation
//! cannot see drive-to-drive shift, names the classes and their run counts,
//! records it in the model file, and uses the SVM's robust defaults (issue
//! 12). Main (0417ee7) printed no warning, and refused this short drive
//! (blocks of 60 windows: 3 groups for 5 folds).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::fmt::Write as _;

use common::*;

/// The first run of every terrain of the mini set, one after the other on
/// one clock, with a `terrain` column: one labelled drive.
fn joined_drive(dir: &std::path::Path) -> std::path::PathBuf {
    let runs = std::fs::read_to_string(mini().join("runs.csv")).unwrap();
    let mut seen = vec![];
    let mut out = String::from("time,wx,wy,wz,ax,ay,az,terrain\n");
    let mut t0 = 0.0;
    for line in runs.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (terrain, file) = (f[1], f[2]);
        if seen.contains(&terrain) {
            continue;
        }
        seen.push(terrain);
        let text = std::fs::read_to_string(mini().join(file)).unwrap();
        let mut last = t0;
        for row in text.lines().skip(1) {
            let (t, rest) = row.split_once(',').unwrap();
            last = t0 + t.parse::<f64>().unwrap();
            writeln!(out, "{last:.2},{rest},{terrain}").unwrap();
        }
        t0 = last + 0.01;
    }
    assert_eq!(seen.len(), 5);
    let path = dir.join("one-drive.csv");
    std::fs::write(&path, out).unwrap();
    path
}

#[test]
fn training_on_one_drive_warns_and_records_it() {
    let dir = scratch("train-one-drive");
    let input = joined_drive(&dir);
    let model = dir.join("m.json");
    let o = terraind()
        .args([
            "train",
            "--classifier",
            "svm",
            "--channels",
            "all",
            "--no-filter-selection",
        ])
        .arg("--input")
        .arg(&input)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    let stdout = ok(&o);
    let stderr = String::from_utf8_lossy(&o.stderr);
    for text in [&stdout, &stderr.to_string()] {
        assert!(
            text.contains("cross-validation cannot see drive-to-drive shift"),
            "{text}"
        );
        assert!(text.contains("1 recording in the training data"), "{text}");
        for class in ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"] {
            assert!(
                text.contains(&format!("{class} (1 run)")),
                "{class}: {text}"
            );
        }
    }
    assert!(stdout.contains("chosen: svm C=10 gamma=1/d"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let w = &json["provenance"]["cv"]["drive_shift"];
    assert_eq!(w["recordings"], 1, "{w}");
    assert_eq!(w["short_classes"].as_array().unwrap().len(), 5, "{w}");
    assert_eq!(json["normaliser"]["min_relative_sd"], 0.01);

    // --single-recording-rule grid keeps the grid's choice, still warns.
    let o = terraind()
        .args([
            "train",
            "--classifier",
            "svm",
            "--channels",
            "all",
            "--no-filter-selection",
            "--single-recording-rule",
            "grid",
            "--force",
        ])
        .arg("--input")
        .arg(&input)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    let stdout = ok(&o);
    assert!(stdout.contains("drive-to-drive shift") && stdout.contains("the grid's choice"));
    assert!(!stdout.contains("gamma=1/d"), "{stdout}");
}
