//! `terrain-cluster select` as a user runs it: the feature file it writes is
//! a feature configuration that `terrain-cluster --feature-config` takes
//! unchanged; same seed, same file; bad options are named.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use common::{fail, mini, scratch, succeed};
use terrain_dsp::{FeatureConfig, FeatureKind};

/// Three recordings of three terrains: quick in debug, enough windows for
/// k = 3 on a few columns.
fn three_runs() -> Vec<PathBuf> {
    ["ASPHALT/imu_00.csv", "SNOW/imu_01.csv", "ICE/imu_03.csv"]
        .iter()
        .map(|p| mini().join(p))
        .collect()
}

fn select(inputs: &[PathBuf], out: &Path, extra: &[&str]) -> Vec<OsString> {
    let mut args: Vec<OsString> = vec!["select".into(), "--input".into()];
    args.extend(inputs.iter().map(|p| p.clone().into_os_string()));
    args.extend(["--k", "3", "--target", "4"].map(OsString::from));
    args.extend(extra.iter().map(OsString::from));
    args.push("--out".into());
    args.push(out.as_os_str().to_owned());
    args
}

fn os(parts: &[&dyn AsRef<std::ffi::OsStr>]) -> Vec<OsString> {
    parts.iter().map(|p| p.as_ref().to_owned()).collect()
}

fn body(text: &str) -> Vec<&str> {
    text.lines().filter(|l| !l.starts_with('#')).collect()
}

#[test]
fn mi_backward_writes_a_feature_file_that_clustering_takes() {
    let dir = scratch("select");
    let file = dir.join("features.toml");
    let report = dir.join("select.json");
    // 64 DAS columns need clusters of at least 66 windows to split (PCA-MRF
    // initialisation), so the whole bundled set (503 windows).
    let stdout = succeed(&select(
        &[mini()],
        &file,
        &[
            "--method",
            "mi-backward",
            "--r",
            "8",
            "--report",
            report.to_str().unwrap(),
        ],
    ));
    let config = FeatureConfig::read_toml(&file).unwrap();
    assert_eq!(config.features, FeatureKind::Das);
    let columns = config.columns.clone().unwrap();
    assert_eq!(columns.len(), 4);
    assert!(columns.iter().all(|&c| c < 64), "{columns:?}");
    // The bands are printed and in the file's header, in Hz (0.78 Hz per bin).
    let text = std::fs::read_to_string(&file).unwrap();
    for (name, &c) in config.column_names().iter().zip(&columns) {
        let hz = format!("{:.2} Hz", c as f64 * 100.0 / 128.0);
        assert!(stdout.contains(name) && stdout.contains(&hz), "{stdout}");
        assert!(text.contains(&format!("#   {name}")), "{text}");
    }
    // The report holds the steps, starting from all 64 columns and removing
    // at most r = 8 a step down to 4.
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let steps = r["steps"].as_array().unwrap();
    assert_eq!(steps[0]["columns"].as_array().unwrap().len(), 64);
    for st in steps {
        let removed = st["chosen"].as_array().unwrap().len();
        assert!((1..=8).contains(&removed), "{st}");
    }
    let removed: usize = steps
        .iter()
        .map(|st| st["chosen"].as_array().unwrap().len())
        .sum();
    assert_eq!(removed, 60);
    assert_eq!(r["selected"]["columns"], serde_json::json!(columns));

    // Clustering takes the file unchanged and clusters exactly its columns.
    let clusters = dir.join("c.csv");
    let summary = dir.join("c.json");
    succeed(&os(&[
        &"--input",
        &mini(),
        &"--k",
        &"3",
        &"--feature-config",
        &file,
        &"--out",
        &clusters,
        &"--report",
        &summary,
    ]));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["columns"], serde_json::json!(config.column_names()));
}

#[test]
fn a_forward_wrapper_selects_over_a_two_channel_stack() {
    let dir = scratch("select-forward");
    let file = dir.join("features.toml");
    let args = [
        "--method",
        "j-mi",
        "--channels",
        "az,gz",
        "--features",
        "lb",
    ];
    succeed(&select(&three_runs(), &file, &args));
    let config = FeatureConfig::read_toml(&file).unwrap();
    assert_eq!(config.stack_dim(), 12);
    assert_eq!(config.dim(), 4);
    assert!(
        config
            .column_names()
            .iter()
            .all(|n| n.starts_with("az.lb") || n.starts_with("gz.lb"))
    );
    // Same seed, same selection.
    let again = dir.join("again.toml");
    succeed(&select(&three_runs(), &again, &args));
    let text = std::fs::read_to_string(&file).unwrap();
    assert_eq!(body(&std::fs::read_to_string(&again).unwrap()), body(&text));
}

#[test]
fn bad_selection_options_are_named() {
    let dir = scratch("select-bad");
    let file = dir.join("f.toml");
    let (_, err) = fail(&select(&three_runs(), &file, &["--method", "mi-forward"]));
    assert!(err.contains("mi-forward"), "{err}");
    let snow = mini().join("SNOW/imu_01.csv");
    let (_, err) = fail(&os(&[
        &"select",
        &"--target",
        &"65",
        &"--input",
        &snow,
        &"--out",
        &file,
    ]));
    assert!(err.contains("--target 65") && err.contains("64"), "{err}");
    // A file that already keeps columns is not a base to select from.
    let kept = dir.join("kept.toml");
    let c = FeatureConfig {
        features: FeatureKind::Das,
        columns: Some(vec![1, 2]),
        ..FeatureConfig::default()
    };
    std::fs::write(&kept, c.to_toml_string("").unwrap()).unwrap();
    let (_, err) = fail(&os(&[
        &"select",
        &"--input",
        &snow,
        &"--feature-config",
        &kept,
        &"--out",
        &file,
    ]));
    assert!(err.contains("already keeps columns"), "{err}");
    // The selection ranks raw spectrum bins: no compression, no DC drop.
    for flags in [["--compression", "log"], ["--dc", "drop"]] {
        let (_, err) = fail(&select(&three_runs(), &file, &flags));
        assert!(
            err.contains("raw spectrum") && err.contains(flags[1]),
            "{err}"
        );
    }
    assert!(!file.exists(), "nothing written on error");
}
