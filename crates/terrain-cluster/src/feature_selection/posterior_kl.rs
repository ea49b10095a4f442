//! Backward selection by the change of posteriors (Figueiredo, Jain and Law
//! 2003; "post_8" of Table 8.1; ALGORITHMS.md §8.5, dissertation §8.2.2):
//!
//! ```text
//! A = all columns
//! while |A| > target:
//!     fit the pipeline on A (§8.1) → W = p_i, the MRF posteriors (n × k)
//!     for f ∈ A:
//!         V_f = posteriors under the SAME θ marginalised to A ∖ {f}
//!               (μ_{−f}, Σ_{−f,−f}) with the same per-window priors π_i
//!         J(f) = (1/n) Σ_i Σ_m W_im ln(W_im / V_f,im)
//!     remove the min(8, |A| − target) columns of smallest J
//!         (ties: the higher column index first, as A43)
//! ```
//!
//! A small J(f) means that dropping f hardly changes the posteriors, so f is
//! "non-useful". E38: the thesis writes c_{i,U} for x_{i,U}, y_N for f_N and
//! p(z|·) for p(c|·). KL terms use 0·ln 0 = 0 and V floored at 1e-300 (§0).
//! The marginal Gaussians are refactorised without a ridge (θ already holds
//! one).

use rayon::prelude::*;
use terrain_dsp::{FeatureConfig, Gaussian, log_space};

use super::error::{SelectionError, check_target, gather_columns, invalid};
use super::mi_backward::{DEFAULT_TARGET, smallest};
use super::pipeline::{ClusteringPipeline, PipelineParams};
use super::selected::SelectedFeatures;
use crate::{ClusterError, Posteriors};

/// Parameters of [`PosteriorKl::run`]. Defaults: 8 columns removed per step
/// ("post_8"), target 6, the default pipeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PosteriorKlParams {
    /// Columns removed per iteration (at most), ≥ 1.
    pub remove_per_step: usize,
    /// Number of columns to keep, ≥ 1 and at most the input dimension.
    pub target: usize,
    /// The clustering pipeline (its `k` is the number of clusters).
    pub pipeline: PipelineParams,
}

impl PosteriorKlParams {
    /// k clusters, every other field at its default.
    pub fn new(k: usize) -> Self {
        Self {
            remove_per_step: 8,
            target: DEFAULT_TARGET,
            pipeline: PipelineParams::new(k),
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SelectionError> {
        if self.remove_per_step == 0 {
            return Err(invalid(
                "remove_per_step",
                0,
                "must remove at least one column per step",
            ));
        }
        if self.target == 0 {
            return Err(invalid("target", 0, "must keep at least one column"));
        }
        self.pipeline.validate()
    }
}

/// One iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct PosteriorKlStep {
    /// The active columns that were clustered, ascending.
    pub active: Vec<usize>,
    /// J(f) per active column, in `active` order.
    pub divergence: Vec<f64>,
    /// The columns removed, in removal order.
    pub removed: Vec<usize>,
}

/// The result of the posterior-KL backward search.
#[derive(Debug, Clone, PartialEq)]
pub struct PosteriorKl {
    /// The kept columns, ascending.
    pub selected: Vec<usize>,
    /// Every iteration, in order.
    pub steps: Vec<PosteriorKlStep>,
}

impl PosteriorKl {
    /// Selects `params.target` of the `d` columns of the row-major `n × d`
    /// matrix `x` (time-ordered sequences of `sequence_lengths`).
    pub fn run(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &PosteriorKlParams,
    ) -> Result<PosteriorKl, SelectionError> {
        params.validate()?;
        check_target(
            x,
            d,
            params.target,
            "cannot keep more columns than the matrix has",
        )?;
        let mut active: Vec<usize> = (0..d).collect();
        let mut steps = Vec::new();
        while active.len() > params.target {
            let sub = gather_columns(x, d, &active);
            let run =
                ClusteringPipeline::run(&sub, active.len(), sequence_lengths, &params.pipeline)?;
            let divergence = drop_one_divergences(&run)?;
            let count = params.remove_per_step.min(active.len() - params.target);
            let removed = smallest(&active, &divergence, count);
            steps.push(PosteriorKlStep {
                active: active.clone(),
                divergence,
                removed: removed.clone(),
            });
            active.retain(|c| !removed.contains(c));
        }
        Ok(PosteriorKl {
            selected: active,
            steps,
        })
    }

    /// The selection as columns of `base`.
    pub fn to_features(&self, base: FeatureConfig) -> Result<SelectedFeatures, SelectionError> {
        SelectedFeatures::from_columns(base, self.selected.clone())
    }
}

/// J(f) for every column f of a pipeline run (d ≥ 2): the mean KL divergence
/// of the MRF posteriors from those of the model marginalised without f.
pub fn drop_one_divergences(run: &ClusteringPipeline) -> Result<Vec<f64>, SelectionError> {
    let d = run.d;
    if d < 2 {
        return Err(invalid(
            "d",
            d,
            "marginalising a column needs at least 2 columns",
        ));
    }
    let w = &run.mrf.posteriors;
    (0..d)
        .into_par_iter()
        .map(|f| {
            let v = marginal_posteriors(run, f)?;
            Ok(mean_kl(w, &v))
        })
        .collect()
}

/// Posteriors under θ without column f and the MRF's per-window priors.
fn marginal_posteriors(run: &ClusteringPipeline, f: usize) -> Result<Posteriors, SelectionError> {
    let d = run.d;
    let keep: Vec<usize> = (0..d).filter(|&c| c != f).collect();
    let dm = keep.len();
    let comps = run
        .mrf
        .components
        .iter()
        .enumerate()
        .map(|(j, g)| {
            let cov = g.covariance();
            let mean = keep.iter().map(|&a| g.mean[a]).collect();
            let cov = &cov;
            let sub: Vec<f64> = keep
                .iter()
                .flat_map(|&a| keep.iter().map(move |&b| cov[a * d + b]))
                .collect();
            Gaussian::new(mean, &sub, 0.0).map_err(|_| {
                SelectionError::Cluster(ClusterError::SingularCovariance {
                    component: j,
                    iteration: 0,
                    dim: dm,
                    ridge: 0.0,
                })
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let xm = gather_columns(&run.x, d, &keep);
    let k = comps.len();
    let mut scores = vec![0.0; xm.len() / dm * k];
    let mut scratch = vec![0.0; dm];
    for ((row, s), pi) in xm
        .chunks_exact(dm)
        .zip(scores.chunks_exact_mut(k))
        .zip(run.mrf.priors.rows())
    {
        for ((v, g), p) in s.iter_mut().zip(&comps).zip(pi) {
            *v = g.log_pdf(row, &mut scratch) + p.max(log_space::PROB_FLOOR).ln();
        }
    }
    Ok(Posteriors::from_log_scores(scores, k)?.0)
}

/// (1/n) Σ_i Σ_m W_im ln(W_im / V_im), 0·ln 0 = 0, V floored.
fn mean_kl(w: &Posteriors, v: &Posteriors) -> f64 {
    let n = w.len().max(1) as f64;
    w.rows()
        .zip(v.rows())
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .filter(|(p, _)| **p > 0.0)
                .map(|(p, q)| p * (p.ln() - q.max(log_space::PROB_FLOOR).ln()))
                .sum::<f64>()
        })
        .sum::<f64>()
        / n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::feature_selection::pipeline::NeighbourChoice;
    use crate::test_data::uniforms;
    use terrain_math::CheckError;

    #[test]
    fn params_rules() {
        assert!(PosteriorKlParams::new(2).validate().is_ok());
        let field = |p: PosteriorKlParams| match p.validate() {
            Err(SelectionError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            field(PosteriorKlParams {
                remove_per_step: 0,
                ..PosteriorKlParams::new(2)
            }),
            "remove_per_step"
        );
        assert_eq!(
            field(PosteriorKlParams {
                target: 0,
                ..PosteriorKlParams::new(2)
            }),
            "target"
        );
        assert_eq!(field(PosteriorKlParams::new(0)), "k");
    }

    #[test]
    fn kl_is_zero_for_equal_posteriors() {
        let w = Posteriors::from_weights(vec![0.2, 0.8, 1.0, 0.0], 2).unwrap();
        assert_eq!(mean_kl(&w, &w), 0.0);
        let v = Posteriors::from_weights(vec![0.5, 0.5, 0.5, 0.5], 2).unwrap();
        let want = (0.2 * (0.2f64 / 0.5).ln() + 0.8 * (0.8f64 / 0.5).ln() + (2.0f64).ln()) / 2.0;
        assert!((mean_kl(&w, &v) - want).abs() < 1e-15);
    }

    #[test]
    fn drops_the_noise_columns() {
        let n = 200;
        let mut noise = uniforms(9);
        let x: Vec<f64> = (0..n)
            .flat_map(|i| {
                let c = ((i / 25) % 2) as f64;
                [noise(), noise() + 4.0 * c, noise(), noise()]
            })
            .collect();
        let p = PosteriorKlParams {
            remove_per_step: 1,
            target: 1,
            pipeline: PipelineParams {
                neighbours: NeighbourChoice::Fixed(2),
                ..PipelineParams::new(2)
            },
        };
        let sel = PosteriorKl::run(&x, 4, &[n], &p).unwrap();
        assert_eq!(sel.selected, vec![1]);
        assert_eq!(sel.steps.len(), 3);
        assert!(sel.steps[0].divergence.iter().all(|j| *j >= 0.0));
    }
}
