//! The Bayesian information criterion over GMM-EM fits (ALGORITHMS.md §9.1,
//! dissertation §9.2.1):
//!
//! BIC(k) = 2·ln L(θ̂_k) − p_k·ln n, maximised over k, with
//! p_k = (k − 1) + k·d + k·d(d + 1)/2 free parameters of a full-covariance
//! mixture (E39: §6.4.1 counts k mixing weights, but they carry k − 1 free
//! parameters). This is −`sklearn.mixture.GaussianMixture.bic`.
//!
//! Each candidate is a non-temporal GMM (§9.4.1: "BIC and pg-means: estimate k
//! with a non-temporal GMM") started from the deterministic PCA-MRF init
//! (S = 2, §9 general setup). The candidates are fitted in parallel; a
//! candidate whose fit fails scores −∞ and is counted. Ties go to the smaller
//! k.

use rayon::prelude::*;
use terrain_math::CheckError;

use super::error::{KError, argmax_first, check_matrix, check_range, invalid};
use crate::feature_selection::{PipelineParams, PreparedFeatures};
use crate::{GaussianMixture, GmmEm, GmmEmParams, Init, MrfEmParams, OutlierParams, defaults};

/// Free parameters of a k-component, d-dimensional full-covariance GMM:
/// (k − 1) + k·d + k·d(d + 1)/2 (E39).
pub fn gmm_parameter_count(k: usize, d: usize) -> usize {
    k.saturating_sub(1) + k * d + k * d * (d + 1) / 2
}

/// The thesis's BIC of `model` on the row-major `n × d` matrix `x`:
/// 2·ln L − p·ln n (= −sklearn `bic`).
pub fn gmm_bic(model: &GaussianMixture, x: &[f64], d: usize) -> Result<f64, KError> {
    let n = check_matrix(x, d)?;
    let ll = model.log_likelihood(x, d)?;
    Ok(bic_from_log_likelihood(ll, model.k(), d, n))
}

/// 2·ll − p_k·ln n.
pub fn bic_from_log_likelihood(ll: f64, k: usize, d: usize, n: usize) -> f64 {
    2.0 * ll - gmm_parameter_count(k, d) as f64 * (n as f64).ln()
}

/// Parameters of [`Bic::estimate`]. Defaults: PCA-MRF init after the default
/// outlier removal, the EM defaults (500 iterations, ε = 1e-3, ridge 1e-6),
/// seed 0, k from 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BicParams {
    /// Smallest candidate k, ≥ 1.
    pub k_min: usize,
    /// The initial model of each GMM-EM fit.
    pub init: Init,
    /// Outlier removal before a PDDP init (computed once for all k); `None`
    /// keeps every row.
    pub outliers: Option<OutlierParams>,
    /// GMM-EM iteration cap.
    pub max_iter: usize,
    /// GMM-EM relative tolerance (E23), finite, ≥ 0.
    pub tol: f64,
    /// Covariance ridge, finite, ≥ 0.
    pub ridge: f64,
    /// Seed of the random inits (the PCA variants ignore it).
    pub seed: u64,
}

impl Default for BicParams {
    fn default() -> Self {
        Self {
            k_min: 1,
            init: Init::PcaMrf,
            outliers: Some(OutlierParams::default()),
            max_iter: defaults::EM_MAX_ITER,
            tol: defaults::EM_TOL,
            ridge: defaults::RIDGE,
            seed: defaults::SEED,
        }
    }
}

impl BicParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), KError> {
        if self.k_min == 0 {
            return Err(invalid("k_min", 0, "must be at least 1"));
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return Err(invalid("tol", self.tol, "must be finite and ≥ 0"));
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(invalid("ridge", self.ridge, "must be finite and ≥ 0"));
        }
        if let Some(o) = &self.outliers {
            o.validate()?;
        }
        Ok(())
    }

    /// The pipeline settings of the shared init (no z-score: the caller's
    /// features are used as given).
    fn pipeline(&self) -> PipelineParams {
        PipelineParams {
            standardize: false,
            init: self.init,
            outliers: self.outliers,
            em: MrfEmParams {
                max_iter: self.max_iter,
                tol: self.tol,
                ridge: self.ridge,
                ..MrfEmParams::default()
            },
            seed: self.seed,
            ..PipelineParams::new(1)
        }
    }
}

/// The BIC of every candidate and the chosen k.
#[derive(Debug, Clone, PartialEq)]
pub struct Bic {
    /// argmax_k BIC(k), ties to the smaller k.
    pub k: usize,
    /// (k, BIC(k)) for k_min..=k_max; −∞ where the fit failed.
    pub scores: Vec<(usize, f64)>,
    /// The fitted GMM of the chosen k.
    pub model: GaussianMixture,
    /// Candidates whose fit failed.
    pub failures: usize,
}

impl Bic {
    /// Fits k = k_min..=k_max components to the row-major `n × d` matrix `x`
    /// (time-ordered sequences of `sequence_lengths`, used by the PCA-MRF init).
    pub fn estimate(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        k_max: usize,
        params: &BicParams,
    ) -> Result<Bic, KError> {
        params.validate()?;
        check_range(params.k_min, k_max)?;
        let n = check_matrix(x, d)?;
        let ks: Vec<usize> = (params.k_min..=k_max).collect();
        let prepared = prepare(x, d, sequence_lengths, params)?;
        let fits: Vec<Result<GmmEm, KError>> = ks
            .par_iter()
            .map(|&k| fit_gmm(&prepared, k, params))
            .collect();
        let mut scores = Vec::with_capacity(ks.len());
        let mut models = Vec::with_capacity(ks.len());
        let mut failures = 0;
        let mut first_err = None;
        for (&k, fit) in ks.iter().zip(fits) {
            match fit {
                Ok(g) => {
                    scores.push((
                        k,
                        bic_from_log_likelihood(g.final_log_likelihood(), k, d, n),
                    ));
                    models.push(Some(g.model));
                }
                Err(e) => {
                    failures += 1;
                    first_err.get_or_insert(e);
                    scores.push((k, f64::NEG_INFINITY));
                    models.push(None);
                }
            }
        }
        let chosen = argmax_first(&scores);
        match chosen.and_then(|k| models[k - params.k_min].take().map(|m| (k, m))) {
            Some((k, model)) => Ok(Bic {
                k,
                scores,
                model,
                failures,
            }),
            None => Err(KError::AllCandidatesFailed {
                method: "BIC",
                candidates: ks.len(),
                first: Box::new(first_err.unwrap_or(KError::Check(CheckError::TooFewRows {
                    what: "BIC",
                    got: n,
                    needed: k_max,
                }))),
            }),
        }
    }
}

/// The k-independent part of the init (the outlier step), once.
pub(crate) fn prepare(
    x: &[f64],
    d: usize,
    sequence_lengths: &[usize],
    params: &BicParams,
) -> Result<PreparedFeatures, KError> {
    Ok(PreparedFeatures::new(
        x,
        d,
        sequence_lengths,
        &params.pipeline(),
    )?)
}

/// GMM-EM with k components from the initial model of `params`.
pub(crate) fn fit_gmm(
    prepared: &PreparedFeatures,
    k: usize,
    params: &BicParams,
) -> Result<GmmEm, KError> {
    let p = params.pipeline();
    let init = prepared.initial_model(k, params.init, params.seed, p.em)?;
    let gmm = GmmEmParams {
        max_iter: params.max_iter,
        tol: params.tol,
        ridge: params.ridge,
        ..GmmEmParams::from_model(init.model)
    };
    Ok(GmmEm::fit(&prepared.x, prepared.d, &gmm)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_data::normals;

    #[test]
    fn parameter_count_e39() {
        // d = 6: 27 per component, minus one weight.
        assert_eq!(gmm_parameter_count(1, 6), 6 + 21);
        assert_eq!(gmm_parameter_count(5, 6), 4 + 30 + 105);
        assert_eq!(gmm_parameter_count(3, 1), 2 + 3 + 3);
    }

    #[test]
    fn params_rules() {
        assert!(BicParams::default().validate().is_ok());
        let field = |p: BicParams| match p.validate() {
            Err(KError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            field(BicParams {
                k_min: 0,
                ..BicParams::default()
            }),
            "k_min"
        );
        assert_eq!(
            field(BicParams {
                tol: -1.0,
                ..BicParams::default()
            }),
            "tol"
        );
        assert_eq!(
            field(BicParams {
                ridge: f64::NAN,
                ..BicParams::default()
            }),
            "ridge"
        );
    }

    #[test]
    fn picks_two_separated_blobs() {
        let mut normal = normals(5);
        let x: Vec<f64> = (0..300)
            .flat_map(|i| {
                let c = if (i / 25) % 2 == 0 { 0.0 } else { 8.0 };
                [c + normal(), normal()]
            })
            .collect();
        let b = Bic::estimate(&x, 2, &[300], 4, &BicParams::default()).unwrap();
        assert_eq!(b.k, 2, "{:?}", b.scores);
        assert_eq!(b.scores.len(), 4);
        assert_eq!(b.model.k(), 2);
        let direct = gmm_bic(&b.model, &x, 2).unwrap();
        assert!((direct - b.scores[1].1).abs() < 1e-9 * direct.abs());
        assert!(Bic::estimate(&x, 2, &[300], 0, &BicParams::default()).is_err());
    }
}
