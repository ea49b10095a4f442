//! Forward wrappers: sequential forward selection with a clustering criterion
//! (ALGORITHMS.md §8.4, dissertation §8.3.2).
//!
//! ```text
//! A = ∅
//! while |A| < target:
//!     for each o ∉ A: cluster C = A ∪ {o} with the pipeline (§8.1), J(C)
//!     A ← A ∪ {argmin_o J(C)}          (ties: the lowest column index, A2)
//! ```
//!
//! Every criterion is minimised ([`Criterion`]):
//! - J_SSE = Σ_i ‖x_i − μ_{a_i}‖², hard labels, member means, **squared**
//!   Euclidean distance (E36: the thesis prints d(·) but calls it a sum of
//!   squares), on the clustered (z-scored) subset;
//! - J_LL = −Σ_i ln Σ_j π_ij N(x_i; μ_j, Σ_j) with the final MRF's θ and
//!   per-window priors π_i (the likelihood of the fitted model; for S̄ = 0 the
//!   GMM log-likelihood). E37: printed as +L;
//! - J_MRF = −L2, the MRF objective (6.4) at the returned state (E37);
//! - J_cost = Σ_j [Σ_i (p_{i+1,j} − p_ij)²] / (Var_i p_ij)^e with the MRF
//!   posteriors p, the population variance and e = 2 as printed in (8.8)
//!   (A45: configurable, [`ForwardParams::cost_variance_exponent`]); a component
//!   with constant posterior makes it +∞;
//! - J_NIP = #{i : a_{i+1} ≠ a_i}, the incoherent pairs ("ICP" in Table 8.1);
//! - J_MI(A ∪ o) = −KSG(X[:, o], labels(A ∪ o)).
//!
//! Consecutive pairs never cross a sequence boundary. A candidate whose
//! pipeline fails scores +∞ and is counted in [`ForwardStep::failures`]; the
//! step fails only if every candidate does. Candidates run in parallel.

use rayon::prelude::*;
use terrain_dsp::{FeatureConfig, log_space};
use terrain_math::CheckError;

use super::error::{
    SelectionError, check_len, check_matrix, check_target, column, gather_columns, invalid,
};
use super::ksg::{KsgMutualInformation, KsgParams};
use super::mi_backward::DEFAULT_TARGET;
use super::pipeline::{ClusteringPipeline, PipelineParams};
use super::selected::SelectedFeatures;
use crate::{MrfEm, Posteriors};

/// The wrapper criteria of §8.4, all minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Criterion {
    /// Sum of squared errors of the hard clustering (E36).
    Sse,
    /// Negative log-likelihood of the fitted model (E37).
    LogLikelihood,
    /// Negative MRF objective −L2 (E37).
    Mrf,
    /// Giguère–Dudek temporal cost (8.8), A45.
    Cost,
    /// Number of incoherent consecutive pairs.
    IncoherentPairs,
    /// Negative KSG MI of the candidate column with the labels (the best
    /// forward wrapper of Table 8.1).
    #[default]
    MutualInformation,
}

/// Parameters of [`ForwardSelection::run`]. Defaults: J_MI, target 6, the
/// default pipeline, KSG k = 3, cost exponent 2 (A45).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardParams {
    /// The criterion J.
    pub criterion: Criterion,
    /// Number of columns to select, ≥ 1 and at most the input dimension.
    pub target: usize,
    /// The clustering pipeline (its `k` is the number of clusters).
    pub pipeline: PipelineParams,
    /// The MI estimator of J_MI.
    pub ksg: KsgParams,
    /// Exponent e of the variance in J_cost (2 as printed, A45), finite, ≥ 0.
    pub cost_variance_exponent: f64,
}

impl ForwardParams {
    /// k clusters and criterion J, every other field at its default.
    pub fn new(k: usize, criterion: Criterion) -> Self {
        Self {
            criterion,
            target: DEFAULT_TARGET,
            pipeline: PipelineParams::new(k),
            ksg: KsgParams::default(),
            cost_variance_exponent: 2.0,
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SelectionError> {
        if self.target == 0 {
            return Err(invalid("target", 0, "must select at least one column"));
        }
        if !(self.cost_variance_exponent.is_finite() && self.cost_variance_exponent >= 0.0) {
            return Err(invalid(
                "cost_variance_exponent",
                self.cost_variance_exponent,
                "must be finite and ≥ 0",
            ));
        }
        self.pipeline.validate()?;
        self.ksg.validate()
    }
}

/// One forward step.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardStep {
    /// The candidate columns o ∉ A, ascending.
    pub candidates: Vec<usize>,
    /// J(A ∪ {o}) per candidate (+∞ if its pipeline failed).
    pub scores: Vec<f64>,
    /// The column added.
    pub added: usize,
    /// Candidates whose pipeline failed.
    pub failures: usize,
}

/// The result of a forward wrapper.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardSelection {
    /// The selected columns, in the order they were added.
    pub selected: Vec<usize>,
    /// Every step, in order.
    pub steps: Vec<ForwardStep>,
}

impl ForwardSelection {
    /// Selects `params.target` of the `d` columns of the row-major `n × d`
    /// matrix `x` (time-ordered sequences of `sequence_lengths`).
    pub fn run(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &ForwardParams,
    ) -> Result<ForwardSelection, SelectionError> {
        params.validate()?;
        check_target(
            x,
            d,
            params.target,
            "cannot select more columns than the matrix has",
        )?;
        let ksg = KsgMutualInformation::new(params.ksg)?;
        let mut selected: Vec<usize> = Vec::with_capacity(params.target);
        let mut steps = Vec::new();
        while selected.len() < params.target {
            let candidates: Vec<usize> = (0..d).filter(|c| !selected.contains(c)).collect();
            let results: Vec<Result<f64, SelectionError>> = candidates
                .par_iter()
                .map(|&o| {
                    let mut cols = selected.clone();
                    cols.push(o);
                    let sub = gather_columns(x, d, &cols);
                    let run = ClusteringPipeline::run(
                        &sub,
                        cols.len(),
                        sequence_lengths,
                        &params.pipeline,
                    )?;
                    evaluate(params, &ksg, &run, &column(x, d, o), sequence_lengths)
                })
                .collect();
            let mut scores = Vec::with_capacity(candidates.len());
            let mut failures = 0;
            let mut first_err = None;
            for r in results {
                match r {
                    Ok(j) => scores.push(j),
                    Err(e) => {
                        failures += 1;
                        first_err.get_or_insert(e);
                        scores.push(f64::INFINITY);
                    }
                }
            }
            if failures == candidates.len() {
                return Err(SelectionError::AllCandidatesFailed {
                    candidates: candidates.len(),
                    size: selected.len() + 1,
                    first: Box::new(first_err.unwrap_or(SelectionError::Check(
                        CheckError::TooFewRows {
                            what: "forward selection",
                            got: 0,
                            needed: 1,
                        },
                    ))),
                });
            }
            // argmin, ties to the lowest column (candidates are ascending).
            let mut best = 0;
            for (i, s) in scores.iter().enumerate() {
                if s.total_cmp(&scores[best]).is_lt() {
                    best = i;
                }
            }
            let added = candidates[best];
            selected.push(added);
            steps.push(ForwardStep {
                candidates,
                scores,
                added,
                failures,
            });
        }
        Ok(ForwardSelection { selected, steps })
    }

    /// The selection as columns of `base`, in the order they were added.
    pub fn to_features(&self, base: FeatureConfig) -> Result<SelectedFeatures, SelectionError> {
        SelectedFeatures::from_columns(base, self.selected.clone())
    }
}

fn evaluate(
    params: &ForwardParams,
    ksg: &KsgMutualInformation,
    run: &ClusteringPipeline,
    candidate: &[f64],
    sequence_lengths: &[usize],
) -> Result<f64, SelectionError> {
    Ok(match params.criterion {
        Criterion::Sse => sse(&run.x, run.d, &run.labels)?,
        Criterion::LogLikelihood => -model_log_likelihood(&run.mrf, &run.x, run.d)?,
        Criterion::Mrf => -run.mrf.final_objective(),
        Criterion::Cost => temporal_cost(
            &run.mrf.posteriors,
            sequence_lengths,
            params.cost_variance_exponent,
        )?,
        Criterion::IncoherentPairs => incoherent_pairs(&run.labels, sequence_lengths)? as f64,
        Criterion::MutualInformation => -ksg.continuous_discrete(candidate, &run.labels)?,
    })
}

/// J_SSE: Σ_i ‖x_i − μ_{a_i}‖² of the row-major `n × d` matrix `x` under the
/// hard `labels`, with member means (E36).
pub fn sse(x: &[f64], d: usize, labels: &[u32]) -> Result<f64, SelectionError> {
    let n = check_matrix("feature matrix", x, d)?;
    check_len("labels", labels.len(), n)?;
    let k = labels.iter().map(|&l| l as usize + 1).max().unwrap_or(0);
    let mut sums = vec![0.0; k * d];
    let mut counts = vec![0usize; k];
    for (row, &l) in x.chunks_exact(d).zip(labels) {
        let l = l as usize;
        counts[l] += 1;
        sums[l * d..(l + 1) * d]
            .iter_mut()
            .zip(row)
            .for_each(|(s, v)| *s += v);
    }
    for (mean, &c) in sums.chunks_exact_mut(d).zip(&counts) {
        if c > 0 {
            mean.iter_mut().for_each(|m| *m /= c as f64);
        }
    }
    Ok(x.chunks_exact(d)
        .zip(labels)
        .map(|(row, &l)| {
            let mu = &sums[l as usize * d..(l as usize + 1) * d];
            row.iter()
                .zip(mu)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
        })
        .sum())
}

/// Σ_i ln Σ_j π_ij N(x_i; μ_j, Σ_j) of the fitted MRF (θ and the per-window
/// priors π_i) on the matrix it was fitted to.
pub fn model_log_likelihood(mrf: &MrfEm, x: &[f64], d: usize) -> Result<f64, SelectionError> {
    let n = check_matrix("feature matrix", x, d)?;
    check_len("MRF prior rows", mrf.priors.len(), n)?;
    if let Some(g) = mrf.components.first() {
        check_len("MRF dimension", g.dim(), d)?;
    }
    let k = mrf.k();
    let total: f64 = x
        .par_chunks(d)
        .zip(mrf.priors.as_slice().par_chunks(k))
        .map_init(
            || (vec![0.0; d], vec![0.0; k]),
            |(scratch, terms), (row, pi)| {
                for ((t, g), p) in terms.iter_mut().zip(&mrf.components).zip(pi) {
                    *t = g.log_pdf(row, scratch) + p.max(log_space::PROB_FLOOR).ln();
                }
                log_space::log_sum_exp(terms)
            },
        )
        .collect::<Vec<f64>>()
        .iter()
        .sum();
    Ok(total)
}

/// J_cost (8.8): Σ_j [Σ_i (p_{i+1,j} − p_ij)²] / (Var_i p_ij)^exponent over
/// consecutive pairs within each sequence; population variance over all rows.
/// A component with zero variance gives +∞.
pub fn temporal_cost(
    posteriors: &Posteriors,
    sequence_lengths: &[usize],
    exponent: f64,
) -> Result<f64, SelectionError> {
    let n = posteriors.len();
    check_len("sequence lengths (sum)", sequence_lengths.iter().sum(), n)?;
    if n == 0 {
        return Ok(0.0);
    }
    let k = posteriors.k();
    let mut variation = vec![0.0; k];
    let mut start = 0;
    for &len in sequence_lengths {
        for i in start + 1..start + len {
            let (a, b) = (posteriors.row(i - 1), posteriors.row(i));
            for ((v, p), q) in variation.iter_mut().zip(a).zip(b) {
                *v += (q - p) * (q - p);
            }
        }
        start += len;
    }
    let means: Vec<f64> = posteriors
        .column_sums()
        .iter()
        .map(|s| s / n as f64)
        .collect();
    let mut var = vec![0.0; k];
    for row in posteriors.rows() {
        for ((v, p), m) in var.iter_mut().zip(row).zip(&means) {
            *v += (p - m) * (p - m);
        }
    }
    Ok(variation
        .iter()
        .zip(&var)
        .map(|(num, v)| {
            let v = v / n as f64;
            if v > 0.0 {
                num / v.powf(exponent)
            } else {
                f64::INFINITY
            }
        })
        .sum())
}

/// J_NIP: #{i : a_{i+1} ≠ a_i} over consecutive pairs within each sequence.
pub fn incoherent_pairs(
    labels: &[u32],
    sequence_lengths: &[usize],
) -> Result<usize, SelectionError> {
    check_len(
        "sequence lengths (sum)",
        sequence_lengths.iter().sum(),
        labels.len(),
    )?;
    let mut count = 0;
    let mut start = 0;
    for &len in sequence_lengths {
        count += labels[start..start + len]
            .windows(2)
            .filter(|w| w[0] != w[1])
            .count();
        start += len;
    }
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_data::uniforms;

    #[test]
    fn params_rules() {
        assert!(ForwardParams::new(3, Criterion::Sse).validate().is_ok());
        let field = |p: ForwardParams| match p.validate() {
            Err(SelectionError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        let base = ForwardParams::new(3, Criterion::Cost);
        assert_eq!(field(ForwardParams { target: 0, ..base }), "target");
        assert_eq!(
            field(ForwardParams {
                cost_variance_exponent: f64::NAN,
                ..base
            }),
            "cost_variance_exponent"
        );
        assert_eq!(
            field(ForwardParams {
                pipeline: PipelineParams::new(0),
                ..base
            }),
            "k"
        );
        let mut p = base;
        p.ksg.k = 0;
        assert_eq!(field(p), "k");
    }

    #[test]
    fn criteria_by_hand() {
        // SSE: clusters {0, 2} and {4}: (1 + 1) + 0.
        assert_eq!(sse(&[0.0, 2.0, 4.0], 1, &[0, 0, 1]).unwrap(), 2.0);
        assert_eq!(incoherent_pairs(&[0, 0, 1, 1, 0, 0], &[6]).unwrap(), 2);
        // The boundary between the sequences is not a pair.
        assert_eq!(incoherent_pairs(&[0, 0, 1, 1, 0, 0], &[2, 4]).unwrap(), 1);
        assert!(incoherent_pairs(&[0, 1], &[3]).is_err());
        let p = Posteriors::from_weights(vec![1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0], 2).unwrap();
        // Column 0: 1,0,0,1: Σ diff² = 2, var = 0.25 → 2/0.0625 = 32; column 1 the same.
        assert_eq!(temporal_cost(&p, &[4], 2.0).unwrap(), 64.0);
        assert_eq!(temporal_cost(&p, &[4], 1.0).unwrap(), 16.0);
        let q = Posteriors::from_weights(vec![1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0], 2).unwrap();
        assert_eq!(temporal_cost(&q, &[4], 1.0).unwrap(), 8.0);
        // The only change is at the sequence boundary.
        assert_eq!(temporal_cost(&q, &[2, 2], 1.0).unwrap(), 0.0);
        let flat = Posteriors::from_weights(vec![1.0, 0.0, 1.0, 0.0], 2).unwrap();
        assert_eq!(temporal_cost(&flat, &[2], 2.0).unwrap(), f64::INFINITY);
    }

    #[test]
    fn log_likelihood_of_a_gmm_fit() {
        let x: Vec<f64> = (0..80)
            .map(|i| (i as f64 * 0.37).sin() + if i < 40 { 0.0 } else { 5.0 })
            .collect();
        let p = PipelineParams {
            neighbours: super::super::pipeline::NeighbourChoice::Fixed(0),
            ..PipelineParams::new(2)
        };
        let run = ClusteringPipeline::run(&x, 1, &[80], &p).unwrap();
        // S = 0: the MRF is the GMM and L is its log-likelihood.
        let ll = model_log_likelihood(&run.mrf, &run.x, 1).unwrap();
        let want = run
            .mrf
            .mixture()
            .unwrap()
            .log_likelihood(&run.x, 1)
            .unwrap();
        assert!((ll - want).abs() < 1e-9 * want.abs());
    }

    #[test]
    fn every_criterion_picks_the_structured_column() {
        // Column 2 carries two runs of 30; columns 0, 1, 3 are noise.
        let n = 180;
        let mut noise = uniforms(3);
        let x: Vec<f64> = (0..n)
            .flat_map(|i| {
                let c = ((i / 30) % 2) as f64;
                [noise(), noise(), noise() + 4.0 * c, noise()]
            })
            .collect();
        for criterion in [
            Criterion::Sse,
            Criterion::Mrf,
            Criterion::IncoherentPairs,
            Criterion::MutualInformation,
            Criterion::Cost,
        ] {
            let p = ForwardParams {
                target: 1,
                ..ForwardParams::new(2, criterion)
            };
            let sel = ForwardSelection::run(&x, 4, &[n], &p).unwrap();
            assert_eq!(
                sel.selected,
                vec![2],
                "{criterion:?}: {:?}",
                sel.steps[0].scores
            );
        }
        let p = ForwardParams {
            target: 5,
            ..ForwardParams::new(2, Criterion::Sse)
        };
        assert!(ForwardSelection::run(&x, 4, &[n], &p).is_err());
    }
}
