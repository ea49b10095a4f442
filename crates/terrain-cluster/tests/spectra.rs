#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The spectra behind `terrain-cluster --k auto --k-method consensus-*`, on
//! the bundled CC0 BorealTC subset (`data/borealtc-mini`): the DAS and raw
//! windows of [`SpectralWindows`] describe exactly the windows of
//! `extract_windows`, and a consensus estimate built from them scores every
//! candidate, reproducibly.

use std::path::PathBuf;

use terrain_cluster::feature_selection::{SelectionError, SpectralWindows, transforms};
use terrain_cluster::k_estimation::{KInput, KMethod, KParams, estimate_k_with};
use terrain_dsp::{Channel, FeatureConfig, FeatureKind, ImuReading};
use terrain_eval::dataset::{Dataset, Labels, Recording, extract_windows, open};

fn mini() -> Dataset {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini");
    open(&[dir]).unwrap()
}

fn config(features: FeatureKind, channels: Vec<Channel>) -> FeatureConfig {
    FeatureConfig {
        features,
        channels,
        ..FeatureConfig::default()
    }
}

/// Row i of the spectra is row i of `extract_windows` for the same framing:
/// the DAS equals the `das` features, and the LD of the raw windows equals
/// the `ld` features, bit for bit (so the windows are the framer's), for one
/// and for two channels; the sequences are the per-recording window counts.
#[test]
fn spectra_are_the_windows_of_extract_windows() {
    let data = mini();
    for channels in [vec![Channel::Az], vec![Channel::Az, Channel::Gz]] {
        let lb = config(FeatureKind::Lb, channels.clone());
        let s = SpectralWindows::extract(&data, &lb).unwrap();
        let das = extract_windows(&data, &config(FeatureKind::Das, channels.clone())).unwrap();
        assert_eq!(s.len(), das.len());
        assert_eq!(s.das, das.features);
        assert_eq!((s.das_bins, s.window), (64, 128));
        let per_run: Vec<usize> = (0..das.run_ids.len() as u32)
            .map(|r| das.rows_of_run(r).len())
            .collect();
        assert_eq!(s.per_recording, per_run);
        assert_eq!(s.sequences.iter().sum::<usize>(), s.len());
        let ld = extract_windows(&data, &config(FeatureKind::Ld, channels.clone())).unwrap();
        let ours = transforms::low_dimensional(&s.data()).unwrap();
        assert_eq!(ours.x, ld.features);
        assert_eq!(ours.d, ld.dim());
        // The features, kept columns and descriptor of the config do not matter.
        let kept = FeatureConfig {
            columns: Some(vec![0]),
            ..lb
        };
        assert_eq!(SpectralWindows::extract(&data, &kept).unwrap(), s);
    }
}

#[test]
fn a_gyro_channel_without_angular_rates_is_named() {
    let samples: Vec<ImuReading> = (0..300)
        .map(|i| ImuReading {
            timestamp_ns: i * 10_000_000,
            accel: [0.0, 0.0, 9.8 + (i as f64 * 0.1).sin()],
            gyro: [f64::NAN; 3],
        })
        .collect();
    let data = Dataset {
        class_names: vec![],
        recordings: vec![Recording {
            run_id: "accel-only".into(),
            path: "accel-only.csv".into(),
            samples,
            has_gyro: false,
            labels: Labels::None,
            wheel: Vec::new(),
        }],
        sources: vec![],
    };
    let az = SpectralWindows::extract(&data, &config(FeatureKind::Lb, vec![Channel::Az])).unwrap();
    assert_eq!(az.len(), 2);
    let err = SpectralWindows::extract(&data, &config(FeatureKind::Lb, vec![Channel::Gy]));
    match err {
        Err(e @ SelectionError::MissingChannel { .. }) => {
            let text = e.to_string();
            assert!(
                text.contains("accel-only.csv") && text.contains("gy"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// What the CLI does for `--k auto --k-method consensus-ari|ami`: LB
/// features for the final clustering, the az spectra for the
/// representations, every candidate k scored, the same estimate twice.
#[test]
fn consensus_from_the_spectra_of_real_windows() {
    let mut data = mini();
    // The first four recordings (about 140 windows) keep the test short.
    data.recordings.truncate(4);
    let lb = config(FeatureKind::Lb, vec![Channel::Az]);
    let set = extract_windows(&data, &lb).unwrap();
    let s = SpectralWindows::extract(&data, &lb).unwrap();
    let input = KInput {
        x: &set.features,
        d: set.dim(),
        sequences: &s.sequences,
        spectra: Some(s.data()),
    };
    for method in [KMethod::ConsensusAri, KMethod::ConsensusAmi] {
        let p = KParams::new(method, 4, 0);
        let est = estimate_k_with(&input, &p).unwrap();
        assert_eq!(
            est.scores.iter().map(|s| s.0).collect::<Vec<_>>(),
            vec![2, 3, 4]
        );
        assert!(est.scores.iter().all(|s| s.1.is_finite()), "{est:?}");
        assert!((2..=4).contains(&est.k));
        assert_eq!(est, estimate_k_with(&input, &p).unwrap());
    }
}
