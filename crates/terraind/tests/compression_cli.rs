//! Log compression and the DC-bin option from the command line to the model:
//! `--compression` and `--dc` reach the model file and the feature columns,
//! and a model file written before the options existed loads unchanged and
//! gives the posteriors of the raw features.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use terrain_dsp::{Compression, DcBin, oracle};
use terrain_eval::dataset::{extract_windows, open};
use terrain_filter::PosteriorClassifier;
use terrain_filter::model::Model;

#[test]
fn an_old_model_file_loads_unchanged_and_gives_the_raw_posteriors() {
    // The bundled default model before log compression (main 0417ee7).
    let path = root().join("crates/terraind/tests/fixtures/old_models/default-main-0417ee7.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let model = Model::load(&path).unwrap();
    assert_eq!(model.features.compression, Compression::None);
    assert_eq!(model.features.dc, DcBin::Keep);
    // The features serialise back to the file's object: no new keys, so the
    // model id (a hash of its JSON) is what it was.
    let file: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        serde_json::to_value(&model.features).unwrap(),
        file["features"]
    );
    let mut explicit = file.clone();
    explicit["features"]["compression"] = "none".into();
    explicit["features"]["dc"] = "keep".into();
    let same = Model::from_json(&explicit.to_string(), &path).unwrap();
    assert_eq!(same.id(), model.id());

    // Posteriors of the first window of each mini run: the extractor's
    // features and the oracle's raw LB (amplitude spectrum, bin means), both
    // through the model's normaliser and classifier, agree.
    let data = open(&[mini()]).unwrap();
    let set = extract_windows(&data, &model.features).unwrap();
    let k = model.class_names.len();
    let mut scratch = vec![0.0; model.classifier.scratch_len()];
    let (mut p_fast, mut p_oracle) = (vec![0.0; k], vec![0.0; k]);
    let mut checked = 0;
    for (r, rec) in data.recordings.iter().enumerate() {
        let Some(first) = set.run.iter().position(|&run| run as usize == r) else {
            continue;
        };
        let t0 = set.start_ns[first];
        let Some(s0) = rec.samples.iter().position(|s| s.timestamp_ns == t0) else {
            continue;
        };
        let window = &rec.samples[s0..s0 + model.features.window];
        let mut x_oracle = vec![];
        for c in &model.features.channels {
            let v: Vec<f64> = window.iter().map(|s| c.value(s)).collect();
            x_oracle.extend(oracle::log_binning_64(&oracle::amplitude_spectrum(&v)));
        }
        let mut x_fast = set.row(first).to_vec();
        for (a, b) in x_fast.iter().zip(&x_oracle) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
        }
        model.normaliser.transform_row(&mut x_fast).unwrap();
        model.normaliser.transform_row(&mut x_oracle).unwrap();
        model
            .classifier
            .posterior(&x_fast, &mut scratch, &mut p_fast)
            .unwrap();
        model
            .classifier
            .posterior(&x_oracle, &mut scratch, &mut p_oracle)
            .unwrap();
        for (a, b) in p_fast.iter().zip(&p_oracle) {
            assert!((a - b).abs() <= 1e-6, "run {r}: {p_fast:?} vs {p_oracle:?}");
        }
        checked += 1;
    }
    assert!(checked >= 10, "{checked} runs checked");
}

#[test]
fn compression_and_dc_flags_reach_the_model_the_features_and_replay() {
    let dir = scratch("compression");
    let out = dir.join("log.json");
    let flags = ["--compression", "log:0.01", "--dc", "drop"];
    ok(&terraind()
        .args(["train", "--classifier", "gmm", "--no-filter-selection"])
        .args(["--channels", "az", "--features", "lb"])
        .args(flags)
        .arg("--input")
        .arg(mini())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(
        m["features"]["compression"], "log:0.01",
        "{}",
        m["features"]
    );
    assert_eq!(m["features"]["dc"], "drop", "{}", m["features"]);
    assert_eq!(m["normaliser"]["mean"].as_array().unwrap().len(), 5);

    let feat = dir.join("f.csv");
    ok(&terraind()
        .args(["features", "--channels", "az"])
        .args(flags)
        .arg("--input")
        .arg(mini().join("SNOW/imu_01.csv"))
        .arg("--out")
        .arg(&feat)
        .output()
        .unwrap());
    let text = std::fs::read_to_string(&feat).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.ends_with(",az.loglb1,az.loglb2,az.loglb3,az.loglb4,az.loglb5"),
        "{header}"
    );
    let est = dir.join("est.csv");
    ok(&replay(
        &mini().join("SNOW/imu_01.csv"),
        &out,
        &["--out", est.to_str().unwrap()],
    ));
    assert!(std::fs::read_to_string(&est).unwrap().lines().count() > 10);

    // A bad floor is a usage error naming the flag and the value.
    let o = terraind()
        .args([
            "features",
            "--compression",
            "log:-1",
            "--out",
            "-",
            "--input",
        ])
        .arg(mini().join("SNOW/imu_01.csv"))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("--compression") && e.contains("log:-1"), "{e}");
}
