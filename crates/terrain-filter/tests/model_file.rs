//! The model file: a trained model saved and loaded predicts bit-identically,
//! and every kind of damage is named on load.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};

use common::mini;
use terrain_dsp::{Channel, FeatureConfig, ImuReading, RawSample};
use terrain_eval::dataset::open;
use terrain_filter::EngineParams;
use terrain_filter::model::{ClassifierKind, Model, ModelError};

fn trained(kind: ClassifierKind) -> Model {
    common::trained(
        kind,
        FeatureConfig {
            channels: vec![Channel::Az, Channel::Ax],
            ..FeatureConfig::default()
        },
    )
}

fn estimates(model: &Model, samples: &[ImuReading]) -> Vec<(Vec<f64>, Vec<f64>, usize)> {
    let mut engine = model.engine(EngineParams::default()).unwrap();
    samples
        .iter()
        .filter_map(|s| engine.push(&RawSample::from(*s)).unwrap().estimate())
        .map(|e| {
            (
                e.posterior().to_vec(),
                e.filtered().to_vec(),
                e.filtered_class,
            )
        })
        .collect()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("terrain-model-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn saved_and_loaded_models_predict_bit_identically() {
    let data = open(&[mini()]).unwrap();
    let samples = &data.recordings[4].samples;
    for kind in ClassifierKind::ALL {
        let model = trained(kind);
        let path = temp(&format!("{kind}.json"));
        model.save(&path).unwrap();
        let back = Model::load(&path).unwrap();
        assert_eq!(back.id(), model.id(), "{kind}");
        let (a, b) = (estimates(&model, samples), estimates(&back, samples));
        assert!(!a.is_empty());
        for (x, y) in a.iter().zip(&b) {
            // Bit-identical: compare the bit patterns, not within a tolerance.
            let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&x.0), bits(&y.0), "{kind} posterior");
            assert_eq!(bits(&x.1), bits(&y.1), "{kind} filtered");
            assert_eq!(x.2, y.2);
        }
    }
}

fn load_text(text: &str) -> ModelError {
    Model::from_json(text, Path::new("m.json")).unwrap_err()
}

#[test]
fn damaged_models_are_named() {
    let model = trained(ClassifierKind::Gmm);
    let json: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    let with = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = json.clone();
        f(&mut v);
        serde_json::to_string(&v).unwrap()
    };

    let e = load_text(&with(&|v| v["version"] = 7.into()));
    assert!(matches!(e, ModelError::Version { found: 7, .. }), "{e}");
    assert!(e.to_string().contains("version 7"), "{e}");

    let e = load_text(&with(&|v| v["format"] = "something-else".into()));
    assert!(matches!(e, ModelError::Format { .. }), "{e}");

    // A feature configuration with more channels than the normaliser was fitted on.
    let e = load_text(&with(&|v| {
        v["features"]["channels"] = serde_json::json!(["az", "ax", "gz"]);
    }));
    assert!(
        e.to_string().contains("normaliser") && e.to_string().contains("18"),
        "{e}"
    );

    // One class name too many.
    let e = load_text(&with(&|v| {
        v["class_names"]
            .as_array_mut()
            .unwrap()
            .push("GRAVEL".into());
    }));
    assert!(e.to_string().contains("class_names has 6"), "{e}");

    // A non-finite number cannot be written as JSON; a string in its place, or
    // an absurd magnitude that overflows to infinity, is refused.
    let e = load_text(&with(&|v| v["normaliser"]["sd"][0] = "NaN".into()));
    assert!(matches!(e, ModelError::Json { .. }), "{e}");
    let text = with(&|v| v["normaliser"]["sd"][0] = 1.0.into()).replacen(
        "\"sd\":[1.0",
        "\"sd\":[1e999",
        1,
    );
    let e = load_text(&text);
    assert!(
        matches!(e, ModelError::Json { .. } | ModelError::Invalid { .. }),
        "{e}"
    );

    let e = load_text(&with(&|v| v["filter"]["n_classes"] = 4.into()));
    assert!(e.to_string().contains("filter"), "{e}");

    let e = load_text(&with(&|v| {
        v["hyper_parameters"] = serde_json::json!({"kind": "knn", "params": {"k": 5}})
    }));
    assert!(e.to_string().contains("kind gmm"), "{e}");

    let e = load_text("{ not json");
    assert!(matches!(e, ModelError::Json { .. }), "{e}");
    let e = Model::load(Path::new("/nonexistent/model.json")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/model.json"), "{e}");
}

/// Issue #15 rows 2, 3, 14: limits are checked on load, before the engine
/// allocates anything, and the error names the field and the value.
#[test]
fn models_beyond_the_limits_are_refused_on_load() {
    let model = trained(ClassifierKind::Gmm);
    let json: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    let with = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = json.clone();
        f(&mut v);
        serde_json::to_string(&v).unwrap()
    };
    for (window, features) in [
        (1u64 << 62, "le:6"),
        (1u64 << 62, "ld"),
        (100_000_000, "lb"),
        (1_100_000_000_000, "le:64"),
    ] {
        let e = load_text(&with(&|v| {
            v["features"]["window"] = window.into();
            v["features"]["features"] = features.into();
        }));
        let text = e.to_string();
        assert!(
            matches!(
                e,
                ModelError::Invalid {
                    field: "features",
                    ..
                }
            ) && text.contains(&format!("`window` = {window}")),
            "{text}"
        );
    }
    let e = load_text(&with(&|v| v["features"]["sample_rate_hz"] = 1e-300.into()));
    assert!(e.to_string().contains("sample_rate_hz"), "{e}");

    let long = "x".repeat(70_000);
    for (name, says) in [
        (long.as_str(), "70000 bytes"),
        ("Schnee\u{e9}", "'\u{e9}'"),
        ("a\0b", "'\\0'"),
        ("gravel,wet", "','"),
    ] {
        let e = load_text(&with(&|v| v["class_names"][1] = name.into()));
        let text = e.to_string();
        assert!(
            matches!(
                e,
                ModelError::Invalid {
                    field: "class_names",
                    ..
                }
            ) && text.contains("class 1")
                && text.contains(says),
            "{text}"
        );
        assert!(text.len() < 400, "the message quotes a long name shortly");
    }
    // The model's own names pass.
    assert!(Model::from_json(&with(&|_| {}), Path::new("m.json")).is_ok());
}

/// Issue #13 item 3: the calibration is stored, applied by the engine, and a
/// file written before it existed loads with the identity.
#[test]
fn the_calibration_is_stored_applied_and_defaults_to_the_identity() {
    use terrain_filter::calibration::TemperatureScaling;
    let model = trained(ClassifierKind::Gmm);
    // Training fits it by default on the out-of-fold posteriors.
    let summary = model.provenance.calibration.expect("fitted by default");
    assert_eq!(model.calibration, summary.fit.scaling);
    assert!(summary.ece_bins == 15 && summary.fit.windows == model.provenance.windows);
    assert!(summary.fit.nll_after <= summary.fit.nll_before);
    // … and chooses the filter on natural paths of the out-of-fold
    // posteriors, with the expected-dwell scheme among the candidates.
    let choice = model.provenance.filter_selection.as_ref().unwrap();
    assert!(matches!(
        choice.paths,
        Some(terrain_filter::bayes_filter::EstimationPaths::Natural { reruns: 20 })
    ));
    assert!(choice.grid.iter().any(|g| matches!(
        g.scheme,
        terrain_filter::bayes_filter::TransitionScheme::ExpectedDwell(d) if d >= 2
    )));
    let h = choice.coherence.unwrap();
    assert!(h.tpr >= h.single_tpr || !h.eligible, "{h:?}");
    assert_eq!(
        (model.filter.scheme, model.filter.threshold),
        (choice.scheme, choice.threshold)
    );

    let mut json: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    let obj = json.as_object_mut().unwrap();
    obj.remove("calibration");
    obj["provenance"]
        .as_object_mut()
        .unwrap()
        .remove("calibration");
    let old =
        Model::from_json(&serde_json::to_string(&json).unwrap(), Path::new("m.json")).unwrap();
    assert_eq!(old.calibration, TemperatureScaling::IDENTITY);
    assert!(old.provenance.calibration.is_none());

    // The engine applies it: the same model at T = 1 and at T = 4 filters
    // differently, and its single-window posteriors are the classifier's.
    let data = open(&[mini()]).unwrap();
    let samples = &data.recordings[4].samples;
    let mut hot = old.clone();
    hot.calibration = TemperatureScaling::new(4.0).unwrap();
    let (a, b) = (estimates(&old, samples), estimates(&hot, samples));
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| x.0 == y.0));
    assert!(a.iter().zip(&b).any(|(x, y)| x.1 != y.1));

    // A calibration written before the floor existed means ε = 1e-300.
    let mut v: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    v["calibration"] = serde_json::json!({"temperature": 2.0});
    let m = Model::from_json(&serde_json::to_string(&v).unwrap(), Path::new("m.json")).unwrap();
    assert_eq!(
        m.calibration,
        TemperatureScaling::with_floor(2.0, terrain_dsp::log_space::PROB_FLOOR).unwrap()
    );

    let mut bad: serde_json::Value = serde_json::from_str(&model.to_json().unwrap()).unwrap();
    bad["calibration"]["temperature"] = (-1.0).into();
    let e = load_text(&serde_json::to_string(&bad).unwrap());
    assert!(
        matches!(
            e,
            ModelError::Invalid {
                field: "calibration",
                ..
            }
        ) && e.to_string().contains("-1"),
        "{e}"
    );
}
