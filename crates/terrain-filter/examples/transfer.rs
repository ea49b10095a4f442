//! One drive → other drives (issue 12): train on one run per terrain joined
//! as one recording (the `terraind train` path: `training::train`, grouped CV
//! over blocks of 60 windows), test on every other run, and print the
//! held-out average per-class TPR beside the cross-validated one.
//! Repetition `i` trains on the `i`-th longest run of each terrain (ties in
//! runs.csv order; terrains with fewer runs wrap around). Features: LB of `CHANNELS`.
//!
//! ```text
//! cargo run --release -p terrain-filter --example transfer -- \
//!     DIR CHANNELS KINDS REPS MIN_RELATIVE_SD GMM_VAR_FLOOR RULE
//! e.g. … /work/shared/data/borealtc az svm,gmm,knn 5 0.01 0.1 default
//! ```
//! With `LRO=5` in the environment it runs instead leave-runs-out over all
//! runs (5 grouped folds by run, seed 0, each kind's documented defaults, as
//! `terrain-lab classifiers` does) with the given floors, and prints
//! `kind lro tpr`: the held-out-run evaluation that chose the floors.
//! `FEATURES=das` uses the amplitude spectrum instead of LB.
//! The environment variable `BLOCK` overrides the CV block length (60
//! windows; the bundled mini runs need 20). `RULE` is `default` (the robust defaults when the CV is blind to drive
//! shift) or `grid` (the grid's choice anyway). Output: one tab-separated
//! line `kind rep cv held-out chosen` per (kind, repetition) and a `mean`
//! line per kind. `docs/results/transfer.md` holds what it printed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use terrain_dsp::{Channel, FeatureConfig, FeatureKind, ZScoreParams};
use terrain_eval::dataset::{FaultyRows, WindowSet, extract_windows, open_with};
use terrain_eval::metrics::average_tpr;
use terrain_filter::PosteriorClassifier;
use terrain_filter::classifiers::gmm::GmmParams;
use terrain_filter::model::{ClassifierKind, ClassifierParams};
use terrain_filter::training::{BlindCvRule, TrainOptions, train};

/// The rows `rows` of `set` as one recording.
fn joined(set: &WindowSet, rows: &[usize]) -> WindowSet {
    WindowSet {
        config: set.config.clone(),
        columns: set.columns.clone(),
        features: rows.iter().flat_map(|&i| set.row(i).to_vec()).collect(),
        start_ns: rows.iter().map(|&i| set.start_ns[i]).collect(),
        end_ns: rows.iter().map(|&i| set.end_ns[i]).collect(),
        run: vec![0; rows.len()],
        label: rows.iter().map(|&i| set.label[i]).collect(),
        run_ids: vec!["joined".into()],
        class_names: set.class_names.clone(),
        resets: vec![0],
        checks: vec![Default::default()],
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    assert!(a.len() == 8, "usage: see the file's documentation");
    let dir = PathBuf::from(&a[1]);
    let channels: Vec<Channel> = if a[2] == "all" {
        Channel::SIX_AXES.to_vec()
    } else {
        a[2].split(',').map(|c| c.parse().unwrap()).collect()
    };
    let kinds = ClassifierKind::parse_list(&a[3]).unwrap();
    let reps: usize = a[4].parse().unwrap();
    let floor: f64 = a[5].parse().unwrap();
    let gmm_floor: f64 = a[6].parse().unwrap();
    let rule = match a[7].as_str() {
        "default" => BlindCvRule::RobustDefault,
        "grid" => BlindCvRule::Grid,
        r => panic!("rule {r}: default or grid"),
    };
    let data = open_with(&[dir], FaultyRows::Keep).unwrap();
    let config = FeatureConfig {
        channels,
        // FEATURES=das in the environment: the 64-bin amplitude spectrum.
        features: match std::env::var("FEATURES").as_deref() {
            Ok("das") => FeatureKind::Das,
            _ => FeatureKind::Lb,
        },
        ..FeatureConfig::default()
    };
    let set = extract_windows(&data, &config).unwrap();
    let k = set.class_names.len();
    let mut runs_of: Vec<Vec<u32>> = vec![vec![]; k];
    for r in 0..set.run_ids.len() as u32 {
        if let Some(Some(l)) = set.rows_of_run(r).next().map(|i| set.label[i]) {
            runs_of[l as usize].push(r);
        }
    }
    // Longest first (stable): a labelled drive holds a good stretch of
    // every terrain, and a run shorter than two CV blocks cannot be CV'd.
    for v in &mut runs_of {
        v.sort_by_key(|&r| std::cmp::Reverse(set.rows_of_run(r).len()));
    }
    if let Some(f) = std::env::var_os("LRO") {
        let folds: usize = f.to_string_lossy().parse().unwrap();
        let labels = set.labels().unwrap();
        let folds =
            terrain_filter::model_selection::grouped_k_fold(&set.run, &labels, &set.run, folds, 0)
                .unwrap();
        let rows = terrain_filter::training::LabelledRows {
            x: &set.features,
            d: set.dim(),
            labels: &labels,
            groups: &set.run,
            n_classes: k,
        };
        let z = ZScoreParams {
            min_relative_sd: floor,
        };
        for kind in kinds {
            let params = match kind {
                ClassifierKind::Gmm => ClassifierParams::Gmm(GmmParams {
                    var_floor: gmm_floor,
                    ..GmmParams::default()
                }),
                k => k.default_params(),
            };
            let mut pred = vec![0u32; labels.len()];
            for f in &folds {
                let (zs, model) = rows.fit_with(&f.train, &params, &z, 0).unwrap();
                let p = rows.predict(&f.test, &zs, &model).unwrap();
                for (&i, r) in f.test.iter().zip(p.chunks_exact(k)) {
                    pred[i] = terrain_dsp::log_space::argmax(r) as u32;
                }
            }
            let tpr = average_tpr(&labels, &pred).unwrap();
            println!("{kind}	lro	{tpr:.4}	floor={floor} gmm_floor={gmm_floor}");
        }
        return;
    }
    for kind in kinds {
        let (mut cv_sum, mut ho_sum) = (0.0, 0.0);
        for rep in 0..reps {
            let train_runs: Vec<u32> = runs_of.iter().map(|v| v[rep % v.len()]).collect();
            let labelled = (0..set.len()).filter(|&i| set.label[i].is_some());
            let (tr, te): (Vec<usize>, Vec<usize>) =
                labelled.partition(|&i| train_runs.contains(&set.run[i]));
            let mut opts = TrainOptions::new(kind);
            opts.select_filter = false;
            opts.normaliser = ZScoreParams {
                min_relative_sd: floor,
            };
            opts.blind_rule = rule;
            // The bundled runs are short (20–50 windows): BLOCK=20 there.
            if let Some(b) = std::env::var_os("BLOCK") {
                opts.block = b.to_string_lossy().parse().unwrap();
            }
            if kind == ClassifierKind::Gmm {
                opts.points = Some(vec![ClassifierParams::Gmm(GmmParams {
                    var_floor: gmm_floor,
                    ..GmmParams::default()
                })]);
            }
            let out = train(&joined(&set, &tr), &opts, &|_, _| {}).unwrap();
            let mut x = vec![0.0; set.dim()];
            let mut s = vec![0.0; out.classifier.scratch_len()];
            let mut p = vec![0.0; k];
            let (mut truth, mut pred) = (vec![], vec![]);
            for &i in &te {
                x.copy_from_slice(set.row(i));
                out.normaliser.transform_row(&mut x).unwrap();
                out.classifier.posterior(&x, &mut s, &mut p).unwrap();
                truth.push(set.label[i].unwrap());
                pred.push(terrain_dsp::log_space::argmax(&p) as u32);
            }
            let ho = average_tpr(&truth, &pred).unwrap();
            let names: Vec<&str> = train_runs
                .iter()
                .map(|&r| set.run_ids[r as usize].as_str())
                .collect();
            println!(
                "{kind}\t{rep}\t{:.4}\t{ho:.4}\t{}\t{}",
                out.cv_tpr,
                out.params.summary(),
                names.join(",")
            );
            cv_sum += out.cv_tpr;
            ho_sum += ho;
        }
        println!(
            "{kind}\tmean\t{:.4}\t{:.4}\tfloor={floor} gmm_floor={gmm_floor} rule={}",
            cv_sum / reps as f64,
            ho_sum / reps as f64,
            a[7]
        );
    }
}
