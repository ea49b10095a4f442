//! Issue 12: a model trained on one drive and tested on another. Bundled data
//! only (`data/borealtc-mini`: three runs of each of five terrains), LB of the
//! six axes, the SVM of `terraind train` (`training::train`, no filter
//! selection).
//!
//! One drive = the `i`-th run of every terrain joined as one recording (as one
//! labelled drive is); its CV runs on contiguous blocks of that recording and
//! cannot see the drive-to-drive shift. Measured (mean over i = 0, 1, 2,
//! CV → held-out average per-class TPR on the other ten runs):
//!
//! - this build (robust defaults C = 10, γ = 1/d when the CV is blind, sd
//!   floor 1 %, blocks shortened from 60 to 15 windows on this short drive):
//!   0.639 → 0.545, and the outcome carries the warning;
//! - the grid's choice with no sd floor (what main chose, C = 10/1/100 with
//!   γ = 0.01; same blocks): 0.657 → 0.497, a gap of 16 points. Main itself
//!   refuses to train here (blocks of 60 give 3 groups for 5 folds) and has
//!   no warning, so the first test below fails on main either way.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use terrain_dsp::{Channel, FeatureConfig, FeatureKind};
use terrain_eval::dataset::{WindowSet, extract_windows, open};
use terrain_eval::metrics::average_tpr;
use terrain_filter::PosteriorClassifier;
use terrain_filter::model::{ClassifierKind, ClassifierParams};
use terrain_filter::training::{TrainOptions, TrainOutcome, train};

fn windows() -> WindowSet {
    let data = open(&[PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini")])
        .unwrap();
    let config = FeatureConfig {
        channels: Channel::SIX_AXES.to_vec(),
        features: FeatureKind::Lb,
        ..FeatureConfig::default()
    };
    extract_windows(&data, &config).unwrap()
}

/// The runs of each class, in runs.csv order.
fn runs_of(set: &WindowSet) -> Vec<Vec<u32>> {
    let mut out = vec![vec![]; set.class_names.len()];
    for r in 0..set.run_ids.len() as u32 {
        let l = set.label[set.rows_of_run(r).start].unwrap();
        out[l as usize].push(r);
    }
    out
}

/// The rows of the runs `runs`; `join` makes them one recording.
fn subset(set: &WindowSet, runs: &[u32], join: bool) -> WindowSet {
    let rows: Vec<usize> = (0..set.len())
        .filter(|&i| runs.contains(&set.run[i]))
        .collect();
    let mut ids: Vec<u32> = rows.iter().map(|&i| set.run[i]).collect();
    ids.dedup();
    WindowSet {
        config: set.config.clone(),
        columns: set.columns.clone(),
        features: rows.iter().flat_map(|&i| set.row(i).to_vec()).collect(),
        start_ns: rows.iter().map(|&i| set.start_ns[i]).collect(),
        end_ns: rows.iter().map(|&i| set.end_ns[i]).collect(),
        run: rows
            .iter()
            .map(|&i| {
                if join {
                    0
                } else {
                    ids.iter().position(|&r| r == set.run[i]).unwrap() as u32
                }
            })
            .collect(),
        label: rows.iter().map(|&i| set.label[i]).collect(),
        run_ids: if join {
            vec!["joined".into()]
        } else {
            ids.iter()
                .map(|&r| set.run_ids[r as usize].clone())
                .collect()
        },
        class_names: set.class_names.clone(),
        resets: vec![0; if join { 1 } else { ids.len() }],
        checks: vec![Default::default(); if join { 1 } else { ids.len() }],
    }
}

/// Average per-class TPR of `out` on every run not in `train_runs`.
fn held_out(set: &WindowSet, out: &TrainOutcome, train_runs: &[u32]) -> f64 {
    let k = set.class_names.len();
    let (mut truth, mut pred) = (vec![], vec![]);
    let mut x = vec![0.0; set.dim()];
    let mut s = vec![0.0; out.classifier.scratch_len()];
    let mut p = vec![0.0; k];
    for i in (0..set.len()).filter(|&i| !train_runs.contains(&set.run[i])) {
        x.copy_from_slice(set.row(i));
        out.normaliser.transform_row(&mut x).unwrap();
        out.classifier.posterior(&x, &mut s, &mut p).unwrap();
        truth.push(set.label[i].unwrap());
        pred.push(terrain_dsp::log_space::argmax(&p) as u32);
    }
    average_tpr(&truth, &pred).unwrap()
}

fn options() -> TrainOptions {
    let mut o = TrainOptions::new(ClassifierKind::Svm);
    o.select_filter = false;
    o
}

#[test]
fn one_drive_warns_and_transfers_with_the_robust_defaults() {
    let set = windows();
    let runs = runs_of(&set);
    let (mut cv, mut ho) = (0.0, 0.0);
    for i in 0..3 {
        let train_runs: Vec<u32> = runs.iter().map(|r| r[i]).collect();
        let out = train(&subset(&set, &train_runs, true), &options(), &|_, _| {}).unwrap();
        let h = held_out(&set, &out, &train_runs);
        // The target: within 3 points of the CV, or the training
        // output says why not.
        assert!(
            (h - out.cv_tpr).abs() <= 0.03 || out.drive_shift.is_some(),
            "drive {i}: CV {} vs held-out {h} and no warning",
            out.cv_tpr
        );
        let w = out.drive_shift.as_ref().expect("one recording must warn");
        assert_eq!(w.recordings, 1);
        assert_eq!(w.short_classes.len(), 5);
        assert!(w.short_classes.iter().all(|(_, r)| *r == 1), "{w:?}");
        let m = w.message();
        assert!(
            m.contains("1 recording") && m.contains("SNOW (1 run)"),
            "{m}"
        );
        assert_eq!(
            out.params,
            ClassifierKind::Svm.default_params(),
            "robust default"
        );
        assert!(out.groups.starts_with("blocks of"), "{}", out.groups);
        cv += out.cv_tpr / 3.0;
        ho += h / 3.0;
    }
    // Measured 0.545 (held-out) and 0.639 (CV); bounds a few points under.
    assert!(ho >= 0.52, "held-out {ho}");
    assert!(cv >= 0.60, "CV {cv}");
}

#[test]
fn two_runs_per_class_warn_three_do_not() {
    let set = windows();
    let runs = runs_of(&set);
    let two: Vec<u32> = runs.iter().flat_map(|r| r[..2].to_vec()).collect();
    let mut o = options();
    // One grid point keeps the test short; the warning does not depend on it.
    o.points = Some(vec![ClassifierParams::Svm(Default::default())]);
    let out = train(&subset(&set, &two, false), &o, &|_, _| {}).unwrap();
    let w = out.drive_shift.expect("two runs per class must warn");
    assert_eq!(w.recordings, 10);
    assert!(w.short_classes.iter().all(|(_, r)| *r == 2), "{w:?}");
    assert!(w.message().contains("ICE (2 runs)"));
    let all: Vec<u32> = runs.concat();
    let out = train(&subset(&set, &all, false), &o, &|_, _| {}).unwrap();
    assert!(out.drive_shift.is_none(), "{:?}", out.drive_shift);
}
