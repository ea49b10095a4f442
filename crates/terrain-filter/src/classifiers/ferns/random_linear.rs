//! Bosch et al.'s random linear test (Bosch, Zisserman, Muñoz 2007; the "LDA"
//! column of Table 5.1, which is not Fisher's discriminant, E13): `n_f` random
//! features with weights uniform in [−1, 1] (non-zero), a bias uniform in
//! [0, R], and of `r` such candidates the one with the largest information gain
//! over both children (E14).
//!
//! Two readings, documented here rather than as options: the gain is measured
//! on the test's balanced subsample with its two labels (target class against
//! the rest), the same data the SVM and Fisher tests are fitted on; and R is the
//! largest norm of a subsample row restricted to the candidate's features, the
//! space the hyperplane lives in (the thesis's "distance of the furthest
//! instance from the origin").

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::test_bank::{LinearTest, Subsample, draw_features, information_gain};

/// The best of `candidates` random tests on the subsample `pos`/`neg` of the
/// row-major `x` (dimension `d`); ties keep the first candidate.
pub(super) fn fit(
    rng: &mut ChaCha8Rng,
    x: &[f64],
    d: usize,
    pos: &[u32],
    neg: &[u32],
    n_f: usize,
    candidates: usize,
) -> LinearTest {
    let mut best: Option<(f64, LinearTest)> = None;
    for _ in 0..candidates {
        let features = draw_features(rng, d, n_f);
        let sub = Subsample::gather(x, d, pos, neg, &features);
        let n_f = sub.n_f.max(1);
        let radius = sub
            .pos
            .chunks_exact(n_f)
            .chain(sub.neg.chunks_exact(n_f))
            .map(|r| r.iter().map(|v| v * v).sum::<f64>())
            .fold(0.0, f64::max)
            .sqrt();
        let weights: Vec<f64> = (0..features.len())
            .map(|_| {
                loop {
                    let w = 2.0 * rng.random::<f64>() - 1.0;
                    if w != 0.0 {
                        break w;
                    }
                }
            })
            .collect();
        let bias = radius * rng.random::<f64>();
        let test = LinearTest {
            features,
            weights,
            bias,
        };
        let ones = |m: &[f64]| {
            m.chunks_exact(n_f)
                .filter(|r| test.bit_restricted(r))
                .count()
        };
        let gain = information_gain(ones(&sub.pos), sub.n_pos(), ones(&sub.neg), sub.n_neg());
        if best.as_ref().is_none_or(|(g, _)| gain > *g) {
            best = Some((gain, test));
        }
    }
    match best {
        Some((_, t)) => t,
        // candidates ≥ 1 is validated; an empty draw is a constant test.
        None => LinearTest {
            features: Vec::new(),
            weights: Vec::new(),
            bias: 0.0,
        },
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    #[test]
    fn the_kept_candidate_has_the_largest_gain_and_separates_easy_data() {
        // Feature 0 separates: positives at +3, negatives at −3; feature 1 noise.
        let mut x = Vec::new();
        for i in 0..40 {
            let s = if i < 20 { 3.0 } else { -3.0 };
            x.extend([s + 0.01 * i as f64, (i % 7) as f64 - 3.0]);
        }
        let pos: Vec<u32> = (0..20).collect();
        let neg: Vec<u32> = (20..40).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let t = fit(&mut rng, &x, 2, &pos, &neg, 1, 100);
        assert_eq!(t.features.len(), 1);
        assert!(
            t.weights
                .iter()
                .all(|w| (-1.0..=1.0).contains(w) && *w != 0.0)
        );
        let sub = Subsample::gather(&x, 2, &pos, &neg, &t.features);
        let ones = |m: &[f64]| m.iter().filter(|v| t.bit_restricted(&[**v])).count();
        let g = information_gain(ones(&sub.pos), 20, ones(&sub.neg), 20);
        assert!(g > 0.9 * 2f64.ln(), "gain {g}");
        // With one candidate the test is just the first draw: same seed, same test.
        let a = fit(&mut ChaCha8Rng::seed_from_u64(9), &x, 2, &pos, &neg, 2, 1);
        let b = fit(&mut ChaCha8Rng::seed_from_u64(9), &x, 2, &pos, &neg, 2, 1);
        assert_eq!(a, b);
        assert!(a.bias >= 0.0);
    }
}
