//! PDDP with refinement, the deterministic divisive init of Ch. 7
//! (ALGORITHMS.md §7.1, Algorithm 3 corrected).
//!
//! ```text
//! X' = X without the outliers of §7.2 (optional, on by default)
//! clusters = [X']
//! while |clusters| < k:
//!     j = the cluster of LARGEST SSE_j = Σ ‖x − μ_j‖² (E30: Algorithm 3 prints
//!         "minimum"; SplitCriterion), skipping clusters of < d + 2 rows (A37,
//!         `min_split_rows`) and clusters that cannot be split (zero spread);
//!         ties to the lowest cluster index
//!     v = leading eigenvector of cov(cluster j) (terrain_dsp::Pca, sign of A11)
//!     child 1 = {v·(x − μ_j) ≤ 0}, child 2 = {> 0}  ("≤ projected mean")
//!     refine (Refinement): none | 2-means from the child means | 2-component
//!         GMM-EM from the child means, covariances, fractions | that GMM, then a
//!         2-component MRF-EM (S = 2, β = 0.5, A38), labels argmax q
//!     child 1 replaces cluster j, child 2 is appended
//! θ = member means, covariances (+ ridge) and fractions of the k clusters on X'
//! ```
//!
//! **A39.** The members of a subcluster are not contiguous in time; the MRF
//! refinement runs on the subsequence of its members in time order, so that
//! "direct neighbours" are adjacent members, cut wherever the original rows
//! change sequence ([`SubclusterNeighbours::Subsequence`]).
//! [`SubclusterNeighbours::Adjacent`] also cuts it between members that are
//! not adjacent in the original time order, which for S = 2 is the "mask the
//! non-members out" reading.
//!
//! **Failed refinements.** If a refinement fails (a singular covariance or an
//! empty component in its EM) or leaves a child empty, the unrefined PCA split
//! is kept and counted in [`Pddp::fallbacks`].
//!
//! Everything here is deterministic: the same input gives the same clusters,
//! bit for bit.

use terrain_dsp::Pca;

use super::outliers::{OutlierParams, OutlierRemoval};
use crate::error::{ClusterError, check_matrix, check_sequences, invalid};
use crate::gmm_em::{GmmEmParams, run as gmm_run};
use crate::mixture::GaussianMixture;
use crate::mrf_em::{MrfEm, MrfEmParams};
use terrain_math::kmeans::{KMeans, KMeansInit, KMeansParams, gather_rows};

/// How the two children of a split are refined (§7.4.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Refinement {
    /// Plain PDDP ("PCA").
    None,
    /// 2-means from the child means ("PCA-kmeans").
    KMeans,
    /// 2-component GMM-EM ("PCA-GMM").
    Gmm,
    /// 2-component GMM-EM, then 2-component MRF-EM ("PCA-MRF", the thesis's best).
    #[default]
    Mrf,
}

/// Which cluster is split next (§7.2.1, E30, E31).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum SplitCriterion {
    /// The largest SSE_j = Σ_{x∈j} ‖x − μ_j‖² (§7.2.1's heuristic; E30 default).
    #[default]
    LargestSse,
    /// The smallest SSE_j, as Algorithm 3 prints it.
    SmallestSse,
    /// The smallest per-cluster log-likelihood (E31)
    /// L_j = n_j ln(n_j/n) − (d n_j/2) ln 2π − (n_j/2) ln|Σ_j| − d n_j/2,
    /// Σ_j the member covariance plus the ridge.
    SmallestLogLikelihood,
}

/// Which members neighbour each other in the PCA-MRF refinement (A39).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum SubclusterNeighbours {
    /// Consecutive members in time order, within one sequence (default).
    #[default]
    Subsequence,
    /// Only members that are adjacent rows in the original time order.
    Adjacent,
}

/// Options of the divisive step. Defaults: largest SSE (E30), at least d + 2
/// rows to split (A37), subsequence neighbours (A39).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PddpOptions {
    /// Which cluster is split next.
    pub split: SplitCriterion,
    /// Fewest rows a cluster needs to be split; `None` is d + 2 (A37). ≥ 2.
    pub min_split_rows: Option<usize>,
    /// Neighbours of the PCA-MRF refinement.
    pub neighbours: SubclusterNeighbours,
}

/// Parameters of [`Pddp::fit`]. Defaults: PCA-MRF refinement, outlier removal
/// with k = 16, [`MrfEmParams::default`] (S = 2, β = 0.5, ridge 1e-6,
/// ε = 1e-3, 500 iterations) for the refining EM runs, [`PddpOptions::default`].
#[derive(Debug, Clone, PartialEq)]
pub struct PddpParams {
    /// Number of clusters, ≥ 1.
    pub k: usize,
    /// Refinement of each split.
    pub refinement: Refinement,
    /// Outlier removal before splitting; `None` keeps every row.
    pub outliers: Option<OutlierParams>,
    /// The refining EM runs: `neighbours`, `beta`, `kernel`, `boundary` for the
    /// MRF; `max_iter`, `tol`, `ridge`, `stop_rule` for the GMM and the MRF;
    /// `ridge` also for θ.
    pub em: MrfEmParams,
    /// Split order, minimum split size and the MRF's neighbours.
    pub options: PddpOptions,
}

impl PddpParams {
    /// k clusters with the given refinement, every other field at its default.
    pub fn new(k: usize, refinement: Refinement) -> Self {
        Self {
            k,
            refinement,
            outliers: Some(OutlierParams::default()),
            em: MrfEmParams::default(),
            options: PddpOptions::default(),
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        if self.k == 0 || u32::try_from(self.k).is_err() {
            return Err(invalid("k", self.k, "must be between 1 and u32::MAX"));
        }
        if let Some(m) = self.options.min_split_rows
            && m < 2
        {
            return Err(invalid(
                "min_split_rows",
                m,
                "a split needs at least 2 rows",
            ));
        }
        if let Some(o) = &self.outliers {
            o.validate()?;
        }
        self.em.validate()
    }
}

/// A fitted divisive init.
#[derive(Debug, Clone, PartialEq)]
pub struct Pddp {
    /// The initial θ: member statistics of the k clusters (on X').
    pub model: GaussianMixture,
    /// Members of each cluster, row indices into the full X, ascending.
    pub clusters: Vec<Vec<usize>>,
    /// The outlier step, if it ran.
    pub outliers: Option<OutlierRemoval>,
    /// Splits whose refinement failed and kept the plain PCA split.
    pub fallbacks: usize,
}

impl Pddp {
    /// Runs the divisive init on the row-major `n × d` matrix `x`, whose rows are
    /// the time-ordered sequences of `sequence_lengths`.
    ///
    /// Errors: bad parameters, matrix or sequences; fewer inliers than k
    /// ([`ClusterError::TooFewWindows`]); no cluster left that can be split
    /// before k are reached ([`ClusterError::DegenerateFeatures`]).
    pub fn fit(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &PddpParams,
    ) -> Result<Pddp, ClusterError> {
        params.validate()?;
        let n = check_matrix(x, d)?;
        check_sequences(sequence_lengths, n)?;
        let k = params.k;
        let outliers = params
            .outliers
            .as_ref()
            .map(|o| OutlierRemoval::fit(x, d, o))
            .transpose()?;
        let inliers = match &outliers {
            Some(o) => o.inliers(),
            None => (0..n).collect(),
        };
        if inliers.len() < k {
            return Err(ClusterError::TooFewWindows {
                what: "PDDP (inliers)",
                got: inliers.len(),
                needed: k,
                k,
            });
        }
        let mut sequence_of = Vec::with_capacity(n);
        for (s, &l) in sequence_lengths.iter().enumerate() {
            sequence_of.extend(std::iter::repeat_n(s, l));
        }
        let mut clusters = vec![inliers];
        let mut blocked = vec![false];
        let mut fallbacks = 0;
        let min_rows = params.options.min_split_rows.unwrap_or(d + 2);
        let total = clusters[0].len();
        while clusters.len() < k {
            let mut order: Vec<(usize, f64)> = clusters
                .iter()
                .enumerate()
                .filter(|(j, c)| !blocked[*j] && c.len() >= min_rows)
                .map(|(j, c)| {
                    let key = match params.options.split {
                        SplitCriterion::LargestSse => -sse(x, d, c),
                        SplitCriterion::SmallestSse => sse(x, d, c),
                        SplitCriterion::SmallestLogLikelihood => {
                            cluster_log_likelihood(x, d, c, total, params.em.ridge)
                        }
                    };
                    (j, key)
                })
                .collect();
            // Ascending key: the first one is split; ties to the lowest index.
            order.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            let mut split_done = false;
            for (j, _) in order {
                match split(x, d, &clusters[j], &sequence_of, params)? {
                    Some((a, b, fell_back)) => {
                        fallbacks += usize::from(fell_back);
                        clusters[j] = a;
                        clusters.push(b);
                        blocked.push(false);
                        split_done = true;
                        break;
                    }
                    None => blocked[j] = true,
                }
            }
            if !split_done {
                return Err(ClusterError::DegenerateFeatures {
                    what: "splittable clusters (≥ d + 2 rows of non-zero spread)",
                    got: clusters.len(),
                    needed: k,
                });
            }
        }
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        let mut all: Vec<(usize, u32)> = clusters
            .iter()
            .enumerate()
            .flat_map(|(j, c)| c.iter().map(move |&i| (i, j as u32)))
            .collect();
        all.sort_unstable();
        for (i, j) in all {
            rows.push(i);
            labels.push(j);
        }
        let model = GaussianMixture::from_labels(
            &gather_rows(x, d, &rows),
            d,
            &labels,
            k,
            params.em.ridge,
        )?;
        Ok(Pddp {
            model,
            clusters,
            outliers,
            fallbacks,
        })
    }
}

/// Σ ‖x − μ‖² over the members (two passes).
fn sse(x: &[f64], d: usize, members: &[usize]) -> f64 {
    let mut mean = vec![0.0; d];
    for &i in members {
        mean.iter_mut()
            .zip(&x[i * d..(i + 1) * d])
            .for_each(|(m, v)| *m += v);
    }
    mean.iter_mut().for_each(|m| *m /= members.len() as f64);
    members
        .iter()
        .map(|&i| terrain_math::kmeans::sq_dist(&x[i * d..(i + 1) * d], &mean))
        .sum()
}

/// E31's per-cluster L_j = n_j ln(n_j/n) − (d n_j/2) ln 2π − (n_j/2) ln|Σ_j| −
/// d n_j/2 = n_j ln(n_j/n) + n_j·(log_norm of N(μ_j, Σ_j)) − d n_j/2; −∞ if Σ_j
/// is singular even with the ridge (so that such a cluster is split first).
fn cluster_log_likelihood(x: &[f64], d: usize, members: &[usize], total: usize, ridge: f64) -> f64 {
    let nj = members.len() as f64;
    let sub = gather_rows(x, d, members);
    match terrain_dsp::Gaussian::fit_weighted(&sub, d, &vec![1.0; members.len()], ridge) {
        Ok(g) => nj * (nj / total as f64).ln() + nj * g.log_norm - 0.5 * d as f64 * nj,
        Err(_) => f64::NEG_INFINITY,
    }
}

/// Splits one cluster: `None` if the PCA split leaves a child empty; else the
/// two children and whether the refinement fell back to the PCA split.
#[allow(clippy::type_complexity)]
fn split(
    x: &[f64],
    d: usize,
    members: &[usize],
    sequence_of: &[usize],
    params: &PddpParams,
) -> Result<Option<(Vec<usize>, Vec<usize>, bool)>, ClusterError> {
    let sub = gather_rows(x, d, members);
    let pca = Pca::fit(&sub, d, 1)?;
    let v = &pca.components[..d];
    let pca_labels: Vec<u32> = sub
        .chunks_exact(d)
        .map(|row| {
            let z: f64 = row
                .iter()
                .zip(&pca.mean)
                .zip(v)
                .map(|((x, m), e)| (x - m) * e)
                .sum();
            u32::from(z > 0.0)
        })
        .collect();
    let ones = pca_labels.iter().filter(|&&l| l == 1).count();
    if ones == 0 || ones == pca_labels.len() {
        return Ok(None);
    }
    let refined = refine(&sub, d, members, sequence_of, &pca_labels, params);
    let (labels, fell_back) = match refined {
        Ok(l) if l.contains(&0) && l.contains(&1) => (l, false),
        _ => (pca_labels, params.refinement != Refinement::None),
    };
    let mut a = Vec::new();
    let mut b = Vec::new();
    for (&i, &l) in members.iter().zip(&labels) {
        if l == 0 { a.push(i) } else { b.push(i) }
    }
    Ok(Some((a, b, fell_back)))
}

/// The refinement of one PCA split, on the cluster's rows `sub`.
fn refine(
    sub: &[f64],
    d: usize,
    members: &[usize],
    sequence_of: &[usize],
    pca_labels: &[u32],
    params: &PddpParams,
) -> Result<Vec<u32>, ClusterError> {
    let em = &params.em;
    match params.refinement {
        Refinement::None => Ok(pca_labels.to_vec()),
        Refinement::KMeans => {
            let start = GaussianMixture::from_labels(sub, d, pca_labels, 2, 0.0)?;
            let centres = start
                .components
                .iter()
                .flat_map(|g| g.mean.iter().copied())
                .collect();
            let km = KMeans::fit(
                sub,
                d,
                &KMeansParams::new(2).with_init(KMeansInit::Given(centres)),
            )?;
            Ok(km.labels)
        }
        Refinement::Gmm | Refinement::Mrf => {
            let start = GaussianMixture::from_labels(sub, d, pca_labels, 2, em.ridge)?;
            let gmm_params = GmmEmParams {
                max_iter: em.max_iter,
                tol: em.tol,
                ridge: em.ridge,
                ..GmmEmParams::from_model(start.clone())
            };
            let gmm = gmm_run(sub, d, start, &gmm_params)?;
            if params.refinement == Refinement::Gmm {
                return Ok(gmm.labels);
            }
            // A39: the members' subsequence, cut where the sequence changes
            // (and, for `Adjacent`, between members that are not adjacent rows).
            let adjacent_only = params.options.neighbours == SubclusterNeighbours::Adjacent;
            let mut lens: Vec<usize> = Vec::new();
            for (m, &i) in members.iter().enumerate() {
                let joins = m > 0 && {
                    let p = members[m - 1];
                    sequence_of[i] == sequence_of[p] && (!adjacent_only || i == p + 1)
                };
                match lens.last_mut() {
                    Some(l) if joins => *l += 1,
                    _ => lens.push(1),
                }
            }
            let mrf = MrfEm::fit(sub, d, &lens, &gmm.model, em)?;
            Ok(mrf.labels)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_math::CheckError;

    /// Three blobs in time runs of 20 windows, plus two far outliers. (Three
    /// blobs placed symmetrically would put one on the first splitting plane.)
    fn data() -> Vec<f64> {
        let c = [[0.0, 0.0], [10.0, 0.0], [10.0, 5.0]];
        let mut x = vec![];
        for i in 0..120usize {
            let t = i as f64;
            let m = c[(i / 20) % 3];
            x.extend([m[0] + (t * 0.91).sin(), m[1] + (t * 1.73).cos()]);
        }
        x.extend([60.0, 60.0, -50.0, 70.0]);
        x
    }

    #[test]
    fn params_rules() {
        assert!(PddpParams::new(3, Refinement::Mrf).validate().is_ok());
        let field = |p: PddpParams| match p.validate() {
            Err(ClusterError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(PddpParams::new(0, Refinement::None)), "k");
        let mut p = PddpParams::new(2, Refinement::None);
        p.em.neighbours = 3;
        assert_eq!(field(p), "neighbours");
        let mut p = PddpParams::new(2, Refinement::None);
        p.outliers = Some(OutlierParams {
            knn: 0,
            ..OutlierParams::default()
        });
        assert_eq!(field(p), "knn");
    }

    #[test]
    fn every_variant_finds_the_blobs_deterministically() {
        let x = data();
        for r in [
            Refinement::None,
            Refinement::KMeans,
            Refinement::Gmm,
            Refinement::Mrf,
        ] {
            let p = PddpParams::new(3, r);
            let a = Pddp::fit(&x, 2, &[60, 62], &p).unwrap();
            let b = Pddp::fit(&x, 2, &[60, 62], &p).unwrap();
            assert_eq!(a, b, "{r:?}");
            let o = a.outliers.as_ref().unwrap();
            assert!(o.outliers[120] && o.outliers[121], "{r:?}");
            assert_eq!(a.fallbacks, 0);
            // A blob point may be flagged as an outlier too; every cluster must
            // be one whole blob otherwise.
            let inliers = 122 - o.count();
            assert!(inliers >= 117, "{}", o.count());
            assert_eq!(a.clusters.iter().map(Vec::len).sum::<usize>(), inliers);
            assert!(a.clusters.iter().all(|c| c.len() >= 38), "{r:?}");
            for c in &a.clusters {
                let blob = (c[0] / 20) % 3;
                assert!(c.iter().all(|&i| (i / 20) % 3 == blob), "{r:?}");
            }
        }
    }

    #[test]
    fn split_criteria_and_options() {
        let x = data();
        let base = PddpParams::new(3, Refinement::Mrf);
        let mut runs = vec![];
        for split in [
            SplitCriterion::LargestSse,
            SplitCriterion::SmallestSse,
            SplitCriterion::SmallestLogLikelihood,
        ] {
            for neighbours in [
                SubclusterNeighbours::Subsequence,
                SubclusterNeighbours::Adjacent,
            ] {
                let p = PddpParams {
                    options: PddpOptions {
                        split,
                        neighbours,
                        ..PddpOptions::default()
                    },
                    ..base.clone()
                };
                let r = Pddp::fit(&x, 2, &[60, 62], &p).unwrap();
                assert_eq!(r.clusters.len(), 3);
                runs.push((split, r));
            }
        }
        // The printed "smallest SSE" splits the compact blob first: a worse init
        // than the largest-SSE one, which separates all three blobs.
        let pure = |r: &Pddp| {
            r.clusters
                .iter()
                .all(|c| c.iter().all(|&i| (i / 20) % 3 == (c[0] / 20) % 3))
        };
        assert!(pure(&runs[0].1));
        assert_ne!(runs[0].1.clusters, runs[2].1.clusters);
        let big = PddpParams {
            options: PddpOptions {
                min_split_rows: Some(1000),
                ..PddpOptions::default()
            },
            ..base.clone()
        };
        assert!(matches!(
            Pddp::fit(&x, 2, &[60, 62], &big),
            Err(ClusterError::DegenerateFeatures { .. })
        ));
        let bad = PddpParams {
            options: PddpOptions {
                min_split_rows: Some(1),
                ..PddpOptions::default()
            },
            ..base
        };
        assert!(matches!(
            bad.validate(),
            Err(ClusterError::Check(CheckError::InvalidParam {
                field: "min_split_rows",
                ..
            }))
        ));
    }

    #[test]
    fn too_few_or_unsplittable() {
        let x = vec![1.0; 40];
        let p = PddpParams {
            outliers: None,
            ..PddpParams::new(2, Refinement::None)
        };
        assert!(matches!(
            Pddp::fit(&x, 2, &[20], &p),
            Err(ClusterError::DegenerateFeatures {
                got: 1,
                needed: 2,
                ..
            })
        ));
        assert!(matches!(
            Pddp::fit(&x[..2], 2, &[1], &PddpParams::new(2, Refinement::None)),
            Err(ClusterError::TooFewWindows { .. })
        ));
    }
}
