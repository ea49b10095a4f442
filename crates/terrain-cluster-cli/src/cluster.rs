//! One clustering run: z-score the windows of the data being clustered
//! (ALGORITHMS.md §1.7), then k-means, GMM-EM, or the thesis pipeline
//! initialisation → GMM-EM → neighbour size S̄ → MRF-EM (§7.1).
//!
//! **Restarts.** The pipeline has none to parallelise: the PCA initialisations
//! are deterministic, `random` and `kmeans` are one seeded run each (as in
//! Tables 7.1/7.2, where reruns are separate seeds), k-means seeds with KKZ,
//! and GMM-EM and MRF-EM start from the one model before them. The work inside
//! each step is parallel in terrain-cluster (fixed row chunks, so the result
//! does not depend on the thread count).
//!
//! **No silent swap of models (issue 14).** S̄ is capped by the labels' dwell
//! structure and the longest recording (`--neighbour-bound dwell`, the
//! default; `none` is the dissertation's estimate). MRF-EM stops at its last
//! good iterate when a component vanishes (`--vanish last-good`, the
//! default) and counts objective decreases beyond 1e-3·|L2|. If the MRF
//! result still labels fewer clusters than its GMM start, the pipeline
//! returns the GMM result instead and says so: [`Clustering::mrf`] (in the
//! JSON report) carries the checks and `fallback`, and the terminal summary
//! names the fallback and its reason.

use anyhow::{Context, Result, anyhow, bail};
use serde::Serialize;
use terrain_cli::choices::InitArg;
use terrain_cluster::{
    ClusterError, GmmEm, GmmEmParams, Init, InitParams, InitialModel, KMeans, KMeansInit,
    KMeansParams, MrfChecks, MrfEm, MrfEmParams, NeighbourSize, NeighbourSizeParams, SizeBound,
    VanishRule,
};
use terrain_dsp::ZScore;

use terrain_cli::Progress;

/// Which model clusters (`--model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Lloyd k-means (KKZ seeding).
    Kmeans,
    /// Full-covariance GMM-EM.
    Gmm,
    /// MRF-EM (the default).
    Mrf,
}

impl Model {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Model::Kmeans => "kmeans",
            Model::Gmm => "gmm",
            Model::Mrf => "mrf",
        }
    }
}

/// Neighbour-set size: estimated (S̄, §6) or fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Neighbours {
    /// Estimate S̄.
    Auto,
    /// A fixed even size S (0 is plain GMM-EM).
    Fixed(usize),
}

/// S̄ cap (`--neighbour-bound`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BoundArg {
    /// Capped by the labels' dwell statistic and the longest recording (default).
    Dwell,
    /// The χ² estimate as it is (§6.3.2).
    None,
}

impl From<BoundArg> for SizeBound {
    fn from(b: BoundArg) -> Self {
        match b {
            BoundArg::Dwell => SizeBound::DwellAndLength,
            BoundArg::None => SizeBound::None,
        }
    }
}

/// What MRF-EM does when a component vanishes (`--vanish`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VanishArg {
    /// Stop at the last iterate without a vanished component (default).
    LastGood,
    /// Iterate on and only count.
    Continue,
}

impl From<VanishArg> for VanishRule {
    fn from(v: VanishArg) -> Self {
        match v {
            VanishArg::LastGood => VanishRule::LastGood,
            VanishArg::Continue => VanishRule::Continue,
        }
    }
}

/// What the MRF-EM guards found, in the JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct MrfReport {
    /// The vanishing rule (`last-good` or `continue`).
    pub vanish_rule: &'static str,
    /// The checks of the run (clusters at the start and the end, vanished
    /// components, objective decreases beyond 1e-3·|L2|, an early stop).
    #[serde(flatten)]
    pub checks: MrfChecks,
    /// Whether the pipeline returned the GMM start instead of MRF-EM.
    pub fallback: bool,
    /// Why, if it did.
    pub fallback_reason: Option<String>,
}

impl MrfReport {
    fn new(c: &MrfChecks, rule: VanishRule) -> Self {
        let fallback = c.below_start();
        Self {
            vanish_rule: rule.name(),
            checks: c.clone(),
            fallback,
            fallback_reason: fallback.then(|| {
                format!(
                    "MRF-EM labels {} clusters, its GMM start {}; the GMM result is returned",
                    c.final_clusters, c.start_clusters
                )
            }),
        }
    }
}

/// A clustering and what the summary reports.
#[derive(Debug, Clone, Serialize)]
pub struct Clustering {
    /// Cluster of each window.
    pub labels: Vec<u32>,
    /// Cluster posterior of each window (`n × k`), if the model has one: the
    /// responsibilities for GMM-EM, the smoothed posterior q for MRF-EM (whose
    /// labels are argmax q, A32), so that `labels` is always its argmax.
    #[serde(skip)]
    pub posteriors: Option<Vec<f64>>,
    /// Objective per iteration (log-likelihood for GMM, L2 (6.4) for MRF, −SSE for k-means).
    pub objective: Vec<f64>,
    /// Iterations of the final model.
    pub iterations: usize,
    /// Whether it converged.
    pub converged: bool,
    /// Neighbour-set size used (MRF).
    pub neighbours: Option<usize>,
    /// The estimated S̄ (mean before rounding), if estimated.
    pub neighbours_mean: Option<f64>,
    /// The estimated S̄ before the bound, if estimated.
    pub neighbours_unbounded: Option<usize>,
    /// MRF-EM's checks and whether the pipeline fell back to the GMM (MRF, S > 0).
    pub mrf: Option<MrfReport>,
    /// Windows per cluster.
    pub sizes: Vec<usize>,
    /// Cluster means in z-scored feature space, `k × d`.
    pub means: Vec<Vec<f64>>,
    /// The z-score normaliser fitted on the clustered windows.
    pub normaliser: ZScore,
}

/// What to cluster with.
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    /// Number of clusters.
    pub k: usize,
    /// Model.
    pub model: Model,
    /// Initialisation of GMM/MRF.
    pub init: InitArg,
    /// Neighbour-set size of MRF-EM.
    pub neighbours: Neighbours,
    /// Seed.
    pub seed: u64,
    /// S̄ cap.
    pub bound: BoundArg,
    /// MRF-EM's rule for a vanishing component.
    pub vanish: VanishArg,
}

/// Adds what a failing step was doing (and, for data the model cannot
/// support, what to try) to a terrain-cluster error.
fn step_error(e: ClusterError, step: String) -> anyhow::Error {
    let hint = match &e {
        ClusterError::DegenerateFeatures { .. } | ClusterError::SingularCovariance { .. } => {
            "; a full-covariance cluster needs more distinct windows than features: try a \
             smaller --k, fewer --channels/--features, or more input"
        }
        ClusterError::EmptyComponent { .. } => {
            "; a cluster lost all its windows: try a smaller --k or another --init"
        }
        _ => "",
    };
    anyhow!("{step}: {e}{hint}")
}

/// Clusters `raw` (`n × d` raw features, rows in time order, `sequences` the
/// window counts of the recordings, each its own time sequence), reporting
/// the phases and EM iterations on `progress`.
pub fn cluster(
    raw: &[f64],
    d: usize,
    sequences: &[usize],
    spec: Spec,
    progress: &Progress,
) -> Result<Clustering> {
    let Spec {
        k,
        model,
        init,
        neighbours,
        seed,
        bound,
        vanish,
    } = spec;
    let mut mrf_report = None;
    let mut unbounded = None;
    let n = raw.len() / d.max(1);
    let shape = format!("{n} windows × {d} features, k = {k}");
    let normaliser = ZScore::fit(raw, d).context("z-scoring the features")?;
    let mut x = raw.to_vec();
    normaliser
        .transform(&mut x)
        .context("z-scoring the features")?;
    let observe = |t: usize, objective: f64| progress.iteration(t, objective);
    let (labels, posteriors, objective, iterations, converged, s_used, s_mean, means) = match model
    {
        Model::Kmeans => {
            progress.phase("k-means (KKZ seeds)");
            let km = KMeans::fit(
                &x,
                d,
                &KMeansParams {
                    seed,
                    init: KMeansInit::Kkz,
                    ..KMeansParams::new(k)
                },
            )
            .map_err(|e| step_error(e.into(), format!("k-means of {shape}")))?;
            progress.done(&format!("{} iterations, SSE {:.6e}", km.iterations, km.sse));
            let means = km.centres.chunks(d).map(<[f64]>::to_vec).collect();
            (
                km.labels,
                None,
                vec![-km.sse],
                km.iterations,
                km.converged,
                None,
                None,
                means,
            )
        }
        Model::Gmm | Model::Mrf => {
            let name = init.name();
            progress.phase(&format!("initialisation ({name})"));
            let start = InitialModel::fit(
                &x,
                d,
                sequences,
                &InitParams {
                    seed,
                    ..InitParams::new(k, Init::from(init))
                },
            )
            .map_err(|e| step_error(e, format!("{name} initialisation of {shape}")))?;
            progress.done("");
            progress.iterations("GMM-EM");
            let gmm = GmmEm::fit_observed(&x, d, &GmmEmParams::from_model(start.model), &observe)
                .map_err(|e| step_error(e, format!("GMM-EM on {shape}")))?;
            progress.done(&format!(
                "{} iterations, log-likelihood {:.6e}",
                gmm.iterations,
                gmm.final_log_likelihood()
            ));
            let neighbours = match (model, neighbours) {
                (Model::Mrf, Neighbours::Fixed(s)) => Some((s, None)),
                (Model::Mrf, Neighbours::Auto) => {
                    progress.phase("neighbour size S̄");
                    let est = NeighbourSize::estimate(
                        &x,
                        d,
                        sequences,
                        &NeighbourSizeParams {
                            seed,
                            bound: bound.into(),
                            ..NeighbourSizeParams::new(k)
                        },
                    )
                    .map_err(|e| step_error(e, format!("neighbour-size estimation on {shape}")))?;
                    progress.done(&format!(
                        "S = {} (mean {:.2}; unbounded {}, dwell cap {}, length cap {})",
                        est.size, est.mean, est.unbounded, est.dwell_bound, est.length_bound
                    ));
                    unbounded = Some(est.unbounded);
                    Some((est.size, Some(est.mean)))
                }
                _ => None,
            };
            let mrf = match neighbours {
                Some((s, _)) if s > 0 => {
                    progress.iterations(&format!("MRF-EM (S = {s})"));
                    let rule = VanishRule::from(vanish);
                    let mrf = MrfEm::fit_observed(
                        &x,
                        d,
                        sequences,
                        &gmm.model,
                        &MrfEmParams {
                            vanish: rule,
                            ..MrfEmParams::new(s)
                        },
                        &observe,
                    )
                    .map_err(|e| step_error(e, format!("MRF-EM (S = {s}) on {shape}")))?;
                    let report = MrfReport::new(&mrf.checks, rule);
                    progress.done(&format!(
                        "{} iterations, objective {:.6e}{}{}",
                        mrf.iterations,
                        mrf.final_objective(),
                        report
                            .checks
                            .stopped
                            .as_ref()
                            .map_or(String::new(), |r| format!("; stopped early: {r}")),
                        report
                            .fallback_reason
                            .as_ref()
                            .map_or(String::new(), |r| format!("; FALLBACK: {r}")),
                    ));
                    let fallback = report.fallback;
                    mrf_report = Some(report);
                    (!fallback).then_some(mrf)
                }
                _ => None,
            };
            match (mrf, neighbours) {
                (Some(mrf), Some((s, mean))) => {
                    let means = mrf.components.iter().map(|g| g.mean.clone()).collect();
                    (
                        mrf.labels,
                        Some(mrf.smoothed.as_slice().to_vec()),
                        mrf.objective,
                        mrf.iterations,
                        mrf.converged,
                        Some(s),
                        mean,
                        means,
                    )
                }
                // S = 0 is plain GMM-EM (A33), which has run to its stopping
                // rule above; MrfEm with S = 0 from that result would go on
                // past the rule, so `--neighbours 0` would not equal `--model gmm`.
                // A fallback (`mrf_report.fallback`) also lands here.
                _ => {
                    let means = gmm
                        .model
                        .components
                        .iter()
                        .map(|g| g.mean.clone())
                        .collect();
                    (
                        gmm.labels,
                        Some(gmm.posteriors.as_slice().to_vec()),
                        gmm.log_likelihood,
                        gmm.iterations,
                        gmm.converged,
                        neighbours.map(|(s, _)| s),
                        neighbours.and_then(|(_, m)| m),
                        means,
                    )
                }
            }
        }
    };
    if labels.len() != n {
        bail!(
            "{} labels for {n} windows (a terrain-cluster bug)",
            labels.len()
        );
    }
    let mut sizes = vec![0usize; k];
    for &l in &labels {
        if let Some(s) = sizes.get_mut(l as usize) {
            *s += 1;
        }
    }
    Ok(Clustering {
        labels,
        posteriors,
        objective,
        iterations,
        converged,
        neighbours: s_used,
        neighbours_mean: s_mean,
        neighbours_unbounded: unbounded,
        mrf: mrf_report,
        sizes,
        means,
        normaliser,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two well-separated 2-D clusters in patches of 20 windows, as two recordings.
    fn data() -> (Vec<f64>, Vec<usize>) {
        let x = (0..120)
            .flat_map(|i| {
                let t = i as f64;
                let c = ((i / 20) % 2) as f64;
                [6.0 * c + (t * 1.7).sin(), 3.0 * c + (t * 2.3).cos()]
            })
            .collect();
        (x, vec![70, 50])
    }

    fn spec(model: Model) -> Spec {
        Spec {
            k: 2,
            model,
            init: InitArg::PcaMrf,
            neighbours: Neighbours::Auto,
            seed: 0,
            bound: BoundArg::Dwell,
            vanish: VanishArg::LastGood,
        }
    }

    fn argmax(row: &[f64]) -> u32 {
        let mut best = 0;
        for (j, v) in row.iter().enumerate() {
            if *v > row[best] {
                best = j;
            }
        }
        best as u32
    }

    #[test]
    fn labels_are_the_argmax_of_the_reported_posterior() {
        let (x, seqs) = data();
        for model in [Model::Gmm, Model::Mrf] {
            let c = cluster(&x, 2, &seqs, spec(model), &Progress::hidden()).unwrap();
            let q = c.posteriors.as_ref().unwrap();
            assert_eq!(q.len(), 240);
            for (i, row) in q.chunks(2).enumerate() {
                assert!((row.iter().sum::<f64>() - 1.0).abs() <= 1e-12);
                assert_eq!(c.labels[i], argmax(row), "{model:?} window {i}");
            }
            assert_eq!(c.sizes.iter().sum::<usize>(), 120);
            assert_eq!(c.objective.len(), c.iterations + 1);
        }
        let c = cluster(&x, 2, &seqs, spec(Model::Kmeans), &Progress::hidden()).unwrap();
        assert!(c.posteriors.is_none() && c.sizes.iter().sum::<usize>() == 120);
    }

    #[test]
    fn neighbours_zero_is_the_gmm_bit_for_bit() {
        let (x, seqs) = data();
        let gmm = cluster(&x, 2, &seqs, spec(Model::Gmm), &Progress::hidden()).unwrap();
        let s0 = Spec {
            neighbours: Neighbours::Fixed(0),
            ..spec(Model::Mrf)
        };
        let mrf = cluster(&x, 2, &seqs, s0, &Progress::hidden()).unwrap();
        assert_eq!(mrf.labels, gmm.labels);
        assert_eq!(mrf.posteriors, gmm.posteriors);
        assert_eq!(mrf.objective, gmm.objective);
        assert_eq!(mrf.neighbours, Some(0));
    }

    /// A start model MRF-EM cannot keep: a third cluster that only lives in
    /// isolated windows among long patches of two others (every 25th window,
    /// 2.5σ off the first), at S = 32. With `continue` MRF-EM drains it and
    /// the pipeline returns the GMM result, saying so; with `last-good` it
    /// stops before and keeps all three clusters, saying that.
    #[test]
    fn a_vanishing_cluster_is_never_a_silent_swap() {
        let x: Vec<f64> = (0..1000)
            .flat_map(|i| {
                let t = i as f64;
                let (cx, cy) = if i % 25 == 12 {
                    (0.0, 2.5)
                } else if (i / 100) % 2 == 0 {
                    (0.0, 0.0)
                } else {
                    (8.0, 0.0)
                };
                [cx + (t * 1.7).sin(), cy + (t * 2.3).cos()]
            })
            .collect();
        let base = Spec {
            k: 3,
            neighbours: Neighbours::Fixed(32),
            init: InitArg::KMeans,
            ..spec(Model::Mrf)
        };
        let gmm = cluster(
            &x,
            2,
            &[1000],
            Spec {
                model: Model::Gmm,
                ..base
            },
            &Progress::hidden(),
        )
        .unwrap();
        assert_eq!(
            gmm.sizes.iter().filter(|&&s| s > 0).count(),
            3,
            "{:?}",
            gmm.sizes
        );
        let last = cluster(&x, 2, &[1000], base, &Progress::hidden()).unwrap();
        let lm = last.mrf.as_ref().unwrap();
        assert!(!lm.fallback && lm.checks.stopped.is_some(), "{lm:?}");
        assert!(last.sizes.iter().all(|&s| s > 0), "{:?}", last.sizes);
        let on = cluster(
            &x,
            2,
            &[1000],
            Spec {
                vanish: VanishArg::Continue,
                ..base
            },
            &Progress::hidden(),
        );
        let on = on.unwrap();
        let m = on.mrf.as_ref().unwrap();
        assert!(
            m.checks.vanished_iterates > 0 && m.checks.stopped.is_none(),
            "{m:?}"
        );
        assert!(
            m.fallback && m.checks.final_clusters < m.checks.start_clusters,
            "{m:?}"
        );
        assert_eq!(on.labels, gmm.labels, "the fallback is the GMM result");
        assert_eq!(on.objective, gmm.objective);
        let text = |c: &Clustering| {
            crate::output::summary_text(&crate::output::Summary {
                windows: 1000,
                columns: vec![],
                clustering: c.clone(),
                k_estimation: None,
                labels: None,
            })
        };
        let t = text(&on);
        assert!(
            t.contains("FALLBACK to the GMM start: MRF-EM labels 2 clusters, its GMM start 3"),
            "{t}"
        );
        let t = text(&last);
        assert!(
            t.contains("MRF-EM stopped at its last good iterate") && !t.contains("FALLBACK"),
            "{t}"
        );
        let json = serde_json::to_value(&on).unwrap();
        assert_eq!(json["mrf"]["fallback"], true);
    }

    #[test]
    fn a_degenerate_step_names_the_step_the_shape_and_a_remedy() {
        // Three distinct rows cannot make four clusters.
        let x: Vec<f64> = (0..60).flat_map(|i| [(i % 3) as f64, 0.5]).collect();
        let s = Spec {
            k: 4,
            ..spec(Model::Mrf)
        };
        let e = format!(
            "{:#}",
            cluster(&x, 2, &[60], s, &Progress::hidden()).unwrap_err()
        );
        assert!(
            e.contains("pca-mrf initialisation of 60 windows × 2 features, k = 4")
                && e.contains("--k"),
            "{e}"
        );
    }
}
