#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Invariants of the EM algorithms, as property tests (STYLE.md §11):
//! posteriors and per-window priors sum to 1; S = 0 is GMM-EM bit for bit; a
//! k = 1 model is a single Gaussian fit; the MRF objective does not drop by
//! more than the documented tolerance.

use proptest::prelude::*;
use terrain_cluster::{
    GaussianMixture, GmmEm, GmmEmParams, GmmInit, KMeansInit, L2_DECREASE_TOLERANCE, MrfEm,
    MrfEmParams, Posteriors,
};
use terrain_dsp::Gaussian;

/// A time-ordered path: `classes` Gaussian-ish classes (hash noise) in patches
/// of `dwell` windows, `d` features.
fn path(n: usize, d: usize, classes: usize, dwell: usize, spread: f64, seed: u64) -> Vec<f64> {
    let mut x = Vec::with_capacity(n * d);
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..n {
        let c = (i / dwell.max(1)) % classes.max(1);
        for j in 0..d {
            // Irwin–Hall(4): roughly normal, variance 1/3 · spread².
            let z = (0..4).map(|_| uniform()).sum::<f64>() - 2.0;
            x.push(((c * 3 + j) % 4) as f64 * 1.5 + spread * z);
        }
    }
    x
}

/// Splits n rows into 1–3 sequences.
fn sequences(n: usize, cuts: (usize, usize)) -> Vec<usize> {
    let a = (cuts.0 % n).max(1);
    let b = (cuts.1 % n).max(1);
    let (a, b) = (a.min(b), a.max(b));
    [a, b - a, n - b].into_iter().filter(|&l| l > 0).collect()
}

fn rows_sum_to_one(p: &Posteriors) -> bool {
    p.rows().all(|r| (r.iter().sum::<f64>() - 1.0).abs() <= 1e-12 && r.iter().all(|v| *v >= 0.0))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn posteriors_and_priors_sum_to_one(
        n in 30usize..120,
        d in 1usize..4,
        k in 1usize..5,
        dwell in 1usize..30,
        spread in 0.3f64..2.0,
        s in prop::sample::select(vec![2usize, 4, 8]),
        cuts in (0usize..1000, 0usize..1000),
        seed in 0u64..1000,
    ) {
        let x = path(n, d, 3, dwell, spread, seed);
        let params = GmmEmParams { seed, ..GmmEmParams::new(k).with_init(GmmInit::Random) };
        let g = GmmEm::fit(&x, d, &params);
        prop_assume!(g.is_ok());
        let g = g.unwrap();
        prop_assert!(rows_sum_to_one(&g.posteriors));
        let seqs = sequences(n, cuts);
        let m = MrfEm::fit(&x, d, &seqs, &g.model, &MrfEmParams::new(s));
        prop_assume!(m.is_ok());
        let m = m.unwrap();
        prop_assert!(rows_sum_to_one(&m.posteriors));
        prop_assert!(rows_sum_to_one(&m.smoothed));
        prop_assert!(rows_sum_to_one(&m.auxiliary));
        prop_assert!(rows_sum_to_one(&m.priors), "π rows");
    }

    #[test]
    fn zero_neighbours_is_gmm_em_bit_for_bit(
        n in 20usize..100,
        d in 1usize..4,
        k in 1usize..4,
        seed in 0u64..1000,
        cuts in (0usize..1000, 0usize..1000),
    ) {
        let x = path(n, d, 3, 7, 0.8, seed);
        let init = GmmEm::fit(&x, d, &GmmEmParams { max_iter: 2, seed, ..GmmEmParams::new(k).with_init(GmmInit::Random) });
        prop_assume!(init.is_ok());
        let init = init.unwrap().model;
        let m = MrfEm::fit(&x, d, &sequences(n, cuts), &init, &MrfEmParams::new(0));
        let g = GmmEm::fit(&x, d, &GmmEmParams::from_model(init));
        match (m, g) {
            (Ok(m), Ok(g)) => {
                prop_assert_eq!(&m.components, &g.model.components);
                prop_assert_eq!(&m.posteriors, &g.posteriors);
                prop_assert_eq!(&m.smoothed, &g.posteriors);
                prop_assert_eq!(&m.labels, &g.labels);
                prop_assert_eq!(&m.objective, &g.log_likelihood);
                prop_assert_eq!((m.iterations, m.converged), (g.iterations, g.converged));
                for r in m.priors.rows().chain(m.auxiliary.rows()) {
                    prop_assert_eq!(r, g.model.weights.as_slice());
                }
            }
            (Err(a), Err(b)) => prop_assert_eq!(a, b),
            (a, b) => prop_assert!(false, "one failed: {:?} / {:?}", a.err(), b.err()),
        }
    }

    #[test]
    fn k_one_is_a_single_gaussian_fit(
        n in 5usize..80,
        d in 1usize..4,
        s in prop::sample::select(vec![0usize, 2, 6]),
        seed in 0u64..1000,
    ) {
        let x = path(n, d, 2, 5, 1.0, seed);
        let fit = Gaussian::fit_weighted(&x, d, &vec![1.0; n], 1e-6).unwrap();
        let g = GmmEm::fit(&x, d, &GmmEmParams::new(1).with_init(GmmInit::KMeans(KMeansInit::Kkz))).unwrap();
        let start = GaussianMixture::new(vec![1.0], vec![fit.clone()]).unwrap();
        let m = MrfEm::fit(&x, d, &[n], &start, &MrfEmParams::new(s)).unwrap();
        for got in [&g.model.components[0], &m.components[0]] {
            for (a, b) in got.mean.iter().zip(&fit.mean) {
                prop_assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0));
            }
            for (a, b) in got.covariance().iter().zip(fit.covariance()) {
                prop_assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0));
            }
        }
        prop_assert!(g.labels.iter().chain(&m.labels).all(|&l| l == 0));
        prop_assert!(m.priors.as_slice().iter().all(|&p| p == 1.0));
    }

    #[test]
    fn mrf_objective_never_drops_beyond_the_tolerance(
        n in 60usize..200,
        d in 1usize..4,
        k in 2usize..4,
        dwell in 3usize..60,
        spread in 0.3f64..1.5,
        s in prop::sample::select(vec![2usize, 4, 8, 16]),
        cuts in (0usize..1000, 0usize..1000),
        seed in 0u64..1000,
    ) {
        prop_assume!(dwell >= 2 * s);
        let x = path(n, d, k, dwell, spread, seed);
        let g = GmmEm::fit(&x, d, &GmmEmParams { seed, ..GmmEmParams::new(k) });
        prop_assume!(g.is_ok());
        let seqs = sequences(n, cuts);
        let m = MrfEm::fit(&x, d, &seqs, &g.unwrap().model, &MrfEmParams { tol: 0.0, max_iter: 60, ..MrfEmParams::new(s) });
        prop_assume!(m.is_ok());
        let m = m.unwrap();
        for (t, w) in m.objective.windows(2).enumerate().skip(1) {
            prop_assert!(
                w[1] >= w[0] - L2_DECREASE_TOLERANCE * w[0].abs(),
                "iteration {}: {} → {} (rel {:e})", t + 1, w[0], w[1], (w[0] - w[1]) / w[0].abs()
            );
        }
    }
}
