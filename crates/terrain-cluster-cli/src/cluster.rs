//! One clustering run: z-score the windows of the data being clustered
//! (ALGORITHMS.md §1.7), then k-means, GMM-EM, or the thesis pipeline
//! initialisation → GMM-EM → neighbour size S̄ → MRF-EM (§7.1).

use anyhow::{Result, bail};
use serde::Serialize;
use terrain_cluster::{
    GmmEm, GmmEmParams, Init, InitParams, InitialModel, KMeans, KMeansInit, KMeansParams, MrfEm,
    MrfEmParams, NeighbourSize, NeighbourSizeParams,
};
use terrain_dsp::ZScore;

/// Which model clusters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Lloyd k-means (KKZ seeding).
    Kmeans,
    /// Full-covariance GMM-EM.
    Gmm,
    /// MRF-EM (the default).
    Mrf,
}

/// Neighbour-set size: estimated (S̄, §6) or fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Neighbours {
    /// Estimate S̄.
    Auto,
    /// A fixed even size S (0 is plain GMM-EM).
    Fixed(usize),
}

/// Parses an initialisation name.
pub fn parse_init(s: &str) -> Result<Init> {
    Ok(match s {
        "random" => Init::Random,
        "kmeans" => Init::KMeans,
        "pca" => Init::Pca,
        "pca-kmeans" => Init::PcaKMeans,
        "pca-gmm" => Init::PcaGmm,
        "pca-mrf" => Init::PcaMrf,
        other => {
            bail!("--init {other}: expected pca-mrf, pca-gmm, pca-kmeans, pca, kmeans or random")
        }
    })
}

/// A clustering and what the summary reports.
#[derive(Debug, Clone, Serialize)]
pub struct Clustering {
    /// Cluster of each window.
    pub labels: Vec<u32>,
    /// Cluster posterior of each window (`n × k`), if the model has one.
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
    pub init: Init,
    /// Neighbour-set size of MRF-EM.
    pub neighbours: Neighbours,
    /// Seed.
    pub seed: u64,
}

/// Clusters `x` (`n × d` raw features, rows in time order, `sequences` their
/// recording lengths).
pub fn cluster(raw: &[f64], d: usize, sequences: &[usize], spec: Spec) -> Result<Clustering> {
    let Spec {
        k,
        model,
        init,
        neighbours,
        seed,
    } = spec;
    let normaliser = ZScore::fit(raw, d)?;
    let mut x = raw.to_vec();
    normaliser.transform(&mut x)?;
    let n = x.len() / d;
    let (labels, posteriors, objective, iterations, converged, s_used, s_mean, means) = match model
    {
        Model::Kmeans => {
            let km = KMeans::fit(
                &x,
                d,
                &KMeansParams {
                    seed,
                    init: KMeansInit::Kkz,
                    ..KMeansParams::new(k)
                },
            )?;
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
            let start = InitialModel::fit(
                &x,
                d,
                sequences,
                &InitParams {
                    seed,
                    ..InitParams::new(k, init)
                },
            )?;
            let gmm = GmmEm::fit(&x, d, &GmmEmParams::from_model(start.model))?;
            if model == Model::Gmm {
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
                    None,
                    None,
                    means,
                )
            } else {
                let (s, mean) = match neighbours {
                    Neighbours::Fixed(s) => (s, None),
                    Neighbours::Auto => {
                        let est = NeighbourSize::estimate(
                            &x,
                            d,
                            sequences,
                            &NeighbourSizeParams {
                                seed,
                                ..NeighbourSizeParams::new(k)
                            },
                        )?;
                        (est.size, Some(est.mean))
                    }
                };
                let mrf = MrfEm::fit(&x, d, sequences, &gmm.model, &MrfEmParams::new(s))?;
                let means = mrf.components.iter().map(|g| g.mean.clone()).collect();
                (
                    mrf.labels,
                    Some(mrf.posteriors.as_slice().to_vec()),
                    mrf.objective,
                    mrf.iterations,
                    mrf.converged,
                    Some(s),
                    mean,
                    means,
                )
            }
        }
    };
    let mut sizes = vec![0usize; k];
    for &l in &labels {
        if let Some(s) = sizes.get_mut(l as usize) {
            *s += 1;
        }
    }
    debug_assert_eq!(labels.len(), n);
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
