//! Mutual information, entropies, NMI and the Vinh–Epps–Bailey adjusted mutual
//! information, all with geometric (sqrt) normalisation (dissertation §3.3.2,
//! ALGORITHMS.md §10, E48, E49).
//!
//! Each function transcribes scikit-learn 1.9.1's `sklearn/metrics/cluster/_supervised.py`
//! (`mutual_info_score`, `_entropy`, `normalized_mutual_info_score` and
//! `adjusted_mutual_info_score` with `average_method="geometric"`) and
//! `_expected_mutual_info_fast.pyx` operation by operation, including their edge
//! cases and ±eps guards, so that the results agree with sklearn to a few ulps
//! (only the order of the sums differs). Natural logarithms throughout; the
//! normalised indices do not depend on the base.

use super::{Contingency, MetricsError, contingency::DenseLabels, contingency::check_len};

/// Entropy −Σ_i (a_i/N) ln(a_i/N) of block sizes, as sklearn's `_entropy`:
/// `−Σ (a_i/N)(ln a_i − ln N)`, and exactly 0 for a single block.
fn entropy_of_sizes(sizes: &[usize]) -> f64 {
    if sizes.len() <= 1 {
        return 0.0;
    }
    let total: f64 = sizes.iter().map(|&s| s as f64).sum();
    let ln_total = total.ln();
    -sizes
        .iter()
        .map(|&s| {
            let s = s as f64;
            (s / total) * (s.ln() - ln_total)
        })
        .sum::<f64>()
}

/// Replaces a value of magnitude below machine epsilon by ±eps, keeping its sign
/// (0 becomes +eps), as `adjusted_mutual_info_score` does for its numerator and
/// denominator.
fn guard_eps(x: f64) -> f64 {
    if x < 0.0 {
        x.min(-f64::EPSILON)
    } else {
        x.max(f64::EPSILON)
    }
}

impl Contingency {
    /// Entropy H(U) = −Σ_i (a_i/N) ln(a_i/N) of the truth labelling (rows), in nats.
    pub fn entropy_truth(&self) -> f64 {
        entropy_of_sizes(self.row_sums())
    }

    /// Entropy H(V) = −Σ_j (b_j/N) ln(b_j/N) of the predicted labelling (columns),
    /// in nats.
    pub fn entropy_pred(&self) -> f64 {
        entropy_of_sizes(self.col_sums())
    }

    /// Mutual information, in nats (ALGORITHMS.md §10, E48: p(i, j) = |U_i ∩ V_j|/N):
    ///
    /// ```text
    /// MI(U, V) = Σ_ij (n_ij/N) ln(N·n_ij / (a_i b_j))
    /// ```
    ///
    /// As sklearn's `mutual_info_score`: 0 if either labelling has a single block;
    /// otherwise each cell's term is evaluated as
    /// `(n_ij/N)(ln n_ij − ln N) + (n_ij/N)(−ln(a_i b_j) + 2 ln N)`, terms below
    /// machine epsilon in magnitude are set to 0, and the sum is clipped at 0.
    pub fn mutual_information(&self) -> f64 {
        if self.n_rows() == 1 || self.n_cols() == 1 {
            return 0.0;
        }
        let n = self.n_samples() as f64;
        let ln_n = n.ln();
        let (a, b) = (self.row_sums(), self.col_sums());
        let mi: f64 = self
            .cells()
            .iter()
            .map(|c| {
                let n_ij = c.count as f64;
                let p_ij = n_ij / n;
                // a_i·b_j ≤ N² < 2⁶⁴: exact in u128, rounded once to f64 as numpy's
                // int64 product is by np.log.
                let outer = (a[c.row] as u128 * b[c.col] as u128) as f64;
                let log_outer = -outer.ln() + ln_n + ln_n;
                let term = p_ij * (n_ij.ln() - ln_n) + p_ij * log_outer;
                if term.abs() < f64::EPSILON { 0.0 } else { term }
            })
            .sum();
        mi.max(0.0)
    }

    /// Normalised mutual information with geometric (sqrt) normalisation
    /// (ALGORITHMS.md §10):
    ///
    /// ```text
    /// NMI_sqrt = MI(U, V) / √(H(U) H(V))
    /// ```
    ///
    /// Edge cases as sklearn's `normalized_mutual_info_score(average_method="geometric")`:
    /// both labellings a single block gives 1; MI = 0 (including exactly one
    /// labelling a single block) gives 0. Not clipped, so identical partitions give
    /// 1 up to rounding.
    pub fn normalized_mutual_information(&self) -> f64 {
        if self.n_rows() == 1 && self.n_cols() == 1 {
            return 1.0;
        }
        let mi = self.mutual_information();
        if mi == 0.0 {
            return 0.0;
        }
        mi / (self.entropy_truth() * self.entropy_pred()).sqrt()
    }

    /// Expected mutual information of Vinh, Epps and Bailey (2010) under the
    /// permutation model (fixed margins a_i, b_j), in nats (ALGORITHMS.md §10, E49):
    ///
    /// ```text
    /// EMI = Σ_i Σ_j Σ_{n=max(1, a_i+b_j−N)}^{min(a_i, b_j)} (n/N) ln(N·n/(a_i b_j))
    ///       · a_i! b_j! (N−a_i)! (N−b_j)! / (N! n! (a_i−n)! (b_j−n)! (N−a_i−b_j+n)!)
    /// ```
    ///
    /// with the factorial term computed as `exp` of a sum of `lgamma`s, in the
    /// same order as sklearn's `_expected_mutual_info_fast.pyx`. 0 if either
    /// labelling has a single block. Costs O(Σ_ij min(a_i, b_j)) `lgamma` calls.
    pub fn expected_mutual_information(&self) -> f64 {
        let (a, b) = (self.row_sums(), self.col_sums());
        if a.len() == 1 || b.len() == 1 {
            return 0.0;
        }
        // All counts are ≤ MAX_SAMPLES = u32::MAX, so i64 arithmetic cannot overflow.
        let n = self.n_samples() as i64;
        let nf = n as f64;
        let max_n = a.iter().chain(b).copied().max().unwrap_or(0);
        // nijs[0] = 1 only avoids ln 0; index 0 is never used.
        let nijs: Vec<f64> = (0..=max_n).map(|k| k.max(1) as f64).collect();
        let term1: Vec<f64> = nijs.iter().map(|&k| k / nf).collect();
        let ln_n = nf.ln();
        let log_nnij: Vec<f64> = nijs.iter().map(|&k| ln_n + k.ln()).collect();
        let lgamma_n1 = libm::lgamma(nf + 1.0);
        let gln_nnij: Vec<f64> = nijs
            .iter()
            .map(|&k| libm::lgamma(k + 1.0) + lgamma_n1)
            .collect();
        let prep = |sizes: &[usize]| -> Vec<(i64, f64, f64, f64)> {
            sizes
                .iter()
                .map(|&s| {
                    let sf = s as f64;
                    (
                        s as i64,
                        sf.ln(),
                        libm::lgamma(sf + 1.0),
                        libm::lgamma((n - s as i64) as f64 + 1.0),
                    )
                })
                .collect()
        };
        let rows = prep(a);
        let cols = prep(b);
        let mut emi = 0.0;
        for &(ai, log_ai, gln_ai, gln_nai) in &rows {
            for &(bj, log_bj, gln_bj, gln_nbj) in &cols {
                let start = 1.max(ai - n + bj);
                let end = ai.min(bj) + 1;
                for nij in start..end {
                    // 1 ≤ nij ≤ max_n, so the index is in range.
                    let k = nij as usize;
                    let term2 = log_nnij[k] - log_ai - log_bj;
                    let gln = gln_ai + gln_bj + gln_nai + gln_nbj
                        - gln_nnij[k]
                        - libm::lgamma((ai - nij + 1) as f64)
                        - libm::lgamma((bj - nij + 1) as f64)
                        - libm::lgamma((n - ai - bj + nij + 1) as f64);
                    let term3 = gln.exp();
                    emi += term1[k] * term2 * term3;
                }
            }
        }
        emi
    }

    /// Adjusted mutual information with geometric (sqrt) normalisation
    /// (Vinh, Epps and Bailey 2010; ALGORITHMS.md §10):
    ///
    /// ```text
    /// AMI_sqrt = (MI − EMI) / (√(H(U) H(V)) − EMI)
    /// ```
    ///
    /// Edge cases as sklearn's `adjusted_mutual_info_score(average_method="geometric")`:
    /// both labellings a single block gives 1; exactly one a single block gives 0.
    /// The numerator and the denominator are each pushed away from 0 to at least
    /// machine epsilon in magnitude, keeping their sign (0 counts as positive), so
    /// that a perfect match where EMI equals the normaliser gives 1 instead of 0/0.
    /// Symmetric in truth and prediction.
    pub fn adjusted_mutual_information(&self) -> f64 {
        if self.n_rows() == 1 && self.n_cols() == 1 {
            return 1.0;
        }
        if self.n_rows() == 1 || self.n_cols() == 1 {
            return 0.0;
        }
        let mi = self.mutual_information();
        let emi = self.expected_mutual_information();
        let normalizer = (self.entropy_truth() * self.entropy_pred()).sqrt();
        let denominator = guard_eps(normalizer - emi);
        let numerator = guard_eps(mi - emi);
        numerator / denominator
    }
}

/// Entropy H = −Σ_i (a_i/N) ln(a_i/N) of one labelling, in nats, with a_i the
/// sizes of its blocks (ALGORITHMS.md §10; sklearn's `_entropy`). 0 for a single
/// block.
///
/// # Errors
///
/// [`MetricsError::Empty`] for an empty labelling (sklearn returns 1.0), and
/// [`MetricsError::TooManySamples`] beyond [`MAX_SAMPLES`](super::MAX_SAMPLES).
pub fn entropy(labels: &[u32]) -> Result<f64, MetricsError> {
    check_len(labels.len())?;
    Ok(entropy_of_sizes(&DenseLabels::new(labels).sizes))
}

/// Mutual information Σ_ij (n_ij/N) ln(N·n_ij/(a_i b_j)) of two labellings, in
/// nats, equal to sklearn's `mutual_info_score`; see
/// [`Contingency::mutual_information`] (ALGORITHMS.md §10, E48).
///
/// # Errors
///
/// As [`Contingency::new`].
pub fn mutual_information(truth: &[u32], pred: &[u32]) -> Result<f64, MetricsError> {
    Ok(Contingency::new(truth, pred)?.mutual_information())
}

/// NMI_sqrt = MI/√(H(U)H(V)), equal to sklearn's
/// `normalized_mutual_info_score(average_method="geometric")`; see
/// [`Contingency::normalized_mutual_information`] (ALGORITHMS.md §10).
///
/// # Errors
///
/// As [`Contingency::new`].
pub fn normalized_mutual_information(truth: &[u32], pred: &[u32]) -> Result<f64, MetricsError> {
    Ok(Contingency::new(truth, pred)?.normalized_mutual_information())
}

/// Vinh–Epps–Bailey expected mutual information of two labellings' margins, equal
/// to sklearn's private `expected_mutual_information`; see
/// [`Contingency::expected_mutual_information`] (ALGORITHMS.md §10, E49).
///
/// # Errors
///
/// As [`Contingency::new`].
pub fn expected_mutual_information(truth: &[u32], pred: &[u32]) -> Result<f64, MetricsError> {
    Ok(Contingency::new(truth, pred)?.expected_mutual_information())
}

/// AMI_sqrt = (MI − EMI)/(√(H(U)H(V)) − EMI), equal to sklearn's
/// `adjusted_mutual_info_score(average_method="geometric")`; see
/// [`Contingency::adjusted_mutual_information`] (ALGORITHMS.md §10).
///
/// # Errors
///
/// As [`Contingency::new`].
pub fn adjusted_mutual_information(truth: &[u32], pred: &[u32]) -> Result<f64, MetricsError> {
    Ok(Contingency::new(truth, pred)?.adjusted_mutual_information())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// Heap's algorithm: every permutation of `v`, passed to `f`.
    fn for_each_permutation(v: &mut [u32], f: &mut impl FnMut(&[u32])) {
        fn heap(k: usize, v: &mut [u32], f: &mut impl FnMut(&[u32])) {
            if k <= 1 {
                f(v);
                return;
            }
            heap(k - 1, v, f);
            for i in 0..k - 1 {
                if k.is_multiple_of(2) {
                    v.swap(i, k - 1);
                } else {
                    v.swap(0, k - 1);
                }
                heap(k - 1, v, f);
            }
        }
        let k = v.len();
        heap(k, v, f);
    }

    #[test]
    fn hand_checked_n3() {
        // truth [0,0,1], pred [0,1,1]: a = b = (2,1) up to order, N = 3.
        // MI = ⅓ ln(27/16), H = ln 3 − ⅔ ln 2 for both,
        // EMI = ln 3 − (10/9) ln 2 (hypergeometric sum by hand), AMI = −½.
        let c = Contingency::new(&[0, 0, 1], &[0, 1, 1]).unwrap();
        let (ln2, ln3) = (2f64.ln(), 3f64.ln());
        let tol = 4.0 * f64::EPSILON;
        assert!(close(
            c.mutual_information(),
            (27.0f64 / 16.0).ln() / 3.0,
            tol
        ));
        assert!(close(c.entropy_truth(), ln3 - 2.0 / 3.0 * ln2, tol));
        assert!(close(c.entropy_pred(), ln3 - 2.0 / 3.0 * ln2, tol));
        assert!(close(
            c.expected_mutual_information(),
            ln3 - 10.0 / 9.0 * ln2,
            tol
        ));
        assert!(close(
            c.adjusted_mutual_information(),
            -0.5,
            16.0 * f64::EPSILON
        ));
        let nmi = (ln3 - 4.0 / 3.0 * ln2) / (ln3 - 2.0 / 3.0 * ln2);
        assert!(close(c.normalized_mutual_information(), nmi, tol));
    }

    #[test]
    fn emi_is_the_mean_mi_over_all_permutations() {
        // The permutation model itself: shuffle the prediction over all N! orders.
        let truth = [0, 0, 0, 1, 1, 2];
        let mut pred = [0, 0, 1, 1, 1, 1];
        let emi = expected_mutual_information(&truth, &pred).unwrap();
        let (mut sum, mut count) = (0.0, 0u32);
        for_each_permutation(&mut pred, &mut |p| {
            sum += mutual_information(&truth, p).unwrap();
            count += 1;
        });
        assert_eq!(count, 720);
        assert!(
            close(emi, sum / f64::from(count), 1e-14),
            "{emi} vs {}",
            sum / 720.0
        );
    }

    #[test]
    fn entropy_of_labels() {
        assert_eq!(entropy(&[5, 5, 5]).unwrap(), 0.0);
        assert!(close(
            entropy(&[0, 1, 0, 1]).unwrap(),
            2f64.ln(),
            f64::EPSILON
        ));
        assert!(close(
            entropy(&[7, 8, 9]).unwrap(),
            3f64.ln(),
            2.0 * f64::EPSILON
        ));
    }

    #[test]
    fn edge_cases_follow_sklearn() {
        // Both single blocks: NMI = AMI = 1, MI = EMI = 0.
        let c = Contingency::new(&[1; 5], &[4; 5]).unwrap();
        assert_eq!(c.normalized_mutual_information(), 1.0);
        assert_eq!(c.adjusted_mutual_information(), 1.0);
        assert_eq!(c.mutual_information(), 0.0);
        assert_eq!(c.expected_mutual_information(), 0.0);
        // One single block: MI = 0, NMI = AMI = 0.
        let c = Contingency::new(&[0, 1, 2, 0], &[4; 4]).unwrap();
        assert_eq!(c.normalized_mutual_information(), 0.0);
        assert_eq!(c.adjusted_mutual_information(), 0.0);
        assert_eq!(c.expected_mutual_information(), 0.0);
        // Independent: MI = 0 exactly, NMI 0.
        let c = Contingency::new(&[0, 0, 1, 1], &[0, 1, 0, 1]).unwrap();
        assert_eq!(c.mutual_information(), 0.0);
        assert_eq!(c.normalized_mutual_information(), 0.0);
        // N = 1.
        assert_eq!(adjusted_mutual_information(&[3], &[3]).unwrap(), 1.0);
        // Both all-singletons: EMI equals the normaliser (ln N) and MI, the guard
        // gives eps/eps = 1 rather than 0/0.
        let c = Contingency::new(&[0, 1, 2], &[2, 1, 0]).unwrap();
        assert_eq!(c.adjusted_mutual_information(), 1.0);
        assert!(close(
            c.normalized_mutual_information(),
            1.0,
            2.0 * f64::EPSILON
        ));
    }

    #[test]
    fn guard_keeps_sign() {
        assert_eq!(guard_eps(0.0), f64::EPSILON);
        assert_eq!(guard_eps(1e-20), f64::EPSILON);
        assert_eq!(guard_eps(-1e-20), -f64::EPSILON);
        assert_eq!(guard_eps(0.5), 0.5);
        assert_eq!(guard_eps(-0.5), -0.5);
    }

    #[test]
    fn perfect_match_gives_one() {
        let truth = [0, 0, 0, 1, 1, 2, 2, 2, 2, 3];
        let pred = truth.map(|t| 10 - t);
        assert!(close(
            adjusted_mutual_information(&truth, &pred).unwrap(),
            1.0,
            1e-15
        ));
        assert!(close(
            normalized_mutual_information(&truth, &pred).unwrap(),
            1.0,
            1e-15
        ));
        let mi = mutual_information(&truth, &pred).unwrap();
        assert!(close(mi, entropy(&truth).unwrap(), 1e-15));
    }

    #[test]
    fn rejects_empty_input() {
        assert_eq!(entropy(&[]), Err(MetricsError::Empty));
        assert_eq!(mutual_information(&[], &[]), Err(MetricsError::Empty));
        assert_eq!(
            normalized_mutual_information(&[], &[]),
            Err(MetricsError::Empty)
        );
        assert_eq!(
            adjusted_mutual_information(&[], &[]),
            Err(MetricsError::Empty)
        );
        assert_eq!(
            expected_mutual_information(&[], &[]),
            Err(MetricsError::Empty)
        );
    }

    #[test]
    fn rejects_length_mismatch() {
        let e = Err(MetricsError::LengthMismatch { truth: 2, pred: 3 });
        assert_eq!(mutual_information(&[0, 1], &[0, 1, 1]), e);
        assert_eq!(normalized_mutual_information(&[0, 1], &[0, 1, 1]), e);
        assert_eq!(adjusted_mutual_information(&[0, 1], &[0, 1, 1]), e);
        assert_eq!(expected_mutual_information(&[0, 1], &[0, 1, 1]), e);
    }
}
