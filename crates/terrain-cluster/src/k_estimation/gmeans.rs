//! g-means (Hamerly & Elkan 2003; ALGORITHMS.md §9.3, dissertation §9.2.3):
//!
//! ```text
//! centres = [mean(X)]
//! loop:
//!     k-means on X from the centres
//!     for each cluster j (skip if n_j < 25, A47):
//!         s = unit leading eigenvector of cov(cluster j), λ its eigenvalue
//!         c± = c_j ± s·√(2λ/π)                        (E42: s, not the projection v)
//!         2-means on cluster j from c± → c1, c2
//!         v = c1 − c2;  y = X_j v / ‖v‖²;  z = (y − ȳ)/sd(y, ddof = 1)
//!         A² = −n − (1/n) Σ_i (2i−1)[ln Φ(z_(i)) + ln(1 − Φ(z_(n+1−i)))]
//!         A*² = A²·(1 + 4/n − 25/n²)
//!         A*² > 1.8692 (α = 1e-4): replace c_j by c1, c2
//!     stop when nothing splits (or k_max is reached: the largest A*² first)
//! ```
//!
//! Φ is clamped to [1e-16, 1 − 1e-16] (in the log domain; irrelevant for
//! |z| < 8). The critical value 1.8692 of A*² at α = 1e-4 is smile's
//! (`GMeans.java`) and Hamerly's. λ and s come from `terrain_dsp::Pca` of the
//! cluster (ML covariance, 1/n_j). The final partition is g-means's own
//! k-means clustering (§9.4.1).

use rayon::prelude::*;
use terrain_dsp::Pca;
use terrain_math::CheckError;

use super::error::{KError, check_matrix, invalid};
use super::splitting::{kmeans_from, split_rounds};
use super::xmeans::MIN_SPLIT_SIZE;
use crate::{KMeans, defaults};

/// The A*² critical value at α = 1e-4 (Hamerly & Elkan; smile `GMeans.java`).
pub const CRITICAL_VALUE_1E4: f64 = 1.8692;

const CDF_CLAMP: f64 = 1e-16;

/// Φ(z), the standard normal CDF, as 0.5·erfc(−z/√2).
pub fn normal_cdf(z: f64) -> f64 {
    0.5 * libm::erfc(-z / std::f64::consts::SQRT_2)
}

/// The Anderson–Darling normality statistic A² of `values` (mean and sd with
/// ddof = 1 estimated from them), as `scipy.stats.anderson(values, "norm")
/// .statistic` computes it.
///
/// Errors: fewer than 2 values, a non-finite value, or zero spread.
pub fn anderson_darling(values: &[f64]) -> Result<f64, KError> {
    let n = values.len();
    if n < 2 {
        return Err(KError::Check(CheckError::TooFewRows {
            what: "Anderson–Darling",
            got: n,
            needed: 2,
        }));
    }
    check_matrix(values, 1)?;
    let mut y = values.to_vec();
    y.sort_by(f64::total_cmp);
    let nf = n as f64;
    let mean = y.iter().sum::<f64>() / nf;
    let sd = (y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (nf - 1.0)).sqrt();
    if sd.is_nan() || sd <= 0.0 {
        return Err(KError::Check(CheckError::TooFewRows {
            what: "Anderson–Darling (distinct values)",
            got: 1,
            needed: 2,
        }));
    }
    let (lo, hi) = (CDF_CLAMP.ln(), (-CDF_CLAMP).ln_1p());
    // ln Φ(z) and ln(1 − Φ(z)) = ln Φ(−z), each through erfc (no cancellation).
    let log_cdf = |z: f64| normal_cdf(z).ln().clamp(lo, hi);
    let z: Vec<f64> = y.iter().map(|v| (v - mean) / sd).collect();
    let s: f64 = (0..n)
        .map(|i| (2.0 * i as f64 + 1.0) * (log_cdf(z[i]) + log_cdf(-z[n - 1 - i])))
        .sum();
    Ok(-nf - s / nf)
}

/// A*² = A²·(1 + 4/n − 25/n²), the small-sample correction g-means tests.
pub fn anderson_darling_corrected(values: &[f64]) -> Result<f64, KError> {
    let n = values.len() as f64;
    Ok(anderson_darling(values)? * (1.0 + 4.0 / n - 25.0 / (n * n)))
}

/// Parameters of [`GMeans::fit`]. Defaults: critical value 1.8692 (α = 1e-4),
/// clusters of at least 25 rows tested, k-means cap 300.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GMeansParams {
    /// Split when A*² exceeds this, > 0.
    pub critical_value: f64,
    /// Smallest cluster that is tested, ≥ 8 (the test needs a sample).
    pub min_split_size: usize,
    /// Iteration cap of every k-means run, ≥ 1.
    pub kmeans_max_iter: usize,
}

impl Default for GMeansParams {
    fn default() -> Self {
        Self {
            critical_value: CRITICAL_VALUE_1E4,
            min_split_size: MIN_SPLIT_SIZE,
            kmeans_max_iter: defaults::KMEANS_MAX_ITER,
        }
    }
}

impl GMeansParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), KError> {
        if !(self.critical_value.is_finite() && self.critical_value > 0.0) {
            return Err(invalid(
                "critical_value",
                self.critical_value,
                "must be finite and > 0",
            ));
        }
        if self.min_split_size < 8 {
            return Err(invalid(
                "min_split_size",
                self.min_split_size,
                "must be at least 8",
            ));
        }
        if self.kmeans_max_iter == 0 {
            return Err(invalid("kmeans_max_iter", 0, "must be at least 1"));
        }
        Ok(())
    }
}

/// One round of g-means.
#[derive(Debug, Clone, PartialEq)]
pub struct GMeansRound {
    /// Clusters after the k-means step.
    pub k: usize,
    /// The largest A*² among the tested clusters (0 if none was tested).
    pub max_statistic: f64,
    /// Clusters split in this round.
    pub splits: usize,
}

/// A fitted g-means clustering.
#[derive(Debug, Clone, PartialEq)]
pub struct GMeans {
    /// The final k-means clustering (its own partition, §9.4.1).
    pub kmeans: KMeans,
    /// Every round, in order.
    pub rounds: Vec<GMeansRound>,
    /// Whether k_max stopped the search (more splits were wanted).
    pub capped: bool,
}

impl GMeans {
    /// Runs g-means on the row-major `n × d` matrix `x` up to `k_max` clusters.
    /// Deterministic.
    pub fn fit(x: &[f64], d: usize, k_max: usize, params: &GMeansParams) -> Result<GMeans, KError> {
        params.validate()?;
        let out = split_rounds(
            "g-means",
            x,
            d,
            k_max,
            params.kmeans_max_iter,
            |_, km, members| {
                let tests: Vec<Option<(f64, Vec<f64>)>> = (0..km.k())
                    .into_par_iter()
                    .map(|j| test_cluster(x, d, &members[j], km.centre(j), params))
                    .collect();
                // Over every tested cluster, split or not.
                let max_statistic = tests.iter().flatten().map(|(a, _)| *a).fold(0.0, f64::max);
                let splits = tests
                    .into_iter()
                    .map(|t| t.filter(|(a, _)| *a > params.critical_value))
                    .collect();
                (splits, max_statistic)
            },
            |k, max_statistic, splits| GMeansRound {
                k,
                max_statistic,
                splits,
            },
        )?;
        Ok(GMeans {
            kmeans: out.kmeans,
            rounds: out.rounds,
            capped: out.capped,
        })
    }
}

/// A*² of the cluster `rows` along its 2-means split and the two children;
/// `None` if the cluster is too small or cannot be split.
fn test_cluster(
    x: &[f64],
    d: usize,
    rows: &[usize],
    centre: &[f64],
    params: &GMeansParams,
) -> Option<(f64, Vec<f64>)> {
    if rows.len() < params.min_split_size {
        return None;
    }
    let pts: Vec<f64> = rows
        .iter()
        .flat_map(|&i| x[i * d..(i + 1) * d].iter().copied())
        .collect();
    let pca = Pca::fit(&pts, d, 1).ok()?;
    let lambda = pca.eigenvalues[0];
    if lambda.is_nan() || lambda <= 0.0 {
        return None;
    }
    let m = (2.0 * lambda / std::f64::consts::PI).sqrt();
    let s = &pca.components[..d];
    let mut init = Vec::with_capacity(2 * d);
    for sign in [1.0, -1.0] {
        init.extend(centre.iter().zip(s).map(|(c, e)| c + sign * m * e));
    }
    let km = kmeans_from(&pts, d, init, params.kmeans_max_iter).ok()?;
    let (c1, c2) = (km.centre(0), km.centre(1));
    let v: Vec<f64> = c1.iter().zip(c2).map(|(a, b)| a - b).collect();
    let vv: f64 = v.iter().map(|a| a * a).sum();
    if vv.is_nan() || vv <= 0.0 {
        return None;
    }
    let y: Vec<f64> = pts
        .chunks_exact(d)
        .map(|p| p.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>() / vv)
        .collect();
    let a = anderson_darling_corrected(&y).ok()?;
    Some((a, km.centres))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_data::normals;

    #[test]
    fn anderson_darling_by_hand() {
        // n = 3 by hand: z = (−1, 0, 1), Φ = (0.158655, 0.5, 0.841345).
        let a = anderson_darling(&[1.0, 2.0, 3.0]).unwrap();
        let (p1, p2) = (normal_cdf(-1.0), 0.5f64);
        let s = 1.0 * (p1.ln() + p1.ln())
            + 3.0 * (p2.ln() + p2.ln())
            + 5.0 * ((1.0 - p1).ln() + (1.0 - p1).ln());
        assert!((a - (-3.0 - s / 3.0)).abs() < 1e-14);
        assert!((normal_cdf(1.96) - 0.975_002_104_851_780).abs() < 1e-15);
        assert!(anderson_darling(&[1.0]).is_err());
        assert!(anderson_darling(&[1.0, 1.0]).is_err());
        assert!(anderson_darling(&[1.0, f64::NAN]).is_err());
        let c = anderson_darling_corrected(&[1.0, 2.0, 3.0, 5.0, 8.0]).unwrap();
        let a = anderson_darling(&[1.0, 2.0, 3.0, 5.0, 8.0]).unwrap();
        assert!((c - a * (1.0 + 0.8 - 1.0)).abs() < 1e-15);
    }

    #[test]
    fn params_rules() {
        assert!(GMeansParams::default().validate().is_ok());
        let field = |p: GMeansParams| match p.validate() {
            Err(KError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            field(GMeansParams {
                critical_value: 0.0,
                ..GMeansParams::default()
            }),
            "critical_value"
        );
        assert_eq!(
            field(GMeansParams {
                min_split_size: 7,
                ..GMeansParams::default()
            }),
            "min_split_size"
        );
        assert_eq!(
            field(GMeansParams {
                kmeans_max_iter: 0,
                ..GMeansParams::default()
            }),
            "kmeans_max_iter"
        );
    }

    #[test]
    fn finds_three_gaussian_blobs() {
        // Box–Muller normals from a fixed LCG.
        let mut normal = normals(5);
        let x: Vec<f64> = (0..600)
            .flat_map(|i| {
                let c = (i % 3) as f64;
                [12.0 * c + normal(), normal() - 9.0 * (c - 1.0).abs()]
            })
            .collect();
        let g = GMeans::fit(&x, 2, 10, &GMeansParams::default()).unwrap();
        assert_eq!(g.kmeans.k(), 3, "{:?}", g.rounds);
        assert!(g.rounds.last().unwrap().max_statistic <= CRITICAL_VALUE_1E4);
        assert!(!g.capped);
    }
}
