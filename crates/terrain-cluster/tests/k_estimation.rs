#![allow(clippy::unwrap_used, clippy::expect_used)]
//! k estimation against its oracles, on well-separated synthetic mixtures, and
//! for determinism.
//!
//! Fixtures: `tests/fixtures/selection_fixtures.json`, written by
//! `scripts/fixtures/selection_fixtures.py` (numpy 2.4.6, scikit-learn 1.9.1,
//! scipy 1.17.1, statsmodels 0.15.0).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use serde_json::Value;
use terrain_cluster::GaussianMixture;
use terrain_cluster::feature_selection::{SpectralData, transforms};
use terrain_cluster::k_estimation::{
    Agreement, Consensus, ConsensusParams, KInput, KMethod, KParams, XMeansBic, anderson_darling,
    anderson_darling_corrected, estimate_k, estimate_k_with, gmm_bic, ks_statistic_mixture,
    lilliefors_critical_value, lilliefors_p_value, spherical_bic,
};
use terrain_dsp::AmplitudeSpectrum;

fn fixtures() -> Value {
    serde_json::from_str(include_str!("fixtures/selection_fixtures.json")).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    Vec::deserialize(v).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// The test vectors of ALGORITHMS.md §9.4 (printed to 6 decimals).
#[test]
fn lilliefors_critical_value_vectors() {
    let table = [
        (0.05, [0.192678, 0.088815, 0.040364, 0.020464]),
        (0.01, [0.223518, 0.103668, 0.047114, 0.023886]),
        (0.001, [0.260092, 0.121155, 0.055061, 0.027915]),
        (0.001 / 18.0, [0.298652, 0.139507, 0.063402, 0.032143]),
    ];
    for (alpha, row) in table {
        for (n, want) in [20, 100, 500, 2000].into_iter().zip(row) {
            let got = lilliefors_critical_value(alpha, n).unwrap();
            assert!(
                (got - want).abs() <= 5e-7,
                "α = {alpha}, n = {n}: {got} vs {want}"
            );
            // The inversion is exact: p(D_cv) = α.
            assert!(rel(lilliefors_p_value(got, n), alpha) < 1e-12);
        }
    }
}

/// D_cv against the numpy transcription, and statsmodels `pval_lf(D_cv, n) = α`.
#[test]
fn lilliefors_matches_statsmodels() {
    let f = fixtures();
    let l = &f["lilliefors"];
    for v in l["critical_values"].as_array().unwrap() {
        let (alpha, n) = (
            v["alpha"].as_f64().unwrap(),
            v["n"].as_u64().unwrap() as usize,
        );
        let d = lilliefors_critical_value(alpha, n).unwrap();
        assert!(
            rel(d, v["d_cv"].as_f64().unwrap()) < 1e-12,
            "α = {alpha}, n = {n}"
        );
        assert!(rel(v["pval_lf"].as_f64().unwrap(), alpha) < 1e-12);
        assert!(rel(lilliefors_p_value(d, n), alpha) < 1e-12);
    }
    // The Lilliefors statistic is the KS statistic against N(x̄, s²), ddof = 1.
    for s in l["statistics"].as_array().unwrap() {
        let x = floats(&s["x"]);
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let sd = (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)).sqrt();
        let d = ks_statistic_mixture(&mut x.clone(), &[1.0], &[mean], &[sd]).unwrap();
        assert!((d - s["d"].as_f64().unwrap()).abs() < 1e-12);
        assert!(
            rel(
                lilliefors_p_value(d, x.len()),
                s["p_approx"].as_f64().unwrap()
            ) < 1e-10
        );
    }
}

/// A² against `scipy.stats.anderson(x, "norm").statistic`, 1e-10.
#[test]
fn anderson_darling_matches_scipy() {
    let f = fixtures();
    for case in f["anderson"].as_array().unwrap() {
        let x = floats(&case["x"]);
        let a2 = anderson_darling(&x).unwrap();
        assert!(
            (a2 - case["a2"].as_f64().unwrap()).abs() < 1e-10,
            "n = {}",
            x.len()
        );
        let c = anderson_darling_corrected(&x).unwrap();
        assert!((c - case["a2_corrected"].as_f64().unwrap()).abs() < 1e-10);
    }
}

/// KS statistic against a mixture CDF, `scipy.stats.kstest`, 1e-12.
#[test]
fn ks_mixture_matches_scipy() {
    let f = fixtures();
    for case in f["ks_mixture"].as_array().unwrap() {
        let mut y = floats(&case["y"]);
        let d = ks_statistic_mixture(
            &mut y,
            &floats(&case["weights"]),
            &floats(&case["means"]),
            &floats(&case["sds"]),
        )
        .unwrap();
        assert!((d - case["d"].as_f64().unwrap()).abs() < 1e-12);
    }
}

/// Thesis BIC = −sklearn `GaussianMixture.bic` for the same fitted model, rel 1e-10.
#[test]
fn bic_matches_sklearn() {
    let f = fixtures();
    let b = &f["bic"];
    let d = b["dim"].as_u64().unwrap() as usize;
    let x = floats(&b["x"]);
    for fit in b["fits"].as_array().unwrap() {
        // sklearn's covariances already hold reg_covar: no ridge here.
        let m = GaussianMixture::from_parameters(
            floats(&fit["weights"]),
            &floats(&fit["means"]),
            &floats(&fit["covariances"]),
            0.0,
        )
        .unwrap();
        let ll = m.log_likelihood(&x, d).unwrap();
        assert!(rel(ll, fit["log_likelihood"].as_f64().unwrap()) < 1e-10);
        let ours = gmm_bic(&m, &x, d).unwrap();
        let theirs = fit["bic"].as_f64().unwrap();
        assert!(
            rel(ours, -theirs) < 1e-10,
            "k = {}: {ours} vs {}",
            fit["k"],
            -theirs
        );
    }
}

/// Both x-means BIC forms against their numpy transcriptions, 1e-12.
#[test]
fn xmeans_bic_matches_numpy() {
    let f = fixtures();
    for case in f["xmeans_bic"].as_array().unwrap() {
        let sizes: Vec<usize> = case["sizes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let (sse, d) = (
            case["sse"].as_f64().unwrap(),
            case["dim"].as_u64().unwrap() as usize,
        );
        let c = spherical_bic(&sizes, sse, d, XMeansBic::Corrected);
        assert!((c - case["corrected"].as_f64().unwrap()).abs() < 1e-12 * c.abs().max(1.0));
        let l = spherical_bic(&sizes, sse, d, XMeansBic::Pm2000Literal);
        assert!((l - case["pm2000_literal"].as_f64().unwrap()).abs() < 1e-12 * l.abs().max(1.0));
    }
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// k well-separated spherical Gaussian terrains in 6-D, driven in runs of
/// `run` windows for `rounds` rounds: (x, n). Every coordinate of the centres
/// has the same spread (sd 10 over the k centres), so that the per-path z-score
/// scales all dimensions alike and the blobs stay spherical: x-means's
/// spherical BIC splits blobs that the z-score has made elongated. Centres are
/// at least 12 noise sd apart.
fn mixture(k: usize, run: usize, rounds: usize, seed: u64) -> (Vec<f64>, usize) {
    let d = 6;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres = loop {
        let mut c: Vec<Vec<f64>> = (0..k)
            .map(|_| (0..d).map(|_| normal(&mut rng)).collect())
            .collect();
        for a in 0..d {
            let mean = c.iter().map(|r| r[a]).sum::<f64>() / k as f64;
            let sd =
                (c.iter().map(|r| (r[a] - mean) * (r[a] - mean)).sum::<f64>() / k as f64).sqrt();
            c.iter_mut().for_each(|r| r[a] = 10.0 * (r[a] - mean) / sd);
        }
        let far = (0..k).all(|i| {
            (0..i).all(|j| {
                c[i].iter()
                    .zip(&c[j])
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    >= 144.0
            })
        });
        if far {
            break c;
        }
    };
    let n = k * run * rounds;
    let x = (0..n)
        .flat_map(|i| {
            let c = &centres[(i / run) % k];
            c.iter().map(|m| m + normal(&mut rng)).collect::<Vec<f64>>()
        })
        .collect();
    (x, n)
}

#[test]
fn every_model_method_finds_the_true_k() {
    for k in 2..=6 {
        let (x, n) = mixture(k, 30, 4, 100 + k as u64);
        for method in [
            KMethod::Bic,
            KMethod::XMeans,
            KMethod::GMeans,
            KMethod::PgMeans,
        ] {
            let est = estimate_k(&x, 6, &[n], 8, method, 7).unwrap();
            assert_eq!(
                est.k, k,
                "{method:?}, true k = {k}: scores {:?}",
                est.scores
            );
            assert!(!est.capped);
            match method {
                KMethod::Bic => assert_eq!(est.scores.len(), 8),
                KMethod::XMeans | KMethod::GMeans => {
                    assert_eq!(est.labels.as_ref().unwrap().len(), n);
                    assert_eq!(est.scores.last().unwrap().0, k);
                }
                _ => assert_eq!(est.scores.last().unwrap().0, k),
            }
        }
    }
}

/// Windows of 32 samples (16 DAS bins) of k synthetic terrains in runs of 20:
/// terrain j has a tone at bin f_j, a bin-1 tone of amplitude 1.5·j and noise.
/// Returns (DAS, windows, n).
fn spectral_terrains(k: usize, rounds: usize, seed: u64) -> (Vec<f64>, Vec<f64>, usize) {
    const M: usize = 32;
    let tones = [2.0, 3.0, 5.0, 6.0, 9.0, 12.0];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut das_of = AmplitudeSpectrum::new(M).unwrap();
    let n = k * 20 * rounds;
    let (mut das, mut windows) = (Vec::new(), Vec::new());
    let mut spectrum = vec![0.0; M / 2];
    for i in 0..n {
        let j = (i / 20) % k;
        let (p1, p2): (f64, f64) = (rng.random(), rng.random());
        let w: Vec<f64> = (0..M)
            .map(|t| {
                let t = t as f64 / M as f64 * std::f64::consts::TAU;
                3.0 * (tones[j] * t + p1 * 6.3).cos()
                    + 1.5 * j as f64 * (t + p2 * 6.3).cos()
                    + 0.5 * normal(&mut rng)
            })
            .collect();
        das_of.compute(&w, &mut spectrum).unwrap();
        das.extend_from_slice(&spectrum);
        windows.extend_from_slice(&w);
    }
    (das, windows, n)
}

fn small_consensus() -> ConsensusParams {
    let mut p = ConsensusParams::default();
    // 16 DAS bins: 4 outputs per representation (LB of 16 bins has 4 bins).
    p.transform.m = 4;
    p.transform.span = 8;
    p
}

#[test]
fn consensus_finds_the_true_k() {
    for k in 2..=6 {
        let (das, windows, n) = spectral_terrains(k, 3, 200 + k as u64);
        let seq = [n];
        let data = SpectralData::new(&das, 16, &seq).with_windows(&windows);
        let c = Consensus::estimate(&data, k + 1, &small_consensus()).unwrap();
        for agreement in [Agreement::Ari, Agreement::Ami] {
            let scores = c.scores(agreement);
            let best =
                scores.iter().fold(
                    (0, f64::NEG_INFINITY),
                    |b, &(kk, s)| if s > b.1 { (kk, s) } else { b },
                );
            assert_eq!(best.0, k, "{agreement:?}, true k = {k}: {scores:?}");
        }
        assert!(
            c.steps.iter().all(|s| s.labellings.len() >= 7),
            "{:?}",
            c.steps.iter().map(|s| &s.failures).collect::<Vec<_>>()
        );
    }
}

#[test]
fn consensus_through_the_entry_point() {
    let k = 3;
    let (das, windows, n) = spectral_terrains(k, 3, 303);
    let seq = [n];
    let spectra = SpectralData::new(&das, 16, &seq).with_windows(&windows);
    let lb = transforms::log_binning(&spectra).unwrap();
    let input = KInput {
        x: &lb.x,
        d: lb.d,
        sequences: &seq,
        spectra: Some(spectra),
    };
    for method in [KMethod::ConsensusAri, KMethod::ConsensusAmi] {
        let mut p = KParams::new(method, 4, 3);
        p.consensus = small_consensus();
        let est = estimate_k_with(&input, &p).unwrap();
        assert_eq!(est.k, k, "{method:?}: {:?}", est.scores);
        assert_eq!(
            est.scores.iter().map(|s| s.0).collect::<Vec<_>>(),
            vec![2, 3, 4]
        );
        // The same run, bit for bit.
        assert_eq!(est, estimate_k_with(&input, &p).unwrap());
    }
}

#[test]
fn estimates_are_deterministic_for_a_seed() {
    let (x, n) = mixture(4, 25, 3, 9);
    let seq = [n / 2, n - n / 2];
    for method in [
        KMethod::Bic,
        KMethod::XMeans,
        KMethod::GMeans,
        KMethod::PgMeans,
    ] {
        let a = estimate_k(&x, 6, &seq, 7, method, 42).unwrap();
        let b = estimate_k(&x, 6, &seq, 7, method, 42).unwrap();
        assert_eq!(a, b, "{method:?}");
    }
}

#[test]
fn literal_pm2000_bic_over_splits() {
    // The literal form lacks the dimension factor (E40) and keeps splitting
    // Gaussian blobs that the corrected form leaves alone.
    let (x, n) = mixture(3, 30, 4, 11);
    let corrected = estimate_k(&x, 6, &[n], 20, KMethod::XMeans, 0).unwrap();
    assert_eq!(corrected.k, 3);
    let mut p = KParams::new(KMethod::XMeans, 20, 0);
    p.xmeans.bic = XMeansBic::Pm2000Literal;
    let input = KInput {
        x: &x,
        d: 6,
        sequences: &[n],
        spectra: None,
    };
    let literal = estimate_k_with(&input, &p).unwrap();
    assert!(literal.k >= corrected.k, "{} vs {}", literal.k, corrected.k);
}
