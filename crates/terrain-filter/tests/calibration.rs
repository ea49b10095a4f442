//! Temperature scaling against its closed form on synthetic posteriors.
//!
//! Logits `z` are drawn per window and the true class is drawn from
//! `softmax(z)`, so `softmax(z)` is calibrated by construction. The
//! classifier reports `p = softmax(T0·z)`: over-confident for T0 > 1,
//! under-confident for T0 < 1. Scaling `ln p` by `1/T` gives
//! `softmax(T0·z/T)`, calibrated exactly at `T = T0`, so the fit must
//! recover T0.
//!
//! Tolerance: the fit is the maximum-likelihood estimate of `β = 1/T` in the
//! model `y ~ softmax(β·l)`, `l = ln p`. Its asymptotic standard deviation is
//! `1/√(n·I)` with the Fisher information per window
//! `I = E[Var_{softmax(β·l)}(l)]` at the true β, computed here from the
//! sample; by the delta method `sd(T̂) = T0²·sd(β̂)`. The test allows 4 sd
//! (a false failure about once in 16 000 seeds) plus the search tolerance.

#![allow(clippy::unwrap_used)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrain_eval::metrics::ReliabilityDiagram;
use terrain_filter::calibration::{TemperatureFitParams, TemperatureScaling};

struct Synthetic {
    posteriors: Vec<f64>,
    labels: Vec<u32>,
    /// Fisher information per window of β at the truth.
    fisher: f64,
}

fn softmax(v: &[f64]) -> Vec<f64> {
    let m = v.iter().copied().fold(f64::MIN, f64::max);
    let e: Vec<f64> = v.iter().map(|x| (x - m).exp()).collect();
    let s: f64 = e.iter().sum();
    e.iter().map(|x| x / s).collect()
}

fn synthetic(t0: f64, n: usize, k: usize, seed: u64) -> Synthetic {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut normal = || {
        // Box–Muller.
        let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
        let u2: f64 = rng.random();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let mut posteriors = Vec::with_capacity(n * k);
    let mut labels = Vec::with_capacity(n);
    let mut fisher = 0.0;
    let mut zs = vec![];
    for _ in 0..n {
        let z: Vec<f64> = (0..k).map(|_| 1.5 * normal()).collect();
        zs.push(z);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xABCD);
    for z in &zs {
        let truth = softmax(z);
        let u: f64 = rng.random();
        let mut acc = 0.0;
        let mut y = k - 1;
        for (i, q) in truth.iter().enumerate() {
            acc += q;
            if u < acc {
                y = i;
                break;
            }
        }
        labels.push(y as u32);
        let scaled: Vec<f64> = z.iter().map(|v| t0 * v).collect();
        posteriors.extend(softmax(&scaled));
        // l = ln p = T0·z − c; Var_q(l) = T0²·Var_q(z) with q = softmax(z).
        let mean: f64 = truth.iter().zip(z).map(|(q, v)| q * v).sum();
        let var: f64 = truth
            .iter()
            .zip(z)
            .map(|(q, v)| q * (v - mean).powi(2))
            .sum();
        fisher += t0 * t0 * var;
    }
    Synthetic {
        posteriors,
        labels,
        fisher: fisher / n as f64,
    }
}

#[test]
fn the_fit_recovers_the_temperature_of_over_and_under_confident_posteriors() {
    let (n, k) = (20_000, 4);
    let params = TemperatureFitParams::default();
    for (t0, seed) in [(2.5, 1), (1.0, 2), (0.5, 3), (6.0, 4)] {
        let s = synthetic(t0, n, k, seed);
        let fit = TemperatureScaling::fit(&s.posteriors, k, &s.labels, &params).unwrap();
        let sd_beta = 1.0 / (n as f64 * s.fisher).sqrt();
        let tolerance = 4.0 * t0 * t0 * sd_beta + t0 * params.log_temperature_tolerance;
        let t = fit.scaling.temperature;
        assert!(
            (t - t0).abs() < tolerance,
            "T0 = {t0}: fitted {t}, tolerance {tolerance}"
        );
        assert!(!fit.at_bound);
        assert!(fit.nll_after <= fit.nll_before + 1e-12);
        // The ECE falls to the level of a calibrated classifier on the same
        // windows (the true softmax(z)), where it was not there before.
        let ece = |p: &[f64]| ReliabilityDiagram::new(p, k, &s.labels, 15).unwrap().ece();
        let after = ece(&fit.scaling.apply_rows(&s.posteriors, k).unwrap());
        let before = ece(&s.posteriors);
        let scaled_back: Vec<f64> = s
            .posteriors
            .chunks_exact(k)
            .flat_map(|p| softmax(&p.iter().map(|v| v.ln() / t0).collect::<Vec<_>>()))
            .collect();
        let truth_ece = ece(&scaled_back);
        assert!(
            after < truth_ece + 0.01,
            "T0 = {t0}: ECE after {after}, calibrated {truth_ece}"
        );
        if t0 != 1.0 {
            assert!(before > after + 0.02, "T0 = {t0}: {before} -> {after}");
        }
    }
}

#[test]
fn a_calibrated_posterior_still_sums_to_one_and_keeps_its_argmax() {
    let s = synthetic(3.0, 500, 5, 9);
    for t in [0.2, 1.0, 3.0, 40.0] {
        let map = TemperatureScaling::new(t).unwrap();
        let out = map.apply_rows(&s.posteriors, 5).unwrap();
        for (a, b) in out.chunks_exact(5).zip(s.posteriors.chunks_exact(5)) {
            assert!((a.iter().sum::<f64>() - 1.0).abs() < 5.0 * 5.0 * f64::EPSILON);
            assert_eq!(
                terrain_dsp::log_space::argmax(a),
                terrain_dsp::log_space::argmax(b)
            );
        }
        if t == 1.0 {
            assert_eq!(out, s.posteriors);
        }
    }
}
