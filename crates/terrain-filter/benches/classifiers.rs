//! Posterior of one window for the k-NN, PNN, GMM and MLP classifiers, steady
//! state (fitted model, warm scratch), on LB features of all six channels
//! (d = 36) of the bundled BorealTC subset, z-scored with training statistics.
//!
//! Training rows come from 12 of the 15 runs and the timed queries from the
//! other 3 (every fifth run, starting at the third), cycling through their
//! windows, so that no query finds itself in the training set:
//!
//! - `hop100`: the standard framing (128 samples, hop 100): ~400 training rows;
//! - `hop9`: the same runs framed with hop 9, ~4 700 training rows, the size of
//!   the full BorealTC training set that the k-NN budget (≤ 5 µs) is set for.
//!
//! `knn_k5` uses the default exact search (principal-axis ordering with partial
//! distances), `knn_k5_scan` the exact scan with early exit (`KnnSearch::Scan`),
//! `knn_k5_kdtree` the k-d tree (`KnnSearch::KdTree`);
//! `knn_az_*` are the k-NN on the thesis's single channel (az, d = 6).
//!
//! Run: `CARGO_TARGET_DIR=/work/targets/post cargo bench -p terrain-filter --bench classifiers`.

// Bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use terrain_dsp::{Channel, FeatureConfig, FeatureKind, ZScore};
use terrain_eval::dataset::{Dataset, extract_windows, open};
use terrain_filter::classifiers::gmm::{GmmClassifier, GmmParams};
use terrain_filter::classifiers::knn::{KnnClassifier, KnnParams, KnnSearch};
use terrain_filter::classifiers::mlp::{MlpClassifier, MlpParams};
use terrain_filter::classifiers::pnn::{PnnClassifier, PnnParams};
use terrain_filter::{Fit, PosteriorClassifier, TrainingSet};

struct Split {
    d: usize,
    k: usize,
    train_x: Vec<f64>,
    train_y: Vec<u32>,
    train_g: Vec<u32>,
    test_x: Vec<f64>,
}

fn held_out(run: u32) -> bool {
    run % 5 == 2
}

fn split(data: &Dataset, channels: Vec<Channel>, hop: usize) -> Split {
    let config = FeatureConfig {
        channels,
        features: FeatureKind::Lb,
        hop,
        ..FeatureConfig::default()
    };
    let set = extract_windows(data, &config).unwrap();
    let d = set.dim();
    let y = set.labels().unwrap();
    let mut s = Split {
        d,
        k: set.class_names.len(),
        train_x: Vec::new(),
        train_y: Vec::new(),
        train_g: Vec::new(),
        test_x: Vec::new(),
    };
    for (i, (&label, &run)) in y.iter().zip(&set.run).enumerate() {
        if held_out(run) {
            s.test_x.extend_from_slice(set.row(i));
        } else {
            s.train_x.extend_from_slice(set.row(i));
            s.train_y.push(label);
            s.train_g.push(run);
        }
    }
    let z = ZScore::fit(&s.train_x, d).unwrap();
    z.transform(&mut s.train_x).unwrap();
    z.transform(&mut s.test_x).unwrap();
    s
}

fn time_posterior(c: &mut Criterion, name: &str, m: &dyn PosteriorClassifier, queries: &[f64]) {
    let d = m.dim();
    let mut scratch = vec![0.0; m.scratch_len()];
    let mut out = vec![0.0; m.n_classes()];
    let mut rows = queries.chunks_exact(d).cycle();
    c.bench_function(name, |b| {
        b.iter(|| {
            let q = rows.next().unwrap();
            m.posterior(black_box(q), &mut scratch, &mut out).unwrap();
            black_box(&out);
        })
    });
}

fn bench(c: &mut Criterion) {
    let mini = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini");
    let data = open(&[mini]).unwrap();
    let six = vec![
        Channel::Ax,
        Channel::Ay,
        Channel::Az,
        Channel::Gx,
        Channel::Gy,
        Channel::Gz,
    ];
    for hop in [100, 9] {
        let s = split(&data, six.clone(), hop);
        let t = TrainingSet::new(&s.train_x, s.d, &s.train_y, &s.train_g, s.k).unwrap();
        let tag = format!("hop{hop}/n{}/d{}", s.train_y.len(), s.d);
        eprintln!(
            "{tag}: {} training rows, {} query rows",
            s.train_y.len(),
            s.test_x.len() / s.d
        );
        let knn = KnnClassifier::fit(&t, &KnnParams::default(), 0).unwrap();
        time_posterior(c, &format!("knn_k5/{tag}"), &knn, &s.test_x);
        let knn32 = KnnClassifier::fit(
            &t,
            &KnnParams {
                k: 32,
                ..KnnParams::default()
            },
            0,
        )
        .unwrap();
        time_posterior(c, &format!("knn_k32/{tag}"), &knn32, &s.test_x);
        let pnn = PnnClassifier::fit(&t, &PnnParams::default(), 0).unwrap();
        time_posterior(c, &format!("pnn/{tag}"), &pnn, &s.test_x);
        let gmm = GmmClassifier::fit(&t, &GmmParams::default(), 0).unwrap();
        time_posterior(c, &format!("gmm/{tag}"), &gmm, &s.test_x);
        let mlp = MlpClassifier::fit(&t, &MlpParams::default(), 0).unwrap();
        time_posterior(c, &format!("mlp_h16/{tag}"), &mlp, &s.test_x);

        let scan = KnnParams {
            search: KnnSearch::Scan,
            ..KnnParams::default()
        };
        let knn_scan = KnnClassifier::fit(&t, &scan, 0).unwrap();
        time_posterior(c, &format!("knn_k5_scan/{tag}"), &knn_scan, &s.test_x);
        let tree = KnnParams {
            search: KnnSearch::KdTree,
            ..KnnParams::default()
        };
        let knn_tree = KnnClassifier::fit(&t, &tree, 0).unwrap();
        time_posterior(c, &format!("knn_k5_kdtree/{tag}"), &knn_tree, &s.test_x);
    }
    let s = split(&data, vec![Channel::Az], 9);
    let t = TrainingSet::new(&s.train_x, s.d, &s.train_y, &s.train_g, s.k).unwrap();
    let tag = format!("hop9/n{}/d{}", s.train_y.len(), s.d);
    for search in [KnnSearch::PrincipalAxes, KnnSearch::Scan, KnnSearch::KdTree] {
        let knn = KnnClassifier::fit(&t, &KnnParams { k: 5, search }, 0).unwrap();
        time_posterior(c, &format!("knn_az_k5_{search:?}/{tag}"), &knn, &s.test_x);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
