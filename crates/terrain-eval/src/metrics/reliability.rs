//! Calibration of class posteriors (issue #13 item 3): the reliability
//! diagram and the expected calibration error (ECE).
//!
//! A classifier is calibrated when, among the windows it labels with
//! confidence c (its largest posterior entry), a fraction c is right. The
//! reliability diagram bins the windows by that confidence into B
//! equal-width bins of [0, 1] (bin b is [b/B, (b+1)/B), the last one closed
//! at 1; with k classes the confidence is ≥ 1/k, so the lowest bins stay
//! empty) and compares, per bin, the mean confidence with the accuracy (the
//! fraction whose argmax, ties to the lowest index, is the label). The ECE
//! is the window-weighted mean gap,
//!
//! ```text
//! ECE = Σ_b (n_b / n) · |accuracy_b − confidence_b|
//! ```
//!
//! (Guo et al. 2017, "On calibration of modern neural networks", §2, with
//! their B = 15 as [`DEFAULT_RELIABILITY_BINS`]). It is 0 for a calibrated
//! classifier only in the limit of many windows per bin; on a finite sample
//! it is biased upwards, so compare ECEs of the same windows (before and
//! after calibration), not across data sets of different size.
//!
//! ```
//! use terrain_eval::metrics::ReliabilityDiagram;
//!
//! // Two windows at confidence 0.9, one right and one wrong.
//! let posteriors = [0.9, 0.1, 0.1, 0.9];
//! let r = ReliabilityDiagram::new(&posteriors, 2, &[0, 0], 15)?;
//! assert!((r.ece() - 0.4).abs() < 1e-12);
//! # Ok::<(), terrain_eval::metrics::MetricsError>(())
//! ```

use serde::Serialize;

use super::MetricsError;

/// The number of confidence bins of the reports: 15 (Guo et al. 2017).
pub const DEFAULT_RELIABILITY_BINS: usize = 15;

/// One confidence bin of a [`ReliabilityDiagram`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReliabilityBin {
    /// Lower edge b/B.
    pub lower: f64,
    /// Upper edge (b+1)/B.
    pub upper: f64,
    /// Windows whose confidence falls in the bin.
    pub count: usize,
    /// Their mean confidence (NaN for an empty bin).
    pub confidence: f64,
    /// The fraction of them whose argmax is the label (NaN for an empty bin).
    pub accuracy: f64,
}

/// Posteriors binned by confidence (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReliabilityDiagram {
    /// The bins, ascending.
    pub bins: Vec<ReliabilityBin>,
    /// Windows.
    pub windows: usize,
}

impl ReliabilityDiagram {
    /// Bins the row-major `labels.len() × n_classes` matrix `posteriors`
    /// into `bins` equal-width confidence bins.
    ///
    /// # Errors
    ///
    /// [`MetricsError::Empty`] for no windows,
    /// [`MetricsError::LengthMismatch`] if `posteriors` is not
    /// `labels.len() × n_classes`, [`MetricsError::InvalidCalibrationInput`]
    /// for `bins` or `n_classes` of 0, a posterior entry that is not finite
    /// and non-negative, or a label not below `n_classes`.
    pub fn new(
        posteriors: &[f64],
        n_classes: usize,
        labels: &[u32],
        bins: usize,
    ) -> Result<Self, MetricsError> {
        let bad = |what, index, value: f64, reason| MetricsError::InvalidCalibrationInput {
            what,
            index,
            value,
            reason,
        };
        if bins == 0 {
            return Err(bad("bins", 0, 0.0, "at least one bin"));
        }
        if n_classes == 0 {
            return Err(bad("n_classes", 0, 0.0, "at least one class"));
        }
        let n = labels.len();
        if n == 0 {
            return Err(MetricsError::Empty);
        }
        if posteriors.len() != n * n_classes {
            return Err(MetricsError::LengthMismatch {
                truth: n * n_classes,
                pred: posteriors.len(),
            });
        }
        let mut count = vec![0usize; bins];
        let mut confidence = vec![0.0; bins];
        let mut correct = vec![0usize; bins];
        for (i, (row, &label)) in posteriors.chunks_exact(n_classes).zip(labels).enumerate() {
            if label as usize >= n_classes {
                return Err(bad(
                    "label",
                    i,
                    f64::from(label),
                    "must be below the number of classes",
                ));
            }
            // argmax, ties to the lowest index (A2).
            let mut best = 0;
            for (j, &p) in row.iter().enumerate() {
                if !p.is_finite() || p < 0.0 {
                    return Err(bad("posterior", i, p, "entries must be finite and ≥ 0"));
                }
                if p > row[best] {
                    best = j;
                }
            }
            let c = row[best];
            // c·B floored; c = 1 (and a sum a few ulp above 1) into the last bin.
            let b = ((c * bins as f64) as usize).min(bins - 1);
            count[b] += 1;
            confidence[b] += c;
            correct[b] += usize::from(best == label as usize);
        }
        let bins = (0..bins)
            .map(|b| {
                let m = count[b] as f64;
                ReliabilityBin {
                    lower: b as f64 / bins as f64,
                    upper: (b + 1) as f64 / bins as f64,
                    count: count[b],
                    confidence: if count[b] > 0 {
                        confidence[b] / m
                    } else {
                        f64::NAN
                    },
                    accuracy: if count[b] > 0 {
                        correct[b] as f64 / m
                    } else {
                        f64::NAN
                    },
                }
            })
            .collect();
        Ok(ReliabilityDiagram { bins, windows: n })
    }

    /// The expected calibration error Σ_b (n_b/n)·|accuracy_b − confidence_b|.
    pub fn ece(&self) -> f64 {
        self.bins
            .iter()
            .filter(|b| b.count > 0)
            .map(|b| b.count as f64 / self.windows as f64 * (b.accuracy - b.confidence).abs())
            .sum()
    }

    /// The mean confidence over all windows.
    pub fn mean_confidence(&self) -> f64 {
        self.bins
            .iter()
            .filter(|b| b.count > 0)
            .map(|b| b.confidence * b.count as f64)
            .sum::<f64>()
            / self.windows as f64
    }

    /// The fraction of windows whose argmax is the label.
    pub fn accuracy(&self) -> f64 {
        self.bins
            .iter()
            .filter(|b| b.count > 0)
            .map(|b| b.accuracy * b.count as f64)
            .sum::<f64>()
            / self.windows as f64
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The oracle: for each bin, scan every window and keep those whose
    /// confidence lies in [lower, upper) (the last bin also takes 1.0).
    fn oracle_ece(posteriors: &[f64], k: usize, labels: &[u32], bins: usize) -> f64 {
        let n = labels.len();
        let mut ece = 0.0;
        for b in 0..bins {
            let (lo, hi) = (b as f64 / bins as f64, (b + 1) as f64 / bins as f64);
            let mut members = vec![];
            for i in 0..n {
                let row = &posteriors[i * k..(i + 1) * k];
                let c = row.iter().copied().fold(f64::MIN, f64::max);
                let arg = row.iter().position(|&p| p == c).unwrap();
                if (c >= lo && c < hi) || (b == bins - 1 && c >= hi) {
                    members.push((c, arg == labels[i] as usize));
                }
            }
            if !members.is_empty() {
                let m = members.len() as f64;
                let conf = members.iter().map(|x| x.0).sum::<f64>() / m;
                let acc = members.iter().filter(|x| x.1).count() as f64 / m;
                ece += m / n as f64 * (acc - conf).abs();
            }
        }
        ece
    }

    #[test]
    fn equals_the_oracle_on_pseudo_random_posteriors() {
        let k = 3;
        let mut state = 12345u64;
        let mut next = || {
            // SplitMix64: deterministic test data without a dependency.
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 500;
        let mut post = vec![];
        let mut labels = vec![];
        for i in 0..n {
            let raw: Vec<f64> = (0..k).map(|_| next().powi(3)).collect();
            let s: f64 = raw.iter().sum();
            post.extend(raw.iter().map(|r| r / s));
            labels.push((i % k) as u32);
        }
        // Include an exact 1.0 (last bin, closed) and a tie (lowest index).
        post.extend([1.0, 0.0, 0.0, 0.5, 0.5, 0.0]);
        labels.extend([0, 1]);
        for bins in [1, 2, 15, 40] {
            let r = ReliabilityDiagram::new(&post, k, &labels, bins).unwrap();
            let e = oracle_ece(&post, k, &labels, bins);
            assert!((r.ece() - e).abs() < 1e-12, "{bins}: {} vs {e}", r.ece());
            assert_eq!(r.bins.iter().map(|b| b.count).sum::<usize>(), n + 2);
        }
        let r = ReliabilityDiagram::new(&post, k, &labels, 15).unwrap();
        assert!(r.bins[14].count >= 1, "the exact 1.0 is in the last bin");
        assert_eq!(r.bins.len(), 15);
    }

    #[test]
    fn a_calibrated_bin_has_no_gap_and_an_overconfident_one_does() {
        // Ten windows at 0.7: seven right is calibrated, ten right is not.
        let mut post = vec![];
        for _ in 0..10 {
            post.extend([0.7, 0.3]);
        }
        let seven: Vec<u32> = (0..10).map(|i| u32::from(i >= 7)).collect();
        let r = ReliabilityDiagram::new(&post, 2, &seven, 15).unwrap();
        assert!(r.ece().abs() < 1e-12, "{}", r.ece());
        assert!((r.accuracy() - 0.7).abs() < 1e-12);
        assert!((r.mean_confidence() - 0.7).abs() < 1e-12);
        let r = ReliabilityDiagram::new(&post, 2, &[0; 10], 15).unwrap();
        assert!((r.ece() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn bad_input_is_named() {
        let what = |r: Result<ReliabilityDiagram, MetricsError>| match r {
            Err(MetricsError::InvalidCalibrationInput { what, index, .. }) => (what, index),
            other => panic!("{other:?}"),
        };
        assert_eq!(
            what(ReliabilityDiagram::new(&[0.5, 0.5], 2, &[0], 0)),
            ("bins", 0)
        );
        assert_eq!(
            what(ReliabilityDiagram::new(
                &[0.5, 0.5, 0.5, f64::NAN],
                2,
                &[0, 0],
                15
            )),
            ("posterior", 1)
        );
        assert_eq!(
            what(ReliabilityDiagram::new(&[0.5, 0.5], 2, &[2], 15)),
            ("label", 0)
        );
        assert!(matches!(
            ReliabilityDiagram::new(&[], 2, &[], 15),
            Err(MetricsError::Empty)
        ));
        assert!(matches!(
            ReliabilityDiagram::new(&[0.5], 2, &[0], 15),
            Err(MetricsError::LengthMismatch { .. })
        ));
        let e = what(ReliabilityDiagram::new(&[0.5, 0.5], 0, &[0], 15));
        assert_eq!(e, ("n_classes", 0));
    }
}
