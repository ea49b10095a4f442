//! The SVM posterior of one window (`Svm::posterior`: input check, kernel value
//! of every support vector, k(k−1)/2 decision values, Platt sigmoids, exact
//! Wu–Lin–Weng coupling), steady state, for models fitted with the defaults
//! (C = 10, γ = 1/d, grouped internal CV, seed 0) on the LB features of BorealTC
//! (z-scored with the training statistics): the az channel (d = 6) and all six
//! axes (d = 36). Queries cycle through every window of the data set. Also the
//! LIBSVM-iteration coupling on d = 36, and a fit on the bundled subset.
//!
//! Data: `$TERRAIN_BENCH_DATA` if set, else the full set `../shared/data/borealtc`
//! (4618 windows) if present, else `data/borealtc-mini` (503 windows). The
//! scikit-learn counterpart is `benches/python/svm_predict_proba.py`.
//! Targets: ≤ 30 µs per window, ≥ 5× faster than scikit-learn's `predict_proba`.
//!
//! Besides criterion's wall-clock estimates, each model prints two numbers that
//! hold up on a shared, loaded machine: the thread's on-CPU time per posterior
//! over 20 000 calls (`/proc/thread-self/schedstat`, Linux), and the best
//! per-call wall time over batches of 20 calls (the least disturbed batch).
//! `benches/python/svm_predict_proba.py` prints the same two for scikit-learn.
//!
//! Run: `CARGO_TARGET_DIR=/work/targets/svm cargo bench -p terrain-filter --bench svm`.

// Bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use terrain_dsp::{Channel, FeatureConfig, FeatureKind, ZScore};
use terrain_eval::dataset::{extract_windows, open};
use terrain_filter::classifiers::svm::{Coupling, Svm, SvmParams};
use terrain_filter::{Fit, PosteriorClassifier, TrainingSet};

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn data_dir() -> PathBuf {
    if let Ok(p) = std::env::var("TERRAIN_BENCH_DATA") {
        return PathBuf::from(p);
    }
    let full = workspace().join("../shared/data/borealtc");
    if full.join("runs.csv").exists() {
        full
    } else {
        workspace().join("data/borealtc-mini")
    }
}

/// z-scored LB features, labels, runs and the number of classes.
struct Features {
    x: Vec<f64>,
    dim: usize,
    y: Vec<u32>,
    runs: Vec<u32>,
    n_classes: usize,
}

fn features(dir: &PathBuf, channels: &str) -> Features {
    let data = open(std::slice::from_ref(dir)).unwrap();
    let config = FeatureConfig {
        channels: Channel::parse_list(channels).unwrap(),
        features: FeatureKind::Lb,
        ..FeatureConfig::default()
    };
    let w = extract_windows(&data, &config).unwrap();
    let dim = w.dim();
    let mut x = w.features.clone();
    ZScore::fit(&x, dim).unwrap().transform(&mut x).unwrap();
    Features {
        x,
        dim,
        y: w.labels().unwrap(),
        runs: w.run.clone(),
        n_classes: w.class_names.len(),
    }
}

fn fitted(f: &Features) -> Svm {
    let data = TrainingSet::new(&f.x, f.dim, &f.y, &f.runs, f.n_classes).unwrap();
    let start = Instant::now();
    let svm = Svm::fit(&data, &SvmParams::default(), 0).unwrap();
    eprintln!(
        "svm: {} windows × {} features, {} classes: fit in {:.2} s, {} support vectors {:?}",
        f.y.len(),
        f.dim,
        f.n_classes,
        start.elapsed().as_secs_f64(),
        svm.support_indices().len(),
        svm.support_counts()
    );
    svm
}

/// On-CPU time of this thread, ns (Linux; `None` elsewhere).
fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Prints on-CPU µs per posterior and the best wall µs per call over batches of 20.
fn steady_state(name: &str, svm: &Svm, f: &Features) {
    let mut scratch = vec![0.0; svm.scratch_len()];
    let mut out = vec![0.0; svm.n_classes()];
    let n = 20_000;
    let mut rows = f.x.chunks_exact(f.dim).cycle();
    let cpu0 = thread_cpu_ns();
    let mut best = f64::INFINITY;
    for _ in 0..n / 20 {
        let t = Instant::now();
        for _ in 0..20 {
            svm.posterior(black_box(rows.next().unwrap()), &mut scratch, &mut out)
                .unwrap();
            black_box(&out);
        }
        best = best.min(t.elapsed().as_secs_f64() / 20.0);
    }
    let cpu = match (cpu0, thread_cpu_ns()) {
        (Some(a), Some(b)) => format!("{:.2} µs", (b - a) as f64 / n as f64 / 1e3),
        _ => "n/a".into(),
    };
    eprintln!(
        "svm_posterior/{name}: on-CPU {cpu} per window, best batch {:.2} µs per window",
        best * 1e6
    );
}

fn bench_posterior(c: &mut Criterion) {
    let dir = data_dir();
    eprintln!("svm bench data: {}", dir.display());
    let mut group = c.benchmark_group("svm_posterior");
    for (name, channels) in [("lb_az_d6", "az"), ("lb_all_d36", "all")] {
        let f = features(&dir, channels);
        let mut svm = fitted(&f);
        let mut scratch = vec![0.0; svm.scratch_len()];
        let mut out = vec![0.0; svm.n_classes()];
        for (label, coupling) in [
            ("exact", Coupling::Exact),
            ("libsvm_iteration", Coupling::LibsvmIteration),
        ] {
            if coupling == Coupling::LibsvmIteration && f.dim != 36 {
                continue;
            }
            svm.set_coupling(coupling);
            steady_state(&format!("{name}/{label}"), &svm, &f);
            let mut rows = f.x.chunks_exact(f.dim).cycle();
            group.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| {
                    let x = rows.next().unwrap();
                    svm.posterior(black_box(x), &mut scratch, &mut out).unwrap();
                    black_box(&out);
                })
            });
        }
    }
    group.finish();
}

fn bench_fit(c: &mut Criterion) {
    let f = features(&workspace().join("data/borealtc-mini"), "az");
    let data = TrainingSet::new(&f.x, f.dim, &f.y, &f.runs, f.n_classes).unwrap();
    let mut group = c.benchmark_group("svm_fit");
    group.sample_size(10);
    group.bench_function("borealtc_mini_lb_az_d6", |b| {
        b.iter(|| Svm::fit(black_box(&data), &SvmParams::default(), 0).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench_posterior, bench_fit);
criterion_main!(benches);
