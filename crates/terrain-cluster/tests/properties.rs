#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Invariants of the EM algorithms, as property tests (STYLE.md §11):
//! posteriors and per-window priors sum to 1; S = 0 is GMM-EM bit for bit; a
//! k = 1 model is a single Gaussian fit; the MRF objective does not drop by
//! more than the documented tolerance (the Jensen gap of the previous state);
//! s and q maximise the objective.

use proptest::prelude::*;
use terrain_cluster::{
    Boundary, GaussianMixture, GmmEm, GmmEmParams, GmmInit, KMeansInit, MrfEm, MrfEmParams,
    Posteriors,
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

/// Runs MRF-EM for up to 12 iterations and checks L2_{t+1} ≥ L2_t − G_t.
#[allow(clippy::too_many_arguments)]
fn jensen_bound_holds(
    n: usize,
    d: usize,
    k: usize,
    dwell: usize,
    spread: f64,
    s: usize,
    seqs: &[usize],
    seed: u64,
    boundary: Boundary,
) -> Result<(), TestCaseError> {
    let x = path(n, d, k, dwell, spread, seed);
    let g = GmmEm::fit(
        &x,
        d,
        &GmmEmParams {
            seed,
            ..GmmEmParams::new(k)
        },
    );
    prop_assume!(g.is_ok());
    let model = g.unwrap().model;
    let p = MrfEmParams {
        tol: 0.0,
        max_iter: 12,
        boundary,
        ..MrfEmParams::new(s)
    };
    let m = MrfEm::fit(&x, d, seqs, &model, &p);
    prop_assume!(m.is_ok());
    let m = m.unwrap();
    for t in 0..m.iterations {
        let at_t = MrfEm::fit(&x, d, seqs, &model, &MrfEmParams { max_iter: t, ..p }).unwrap();
        prop_assert_eq!(at_t.final_objective(), m.objective[t]);
        let gap = at_t.jensen_gap(&x, d, seqs, &p).unwrap();
        let slack = 1e-12 * m.objective[t].abs();
        prop_assert!(gap >= -slack, "negative gap {}", gap);
        prop_assert!(
            m.objective[t + 1] >= m.objective[t] - gap - slack,
            "iteration {}: {} → {} with gap {}",
            t + 1,
            m.objective[t],
            m.objective[t + 1],
            gap
        );
    }
    Ok(())
}

fn rows_sum_to_one(p: &Posteriors) -> bool {
    p.rows()
        .all(|r| (r.iter().sum::<f64>() - 1.0).abs() <= 1e-12 && r.iter().all(|v| *v >= 0.0))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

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

    /// The documented tolerance (mrf_em module docs): L2_{t+1} ≥ L2_t − G_t with
    /// G_t the Jensen gap of state t, exact for a symmetric kernel
    /// (`Boundary::UniformRemainder`, any sequences). The run with
    /// `max_iter = t` stops at state t, so the gap is evaluated on it. The spread
    /// keeps the classes from being so far apart that posteriors underflow to
    /// exact zeros: then a q_i can be 0/0 and the 1e-300 floors of §0, not the
    /// bound, decide.
    #[test]
    fn mrf_objective_never_drops_by_more_than_the_jensen_gap(
        n in 40usize..160,
        d in 1usize..4,
        k in 2usize..4,
        dwell in 1usize..50,
        spread in 0.5f64..1.5,
        s in prop::sample::select(vec![2usize, 4, 8, 16]),
        cuts in (0usize..1000, 0usize..1000),
        seed in 0u64..1000,
    ) {
        let seqs = sequences(n, cuts);
        jensen_bound_holds(n, d, k, dwell, spread, s, &seqs, seed, Boundary::UniformRemainder)?;
    }

    /// The same bound with the default renormalised ends, on paths whose
    /// sequence ends lie inside terrain patches (no change within h of an end)
    /// and take at most a quarter of the rows: the end weights are not
    /// symmetric (λ_01 = 1 but λ_10 = ½ for S = 2), so the bound is only
    /// approximate there, and next to a change, or on a path that is mostly
    /// ends (8 windows in two sequences of 4 at S = 2 broke it by 12.7 nats),
    /// they can push L2 below it (module docs).
    ///
    /// Why the narrowing and not the full domain (issue 14): the M-step of
    /// §5.3 maximises the Jensen bound only when λ_il = λ_li, so with
    /// renormalised ends L2_{t+1} ≥ L2_t − G_t is not a theorem and a test of
    /// it over the full domain would fail for a reason the method documents.
    /// The bound that does hold everywhere is the symmetric one, tested over
    /// its full domain above (`Boundary::UniformRemainder`, any n, sequences,
    /// dwell and S, no `prop_assume!` on the shape). On the default ends
    /// the run does not rely on the bound: decreases beyond `decrease_tol`
    /// are counted in `MrfEm::checks` (and can stop the run,
    /// `DecreaseRule::LastGood`; tests/mrf_guards.rs), which is what
    /// `docs/results/clustering.md` reports per δ.
    #[test]
    fn mrf_objective_respects_the_jensen_gap_with_renormalised_ends(
        patches in 2usize..6,
        d in 1usize..4,
        k in 2usize..4,
        spread in 0.5f64..1.5,
        s in prop::sample::select(vec![2usize, 4, 8]),
        extra in 1usize..20,
        cut in 1usize..5,
        seed in 0u64..1000,
    ) {
        let dwell = s / 2 + 1 + extra;
        let n = patches * dwell;
        let a = (cut % patches).max(1) * dwell;
        let seqs: Vec<usize> = [a, n - a].into_iter().filter(|&l| l > 0).collect();
        // Rows within h = S/2 of a sequence end: at most a quarter.
        prop_assume!(4 * seqs.len() * (s / 2) * 2 <= n);
        jensen_bound_holds(n, d, k, dwell, spread, s, &seqs, seed, Boundary::Renormalise)?;
    }

    /// Steps 2–3 maximise (6.4) over s and q: moving any row of the returned s
    /// or q towards another distribution does not increase the explicit L2.
    #[test]
    fn s_and_q_maximise_the_objective(
        n in 30usize..100,
        k in 2usize..4,
        s in prop::sample::select(vec![2usize, 4, 8]),
        row in 0usize..1000,
        mix in 0.01f64..0.5,
        seed in 0u64..1000,
    ) {
        let x = path(n, 2, k, 8, 0.8, seed);
        let g = GmmEm::fit(&x, 2, &GmmEmParams { seed, ..GmmEmParams::new(k) });
        prop_assume!(g.is_ok());
        let p = MrfEmParams { max_iter: 3, tol: 0.0, ..MrfEmParams::new(s) };
        let m = MrfEm::fit(&x, 2, &[n], &g.unwrap().model, &p);
        // A component can lose all its weight on such small samples (an error).
        prop_assume!(m.is_ok());
        let m = m.unwrap();
        let base = m.explicit_objective(&x, 2, &[n], &p).unwrap();
        let i = row % n;
        for which in 0..2 {
            let mut other = m.clone();
            let target = if which == 0 { &mut other.smoothed } else { &mut other.auxiliary };
            let mut v = target.as_slice().to_vec();
            for j in 0..k {
                let e = if j == (i + which) % k { 1.0 } else { 0.0 };
                v[i * k + j] = (1.0 - mix) * v[i * k + j] + mix * e;
            }
            *target = Posteriors::from_weights(v, k).unwrap();
            let moved = other.explicit_objective(&x, 2, &[n], &p).unwrap();
            prop_assert!(moved <= base + 1e-12 * base.abs(), "{} > {}", moved, base);
        }
    }
}
