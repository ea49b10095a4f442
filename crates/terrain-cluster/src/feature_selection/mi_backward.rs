//! MI backward selection, the thesis's method ("MI_r", ALGORITHMS.md §8.3,
//! dissertation §8.3.1):
//!
//! ```text
//! A = all columns (the 64 DAS bins, or a multi-channel stack)
//! while |A| > target:
//!     labels = pipeline(X[:, A])                      (§8.1)
//!     MI_f = KSG(X[:, f], labels) for f ∈ A           (continuous vs discrete, k = 3)
//!     remove the min(r, |A| − target) columns of smallest MI
//!         (ties: the higher column index goes first, A43)
//! return A
//! ```
//!
//! E35: the thesis says MI_56 removes "all but 6 features in a single
//! iteration", which does not match 64 − 6 = 58; with the min() rule r = 56
//! goes 64 → 8 → 6 (A44). r ≥ |A| − target in one step is the one-shot
//! "combined filter-wrapper" (cluster once, keep the top target by MI).
//! The thesis compares r ∈ [`THESIS_REMOVAL_STEPS`]; r = 8 was best (Table 8.1).
//!
//! MI is computed on the input columns as given: KSG counts are invariant
//! under the per-column z-score the pipeline applies.

use std::sync::Arc;

use terrain_dsp::FeatureConfig;

use super::error::{
    SelectionError, check_len, check_matrix, check_target, gather_columns, invalid,
};
use super::ksg::{KsgMutualInformation, KsgParams};
use super::pipeline::{ClusteringPipeline, PipelineParams};
use super::selected::SelectedFeatures;

/// The removal steps r compared in the thesis (Table 8.1).
pub const THESIS_REMOVAL_STEPS: [usize; 5] = [1, 2, 4, 8, 56];

/// The thesis's target size (the dimension of LB, §8.4.1).
pub const DEFAULT_TARGET: usize = 6;

/// Parameters of [`MiBackward::run`]. Defaults: r = 8 (the thesis's best),
/// target 6, the default pipeline, KSG k = 3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MiBackwardParams {
    /// Columns removed per iteration (at most), ≥ 1.
    pub r: usize,
    /// Number of columns to keep, ≥ 1 and at most the input dimension.
    pub target: usize,
    /// The clustering pipeline (its `k` is the number of clusters).
    pub pipeline: PipelineParams,
    /// The MI estimator.
    pub ksg: KsgParams,
}

impl MiBackwardParams {
    /// k clusters, every other field at its default.
    pub fn new(k: usize) -> Self {
        Self {
            r: 8,
            target: DEFAULT_TARGET,
            pipeline: PipelineParams::new(k),
            ksg: KsgParams::default(),
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SelectionError> {
        if self.r == 0 {
            return Err(invalid("r", 0, "must remove at least one column per step"));
        }
        if self.target == 0 {
            return Err(invalid("target", 0, "must keep at least one column"));
        }
        self.pipeline.validate()?;
        self.ksg.validate()
    }
}

/// One iteration of the backward search.
#[derive(Debug, Clone, PartialEq)]
pub struct MiBackwardStep {
    /// The active columns that were clustered, ascending.
    pub active: Vec<usize>,
    /// MI (nats) of each active column with the labels, in `active` order.
    pub mi: Vec<f64>,
    /// The columns removed, in removal order.
    pub removed: Vec<usize>,
    /// The neighbour count S̄ the pipeline's MRF used.
    pub neighbours: usize,
}

/// The result of MI backward selection.
#[derive(Debug, Clone, PartialEq)]
pub struct MiBackward {
    /// The kept columns, ascending.
    pub selected: Vec<usize>,
    /// Every iteration, in order.
    pub steps: Vec<MiBackwardStep>,
}

impl MiBackward {
    /// Selects `params.target` of the `d` columns of the row-major `n × d`
    /// matrix `x` (time-ordered sequences of `sequence_lengths`).
    ///
    /// Errors: bad parameters or matrix, target > d, a failed pipeline run or
    /// MI estimate.
    pub fn run(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &MiBackwardParams,
    ) -> Result<MiBackward, SelectionError> {
        // Validate first, so that errors come in the order of `run_with`.
        params.validate()?;
        let ksg = KsgMutualInformation::new(params.ksg)?;
        Self::run_with(
            x,
            d,
            params,
            |active| {
                let sub = gather_columns(x, d, active);
                let run = ClusteringPipeline::run(
                    &sub,
                    active.len(),
                    sequence_lengths,
                    &params.pipeline,
                )?;
                Ok(Arc::new(Clustered {
                    neighbours: run.neighbours,
                    labels: run.labels,
                }))
            },
            |active, labels| ksg.per_column(&gather_columns(x, d, active), active.len(), labels),
        )
    }

    /// The loop of [`run`](Self::run) with its two steps supplied:
    /// `cluster(active)` must return what the pipeline with
    /// `params.pipeline` gives on the columns `active` of `x`, and
    /// `rank(active, labels)` the KSG MI of those columns with `labels`
    /// (the consensus serves both from caches shared across candidate k).
    pub(crate) fn run_with(
        x: &[f64],
        d: usize,
        params: &MiBackwardParams,
        mut cluster: impl FnMut(&[usize]) -> Result<Arc<Clustered>, SelectionError>,
        mut rank: impl FnMut(&[usize], &[u32]) -> Result<Vec<f64>, SelectionError>,
    ) -> Result<MiBackward, SelectionError> {
        params.validate()?;
        check_target(
            x,
            d,
            params.target,
            "cannot keep more columns than the matrix has",
        )?;
        KsgMutualInformation::new(params.ksg)?;
        let mut active: Vec<usize> = (0..d).collect();
        let mut steps = Vec::new();
        while active.len() > params.target {
            let run = cluster(&active)?;
            let mi = rank(&active, &run.labels)?;
            let count = params.r.min(active.len() - params.target);
            let removed = smallest(&active, &mi, count);
            steps.push(MiBackwardStep {
                active: active.clone(),
                mi,
                removed: removed.clone(),
                neighbours: run.neighbours,
            });
            active.retain(|c| !removed.contains(c));
        }
        Ok(MiBackward {
            selected: active,
            steps,
        })
    }

    /// The selection as columns of `base` (whose stack must be the matrix that
    /// was selected from), with names and centre frequencies.
    pub fn to_features(&self, base: FeatureConfig) -> Result<SelectedFeatures, SelectionError> {
        SelectedFeatures::from_columns(base, self.selected.clone())
    }
}

/// What MI backward needs of one clustering.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Clustered {
    /// The pipeline's labels.
    pub(crate) labels: Vec<u32>,
    /// The neighbour count S̄ its MRF used.
    pub(crate) neighbours: usize,
}

/// The `count` columns of `cols` with the smallest `score`, smallest first;
/// equal scores put the higher column index first (A43).
pub(crate) fn smallest(cols: &[usize], score: &[f64], count: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..cols.len()).collect();
    order.sort_by(|&a, &b| score[a].total_cmp(&score[b]).then(cols[b].cmp(&cols[a])));
    order.iter().take(count).map(|&i| cols[i]).collect()
}

/// KSG MI of every column of `x` against `labels`, in parallel (the ranking
/// step of MI backward, PCA-MI and MI-binning).
pub(crate) fn mi_ranking(
    x: &[f64],
    d: usize,
    labels: &[u32],
    ksg: &KsgParams,
) -> Result<Vec<f64>, SelectionError> {
    let n = check_matrix("feature matrix", x, d)?;
    check_len("labels", labels.len(), n)?;
    KsgMutualInformation::new(*ksg)?.per_column(x, d, labels)
}

/// The `count` columns of largest score, largest first; equal scores keep the
/// lower index first.
pub(crate) fn largest(score: &[f64], count: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..score.len()).collect();
    order.sort_by(|&a, &b| score[b].total_cmp(&score[a]).then(a.cmp(&b)));
    order.truncate(count);
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_data::uniforms;
    use terrain_math::CheckError;

    #[test]
    fn params_rules() {
        assert!(MiBackwardParams::new(3).validate().is_ok());
        let field = |p: MiBackwardParams| match p.validate() {
            Err(SelectionError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            field(MiBackwardParams {
                r: 0,
                ..MiBackwardParams::new(3)
            }),
            "r"
        );
        assert_eq!(
            field(MiBackwardParams {
                target: 0,
                ..MiBackwardParams::new(3)
            }),
            "target"
        );
        assert_eq!(
            field(MiBackwardParams {
                pipeline: PipelineParams::new(0),
                ..MiBackwardParams::new(3)
            }),
            "k"
        );
        let mut p = MiBackwardParams::new(3);
        p.ksg.k = 0;
        assert_eq!(field(p), "k");
    }

    #[test]
    fn removal_order_and_ties_a43() {
        // Equal scores: the higher column index goes first.
        assert_eq!(
            smallest(&[2, 5, 7, 9], &[0.3, 0.1, 0.1, 0.2], 3),
            vec![7, 5, 9]
        );
        assert_eq!(largest(&[0.3, 0.5, 0.5, 0.1], 3), vec![1, 2, 0]);
    }

    #[test]
    fn removal_steps_e35() {
        // 64 → 8 → 6 for r = 56, 64 → 56 → … → 8 → 6 for r = 8.
        let steps = |r: usize| {
            let mut a = 64usize;
            let mut v = vec![a];
            while a > 6 {
                a -= r.min(a - 6);
                v.push(a);
            }
            v
        };
        assert_eq!(steps(56), vec![64, 8, 6]);
        assert_eq!(steps(8), vec![64, 56, 48, 40, 32, 24, 16, 8, 6]);
    }

    #[test]
    fn keeps_the_informative_columns() {
        // 6 columns; columns 1 and 4 carry three runs, the others are noise.
        let n = 240;
        let mut noise = uniforms(7);
        let x: Vec<f64> = (0..n)
            .flat_map(|i| {
                let c = ((i / 20) % 3) as f64;
                let mut row = [0.0; 6];
                for (j, v) in row.iter_mut().enumerate() {
                    *v = noise() + if j == 1 || j == 4 { 3.0 * c } else { 0.0 };
                }
                row
            })
            .collect();
        let p = MiBackwardParams {
            r: 1,
            target: 2,
            ..MiBackwardParams::new(3)
        };
        let sel = MiBackward::run(&x, 6, &[n], &p).unwrap();
        assert_eq!(sel.selected, vec![1, 4]);
        assert_eq!(sel.steps.len(), 4);
        assert!(sel.steps.iter().all(|s| s.removed.len() == 1));
        assert!(MiBackward::run(&x, 6, &[n], &MiBackwardParams { target: 7, ..p }).is_err());
    }
}
