//! Rand index and the Hubert–Arabie adjusted Rand index (dissertation §3.3.2,
//! ALGORITHMS.md §10, E47).

use serde::Serialize;

use super::{Contingency, MetricsError};

/// How the C(N, 2) unordered pairs of samples fall in two labellings.
///
/// The thesis's N11 is [`together_in_both`](Self::together_in_both) and N00 is
/// [`apart_in_both`](Self::apart_in_both). scikit-learn's `pair_confusion_matrix`
/// counts ordered pairs, which are twice these numbers: its `tp` is `2·N11`, `tn`
/// is `2·N00`, `fn` is `2·together_in_truth_only` and `fp` is
/// `2·together_in_pred_only`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[non_exhaustive]
pub struct PairCounts {
    /// N11: pairs in the same truth class and the same predicted cluster.
    pub together_in_both: u64,
    /// N00: pairs in different truth classes and different predicted clusters.
    pub apart_in_both: u64,
    /// Pairs in the same truth class but different predicted clusters.
    pub together_in_truth_only: u64,
    /// Pairs in different truth classes but the same predicted cluster.
    pub together_in_pred_only: u64,
}

impl PairCounts {
    /// C(N, 2) = N(N − 1)/2, the number of unordered pairs; the four counts sum to it.
    pub fn total(&self) -> u64 {
        self.together_in_both
            + self.apart_in_both
            + self.together_in_truth_only
            + self.together_in_pred_only
    }
}

impl Contingency {
    /// Counts the pairs of samples by agreement of the two labellings, from the
    /// table alone in O(cells):
    ///
    /// ```text
    /// N11 = (Σ_ij n_ij² − N)/2          together in truth only = (Σ_i a_i² − Σ_ij n_ij²)/2
    /// N00 = C(N,2) − the other three    together in pred only  = (Σ_j b_j² − Σ_ij n_ij²)/2
    /// ```
    ///
    /// Exact in integers ([`MAX_SAMPLES`](super::MAX_SAMPLES) keeps C(N, 2) < 2⁶³).
    pub fn pair_counts(&self) -> PairCounts {
        let sq = |x: usize| (x as u128) * (x as u128);
        let sum_sq: u128 = self.cells().iter().map(|c| sq(c.count)).sum();
        let sum_a: u128 = self.row_sums().iter().map(|&a| sq(a)).sum();
        let sum_b: u128 = self.col_sums().iter().map(|&b| sq(b)).sum();
        let n = self.n_samples() as u128;
        // Σ n_ij² ≥ N, Σ a_i² ≥ Σ n_ij² and Σ b_j² ≥ Σ n_ij² always hold, so none
        // of these subtractions wraps; all four results are ≤ C(N, 2) < 2⁶³.
        let total = n * (n - 1) / 2;
        let together_in_both = (sum_sq - n) / 2;
        let together_in_truth_only = (sum_a - sum_sq) / 2;
        let together_in_pred_only = (sum_b - sum_sq) / 2;
        let apart_in_both =
            total - together_in_both - together_in_truth_only - together_in_pred_only;
        PairCounts {
            together_in_both: together_in_both as u64,
            apart_in_both: apart_in_both as u64,
            together_in_truth_only: together_in_truth_only as u64,
            together_in_pred_only: together_in_pred_only as u64,
        }
    }

    /// Rand index RI = (N00 + N11) / C(N, 2), the fraction of pairs on which the two
    /// labellings agree (ALGORITHMS.md §10, E47: the printed `N00 + N11/C(N,2)` is
    /// wrong).
    ///
    /// Edge cases as sklearn's `rand_score`: N = 1 (no pairs) gives 1.0.
    pub fn rand_index(&self) -> f64 {
        let p = self.pair_counts();
        let agree = p.together_in_both + p.apart_in_both;
        let total = p.total();
        if total == 0 || agree == total {
            return 1.0;
        }
        agree as f64 / total as f64
    }

    /// Adjusted Rand index of Hubert and Arabie (ALGORITHMS.md §10):
    ///
    /// ```text
    /// ARI = [Σ_ij C(n_ij,2) − Σ_i C(a_i,2) Σ_j C(b_j,2)/C(N,2)]
    ///       / [½(Σ_i C(a_i,2) + Σ_j C(b_j,2)) − Σ_i C(a_i,2) Σ_j C(b_j,2)/C(N,2)]
    /// ```
    ///
    /// evaluated, as sklearn's `adjusted_rand_score` does, in the equivalent
    /// pair-count form `2(N11·N00 − N10·N01) / ((N11+N10)(N10+N00) + (N11+N01)(N01+N00))`
    /// with exact integers and one final division, so that the result is
    /// bit-identical to sklearn's. Symmetric in truth and prediction.
    ///
    /// Edge cases as sklearn: when no pair is together in one labelling only (identical
    /// partitions, both trivial, both all-singletons, N = 1) the ARI is 1.0.
    pub fn adjusted_rand_index(&self) -> f64 {
        let p = self.pair_counts();
        let (n11, n00) = (p.together_in_both as u128, p.apart_in_both as u128);
        let (n10, n01) = (
            p.together_in_truth_only as u128,
            p.together_in_pred_only as u128,
        );
        if n10 == 0 && n01 == 0 {
            return 1.0;
        }
        // Each factor is ≤ C(N, 2) < 2⁶³, so each product is < 2¹²⁶ and the sum
        // of two is < 2¹²⁷: both fit in i128 without overflow.
        let numerator = (n11 * n00) as i128 - (n10 * n01) as i128;
        let denominator = (n11 + n10) * (n10 + n00) + (n11 + n01) * (n01 + n00);
        2.0 * (numerator as f64) / (denominator as f64)
    }
}

/// Rand index (N00 + N11) / C(N, 2) of two labellings; see
/// [`Contingency::rand_index`] (ALGORITHMS.md §10, E47).
///
/// # Errors
///
/// [`MetricsError::Empty`], [`MetricsError::LengthMismatch`] or
/// [`MetricsError::TooManySamples`], as [`Contingency::new`].
pub fn rand_index(truth: &[u32], pred: &[u32]) -> Result<f64, MetricsError> {
    Ok(Contingency::new(truth, pred)?.rand_index())
}

/// Hubert–Arabie adjusted Rand index of two labellings, equal to sklearn's
/// `adjusted_rand_score`; see [`Contingency::adjusted_rand_index`] (ALGORITHMS.md §10).
///
/// # Errors
///
/// As [`Contingency::new`].
pub fn adjusted_rand_index(truth: &[u32], pred: &[u32]) -> Result<f64, MetricsError> {
    Ok(Contingency::new(truth, pred)?.adjusted_rand_index())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// O(N²) enumeration of all pairs, the definition itself.
    fn naive_pairs(truth: &[u32], pred: &[u32]) -> (u64, u64, u64, u64) {
        let (mut n11, mut n00, mut n10, mut n01) = (0, 0, 0, 0);
        for i in 0..truth.len() {
            for j in i + 1..truth.len() {
                match (truth[i] == truth[j], pred[i] == pred[j]) {
                    (true, true) => n11 += 1,
                    (false, false) => n00 += 1,
                    (true, false) => n10 += 1,
                    (false, true) => n01 += 1,
                }
            }
        }
        (n11, n00, n10, n01)
    }

    #[test]
    fn pair_counts_match_enumeration() {
        let truth = [0, 0, 1, 1, 1, 2, 2, 0, 3, 3, 3, 3];
        let pred = [5, 5, 5, 1, 1, 1, 7, 7, 7, 7, 0, 0];
        let p = Contingency::new(&truth, &pred).unwrap().pair_counts();
        let (n11, n00, n10, n01) = naive_pairs(&truth, &pred);
        assert_eq!(p.together_in_both, n11);
        assert_eq!(p.apart_in_both, n00);
        assert_eq!(p.together_in_truth_only, n10);
        assert_eq!(p.together_in_pred_only, n01);
        assert_eq!(p.total(), 66);
    }

    #[test]
    fn sklearn_docstring_values() {
        // ([0,0,1,2], [0,0,1,1]): N11 = 1, N01 = 1, N00 = 4 of 6 pairs; RI = 5/6 and,
        // by Hubert–Arabie, (1 − 1·2/6) / (½(1 + 2) − 1·2/6) = 4/7.
        assert_eq!(rand_index(&[0, 0, 1, 2], &[0, 0, 1, 1]).unwrap(), 5.0 / 6.0);
        assert_eq!(
            adjusted_rand_index(&[0, 0, 1, 2], &[0, 0, 1, 1]).unwrap(),
            4.0 / 7.0
        );
        assert_eq!(
            adjusted_rand_index(&[0, 0, 1, 1], &[0, 0, 1, 2]).unwrap(),
            4.0 / 7.0
        );
        assert_eq!(
            adjusted_rand_index(&[0, 0, 1, 1], &[1, 1, 0, 0]).unwrap(),
            1.0
        );
        assert_eq!(
            adjusted_rand_index(&[0, 0, 0, 0], &[0, 1, 2, 3]).unwrap(),
            0.0
        );
        assert_eq!(
            adjusted_rand_index(&[0, 0, 1, 1], &[0, 1, 0, 1]).unwrap(),
            -0.5
        );
        assert_eq!(rand_index(&[0, 0, 1, 1], &[1, 1, 0, 0]).unwrap(), 1.0);
        assert_eq!(rand_index(&[0, 0, 1, 1], &[0, 1, 0, 1]).unwrap(), 1.0 / 3.0);
    }

    #[test]
    fn edge_cases_follow_sklearn() {
        // Both trivial, both all-singletons, a single sample: 1.
        assert_eq!(adjusted_rand_index(&[3; 7], &[1; 7]).unwrap(), 1.0);
        assert_eq!(adjusted_rand_index(&[0, 1, 2], &[2, 0, 1]).unwrap(), 1.0);
        assert_eq!(adjusted_rand_index(&[4], &[9]).unwrap(), 1.0);
        assert_eq!(rand_index(&[4], &[9]).unwrap(), 1.0);
        // One side trivial, the other not: ARI 0.
        assert_eq!(adjusted_rand_index(&[0, 0, 1, 1], &[5; 4]).unwrap(), 0.0);
        assert_eq!(rand_index(&[0, 0, 1, 1], &[5; 4]).unwrap(), 2.0 / 6.0);
    }

    #[test]
    fn rejects_empty_input() {
        assert_eq!(rand_index(&[], &[]), Err(MetricsError::Empty));
        assert_eq!(adjusted_rand_index(&[], &[]), Err(MetricsError::Empty));
    }

    #[test]
    fn rejects_length_mismatch() {
        let e = MetricsError::LengthMismatch { truth: 3, pred: 2 };
        assert_eq!(rand_index(&[0, 1, 1], &[0, 1]), Err(e));
        assert_eq!(adjusted_rand_index(&[0, 1, 1], &[0, 1]), Err(e));
    }
}
