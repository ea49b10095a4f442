//! [`Posteriors`]: n rows of probability distributions over k components.
//!
//! STYLE.md §9: a posterior is a type whose constructor normalises. Every public
//! constructor goes through `terrain_dsp::log_space`; the algorithms of this
//! crate build their outputs from rows they normalised with the same helpers.

use terrain_dsp::log_space;
use terrain_math::CheckError;

use crate::error::{ClusterError, invalid};

/// Row-major `n × k` probabilities; every row sums to 1 (to rounding).
///
/// Used for GMM responsibilities, the MRF posteriors p and q, and the MRF's
/// per-window priors π_i and auxiliary distributions s_i, which are the same
/// kind of object.
#[derive(Debug, Clone, PartialEq)]
pub struct Posteriors {
    k: usize,
    values: Vec<f64>,
}

impl Posteriors {
    /// From unnormalised log-scores (row-major `n × k`): each row becomes
    /// `softmax(row)` through [`log_space::log_normalize`]. Returns the rows'
    /// log-normalisers `ln Σ_j exp(score_ij)` too. A row whose scores are all
    /// `-inf` becomes uniform and reports `-inf`.
    pub fn from_log_scores(
        mut scores: Vec<f64>,
        k: usize,
    ) -> Result<(Self, Vec<f64>), ClusterError> {
        check_shape(&scores, k)?;
        if let Some(i) = scores
            .iter()
            .position(|v| v.is_nan() || *v == f64::INFINITY)
        {
            return Err(ClusterError::Check(CheckError::NonFinite {
                what: "log-scores",
                index: i,
                width: k,
                value: scores[i],
            }));
        }
        let norms = scores
            .chunks_exact_mut(k)
            .map(log_space::log_normalize)
            .collect();
        Ok((Self { k, values: scores }, norms))
    }

    /// From non-negative weights (row-major `n × k`): each row is scaled to sum
    /// to 1 through [`log_space::normalize`]; an all-zero row becomes uniform.
    pub fn from_weights(mut weights: Vec<f64>, k: usize) -> Result<Self, ClusterError> {
        check_shape(&weights, k)?;
        if let Some(i) = weights.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(ClusterError::Check(CheckError::NonFinite {
                what: "weights (must be finite and ≥ 0)",
                index: i,
                width: k,
                value: weights[i],
            }));
        }
        for row in weights.chunks_exact_mut(k) {
            log_space::normalize(row);
        }
        Ok(Self { k, values: weights })
    }

    /// n copies of one distribution `row` (normalised first), e.g. the GMM
    /// weights as the MRF's initial per-window priors (§6.4.1).
    pub fn repeat_row(row: &[f64], n: usize) -> Result<Self, ClusterError> {
        let p = Self::from_weights(row.to_vec(), row.len())?;
        Ok(Self {
            k: row.len(),
            values: p.values.repeat(n),
        })
    }

    /// Rows that the caller has just normalised with `log_space` helpers.
    pub(crate) fn from_normalised(values: Vec<f64>, k: usize) -> Self {
        debug_assert!(k > 0 && values.len().is_multiple_of(k));
        Self { k, values }
    }

    /// Number of components k.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Number of rows n.
    pub fn len(&self) -> usize {
        self.values.len() / self.k
    }

    /// `true` if there are no rows.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Row i, length k.
    ///
    /// # Panics
    /// If `i ≥ n` (a caller bug).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.k..(i + 1) * self.k]
    }

    /// Iterator over the rows.
    pub fn rows(&self) -> std::slice::ChunksExact<'_, f64> {
        self.values.chunks_exact(self.k)
    }

    /// All values, row-major `n × k`.
    pub fn as_slice(&self) -> &[f64] {
        &self.values
    }

    /// The values, row-major `n × k`.
    pub fn into_vec(self) -> Vec<f64> {
        self.values
    }

    /// Hard labels: argmax of each row, ties to the lowest index (A2).
    pub fn labels(&self) -> Vec<u32> {
        self.rows().map(|r| log_space::argmax(r) as u32).collect()
    }

    /// Σ_i p_ij for each component j.
    pub fn column_sums(&self) -> Vec<f64> {
        let mut s = vec![0.0; self.k];
        for r in self.rows() {
            s.iter_mut().zip(r).for_each(|(a, b)| *a += b);
        }
        s
    }
}

fn check_shape(values: &[f64], k: usize) -> Result<(), ClusterError> {
    if k == 0 {
        return Err(invalid("k", 0, "must be at least 1"));
    }
    if !values.len().is_multiple_of(k) {
        return Err(ClusterError::Check(CheckError::Length {
            what: "posterior matrix",
            got: values.len(),
            expected: (values.len() / k + 1) * k,
        }));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructors_normalise() {
        let (p, z) = Posteriors::from_log_scores(vec![0.0, 0.0, 1000.0, 1000.0], 2).unwrap();
        assert_eq!(p.row(0), &[0.5, 0.5]);
        assert!((z[1] - (1000.0 + 2f64.ln())).abs() < 1e-12);
        let p = Posteriors::from_weights(vec![1.0, 3.0, 0.0, 0.0], 2).unwrap();
        assert_eq!(p.row(0), &[0.25, 0.75]);
        assert_eq!(p.row(1), &[0.5, 0.5]);
        assert_eq!(p.labels(), vec![1, 0]);
        assert_eq!(p.column_sums(), vec![0.75, 1.25]);
        let r = Posteriors::repeat_row(&[2.0, 2.0], 3).unwrap();
        assert_eq!(r.len(), 3);
        assert_eq!(r.row(2), &[0.5, 0.5]);
    }

    #[test]
    fn bad_input() {
        assert!(Posteriors::from_weights(vec![1.0, -1.0], 2).is_err());
        assert!(Posteriors::from_weights(vec![1.0, 1.0, 1.0], 2).is_err());
        assert!(Posteriors::from_weights(vec![1.0], 0).is_err());
        assert!(Posteriors::from_log_scores(vec![f64::NAN, 0.0], 2).is_err());
        let (p, z) = Posteriors::from_log_scores(vec![f64::NEG_INFINITY; 2], 2).unwrap();
        assert_eq!(p.row(0), &[0.5, 0.5]);
        assert_eq!(z[0], f64::NEG_INFINITY);
    }
}
