//! Estimating the number of clusters k (dissertation Ch. 9; ALGORITHMS.md §9).
//!
//! | [`KMethod`] | algorithm | score per candidate (in [`KEstimate::scores`]) | k̂ |
//! |---|---|---|---|
//! | `Bic` | [`Bic`]: GMM-EM (PCA-MRF init) for k = 1..=k_max, BIC = 2 ln L − p ln n (E39) | BIC(k) | argmax |
//! | `XMeans` | [`XMeans`]: k-means splitting by the spherical BIC ([`XMeansBic`], E40/E41) | global BIC per round | where splitting stops |
//! | `GMeans` | [`GMeans`]: k-means splitting by Anderson–Darling A*² > 1.8692 (α = 1e-4, E42) | largest A*² per round | where splitting stops |
//! | `PgMeans` | [`PgMeans`]: GMM_k tested by 18 random projections, Lilliefors at α/18 (E43–E45) | max D / D_cv per k | first accepted |
//! | `ConsensusAri`, `ConsensusAmi` | [`Consensus`] over the representations of §9.5 (E46, A52) | CI(k) | argmax |
//!
//! Ties go to the smaller k. Every randomised step (x-means split points,
//! pg-means projections and candidate rows, the k-means inside the pipeline's
//! neighbour-size estimate) is seeded by [`KParams::seed`], so a seed gives
//! the same estimate bit for bit. Candidate k are fitted in parallel where they
//! are independent (BIC, consensus).
//!
//! §9.4.1: BIC and pg-means estimate k with a non-temporal GMM, and the thesis
//! then clusters with MRF-EM at k̂; consensus clusters LB with the MRF at k̂;
//! x-means and g-means report their own k-means partitions
//! ([`KEstimate::labels`]).
//!
//! ```
//! use terrain_cluster::k_estimation::{KMethod, estimate_k};
//! // Three well-separated spherical Gaussian terrains (centres on a triangle, so
//! // they stay spherical after the z-score) in runs of 25 windows, one sequence.
//! let mut s = 1u64;
//! let mut uniform = move || {
//!     s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
//!     ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
//! };
//! let mut normal = move || {
//!     (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos()
//! };
//! let x: Vec<f64> = (0..300)
//!     .flat_map(|i| {
//!         let angle = std::f64::consts::TAU * ((i / 25) % 3) as f64 / 3.0;
//!         [10.0 * angle.cos() + normal(), 10.0 * angle.sin() + normal()]
//!     })
//!     .collect();
//! for method in [KMethod::Bic, KMethod::XMeans, KMethod::GMeans, KMethod::PgMeans] {
//!     let est = estimate_k(&x, 2, &[300], 6, method, 0)?;
//!     assert_eq!(est.k, 3, "{method:?}");
//! }
//! # Ok::<(), terrain_cluster::k_estimation::KError>(())
//! ```

mod bic;
mod consensus;
mod error;
mod gmeans;
mod pgmeans;
mod splitting;
mod xmeans;

pub use bic::{Bic, BicParams, bic_from_log_likelihood, gmm_bic, gmm_parameter_count};
pub use consensus::{
    Agreement, Consensus, ConsensusParams, ConsensusStep, Representation, THESIS_REPRESENTATIONS,
    consensus_indices,
};
pub use error::KError;
pub use gmeans::{
    CRITICAL_VALUE_1E4, GMeans, GMeansParams, GMeansRound, anderson_darling,
    anderson_darling_corrected, normal_cdf,
};
pub use pgmeans::{
    DEFAULT_ALPHA, DEFAULT_PROJECTIONS, PgMeans, PgMeansInit, PgMeansParams, PgMeansStep,
    ks_statistic_mixture, lilliefors_critical_value, lilliefors_p_value,
};
pub use xmeans::{MIN_SPLIT_SIZE, XMeans, XMeansBic, XMeansParams, XMeansRound, spherical_bic};

use terrain_dsp::ZScore;

use crate::defaults;
use crate::feature_selection::SpectralData;
use error::{check_len, check_matrix, invalid};

/// The k-estimation methods of Ch. 9.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum KMethod {
    /// BIC over GMM-EM fits.
    #[default]
    Bic,
    /// x-means.
    XMeans,
    /// g-means.
    GMeans,
    /// pg-means.
    PgMeans,
    /// Consensus index with ARI.
    ConsensusAri,
    /// Consensus index with AMI.
    ConsensusAmi,
}

impl KMethod {
    /// Every method, in the order of Tables 9.1–9.4.
    pub const ALL: [KMethod; 6] = [
        KMethod::Bic,
        KMethod::XMeans,
        KMethod::GMeans,
        KMethod::PgMeans,
        KMethod::ConsensusAri,
        KMethod::ConsensusAmi,
    ];

    /// The command-line name (`bic`, `xmeans`, `gmeans`, `pgmeans`,
    /// `consensus-ari`, `consensus-ami`).
    pub fn name(self) -> &'static str {
        match self {
            KMethod::Bic => "bic",
            KMethod::XMeans => "xmeans",
            KMethod::GMeans => "gmeans",
            KMethod::PgMeans => "pgmeans",
            KMethod::ConsensusAri => "consensus-ari",
            KMethod::ConsensusAmi => "consensus-ami",
        }
    }

    /// Parses a command-line name.
    pub fn from_name(name: &str) -> Result<KMethod, KError> {
        KMethod::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                invalid(
                    "method",
                    name,
                    "one of bic, xmeans, gmeans, pgmeans, consensus-ari, consensus-ami",
                )
            })
    }

    /// Whether the method needs [`KInput::spectra`].
    pub fn needs_spectra(self) -> bool {
        matches!(self, KMethod::ConsensusAri | KMethod::ConsensusAmi)
    }
}

/// The estimate and the score of every candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct KEstimate {
    /// The method.
    pub method: KMethod,
    /// The estimated number of clusters k̂.
    pub k: usize,
    /// (k, score) of every candidate or round, in order; see the module table
    /// for what the score is. Failed candidates score −∞.
    pub scores: Vec<(usize, f64)>,
    /// The method's own partition (x-means, g-means), `None` otherwise.
    pub labels: Option<Vec<u32>>,
    /// Whether k_max cut the search short (x-means, g-means: more splits were
    /// wanted; pg-means: no model was accepted).
    pub capped: bool,
}

/// The data of a k estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KInput<'a> {
    /// The clustering features (LB in the thesis), row-major `n × d`.
    pub x: &'a [f64],
    /// Their dimension d.
    pub d: usize,
    /// Lengths of the time-ordered sequences (summing to n).
    pub sequences: &'a [usize],
    /// The spectra of the same windows, for the consensus representations.
    pub spectra: Option<SpectralData<'a>>,
}

/// Parameters of [`estimate_k_with`]. Defaults: BIC, k_max 10, seed 0, the
/// features z-scored first, and every method's own defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct KParams {
    /// The method.
    pub method: KMethod,
    /// Largest candidate k, ≥ 1 (≥ 2 for consensus). A46: the thesis's range
    /// is not given; 10 by default (x-means/g-means reach 23–24 in Ch. 9
    /// with the literal BIC, so raise it to reproduce that).
    pub k_max: usize,
    /// The seed of every randomised step; it replaces the seeds of the
    /// per-method parameters below.
    pub seed: u64,
    /// z-score the features on the path first (§1.7); ignored by consensus,
    /// whose pipeline z-scores each representation.
    pub standardize: bool,
    /// BIC settings.
    pub bic: BicParams,
    /// x-means settings.
    pub xmeans: XMeansParams,
    /// g-means settings.
    pub gmeans: GMeansParams,
    /// pg-means settings.
    pub pgmeans: PgMeansParams,
    /// Consensus settings (the agreement is taken from `method`).
    pub consensus: ConsensusParams,
}

impl KParams {
    /// `method` with candidates up to `k_max` and `seed`, everything else at
    /// its default.
    pub fn new(method: KMethod, k_max: usize, seed: u64) -> Self {
        Self {
            method,
            k_max,
            seed,
            standardize: true,
            bic: BicParams::default(),
            xmeans: XMeansParams::default(),
            gmeans: GMeansParams::default(),
            pgmeans: PgMeansParams::default(),
            consensus: ConsensusParams::default(),
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), KError> {
        if self.k_max == 0 || u32::try_from(self.k_max).is_err() {
            return Err(invalid(
                "k_max",
                self.k_max,
                "must be between 1 and u32::MAX",
            ));
        }
        match self.method {
            KMethod::Bic => self.bic.validate(),
            KMethod::XMeans => self.xmeans.validate(),
            KMethod::GMeans => self.gmeans.validate(),
            KMethod::PgMeans => self.pgmeans.validate(),
            KMethod::ConsensusAri | KMethod::ConsensusAmi => self.consensus.validate(),
        }
    }
}

impl Default for KParams {
    fn default() -> Self {
        Self::new(KMethod::Bic, 10, defaults::SEED)
    }
}

/// Estimates k of the row-major `n × d` features `x` (time-ordered
/// `sequences`) with `method`, candidates up to `k_max`, and `seed`; every
/// other setting at its default ([`KParams::new`]).
///
/// The consensus methods need the spectra of the windows for their
/// representations: call [`estimate_k_with`] with [`KInput::spectra`] for them
/// (here they fail with [`KError::MissingSpectra`]).
pub fn estimate_k(
    x: &[f64],
    d: usize,
    sequences: &[usize],
    k_max: usize,
    method: KMethod,
    seed: u64,
) -> Result<KEstimate, KError> {
    estimate_k_with(
        &KInput {
            x,
            d,
            sequences,
            spectra: None,
        },
        &KParams::new(method, k_max, seed),
    )
}

/// Estimates k with full control over the inputs and parameters.
pub fn estimate_k_with(input: &KInput<'_>, params: &KParams) -> Result<KEstimate, KError> {
    params.validate()?;
    let seed = params.seed;
    let k_max = params.k_max;
    let method = params.method;
    if method.needs_spectra() {
        let spectra = input.spectra.ok_or(KError::MissingSpectra {
            method: method.name(),
        })?;
        let mut p = params.consensus.clone();
        p.agreement = if method == KMethod::ConsensusAri {
            Agreement::Ari
        } else {
            Agreement::Ami
        };
        p.transform.pipeline.seed = seed;
        let c = Consensus::estimate(&spectra, k_max, &p)?;
        return Ok(KEstimate {
            method,
            k: c.k,
            scores: c.scores(p.agreement),
            labels: None,
            capped: false,
        });
    }
    let (x, d) = (input.x, input.d);
    let n = check_matrix(x, d)?;
    let sum: usize = input.sequences.iter().sum();
    check_len("sequence lengths (sum)", sum, n)?;
    let mut z = x.to_vec();
    if params.standardize {
        ZScore::fit(x, d)?.transform(&mut z)?;
    }
    Ok(match method {
        KMethod::Bic => {
            let b = Bic::estimate(
                &z,
                d,
                input.sequences,
                k_max,
                &BicParams { seed, ..params.bic },
            )?;
            KEstimate {
                method,
                k: b.k,
                scores: b.scores,
                labels: None,
                capped: false,
            }
        }
        KMethod::XMeans => {
            let r = XMeans::fit(
                &z,
                d,
                k_max,
                &XMeansParams {
                    seed,
                    ..params.xmeans
                },
            )?;
            KEstimate {
                method,
                k: r.kmeans.k(),
                scores: r.rounds.iter().map(|s| (s.k, s.bic)).collect(),
                labels: Some(r.kmeans.labels),
                capped: r.capped,
            }
        }
        KMethod::GMeans => {
            let r = GMeans::fit(&z, d, k_max, &params.gmeans)?;
            KEstimate {
                method,
                k: r.kmeans.k(),
                scores: r.rounds.iter().map(|s| (s.k, s.max_statistic)).collect(),
                labels: Some(r.kmeans.labels),
                capped: r.capped,
            }
        }
        _ => {
            let r = PgMeans::fit(
                &z,
                d,
                input.sequences,
                k_max,
                &PgMeansParams {
                    seed,
                    ..params.pgmeans
                },
            )?;
            KEstimate {
                method,
                k: r.k,
                scores: r.steps.iter().map(|s| (s.k, s.score())).collect(),
                labels: None,
                capped: r.capped,
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use terrain_math::CheckError;

    use super::*;

    #[test]
    fn names_round_trip() {
        for m in KMethod::ALL {
            assert_eq!(KMethod::from_name(m.name()).unwrap(), m);
        }
        assert!(matches!(
            KMethod::from_name("elbow"),
            Err(KError::Check(CheckError::InvalidParam {
                field: "method",
                ..
            }))
        ));
        assert!(KMethod::ConsensusAmi.needs_spectra() && !KMethod::PgMeans.needs_spectra());
    }

    #[test]
    fn params_rules() {
        assert!(KParams::default().validate().is_ok());
        assert!(matches!(
            KParams::new(KMethod::Bic, 0, 0).validate(),
            Err(KError::Check(CheckError::InvalidParam {
                field: "k_max",
                ..
            }))
        ));
        let mut p = KParams::new(KMethod::PgMeans, 5, 0);
        p.pgmeans.projections = 0;
        assert!(matches!(
            p.validate(),
            Err(KError::Check(CheckError::InvalidParam {
                field: "projections",
                ..
            }))
        ));
        let mut p = KParams::new(KMethod::GMeans, 5, 0);
        p.gmeans.critical_value = -1.0;
        assert!(matches!(
            p.validate(),
            Err(KError::Check(CheckError::InvalidParam {
                field: "critical_value",
                ..
            }))
        ));
        let mut p = KParams::new(KMethod::XMeans, 5, 0);
        p.xmeans.min_split_size = 0;
        assert!(matches!(
            p.validate(),
            Err(KError::Check(CheckError::InvalidParam {
                field: "min_split_size",
                ..
            }))
        ));
        let mut p = KParams::new(KMethod::ConsensusAri, 5, 0);
        p.consensus.k_min = 1;
        assert!(matches!(
            p.validate(),
            Err(KError::Check(CheckError::InvalidParam {
                field: "k_min",
                ..
            }))
        ));
        let mut p = KParams::new(KMethod::Bic, 5, 0);
        p.bic.tol = f64::NAN;
        assert!(matches!(
            p.validate(),
            Err(KError::Check(CheckError::InvalidParam { field: "tol", .. }))
        ));
    }

    #[test]
    fn input_errors() {
        let x = [0.0, 1.0, 2.0, 3.0];
        assert!(matches!(
            estimate_k(&x, 1, &[4], 3, KMethod::ConsensusAri, 0),
            Err(KError::MissingSpectra { .. })
        ));
        assert!(matches!(
            estimate_k(&x, 1, &[3], 3, KMethod::Bic, 0),
            Err(KError::Check(CheckError::Length { .. }))
        ));
        assert!(estimate_k(&[f64::NAN], 1, &[1], 3, KMethod::Bic, 0).is_err());
    }
}
