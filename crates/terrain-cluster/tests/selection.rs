#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Feature selection against its oracles and on synthetic problems.
//!
//! Fixtures: `tests/fixtures/selection_fixtures.json`, written by
//! `scripts/fixtures/selection_fixtures.py` (numpy 2.4.6, scikit-learn 1.9.1,
//! scipy 1.17.1, statsmodels 0.15.0; the versions are in the file).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use serde_json::Value;
use statrs::function::gamma::digamma;
use terrain_cluster::feature_selection::{
    Criterion, ForwardParams, ForwardSelection, KsgMutualInformation, KsgParams, MiBackward,
    MiBackwardParams, SelectedFeatures, THESIS_REMOVAL_STEPS,
};
use terrain_dsp::{FeatureConfig, FeatureKind};

fn fixtures() -> Value {
    serde_json::from_str(include_str!("fixtures/selection_fixtures.json")).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    Vec::deserialize(v).unwrap()
}

fn labels(v: &Value) -> Vec<u32> {
    Vec::deserialize(v).unwrap()
}

#[test]
fn fixtures_record_their_generator() {
    let g = &fixtures()["generator"];
    assert_eq!(g["script"], "scripts/fixtures/selection_fixtures.py");
    assert_eq!(g["scikit-learn"], "1.9.1");
    assert_eq!(g["numpy"], "2.4.6");
    assert_eq!(g["scipy"], "1.17.1");
}

/// KSG c–c against sklearn `_compute_mi_cc` (tie-free data), 1e-12.
#[test]
fn ksg_continuous_matches_sklearn() {
    let f = fixtures();
    let cases = f["ksg_cc"].as_array().unwrap();
    assert!(cases.len() >= 5);
    for case in cases {
        let k = case["k"].as_u64().unwrap() as usize;
        let (x, y) = (floats(&case["x"]), floats(&case["y"]));
        let est = KsgMutualInformation::new(KsgParams {
            k,
            clip_negative: true,
        })
        .unwrap();
        let got = est.continuous(&x, 1, &y, 1).unwrap();
        let want = case["mi"].as_f64().unwrap();
        assert!(
            (got - want).abs() < 1e-12,
            "n={} k={k}: {got} vs {want}",
            x.len()
        );
    }
    // The last case is clipped by sklearn; unclipped it is negative.
    let last = cases.last().unwrap();
    assert_eq!(last["mi"].as_f64().unwrap(), 0.0);
    let raw = KsgMutualInformation::new(KsgParams {
        k: 3,
        clip_negative: false,
    })
    .unwrap()
    .continuous(&floats(&last["x"]), 1, &floats(&last["y"]), 1)
    .unwrap();
    assert!(raw < 0.0, "{raw}");
}

/// KSG c–d against sklearn `_compute_mi_cd`, 1e-12.
#[test]
fn ksg_discrete_matches_sklearn() {
    let f = fixtures();
    for case in f["ksg_cd"].as_array().unwrap() {
        let k = case["k"].as_u64().unwrap() as usize;
        let (c, l) = (floats(&case["c"]), labels(&case["labels"]));
        let est = KsgMutualInformation::new(KsgParams {
            k,
            clip_negative: true,
        })
        .unwrap();
        let got = est.continuous_discrete(&c, &l).unwrap();
        let want = case["mi"].as_f64().unwrap();
        assert!(
            (got - want).abs() < 1e-12,
            "n={} k={k}: {got} vs {want}",
            c.len()
        );
        // The batch form gives the same bits.
        assert_eq!(est.per_column(&c, 1, &l).unwrap()[0], got);
    }
}

/// statrs digamma against scipy (E34: ψ(1) = −γ), 1e-13.
#[test]
fn digamma_matches_scipy() {
    let f = fixtures();
    let d = &f["digamma"];
    for (x, want) in floats(&d["x"]).into_iter().zip(floats(&d["psi"])) {
        assert!(
            (digamma(x) - want).abs() < 1e-13 * want.abs().max(1.0),
            "ψ({x})"
        );
    }
}

/// n rows, `d` columns of N(0, 1) noise; the columns in `informative` carry
/// `k` terrains in runs of `run` windows (centres 6 apart).
fn structured(
    n: usize,
    d: usize,
    informative: &[usize],
    k: usize,
    run: usize,
    seed: u64,
) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut normal = move || {
        use rand::Rng;
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    (0..n)
        .flat_map(|i| {
            let c = ((i / run) % k) as f64;
            (0..d)
                .map(|j| {
                    let shift = match informative.iter().position(|&a| a == j) {
                        Some(p) => 6.0 * if p % 2 == 0 { c } else { (c - 1.0).abs() },
                        None => 0.0,
                    };
                    normal() + shift
                })
                .collect::<Vec<f64>>()
        })
        .collect()
}

/// 2 of 10 features carry the cluster structure: every removal step of the
/// thesis keeps exactly those two.
#[test]
fn mi_backward_picks_the_two_structured_features() {
    let n = 300;
    let x = structured(n, 10, &[3, 7], 3, 25, 1);
    for r in THESIS_REMOVAL_STEPS {
        let p = MiBackwardParams {
            r,
            target: 2,
            ..MiBackwardParams::new(3)
        };
        let sel = MiBackward::run(&x, 10, &[n], &p).unwrap();
        assert_eq!(sel.selected, vec![3, 7], "r = {r}");
        // E35: steps of min(r, |A| − target).
        let sizes: Vec<usize> = sel.steps.iter().map(|s| s.active.len()).collect();
        let mut want = vec![10usize];
        while *want.last().unwrap() > 2 {
            let a = *want.last().unwrap();
            want.push(a - r.min(a - 2));
        }
        want.pop();
        assert_eq!(sizes, want, "r = {r}");
    }
}

#[test]
fn forward_mi_wrapper_picks_the_two_structured_features() {
    let n = 240;
    let x = structured(n, 10, &[2, 8], 2, 30, 2);
    let p = ForwardParams {
        target: 2,
        ..ForwardParams::new(2, Criterion::MutualInformation)
    };
    let sel = ForwardSelection::run(&x, 10, &[n], &p).unwrap();
    let mut got = sel.selected.clone();
    got.sort_unstable();
    assert_eq!(got, vec![2, 8], "{:?}", sel.steps[0].scores);
    assert_eq!(sel.steps[0].candidates.len(), 10);
    assert_eq!(sel.steps[1].candidates.len(), 9);
}

/// A selection over DAS columns becomes a feature configuration with the bands
/// in Hz (bin n ↔ n·100/128 Hz), and serialises.
#[test]
fn das_selection_as_a_feature_configuration() {
    let n = 200;
    let x = structured(n, 64, &[10, 20], 2, 25, 3);
    let p = MiBackwardParams {
        r: 32,
        target: 2,
        ..MiBackwardParams::new(2)
    };
    let sel = MiBackward::run(&x, 64, &[n], &p).unwrap();
    assert_eq!(sel.selected, vec![10, 20]);
    let base = FeatureConfig {
        features: FeatureKind::Das,
        ..FeatureConfig::default()
    };
    let features: SelectedFeatures = sel.to_features(base).unwrap();
    assert_eq!(features.names, vec!["az.das10", "az.das20"]);
    assert_eq!(
        features.bands_hz,
        vec![10.0 * 100.0 / 128.0, 20.0 * 100.0 / 128.0]
    );
    let text = serde_json::to_string(&features).unwrap();
    let back: SelectedFeatures = serde_json::from_str(&text).unwrap();
    back.validate().unwrap();
    assert_eq!(back, features);
}

/// A two-channel DAS stack (az then ax, 64 bins each): the selection names
/// the channel of each kept bin.
#[test]
fn multi_channel_stack_selection() {
    let n = 300;
    let x = structured(n, 128, &[10, 64 + 5], 2, 30, 5);
    let p = MiBackwardParams {
        r: 126,
        target: 2,
        ..MiBackwardParams::new(2)
    };
    let sel = MiBackward::run(&x, 128, &[n], &p).unwrap();
    assert_eq!(sel.selected, vec![10, 69]);
    assert_eq!(sel.steps.len(), 1);
    let base = FeatureConfig {
        channels: vec![terrain_dsp::Channel::Az, terrain_dsp::Channel::Ax],
        features: FeatureKind::Das,
        ..FeatureConfig::default()
    };
    let features = sel.to_features(base).unwrap();
    assert_eq!(features.names, vec!["az.das10", "ax.das5"]);
    assert_eq!(
        features.bands_hz,
        vec![10.0 * 100.0 / 128.0, 5.0 * 100.0 / 128.0]
    );
}

#[test]
fn selection_is_deterministic_for_a_seed() {
    let n = 200;
    let x = structured(n, 6, &[1, 4], 2, 20, 4);
    let mut p = MiBackwardParams {
        r: 1,
        target: 2,
        ..MiBackwardParams::new(2)
    };
    p.pipeline.seed = 17;
    let a = MiBackward::run(&x, 6, &[120, 80], &p).unwrap();
    let b = MiBackward::run(&x, 6, &[120, 80], &p).unwrap();
    assert_eq!(a, b);
}
