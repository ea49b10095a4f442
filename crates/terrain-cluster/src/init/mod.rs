//! Initial models for GMM-EM (ALGORITHMS.md §4.2, §7; dissertation §6.4.1 and
//! Ch. 7).
//!
//! | [`Init`] | what | deterministic |
//! |---|---|---|
//! | `Random` | k random rows as means, π = 1/k, global Σ (A29) | given the seed |
//! | `KMeans` | member statistics of a seeded random k-means run | given the seed |
//! | `Pca` | PDDP ([`Pddp`], largest-SSE split, E30) | yes |
//! | `PcaKMeans` | PDDP, each split refined by 2-means | yes |
//! | `PcaGmm` | PDDP, each split refined by a 2-component GMM | yes |
//! | `PcaMrf` | PDDP, each split refined by a 2-component MRF, S = 2 | yes |
//!
//! The PDDP variants remove k-NN/MCD outliers first ([`OutlierRemoval`],
//! §7.2); θ is computed on the remaining rows, and GMM-EM then runs on the
//! full data (§8.4.1). The random and k-means rows of Tables 7.1/7.2 are the
//! Ch. 6 inits, without outlier removal.

mod outliers;
mod pddp;

pub use outliers::{OutlierParams, OutlierRemoval, OutlierSide, knn_weights};
pub use pddp::{Pddp, PddpOptions, PddpParams, Refinement, SplitCriterion, SubclusterNeighbours};

use crate::defaults;
use crate::error::{ClusterError, check_matrix, check_sequences};
use crate::gmm_em::{RandomCovariance, kmeans_mixture, random_mixture};
use crate::mixture::GaussianMixture;
use crate::mrf_em::MrfEmParams;
use terrain_math::kmeans::KMeansInit;

/// The initialisations compared in Ch. 7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Init {
    /// Random rows as means (§6.4.1).
    Random,
    /// Seeded k-means (§6.4.1).
    KMeans,
    /// Plain PDDP.
    Pca,
    /// PDDP + 2-means.
    PcaKMeans,
    /// PDDP + 2-component GMM.
    PcaGmm,
    /// PDDP + 2-component MRF (S = 2), the thesis's best (Table 7.1/7.2).
    #[default]
    PcaMrf,
}

impl Init {
    /// The PDDP refinement of a divisive variant; `None` for random/k-means.
    pub fn refinement(self) -> Option<Refinement> {
        match self {
            Init::Random | Init::KMeans => None,
            Init::Pca => Some(Refinement::None),
            Init::PcaKMeans => Some(Refinement::KMeans),
            Init::PcaGmm => Some(Refinement::Gmm),
            Init::PcaMrf => Some(Refinement::Mrf),
        }
    }

    /// Whether the same input always gives the same model (regardless of the seed).
    pub fn is_deterministic(self) -> bool {
        self.refinement().is_some()
    }
}

/// Parameters of [`InitialModel::fit`]. Defaults: PCA-MRF, seed 0, outlier
/// removal with k = 16, [`MrfEmParams::default`] for the refinements,
/// [`PddpOptions::default`], global covariances for the random init (A29).
#[derive(Debug, Clone, PartialEq)]
pub struct InitParams {
    /// Number of components, ≥ 1.
    pub k: usize,
    /// Which initialisation.
    pub init: Init,
    /// Seed of the random and k-means inits.
    pub seed: u64,
    /// Outlier removal of the PDDP variants; `None` keeps every row.
    pub outliers: Option<OutlierParams>,
    /// EM settings of the refinements (and the ridge of every variant).
    pub em: MrfEmParams,
    /// The divisive step's options (E30, E31, A37, A39).
    pub pddp: PddpOptions,
    /// Component covariances of the random init (A29).
    pub random_covariance: RandomCovariance,
}

impl InitParams {
    /// k components with the given init, every other field at its default.
    pub fn new(k: usize, init: Init) -> Self {
        Self {
            k,
            init,
            seed: defaults::SEED,
            outliers: Some(OutlierParams::default()),
            em: MrfEmParams::default(),
            pddp: PddpOptions::default(),
            random_covariance: RandomCovariance::Global,
        }
    }

    fn pddp_params(&self, refinement: Refinement) -> PddpParams {
        PddpParams {
            k: self.k,
            refinement,
            outliers: self.outliers,
            em: self.em,
            options: self.pddp,
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        self.pddp_params(Refinement::None).validate()
    }
}

/// An initial model and, for the PDDP variants, how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialModel {
    /// The initial θ for GMM-EM.
    pub model: GaussianMixture,
    /// The divisive run (PDDP variants only).
    pub pddp: Option<Pddp>,
}

impl InitialModel {
    /// Initialises a k-component model on the row-major `n × d` matrix `x`
    /// (time-ordered sequences of `sequence_lengths`, used by PCA-MRF).
    pub fn fit(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &InitParams,
    ) -> Result<InitialModel, ClusterError> {
        params.validate()?;
        let n = check_matrix(x, d)?;
        check_sequences(sequence_lengths, n)?;
        let ridge = params.em.ridge;
        match params.init.refinement() {
            Some(r) => {
                let p = Pddp::fit(x, d, sequence_lengths, &params.pddp_params(r))?;
                Ok(InitialModel {
                    model: p.model.clone(),
                    pddp: Some(p),
                })
            }
            None => {
                let model = if params.init == Init::Random {
                    random_mixture(
                        x,
                        d,
                        params.k,
                        params.seed,
                        0,
                        ridge,
                        params.random_covariance,
                    )?
                } else {
                    kmeans_mixture(x, d, params.k, KMeansInit::Random, params.seed, 0, ridge)?
                };
                Ok(InitialModel { model, pddp: None })
            }
        }
    }
}
