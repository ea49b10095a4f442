//! pg-means (Feng & Hamerly 2006; ALGORITHMS.md §9.4, dissertation §9.2.4):
//!
//! ```text
//! k = 1; fit GMM_1
//! loop:
//!     α_test = α / n_p   (n_p = 18 projections, α = 1e-3; Bonferroni, A50)
//!     D_cv = the Dallal–Wilkinson Lilliefors critical value at (α_test, n)
//!     for each of n_p projections p ~ N(0, I/d) (seeded):  y = X p
//!         F(y) = Σ_j π_j Φ((y − pᵀμ_j) / √(pᵀΣ_j p))         (E43: √ of the variance)
//!         D = max_i max(i/n − F(y_(i)), F(y_(i)) − (i−1)/n)    (one-sample KS)
//!         D > D_cv: reject
//!     no projection rejects: return k
//!     k += 1; fit GMM_k
//! ```
//!
//! n_p = 18 ≈ −2.62·ln(1e-3) with the natural log. The thesis's parameters are
//! 18 projections and α = 0.001 (Lilliefors).
//!
//! **Critical values** (E44, E45). The thesis's eq. 9.1 prints the constant
//! −1.22 and uses α(D) as if it were the critical value; the Dallal–Wilkinson
//! approximation (statsmodels `_lilliefors.pval_lf`) is
//! p(D, n) = exp(−7.01256 D²(n + 2.78019) + 2.99587 D √(n + 2.78019) −
//! 0.122119 + 0.974598/√n + 1.67997/n), with D ← D·(n/100)^0.49 and n ← 100
//! for n > 100,
//! and [`lilliefors_critical_value`] inverts it for D (the quadratic in
//! D√(n + 2.78019)), dividing by (n/100)^0.49 for n > 100.
//!
//! **GMM_{k+1}** ([`PgMeansInit`], A51). By default EM starts from GMM_k plus
//! one new component (weight 1/(k+1), the others scaled by k/(k+1)) centred on
//! a candidate row with the covariance of the component most responsible for
//! it; the candidates are the row of lowest likelihood under GMM_k and
//! `tries − 1` random rows (seeded); the best final log-likelihood is kept.
//! [`PgMeansInit::PcaMrf`] fits every GMM_k from the deterministic PCA-MRF
//! init instead, as [`Bic`](super::Bic) does.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use terrain_dsp::{Gaussian, log_space};
use terrain_math::CheckError;

use super::bic::{BicParams, fit_gmm, prepare};
use super::error::{KError, check_matrix, invalid};
use super::gmeans::normal_cdf;
use crate::gmm_em::best_run;
use crate::{GaussianMixture, GmmEm, GmmEmParams, GmmInit, Init, KMeansInit, defaults};

/// The thesis's number of random projections (−2.62·ln 1e-3 ≈ 18.1).
pub const DEFAULT_PROJECTIONS: usize = 18;

/// The thesis's significance level of the whole test (before Bonferroni).
pub const DEFAULT_ALPHA: f64 = 1e-3;

const DW_A: f64 = 7.01256;
const DW_B: f64 = 2.99587;
const DW_N: f64 = 2.78019;
/// E44: the printed −1.22 is wrong.
const DW_C: f64 = -0.122119;
const DW_SQRT: f64 = 0.974598;
const DW_INV: f64 = 1.67997;

/// The Dallal–Wilkinson p-value of a Lilliefors KS statistic `d` at sample
/// size n (statsmodels `pval_lf`; meaningful for p < 0.1).
pub fn lilliefors_p_value(d: f64, n: usize) -> f64 {
    let (mut d, mut nf) = (d, n as f64);
    if n > 100 {
        d *= (nf / 100.0).powf(0.49);
        nf = 100.0;
    }
    (-DW_A * d * d * (nf + DW_N)
        + DW_B * d * (nf + DW_N).sqrt()
        + DW_C
        + DW_SQRT / nf.sqrt()
        + DW_INV / nf)
        .exp()
}

/// The critical value D_cv with `lilliefors_p_value(D_cv, n) = alpha`
/// (§9.4, E44/E45). Errors if n = 0 or alpha ∉ (0, 1). The approximation is
/// only meaningful for alpha < 0.1.
pub fn lilliefors_critical_value(alpha: f64, n: usize) -> Result<f64, KError> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(invalid("alpha", alpha, "must be in (0, 1)"));
    }
    if n == 0 {
        return Err(KError::Check(CheckError::TooFewRows {
            what: "Lilliefors critical value",
            got: 0,
            needed: 1,
        }));
    }
    let nt = n.min(100) as f64;
    let m = nt + DW_N;
    let c = DW_C + DW_SQRT / nt.sqrt() + DW_INV / nt - alpha.ln();
    // c > −0.1 for every n ≥ 1 and alpha < 1, so the discriminant is positive.
    let disc = (DW_B * DW_B + 4.0 * DW_A * c).max(0.0);
    let u = (DW_B + disc.sqrt()) / (2.0 * DW_A);
    let d = u / m.sqrt();
    Ok(if n > 100 {
        d / (n as f64 / 100.0).powf(0.49)
    } else {
        d
    })
}

/// The one-sample KS statistic of `y` against the 1-D mixture CDF
/// F(t) = Σ_j w_j Φ((t − m_j)/s_j), as `scipy.stats.kstest(y, F).statistic`.
/// `y` is sorted in place.
///
/// Errors: empty or non-finite `y`, mismatched lengths, a weight < 0 or an
/// sd ≤ 0.
pub fn ks_statistic_mixture(
    y: &mut [f64],
    weights: &[f64],
    means: &[f64],
    sds: &[f64],
) -> Result<f64, KError> {
    if y.is_empty() {
        return Err(KError::Check(CheckError::TooFewRows {
            what: "KS statistic",
            got: 0,
            needed: 1,
        }));
    }
    check_matrix(y, 1)?;
    if means.len() != weights.len() || sds.len() != weights.len() || weights.is_empty() {
        return Err(KError::Check(CheckError::Length {
            what: "projected mixture (means, sds)",
            got: means.len().min(sds.len()),
            expected: weights.len(),
        }));
    }
    if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0))
        || sds.iter().any(|s| !(s.is_finite() && *s > 0.0))
    {
        return Err(invalid(
            "mixture",
            "weight < 0 or sd ≤ 0",
            "weights ≥ 0, sds > 0, finite",
        ));
    }
    y.sort_by(f64::total_cmp);
    let n = y.len() as f64;
    let mut d = 0.0f64;
    for (i, &v) in y.iter().enumerate() {
        let f: f64 = weights
            .iter()
            .zip(means)
            .zip(sds)
            .map(|((w, m), s)| w * normal_cdf((v - m) / s))
            .sum();
        d = d.max((i as f64 + 1.0) / n - f).max(f - i as f64 / n);
    }
    Ok(d)
}

/// How GMM_k is fitted (A51).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum PgMeansInit {
    /// GMM_{k−1} plus one new component, the best of `tries` candidates.
    #[default]
    Incremental,
    /// A fresh fit from the PCA-MRF init for every k.
    PcaMrf,
}

/// Parameters of [`PgMeans::fit`]. Defaults: α = 1e-3, 18 projections,
/// Bonferroni on, incremental GMMs with 10 tries, the EM defaults, seed 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PgMeansParams {
    /// Significance level of one model test, in (0, 0.1].
    pub alpha: f64,
    /// Random projections per test, ≥ 1.
    pub projections: usize,
    /// Test each projection at α / projections (A50).
    pub bonferroni: bool,
    /// How GMM_k is fitted.
    pub init: PgMeansInit,
    /// Candidate new components per incremental step, ≥ 1.
    pub tries: usize,
    /// GMM-EM iteration cap.
    pub max_iter: usize,
    /// GMM-EM relative tolerance, finite, ≥ 0.
    pub tol: f64,
    /// Covariance ridge, finite, ≥ 0.
    pub ridge: f64,
    /// Seed of the projections and the candidate rows.
    pub seed: u64,
}

impl Default for PgMeansParams {
    fn default() -> Self {
        Self {
            alpha: DEFAULT_ALPHA,
            projections: DEFAULT_PROJECTIONS,
            bonferroni: true,
            init: PgMeansInit::Incremental,
            tries: 10,
            max_iter: defaults::EM_MAX_ITER,
            tol: defaults::EM_TOL,
            ridge: defaults::RIDGE,
            seed: defaults::SEED,
        }
    }
}

impl PgMeansParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), KError> {
        if !(self.alpha > 0.0 && self.alpha <= 0.1) {
            return Err(invalid(
                "alpha",
                self.alpha,
                "must be in (0, 0.1] (Dallal–Wilkinson range)",
            ));
        }
        if self.projections == 0 {
            return Err(invalid("projections", 0, "must be at least 1"));
        }
        if self.tries == 0 {
            return Err(invalid("tries", 0, "must be at least 1"));
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return Err(invalid("tol", self.tol, "must be finite and ≥ 0"));
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(invalid("ridge", self.ridge, "must be finite and ≥ 0"));
        }
        Ok(())
    }

    /// The per-projection level: α/projections with Bonferroni, else α.
    pub fn test_level(&self) -> f64 {
        if self.bonferroni {
            self.alpha / self.projections as f64
        } else {
            self.alpha
        }
    }

    fn bic_params(&self) -> BicParams {
        BicParams {
            k_min: 1,
            init: Init::PcaMrf,
            max_iter: self.max_iter,
            tol: self.tol,
            ridge: self.ridge,
            seed: self.seed,
            ..BicParams::default()
        }
    }
}

/// The test of one GMM_k.
#[derive(Debug, Clone, PartialEq)]
pub struct PgMeansStep {
    /// Components of the model tested.
    pub k: usize,
    /// Its log-likelihood.
    pub log_likelihood: f64,
    /// The KS statistic D of every projection.
    pub statistics: Vec<f64>,
    /// The critical value D_cv.
    pub critical_value: f64,
    /// Whether no projection rejected the model.
    pub accepted: bool,
}

impl PgMeansStep {
    /// max D / D_cv: ≤ 1 accepts.
    pub fn score(&self) -> f64 {
        self.statistics.iter().copied().fold(0.0, f64::max) / self.critical_value
    }
}

/// A pg-means run.
#[derive(Debug, Clone, PartialEq)]
pub struct PgMeans {
    /// The first accepted k (or k_max).
    pub k: usize,
    /// GMM_k.
    pub model: GaussianMixture,
    /// The test of every k tried, in order.
    pub steps: Vec<PgMeansStep>,
    /// Whether k_max was reached without an accepted model.
    pub capped: bool,
}

impl PgMeans {
    /// Runs pg-means on the row-major `n × d` matrix `x` (time-ordered
    /// sequences of `sequence_lengths`, used by the PCA-MRF init) for
    /// k = 1..=k_max.
    pub fn fit(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        k_max: usize,
        params: &PgMeansParams,
    ) -> Result<PgMeans, KError> {
        params.validate()?;
        let n = check_matrix(x, d)?;
        if k_max == 0 {
            return Err(invalid("k_max", 0, "must be at least 1"));
        }
        if n < 2 {
            return Err(KError::Check(CheckError::TooFewRows {
                what: "pg-means",
                got: n,
                needed: 2,
            }));
        }
        let critical_value = lilliefors_critical_value(params.test_level(), n)?;
        let prepared = match params.init {
            PgMeansInit::PcaMrf => Some(prepare(x, d, sequence_lengths, &params.bic_params())?),
            PgMeansInit::Incremental => None,
        };
        let mut model = match &prepared {
            Some(p) => fit_gmm(p, 1, &params.bic_params())?,
            None => GmmEm::fit(
                x,
                d,
                &GmmEmParams {
                    max_iter: params.max_iter,
                    tol: params.tol,
                    ridge: params.ridge,
                    ..GmmEmParams::new(1).with_init(GmmInit::KMeans(KMeansInit::Kkz))
                },
            )?,
        };
        let mut steps = Vec::new();
        loop {
            let k = model.model.k();
            let statistics = projection_statistics(x, d, &model.model, params, k as u64)?;
            let accepted = statistics.iter().all(|&s| s <= critical_value);
            steps.push(PgMeansStep {
                k,
                log_likelihood: model.final_log_likelihood(),
                statistics,
                critical_value,
                accepted,
            });
            if accepted || k >= k_max || k >= n {
                return Ok(PgMeans {
                    k,
                    model: model.model,
                    steps,
                    capped: !accepted,
                });
            }
            model = match &prepared {
                Some(p) => fit_gmm(p, k + 1, &params.bic_params())?,
                None => grow(x, d, &model, params)?,
            };
        }
    }
}

/// KS statistics of `params.projections` random projections (stream `stream`).
fn projection_statistics(
    x: &[f64],
    d: usize,
    model: &GaussianMixture,
    params: &PgMeansParams,
    stream: u64,
) -> Result<Vec<f64>, KError> {
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    rng.set_stream(stream);
    let scale = (1.0 / d as f64).sqrt();
    let projections: Vec<Vec<f64>> = (0..params.projections)
        .map(|_| (0..d).map(|_| scale * standard_normal(&mut rng)).collect())
        .collect();
    projections
        .par_iter()
        .map(|p| {
            let mut y: Vec<f64> = x.chunks_exact(d).map(|r| dot(r, p)).collect();
            let means: Vec<f64> = model.components.iter().map(|g| dot(&g.mean, p)).collect();
            let sds: Vec<f64> = model
                .components
                .iter()
                .map(|g| projected_sd(g, p))
                .collect();
            ks_statistic_mixture(&mut y, &model.weights, &means, &sds)
        })
        .collect()
}

/// √(pᵀΣp) = ‖Lᵀp‖ with Σ = LLᵀ (E43).
fn projected_sd(g: &Gaussian, p: &[f64]) -> f64 {
    let d = g.dim();
    (0..d)
        .map(|a| {
            let v: f64 = (a..d).map(|b| g.chol[b * d + a] * p[b]).sum();
            v * v
        })
        .sum::<f64>()
        .sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p * q).sum()
}

/// Box–Muller from two uniforms, u1 ∈ (0, 1].
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// GMM_{k+1} from GMM_k plus one new component (A51).
fn grow(x: &[f64], d: usize, current: &GmmEm, params: &PgMeansParams) -> Result<GmmEm, KError> {
    let n = x.len() / d;
    let model = &current.model;
    let k = model.k();
    // Per-row log-likelihood under GMM_k: the row of lowest likelihood first.
    let mut scratch = vec![0.0; d];
    let mut terms = vec![0.0; k];
    let mut worst = 0;
    let mut worst_ll = f64::INFINITY;
    for (i, row) in x.chunks_exact(d).enumerate() {
        for ((t, g), w) in terms.iter_mut().zip(&model.components).zip(&model.weights) {
            *t = g.log_pdf(row, &mut scratch) + w.max(log_space::PROB_FLOOR).ln();
        }
        let ll = log_space::log_sum_exp(&terms);
        if ll < worst_ll {
            worst_ll = ll;
            worst = i;
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    rng.set_stream(u64::MAX - k as u64);
    let mut candidates = vec![worst];
    let extra = rand::seq::index::sample(&mut rng, n, (params.tries - 1).min(n));
    candidates.extend(extra.iter().filter(|&i| i != worst).take(params.tries - 1));
    let owners = current.posteriors.labels();
    let fits: Vec<Result<GmmEm, KError>> = candidates
        .par_iter()
        .map(|&c| {
            let row = &x[c * d..(c + 1) * d];
            let owner = owners[c] as usize;
            let cov = model.components[owner].covariance();
            let mut comps = model.components.clone();
            comps.push(Gaussian::new(row.to_vec(), &cov, 0.0)?);
            let mut weights: Vec<f64> = model
                .weights
                .iter()
                .map(|w| w * k as f64 / (k + 1) as f64)
                .collect();
            weights.push(1.0 / (k + 1) as f64);
            let init = GaussianMixture::new(weights, comps)?;
            let p = GmmEmParams {
                max_iter: params.max_iter,
                tol: params.tol,
                ridge: params.ridge,
                ..GmmEmParams::from_model(init)
            };
            Ok(GmmEm::fit(x, d, &p)?)
        })
        .collect();
    let (best, first_err) = best_run(fits);
    best.ok_or_else(|| KError::AllCandidatesFailed {
        method: "pg-means (new component)",
        candidates: candidates.len(),
        first: Box::new(first_err.unwrap_or(KError::Check(CheckError::TooFewRows {
            what: "pg-means",
            got: n,
            needed: k + 1,
        }))),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The test vectors of ALGORITHMS.md §9.4 are in `tests/k_estimation.rs`
    /// (with the inversion p(D_cv) = α); here the misprint and the range.
    #[test]
    fn critical_value_misprint_and_range() {
        // The printed −1.22 gives 0.113232 at n = 100, α = 0.001 (too small).
        assert!(lilliefors_critical_value(0.001, 100).unwrap() > 0.12);
        assert!(lilliefors_critical_value(0.0, 100).is_err());
        assert!(lilliefors_critical_value(0.01, 0).is_err());
        assert!(lilliefors_critical_value(1.0, 100).is_err());
    }

    #[test]
    fn params_rules() {
        assert!(PgMeansParams::default().validate().is_ok());
        let field = |p: PgMeansParams| match p.validate() {
            Err(KError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        let base = PgMeansParams::default();
        assert_eq!(field(PgMeansParams { alpha: 0.5, ..base }), "alpha");
        assert_eq!(
            field(PgMeansParams {
                projections: 0,
                ..base
            }),
            "projections"
        );
        assert_eq!(field(PgMeansParams { tries: 0, ..base }), "tries");
        assert_eq!(
            field(PgMeansParams {
                tol: f64::NAN,
                ..base
            }),
            "tol"
        );
        assert_eq!(
            field(PgMeansParams {
                ridge: -1.0,
                ..base
            }),
            "ridge"
        );
        assert!((base.test_level() - 1e-3 / 18.0).abs() < 1e-18);
    }

    #[test]
    fn ks_by_hand() {
        // y = 0 against N(0, 1): F = 0.5, D = max(1 − 0.5, 0.5 − 0) = 0.5.
        assert_eq!(
            ks_statistic_mixture(&mut [0.0], &[1.0], &[0.0], &[1.0]).unwrap(),
            0.5
        );
        let mut y = [1.0, -1.0];
        let d = ks_statistic_mixture(&mut y, &[0.5, 0.5], &[0.0, 0.0], &[1.0, 1.0]).unwrap();
        let f = normal_cdf(-1.0);
        assert!((d - (0.5 - f).max(f)).abs() < 1e-15);
        assert!(ks_statistic_mixture(&mut [], &[1.0], &[0.0], &[1.0]).is_err());
        assert!(ks_statistic_mixture(&mut [0.0], &[1.0], &[0.0], &[0.0]).is_err());
        assert!(ks_statistic_mixture(&mut [0.0], &[1.0], &[0.0, 1.0], &[1.0]).is_err());
    }

    #[test]
    fn projected_sd_is_the_root_of_the_quadratic_form() {
        let cov = [4.0, 1.0, 1.0, 2.0];
        let g = Gaussian::new(vec![0.0, 0.0], &cov, 0.0).unwrap();
        let p = [0.3, -0.7];
        let q = 0.3 * (4.0 * 0.3 + 1.0 * -0.7) + -0.7 * (1.0 * 0.3 + 2.0 * -0.7);
        assert!((projected_sd(&g, &p) - f64::sqrt(q)).abs() < 1e-15);
    }
}
