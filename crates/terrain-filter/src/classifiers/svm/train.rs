//! Fitting: one binary C-SVC per class pair (in parallel over pairs), each with
//! its internal CV and Platt sigmoid, as LIBSVM's `svm_train` with
//! `probability = 1` does; then the model in LIBSVM's layout.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::folds::assign_folds;
use super::kernel::{KernelCache, rbf};
use super::model::{PairReport, Svm, SvmFitReport, SvmParts};
use super::params::SvmParams;
use super::platt::PlattSigmoid;
use super::smo::{self, SmoSettings};
use crate::classifier::{ClassifierResult, Fit, TrainingSet};
use crate::error::{ClassifierError, invalid};

/// One trained pair: y·α per pair row (class i rows first, then class j, each
/// in training order), ρ, the sigmoid.
struct PairFit {
    coef: Vec<f64>,
    rho: f64,
    sigmoid: PlattSigmoid,
    report: PairReport,
}

impl Fit for Svm {
    type Params = SvmParams;

    /// Trains the k(k−1)/2 machines (in parallel; each pair draws from its own
    /// ChaCha8 stream of `seed`, so the model does not depend on the thread
    /// count). Errors: invalid parameters; nothing else on a valid training set.
    fn fit(data: &TrainingSet<'_>, params: &SvmParams, seed: u64) -> ClassifierResult<Self> {
        params.validate()?;
        let (k, d) = (data.n_classes(), data.dim());
        let gamma = params.gamma.resolve(d);
        if !(gamma.is_finite() && gamma > 0.0) {
            return Err(invalid("gamma", gamma, "must be finite and > 0"));
        }
        let mut class_rows: Vec<Vec<u32>> = vec![Vec::new(); k];
        for (row, &label) in data.y().iter().enumerate() {
            class_rows[label as usize].push(row as u32);
        }
        let pairs: Vec<(usize, usize)> = (0..k)
            .flat_map(|i| (i + 1..k).map(move |j| (i, j)))
            .collect();
        let fits: Vec<PairFit> = pairs
            .par_iter()
            .enumerate()
            .map(|(p, &(i, j))| {
                fit_pair(
                    data,
                    &class_rows[i],
                    &class_rows[j],
                    [i as u32, j as u32],
                    gamma,
                    params,
                    seed,
                    p as u64,
                )
            })
            .collect::<Result<_, _>>()?;
        assemble(data, &class_rows, &pairs, fits, gamma, params)
    }
}

/// Trains pair (i, j): rows of i are the positive class.
#[allow(clippy::too_many_arguments)]
fn fit_pair(
    data: &TrainingSet<'_>,
    rows_i: &[u32],
    rows_j: &[u32],
    classes: [u32; 2],
    gamma: f64,
    params: &SvmParams,
    seed: u64,
    stream: u64,
) -> Result<PairFit, ClassifierError> {
    let d = data.dim();
    let rows: Vec<u32> = rows_i.iter().chain(rows_j).copied().collect();
    let n = rows.len();
    let mut x = Vec::with_capacity(n * d);
    for &r in &rows {
        x.extend_from_slice(data.row(r as usize));
    }
    let positive: Vec<bool> = (0..n).map(|t| t < rows_i.len()).collect();
    let y: Vec<f64> = positive
        .iter()
        .map(|&p| if p { 1.0 } else { -1.0 })
        .collect();
    let groups: Vec<u32> = rows.iter().map(|&r| data.groups()[r as usize]).collect();
    let settings = SmoSettings {
        c: params.c,
        tol: params.tol,
        shrinking: params.shrinking,
        max_iter: params.max_iter,
    };
    let mut cache = KernelCache::new(&x, d, gamma, params.cache_mb * 1024.0 * 1024.0);

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    let (folds, cv_split) = assign_folds(
        params.platt_folds,
        params.cv_folds,
        &positive,
        &groups,
        &mut rng,
    );
    let mut dec = vec![0.0; n];
    let (mut cv_iterations, mut cv_converged, mut cv_degenerate_folds) = (0, true, 0);
    let mut train: Vec<u32> = Vec::with_capacity(n);
    let mut y_train: Vec<f64> = Vec::with_capacity(n);
    for f in 0..params.cv_folds {
        train.clear();
        y_train.clear();
        let mut held_out = false;
        for t in 0..n {
            if folds[t] == f {
                held_out = true;
            } else {
                train.push(t as u32);
                y_train.push(y[t]);
            }
        }
        if !held_out {
            continue;
        }
        let n_pos = y_train.iter().filter(|&&v| v > 0.0).count();
        let n_neg = y_train.len() - n_pos;
        if n_pos == 0 || n_neg == 0 {
            // LIBSVM: a one-class training part predicts its class (±1), or 0
            // when empty.
            cv_degenerate_folds += 1;
            let v = if n_pos > 0 {
                1.0
            } else if n_neg > 0 {
                -1.0
            } else {
                0.0
            };
            (0..n).filter(|&t| folds[t] == f).for_each(|t| dec[t] = v);
            continue;
        }
        let sol = smo::solve(&mut cache, &train, &y_train, settings);
        cv_iterations += sol.iterations;
        cv_converged &= sol.converged;
        let svs: Vec<(usize, f64)> = sol
            .alpha
            .iter()
            .enumerate()
            .filter(|(_, a)| **a > 0.0)
            .map(|(t, a)| (train[t] as usize, a * y_train[t]))
            .collect();
        for h in (0..n).filter(|&t| folds[t] == f) {
            let xh = cache.point(h);
            let s: f64 = svs
                .iter()
                .map(|&(r, w)| w * rbf(gamma, cache.point(r), xh))
                .sum();
            dec[h] = s - sol.rho;
        }
    }
    let (sigmoid, platt) = PlattSigmoid::fit(&dec, &positive)?;

    let all: Vec<u32> = (0..n as u32).collect();
    let sol = smo::solve(&mut cache, &all, &y, settings);
    let coef: Vec<f64> = sol.alpha.iter().zip(&y).map(|(a, y)| a * y).collect();
    let report = PairReport {
        classes,
        rows: n,
        support_vectors: sol.alpha.iter().filter(|&&a| a > 0.0).count(),
        bounded_support_vectors: sol.alpha.iter().filter(|&&a| a >= params.c).count(),
        iterations: sol.iterations,
        converged: sol.converged,
        cv_split,
        cv_iterations,
        cv_converged,
        cv_degenerate_folds,
        platt,
        kernel_rows: cache.rows_computed(),
    };
    debug_assert_eq!(cache.len(), n);
    Ok(PairFit {
        coef,
        rho: sol.rho,
        sigmoid,
        report,
    })
}

/// The model in LIBSVM's layout: a training row is a support vector if it has a
/// non-zero coefficient in any pair; support vectors grouped by class.
fn assemble(
    data: &TrainingSet<'_>,
    class_rows: &[Vec<u32>],
    pairs: &[(usize, usize)],
    fits: Vec<PairFit>,
    gamma: f64,
    params: &SvmParams,
) -> Result<Svm, ClassifierError> {
    let (k, d, n) = (data.n_classes(), data.dim(), data.len());
    let mut is_sv = vec![false; n];
    for (&(i, j), fit) in pairs.iter().zip(&fits) {
        for (&row, &c) in class_rows[i].iter().chain(&class_rows[j]).zip(&fit.coef) {
            if c != 0.0 {
                is_sv[row as usize] = true;
            }
        }
    }
    const NOT_SV: u32 = u32::MAX;
    let mut position = vec![NOT_SV; n];
    let mut sv_start = Vec::with_capacity(k + 1);
    let mut support_indices = Vec::new();
    for rows in class_rows {
        sv_start.push(support_indices.len());
        for &row in rows {
            if is_sv[row as usize] {
                position[row as usize] = support_indices.len() as u32;
                support_indices.push(row);
            }
        }
    }
    sv_start.push(support_indices.len());
    let n_sv = support_indices.len();
    let mut support_vectors = Vec::with_capacity(n_sv * d);
    for &row in &support_indices {
        support_vectors.extend_from_slice(data.row(row as usize));
    }
    let mut dual_coef = vec![0.0; (k - 1) * n_sv];
    for (&(i, j), fit) in pairs.iter().zip(&fits) {
        let (ci, cj) = fit.coef.split_at(class_rows[i].len());
        for (&row, &c) in class_rows[i].iter().zip(ci) {
            if c != 0.0 {
                dual_coef[(j - 1) * n_sv + position[row as usize] as usize] = c;
            }
        }
        for (&row, &c) in class_rows[j].iter().zip(cj) {
            if c != 0.0 {
                dual_coef[i * n_sv + position[row as usize] as usize] = c;
            }
        }
    }
    let rho = fits.iter().map(|f| f.rho).collect();
    let sigmoids = fits.iter().map(|f| f.sigmoid).collect();
    let report = SvmFitReport {
        pairs: fits.into_iter().map(|f| f.report).collect(),
    };
    Svm::from_parts(SvmParts {
        n_classes: k,
        dim: d,
        gamma,
        coupling: params.coupling,
        sv_start,
        support_vectors,
        support_indices,
        dual_coef,
        rho,
        sigmoids,
        report,
    })
}
