//! [`Posterior`]: a classifier posterior that is known to be a distribution,
//! and [`Posteriors`], a matrix of them checked once.
//!
//! The filter needs `k` finite, non-negative entries summing to 1 within a
//! tolerance (default [`DEFAULT_SUM_TOLERANCE`](super::DEFAULT_SUM_TOLERANCE)
//! = 1e-6; the classifiers write posteriors normalised in log space, so
//! their sums are within a few ulp of 1). That is checked once, where the
//! posterior is made (the engine, after the classifier writes it; batch code,
//! once per matrix), and the value carries the check with it: the filter and
//! the selection's 70 candidate filters per path do not check every step
//! again.

use super::FilterError;
use super::params::{check_n_classes, check_sum_tolerance};

/// A checked view of one classifier posterior: `n_classes` finite,
/// non-negative entries whose sum is within [`Posterior::tolerance`] of 1.
/// Class `i` is entry `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Posterior<'a> {
    values: &'a [f64],
    tolerance: f64,
}

impl<'a> Posterior<'a> {
    /// Checks `values` as a posterior over `n_classes` classes.
    ///
    /// # Errors
    ///
    /// [`FilterError::InvalidParameter`] for `n_classes` outside
    /// 2..=[`MAX_CLASSES`](super::MAX_CLASSES) or a `tolerance` outside
    /// (0, 1); otherwise as [`check_posterior`].
    pub fn new(values: &'a [f64], n_classes: usize, tolerance: f64) -> Result<Self, FilterError> {
        check_n_classes(n_classes)?;
        check_sum_tolerance(tolerance)?;
        check_posterior(values, n_classes, tolerance)?;
        Ok(Posterior { values, tolerance })
    }

    /// The probabilities, one per class.
    pub fn values(&self) -> &'a [f64] {
        self.values
    }

    /// Number of classes k.
    pub fn n_classes(&self) -> usize {
        self.values.len()
    }

    /// The tolerance on |Σ − 1| it was checked with.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }
}

/// A row-major `n × k` matrix of classifier posteriors, every row checked
/// once at construction (see [`Posterior`]); rows are handed out without a
/// check. `S` is the storage: a borrowed slice or an owned `Vec<f64>`.
#[derive(Debug, Clone, PartialEq)]
pub struct Posteriors<S = Vec<f64>> {
    values: S,
    n_classes: usize,
    tolerance: f64,
}

impl<S: AsRef<[f64]>> Posteriors<S> {
    /// Checks every row of `values` (`n × n_classes`, row-major).
    ///
    /// # Errors
    ///
    /// [`FilterError::InvalidParameter`] for a bad `n_classes` or
    /// `tolerance`; [`FilterError::LengthMismatch`] if the length is not a
    /// multiple of `n_classes`; [`FilterError::AtWindow`] naming the first
    /// row that is not a distribution.
    pub fn new(values: S, n_classes: usize, tolerance: f64) -> Result<Self, FilterError> {
        check_n_classes(n_classes)?;
        check_sum_tolerance(tolerance)?;
        let v = values.as_ref();
        if !v.len().is_multiple_of(n_classes) {
            return Err(FilterError::LengthMismatch {
                what: "posteriors",
                got: v.len(),
                expected: v.len().next_multiple_of(n_classes),
            });
        }
        for (window, row) in v.chunks_exact(n_classes).enumerate() {
            check_posterior(row, n_classes, tolerance).map_err(|e| e.at_window(window))?;
        }
        Ok(Posteriors {
            values,
            n_classes,
            tolerance,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.values.as_ref().len() / self.n_classes
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.values.as_ref().is_empty()
    }

    /// Number of classes k.
    pub fn n_classes(&self) -> usize {
        self.n_classes
    }

    /// Row `i`, if there is one.
    #[inline]
    pub fn get(&self, i: usize) -> Option<Posterior<'_>> {
        let k = self.n_classes;
        let values = self.values.as_ref().get(i * k..(i + 1) * k)?;
        Some(Posterior {
            values,
            tolerance: self.tolerance,
        })
    }

    /// Every value, row-major.
    pub fn as_slice(&self) -> &[f64] {
        self.values.as_ref()
    }
}

/// Checks a classifier posterior: `n_classes` finite, non-negative entries whose
/// sum is within `tolerance` of 1.
///
/// # Errors
///
/// [`FilterError::PosteriorLength`], [`FilterError::NonFinitePosterior`],
/// [`FilterError::NegativePosterior`] or [`FilterError::NotNormalised`].
pub fn check_posterior(
    posterior: &[f64],
    n_classes: usize,
    tolerance: f64,
) -> Result<(), FilterError> {
    if posterior.len() != n_classes {
        return Err(FilterError::PosteriorLength {
            got: posterior.len(),
            expected: n_classes,
        });
    }
    let mut sum = 0.0;
    for (index, &value) in posterior.iter().enumerate() {
        if !value.is_finite() {
            return Err(FilterError::NonFinitePosterior { index, value });
        }
        if value < 0.0 {
            return Err(FilterError::NegativePosterior { index, value });
        }
        sum += value;
    }
    if (sum - 1.0).abs() > tolerance {
        return Err(FilterError::NotNormalised { sum, tolerance });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bayes_filter::DEFAULT_SUM_TOLERANCE;

    #[test]
    fn a_posterior_is_checked_once() {
        let p = Posterior::new(&[0.2, 0.8], 2, DEFAULT_SUM_TOLERANCE).unwrap();
        assert_eq!((p.values(), p.n_classes()), (&[0.2, 0.8][..], 2));
        assert!(matches!(
            Posterior::new(&[0.2, 0.8], 3, 1e-6),
            Err(FilterError::PosteriorLength {
                got: 2,
                expected: 3
            })
        ));
        assert!(matches!(
            Posterior::new(&[0.5, 0.6], 2, 1e-6),
            Err(FilterError::NotNormalised { .. })
        ));
        assert!(matches!(
            Posterior::new(&[f64::NAN, 1.0], 2, 1e-6),
            Err(FilterError::NonFinitePosterior { index: 0, .. })
        ));
        assert!(matches!(
            Posterior::new(&[1.5, -0.5], 2, 1e-6),
            Err(FilterError::NegativePosterior { index: 1, .. })
        ));
        assert!(matches!(
            Posterior::new(&[1.0], 1, 1e-6),
            Err(FilterError::InvalidParameter {
                field: "n_classes",
                ..
            })
        ));
        assert!(matches!(
            Posterior::new(&[0.5, 0.5], 2, 0.0),
            Err(FilterError::InvalidParameter {
                field: "sum_tolerance",
                ..
            })
        ));
    }

    #[test]
    fn a_matrix_names_its_bad_row() {
        let m = Posteriors::new(vec![0.5, 0.5, 0.9, 0.1], 2, 1e-6).unwrap();
        assert_eq!((m.len(), m.n_classes(), m.is_empty()), (2, 2, false));
        assert_eq!(m.get(1).unwrap().values(), &[0.9, 0.1]);
        assert!(m.get(2).is_none());
        let bad = [0.5, 0.5, 0.9, 0.2];
        let err = Posteriors::new(&bad[..], 2, 1e-6).unwrap_err();
        assert!(
            matches!(err, FilterError::AtWindow { window: 1, .. }),
            "{err}"
        );
        assert!(matches!(
            Posteriors::new(&bad[..3], 2, 1e-6),
            Err(FilterError::LengthMismatch { got: 3, .. })
        ));
    }
}
