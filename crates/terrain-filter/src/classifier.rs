//! The interface every posterior classifier implements (ALGORITHMS.md §2).
//!
//! A classifier is fitted on a [`TrainingSet`] (z-scored features, labels, and
//! the run of each row for any internal split that must not leak, A5), with
//! validated parameters and a seed; it then writes the class posterior of one
//! window into a caller buffer without allocating
//! ([`PosteriorClassifier::posterior`]), or of many rows in parallel
//! ([`PosteriorClassifier::predict_batch`]).

use rayon::prelude::*;
use terrain_dsp::log_space::{log_normalize, normalize};

use terrain_math::CheckError;

use crate::error::{ClassifierError, check_finite, check_len};

/// Training data: a row-major `n × dim` matrix of finite features, one label per
/// row (`< n_classes`), and the group (run) of each row.
#[derive(Debug, Clone, Copy)]
pub struct TrainingSet<'a> {
    x: &'a [f64],
    dim: usize,
    y: &'a [u32],
    groups: &'a [u32],
    n_classes: usize,
}

impl<'a> TrainingSet<'a> {
    /// Checks shapes, finiteness and labels. Every class must have at least one row.
    pub fn new(
        x: &'a [f64],
        dim: usize,
        y: &'a [u32],
        groups: &'a [u32],
        n_classes: usize,
    ) -> Result<Self, ClassifierError> {
        check_shape(dim, n_classes)?;
        check_len("feature matrix", x.len(), y.len() * dim)?;
        check_len("groups", groups.len(), y.len())?;
        check_finite("feature matrix", x, dim)?;
        let mut counts = vec![0usize; n_classes];
        for (row, &label) in y.iter().enumerate() {
            match counts.get_mut(label as usize) {
                Some(c) => *c += 1,
                None => {
                    return Err(ClassifierError::BadLabel {
                        row,
                        label,
                        n_classes,
                    });
                }
            }
        }
        if let Some(class) = counts.iter().position(|&c| c == 0) {
            return Err(ClassifierError::TooFewRows {
                class,
                got: 0,
                needed: 1,
            });
        }
        Ok(TrainingSet {
            x,
            dim,
            y,
            groups,
            n_classes,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// Whether there are no rows (never true for a validated set).
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    /// Feature dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of classes.
    pub fn n_classes(&self) -> usize {
        self.n_classes
    }

    /// The feature matrix, row-major.
    pub fn x(&self) -> &'a [f64] {
        self.x
    }

    /// Row `i`.
    ///
    /// # Panics
    /// If `i >= self.len()` (a caller bug).
    pub fn row(&self, i: usize) -> &'a [f64] {
        &self.x[i * self.dim..(i + 1) * self.dim]
    }

    /// Labels.
    pub fn y(&self) -> &'a [u32] {
        self.y
    }

    /// Group (run) of each row.
    pub fn groups(&self) -> &'a [u32] {
        self.groups
    }

    /// Rows per class.
    pub fn class_counts(&self) -> Vec<usize> {
        let mut c = vec![0; self.n_classes];
        for &l in self.y {
            c[l as usize] += 1;
        }
        c
    }
}

/// What the classifier methods return: the value, or the error that names
/// what was wrong.
pub type ClassifierResult<T> = Result<T, ClassifierError>;

/// A fitted classifier that outputs class posteriors.
pub trait PosteriorClassifier: Send + Sync {
    /// Number of classes k.
    fn n_classes(&self) -> usize;

    /// Feature dimension d.
    fn dim(&self) -> usize;

    /// Length of the scratch buffer [`PosteriorClassifier::posterior`] needs.
    fn scratch_len(&self) -> usize {
        0
    }

    /// Writes `p(c = j | x)` for `j = 0..k` into `out` (non-negative, summing to 1),
    /// using `scratch` (length [`PosteriorClassifier::scratch_len`]) for
    /// intermediate values. Must not allocate.
    fn posterior(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) -> ClassifierResult<()>;

    /// Posteriors of every row of a row-major `n × d` matrix, `n × k` row-major,
    /// computed in parallel.
    fn predict_batch(&self, x: &[f64]) -> Result<Vec<f64>, ClassifierError> {
        let (d, k) = (self.dim(), self.n_classes());
        if d == 0 || !x.len().is_multiple_of(d) {
            return Err(CheckError::Length {
                what: "feature matrix",
                got: x.len(),
                expected: x.len() / d.max(1) * d,
            }
            .into());
        }
        let n = x.len() / d;
        let mut out = vec![0.0; n * k];
        out.par_chunks_mut(k * 256)
            .zip(x.par_chunks(d * 256))
            .try_for_each(|(o, rows)| {
                let mut scratch = vec![0.0; self.scratch_len()];
                for (oi, xi) in o.chunks_exact_mut(k).zip(rows.chunks_exact(d)) {
                    self.posterior(xi, &mut scratch, oi)?;
                }
                Ok::<(), ClassifierError>(())
            })?;
        Ok(out)
    }
}

/// Fitting: a classifier type, its parameters and a seed give a fitted model.
pub trait Fit: Sized {
    /// The validated hyper-parameters.
    type Params;

    /// Fits on `data`. Randomised methods draw only from `seed`, so the same
    /// inputs give the same model bit for bit.
    fn fit(data: &TrainingSet<'_>, params: &Self::Params, seed: u64) -> ClassifierResult<Self>;
}

/// Checks the shape every training set and fitted model has: at least one
/// feature and at least two classes.
pub fn check_shape(dim: usize, n_classes: usize) -> ClassifierResult<()> {
    if dim == 0 {
        return Err(crate::error::invalid("dim", 0, "at least one feature"));
    }
    if n_classes < 2 {
        return Err(crate::error::invalid(
            "n_classes",
            n_classes,
            "at least 2 classes",
        ));
    }
    Ok(())
}

/// Checks that every label of `y` is below `n_classes`; the error names the
/// first row that is not.
pub(crate) fn check_labels(y: &[u32], n_classes: usize) -> ClassifierResult<()> {
    match y.iter().position(|&l| l as usize >= n_classes) {
        Some(row) => Err(ClassifierError::BadLabel {
            row,
            label: y[row],
            n_classes,
        }),
        None => Ok(()),
    }
}

/// Checks a row handed to [`PosteriorClassifier::posterior`]: the row as in
/// [`check_row`], and `out` of length k.
pub fn check_input(
    c: &dyn PosteriorClassifier,
    x: &[f64],
    scratch: &[f64],
    out: &[f64],
) -> Result<(), ClassifierError> {
    check_len("posterior output", out.len(), c.n_classes())?;
    check_row(c, x, scratch)
}

/// Checks a row handed to any per-row method of `c` (the posterior, or a
/// classifier's own read-outs such as the SVM's decision values): length d,
/// finite values, and scratch of at least [`PosteriorClassifier::scratch_len`].
pub fn check_row(c: &dyn PosteriorClassifier, x: &[f64], scratch: &[f64]) -> ClassifierResult<()> {
    check_len("feature row", x.len(), c.dim())?;
    if scratch.len() < c.scratch_len() {
        return Err(CheckError::Length {
            what: "scratch",
            got: scratch.len(),
            expected: c.scratch_len(),
        }
        .into());
    }
    check_finite("feature row", x, 1)?;
    Ok(())
}

/// Turns the log-scores in `out` into the posterior in place: a softmax
/// through [`log_normalize`], then one division by the sum. `what` names the
/// classifier in the error.
///
/// `exp(v − z)` carries the rounding of z, about |z|·ε (−1e5 and more for a
/// PNN at σ = 1e-3): a common factor, which the division removes, so the
/// posterior sums to 1 within k ulps.
///
/// # Errors
/// [`ClassifierError::Numerical`] if the log-normaliser is not finite (every
/// score `-inf`, or a NaN); `out` is then uniform.
pub fn posterior_from_log_scores(out: &mut [f64], what: &'static str) -> ClassifierResult<()> {
    let z = log_normalize(out);
    if !z.is_finite() {
        return Err(ClassifierError::Numerical {
            what,
            detail: format!("log-normaliser is {z}"),
        });
    }
    normalize(out);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_checked_against_the_class_count() {
        assert!(check_labels(&[0, 2, 1], 3).is_ok());
        assert!(check_labels(&[], 2).is_ok());
        assert_eq!(
            check_labels(&[0, 1, 3, 5], 3),
            Err(ClassifierError::BadLabel {
                row: 2,
                label: 3,
                n_classes: 3
            })
        );
    }

    #[test]
    fn training_sets_are_validated() {
        let x = [0.0, 1.0, 2.0, 3.0];
        assert!(TrainingSet::new(&x, 2, &[0, 1], &[0, 1], 2).is_ok());
        assert!(matches!(
            TrainingSet::new(&x, 2, &[0, 2], &[0, 1], 2),
            Err(ClassifierError::BadLabel {
                row: 1,
                label: 2,
                ..
            })
        ));
        assert!(matches!(
            TrainingSet::new(&x, 2, &[0, 0], &[0, 1], 2),
            Err(ClassifierError::TooFewRows { class: 1, .. })
        ));
        assert!(TrainingSet::new(&x, 3, &[0, 1], &[0, 1], 2).is_err());
        assert!(TrainingSet::new(&x, 2, &[0, 1], &[0], 2).is_err());
        assert!(TrainingSet::new(&x, 2, &[0, 1], &[0, 1], 1).is_err());
        assert!(TrainingSet::new(&[0.0, f64::NAN], 1, &[0, 1], &[0, 1], 2).is_err());
        assert!(TrainingSet::new(&x, 0, &[0, 1], &[0, 1], 2).is_err());
    }

    /// A stand-in model of shape d = 2, k = 3 with 1 scratch value.
    struct Shape;

    impl PosteriorClassifier for Shape {
        fn n_classes(&self) -> usize {
            3
        }

        fn dim(&self) -> usize {
            2
        }

        fn scratch_len(&self) -> usize {
            1
        }

        fn posterior(
            &self,
            x: &[f64],
            scratch: &mut [f64],
            out: &mut [f64],
        ) -> ClassifierResult<()> {
            check_input(self, x, scratch, out)?;
            out.fill(1.0 / 3.0);
            Ok(())
        }
    }

    #[test]
    fn rows_and_outputs_are_checked() {
        let (mut scratch, mut out) = ([0.0], [0.0; 3]);
        assert!(Shape.posterior(&[0.0, 1.0], &mut scratch, &mut out).is_ok());
        assert!(matches!(
            check_row(&Shape, &[0.0], &scratch),
            Err(ClassifierError::Check(CheckError::Length {
                got: 1,
                expected: 2,
                ..
            }))
        ));
        assert!(matches!(
            check_row(&Shape, &[0.0, 1.0], &[]),
            Err(ClassifierError::Check(CheckError::Length {
                what: "scratch",
                got: 0,
                expected: 1
            }))
        ));
        assert!(matches!(
            check_row(&Shape, &[0.0, f64::NAN], &scratch),
            Err(ClassifierError::Check(CheckError::NonFinite {
                index: 1,
                ..
            }))
        ));
        assert!(matches!(
            check_input(&Shape, &[0.0, 1.0], &scratch, &out[..2]),
            Err(ClassifierError::Check(CheckError::Length {
                got: 2,
                expected: 3,
                ..
            }))
        ));
        assert!(check_shape(1, 2).is_ok());
        assert!(check_shape(0, 2).is_err() && check_shape(1, 1).is_err());
    }

    #[test]
    fn log_scores_become_a_softmax_or_an_error() {
        let mut out = [0.0, 2f64.ln(), f64::NEG_INFINITY];
        posterior_from_log_scores(&mut out, "test").unwrap();
        assert_eq!(out[2], 0.0);
        assert!((out[0] - 1.0 / 3.0).abs() <= 2.0 * f64::EPSILON);
        assert!((out[1] - 2.0 / 3.0).abs() <= 2.0 * f64::EPSILON);
        assert!((out.iter().sum::<f64>() - 1.0).abs() <= 3.0 * f64::EPSILON);
        let mut out = [f64::NEG_INFINITY; 3];
        assert!(matches!(
            posterior_from_log_scores(&mut out, "test"),
            Err(ClassifierError::Numerical { what: "test", .. })
        ));
        assert_eq!(out, [1.0 / 3.0; 3]);
    }
}
