//! Grid search with grouped cross-validation, scored by the average per-class
//! TPR of the pooled out-of-fold predictions (ALGORITHMS.md A12: the thesis's
//! quality measure, eq. 2.1). Grid points × folds run in parallel with rayon;
//! a caller-supplied callback reports progress (the binary draws a bar on a
//! terminal and stays quiet in a pipe).

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use terrain_dsp::log_space::argmax;
use terrain_eval::metrics::average_tpr;

use super::grouped_folds::Fold;
use crate::error::ClassifierError;

/// Out-of-fold posteriors of one grid point and their score.
#[derive(Debug, Clone, PartialEq)]
pub struct CvResult {
    /// Average per-class TPR of the argmax of the pooled out-of-fold posteriors.
    pub tpr: f64,
    /// `n × k` row-major out-of-fold posteriors (each row from the fold that held it out).
    pub posteriors: Vec<f64>,
}

/// Cross-validates one grid point: `fit_predict(train, test)` fits on the
/// training rows and returns `test.len() × k` posteriors of the test rows.
pub fn cross_validate<F>(
    folds: &[Fold],
    labels: &[u32],
    n_classes: usize,
    fit_predict: F,
) -> Result<CvResult, ClassifierError>
where
    F: Fn(&[usize], &[usize]) -> Result<Vec<f64>, ClassifierError> + Sync,
{
    let parts: Vec<Vec<f64>> = folds
        .par_iter()
        .map(|f| fit_predict(&f.train, &f.test))
        .collect::<Result<_, _>>()?;
    pool(folds, labels, n_classes, parts)
}

fn pool(
    folds: &[Fold],
    labels: &[u32],
    k: usize,
    parts: Vec<Vec<f64>>,
) -> Result<CvResult, ClassifierError> {
    let n = labels.len();
    let mut posteriors = vec![f64::NAN; n * k];
    for (f, p) in folds.iter().zip(parts) {
        crate::error::check_len("fold posteriors", p.len(), f.test.len() * k)?;
        for (&row, pr) in f.test.iter().zip(p.chunks_exact(k)) {
            posteriors[row * k..(row + 1) * k].copy_from_slice(pr);
        }
    }
    // Rows no fold tested (none with grouped_k_fold) are left out of the score.
    let mut truth = Vec::with_capacity(n);
    let mut pred = Vec::with_capacity(n);
    for (i, &l) in labels.iter().enumerate() {
        let row = &posteriors[i * k..(i + 1) * k];
        if row[0].is_finite() {
            truth.push(l);
            pred.push(argmax(row) as u32);
        }
    }
    let tpr = average_tpr(&truth, &pred).map_err(|e| ClassifierError::Numerical {
        what: "cross-validated TPR",
        detail: e.to_string(),
    })?;
    Ok(CvResult { tpr, posteriors })
}

/// The outcome of a grid search.
#[derive(Debug, Clone, PartialEq)]
pub struct GridSearchResult<P> {
    /// Every point with its cross-validated TPR, in grid order.
    pub scores: Vec<(P, f64)>,
    /// Index of the best point (highest TPR; ties to the first, A2).
    pub best: usize,
    /// The best point's out-of-fold results.
    pub best_cv: CvResult,
}

/// Evaluates every grid point by grouped CV, in parallel over points and folds.
/// `progress(done, total)` is called after each (point, fold) fit.
pub fn grid_search<P, F>(
    points: &[P],
    folds: &[Fold],
    labels: &[u32],
    n_classes: usize,
    fit_predict: F,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<GridSearchResult<P>, ClassifierError>
where
    P: Clone + Sync,
    F: Fn(&P, &[usize], &[usize]) -> Result<Vec<f64>, ClassifierError> + Sync,
{
    if points.is_empty() {
        return Err(crate::error::invalid(
            "grid",
            "[]",
            "at least one grid point",
        ));
    }
    let total = points.len() * folds.len();
    let done = AtomicUsize::new(0);
    let jobs: Vec<(usize, usize)> = (0..points.len())
        .flat_map(|p| (0..folds.len()).map(move |f| (p, f)))
        .collect();
    let parts: Vec<Vec<f64>> = jobs
        .par_iter()
        .map(|&(p, f)| {
            let r = fit_predict(&points[p], &folds[f].train, &folds[f].test);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            r
        })
        .collect::<Result<_, _>>()?;
    let mut parts = parts.into_iter();
    let mut results = Vec::with_capacity(points.len());
    for _ in points {
        let point_parts: Vec<Vec<f64>> = parts.by_ref().take(folds.len()).collect();
        results.push(pool(folds, labels, n_classes, point_parts)?);
    }
    let mut best = 0;
    for (i, r) in results.iter().enumerate() {
        if r.tpr > results[best].tpr {
            best = i;
        }
    }
    let scores = points
        .iter()
        .cloned()
        .zip(results.iter().map(|r| r.tpr))
        .collect();
    let best_cv = results.swap_remove(best);
    Ok(GridSearchResult {
        scores,
        best,
        best_cv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model_selection::grouped_k_fold;

    /// A "classifier" that thresholds feature 0 at the grid point.
    fn threshold_fit_predict(x: &[f64], t: f64, test: &[usize]) -> Vec<f64> {
        test.iter()
            .flat_map(|&i| if x[i] > t { [0.0, 1.0] } else { [1.0, 0.0] })
            .collect()
    }

    #[test]
    fn picks_the_point_that_separates_the_classes() {
        let runs: Vec<u32> = (0..60).map(|i| i / 6).collect();
        let labels: Vec<u32> = runs.iter().map(|r| r % 2).collect();
        let x: Vec<f64> = labels.iter().map(|&l| f64::from(l) * 2.0 + 0.5).collect();
        let folds = grouped_k_fold(&runs, &labels, &runs, 5, 3).unwrap();
        let points = [-10.0, 1.5, 10.0];
        let calls = AtomicUsize::new(0);
        let r = grid_search(
            &points,
            &folds,
            &labels,
            2,
            |t, _train, test| Ok(threshold_fit_predict(&x, *t, test)),
            &|_, total| {
                calls.fetch_add(1, Ordering::Relaxed);
                assert_eq!(total, 15);
            },
        )
        .unwrap();
        assert_eq!(r.best, 1);
        assert_eq!(r.scores[1].1, 1.0);
        assert_eq!(r.scores[0].1, 0.5);
        assert_eq!(calls.load(Ordering::Relaxed), 15);
        assert!(r.best_cv.posteriors.iter().all(|p| p.is_finite()));
    }

    #[test]
    fn wrong_sized_fold_output_is_an_error() {
        let runs: Vec<u32> = (0..10).collect();
        let labels: Vec<u32> = runs.iter().map(|r| r % 2).collect();
        let folds = grouped_k_fold(&runs, &labels, &runs, 2, 3).unwrap();
        let r = cross_validate(&folds, &labels, 2, |_, test| Ok(vec![0.5; test.len()]));
        assert!(r.is_err());
        let empty: [f64; 0] = [];
        assert!(grid_search(&empty, &folds, &labels, 2, |_, _, _| Ok(vec![]), &|_, _| {}).is_err());
    }
}
