//! Every default of this crate, in one place, with where it comes from.
//!
//! The `Default` impls of the `XxxParams` structs use these constants and
//! nothing else, so that a default changes here or nowhere.

/// Lloyd k-means iteration cap (ALGORITHMS.md §4.1); k-means lives in
/// terrain-math, which owns the value.
pub const KMEANS_MAX_ITER: usize = terrain_math::kmeans::defaults::MAX_ITER;

/// k-means centre-shift tolerance. 0 means the thesis rule only: stop when the
/// assignments stop changing (§4.1). A positive value adds sklearn's rule
/// (squared centre shift ≤ tol · mean feature variance).
pub const KMEANS_TOL: f64 = terrain_math::kmeans::defaults::TOL;

/// EM relative stopping tolerance ε in |L_t − L_{t−1}| ≤ ε·|L_{t−1}| (E23),
/// shared by GMM-EM and MRF-EM (§5.3 step 4).
pub const EM_TOL: f64 = 1e-3;

/// EM iteration cap (A28), shared by GMM-EM and MRF-EM.
pub const EM_MAX_ITER: usize = 500;

/// Covariance ridge `reg·I` (A1; sklearn's `reg_covar` default).
pub const RIDGE: f64 = terrain_dsp::DEFAULT_RIDGE;

/// The MRF smoothing weight β (§5.2, following Diplaros et al. 2007).
pub const MRF_BETA: f64 = 0.5;

/// Neighbour count S of the 2-component MRF inside PCA-MRF (§7.4.1: "the direct
/// neighbours only").
pub const PCA_MRF_NEIGHBOURS: usize = 2;

/// Confidence of the χ²_d outlier test of the neighbour-set size (§6).
pub const NEIGHBOUR_SIZE_CONFIDENCE: f64 = 0.95;

/// k of the k-NN outlier weights (§7.2; insensitive for k ∈ [8, 32]).
pub const OUTLIER_KNN: usize = 16;

/// Reweighting and outlier quantile of the univariate MCD, χ²_{1,0.975} (§7.2).
pub const MCD_QUANTILE: f64 = 0.975;

/// Seed of every randomised step unless the caller sets one (STYLE.md §4).
pub const SEED: u64 = terrain_math::kmeans::defaults::SEED;

/// Independent restarts of a randomly initialised k-means or GMM-EM.
pub const RESTARTS: usize = terrain_math::kmeans::defaults::RESTARTS;
