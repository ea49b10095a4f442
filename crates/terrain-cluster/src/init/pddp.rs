//! PDDP with refinement, the deterministic divisive init of Ch. 7
//! (ALGORITHMS.md §7.1, Algorithm 3 corrected).
//!
//! ```text
//! X' = X without the outliers of §7.2 (optional, on by default)
//! clusters = [X']
//! while |clusters| < k:
//!     j = the cluster of LARGEST SSE_j = Σ ‖x − μ_j‖² (E30: Algorithm 3 prints
//!         "minimum"), skipping clusters of < d + 2 rows (A37) and clusters that
//!         cannot be split (zero spread); ties to the lowest cluster index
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
//! change sequence.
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
use crate::kmeans::{KMeans, KMeansInit, KMeansParams, gather_rows};
use crate::mixture::GaussianMixture;
use crate::mrf_em::{MrfEm, MrfEmParams};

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

/// Parameters of [`Pddp::fit`]. Defaults: PCA-MRF refinement, outlier removal
/// with k = 16, and [`MrfEmParams::default`] (S = 2, β = 0.5, ridge 1e-6,
/// ε = 1e-3, 500 iterations) for the refining EM runs.
#[derive(Debug, Clone, PartialEq)]
pub struct PddpParams {
    /// Number of clusters, ≥ 1.
    pub k: usize,
    /// Refinement of each split.
    pub refinement: Refinement,
    /// Outlier removal before splitting; `None` keeps every row.
    pub outliers: Option<OutlierParams>,
    /// The refining EM runs: `neighbours`, `beta`, `kernel` for the MRF;
    /// `max_iter`, `tol`, `ridge` for the GMM and the MRF; `ridge` also for θ.
    pub em: MrfEmParams,
}

impl PddpParams {
    /// k clusters with the given refinement, every other field at its default.
    pub fn new(k: usize, refinement: Refinement) -> Self {
        Self {
            k,
            refinement,
            outliers: Some(OutlierParams::default()),
            em: MrfEmParams::default(),
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        if self.k == 0 || u32::try_from(self.k).is_err() {
            return Err(invalid("k", self.k, "must be between 1 and u32::MAX"));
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
        while clusters.len() < k {
            let mut order: Vec<(usize, f64)> = clusters
                .iter()
                .enumerate()
                .filter(|(j, c)| !blocked[*j] && c.len() >= d + 2)
                .map(|(j, c)| (j, sse(x, d, c)))
                .collect();
            order.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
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
        .map(|&i| crate::kmeans::sq_dist(&x[i * d..(i + 1) * d], &mean))
        .sum()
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
            // A39: the members' subsequence, cut where the sequence changes.
            let mut lens: Vec<usize> = Vec::new();
            let mut prev = usize::MAX;
            for &i in members {
                if sequence_of[i] == prev {
                    if let Some(l) = lens.last_mut() {
                        *l += 1;
                    }
                } else {
                    lens.push(1);
                    prev = sequence_of[i];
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
            Err(ClusterError::InvalidParam { field, .. }) => field,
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
