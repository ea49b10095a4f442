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
//! **Work shared, results unchanged.** The candidate k run in parallel, and
//! within one k the representations do. Nothing is approximated: a test
//! checks every step (labellings, failures, both indices) against the
//! unshared reference, §9.5 as printed. What is shared:
//! - the k-independent representations (LE, LB, LD, PCA, the DAS) are
//!   computed, z-scored and outlier-filtered once for all k;
//! - every pipeline run is keyed by its feature matrix (the representation,
//!   or the DAS columns / bins it is made of) and k, so the PCA clustering
//!   serves PCA, PCA-MI and PCA-MI-binning, the DAS clustering serves
//!   MI-binning and MI backward's first step, and no matrix is clustered
//!   twice at one k;
//! - the outlier step of each DAS-derived matrix is cached across k (MI
//!   backward at different k often visits the same column subsets);
//! - each k ranks the DAS columns by KSG MI once per labelling (DAS, PCA),
//!   and every ranking reuses one sort of the DAS columns.
//!
//! Measured on 3 600 BorealTC windows, k ≤ 10 (BENCHMARKS.md): the MRF/GMM
//! fits of MI backward's 56- to 16-column subsets are most of the time.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::{Arc, Mutex, PoisonError};
use terrain_math::CheckError;

use rayon::prelude::*;
use terrain_eval::metrics::Contingency;

use super::error::{KError, argmax_first, check_range, invalid};
use crate::OutlierRemoval;
use crate::feature_selection::transforms::{
    self, SpectralData, Transform, TransformParams, Transformed, bin_means,
};
use crate::feature_selection::{
    Clustered, ClusteringPipeline, KsgMutualInformation, MiBackward, MiBackwardParams,
    PipelineParams, PreparedFeatures, SelectionError, SortedColumns, gather_columns,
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
        let ws = Workspace::new(*data, params)?;
        let steps: Vec<ConsensusStep> = (params.k_min..=k_max)
            .into_par_iter()
            .map(|k| consensus_at(&ws, k, params))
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
                    .unwrap_or(KError::Check(CheckError::TooFewRows {
                        what: "consensus",
                        got: 0,
                        needed: 2,
                    })),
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

/// A feature matrix that some representation clusters, as the cache key of
/// its outlier step and of its pipeline runs.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum FeatureKey {
    /// LE, LB, LD or PCA: k-independent, prepared once.
    Fixed(Representation),
    /// These DAS columns, in this order (all of them: the DAS itself; MI
    /// backward's subsets; PCA-MI's top columns).
    Columns(Vec<usize>),
    /// The means of these DAS bins (the MI-binnings).
    Bins(Vec<Vec<usize>>),
}

/// Compute-if-absent maps shared by the parallel candidates. A value is
/// computed outside the lock and the first one stored wins; a race only
/// duplicates work, because every value is a deterministic function of its
/// key. (A blocking once-cell could deadlock: a rayon worker waiting inside
/// one computation may steal a task that asks for the same key.)
struct Memo<K, V> {
    map: Mutex<HashMap<K, V>>,
}

impl<K: Eq + Hash + Clone, V: Clone> Memo<K, V> {
    fn new() -> Self {
        Self {
            map: Mutex::new(HashMap::new()),
        }
    }

    fn get(&self, key: &K, compute: impl FnOnce() -> V) -> V {
        // A panic elsewhere cannot leave a half-written entry: inserts are
        // single calls, so a poisoned map is still consistent.
        let lock = || self.map.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(v) = lock().get(key) {
            return v.clone();
        }
        let v = compute();
        lock().entry(key.clone()).or_insert(v).clone()
    }
}

/// Pipeline labels and S̄, shared.
type Run = Result<Arc<Clustered>, SelectionError>;

/// What the candidates share: the k-independent representations prepared
/// once (z-score and outlier step), the outlier steps of the DAS-derived
/// matrices (keyed by columns or bins: MI backward at different k often
/// visits the same subsets), every pipeline run by (matrix, k) (so no two
/// representations cluster the same matrix at the same k twice), and the
/// DAS columns sorted once for all KSG rankings.
struct Workspace<'a> {
    data: SpectralData<'a>,
    cols: usize,
    /// The pipeline of the preparations (its k is irrelevant there).
    pipeline: PipelineParams,
    ksg: KsgMutualInformation,
    fixed: Vec<(FeatureKey, Result<PreparedFeatures, SelectionError>)>,
    /// `None` if no representation ranks by MI.
    sorted: Option<SortedColumns>,
    outliers: Memo<FeatureKey, Result<OutlierRemoval, SelectionError>>,
    runs: Memo<(FeatureKey, usize), Run>,
}

impl<'a> Workspace<'a> {
    fn new(data: SpectralData<'a>, params: &ConsensusParams) -> Result<Self, KError> {
        let (_, channels) = data.check()?;
        let cols = channels * data.das_bins;
        let m = params.transform.m;
        let pp = params.transform.pipeline;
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
        let needs_mi = needs_das
            || reps
                .iter()
                .any(|r| matches!(r, Representation::PcaMi | Representation::PcaMiBinning));
        let wanted: Vec<FeatureKey> = reps
            .iter()
            .copied()
            .filter(|r| {
                matches!(
                    r,
                    Representation::Le | Representation::Lb | Representation::Ld
                )
            })
            .chain(needs_pca.then_some(Representation::Pca))
            .map(FeatureKey::Fixed)
            .chain(needs_das.then(|| FeatureKey::Columns((0..cols).collect())))
            .collect();
        let prepare = |t: Result<Transformed, SelectionError>| {
            t.and_then(|t| PreparedFeatures::new(&t.x, t.d, data.sequences, &pp))
        };
        let (fixed, sorted) = rayon::join(
            || {
                wanted
                    .par_iter()
                    .map(|key| {
                        let prepared = match key {
                            FeatureKey::Fixed(Representation::Le) => {
                                prepare(transforms::low_energy(&data, m))
                            }
                            FeatureKey::Fixed(Representation::Lb) => {
                                prepare(transforms::log_binning(&data))
                            }
                            FeatureKey::Fixed(Representation::Ld) => {
                                prepare(transforms::low_dimensional(&data))
                            }
                            FeatureKey::Fixed(_) => prepare(transforms::pca(&data, m)),
                            _ => PreparedFeatures::new(data.das, cols, data.sequences, &pp),
                        };
                        (key.clone(), prepared)
                    })
                    .collect()
            },
            // Only fails beyond 2³² rows, where the rankings sort per call.
            || {
                needs_mi
                    .then(|| SortedColumns::new(data.das, cols).ok())
                    .flatten()
            },
        );
        Ok(Self {
            data,
            cols,
            pipeline: pp,
            ksg: KsgMutualInformation::new(params.transform.ksg)?,
            fixed,
            sorted,
            outliers: Memo::new(),
            runs: Memo::new(),
        })
    }

    /// The DAS itself.
    fn das_key(&self) -> FeatureKey {
        FeatureKey::Columns((0..self.cols).collect())
    }

    /// The pipeline's labels of `key`'s matrix with `pipeline` (its k).
    fn run(&self, key: &FeatureKey, pipeline: &PipelineParams) -> Run {
        self.runs.get(&(key.clone(), pipeline.k), || {
            let run = |p: &PreparedFeatures| {
                ClusteringPipeline::run_prepared(p, pipeline).map(|r| {
                    Arc::new(Clustered {
                        labels: r.labels,
                        neighbours: r.neighbours,
                    })
                })
            };
            if let Some((_, prepared)) = self.fixed.iter().find(|(f, _)| f == key) {
                return prepared.as_ref().map_err(Clone::clone).and_then(run);
            }
            let (x, d) = match key {
                FeatureKey::Columns(c) => (gather_columns(self.data.das, self.cols, c), c.len()),
                FeatureKey::Bins(b) => (bin_means(self.data.das, self.cols, b), b.len()),
                FeatureKey::Fixed(r) => return Err(missing(*r)),
            };
            let prepared = PreparedFeatures::new_with(
                &x,
                d,
                self.data.sequences,
                &self.pipeline,
                |z, d, o| self.outliers.get(key, || Ok(OutlierRemoval::fit(z, d, o)?)),
            )?;
            run(&prepared)
        })
    }

    /// KSG MI of the DAS columns `columns` with `labels`.
    fn mi(&self, columns: &[usize], labels: &[u32]) -> Result<Vec<f64>, SelectionError> {
        let das = self.data.das;
        match &self.sorted {
            Some(s) => self
                .ksg
                .per_column_sorted(das, self.cols, s, columns, labels),
            None => self.ksg.per_column(
                &gather_columns(das, self.cols, columns),
                columns.len(),
                labels,
            ),
        }
    }
}

fn consensus_at(
    ws: &Workspace<'_>,
    k: usize,
    params: &ConsensusParams,
) -> Result<ConsensusStep, KError> {
    let mut tp = params.transform;
    tp.pipeline.k = k;
    let reps = &params.representations;
    let has = |r: Representation| reps.contains(&r);
    // The clusterings that several representations start from, PCA (PCA,
    // PCA-MI, PCA-MI-binning) and the DAS (MI-binning, MI backward's first
    // step), and the MI ranking of the DAS columns against each.
    let pca_key = FeatureKey::Fixed(Representation::Pca);
    let das_key = ws.das_key();
    let uses_pca = has(Representation::Pca) || has(Representation::PcaMi);
    let uses_pca = uses_pca || has(Representation::PcaMiBinning);
    let uses_das = has(Representation::MiBinning) || has(Representation::MiBackward);
    let (pca_run, das_run) = rayon::join(
        || uses_pca.then(|| ws.run(&pca_key, &tp.pipeline)),
        || uses_das.then(|| ws.run(&das_key, &tp.pipeline)),
    );
    let all: Vec<usize> = (0..ws.cols).collect();
    let rank = |run: &Option<Run>, wanted: bool| match run {
        Some(Ok(c)) if wanted => Some(ws.mi(&all, &c.labels)),
        _ => None,
    };
    let (mi_pca, mi_das) = rayon::join(
        || {
            rank(
                &pca_run,
                has(Representation::PcaMi) || has(Representation::PcaMiBinning),
            )
        },
        || rank(&das_run, uses_das),
    );
    let shared = |run: &Option<Run>, r: Representation| match run {
        Some(Ok(c)) => Ok(Arc::clone(c)),
        Some(Err(e)) => Err(e.clone()),
        None => Err(missing(r)),
    };
    let ranking = |mi: &Option<Result<Vec<f64>, SelectionError>>, r: Representation| {
        mi.clone().unwrap_or_else(|| Err(missing(r)))
    };
    let data = &ws.data;
    let results: Vec<(Representation, Result<Vec<u32>, SelectionError>)> = reps
        .par_iter()
        .map(|&r| {
            let run = match r {
                Representation::Le | Representation::Lb | Representation::Ld => {
                    ws.run(&FeatureKey::Fixed(r), &tp.pipeline)
                }
                Representation::Pca => shared(&pca_run, r),
                Representation::PcaMi => shared(&pca_run, r).and_then(|_| {
                    let t =
                        transforms::mi_top_columns_with(data, tp.m, |_, _| ranking(&mi_pca, r))?;
                    let top = t.bins.iter().flatten().copied().collect();
                    ws.run(&FeatureKey::Columns(top), &tp.pipeline)
                }),
                Representation::PcaMiBinning => shared(&pca_run, r).and_then(|_| {
                    let t = transforms::mi_binning_with(
                        data,
                        tp.span,
                        Transform::PcaMiBinning,
                        |_, _| ranking(&mi_pca, r),
                    )?;
                    ws.run(&FeatureKey::Bins(t.bins), &tp.pipeline)
                }),
                Representation::MiBinning => shared(&das_run, r).and_then(|_| {
                    let t = transforms::mi_binning_with(
                        data,
                        tp.span,
                        Transform::MiBinning,
                        |_, _| ranking(&mi_das, r),
                    )?;
                    ws.run(&FeatureKey::Bins(t.bins), &tp.pipeline)
                }),
                Representation::MiBackward => {
                    mi_backward_labels(ws, &tp, params.mi_backward_r, &mi_das)
                }
            };
            (r, run.map(|c| c.labels.clone()))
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

/// The pipeline's run on the DAS columns MI backward keeps at `tp.pipeline.k`.
/// Its first step is the DAS clustering and `mi_das` its MI ranking, as
/// computed for MI-binning; its clusterings go through the workspace caches.
fn mi_backward_labels(
    ws: &Workspace<'_>,
    tp: &TransformParams,
    r: usize,
    mi_das: &Option<Result<Vec<f64>, SelectionError>>,
) -> Run {
    let data = &ws.data;
    let (_, channels) = data.check()?;
    let cols = channels * data.das_bins;
    let p = MiBackwardParams {
        r,
        target: tp.m.min(cols),
        pipeline: tp.pipeline,
        ksg: tp.ksg,
    };
    let sel = MiBackward::run_with(
        data.das,
        cols,
        &p,
        |active| ws.run(&FeatureKey::Columns(active.to_vec()), &tp.pipeline),
        |active, labels| match mi_das {
            Some(mi) if active.len() == cols => mi.clone(),
            _ => ws.mi(active, labels),
        },
    )?;
    ws.run(&FeatureKey::Columns(sel.selected), &tp.pipeline)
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
    use crate::test_data::open_uniforms;
    use terrain_eval::metrics::{adjusted_mutual_information, adjusted_rand_index};

    /// The oracle of [`Consensus::estimate`]: §9.5 as printed, one candidate
    /// and one representation after the other, each transform applied and
    /// clustered from scratch ([`transforms::apply`], [`MiBackward::run`],
    /// [`ClusteringPipeline::run`]), nothing shared or cached.
    fn reference_steps(
        data: &SpectralData<'_>,
        k_max: usize,
        params: &ConsensusParams,
    ) -> Vec<ConsensusStep> {
        (params.k_min..=k_max)
            .map(|k| {
                let mut tp = params.transform;
                tp.pipeline.k = k;
                let seqs = data.sequences;
                let cluster = |t: Transformed| {
                    ClusteringPipeline::run(&t.x, t.d, seqs, &tp.pipeline).map(|r| r.labels)
                };
                let (mut labellings, mut failures) = (Vec::new(), Vec::new());
                for &r in &params.representations {
                    let transform = match r {
                        Representation::Le => Some(Transform::Le),
                        Representation::Lb => Some(Transform::Lb),
                        Representation::Ld => Some(Transform::Ld),
                        Representation::Pca => Some(Transform::Pca),
                        Representation::PcaMi => Some(Transform::PcaMi),
                        Representation::MiBinning => Some(Transform::MiBinning),
                        Representation::PcaMiBinning => Some(Transform::PcaMiBinning),
                        Representation::MiBackward => None,
                    };
                    let labels = match transform {
                        Some(t) => transforms::apply(t, data, &tp).and_then(cluster),
                        None => {
                            let cols = data.das.len() / seqs.iter().sum::<usize>();
                            let p = MiBackwardParams {
                                r: params.mi_backward_r,
                                target: tp.m.min(cols),
                                pipeline: tp.pipeline,
                                ksg: tp.ksg,
                            };
                            MiBackward::run(data.das, cols, seqs, &p).and_then(|sel| {
                                let x = gather_columns(data.das, cols, &sel.selected);
                                ClusteringPipeline::run(&x, sel.selected.len(), seqs, &tp.pipeline)
                                    .map(|r| r.labels)
                            })
                        }
                    };
                    match labels {
                        Ok(l) => labellings.push((r, l)),
                        Err(e) => failures.push((r, e)),
                    }
                }
                let only: Vec<&[u32]> = labellings.iter().map(|(_, l)| l.as_slice()).collect();
                let (ari_index, ami_index) = consensus_indices(&only).unwrap();
                ConsensusStep {
                    k,
                    ari_index,
                    ami_index,
                    labellings,
                    failures,
                }
            })
            .collect()
    }

    /// Windows of 32 samples (16 DAS bins) of three synthetic terrains in
    /// runs of 15: terrain j has a tone at bin 2 + 3j, a bin-1 tone of
    /// amplitude j and noise. Returns (DAS, windows).
    fn spectral(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        const M: usize = 32;
        let mut uniform = open_uniforms(seed);
        let mut das_of = terrain_dsp::AmplitudeSpectrum::new(M).unwrap();
        let (mut das, mut windows) = (Vec::new(), Vec::new());
        let mut spectrum = vec![0.0; M / 2];
        for i in 0..n {
            let j = ((i / 15) % 3) as f64;
            let (p1, p2) = (uniform(), uniform());
            let w: Vec<f64> = (0..M)
                .map(|t| {
                    let t = t as f64 / M as f64 * std::f64::consts::TAU;
                    3.0 * ((2.0 + 3.0 * j) * t + p1 * 6.3).cos()
                        + j * (t + p2 * 6.3).cos()
                        + (uniform() - 0.5)
                })
                .collect();
            das_of.compute(&w, &mut spectrum).unwrap();
            das.extend_from_slice(&spectrum);
            windows.extend_from_slice(&w);
        }
        (das, windows)
    }

    fn small_params() -> ConsensusParams {
        let mut p = ConsensusParams::default();
        p.transform.m = 4;
        p.transform.span = 8;
        p
    }

    /// The shared, cached, parallel estimate equals the oracle exactly: every
    /// candidate's labellings, failures (with their errors) and both indices,
    /// over two sequences, up to a k at which some representations fail.
    #[test]
    fn estimate_equals_the_unshared_reference() {
        let (das, windows) = spectral(150, 7);
        let seqs = [90, 60];
        let data = SpectralData::new(&das, 16, &seqs).with_windows(&windows);
        for (params, k_max) in [(small_params(), 6), {
            let mut p = small_params();
            p.mi_backward_r = 3;
            p.representations = vec![
                Representation::MiBackward,
                Representation::PcaMiBinning,
                Representation::Le,
            ];
            (p, 4)
        }] {
            let fast = Consensus::estimate(&data, k_max, &params).unwrap();
            let want = reference_steps(&data, k_max, &params);
            assert_eq!(fast.steps, want);
            assert!(fast.steps.iter().all(|s| s.labellings.len() >= 2));
        }
        let (das, windows) = spectral(48, 9);
        let data = SpectralData::new(&das, 16, &[48]).with_windows(&windows);
        let fast = Consensus::estimate(&data, 9, &small_params()).unwrap();
        let want = reference_steps(&data, 9, &small_params());
        assert!(want.iter().any(|s| !s.failures.is_empty()));
        assert_eq!(fast.steps, want);
    }

    #[test]
    fn params_rules() {
        assert!(ConsensusParams::default().validate().is_ok());
        let field = |p: ConsensusParams| match p.validate() {
            Err(KError::Check(CheckError::InvalidParam { field, .. })) => field,
            Err(KError::Selection(SelectionError::Check(CheckError::InvalidParam {
                field,
                ..
            }))) => field,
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
