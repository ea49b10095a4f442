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

mod held_out;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use terrain_dsp::Channel;
use terrain_filter::classifiers::gmm::{GmmClassifier, GmmParams};
use terrain_filter::classifiers::knn::{KnnClassifier, KnnParams, KnnSearch};
use terrain_filter::classifiers::mlp::{MlpClassifier, MlpParams};
use terrain_filter::classifiers::pnn::{PnnClassifier, PnnParams};
use terrain_filter::{Fit, PosteriorClassifier};

use held_out::{bundled_subset, split};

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
    let data = bundled_subset();
    for hop in [100, 9] {
        let s = split(&data, Channel::SIX_AXES.to_vec(), hop);
        let t = s.training_set();
        let tag = s.tag();
        eprintln!(
            "{tag}: {} training rows, {} query rows",
            s.train_y.len(),
            s.test_y.len()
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
    let t = s.training_set();
    let tag = s.tag();
    for search in [KnnSearch::PrincipalAxes, KnnSearch::Scan, KnnSearch::KdTree] {
        let knn = KnnClassifier::fit(&t, &KnnParams { k: 5, search }, 0).unwrap();
        time_posterior(c, &format!("knn_az_k5_{search:?}/{tag}"), &knn, &s.test_x);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
