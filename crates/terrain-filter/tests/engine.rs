//! The engine on real data: held-out BorealTC runs streamed sample by sample
//! give exactly the batch pipeline's estimates, deterministically, and
//! discontinuities are flagged.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::sync::Arc;

use terrain_dsp::{Channel, FeatureConfig, ImuReading, RawSample, ZScore};
use terrain_eval::dataset::{Dataset, extract_windows, open};
use terrain_filter::bayes_filter::{
    BayesFilterParams, DEFAULT_SUM_TOLERANCE, Posterior, PosteriorBayesFilter, TransitionScheme,
};
use terrain_filter::classifiers::gmm::{GmmClassifier, GmmParams};
use terrain_filter::{Engine, EngineParams, Fit, PosteriorClassifier, TrainingSet};

fn mini() -> Dataset {
    open(&[PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini")]).unwrap()
}

fn config() -> FeatureConfig {
    FeatureConfig {
        channels: vec![Channel::Az, Channel::Ax, Channel::Gz],
        ..FeatureConfig::default()
    }
}

/// Fits z-score + GMM on every run except those whose index is `held_out`.
fn train(data: &Dataset, held_out: usize) -> (ZScore, Arc<GmmClassifier>) {
    let set = extract_windows(data, &config()).unwrap();
    let keep: Vec<usize> = (0..set.len())
        .filter(|&i| set.run[i] as usize % 3 != held_out)
        .collect();
    let mut x: Vec<f64> = keep.iter().flat_map(|&i| set.row(i).to_vec()).collect();
    let y: Vec<u32> = keep.iter().map(|&i| set.label[i].unwrap()).collect();
    let g: Vec<u32> = keep.iter().map(|&i| set.run[i]).collect();
    let z = ZScore::fit(&x, set.dim()).unwrap();
    z.transform(&mut x).unwrap();
    let ts = TrainingSet::new(&x, set.dim(), &y, &g, set.class_names.len()).unwrap();
    let gmm = GmmClassifier::fit(&ts, &GmmParams::default(), 0).unwrap();
    (z, Arc::new(gmm))
}

fn filter_params(k: usize) -> BayesFilterParams {
    BayesFilterParams::new(k)
        .with_scheme(TransitionScheme::AdaptiveWindow)
        .with_threshold(0.8)
}

#[test]
fn streaming_equals_batch_on_held_out_runs() {
    let data = mini();
    let (z, gmm) = train(&data, 0);
    let k = data.class_names.len();
    let held: Vec<usize> = (0..data.recordings.len()).filter(|r| r % 3 == 0).collect();
    // Batch: features of the held-out runs, normalised, classified, filtered per run.
    let set = extract_windows(&data, &config()).unwrap();
    for &r in &held {
        let mut engine = Engine::new(
            config(),
            z.clone(),
            gmm.clone(),
            filter_params(k),
            EngineParams::default(),
        )
        .unwrap();
        let mut filter = PosteriorBayesFilter::new(filter_params(k)).unwrap();
        let rows = set.rows_of_run(r as u32);
        let mut expected = vec![];
        for i in rows.clone() {
            let mut x = set.row(i).to_vec();
            z.transform_row(&mut x).unwrap();
            let mut p = vec![0.0; k];
            let mut scratch = vec![0.0; gmm.scratch_len()];
            gmm.posterior(&x, &mut scratch, &mut p).unwrap();
            let checked = Posterior::new(&p, k, DEFAULT_SUM_TOLERANCE).unwrap();
            expected.push((p.clone(), filter.step(checked).unwrap()));
        }
        let mut got = vec![];
        for s in &data.recordings[r].samples {
            if let Some(e) = engine.push(&RawSample::from(*s)).unwrap().estimate() {
                got.push(e);
            }
        }
        assert_eq!(got.len(), rows.len(), "run {}", data.recordings[r].run_id);
        for ((e, (p, step)), i) in got.iter().zip(&expected).zip(rows) {
            assert_eq!(e.posterior(), p.as_slice());
            assert_eq!(e.filtered(), step.filtered());
            assert_eq!(e.filtered_class, step.filtered_class);
            assert_eq!(e.window_start_ns, set.start_ns[i]);
            assert!(!e.degraded);
            assert!((e.filtered().iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        assert_eq!(engine.counters().windows, got.len() as u64);
    }
}

#[test]
fn gaps_and_bad_samples_degrade_and_never_fail() {
    let data = mini();
    let (z, gmm) = train(&data, 1);
    let k = data.class_names.len();
    let mut engine =
        Engine::new(config(), z, gmm, filter_params(k), EngineParams::default()).unwrap();
    let samples: &[ImuReading] = &data.recordings[1].samples;
    let mut estimates = vec![];
    for (i, s) in samples.iter().enumerate() {
        let mut s = *s;
        if i == 1000 {
            s.accel[2] = f64::NAN;
        }
        if i >= 2000 {
            // A 20 s gap: the framer and the filter both reset.
            s.timestamp_ns += 20_000_000_000;
        }
        if let Some(e) = engine.push(&RawSample::from(s)).unwrap().estimate() {
            estimates.push(e);
        }
    }
    // The NaN is rejected by the sample checks and never framed; the step
    // over it (two periods) is a gap, a short one that keeps the filter.
    assert_eq!(engine.check_counters().non_finite, 1);
    let c = engine.counters();
    assert_eq!((c.non_finite, c.gaps, c.filter_resets), (0, 2, 1));
    assert_eq!(c.degraded, 2);
    assert_eq!(estimates.iter().filter(|e| e.degraded).count(), 2);
    // The first window after each discontinuity is the degraded one.
    let first_after_nan = estimates
        .iter()
        .position(|e| e.window_start_ns > samples[1000].timestamp_ns)
        .unwrap();
    assert!(estimates[first_after_nan].degraded);
}

#[test]
fn mismatched_models_are_rejected() {
    let data = mini();
    let (z, gmm) = train(&data, 2);
    let k = data.class_names.len();
    let other = FeatureConfig::default();
    let e = Engine::new(
        other,
        z.clone(),
        gmm.clone(),
        filter_params(k),
        EngineParams::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("normaliser dimension"), "{e}");
    let e = Engine::new(
        config(),
        z,
        gmm,
        filter_params(k + 1),
        EngineParams::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("filter classes"), "{e}");
}
