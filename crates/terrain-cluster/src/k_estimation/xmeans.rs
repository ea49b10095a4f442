//! x-means (Pelleg & Moore 2000; ALGORITHMS.md §9.2, dissertation §9.2.2,
//! §9.4.1):
//!
//! ```text
//! centres = [mean(X)]
//! loop:
//!     Improve-Params: k-means on all rows from the current centres
//!     Improve-Structure: for each cluster j with R_j ≥ 25 rows (A47):
//!         u, v = two random distinct rows of j (seeded); o = (v−u)/‖v−u‖; m = (u+v)/2
//!         σ = √(SSE_j / (d(R_j − 1)))                          (A48, pooled per dimension)
//!         2-means on j's rows from m ± 4σ·o → two children
//!         split if BIC(children: K = 2 on the R_j rows, ONE penalty)
//!                > BIC(parent: K = 1 on the same rows)        (A49, E41)
//!     stop when nothing splits or k_max is reached (the best BIC gains first)
//! ```
//!
//! **The spherical BIC** ([`XMeansBic`]) of K clusters on R rows with sizes R_n
//! and pooled SSE, p = (K − 1) + dK + 1 and BIC = Σ_n l̂(D_n) − (p/2)·ln R:
//! - [`XMeansBic::Corrected`] (default, E40): σ̂² = SSE/(d(R − K)),
//!   l̂(D_n) = R_n ln(R_n/R) − (R_n d/2)·ln(2πσ̂²) − d(R_n − 1)/2;
//! - [`XMeansBic::Pm2000Literal`]: as printed in the thesis and in Pelleg &
//!   Moore (and in smile's `XMeans.java`): σ̂² = SSE/(R − K),
//!   l̂(D_n) = −(R_n/2)·ln 2π − (R_n d/2)·ln σ̂² − (R_n − K)/2 + R_n ln R_n − R_n ln R.
//!   It lacks the dimension factor and over-splits wildly (k̂ up to 23–24 in
//!   Tables 9.1/9.3); use it to reproduce those tables.
//!
//! **Split attempts.** The thesis draws one random pair (u, v) per cluster. On
//! well-separated data that is not always enough: from k = 1, the 2-means run
//! started along a random direction can settle in a 1-versus-rest local
//! optimum whose BIC loses to the parent, and the search stops at k = 1 (six
//! blobs in 6-D do this). By default the best of [`XMeansParams::split_attempts`]
//! = 5 seeded pairs is kept; `split_attempts: 1` is the thesis's procedure.
//!
//! σ̂² is floored at the smallest positive double; R ≤ K gives −∞.
//! The final partition is x-means's own k-means clustering (§9.4.1).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use terrain_math::kmeans::sq_dist;

use super::error::{KError, invalid};
use super::splitting::{kmeans_from, mean_row, split_rounds};
use crate::{KMeans, defaults};

/// Minimum cluster size tested for a split (A47, as smile does).
pub const MIN_SPLIT_SIZE: usize = 25;

/// The spherical-Gaussian BIC of x-means (E40).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum XMeansBic {
    /// The dimension-corrected form (default).
    #[default]
    Corrected,
    /// The form printed in the thesis and in Pelleg & Moore.
    Pm2000Literal,
}

/// The x-means BIC of K = `sizes.len()` spherical clusters of d dimensions
/// with pooled sum of squared errors `sse` (see the module docs).
pub fn spherical_bic(sizes: &[usize], sse: f64, d: usize, formula: XMeansBic) -> f64 {
    let kk = sizes.len() as f64;
    let r: usize = sizes.iter().sum();
    let rf = r as f64;
    let df = d as f64;
    if r <= sizes.len() || sizes.is_empty() {
        return f64::NEG_INFINITY;
    }
    let two_pi = 2.0 * std::f64::consts::PI;
    let ll: f64 = match formula {
        XMeansBic::Corrected => {
            let var = (sse / (df * (rf - kk))).max(f64::MIN_POSITIVE);
            sizes
                .iter()
                .filter(|&&rn| rn > 0)
                .map(|&rn| {
                    let rn = rn as f64;
                    rn * (rn / rf).ln()
                        - rn * df / 2.0 * (two_pi * var).ln()
                        - df * (rn - 1.0) / 2.0
                })
                .sum()
        }
        XMeansBic::Pm2000Literal => {
            let var = (sse / (rf - kk)).max(f64::MIN_POSITIVE);
            sizes
                .iter()
                .filter(|&&rn| rn > 0)
                .map(|&rn| {
                    let rn = rn as f64;
                    -rn / 2.0 * two_pi.ln() - rn * df / 2.0 * var.ln() - (rn - kk) / 2.0
                        + rn * rn.ln()
                        - rn * rf.ln()
                })
                .sum()
        }
    };
    let p = (kk - 1.0) + df * kk + 1.0;
    ll - p / 2.0 * rf.ln()
}

/// Parameters of [`XMeans::fit`]. Defaults: corrected BIC, clusters of at
/// least 25 rows tested, 5 split attempts, k-means cap 300, seed 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XMeansParams {
    /// The BIC formula.
    pub bic: XMeansBic,
    /// Smallest cluster that is tested for a split, ≥ 2.
    pub min_split_size: usize,
    /// Random (u, v) pairs tried per cluster and round, the best children kept,
    /// ≥ 1 (1 is the thesis's procedure).
    pub split_attempts: usize,
    /// Iteration cap of every k-means run, ≥ 1.
    pub kmeans_max_iter: usize,
    /// Seed of the random split directions.
    pub seed: u64,
}

impl Default for XMeansParams {
    fn default() -> Self {
        Self {
            bic: XMeansBic::Corrected,
            min_split_size: MIN_SPLIT_SIZE,
            split_attempts: 5,
            kmeans_max_iter: defaults::KMEANS_MAX_ITER,
            seed: defaults::SEED,
        }
    }
}

impl XMeansParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), KError> {
        if self.min_split_size < 2 {
            return Err(invalid(
                "min_split_size",
                self.min_split_size,
                "must be at least 2",
            ));
        }
        if self.split_attempts == 0 || self.split_attempts > 1 << 16 {
            return Err(invalid(
                "split_attempts",
                self.split_attempts,
                "must be between 1 and 65536",
            ));
        }
        if self.kmeans_max_iter == 0 {
            return Err(invalid("kmeans_max_iter", 0, "must be at least 1"));
        }
        Ok(())
    }
}

/// One Improve-Params/Improve-Structure round.
#[derive(Debug, Clone, PartialEq)]
pub struct XMeansRound {
    /// Clusters after Improve-Params.
    pub k: usize,
    /// The global BIC of that k-means model (same formula, K = k on all rows).
    pub bic: f64,
    /// Clusters split in this round.
    pub splits: usize,
}

/// A fitted x-means clustering.
#[derive(Debug, Clone, PartialEq)]
pub struct XMeans {
    /// The final k-means clustering (its own partition, §9.4.1).
    pub kmeans: KMeans,
    /// Every round, in order.
    pub rounds: Vec<XMeansRound>,
    /// Whether k_max stopped the search (more splits were wanted).
    pub capped: bool,
}

impl XMeans {
    /// Runs x-means on the row-major `n × d` matrix `x` up to `k_max` clusters.
    pub fn fit(x: &[f64], d: usize, k_max: usize, params: &XMeansParams) -> Result<XMeans, KError> {
        params.validate()?;
        let out = split_rounds(
            "x-means",
            x,
            d,
            k_max,
            params.kmeans_max_iter,
            |round, km, members| {
                let sizes: Vec<usize> = members.iter().map(Vec::len).collect();
                let global = spherical_bic(&sizes, km.sse, d, params.bic);
                let tests = (0..km.k())
                    .into_par_iter()
                    .map(|j| try_split(x, d, &members[j], params, stream(round, j)))
                    .collect();
                (tests, global)
            },
            |k, bic, splits| XMeansRound { k, bic, splits },
        )?;
        Ok(XMeans {
            kmeans: out.kmeans,
            rounds: out.rounds,
            capped: out.capped,
        })
    }
}

/// The RNG stream of cluster j in round r (attempt a adds a·2^24).
fn stream(round: u64, j: usize) -> u64 {
    (round << 40) | j as u64
}

/// Tries to split the cluster of rows `rows`: Some((BIC gain, the two child
/// centres)) if the children win.
fn try_split(
    x: &[f64],
    d: usize,
    rows: &[usize],
    params: &XMeansParams,
    stream: u64,
) -> Option<(f64, Vec<f64>)> {
    let r = rows.len();
    if r < params.min_split_size {
        return None;
    }
    let pts: Vec<f64> = rows
        .iter()
        .flat_map(|&i| x[i * d..(i + 1) * d].iter().copied())
        .collect();
    let mean = mean_row(&pts, d);
    let sse: f64 = pts.chunks_exact(d).map(|p| sq_dist(p, &mean)).sum();
    if sse <= 0.0 {
        return None;
    }
    let parent = spherical_bic(&[r], sse, d, params.bic);
    let sigma = (sse / (d as f64 * (r as f64 - 1.0))).sqrt();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for attempt in 0..params.split_attempts {
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        rng.set_stream(stream + ((attempt as u64) << 24));
        // Two distinct rows; a few redraws if they coincide.
        let Some((u, v)) = (0..16).find_map(|_| {
            let idx = rand::seq::index::sample(&mut rng, r, 2);
            let (a, b) = (idx.index(0), idx.index(1));
            let (a, b) = (&pts[a * d..(a + 1) * d], &pts[b * d..(b + 1) * d]);
            (sq_dist(a, b) > 0.0).then(|| (a.to_vec(), b.to_vec()))
        }) else {
            continue;
        };
        let len = sq_dist(&u, &v).sqrt();
        let mut init = Vec::with_capacity(2 * d);
        for sign in [-1.0, 1.0] {
            init.extend(
                u.iter()
                    .zip(&v)
                    .map(|(a, b)| (a + b) / 2.0 + sign * 4.0 * sigma * (b - a) / len),
            );
        }
        let Ok(km) = kmeans_from(&pts, d, init, params.kmeans_max_iter) else {
            continue;
        };
        let sizes = km.counts();
        if sizes.contains(&0) {
            continue;
        }
        let children = spherical_bic(&sizes, km.sse, d, params.bic);
        if children > parent && best.as_ref().is_none_or(|(g, _)| children - parent > *g) {
            best = Some((children - parent, km.centres));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use terrain_math::CheckError;

    use super::*;

    /// numpy transcription of both formulas (ALGORITHMS.md §9.2), by hand.
    #[test]
    fn bic_formulas() {
        let (sizes, sse, d) = ([30usize, 20], 85.0, 3usize);
        let (r, k, df) = (50.0f64, 2.0f64, 3.0f64);
        let var = sse / (df * (r - k));
        let tp = 2.0 * std::f64::consts::PI;
        let ll: f64 = [30.0f64, 20.0]
            .iter()
            .map(|&rn| rn * (rn / r).ln() - rn * df / 2.0 * (tp * var).ln() - df * (rn - 1.0) / 2.0)
            .sum();
        let want = ll - (1.0 + 6.0 + 1.0) / 2.0 * r.ln();
        assert!((spherical_bic(&sizes, sse, d, XMeansBic::Corrected) - want).abs() < 1e-12);
        // Σ d(R_n − 1)/2 = d(R − K)/2.
        let var = sse / (r - k);
        let ll: f64 = [30.0f64, 20.0]
            .iter()
            .map(|&rn| {
                -rn / 2.0 * tp.ln() - rn * df / 2.0 * var.ln() - (rn - k) / 2.0 + rn * rn.ln()
                    - rn * r.ln()
            })
            .sum();
        let want = ll - 4.0 * r.ln();
        assert!((spherical_bic(&sizes, sse, d, XMeansBic::Pm2000Literal) - want).abs() < 1e-12);
        assert_eq!(
            spherical_bic(&[1], 0.0, 2, XMeansBic::Corrected),
            f64::NEG_INFINITY
        );
    }

    #[test]
    fn params_rules() {
        assert!(XMeansParams::default().validate().is_ok());
        let field = |p: XMeansParams| match p.validate() {
            Err(KError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            field(XMeansParams {
                min_split_size: 1,
                ..XMeansParams::default()
            }),
            "min_split_size"
        );
        assert_eq!(
            field(XMeansParams {
                split_attempts: 0,
                ..XMeansParams::default()
            }),
            "split_attempts"
        );
        assert_eq!(
            field(XMeansParams {
                kmeans_max_iter: 0,
                ..XMeansParams::default()
            }),
            "kmeans_max_iter"
        );
    }

    #[test]
    fn finds_three_blobs_and_is_reproducible() {
        let x: Vec<f64> = (0..450)
            .flat_map(|i| {
                let t = i as f64;
                let c = (i % 3) as f64;
                [
                    10.0 * c + (t * 1.37).sin(),
                    (t * 2.11).cos() - 6.0 * (c - 1.0).abs(),
                ]
            })
            .collect();
        let a = XMeans::fit(&x, 2, 10, &XMeansParams::default()).unwrap();
        assert_eq!(a.kmeans.k(), 3, "{:?}", a.rounds);
        assert_eq!(a, XMeans::fit(&x, 2, 10, &XMeansParams::default()).unwrap());
        let capped = XMeans::fit(&x, 2, 2, &XMeansParams::default()).unwrap();
        assert_eq!(capped.kmeans.k(), 2);
        assert!(capped.capped);
    }
}
