//! Temporally coherent clustering of logged drives (dissertation chapters 6–7;
//! ALGORITHMS.md §4–§7).
//!
//! **Data.** A feature matrix is a row-major `n × d` slice (`&[f64]` of length
//! `n·d`, one row per window, any unit: usually z-scored LB features), and
//! **the row order is the time order** (§0). Data made of several recordings
//! is passed with its `sequence_lengths` (summing to n): temporal neighbours
//! never cross a sequence boundary. Labels are `u32` cluster indices `0..k`
//! with no meaning beyond identity (match them to classes with
//! `terrain_eval::metrics`). Probabilities are natural-log, f64, and every n × k
//! table of distributions is a [`Posteriors`], normalised on construction.
//!
//! **Algorithms**, one per module:
//! - [`KMeans`]: Lloyd k-means with random, KKZ ([`kkz_seeds`]) or given centres.
//! - [`GmmEm`]: full-covariance GMM-EM in the log domain, ridge 1e-6 (A1),
//!   stopping rule |ΔL| ≤ 1e-3·|L| (E23).
//! - [`MrfEm`]: MRF-EM (Algorithm 2 with the corrected M-step of §5.3, E24),
//!   Gaussian neighbour kernel σ = S/2 ([`NeighbourMixer`]); S = 0 is GMM-EM.
//! - [`NeighbourSize`]: the neighbour-set size S̄ of §6 (E29, A34).
//! - [`InitialModel`] / [`Pddp`]: the Ch. 7 initialisations (random, k-means,
//!   PCA, PCA-kmeans, PCA-GMM, PCA-MRF) with [`OutlierRemoval`] (k-NN weights +
//!   [`UnivariateMcd`]).
//!
//! Randomised steps take a seed (default 0, [`defaults`]); with the seed fixed,
//! and always for the PDDP variants, the same input gives the same result bit
//! for bit, whatever the number of rayon threads: parallel reductions run over
//! fixed row chunks in a fixed order.
//!
//! **The thesis pipeline** (§7.1, §8.4.1): an initial model → GMM-EM on all
//! rows → S̄ → MRF-EM from the converged GMM:
//!
//! ```
//! use terrain_cluster::{
//!     GmmEm, GmmEmParams, GmmInit, Init, InitParams, InitialModel, MrfEm, MrfEmParams,
//!     NeighbourSize, NeighbourSizeParams,
//! };
//! // Two terrains in runs of 25 windows, 2 features.
//! let x: Vec<f64> = (0..200)
//!     .flat_map(|i| {
//!         let c = ((i / 25) % 2) as f64;
//!         let t = i as f64;
//!         [3.0 * c + (t * 1.7).sin(), (t * 2.3).cos()]
//!     })
//!     .collect();
//! let sequences = [120, 80]; // two recordings
//! let init = InitialModel::fit(&x, 2, &sequences, &InitParams::new(2, Init::PcaMrf))?;
//! let gmm = GmmEm::fit(&x, 2, &GmmEmParams::from_model(init.model))?;
//! let s = NeighbourSize::estimate(&x, 2, &sequences, &NeighbourSizeParams::new(2))?;
//! let mrf = MrfEm::fit(&x, 2, &sequences, &gmm.model, &MrfEmParams::new(s.size))?;
//! assert_eq!(mrf.labels.len(), 200);
//! # Ok::<(), terrain_cluster::ClusterError>(())
//! ```

#![deny(missing_docs)]

pub mod defaults;
mod density;
mod error;
mod fastmath;
pub mod feature_selection;
mod gmm_em;
pub mod init;
pub mod k_estimation;
mod mcd;
mod mixture;
pub mod mrf_em;
mod neighbour_size;
mod par;
mod posteriors;
mod stats;
#[cfg(test)]
mod test_data;

pub use error::ClusterError;
pub use gmm_em::{GmmEm, GmmEmParams, GmmInit, RandomCovariance, StopRule};
pub use init::{
    Init, InitParams, InitialModel, OutlierParams, OutlierRemoval, OutlierSide, Pddp, PddpOptions,
    PddpParams, Refinement, SplitCriterion, SubclusterNeighbours, knn_weights,
};
pub use mcd::{EXACT_CANDIDATES, McdParams, McdSubset, UnivariateMcd};
pub use mixture::GaussianMixture;
pub use mrf_em::{
    Boundary, DecreaseRule, MrfChecks, MrfEm, MrfEmParams, MrfLabels, MrfStop, NeighbourKernel,
    NeighbourMixer, VanishRule, neighbour_kernel,
};
pub use neighbour_size::{
    EvenRounding, NeighbourCount, NeighbourSize, NeighbourSizeParams, SizeBound,
};
pub use posteriors::Posteriors;
pub use stats::chi2_quantile;
pub use terrain_math::{CheckError, KMeans, KMeansInit, KMeansParams, kkz_seeds};
