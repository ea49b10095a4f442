//! The k-NN, PNN, GMM and MLP classifiers through the public API, against
//! closed forms computed naively here and against the numpy/scipy/sklearn
//! fixtures of `scripts/fixtures/posterior_fixtures.py` (ALGORITHMS.md §12).

// Test code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use serde_json::Value;
use terrain_dsp::{Channel, FeatureConfig, FeatureKind, ZScore};
use terrain_filter::classifiers::gmm::{GmmClassifier, GmmParams};
use terrain_filter::classifiers::knn::{KnnClassifier, KnnParams, KnnSearch};
use terrain_filter::classifiers::mlp::{MlpClassifier, MlpParams};
use terrain_filter::classifiers::pnn::{PnnClassifier, PnnParams};
use terrain_filter::{CheckError, ClassifierError, Fit, PosteriorClassifier, TrainingSet};

// ---------------------------------------------------------------- helpers

fn fixture() -> Value {
    serde_json::from_str(include_str!("fixtures/posteriors.json")).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    Vec::deserialize(v).unwrap()
}

fn labels(v: &Value) -> Vec<u32> {
    Vec::deserialize(v).unwrap()
}

fn usize_of(v: &Value) -> usize {
    usize::deserialize(v).unwrap()
}

/// The training rows of a fixture section: `dim`, `n_classes`, and the rows
/// and labels under `x_key` and `y_key`, all in one group.
struct FixtureTraining {
    d: usize,
    k: usize,
    x: Vec<f64>,
    y: Vec<u32>,
    g: Vec<u32>,
}

impl FixtureTraining {
    fn new(f: &Value, x_key: &str, y_key: &str) -> Self {
        let y = labels(&f[y_key]);
        FixtureTraining {
            d: usize_of(&f["dim"]),
            k: usize_of(&f["n_classes"]),
            x: floats(&f[x_key]),
            g: vec![0; y.len()],
            y,
        }
    }

    fn set(&self) -> TrainingSet<'_> {
        TrainingSet::new(&self.x, self.d, &self.y, &self.g, self.k).unwrap()
    }
}

/// Gaussian blobs: `n` rows in `d` dimensions, `k` classes round-robin, centres
/// `spread` apart on average.
fn blobs(n: usize, d: usize, k: usize, spread: f64, seed: u64) -> (Vec<f64>, Vec<u32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres: Vec<f64> = (0..k * d)
        .map(|_| (rng.random::<f64>() * 2.0 - 1.0) * spread)
        .collect();
    let mut x = Vec::with_capacity(n * d);
    let mut y = Vec::with_capacity(n);
    for i in 0..n {
        let c = i % k;
        for j in 0..d {
            x.push(centres[c * d + j] + normal(&mut rng));
        }
        y.push(c as u32);
    }
    (x, y)
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn posteriors(m: &dyn PosteriorClassifier, queries: &[f64]) -> Vec<f64> {
    let (d, k) = (m.dim(), m.n_classes());
    let mut s = vec![0.0; m.scratch_len()];
    let mut out = vec![0.0; queries.len() / d * k];
    for (q, o) in queries.chunks(d).zip(out.chunks_mut(k)) {
        m.posterior(q, &mut s, o).unwrap();
    }
    out
}

fn assert_normalised(p: &[f64], k: usize) {
    for row in p.chunks(k) {
        assert!(row.iter().all(|v| v.is_finite() && *v >= 0.0), "{row:?}");
        // k additions of values ≤ 1: k ulps of 1.
        let s: f64 = row.iter().sum();
        assert!((s - 1.0).abs() <= k as f64 * f64::EPSILON, "sum {s}");
    }
}

fn assert_close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol, "{what}[{i}]: {g} vs {w}");
    }
}

/// Solves `a·x = b` (row-major n×n) by Gauss–Jordan with partial pivoting and
/// returns (x, ln|det a|): the naive oracle for the Gaussian density.
fn solve(a: &[f64], b: &[f64]) -> (Vec<f64>, f64) {
    let n = b.len();
    let mut m: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut r = a[i * n..(i + 1) * n].to_vec();
            r.push(b[i]);
            r
        })
        .collect();
    let mut log_det = 0.0;
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
            .unwrap();
        m.swap(c, p);
        let piv = m[c][c];
        log_det += piv.abs().ln();
        for v in m[c].iter_mut() {
            *v /= piv;
        }
        for r in 0..n {
            if r != c {
                let f = m[r][c];
                let pivot_row = m[c].clone();
                for (v, pv) in m[r].iter_mut().zip(pivot_row) {
                    *v -= f * pv;
                }
            }
        }
    }
    (m.iter().map(|r| r[n]).collect(), log_det)
}

// ---------------------------------------------------------------- GMM

/// §2.5 from scratch: ML means and covariances, ridge, explicit normal density
/// via a linear solve and a determinant, Bayes' rule with frequency priors.
fn gmm_naive(x: &[f64], d: usize, y: &[u32], k: usize, ridge: f64, q: &[f64]) -> Vec<f64> {
    let n = y.len();
    let mut out = Vec::new();
    let mut params = Vec::new();
    for c in 0..k {
        let rows: Vec<&[f64]> = x
            .chunks(d)
            .zip(y)
            .filter(|(_, l)| **l as usize == c)
            .map(|(r, _)| r)
            .collect();
        let nc = rows.len() as f64;
        let mu: Vec<f64> = (0..d)
            .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / nc)
            .collect();
        let mut cov = vec![0.0; d * d];
        for a in 0..d {
            for b in 0..d {
                cov[a * d + b] = rows
                    .iter()
                    .map(|r| (r[a] - mu[a]) * (r[b] - mu[b]))
                    .sum::<f64>()
                    / nc;
            }
            cov[a * d + a] += ridge;
        }
        params.push((nc / n as f64, mu, cov));
    }
    for qi in q.chunks(d) {
        // Log domain only to keep the oracle finite; the formula is the printed one.
        let logs: Vec<f64> = params
            .iter()
            .map(|(prior, mu, cov)| {
                let diff: Vec<f64> = qi.iter().zip(mu).map(|(a, b)| a - b).collect();
                let (sol, log_det) = solve(cov, &diff);
                let maha: f64 = diff.iter().zip(&sol).map(|(a, b)| a * b).sum();
                prior.ln()
                    - 0.5 * d as f64 * (2.0 * std::f64::consts::PI).ln()
                    - 0.5 * log_det
                    - 0.5 * maha
            })
            .collect();
        let m = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let z: f64 = logs.iter().map(|l| (l - m).exp()).sum();
        out.extend(logs.iter().map(|l| (l - m).exp() / z));
    }
    out
}

#[test]
fn gmm_matches_the_naive_closed_form() {
    for (seed, d, k) in [(1, 2, 2), (2, 3, 3), (3, 5, 4)] {
        let (x, y) = blobs(120, d, k, 2.0, seed);
        let g = vec![0; y.len()];
        let t = TrainingSet::new(&x, d, &y, &g, k).unwrap();
        let m = GmmClassifier::fit(&t, &GmmParams::default(), 0).unwrap();
        let (q, _) = blobs(40, d, k, 2.5, seed + 100);
        let got = posteriors(&m, &q);
        assert_normalised(&got, k);
        assert_close(&got, &gmm_naive(&x, d, &y, k, 1e-6, &q), 1e-10, "gmm");
    }
}

#[test]
fn gmm_matches_the_scipy_fixture() {
    let fx = fixture();
    let f = &fx["gmm"];
    let data = FixtureTraining::new(f, "x", "y");
    let t = data.set();
    // The fixture is scipy's plain Gaussians: no variance floor.
    let params = GmmParams {
        ridge: f["ridge"].as_f64().unwrap(),
        var_floor: 0.0,
    };
    let m = GmmClassifier::fit(&t, &params, 0).unwrap();
    let got = posteriors(&m, &floats(&f["queries"]));
    assert_close(&got, &floats(&f["posterior"]), 1e-10, "gmm fixture");
}

// ---------------------------------------------------------------- k-NN

fn knn_naive(x: &[f64], d: usize, y: &[u32], k_classes: usize, k: usize, q: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for qi in q.chunks(d) {
        let mut dist: Vec<(f64, usize)> = x
            .chunks(d)
            .enumerate()
            .map(|(i, r)| {
                let mut s = 0.0;
                for (a, b) in r.iter().zip(qi) {
                    s += (a - b) * (a - b);
                }
                (s, i)
            })
            .collect();
        dist.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut counts = vec![0.0; k_classes];
        for &(_, i) in &dist[..k] {
            counts[y[i] as usize] += 1.0;
        }
        out.extend(counts.iter().map(|c| c / k as f64));
    }
    out
}

#[test]
fn knn_is_exact_with_ties_by_training_index() {
    // Continuous data, and integer-valued data where most distances tie.
    for (seed, integer) in [(5, false), (6, true)] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (n, d, kc) = (600, 4, 3);
        let draw = |rng: &mut ChaCha8Rng| {
            if integer {
                rng.random_range(0..3) as f64
            } else {
                rng.random::<f64>()
            }
        };
        let x: Vec<f64> = (0..n * d).map(|_| draw(&mut rng)).collect();
        let y: Vec<u32> = (0..n).map(|_| rng.random_range(0..kc as u32)).collect();
        let q: Vec<f64> = (0..80 * d).map(|_| draw(&mut rng)).collect();
        let g = vec![0; n];
        let t = TrainingSet::new(&x, d, &y, &g, kc).unwrap();
        for k in [1, 2, 5, 13, 32] {
            for search in [KnnSearch::PrincipalAxes, KnnSearch::Scan, KnnSearch::KdTree] {
                let m = KnnClassifier::fit(&t, &KnnParams { k, search }, 0).unwrap();
                let got = posteriors(&m, &q);
                let want = knn_naive(&x, d, &y, kc, k, &q);
                assert_eq!(got, want, "k = {k}, integer {integer}, {search:?}");
                assert_normalised(&got, kc);
            }
        }
    }
}

#[test]
fn knn_matches_sklearn_predict_proba() {
    let fx = fixture();
    let f = &fx["knn"];
    let data = FixtureTraining::new(f, "x", "y");
    let t = data.set();
    let q = floats(&f["queries"]);
    for case in f["cases"].as_array().unwrap() {
        let k = usize_of(&case["k"]);
        let m = KnnClassifier::fit(
            &t,
            &KnnParams {
                k,
                ..KnnParams::default()
            },
            0,
        )
        .unwrap();
        assert_eq!(posteriors(&m, &q), floats(&case["proba"]), "k = {k}");
    }
}

// ---------------------------------------------------------------- PNN

/// §2.4 as printed, with plain `exp` (no log-sum-exp).
fn pnn_naive(x: &[f64], d: usize, y: &[u32], kc: usize, sigma: f64, q: &[f64]) -> Vec<f64> {
    let unit = |v: &[f64]| {
        let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        v.iter().map(|a| a / n).collect::<Vec<f64>>()
    };
    let w: Vec<Vec<f64>> = x.chunks(d).map(unit).collect();
    let mut out = Vec::new();
    for qi in q.chunks(d) {
        let qh = unit(qi);
        let mut s = vec![0.0; kc];
        let mut n = vec![0.0; kc];
        for (wl, &c) in w.iter().zip(y) {
            let net: f64 = wl.iter().zip(&qh).map(|(a, b)| a * b).sum();
            s[c as usize] += ((net - 1.0) / (sigma * sigma)).exp();
            n[c as usize] += 1.0;
        }
        let r: Vec<f64> = s.iter().zip(&n).map(|(a, b)| a / b).collect();
        let z: f64 = r.iter().sum();
        out.extend(r.iter().map(|v| v / z));
    }
    out
}

#[test]
fn pnn_matches_the_naive_closed_form() {
    let (d, kc) = (5, 3);
    let (x, y) = blobs(150, d, kc, 1.0, 8);
    let (q, _) = blobs(40, d, kc, 1.0, 9);
    let g = vec![0; y.len()];
    let t = TrainingSet::new(&x, d, &y, &g, kc).unwrap();
    for sigma in [0.2, 0.5, 1.0, 10.0, 100.0] {
        let m = PnnClassifier::fit(&t, &PnnParams { sigma }, 0).unwrap();
        let got = posteriors(&m, &q);
        assert_normalised(&got, kc);
        // The plain-exp oracle is exact enough here: (net − 1)/σ² ≥ −2/0.04 = −50.
        assert_close(&got, &pnn_naive(&x, d, &y, kc, sigma, &q), 1e-10, "pnn");
    }
}

#[test]
fn pnn_survives_underflow_at_sigma_1e_3() {
    let (d, kc) = (5, 3);
    let (x, y) = blobs(150, d, kc, 1.0, 8);
    let (q, _) = blobs(40, d, kc, 1.0, 9);
    let g = vec![0; y.len()];
    let t = TrainingSet::new(&x, d, &y, &g, kc).unwrap();
    let naive = pnn_naive(&x, d, &y, kc, 1e-3, &q);
    assert!(
        naive.iter().any(|v| v.is_nan()),
        "the printed form must underflow to 0/0 somewhere, or this test tests nothing"
    );
    let m = PnnClassifier::fit(&t, &PnnParams { sigma: 1e-3 }, 0).unwrap();
    let got = posteriors(&m, &q);
    assert_normalised(&got, kc);
    // At σ = 1e-3 the nearest row (on the unit sphere) decides.
    let unit = |v: &[f64]| {
        let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        v.iter().map(|a| a / n).collect::<Vec<f64>>()
    };
    for (qi, p) in q.chunks(d).zip(got.chunks(kc)) {
        let qh = unit(qi);
        let nearest = x
            .chunks(d)
            .zip(&y)
            .map(|(r, &c)| {
                let w = unit(r);
                let d2: f64 = w.iter().zip(&qh).map(|(a, b)| (a - b) * (a - b)).sum();
                (d2, c)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        assert!(p[nearest.1 as usize] > 0.5, "{p:?}");
    }
}

#[test]
fn pnn_matches_the_numpy_fixture() {
    let fx = fixture();
    let f = &fx["pnn"];
    let data = FixtureTraining::new(f, "x", "y");
    let (t, kc) = (data.set(), data.k);
    let q = floats(&f["queries"]);
    for case in f["cases"].as_array().unwrap() {
        let sigma = case["sigma"].as_f64().unwrap();
        let m = PnnClassifier::fit(&t, &PnnParams { sigma }, 0).unwrap();
        let got = posteriors(&m, &q);
        assert_normalised(&got, kc);
        assert_close(
            &got,
            &floats(&case["posterior"]),
            1e-10,
            &format!("σ = {sigma}"),
        );
    }
}

// ---------------------------------------------------------------- MLP

#[test]
fn mlp_gradient_matches_finite_differences() {
    let (x, y) = blobs(40, 3, 3, 1.5, 12);
    for n_hidden in [1, 4] {
        let params = MlpParams {
            n_hidden,
            ..MlpParams::default()
        };
        let m = MlpClassifier::initial(3, 3, &params, 5).unwrap();
        let (_, g) = m.loss_and_gradient(&x, &y).unwrap();
        let h = 1e-5;
        for (i, gi) in g.iter().enumerate() {
            let mut p = m.clone();
            p.weights[i] += h;
            let lp = p.loss_and_gradient(&x, &y).unwrap().0;
            p.weights[i] -= 2.0 * h;
            let lm = p.loss_and_gradient(&x, &y).unwrap().0;
            let fd = (lp - lm) / (2.0 * h);
            // Central differences: truncation O(h²·f''') ≈ 1e-10, rounding
            // O(ε·|f|/h) ≈ 1e-11.
            assert!(
                (fd - gi).abs() <= 1e-8 * (1.0 + gi.abs()),
                "n_hidden {n_hidden}, w[{i}]: {fd} vs {gi}"
            );
        }
    }
}

#[test]
fn mlp_separates_a_separable_problem_and_is_deterministic() {
    let (d, kc) = (4, 3);
    // One draw, so that training and test rows share the class centres.
    let (xall, yall) = blobs(600, d, kc, 6.0, 21);
    let (x_train, y_train) = (&xall[..300 * d], &yall[..300]);
    let (x_test, y_test) = (&xall[300 * d..], &yall[300..]);
    let g = vec![0; 300];
    let t = TrainingSet::new(x_train, d, y_train, &g, kc).unwrap();
    let params = MlpParams::default();
    let m = MlpClassifier::fit(&t, &params, 3).unwrap();
    m.validate().unwrap();
    assert_eq!(m.training.validation_rows.len(), 30);
    let p = posteriors(&m, x_test);
    assert_normalised(&p, kc);
    let correct = p
        .chunks(kc)
        .zip(y_test)
        .filter(|(r, l)| terrain_dsp::log_space::argmax(r) == **l as usize)
        .count();
    assert!(correct >= 297, "{correct}/300 on well-separated blobs");

    let again = MlpClassifier::fit(&t, &params, 3).unwrap();
    assert_eq!(again, m, "same seed, same model bit for bit");
    let other = MlpClassifier::fit(&t, &params, 4).unwrap();
    assert_ne!(other.weights, m.weights, "the seed matters");
    // Parallel batch = row by row.
    assert_eq!(m.predict_batch(x_test).unwrap(), p);
}

#[test]
fn mlp_reaches_sklearn_accuracy_on_the_fixture_problem() {
    let fx = fixture();
    let f = &fx["mlp"];
    let data = FixtureTraining::new(f, "x_train", "y_train");
    let (t, kc) = (data.set(), data.k);
    let (xt, yt) = (floats(&f["x_test"]), labels(&f["y_test"]));
    let mut accs = Vec::new();
    for seed in 0..5 {
        let m = MlpClassifier::fit(&t, &MlpParams::default(), seed).unwrap();
        let p = m.predict_batch(&xt).unwrap();
        let correct = p
            .chunks(kc)
            .zip(&yt)
            .filter(|(r, l)| terrain_dsp::log_space::argmax(r) == **l as usize)
            .count();
        accs.push(correct as f64 / yt.len() as f64);
    }
    let mean = accs.iter().sum::<f64>() / accs.len() as f64;
    let sk = f["sklearn_mean_accuracy"].as_f64().unwrap();
    let bayes = f["bayes_accuracy"].as_f64().unwrap();
    // ±3 pp parity (ALGORITHMS.md §12), one-sided: sklearn's L-BFGS runs 300
    // iterations without regularisation (alpha = 0) and overfits these
    // overlapping blobs, while early stopping (A14) may do better. Nothing can
    // beat the Bayes rule by more than sampling noise (600 test rows: ~1.2 pp sd).
    assert!(
        mean >= sk - 0.03,
        "Rust {mean:.4} vs sklearn {sk:.4} ({accs:?})"
    );
    assert!(mean <= bayes + 0.03, "Rust {mean:.4} vs Bayes {bayes:.4}");
}

// ---------------------------------------------------------------- all four

fn fit_all(t: &TrainingSet<'_>) -> Vec<Box<dyn PosteriorClassifier>> {
    vec![
        Box::new(KnnClassifier::fit(t, &KnnParams::default(), 0).unwrap()),
        Box::new(PnnClassifier::fit(t, &PnnParams::default(), 0).unwrap()),
        Box::new(GmmClassifier::fit(t, &GmmParams::default(), 0).unwrap()),
        Box::new(MlpClassifier::fit(t, &MlpParams::default(), 0).unwrap()),
    ]
}

#[test]
fn invalid_params_are_rejected_by_fit() {
    let (x, y) = blobs(60, 2, 2, 2.0, 30);
    let g = vec![0; 60];
    let t = TrainingSet::new(&x, 2, &y, &g, 2).unwrap();
    let field = |e: ClassifierError| match e {
        ClassifierError::Check(CheckError::InvalidParam { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    let knn = KnnParams {
        k: 0,
        ..KnnParams::default()
    };
    assert_eq!(field(KnnClassifier::fit(&t, &knn, 0).unwrap_err()), "k");
    let knn = KnnParams {
        k: 61,
        ..KnnParams::default()
    };
    assert_eq!(field(KnnClassifier::fit(&t, &knn, 0).unwrap_err()), "k");
    let pnn = PnnParams { sigma: -1.0 };
    assert_eq!(field(PnnClassifier::fit(&t, &pnn, 0).unwrap_err()), "sigma");
    let gmm = GmmParams {
        ridge: f64::NAN,
        ..GmmParams::default()
    };
    assert_eq!(field(GmmClassifier::fit(&t, &gmm, 0).unwrap_err()), "ridge");
    let mlp = MlpParams {
        n_hidden: 0,
        ..MlpParams::default()
    };
    assert_eq!(
        field(MlpClassifier::fit(&t, &mlp, 0).unwrap_err()),
        "n_hidden"
    );
}

#[test]
fn non_finite_and_misshapen_input_is_rejected() {
    let (x, y) = blobs(60, 3, 3, 2.0, 31);
    let g = vec![0; 60];
    let t = TrainingSet::new(&x, 3, &y, &g, 3).unwrap();
    for m in fit_all(&t) {
        let mut s = vec![0.0; m.scratch_len()];
        let mut p = [0.0; 3];
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(
                m.posterior(&[0.0, bad, 0.0], &mut s, &mut p),
                Err(ClassifierError::Check(CheckError::NonFinite {
                    index: 1,
                    ..
                }))
            ));
        }
        assert!(matches!(
            m.posterior(&[0.0, 0.0], &mut s, &mut p),
            Err(ClassifierError::Check(CheckError::Length { .. }))
        ));
        assert!(matches!(
            m.posterior(&[0.0; 3], &mut s, &mut [0.0; 2]),
            Err(ClassifierError::Check(CheckError::Length { .. }))
        ));
        if m.scratch_len() > 0 {
            let mut short = vec![0.0; m.scratch_len() - 1];
            assert!(m.posterior(&[0.0; 3], &mut short, &mut p).is_err());
        }
        assert!(m.predict_batch(&[0.0; 4]).is_err());
        assert!(m.predict_batch(&[0.0, f64::NAN, 0.0]).is_err());
    }
}

#[test]
fn bundled_borealtc_lb_features_give_normalised_posteriors() {
    let mini = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini");
    let data = terrain_eval::dataset::open(&[mini]).unwrap();
    let config = FeatureConfig {
        channels: Channel::SIX_AXES.to_vec(),
        features: FeatureKind::Lb,
        ..FeatureConfig::default()
    };
    let set = terrain_eval::dataset::extract_windows(&data, &config).unwrap();
    let d = set.dim();
    let mut x = set.features.clone();
    let z = ZScore::fit(&x, d).unwrap();
    z.transform(&mut x).unwrap();
    let y = set.labels().unwrap();
    let k = set.class_names.len();
    let t = TrainingSet::new(&x, d, &y, &set.run, k).unwrap();
    for m in fit_all(&t) {
        let p = m.predict_batch(&x).unwrap();
        assert_normalised(&p, k);
        // Resubstitution accuracy: far above chance (1/k) for every method.
        let correct = p
            .chunks(k)
            .zip(&y)
            .filter(|(r, l)| terrain_dsp::log_space::argmax(r) == **l as usize)
            .count();
        assert!(correct * 2 > y.len(), "{correct}/{}", y.len());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn posteriors_sum_to_one(seed in 0u64..1000, d in 1usize..5, scale in 0.01f64..100.0) {
        let (x, y) = blobs(40, d, 3, 1.0, seed);
        let g = vec![0; 40];
        let t = TrainingSet::new(&x, d, &y, &g, 3).unwrap();
        let ms: Vec<Box<dyn PosteriorClassifier>> = vec![
            Box::new(KnnClassifier::fit(&t, &KnnParams { k: 7, ..KnnParams::default() }, 0).unwrap()),
            Box::new(KnnClassifier::fit(&t, &KnnParams { k: 7, search: KnnSearch::Scan }, 0).unwrap()),
            Box::new(KnnClassifier::fit(&t, &KnnParams { k: 7, search: KnnSearch::KdTree }, 0).unwrap()),
            Box::new(PnnClassifier::fit(&t, &PnnParams { sigma: 1e-3 }, 0).unwrap()),
            Box::new(PnnClassifier::fit(&t, &PnnParams { sigma: 1.0 }, 0).unwrap()),
            Box::new(GmmClassifier::fit(&t, &GmmParams::default(), 0).unwrap()),
            Box::new(MlpClassifier::fit(&t, &MlpParams { max_iter: 20, ..MlpParams::default() }, seed).unwrap()),
        ];
        let (q, _) = blobs(10, d, 3, 1.0, seed + 1);
        let q: Vec<f64> = q.iter().map(|v| v * scale).collect();
        for m in &ms {
            let p = m.predict_batch(&q).unwrap();
            for row in p.chunks(3) {
                prop_assert!(row.iter().all(|v| v.is_finite() && *v >= 0.0));
                prop_assert!((row.iter().sum::<f64>() - 1.0).abs() <= 3.0 * f64::EPSILON);
            }
        }
    }
}
