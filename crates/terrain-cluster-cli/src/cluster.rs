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

use anyhow::{Context, Result, anyhow, bail};
use serde::Serialize;
use terrain_cli::choices::InitArg;
use terrain_cluster::{
    ClusterError, GmmEm, GmmEmParams, Init, InitParams, InitialModel, KMeans, KMeansInit,
    KMeansParams, MrfEm, MrfEmParams, NeighbourSize, NeighbourSizeParams,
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
    } = spec;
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
                            ..NeighbourSizeParams::new(k)
                        },
                    )
                    .map_err(|e| step_error(e, format!("neighbour-size estimation on {shape}")))?;
                    progress.done(&format!("S = {} (mean {:.2})", est.size, est.mean));
                    Some((est.size, Some(est.mean)))
                }
                _ => None,
            };
            match neighbours {
                Some((s, mean)) if s > 0 => {
                    progress.iterations(&format!("MRF-EM (S = {s})"));
                    let mrf = MrfEm::fit_observed(
                        &x,
                        d,
                        sequences,
                        &gmm.model,
                        &MrfEmParams::new(s),
                        &observe,
                    )
                    .map_err(|e| step_error(e, format!("MRF-EM (S = {s}) on {shape}")))?;
                    progress.done(&format!(
                        "{} iterations, objective {:.6e}",
                        mrf.iterations,
                        mrf.final_objective()
                    ));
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
