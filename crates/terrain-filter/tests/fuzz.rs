//! Bounded fuzzing of the model file (issue 15 item 5). Seeds are models of
//! every classifier kind trained on the bundled `data/borealtc-mini`; each
//! case mutates one (values replaced by NaN, 1e400, 2⁶⁴, negatives, other
//! integers; lines dropped, repeated, swapped or cut; sometimes raw byte
//! damage) and loads it. A model that loads is run through the engine on a
//! bundled drive. The property: loading ends in a model or an error that
//! names the file, and a model that loaded estimates without panicking —
//! validation must catch every value the engine cannot use (a tree child out
//! of range, a dimension that does not match, a negative variance). A
//! failing case prints its seed; replay it with
//! `terrain_fuzz::mutate_text(seed_json, seed, max_len)`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::sync::OnceLock;

use common::{mini, trained};
use proptest::prelude::*;
use terrain_dsp::{FeatureConfig, ImuReading, RawSample};
use terrain_eval::dataset::open;
use terrain_filter::EngineParams;
use terrain_filter::model::{ClassifierKind, Model};

const CASES: u32 = 350;
const MAX_LEN: usize = 8 << 20;

/// The JSON text of a model of each kind, in `ClassifierKind::ALL` order.
fn seeds() -> &'static [String] {
    static SEEDS: OnceLock<Vec<String>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        ClassifierKind::ALL
            .iter()
            .map(|&k| serde_json::to_string_pretty(&trained(k, FeatureConfig::default())).unwrap())
            .collect()
    })
}

/// Ten windows of a bundled drive.
fn drive() -> &'static [ImuReading] {
    static DRIVE: OnceLock<Vec<ImuReading>> = OnceLock::new();
    DRIVE.get_or_init(|| {
        let data = open(&[mini()]).unwrap();
        data.recordings[4]
            .samples
            .iter()
            .take(1_028)
            .copied()
            .collect()
    })
}

fn estimate_all(model: &Model) {
    let Ok(mut engine) = model.engine(EngineParams::default()) else {
        return;
    };
    for s in drive() {
        if engine.push(&RawSample::from(*s)).is_err() {
            return;
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_model_never_panics(which in 0usize..ClassifierKind::ALL.len(), seed in any::<u64>()) {
        let bytes = terrain_fuzz::mutate_text(&seeds()[which], seed, MAX_LEN);
        let Ok(text) = std::str::from_utf8(&bytes) else {
            return Ok(());
        };
        let path = Path::new("fuzz-model.json");
        match Model::from_json(text, path) {
            Ok(model) => estimate_all(&model),
            Err(e) => prop_assert!(e.to_string().contains("fuzz-model.json"), "{e}"),
        }
    }
}

/// The seeds load and estimate (so mutations start from working models),
/// and the mutations reach the loader's error paths.
#[test]
fn seeds_load_and_mutations_reach_errors() {
    for (kind, text) in ClassifierKind::ALL.iter().zip(seeds()) {
        let model = Model::from_json(text, Path::new("seed.json")).unwrap();
        let mut engine = model.engine(EngineParams::default()).unwrap();
        let estimates = drive()
            .iter()
            .filter_map(|s| engine.push(&RawSample::from(*s)).unwrap().estimate())
            .count();
        assert_eq!(estimates, 10, "{kind}");
    }
    let mut errors = 0;
    for seed in 0..100u64 {
        let bytes = terrain_fuzz::mutate_text(&seeds()[(seed % 7) as usize], seed, MAX_LEN);
        let text = String::from_utf8_lossy(&bytes);
        errors += usize::from(Model::from_json(&text, Path::new("m.json")).is_err());
    }
    assert!(
        errors > 25,
        "only {errors} of 100 mutated models were refused"
    );
}
