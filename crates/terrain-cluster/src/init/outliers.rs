//! k-NN weight and univariate-MCD outlier removal before the divisive init
//! (ALGORITHMS.md §7.2, dissertation §7.3.2 and §7.4.1).
//!
//! w_i = Σ_{l ∈ kNN(i)} ‖x_i − x_l‖ (Euclidean, self excluded, k = 16; Angiulli
//! & Pizzuti's weight). The inliers' weights are taken to be Gaussian; a
//! [`UnivariateMcd`] of {w_i} estimates their mean μ_w and variance σ_w², and
//! row i is an outlier iff w_i > μ_w and (w_i − μ_w)²/σ_w² > χ²_{1,0.975}
//! (one-sided, A41: only large weights are outliers; [`OutlierSide::Both`]
//! drops the w_i > μ_w condition).
//!
//! The neighbour search is [`terrain_math::ExactKnn`], the exact search of
//! terrain-filter's kNN classifier too (why not `kiddo` is said there),
//! parallel over rows ([`knn_weights`]); the weights equal the brute-force
//! scan bit for bit (the unit tests' oracle), and they do not depend on how
//! distance ties are broken (the k smallest distances form a unique multiset).
//! If the MCD is degenerate (more than half of the weights equal, e.g. many
//! duplicated rows), no row is removed and [`OutlierRemoval::mcd`] is `None`.

use rayon::prelude::*;
use terrain_math::{ExactKnn, KnnSearch};

use crate::defaults;
use crate::error::{ClusterError, check_matrix, invalid};
use crate::mcd::{McdParams, UnivariateMcd};

/// Which k-NN weights can be outliers (A41).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum OutlierSide {
    /// Only weights above μ_w (default): Angiulli et al. rank by the largest w.
    #[default]
    Upper,
    /// Both tails of the standardised weight.
    Both,
}

/// Parameters of [`OutlierRemoval::fit`]. Defaults: k = 16, default MCD, upper
/// tail only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlierParams {
    /// Neighbours per weight, ≥ 1 (insensitive for k ∈ [8, 32], §7.4.1).
    pub knn: usize,
    /// The MCD of the weights.
    pub mcd: McdParams,
    /// Which tail is tested (A41).
    pub side: OutlierSide,
}

impl Default for OutlierParams {
    fn default() -> Self {
        Self {
            knn: defaults::OUTLIER_KNN,
            mcd: McdParams::default(),
            side: OutlierSide::Upper,
        }
    }
}

impl OutlierParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        if self.knn == 0 {
            return Err(invalid("knn", 0, "must be at least 1"));
        }
        self.mcd.validate()
    }
}

/// The outcome of the outlier step.
#[derive(Debug, Clone, PartialEq)]
pub struct OutlierRemoval {
    /// The k-NN weight w_i of every row.
    pub weights: Vec<f64>,
    /// Whether each row is an outlier.
    pub outliers: Vec<bool>,
    /// The MCD of the weights; `None` if it was degenerate (then no outliers).
    pub mcd: Option<UnivariateMcd>,
}

impl OutlierRemoval {
    /// Scores and flags the rows of the row-major `n × d` matrix `x`.
    ///
    /// Errors: bad parameters or matrix; n ≤ k
    /// ([`ClusterError::TooFewWindows`]).
    pub fn fit(
        x: &[f64],
        d: usize,
        params: &OutlierParams,
    ) -> Result<OutlierRemoval, ClusterError> {
        params.validate()?;
        let weights = knn_weights(x, d, params.knn)?;
        let mcd = match UnivariateMcd::fit(&weights, &params.mcd) {
            Ok(m) => Some(m),
            Err(ClusterError::DegenerateFeatures { .. }) => None,
            Err(e) => return Err(e),
        };
        let outliers = match &mcd {
            Some(m) => weights
                .iter()
                .map(|&w| {
                    (w > m.mean || params.side == OutlierSide::Both)
                        && m.distance_sq(w) > m.threshold
                })
                .collect(),
            None => vec![false; weights.len()],
        };
        Ok(OutlierRemoval {
            weights,
            outliers,
            mcd,
        })
    }

    /// Indices of the rows that are not outliers, ascending.
    pub fn inliers(&self) -> Vec<usize> {
        (0..self.outliers.len())
            .filter(|&i| !self.outliers[i])
            .collect()
    }

    /// Number of outliers.
    pub fn count(&self) -> usize {
        self.outliers.iter().filter(|&&o| o).count()
    }
}

/// w_i = sum of the Euclidean distances from row i to its k nearest other rows
/// (ascending order of distance), for every row of the row-major `n × d` `x`.
///
/// Exact: the result equals the brute-force scan (the unit tests' oracle) bit
/// for bit. Each row asks [`ExactKnn`] (the default [`KnnSearch::Auto`]) for
/// its k + 1 nearest rows. Every search ranks by the same squared distance,
/// summed in dimension order as `Σ (x_ia − x_la)²`, and the k + 1 smallest
/// squared distances form a unique multiset whatever the tie rule. The row
/// itself is at distance +0, the least there is, so that multiset is {0} plus
/// the k smallest distances to the other rows: dropping the first entry (a
/// zero, the row's own or an equal row's) leaves exactly those, ascending, and
/// their square roots are summed in that order.
///
/// Parallel over rows.
///
/// Errors: a bad matrix; k = 0; n ≤ k.
pub fn knn_weights(x: &[f64], d: usize, k: usize) -> Result<Vec<f64>, ClusterError> {
    let n = check_knn_input(x, d, k)?;
    let index = ExactKnn::new(x, d, KnnSearch::Auto)?;
    // The row itself and its k nearest others; k + 1 ≤ n.
    let m = k + 1;
    Ok((0..n)
        .into_par_iter()
        .map_init(
            || vec![0.0; index.scratch_len(m)],
            |scratch: &mut Vec<f64>, i| {
                index.nearest_unchecked(&x[i * d..(i + 1) * d], m, scratch);
                scratch[1..m].iter().map(|v| v.sqrt()).sum()
            },
        )
        .collect())
}

fn check_knn_input(x: &[f64], d: usize, k: usize) -> Result<usize, ClusterError> {
    let n = check_matrix(x, d)?;
    if k == 0 {
        return Err(invalid("knn", 0, "must be at least 1"));
    }
    if n <= k {
        return Err(ClusterError::TooFewWindows {
            what: "k-NN outlier weights",
            got: n,
            needed: k + 1,
            k,
        });
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use terrain_math::CheckError;
    use terrain_math::kmeans::sq_dist;

    use super::*;
    use crate::test_data::lcg;

    /// The brute-force oracle of [`knn_weights`]: the squared distances to
    /// every other row, sorted, the square roots of the k smallest summed in
    /// ascending order (no pruning and no insertion rule to share a bug with).
    fn knn_weights_brute_force(x: &[f64], d: usize, k: usize) -> Vec<f64> {
        let n = x.len() / d;
        (0..n)
            .map(|i| {
                let xi = &x[i * d..(i + 1) * d];
                let mut all: Vec<f64> = x
                    .chunks_exact(d)
                    .enumerate()
                    .filter(|&(l, _)| l != i)
                    .map(|(_, row)| sq_dist(xi, row))
                    .collect();
                all.sort_by(f64::total_cmp);
                all[..k].iter().map(|v| v.sqrt()).sum()
            })
            .collect()
    }

    /// The fast path (the k-d tree up to d = 12, principal axes above)
    /// equals the oracle bit for bit: on continuous data, on correlated data
    /// far from the origin, on an integer grid where most distances tie, and
    /// with duplicated rows.
    #[test]
    fn fast_paths_equal_the_brute_force_oracle_bit_for_bit() {
        let mut cases: Vec<(String, Vec<f64>, usize)> = Vec::new();
        for d in [1, 2, 3, 5, 6, 8, 9, 12, 17, 64] {
            let n = 203 + d;
            cases.push((format!("uniform d={d}"), lcg(d as u64, n * d), d));
            // Correlated, offset far from the origin, in time runs.
            let u = lcg(100 + d as u64, n * d);
            let x: Vec<f64> = (0..n * d)
                .map(|p| {
                    let (i, a) = (p / d, p % d);
                    1e4 + 3.0 * ((i / 20) % 3) as f64 + u[p] + 0.5 * u[i * d] * a as f64
                })
                .collect();
            cases.push((format!("correlated d={d}"), x, d));
            let grid: Vec<f64> = lcg(200 + d as u64, n * d)
                .iter()
                .map(|v| (v * 4.0).floor())
                .collect();
            cases.push((format!("grid d={d}"), grid, d));
            let mut dup = lcg(300 + d as u64, 40 * d);
            let copy = dup.clone();
            dup.extend_from_slice(&copy);
            dup.extend_from_slice(&copy[..10 * d]);
            cases.push((format!("duplicates d={d}"), dup, d));
        }
        for (what, x, d) in &cases {
            for k in [1, 4, 16] {
                let fast = knn_weights(x, *d, k).unwrap();
                let oracle = knn_weights_brute_force(x, *d, k);
                let bits = |v: &[f64]| v.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fast), bits(&oracle), "{what}, k = {k}");
            }
        }
    }

    #[test]
    fn weights_by_brute_force_sorting() {
        let x: Vec<f64> = (0..30).map(|i| ((i * 7919) % 31) as f64 * 0.3).collect();
        let w = knn_weights(&x, 1, 4).unwrap();
        for i in 0..30 {
            let mut dist: Vec<f64> = (0..30)
                .filter(|&l| l != i)
                .map(|l| (x[i] - x[l]).abs())
                .collect();
            dist.sort_by(f64::total_cmp);
            let want: f64 = dist[..4].iter().sum();
            assert!((w[i] - want).abs() < 1e-12);
        }
        assert!(knn_weights(&x, 1, 30).is_err());
        assert!(knn_weights(&x, 1, 0).is_err());
    }

    #[test]
    fn far_points_are_outliers_and_duplicates_are_not_an_error() {
        let mut x: Vec<f64> = (0..200)
            .flat_map(|i| {
                let t = i as f64;
                [(t * 0.61).sin(), (t * 1.37).cos()]
            })
            .collect();
        x.extend([25.0, 25.0, -30.0, 4.0]);
        let r = OutlierRemoval::fit(&x, 2, &OutlierParams::default()).unwrap();
        assert!(r.outliers[200] && r.outliers[201]);
        assert!(r.count() <= 10, "{}", r.count());
        assert_eq!(r.inliers().len(), 202 - r.count());
        let both = OutlierRemoval::fit(
            &x,
            2,
            &OutlierParams {
                side: OutlierSide::Both,
                ..OutlierParams::default()
            },
        )
        .unwrap();
        assert!(both.count() >= r.count());
        assert!(r.outliers.iter().zip(&both.outliers).all(|(a, b)| !a || *b));
        let dup = vec![1.0; 60];
        let r = OutlierRemoval::fit(&dup, 2, &OutlierParams::default()).unwrap();
        assert!(r.mcd.is_none() && r.count() == 0);
        let field = match (OutlierParams {
            knn: 0,
            ..OutlierParams::default()
        })
        .validate()
        {
            Err(ClusterError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field, "knn");
    }
}
