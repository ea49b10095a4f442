//! Cluster purity and majority, the purity-threshold aggregation of clusters, and
//! Split (dissertation §9.3.2; ALGORITHMS.md §10, A55, E50).

use serde::{Deserialize, Serialize};

use super::contingency::{DenseLabels, check_lengths};
use super::{Contingency, MetricsError};

/// Parameters of [`purity_aggregation`].
///
/// A config-file section: unknown fields are rejected and missing ones take their
/// defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AggregationParams {
    /// A cluster is merged into its majority class's new label when its purity is
    /// strictly greater than this. Default
    /// [`DEFAULT_PURITY_THRESHOLD`](Self::DEFAULT_PURITY_THRESHOLD) = 0.95
    /// (§9.3.2); must be finite and in [0, 1).
    pub purity_threshold: f64,
}

impl AggregationParams {
    /// The thesis's purity threshold, 0.95 (§9.3.2).
    pub const DEFAULT_PURITY_THRESHOLD: f64 = 0.95;

    /// Parameters with the given purity threshold, validated.
    ///
    /// # Errors
    ///
    /// As [`validate`](Self::validate).
    pub fn new(purity_threshold: f64) -> Result<Self, MetricsError> {
        let params = Self { purity_threshold };
        params.validate()?;
        Ok(params)
    }

    /// Checks the parameters.
    ///
    /// # Errors
    ///
    /// [`MetricsError::InvalidPurityThreshold`] unless `purity_threshold` is finite
    /// and in [0, 1): purity is at most 1, so a threshold of 1 or more would never
    /// merge anything, and a negative or NaN one is meaningless.
    pub fn validate(&self) -> Result<(), MetricsError> {
        let t = self.purity_threshold;
        if t.is_finite() && (0.0..1.0).contains(&t) {
            Ok(())
        } else {
            Err(MetricsError::InvalidPurityThreshold { value: t })
        }
    }
}

impl Default for AggregationParams {
    fn default() -> Self {
        Self {
            purity_threshold: Self::DEFAULT_PURITY_THRESHOLD,
        }
    }
}

/// Purity and majority class of one predicted cluster.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[non_exhaustive]
pub struct ClusterPurity {
    /// The cluster label.
    pub cluster: u32,
    /// |l|, the number of samples in the cluster; > 0.
    pub size: usize,
    /// Majority(l): the truth class with the most samples in the cluster; ties go
    /// to the lowest class label (A2).
    pub majority: u32,
    /// Number of samples of the majority class in the cluster.
    pub majority_count: usize,
    /// Purity(l) = majority_count / size, in (0, 1].
    pub purity: f64,
}

/// Split(class j): the number of clusters whose majority is class j.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub struct ClassSplit {
    /// The truth class label.
    pub class: u32,
    /// Σ_{l=1}^{k_est} 1[Majority(l) = j]; 0 if no cluster has this majority.
    pub clusters: usize,
}

/// One label of an [`Aggregation`]: either the new label L_j of all clusters
/// merged into class j, or one cluster kept as it was.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub struct AggregatedGroup {
    /// The new label, the index of this group in [`Aggregation::groups`].
    pub label: u32,
    /// `Some(j)` for L_j, the merged clusters whose majority is class j and whose
    /// purity exceeds the threshold; `None` for a kept cluster.
    pub class: Option<u32>,
    /// The original cluster labels in this group, sorted; exactly one for a kept
    /// cluster.
    pub clusters: Vec<u32>,
}

/// Result of [`purity_aggregation`]: a new labelling of the samples and what each
/// new label stands for.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Aggregation {
    labels: Vec<u32>,
    groups: Vec<AggregatedGroup>,
}

impl Aggregation {
    /// The new label of every sample, dense (0..k_est) in order of first appearance.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// The new labelling, by value.
    pub fn into_labels(self) -> Vec<u32> {
        self.labels
    }

    /// k_est after aggregation: the number of distinct new labels.
    pub fn k_est(&self) -> usize {
        self.groups.len()
    }

    /// What each new label stands for; `groups()[l].label == l`.
    pub fn groups(&self) -> &[AggregatedGroup] {
        &self.groups
    }
}

impl Contingency {
    /// Purity and majority per column, in column order.
    fn column_majorities(&self) -> Vec<(usize, usize)> {
        // (row, count) of the majority of each column; every column has a cell.
        let mut best: Vec<Option<(usize, usize)>> = vec![None; self.n_cols()];
        let labels = self.row_labels();
        for c in self.cells() {
            let better = match best[c.col] {
                None => true,
                Some((row, count)) => {
                    c.count > count || (c.count == count && labels[c.row] < labels[row])
                }
            };
            if better {
                best[c.col] = Some((c.row, c.count));
            }
        }
        best.into_iter().map(|b| b.unwrap_or((0, 0))).collect()
    }

    /// Purity and majority of every predicted cluster, in cluster-label order
    /// (§9.3.2, ALGORITHMS.md §10):
    ///
    /// ```text
    /// Purity(l)   = max_j    |{x ∈ l : y = j}| / |l|
    /// Majority(l) = argmax_j |{x ∈ l : y = j}|      (ties: lowest class label, A2)
    /// ```
    pub fn cluster_purities(&self) -> Vec<ClusterPurity> {
        let mut purities: Vec<ClusterPurity> = self
            .column_majorities()
            .into_iter()
            .enumerate()
            .map(|(col, (row, count))| {
                let size = self.col_sums()[col];
                ClusterPurity {
                    cluster: self.col_labels()[col],
                    size,
                    majority: self.row_labels()[row],
                    majority_count: count,
                    purity: count as f64 / size as f64,
                }
            })
            .collect();
        purities.sort_unstable_by_key(|p| p.cluster);
        purities
    }

    /// Split(class j) = Σ_{l=1}^{k_est} 1[Majority(l) = j] for every truth class, in
    /// class-label order, with the bare majority (no purity threshold) (§9.3.2,
    /// ALGORITHMS.md §10, E50: the sum runs over the k_est clusters, not to k).
    /// The splits sum to k_est.
    pub fn split(&self) -> Vec<ClassSplit> {
        let mut clusters = vec![0usize; self.n_rows()];
        for (row, _) in self.column_majorities() {
            clusters[row] += 1;
        }
        let mut split: Vec<ClassSplit> = self
            .row_labels()
            .iter()
            .zip(clusters)
            .map(|(&class, clusters)| ClassSplit { class, clusters })
            .collect();
        split.sort_unstable_by_key(|s| s.class);
        split
    }
}

/// Purity and majority of every cluster of `pred` against the classes `truth`; see
/// [`Contingency::cluster_purities`] (§9.3.2, ALGORITHMS.md §10).
///
/// # Errors
///
/// As [`Contingency::new`].
pub fn cluster_purities(truth: &[u32], pred: &[u32]) -> Result<Vec<ClusterPurity>, MetricsError> {
    Ok(Contingency::new(truth, pred)?.cluster_purities())
}

/// Split(class j) = Σ_{l=1}^{k_est} 1[Majority(l) = j], the number of clusters of
/// `pred` whose bare majority is class j, for every class of `truth`; summed over
/// the classes it gives k_est (§9.3.2, ALGORITHMS.md §10, E50). See
/// [`Contingency::split`].
///
/// # Errors
///
/// As [`Contingency::new`].
pub fn split(truth: &[u32], pred: &[u32]) -> Result<Vec<ClassSplit>, MetricsError> {
    Ok(Contingency::new(truth, pred)?.split())
}

/// Purity aggregation before ARI/AMI (§9.3.2, ALGORITHMS.md §10, A55): for each
/// class j, the clusters C_j = {l : Purity(l) > threshold and Majority(l) = j} are
/// merged into one new label L_j; every other cluster keeps a label of its own.
///
/// The new labels are dense, 0..k_est in order of first appearance in `pred`'s
/// sample order, and [`Aggregation::groups`] tells which are the L_j and which
/// are kept clusters. k_est after aggregation, [`Aggregation::k_est`], is the
/// number of distinct new labels. Purity is compared in f64 as
/// `count / size > threshold`.
///
/// ```
/// use terrain_eval::metrics::{AggregationParams, adjusted_rand_index, purity_aggregation};
///
/// // Class 1 split over two pure clusters (a refinement, Fig. 9.1).
/// let truth = [0, 0, 0, 1, 1, 1, 1];
/// let pred = [4, 4, 4, 5, 5, 6, 6];
/// let agg = purity_aggregation(&truth, &pred, &AggregationParams::default())?;
/// assert_eq!(agg.k_est(), 2);
/// assert_eq!(agg.labels(), &[0, 0, 0, 1, 1, 1, 1]);
/// assert_eq!(adjusted_rand_index(&truth, agg.labels())?, 1.0);
/// # Ok::<(), terrain_eval::metrics::MetricsError>(())
/// ```
///
/// # Errors
///
/// [`MetricsError::InvalidPurityThreshold`] from [`AggregationParams::validate`],
/// then as [`Contingency::new`].
pub fn purity_aggregation(
    truth: &[u32],
    pred: &[u32],
    params: &AggregationParams,
) -> Result<Aggregation, MetricsError> {
    params.validate()?;
    check_lengths(truth.len(), pred.len())?;
    let cols = DenseLabels::new(pred);
    let table = Contingency::from_dense(&DenseLabels::new(truth), &cols);

    /// What a column of the table becomes.
    #[derive(Clone, Copy, PartialEq, Eq, Hash)]
    enum Key {
        Merged(usize),
        Kept(usize),
    }
    let keys: Vec<Key> = table
        .column_majorities()
        .into_iter()
        .enumerate()
        .map(|(col, (row, count))| {
            let purity = count as f64 / table.col_sums()[col] as f64;
            if purity > params.purity_threshold {
                Key::Merged(row)
            } else {
                Key::Kept(col)
            }
        })
        .collect();

    // New label of each key, in order of first appearance over the samples.
    let mut label_of_key: std::collections::HashMap<Key, u32> = Default::default();
    let mut groups: Vec<AggregatedGroup> = Vec::new();
    let mut label_of_col: Vec<Option<u32>> = vec![None; table.n_cols()];
    let labels: Vec<u32> = cols
        .index
        .iter()
        .map(|&col| {
            if let Some(label) = label_of_col[col] {
                return label;
            }
            let key = keys[col];
            // At most k_est ≤ N ≤ u32::MAX groups, so the label fits in u32.
            let label = *label_of_key.entry(key).or_insert_with(|| {
                let label = groups.len() as u32;
                groups.push(AggregatedGroup {
                    label,
                    class: match key {
                        Key::Merged(row) => Some(table.row_labels()[row]),
                        Key::Kept(_) => None,
                    },
                    clusters: Vec::new(),
                });
                label
            });
            groups[label as usize]
                .clusters
                .push(table.col_labels()[col]);
            label_of_col[col] = Some(label);
            label
        })
        .collect();
    for group in &mut groups {
        group.clusters.sort_unstable();
    }
    Ok(Aggregation { labels, groups })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_aggregation(truth: &[u32], pred: &[u32]) -> Aggregation {
        purity_aggregation(truth, pred, &AggregationParams::default()).unwrap()
    }

    #[test]
    fn purity_and_majority() {
        let truth = [0, 0, 1, 1, 1, 2, 2, 2, 2, 0];
        let pred = [7, 7, 7, 3, 3, 3, 3, 3, 3, 9];
        let p = cluster_purities(&truth, &pred).unwrap();
        assert_eq!(p.iter().map(|p| p.cluster).collect::<Vec<_>>(), [3, 7, 9]);
        // cluster 3: classes 1,1,2,2,2,2 → majority 2, purity 4/6
        assert_eq!((p[0].majority, p[0].majority_count, p[0].size), (2, 4, 6));
        assert_eq!(p[0].purity, 4.0 / 6.0);
        // cluster 7: 0,0,1 → majority 0, purity 2/3
        assert_eq!((p[1].majority, p[1].purity), (0, 2.0 / 3.0));
        assert_eq!((p[2].majority, p[2].purity), (0, 1.0));
    }

    #[test]
    fn majority_ties_go_to_the_lowest_class() {
        // Cluster 5 holds one sample each of classes 8 and 3 (8 appears first).
        let p = cluster_purities(&[8, 3], &[5, 5]).unwrap();
        assert_eq!((p[0].majority, p[0].purity), (3, 0.5));
        let s = split(&[8, 3], &[5, 5]).unwrap();
        assert_eq!(
            s,
            [
                ClassSplit {
                    class: 3,
                    clusters: 1
                },
                ClassSplit {
                    class: 8,
                    clusters: 0
                }
            ]
        );
    }

    #[test]
    fn split_counts_bare_majorities_and_sums_to_k_est() {
        // Clusters 0, 1, 2 have majority class 0 (purities 1, 3/4, 1/2 tie → 0);
        // cluster 3 has majority class 1; class 2 is nobody's majority.
        let truth = [0, 0, 0, 0, 0, 1, 0, 1, 1, 1, 2];
        let pred = [0, 0, 1, 1, 1, 1, 2, 2, 3, 3, 3];
        let s = split(&truth, &pred).unwrap();
        let counts: Vec<(u32, usize)> = s.iter().map(|s| (s.class, s.clusters)).collect();
        assert_eq!(counts, [(0, 3), (1, 1), (2, 0)]);
        assert_eq!(s.iter().map(|s| s.clusters).sum::<usize>(), 4);
    }

    #[test]
    fn merges_pure_clusters_per_class() {
        // Clusters 10, 11 pure class 0; cluster 12 pure class 1; cluster 13 mixed.
        let truth = [0, 0, 0, 0, 1, 1, 1, 0, 1];
        let pred = [10, 10, 11, 11, 12, 12, 13, 13, 13];
        let agg = default_aggregation(&truth, &pred);
        assert_eq!(agg.k_est(), 3);
        assert_eq!(agg.labels(), &[0, 0, 0, 0, 1, 1, 2, 2, 2]);
        let g = agg.groups();
        assert_eq!(
            (g[0].class, g[0].clusters.as_slice()),
            (Some(0), &[10, 11][..])
        );
        assert_eq!((g[1].class, g[1].clusters.as_slice()), (Some(1), &[12][..]));
        assert_eq!((g[2].class, g[2].clusters.as_slice()), (None, &[13][..]));
        assert!(g.iter().enumerate().all(|(i, g)| g.label as usize == i));
    }

    #[test]
    fn purity_must_exceed_the_threshold_strictly() {
        // 19 of 20 is exactly 0.95: not merged at the default threshold.
        let mut truth = vec![0; 19];
        truth.push(1);
        truth.extend([0; 20]);
        let pred: Vec<u32> = (0..40).map(|i| u32::from(i >= 20)).collect();
        let agg = default_aggregation(&truth, &pred);
        assert_eq!(agg.k_est(), 2);
        assert_eq!(agg.groups()[0].class, None);
        assert_eq!(agg.groups()[1].class, Some(0));
        // With a threshold of 0.9 both clusters merge into L_0.
        let params = AggregationParams::new(0.9).unwrap();
        let agg = purity_aggregation(&truth, &pred, &params).unwrap();
        assert_eq!(agg.k_est(), 1);
        assert_eq!(agg.into_labels(), vec![0; 40]);
    }

    #[test]
    fn default_threshold_is_0_95() {
        assert_eq!(AggregationParams::default().purity_threshold, 0.95);
        let parsed: AggregationParams = serde_json::from_str("{}").unwrap();
        assert_eq!(parsed, AggregationParams::default());
        let parsed: AggregationParams =
            serde_json::from_str(r#"{"purity_threshold": 0.8}"#).unwrap();
        assert_eq!(parsed.purity_threshold, 0.8);
        assert!(serde_json::from_str::<AggregationParams>(r#"{"purity": 0.8}"#).is_err());
    }

    #[test]
    fn rejects_bad_threshold() {
        for t in [1.0, 1.5, -0.1, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let err = AggregationParams::new(t).unwrap_err();
            assert!(
                matches!(err, MetricsError::InvalidPurityThreshold { value } if value.to_bits() == t.to_bits()),
                "{t}: {err:?}"
            );
            let params = AggregationParams {
                purity_threshold: t,
            };
            assert!(purity_aggregation(&[0], &[0], &params).is_err());
        }
        assert!(AggregationParams::new(0.0).is_ok());
        assert!(AggregationParams::new(0.999).is_ok());
    }

    #[test]
    fn rejects_empty_input() {
        let params = AggregationParams::default();
        assert_eq!(
            purity_aggregation(&[], &[], &params),
            Err(MetricsError::Empty)
        );
        assert_eq!(cluster_purities(&[], &[]), Err(MetricsError::Empty));
        assert_eq!(split(&[], &[]), Err(MetricsError::Empty));
    }

    #[test]
    fn rejects_length_mismatch() {
        let e = MetricsError::LengthMismatch { truth: 1, pred: 2 };
        let params = AggregationParams::default();
        assert_eq!(purity_aggregation(&[0], &[0, 0], &params), Err(e));
        assert_eq!(cluster_purities(&[0], &[0, 0]), Err(e));
        assert_eq!(split(&[0], &[0, 0]), Err(e));
    }
}
