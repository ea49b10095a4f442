//! Consensus clustering over diversified representations (Vinh & Epps 2009;
//! ALGORITHMS.md §9.5, dissertation §9.2.5, §9.3.1):
//!
//! ```text
//! for k in k_min..=k_max:
//!     for each representation r: labels_r = pipeline(rep_r(X), k)      (§8.1)
//!     CI(k) = (2 / (b(b−1))) Σ_{r<s} AM(labels_r, labels_s),   AM ∈ {ARI, AMI_sqrt}
//! k̂ = argmax CI (ties to the smaller k)
//! ```
//!
//! E46: the thesis prints CI as a plain sum but calls it the average
//! agreement; it is divided by the b(b−1)/2 pairs here (the argmax is the same
//! for a fixed b, and a representation that fails at some k only shrinks b
//! there). A52: the b = 8 representations are
//! [`THESIS_REPRESENTATIONS`]: MI backward (r = 8), LE6, PCA6, LD6, LB6,
//! PCA-MI, MI-binning and PCA-MI-binning ([`transforms`](crate::feature_selection::transforms));
//! the MI-based ones are recomputed for every k from that k's labels.
//! AMI is `terrain_eval`'s geometric (sqrt) AMI, ARI Hubert–Arabie's.
//! Both indices come out of one run ([`ConsensusStep`]); [`Agreement`]
//! picks the one k̂ is taken from (cons_ARI, cons_AMI). The thesis then
//! clusters LB with the MRF at k̂.
//!
//! The candidate k run in parallel; within one k the representations do.

use rayon::prelude::*;
use terrain_eval::metrics::Contingency;

use super::error::{KError, argmax_first, check_range, invalid};
use crate::feature_selection::transforms::{
    self, SpectralData, Transform, TransformParams, Transformed,
};
use crate::feature_selection::{
    ClusteringPipeline, MiBackward, MiBackwardParams, PreparedFeatures, SelectionError,
};

/// The agreement measure AM of the consensus index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Agreement {
    /// Adjusted Rand index (cons_ARI).
    #[default]
    Ari,
    /// Adjusted mutual information, sqrt normalisation (cons_AMI).
    Ami,
}

/// One diversified representation of §9.5 (A52).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Representation {
    /// The columns MI backward selection keeps (r = [`ConsensusParams::mi_backward_r`]).
    MiBackward,
    /// LE m.
    Le,
    /// The top m PCs.
    Pca,
    /// LD (needs the raw windows).
    Ld,
    /// LB.
    Lb,
    /// PCA-MI.
    PcaMi,
    /// MI-binning.
    MiBinning,
    /// PCA-MI-binning.
    PcaMiBinning,
}

impl Representation {
    /// Short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Representation::MiBackward => "mi-backward",
            Representation::Le => "le",
            Representation::Pca => "pca",
            Representation::Ld => "ld",
            Representation::Lb => "lb",
            Representation::PcaMi => "pca-mi",
            Representation::MiBinning => "mi-binning",
            Representation::PcaMiBinning => "pca-mi-binning",
        }
    }
}

/// The thesis's b = 8 representations (A52).
pub const THESIS_REPRESENTATIONS: [Representation; 8] = [
    Representation::MiBackward,
    Representation::Le,
    Representation::Pca,
    Representation::Ld,
    Representation::Lb,
    Representation::PcaMi,
    Representation::MiBinning,
    Representation::PcaMiBinning,
];

/// Parameters of [`Consensus::estimate`]. Defaults: ARI, k from 2 (A46), the
/// eight representations of A52, MI backward with r = 8, and
/// [`TransformParams`] defaults (m = 6, span 32, the default pipeline, KSG
/// k = 3); the pipeline's `k` is set per candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct ConsensusParams {
    /// Which index k̂ is taken from.
    pub agreement: Agreement,
    /// Smallest candidate k, ≥ 2 (agreement at k = 1 is trivially perfect).
    pub k_min: usize,
    /// The representations, at least 2, none twice.
    pub representations: Vec<Representation>,
    /// The removal step r of the MI-backward representation, ≥ 1.
    pub mi_backward_r: usize,
    /// m, span, pipeline and MI estimator of the representations.
    pub transform: TransformParams,
}

impl Default for ConsensusParams {
    fn default() -> Self {
        Self {
            agreement: Agreement::Ari,
            k_min: 2,
            representations: THESIS_REPRESENTATIONS.to_vec(),
            mi_backward_r: 8,
            transform: TransformParams::new(2),
        }
    }
}

impl ConsensusParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), KError> {
        if self.k_min < 2 {
            return Err(invalid("k_min", self.k_min, "must be at least 2"));
        }
        if self.representations.len() < 2 {
            return Err(invalid(
                "representations",
                self.representations.len(),
                "the consensus index needs at least 2 representations",
            ));
        }
        for (i, r) in self.representations.iter().enumerate() {
            if self.representations[..i].contains(r) {
                return Err(invalid(
                    "representations",
                    r.name(),
                    "a representation is listed twice",
                ));
            }
        }
        if self.mi_backward_r == 0 {
            return Err(invalid("mi_backward_r", 0, "must be at least 1"));
        }
        self.transform.validate()?;
        Ok(())
    }
}

/// The consensus at one k.
#[derive(Debug, Clone, PartialEq)]
pub struct ConsensusStep {
    /// The candidate k.
    pub k: usize,
    /// CI with ARI (−∞ if fewer than 2 representations clustered).
    pub ari_index: f64,
    /// CI with AMI (−∞ if fewer than 2 representations clustered).
    pub ami_index: f64,
    /// The labels of each representation that clustered.
    pub labellings: Vec<(Representation, Vec<u32>)>,
    /// The representations that failed at this k, with their error.
    pub failures: Vec<(Representation, SelectionError)>,
}

impl ConsensusStep {
    /// The index of `agreement`.
    pub fn index(&self, agreement: Agreement) -> f64 {
        match agreement {
            Agreement::Ari => self.ari_index,
            Agreement::Ami => self.ami_index,
        }
    }
}

/// A consensus estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Consensus {
    /// argmax_k CI for the chosen agreement, ties to the smaller k.
    pub k: usize,
    /// The agreement k̂ was taken from.
    pub agreement: Agreement,
    /// Every candidate, in ascending k.
    pub steps: Vec<ConsensusStep>,
}

impl Consensus {
    /// Estimates k̂ ∈ k_min..=k_max from the spectra (and raw windows, for LD)
    /// of `data`.
    pub fn estimate(
        data: &SpectralData<'_>,
        k_max: usize,
        params: &ConsensusParams,
    ) -> Result<Consensus, KError> {
        params.validate()?;
        check_range(params.k_min, k_max)?;
        data.check()?;
        if params.representations.contains(&Representation::Ld) && data.windows.is_none() {
            return Err(KError::Selection(SelectionError::MissingInput {
                transform: "LD",
                what: "the raw windows (SpectralData::windows)",
            }));
        }
        // The k-independent representations and their z-score and outlier
        // step, once (the outlier weights dominate a pipeline run).
        let m = params.transform.m;
        let pp = &params.transform.pipeline;
        let prepare = |t: Result<Transformed, SelectionError>| {
            t.and_then(|t| PreparedFeatures::new(&t.x, t.d, data.sequences, pp))
        };
        let reps = &params.representations;
        let needs_pca = reps.iter().any(|r| {
            matches!(
                r,
                Representation::Pca | Representation::PcaMi | Representation::PcaMiBinning
            )
        });
        let needs_das = reps
            .iter()
            .any(|r| matches!(r, Representation::MiBinning | Representation::MiBackward));
        let (_, channels) = data.check()?;
        let wanted: Vec<Representation> = reps
            .iter()
            .copied()
            .filter(|r| {
                matches!(
                    r,
                    Representation::Le | Representation::Lb | Representation::Ld
                )
            })
            .chain(needs_pca.then_some(Representation::Pca))
            .collect();
        let mut fixed: Vec<(Representation, Result<PreparedFeatures, SelectionError>)> = wanted
            .par_iter()
            .map(|&r| {
                let t = match r {
                    Representation::Le => transforms::low_energy(data, m),
                    Representation::Lb => transforms::log_binning(data),
                    Representation::Ld => transforms::low_dimensional(data),
                    _ => transforms::pca(data, m),
                };
                (r, prepare(t))
            })
            .collect();
        if needs_das {
            // Stored under MiBinning: the DAS itself, clustered by MI-binning
            // and by MI backward's first step.
            let cols = channels * data.das_bins;
            fixed.push((
                Representation::MiBinning,
                PreparedFeatures::new(data.das, cols, data.sequences, pp),
            ));
        }
        let steps: Vec<ConsensusStep> = (params.k_min..=k_max)
            .into_par_iter()
            .map(|k| consensus_at(data, k, params, &fixed))
            .collect::<Result<_, _>>()?;
        let scores: Vec<(usize, f64)> = steps
            .iter()
            .map(|s| (s.k, s.index(params.agreement)))
            .collect();
        let k = argmax_first(&scores).ok_or_else(|| KError::AllCandidatesFailed {
            method: "consensus",
            candidates: steps.len(),
            first: Box::new(
                steps
                    .iter()
                    .flat_map(|s| s.failures.first())
                    .map(|(_, e)| KError::Selection(e.clone()))
                    .next()
                    .unwrap_or(KError::TooFewRows {
                        what: "consensus",
                        got: 0,
                        needed: 2,
                    }),
            ),
        })?;
        Ok(Consensus {
            k,
            agreement: params.agreement,
            steps,
        })
    }

    /// (k, CI(k)) for `agreement`.
    pub fn scores(&self, agreement: Agreement) -> Vec<(usize, f64)> {
        self.steps
            .iter()
            .map(|s| (s.k, s.index(agreement)))
            .collect()
    }
}

/// The prepared features of `r` (for `MiBinning`: the DAS).
fn prepared_of(
    fixed: &[(Representation, Result<PreparedFeatures, SelectionError>)],
    r: Representation,
) -> Result<&PreparedFeatures, SelectionError> {
    match fixed.iter().find(|(f, _)| *f == r) {
        Some((_, Ok(p))) => Ok(p),
        Some((_, Err(e))) => Err(e.clone()),
        None => Err(missing(r)),
    }
}

fn consensus_at(
    data: &SpectralData<'_>,
    k: usize,
    params: &ConsensusParams,
    fixed: &[(Representation, Result<PreparedFeatures, SelectionError>)],
) -> Result<ConsensusStep, KError> {
    let mut tp = params.transform;
    tp.pipeline.k = k;
    let seqs = data.sequences;
    let cluster =
        |t: &Transformed| ClusteringPipeline::run(&t.x, t.d, seqs, &tp.pipeline).map(|r| r.labels);
    let run_fixed = |r: Representation| {
        prepared_of(fixed, r).and_then(|p| ClusteringPipeline::run_prepared(p, &tp.pipeline))
    };
    let has = |r: Representation| fixed.iter().any(|(f, _)| *f == r);
    // Clusterings shared by several representations: PCA (PCA, PCA-MI,
    // PCA-MI-binning) and the DAS (MI-binning, MI backward's first step).
    let pca_run = has(Representation::Pca).then(|| run_fixed(Representation::Pca));
    let das_run = has(Representation::MiBinning).then(|| run_fixed(Representation::MiBinning));
    let shared =
        |run: &Option<Result<ClusteringPipeline, SelectionError>>, r: Representation| match run {
            Some(Ok(p)) => Ok(p.labels.clone()),
            Some(Err(e)) => Err(e.clone()),
            None => Err(missing(r)),
        };
    let results: Vec<(Representation, Result<Vec<u32>, SelectionError>)> = params
        .representations
        .par_iter()
        .map(|&r| {
            let labels = match r {
                Representation::Le | Representation::Lb | Representation::Ld => {
                    run_fixed(r).map(|p| p.labels)
                }
                Representation::Pca => shared(&pca_run, r),
                Representation::PcaMi => shared(&pca_run, r)
                    .and_then(|l| transforms::mi_top_columns(data, &l, tp.m, &tp.ksg))
                    .and_then(|t| cluster(&t)),
                Representation::PcaMiBinning => shared(&pca_run, r)
                    .and_then(|l| {
                        transforms::mi_binning(data, &l, tp.span, &tp.ksg, Transform::PcaMiBinning)
                    })
                    .and_then(|t| cluster(&t)),
                Representation::MiBinning => shared(&das_run, r)
                    .and_then(|l| {
                        transforms::mi_binning(data, &l, tp.span, &tp.ksg, Transform::MiBinning)
                    })
                    .and_then(|t| cluster(&t)),
                Representation::MiBackward => {
                    let first = das_run.as_ref().and_then(|r| r.as_ref().ok());
                    mi_backward_labels(data, &tp, params.mi_backward_r, first)
                }
            };
            (r, labels)
        })
        .collect();
    let mut labellings = Vec::new();
    let mut failures = Vec::new();
    for (r, l) in results {
        match l {
            Ok(l) => labellings.push((r, l)),
            Err(e) => failures.push((r, e)),
        }
    }
    let only: Vec<&[u32]> = labellings.iter().map(|(_, l)| l.as_slice()).collect();
    let (ari_index, ami_index) = consensus_indices(&only)?;
    Ok(ConsensusStep {
        k,
        ari_index,
        ami_index,
        labellings,
        failures,
    })
}

fn missing(r: Representation) -> SelectionError {
    SelectionError::MissingInput {
        transform: r.name(),
        what: "the labels it is derived from",
    }
}

/// Labels of the pipeline on the columns MI backward keeps; `first` is the
/// pipeline run on all DAS columns at this k, if already done.
fn mi_backward_labels(
    data: &SpectralData<'_>,
    tp: &TransformParams,
    r: usize,
    first: Option<&ClusteringPipeline>,
) -> Result<Vec<u32>, SelectionError> {
    let (_, channels) = data.check()?;
    let cols = channels * data.das_bins;
    let p = MiBackwardParams {
        r,
        target: tp.m.min(cols),
        pipeline: tp.pipeline,
        ksg: tp.ksg,
    };
    let sel = MiBackward::run_with_first(data.das, cols, data.sequences, &p, first)?;
    let mut x = Vec::with_capacity(data.das.len() / cols * sel.selected.len());
    for row in data.das.chunks_exact(cols) {
        x.extend(sel.selected.iter().map(|&c| row[c]));
    }
    Ok(ClusteringPipeline::run(&x, sel.selected.len(), data.sequences, &tp.pipeline)?.labels)
}

/// (CI_ARI, CI_AMI) = the mean ARI and AMI over all pairs of labellings (E46);
/// −∞ for fewer than 2 labellings.
pub fn consensus_indices(labellings: &[&[u32]]) -> Result<(f64, f64), KError> {
    let b = labellings.len();
    if b < 2 {
        return Ok((f64::NEG_INFINITY, f64::NEG_INFINITY));
    }
    let pairs: Vec<(usize, usize)> = (0..b)
        .flat_map(|r| (r + 1..b).map(move |s| (r, s)))
        .collect();
    let values: Vec<(f64, f64)> = pairs
        .par_iter()
        .map(|&(r, s)| {
            let c = Contingency::new(labellings[r], labellings[s])?;
            Ok((c.adjusted_rand_index(), c.adjusted_mutual_information()))
        })
        .collect::<Result<_, KError>>()?;
    let count = pairs.len() as f64;
    let ari = values.iter().map(|v| v.0).sum::<f64>() / count;
    let ami = values.iter().map(|v| v.1).sum::<f64>() / count;
    Ok((ari, ami))
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_eval::metrics::{adjusted_mutual_information, adjusted_rand_index};

    #[test]
    fn params_rules() {
        assert!(ConsensusParams::default().validate().is_ok());
        let field = |p: ConsensusParams| match p.validate() {
            Err(KError::InvalidParam { field, .. }) => field,
            Err(KError::Selection(SelectionError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        let base = ConsensusParams::default();
        assert_eq!(
            field(ConsensusParams {
                k_min: 1,
                ..base.clone()
            }),
            "k_min"
        );
        assert_eq!(
            field(ConsensusParams {
                representations: vec![Representation::Lb],
                ..base.clone()
            }),
            "representations"
        );
        assert_eq!(
            field(ConsensusParams {
                representations: vec![Representation::Lb, Representation::Lb],
                ..base.clone()
            }),
            "representations"
        );
        assert_eq!(
            field(ConsensusParams {
                mi_backward_r: 0,
                ..base.clone()
            }),
            "mi_backward_r"
        );
        let mut p = base;
        p.transform.m = 0;
        assert_eq!(field(p), "m");
    }

    #[test]
    fn index_is_the_mean_over_pairs_e46() {
        let a = [0u32, 0, 1, 1, 2, 2];
        let b = [0u32, 0, 1, 1, 1, 2];
        let c = [1u32, 0, 1, 0, 2, 2];
        let (ari, ami) = consensus_indices(&[&a, &b, &c]).unwrap();
        let want_ari = (adjusted_rand_index(&a, &b).unwrap()
            + adjusted_rand_index(&a, &c).unwrap()
            + adjusted_rand_index(&b, &c).unwrap())
            / 3.0;
        let want_ami = (adjusted_mutual_information(&a, &b).unwrap()
            + adjusted_mutual_information(&a, &c).unwrap()
            + adjusted_mutual_information(&b, &c).unwrap())
            / 3.0;
        assert!((ari - want_ari).abs() < 1e-15);
        assert!((ami - want_ami).abs() < 1e-15);
        assert_eq!(consensus_indices(&[&a]).unwrap().0, f64::NEG_INFINITY);
        assert!(consensus_indices(&[&a, &a[..3]]).is_err());
    }
}
