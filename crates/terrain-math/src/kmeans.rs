//! Lloyd k-means with random, KKZ or given initial centres (ALGORITHMS.md §4.1).
//!
//! Each iteration assigns every row to its nearest centre (squared Euclidean
//! distance, ties to the lowest centre index, A2) and moves every centre to the
//! mean of its members. The iteration stops when the assignments stop changing
//! (the thesis's rule), when the squared centre shift falls below an optional
//! sklearn-style tolerance, or after `max_iter` (300) assignment steps.
//!
//! The loop mirrors `sklearn.cluster.KMeans(algorithm="lloyd")`: iteration t
//! assigns with the centres of iteration t−1 and recomputes them; when the
//! labels repeat, the new centres equal the old ones and the run has
//! converged. Without convergence, a final assignment makes the labels
//! consistent with the returned centres.
//!
//! **Empty clusters (A27).** A cluster left without members is re-seeded at the
//! row farthest from its own centre: the rows are ranked by their distance to
//! their assigned centre (largest first, ties to the lowest row index), rows of
//! single-member clusters are skipped, and each empty cluster (in index order)
//! takes the next row, which changes its label. Such an iteration never counts
//! as converged. This cannot loop for ever on data with at least k distinct rows,
//! which [`KMeans::fit`] checks up front ([`MathError::Degenerate`]).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::check::{CheckError, check_matrix, check_non_negative, invalid};
use crate::error::MathError;
use crate::par::CHUNK_ROWS;

/// Defaults of [`KMeansParams`], in one place.
pub mod defaults {
    /// Lloyd k-means iteration cap (ALGORITHMS.md §4.1).
    pub const MAX_ITER: usize = 300;
    /// Centre-shift tolerance. 0 means the thesis rule only: stop when the
    /// assignments stop changing (§4.1). A positive value adds sklearn's rule
    /// (squared centre shift ≤ tol · mean feature variance).
    pub const TOL: f64 = 0.0;
    /// Seed of the random init (STYLE.md §4).
    pub const SEED: u64 = 0;
    /// Independent restarts of a randomly initialised run.
    pub const RESTARTS: usize = 1;
}

/// How the k initial centres are chosen.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub enum KMeansInit {
    /// k distinct rows drawn uniformly without replacement from
    /// `ChaCha8Rng::seed_from_u64(seed)` (stream r for restart r).
    #[default]
    Random,
    /// Katsavounidis–Kuo–Zhang: the row of largest norm, then repeatedly the row
    /// farthest from its nearest chosen centre ([`kkz_seeds`]). Deterministic.
    Kkz,
    /// These centres, row-major `k × d`.
    Given(Vec<f64>),
}

/// Parameters of [`KMeans::fit`]. Defaults (from [`defaults`]): random
/// init, `max_iter` 300, `tol` 0 (stop on stable assignments only), seed 0, one
/// restart.
#[derive(Debug, Clone, PartialEq)]
pub struct KMeansParams {
    /// Number of clusters, ≥ 1.
    pub k: usize,
    /// Initial centres.
    pub init: KMeansInit,
    /// Cap on assignment steps, ≥ 1.
    pub max_iter: usize,
    /// Optional centre-shift tolerance, ≥ 0: also stop when
    /// Σ_j ‖c_j^new − c_j^old‖² ≤ tol · (mean per-feature variance of the data),
    /// sklearn's rule. 0 disables it.
    pub tol: f64,
    /// Seed of the random init.
    pub seed: u64,
    /// Independent random restarts (run in parallel, lowest SSE kept, ties to the
    /// lowest restart index), ≥ 1; more than 1 needs [`KMeansInit::Random`].
    pub restarts: usize,
}

impl KMeansParams {
    /// k clusters, every other field at its default.
    pub fn new(k: usize) -> Self {
        Self {
            k,
            init: KMeansInit::Random,
            max_iter: defaults::MAX_ITER,
            tol: defaults::TOL,
            seed: defaults::SEED,
            restarts: defaults::RESTARTS,
        }
    }

    /// The same parameters with another init.
    pub fn with_init(mut self, init: KMeansInit) -> Self {
        self.init = init;
        self
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), CheckError> {
        if self.k == 0 || u32::try_from(self.k).is_err() {
            return Err(invalid("k", self.k, "must be between 1 and u32::MAX"));
        }
        if self.max_iter == 0 {
            return Err(invalid("max_iter", 0, "must be at least 1"));
        }
        check_non_negative("tol", self.tol)?;
        if self.restarts == 0 {
            return Err(invalid("restarts", 0, "must be at least 1"));
        }
        if self.restarts > 1 && self.init != KMeansInit::Random {
            return Err(invalid(
                "restarts",
                self.restarts,
                "restarts > 1 need the random init (KKZ and given centres are deterministic)",
            ));
        }
        if let KMeansInit::Given(c) = &self.init {
            if c.is_empty() || !c.len().is_multiple_of(self.k) {
                return Err(invalid(
                    "init",
                    format!("{} centre values", c.len()),
                    "given centres must be k × d, row-major",
                ));
            }
            if c.iter().any(|v| !v.is_finite()) {
                return Err(invalid(
                    "init",
                    "non-finite centre",
                    "given centres must be finite",
                ));
            }
        }
        Ok(())
    }
}

/// A fitted k-means clustering.
#[derive(Debug, Clone, PartialEq)]
pub struct KMeans {
    /// The k centres, row-major `k × d`.
    pub centres: Vec<f64>,
    /// Cluster of each row, `0..k`.
    pub labels: Vec<u32>,
    /// Within-cluster sum of squared errors Σ_i ‖x_i − c_{label_i}‖².
    pub sse: f64,
    /// Assignment steps of the kept run (sklearn's `n_iter_`).
    pub iterations: usize,
    /// Whether the kept run stopped on stable assignments (or the tolerance)
    /// rather than at `max_iter`.
    pub converged: bool,
    /// How many empty clusters were re-seeded during the kept run (A27).
    pub reseeded: usize,
    /// Feature dimension d.
    pub dim: usize,
}

impl KMeans {
    /// Clusters the row-major `n × d` matrix `x`.
    ///
    /// Errors: invalid parameters; a matrix that is not `n × d` or holds a
    /// non-finite value; n < k ([`MathError::TooFewRows`]); fewer than k
    /// distinct rows ([`MathError::Degenerate`]); given centres of the
    /// wrong dimension.
    pub fn fit(x: &[f64], d: usize, params: &KMeansParams) -> Result<KMeans, MathError> {
        Self::fit_streams(x, d, params, 0)
    }

    /// [`KMeans::fit`] with random restart r drawn from stream `first_stream + r`
    /// (GMM-EM restarts use their own streams for their k-means inits, so that
    /// restart r of GMM-EM and restart r of k-means draw different rows).
    pub fn fit_streams(
        x: &[f64],
        d: usize,
        params: &KMeansParams,
        first_stream: u64,
    ) -> Result<KMeans, MathError> {
        params.validate()?;
        let n = check_matrix("feature matrix", x, d)?;
        let k = params.k;
        if n < k {
            return Err(MathError::TooFewRows {
                what: "k-means",
                got: n,
                needed: k,
                k,
            });
        }
        let distinct = distinct_rows(x, d, k);
        if distinct < k {
            return Err(MathError::Degenerate {
                what: "feature rows",
                got: distinct,
                needed: k,
            });
        }
        let tol_abs = if params.tol > 0.0 {
            params.tol * mean_variance(x, d)
        } else {
            0.0
        };
        let run = |centres: Vec<f64>| lloyd(x, d, k, centres, params.max_iter, tol_abs);
        match &params.init {
            KMeansInit::Given(c) => {
                if c.len() != k * d {
                    return Err(CheckError::Length {
                        what: "given centres",
                        got: c.len(),
                        expected: k * d,
                    }
                    .into());
                }
                Ok(run(c.clone()))
            }
            KMeansInit::Kkz => Ok(run(gather_rows(x, d, &kkz_seeds(x, d, k)?))),
            KMeansInit::Random => {
                let runs: Vec<KMeans> = (0..params.restarts)
                    .into_par_iter()
                    .map(|r| {
                        let seeds = random_rows(n, k, params.seed, first_stream + r as u64);
                        run(gather_rows(x, d, &seeds))
                    })
                    .collect();
                let mut best = None::<KMeans>;
                for r in runs {
                    if best.as_ref().is_none_or(|b| r.sse < b.sse) {
                        best = Some(r);
                    }
                }
                best.ok_or_else(|| invalid("restarts", 0, "must be at least 1").into())
            }
        }
    }

    /// Number of clusters k.
    pub fn k(&self) -> usize {
        self.centres.len() / self.dim.max(1)
    }

    /// Centre j, length d.
    ///
    /// # Panics
    /// If `j ≥ k` (a caller bug).
    pub fn centre(&self, j: usize) -> &[f64] {
        &self.centres[j * self.dim..(j + 1) * self.dim]
    }

    /// Members per cluster.
    pub fn counts(&self) -> Vec<usize> {
        label_counts(&self.labels, self.k())
    }
}

/// KKZ seeding (Katsavounidis, Kuo and Zhang 1994): the indices of k rows of
/// the row-major `n × d` matrix `x`. The first is the row of largest Euclidean
/// norm; each next one is the row farthest from its nearest already chosen row.
/// Ties go to the lowest row index, so the result is deterministic.
///
/// Errors: bad matrix, k = 0, n < k, or fewer than k distinct rows (all
/// remaining rows coincide with chosen ones).
pub fn kkz_seeds(x: &[f64], d: usize, k: usize) -> Result<Vec<usize>, MathError> {
    let n = check_matrix("feature matrix", x, d)?;
    if k == 0 {
        return Err(invalid("k", 0, "must be at least 1").into());
    }
    if n < k {
        return Err(MathError::TooFewRows {
            what: "KKZ seeding",
            got: n,
            needed: k,
            k,
        });
    }
    let mut best = 0;
    let mut best_norm = f64::NEG_INFINITY;
    for (i, row) in x.chunks_exact(d).enumerate() {
        let norm: f64 = row.iter().map(|v| v * v).sum();
        if norm > best_norm {
            best_norm = norm;
            best = i;
        }
    }
    let mut seeds = Vec::with_capacity(k);
    seeds.push(best);
    let mut nearest = vec![f64::INFINITY; n];
    while seeds.len() < k {
        let c = &x[best * d..(best + 1) * d];
        let mut far = 0;
        let mut far_d = f64::NEG_INFINITY;
        for (i, (row, m)) in x.chunks_exact(d).zip(nearest.iter_mut()).enumerate() {
            let dist = sq_dist(row, c);
            if dist < *m {
                *m = dist;
            }
            if *m > far_d {
                far_d = *m;
                far = i;
            }
        }
        if far_d <= 0.0 {
            return Err(MathError::Degenerate {
                what: "feature rows",
                got: seeds.len(),
                needed: k,
            });
        }
        best = far;
        seeds.push(best);
    }
    Ok(seeds)
}

/// `k` distinct row indices of `0..n`, uniformly, from stream `stream` of
/// `ChaCha8Rng::seed_from_u64(seed)`. Shared with the random GMM init.
pub fn random_rows(n: usize, k: usize, seed: u64, stream: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rand::seq::index::sample(&mut rng, n, k).into_vec()
}

/// The rows `idx` of the row-major `n × d` matrix `x`, concatenated.
///
/// # Panics
/// If an index is not below n (a caller bug).
pub fn gather_rows(x: &[f64], d: usize, idx: &[usize]) -> Vec<f64> {
    idx.iter()
        .flat_map(|&i| x[i * d..(i + 1) * d].iter().copied())
        .collect()
}

/// ‖a − b‖², summed in dimension order (the distance every search and
/// k-means step of the workspace ranks by).
#[inline]
pub fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum()
}

/// Nearest centre (ties to the lowest index) and its squared distance.
#[inline]
fn nearest(row: &[f64], centres: &[f64], d: usize) -> (usize, f64) {
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    for (j, c) in centres.chunks_exact(d).enumerate() {
        let dist = sq_dist(row, c);
        if dist < best_d {
            best_d = dist;
            best = j;
        }
    }
    (best, best_d)
}

/// Number of distinct rows, counted up to `cap` (exact below it).
fn distinct_rows(x: &[f64], d: usize, cap: usize) -> usize {
    if cap <= 1 {
        return usize::from(!x.is_empty());
    }
    let mut idx: Vec<usize> = (0..x.len() / d).collect();
    idx.sort_by(|&a, &b| {
        let (ra, rb) = (&x[a * d..(a + 1) * d], &x[b * d..(b + 1) * d]);
        ra.iter()
            .zip(rb)
            .map(|(p, q)| p.total_cmp(q))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut count = usize::from(!idx.is_empty());
    for w in idx.windows(2) {
        // `==` treats −0 and +0 as equal, like the distances do.
        if x[w[0] * d..(w[0] + 1) * d] != x[w[1] * d..(w[1] + 1) * d] {
            count += 1;
            if count >= cap {
                break;
            }
        }
    }
    count
}

/// Mean over the features of the (1/n) variance, sklearn's tolerance scale.
fn mean_variance(x: &[f64], d: usize) -> f64 {
    let n = (x.len() / d) as f64;
    let mut total = 0.0;
    for j in 0..d {
        let mean = x.iter().skip(j).step_by(d).sum::<f64>() / n;
        total += x
            .iter()
            .skip(j)
            .step_by(d)
            .map(|v| (v - mean) * (v - mean))
            .sum::<f64>()
            / n;
    }
    total / d as f64
}

/// Assigns every row to its nearest centre, in parallel; returns the squared
/// distances too.
fn assign(x: &[f64], d: usize, centres: &[f64], labels: &mut [u32], dist: &mut [f64]) {
    x.par_chunks(CHUNK_ROWS * d)
        .zip(labels.par_chunks_mut(CHUNK_ROWS))
        .zip(dist.par_chunks_mut(CHUNK_ROWS))
        .for_each(|((xs, ls), ds)| {
            for ((row, l), dd) in xs.chunks_exact(d).zip(ls).zip(ds) {
                let (j, dj) = nearest(row, centres, d);
                *l = j as u32;
                *dd = dj;
            }
        });
}

/// Member sums and counts per cluster, reduced in fixed chunk order.
fn member_sums(x: &[f64], d: usize, k: usize, labels: &[u32]) -> (Vec<f64>, Vec<usize>) {
    let partials: Vec<(Vec<f64>, Vec<usize>)> = x
        .par_chunks(CHUNK_ROWS * d)
        .zip(labels.par_chunks(CHUNK_ROWS))
        .map(|(xs, ls)| {
            let mut s = vec![0.0; k * d];
            let mut c = vec![0usize; k];
            for (row, &l) in xs.chunks_exact(d).zip(ls) {
                let l = l as usize;
                c[l] += 1;
                for (a, v) in s[l * d..(l + 1) * d].iter_mut().zip(row) {
                    *a += v;
                }
            }
            (s, c)
        })
        .collect();
    let mut sums = vec![0.0; k * d];
    let mut counts = vec![0usize; k];
    for (s, c) in partials {
        sums.iter_mut().zip(&s).for_each(|(a, b)| *a += b);
        counts.iter_mut().zip(&c).for_each(|(a, b)| *a += b);
    }
    (sums, counts)
}

/// Re-seeds empty clusters (A27, see the module docs); returns how many.
fn reseed_empty(labels: &mut [u32], dist: &[f64], counts: &mut [usize]) -> usize {
    let empty: Vec<usize> = (0..counts.len()).filter(|&j| counts[j] == 0).collect();
    if empty.is_empty() {
        return 0;
    }
    let mut order: Vec<usize> = (0..labels.len()).collect();
    order.sort_by(|&a, &b| dist[b].total_cmp(&dist[a]).then(a.cmp(&b)));
    let mut donors = order.into_iter();
    let mut done = 0;
    for j in empty {
        for i in donors.by_ref() {
            let from = labels[i] as usize;
            if counts[from] >= 2 {
                counts[from] -= 1;
                counts[j] = 1;
                labels[i] = j as u32;
                done += 1;
                break;
            }
        }
    }
    done
}

/// One Lloyd run from the given centres.
fn lloyd(
    x: &[f64],
    d: usize,
    k: usize,
    mut centres: Vec<f64>,
    max_iter: usize,
    tol: f64,
) -> KMeans {
    let n = x.len() / d;
    let mut labels = vec![0u32; n];
    let mut labels_old = vec![u32::MAX; n];
    let mut dist = vec![0.0; n];
    let mut converged = false;
    let mut strict = false;
    let mut iterations = 0;
    let mut reseeded = 0;
    for it in 0..max_iter {
        iterations = it + 1;
        assign(x, d, &centres, &mut labels, &mut dist);
        let mut counts = label_counts(&labels, k);
        let moved = reseed_empty(&mut labels, &dist, &mut counts);
        reseeded += moved;
        let (sums, counts) = member_sums(x, d, k, &labels);
        let mut new = vec![0.0; k * d];
        for j in 0..k {
            // counts[j] ≥ 1 after re-seeding (≥ k distinct rows, n ≥ k).
            let c = counts[j].max(1) as f64;
            for (a, s) in new[j * d..(j + 1) * d].iter_mut().zip(&sums[j * d..]) {
                *a = s / c;
            }
        }
        let shift: f64 = sq_dist(&new, &centres);
        centres = new;
        if moved == 0 && labels == labels_old {
            converged = true;
            strict = true;
            break;
        }
        if tol > 0.0 && shift <= tol {
            converged = true;
            break;
        }
        labels_old.copy_from_slice(&labels);
    }
    if !strict {
        // Make the labels those of the returned centres.
        assign(x, d, &centres, &mut labels, &mut dist);
    } else {
        // The centres did not move, but refresh the distances for the SSE.
        for ((row, &l), dd) in x.chunks_exact(d).zip(&labels).zip(dist.iter_mut()) {
            *dd = sq_dist(row, &centres[l as usize * d..(l as usize + 1) * d]);
        }
    }
    let sse = dist.iter().sum();
    KMeans {
        centres,
        labels,
        sse,
        iterations,
        converged,
        reseeded,
        dim: d,
    }
}

fn label_counts(labels: &[u32], k: usize) -> Vec<usize> {
    let mut c = vec![0usize; k];
    for &l in labels {
        c[l as usize] += 1;
    }
    c
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    /// Three well-separated 2-D blobs, 10 rows each, in interleaved order.
    fn blobs() -> Vec<f64> {
        let centres = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
        let mut x = vec![];
        for i in 0..30 {
            let c = centres[i % 3];
            let t = i as f64;
            x.extend([c[0] + (t * 0.37).sin(), c[1] + (t * 0.71).cos()]);
        }
        x
    }

    #[test]
    fn params_rules() {
        assert!(KMeansParams::new(3).validate().is_ok());
        let field = |p: KMeansParams| match p.validate() {
            Err(CheckError::InvalidParam { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(KMeansParams::new(0)), "k");
        assert_eq!(
            field(KMeansParams {
                max_iter: 0,
                ..KMeansParams::new(2)
            }),
            "max_iter"
        );
        assert_eq!(
            field(KMeansParams {
                tol: -1.0,
                ..KMeansParams::new(2)
            }),
            "tol"
        );
        assert_eq!(
            field(KMeansParams {
                tol: f64::NAN,
                ..KMeansParams::new(2)
            }),
            "tol"
        );
        assert_eq!(
            field(KMeansParams {
                restarts: 0,
                ..KMeansParams::new(2)
            }),
            "restarts"
        );
        assert_eq!(
            field(KMeansParams {
                restarts: 2,
                ..KMeansParams::new(2).with_init(KMeansInit::Kkz)
            }),
            "restarts"
        );
        assert_eq!(
            field(KMeansParams::new(2).with_init(KMeansInit::Given(vec![1.0; 3]))),
            "init"
        );
        assert_eq!(
            field(KMeansParams::new(1).with_init(KMeansInit::Given(vec![f64::NAN]))),
            "init"
        );
    }

    #[test]
    fn separates_blobs_with_every_init() {
        let x = blobs();
        for init in [
            KMeansInit::Random,
            KMeansInit::Kkz,
            KMeansInit::Given(vec![1.0, 1.0, 9.0, 1.0, 1.0, 9.0]),
        ] {
            let km = KMeans::fit(&x, 2, &KMeansParams::new(3).with_init(init.clone())).unwrap();
            assert!(km.converged, "{init:?}");
            for i in 0..30 {
                assert_eq!(km.labels[i], km.labels[i % 3], "{init:?}");
            }
            assert_eq!(km.counts(), vec![10, 10, 10]);
            let sse: f64 = x
                .chunks(2)
                .zip(&km.labels)
                .map(|(r, &l)| sq_dist(r, km.centre(l as usize)))
                .sum();
            assert!((sse - km.sse).abs() <= 1e-12 * sse);
        }
    }

    #[test]
    fn kkz_picks_max_norm_then_farthest() {
        let x = [0.0, 0.0, 1.0, 0.0, 5.0, 5.0, -3.0, 0.0, 0.5, 0.5];
        // Norms²: 0, 1, 50, 9, 0.5 → row 2 first; farthest from (5,5): (-3,0)
        // (d² = 89) → row 3; then min distances: row0 min(50, 9) = 9, row1 min(41, 16)
        // = 16, row4 min(40.5, 12.5) = 12.5 → row 1.
        assert_eq!(kkz_seeds(&x, 2, 3).unwrap(), vec![2, 3, 1]);
        assert_eq!(kkz_seeds(&x, 2, 1).unwrap(), vec![2]);
        assert!(matches!(
            kkz_seeds(&x, 2, 6),
            Err(MathError::TooFewRows {
                got: 5,
                needed: 6,
                ..
            })
        ));
        let dup = [1.0, 1.0, 1.0, 1.0, 2.0, 2.0];
        assert!(matches!(
            kkz_seeds(&dup, 2, 3),
            Err(MathError::Degenerate {
                got: 2,
                needed: 3,
                ..
            })
        ));
    }

    #[test]
    fn random_init_is_seeded_and_restarts_keep_the_best() {
        let x = blobs();
        let a = KMeans::fit(&x, 2, &KMeansParams::new(3)).unwrap();
        let b = KMeans::fit(&x, 2, &KMeansParams::new(3)).unwrap();
        assert_eq!(a, b);
        let many = KMeans::fit(
            &x,
            2,
            &KMeansParams {
                restarts: 8,
                ..KMeansParams::new(5)
            },
        )
        .unwrap();
        for r in 0..8u64 {
            let seeds = random_rows(30, 5, 0, r);
            let one = lloyd(&x, 2, 5, gather_rows(&x, 2, &seeds), 300, 0.0);
            assert!(many.sse <= one.sse);
        }
    }

    #[test]
    fn empty_clusters_are_reseeded_not_panicked_on() {
        // Two centres far away from all data: both start empty.
        let x = blobs();
        let init = KMeansInit::Given(vec![0.0, 0.0, 1e6, 1e6, -1e6, -1e6]);
        let km = KMeans::fit(&x, 2, &KMeansParams::new(3).with_init(init)).unwrap();
        assert!(km.reseeded >= 2);
        assert!(km.counts().iter().all(|&c| c > 0));
        assert!(km.converged);
    }

    #[test]
    fn data_errors() {
        let x = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        assert!(matches!(
            KMeans::fit(&x, 2, &KMeansParams::new(2)),
            Err(MathError::Degenerate {
                got: 1,
                needed: 2,
                ..
            })
        ));
        assert!(matches!(
            KMeans::fit(&x, 2, &KMeansParams::new(4)),
            Err(MathError::TooFewRows {
                got: 3,
                needed: 4,
                ..
            })
        ));
        assert!(matches!(
            KMeans::fit(&[1.0, f64::INFINITY], 1, &KMeansParams::new(1)),
            Err(MathError::Check(CheckError::NonFinite { index: 1, .. }))
        ));
        let given = KMeansParams::new(2).with_init(KMeansInit::Given(vec![0.0; 6]));
        assert!(matches!(
            KMeans::fit(&blobs(), 2, &given),
            Err(MathError::Check(CheckError::Length { .. }))
        ));
        // k = 1: the mean, in one step plus the confirming one.
        let km = KMeans::fit(&[1.0, 2.0, 6.0], 1, &KMeansParams::new(1)).unwrap();
        assert_eq!(km.centres, vec![3.0]);
        assert_eq!(km.sse, 4.0 + 1.0 + 9.0);
    }

    #[test]
    fn max_iter_cap_and_tolerance() {
        let x = blobs();
        let init = KMeansInit::Given(vec![0.0, 0.0, 0.1, 0.0, 0.0, 0.1]);
        let capped = KMeans::fit(
            &x,
            2,
            &KMeansParams {
                max_iter: 1,
                ..KMeansParams::new(3).with_init(init.clone())
            },
        )
        .unwrap();
        assert_eq!(capped.iterations, 1);
        assert!(!capped.converged);
        // Labels are those of the returned centres.
        for (row, &l) in x.chunks(2).zip(&capped.labels) {
            assert_eq!(nearest(row, &capped.centres, 2).0, l as usize);
        }
        let loose = KMeans::fit(
            &x,
            2,
            &KMeansParams {
                tol: 1e3,
                ..KMeansParams::new(3).with_init(init)
            },
        )
        .unwrap();
        assert!(loose.converged && loose.iterations == 1);
    }
}
