//! Helpers shared by the integration tests: the bundled data and models
//! trained on it.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use terrain_dsp::FeatureConfig;
use terrain_eval::dataset::{extract_windows, open};
use terrain_filter::model::{ClassifierKind, MODEL_FORMAT, MODEL_VERSION, Model, Provenance};
use terrain_filter::training::{TrainOptions, train};

/// The bundled BorealTC subset.
pub fn mini() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini")
}

/// A model of `kind` on `config` of the bundled set, trained with the
/// classifier's default hyper-parameters and 3 folds.
pub fn trained(kind: ClassifierKind, config: FeatureConfig) -> Model {
    let data = open(&[mini()]).unwrap();
    let set = extract_windows(&data, &config).unwrap();
    let mut opts = TrainOptions::new(kind);
    opts.points = Some(vec![kind.default_params()]);
    opts.folds = 3;
    let out = train(&set, &opts, &|_, _| {}).unwrap();
    Model {
        format: MODEL_FORMAT.into(),
        version: MODEL_VERSION,
        class_names: set.class_names.clone(),
        features: config,
        normaliser: out.normaliser,
        hyper_parameters: out.params,
        classifier: out.classifier,
        filter: out.filter,
        calibration: out.calibration,
        provenance: Provenance {
            tool: "test".into(),
            created_unix_s: 0,
            command: "test".into(),
            inputs: vec![],
            windows: out.rows.len(),
            cv: None,
            filter_selection: out.filter_choice,
            calibration: out.calibration_summary,
        },
    }
}
