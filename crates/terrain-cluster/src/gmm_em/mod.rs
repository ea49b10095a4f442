//! GMM-EM with full covariances (ALGORITHMS.md §4.2, dissertation §3.3.1).
//!
//! Iteration t computes the E-step under θ_{t−1} (responsibilities and the
//! log-likelihood L_{t−1}, in the log domain), checks the stopping rule, and
//! runs the M-step (π first, then μ, then the centred Σ plus the ridge, A1).
//!
//! **Stopping rule (E23).** Stop when |L_t − L_{t−1}| ≤ ε·|L_{t−1}| (ε = 1e-3)
//! or after `max_iter` (500, A28) M-steps. The printed test
//! 1 − L_{t−1}/L_t < ε would stop at once on negative, increasing likelihoods;
//! it is kept as [`StopRule::PrintedRatio`].
//!
//! The recorded `log_likelihood` holds L(θ_0), …, L(θ_T) for T M-steps: entry t
//! equals `GaussianMixture(...).lower_bounds_[t] · n` of scikit-learn started
//! from the same parameters (which records the bound before its M-step t+1),
//! and the last equals `score(X) · n` after T iterations. Responsibilities and
//! labels always come from a final E-step under the returned model.

mod kmeans_init;
mod random_init;

use rayon::prelude::*;
use terrain_math::CheckError;

pub(crate) use kmeans_init::kmeans_mixture;
pub(crate) use random_init::random_mixture;

use crate::defaults;
use crate::error::{ClusterError, check_len, check_matrix, invalid};
use crate::mixture::{GaussianMixture, gmm_e_step};
use crate::posteriors::Posteriors;
use terrain_math::kmeans::KMeansInit;

/// The EM stopping rule (E23), shared by GMM-EM and MRF-EM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum StopRule {
    /// |L_t − L_{t−1}| ≤ ε·|L_{t−1}| (E23, default).
    #[default]
    Relative,
    /// The printed 1 − L_{t−1}/L_t < ε, kept to reproduce it: with negative,
    /// increasing likelihoods the left side is negative and the run stops after
    /// the first M-step.
    PrintedRatio,
}

impl StopRule {
    /// Whether to stop after `current` followed `previous`.
    pub fn stops(self, previous: f64, current: f64, tol: f64) -> bool {
        match self {
            StopRule::Relative => (current - previous).abs() <= tol * previous.abs(),
            StopRule::PrintedRatio => 1.0 - previous / current < tol,
        }
    }
}

/// Covariance of every component in the random init (A29: the thesis gives
/// none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum RandomCovariance {
    /// The global ML covariance of the data (default).
    #[default]
    Global,
    /// Its diagonal (the per-feature variances).
    GlobalDiagonal,
}

/// How GMM-EM starts (§4.2, §6.4.1).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum GmmInit {
    /// k random distinct rows as means, π = 1/k, every Σ_j the global covariance
    /// plus the ridge (A29). Seeded.
    Random,
    /// A k-means run (with this init, seeded) gives the member means,
    /// covariances (plus the ridge) and fractions.
    KMeans(KMeansInit),
    /// This model, used as it is (no ridge is added to it).
    Given(GaussianMixture),
}

impl Default for GmmInit {
    /// k-means with random centres, the better of the thesis's two Ch. 6 inits.
    fn default() -> Self {
        GmmInit::KMeans(KMeansInit::Random)
    }
}

/// Parameters of [`GmmEm::fit`]. Defaults (from [`crate::defaults`]): k-means
/// init, `max_iter` 500, `tol` 1e-3, `ridge` 1e-6, seed 0, one restart, the
/// E23 stopping rule, global covariances for the random init (A29).
#[derive(Debug, Clone, PartialEq)]
pub struct GmmEmParams {
    /// Number of components, ≥ 1.
    pub k: usize,
    /// Initial model.
    pub init: GmmInit,
    /// Cap on M-steps (A28). 0 only evaluates the initial model.
    pub max_iter: usize,
    /// Relative stopping tolerance ε of E23, ≥ 0 (0: run to `max_iter` unless the
    /// likelihood repeats exactly).
    pub tol: f64,
    /// Covariance ridge added in every M-step (A1), ≥ 0.
    pub ridge: f64,
    /// Seed of the random and k-means inits.
    pub seed: u64,
    /// Independent restarts from random inits (run in parallel, the highest final
    /// log-likelihood kept, ties to the lowest restart), ≥ 1. More than one needs
    /// a random init ([`GmmInit::Random`] or `KMeans(KMeansInit::Random)`).
    pub restarts: usize,
    /// The stopping rule (E23).
    pub stop_rule: StopRule,
    /// Component covariances of [`GmmInit::Random`] (A29).
    pub random_covariance: RandomCovariance,
}

impl GmmEmParams {
    /// k components, every other field at its default.
    pub fn new(k: usize) -> Self {
        Self {
            k,
            init: GmmInit::default(),
            max_iter: defaults::EM_MAX_ITER,
            tol: defaults::EM_TOL,
            ridge: defaults::RIDGE,
            seed: defaults::SEED,
            restarts: defaults::RESTARTS,
            stop_rule: StopRule::Relative,
            random_covariance: RandomCovariance::Global,
        }
    }

    /// Starts from `model` (k is taken from it).
    pub fn from_model(model: GaussianMixture) -> Self {
        Self {
            init: GmmInit::Given(model.clone()),
            ..Self::new(model.k())
        }
    }

    /// The same parameters with another init.
    pub fn with_init(mut self, init: GmmInit) -> Self {
        self.init = init;
        self
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        if self.k == 0 || u32::try_from(self.k).is_err() {
            return Err(invalid("k", self.k, "must be between 1 and u32::MAX"));
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return Err(invalid("tol", self.tol, "must be finite and ≥ 0"));
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(invalid("ridge", self.ridge, "must be finite and ≥ 0"));
        }
        if self.restarts == 0 {
            return Err(invalid("restarts", 0, "must be at least 1"));
        }
        let random = matches!(
            self.init,
            GmmInit::Random | GmmInit::KMeans(KMeansInit::Random)
        );
        if self.restarts > 1 && !random {
            return Err(invalid(
                "restarts",
                self.restarts,
                "restarts > 1 need a random init (random or k-means with random centres)",
            ));
        }
        match &self.init {
            GmmInit::Given(m) if m.k() != self.k => Err(invalid(
                "init",
                format!("a {}-component model", m.k()),
                "the given model must have k components",
            )),
            GmmInit::KMeans(KMeansInit::Given(c))
                if c.is_empty() || !c.len().is_multiple_of(self.k) =>
            {
                Err(invalid(
                    "init",
                    format!("{} centre values", c.len()),
                    "given k-means centres must be k × d",
                ))
            }
            _ => Ok(()),
        }
    }
}

/// A fitted GMM-EM run.
#[derive(Debug, Clone, PartialEq)]
pub struct GmmEm {
    /// The final model θ_T.
    pub model: GaussianMixture,
    /// Responsibilities under the final model, `n × k`.
    pub posteriors: Posteriors,
    /// Hard labels: argmax of the responsibilities, ties to the lowest index.
    pub labels: Vec<u32>,
    /// L(θ_0), …, L(θ_T): the log-likelihood Σ_i ln p(x_i | θ_t) per iteration.
    pub log_likelihood: Vec<f64>,
    /// M-steps performed, T.
    pub iterations: usize,
    /// Whether the E23 rule stopped the run (rather than `max_iter`).
    pub converged: bool,
}

impl GmmEm {
    /// Fits a k-component GMM to the row-major `n × d` matrix `x`.
    ///
    /// Errors: invalid parameters; a bad matrix; n < k
    /// ([`ClusterError::TooFewWindows`]); k-means init errors; a component that
    /// loses all weight ([`ClusterError::EmptyComponent`]) or whose covariance is
    /// not positive definite ([`ClusterError::SingularCovariance`]). With several
    /// restarts, a failing restart is dropped and the error is returned only if
    /// all fail.
    pub fn fit(x: &[f64], d: usize, params: &GmmEmParams) -> Result<GmmEm, ClusterError> {
        Self::fit_observed(x, d, params, &|_, _| {})
    }

    /// [`GmmEm::fit`], calling `observe(t, L(θ_t))` once per recorded
    /// log-likelihood, in order, as the run makes it (for progress displays;
    /// the result is the same). With several restarts each restart calls it
    /// from its own rayon thread.
    pub fn fit_observed(
        x: &[f64],
        d: usize,
        params: &GmmEmParams,
        observe: &(dyn Fn(usize, f64) + Sync),
    ) -> Result<GmmEm, ClusterError> {
        params.validate()?;
        let n = check_matrix(x, d)?;
        if n < params.k {
            return Err(ClusterError::TooFewWindows {
                what: "GMM-EM",
                got: n,
                needed: params.k,
                k: params.k,
            });
        }
        if let GmmInit::Given(m) = &params.init {
            check_len("given model dimension", m.dim(), d)?;
            return run_observed(x, d, m.clone(), params, observe);
        }
        let runs: Vec<Result<GmmEm, ClusterError>> = (0..params.restarts)
            .into_par_iter()
            .map(|r| {
                let init = initial_model(x, d, params, r as u64)?;
                run_observed(x, d, init, params, observe)
            })
            .collect();
        match best_run(runs) {
            (Some(b), _) => Ok(b),
            (None, Some(e)) => Err(e),
            (None, None) => Err(invalid("restarts", 0, "must be at least 1")),
        }
    }

    /// L(θ_T), the log-likelihood of the returned model.
    pub fn final_log_likelihood(&self) -> f64 {
        self.log_likelihood
            .last()
            .copied()
            .unwrap_or(f64::NEG_INFINITY)
    }
}

/// The run of highest final log-likelihood (ties to the earliest) and the
/// first error, both in the order of `runs` (restarts, candidates).
pub(crate) fn best_run<E>(
    runs: impl IntoIterator<Item = Result<GmmEm, E>>,
) -> (Option<GmmEm>, Option<E>) {
    let mut best: Option<GmmEm> = None;
    let mut first_err = None;
    for r in runs {
        match r {
            Ok(g) => {
                if best
                    .as_ref()
                    .is_none_or(|b| g.final_log_likelihood() > b.final_log_likelihood())
                {
                    best = Some(g);
                }
            }
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    (best, first_err)
}

fn initial_model(
    x: &[f64],
    d: usize,
    params: &GmmEmParams,
    stream: u64,
) -> Result<GaussianMixture, ClusterError> {
    match &params.init {
        GmmInit::Random => random_mixture(
            x,
            d,
            params.k,
            params.seed,
            stream,
            params.ridge,
            params.random_covariance,
        ),
        GmmInit::KMeans(init) => kmeans_mixture(
            x,
            d,
            params.k,
            init.clone(),
            params.seed,
            stream,
            params.ridge,
        ),
        GmmInit::Given(m) => Ok(m.clone()),
    }
}

/// The EM loop from `model` (see the module docs for the bookkeeping).
pub(crate) fn run(
    x: &[f64],
    d: usize,
    model: GaussianMixture,
    params: &GmmEmParams,
) -> Result<GmmEm, ClusterError> {
    run_observed(x, d, model, params, &|_, _| {})
}

/// [`run`], calling `observe(t, L_t)` for every recorded log-likelihood.
pub(crate) fn run_observed(
    x: &[f64],
    d: usize,
    mut model: GaussianMixture,
    params: &GmmEmParams,
    observe: &(dyn Fn(usize, f64) + Sync),
) -> Result<GmmEm, ClusterError> {
    let n = x.len() / d;
    let k = model.k();
    let mut resp = vec![0.0; n * k];
    let mut history = Vec::new();
    let mut converged = false;
    for t in 0..=params.max_iter {
        let ll = gmm_e_step(&model.components, &model.weights, x, d, &mut resp);
        if !ll.is_finite() {
            return Err(ClusterError::Check(CheckError::NonFinite {
                what: "log-likelihood (index: iteration)",
                index: t,
                width: 1,
                value: ll,
            }));
        }
        observe(t, ll);
        if let Some(&prev) = history.last() {
            let prev: f64 = prev;
            if params.stop_rule.stops(prev, ll, params.tol) {
                history.push(ll);
                converged = true;
                break;
            }
        }
        history.push(ll);
        if t == params.max_iter {
            break;
        }
        let p = Posteriors::from_normalised(std::mem::take(&mut resp), k);
        model = GaussianMixture::m_step(x, d, &p, params.ridge, t + 1)?;
        resp = p.into_vec();
    }
    let posteriors = Posteriors::from_normalised(resp, k);
    Ok(GmmEm {
        labels: posteriors.labels(),
        model,
        posteriors,
        iterations: history.len() - 1,
        log_likelihood: history,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_dsp::Gaussian;

    /// A single Gaussian fit as a 1-component mixture (used for k = 1 checks).
    fn single_gaussian(x: &[f64], d: usize, ridge: f64) -> Result<GaussianMixture, ClusterError> {
        let n = check_matrix(x, d)?;
        let g = Gaussian::fit_weighted(x, d, &vec![1.0; n], ridge)?;
        GaussianMixture::new(vec![1.0], vec![g])
    }

    /// Two overlapping 2-D clusters of 60 rows each.
    fn data() -> Vec<f64> {
        (0..120)
            .flat_map(|i| {
                let t = i as f64;
                let off = if i % 2 == 0 { 0.0 } else { 2.5 };
                [off + (t * 1.3).sin() * 1.2, (t * 0.77).cos() + 0.3 * off]
            })
            .collect()
    }

    fn field(p: GmmEmParams) -> &'static str {
        match p.validate() {
            Err(ClusterError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn params_rules() {
        assert!(GmmEmParams::new(3).validate().is_ok());
        assert_eq!(field(GmmEmParams::new(0)), "k");
        assert_eq!(
            field(GmmEmParams {
                tol: -1.0,
                ..GmmEmParams::new(2)
            }),
            "tol"
        );
        assert_eq!(
            field(GmmEmParams {
                ridge: f64::NAN,
                ..GmmEmParams::new(2)
            }),
            "ridge"
        );
        assert_eq!(
            field(GmmEmParams {
                restarts: 0,
                ..GmmEmParams::new(2)
            }),
            "restarts"
        );
        assert_eq!(
            field(GmmEmParams {
                restarts: 2,
                ..GmmEmParams::new(2).with_init(GmmInit::KMeans(KMeansInit::Kkz))
            }),
            "restarts"
        );
        let one = single_gaussian(&data(), 2, 1e-6).unwrap();
        assert_eq!(
            field(GmmEmParams::new(2).with_init(GmmInit::Given(one))),
            "init"
        );
        assert_eq!(
            field(GmmEmParams::new(2).with_init(GmmInit::KMeans(KMeansInit::Given(vec![0.0; 3])))),
            "init"
        );
    }

    #[test]
    fn likelihood_increases_and_the_rule_stops() {
        let x = data();
        for init in [
            GmmInit::Random,
            GmmInit::KMeans(KMeansInit::Kkz),
            GmmInit::default(),
        ] {
            let g = GmmEm::fit(&x, 2, &GmmEmParams::new(2).with_init(init)).unwrap();
            assert!(g.converged);
            assert_eq!(g.log_likelihood.len(), g.iterations + 1);
            for w in g.log_likelihood.windows(2) {
                assert!(w[1] >= w[0] - 1e-9 * w[0].abs(), "{:?}", g.log_likelihood);
            }
            let l = &g.log_likelihood;
            let (a, b) = (l[l.len() - 2], l[l.len() - 1]);
            assert!((b - a).abs() <= 1e-3 * a.abs());
            let direct = g.model.log_likelihood(&x, 2).unwrap();
            assert_eq!(direct, g.final_log_likelihood());
        }
    }

    #[test]
    fn the_observer_sees_every_recorded_likelihood_in_order() {
        let x = data();
        let params = GmmEmParams::new(2).with_init(GmmInit::KMeans(KMeansInit::Kkz));
        let seen = std::sync::Mutex::new(Vec::new());
        let g =
            GmmEm::fit_observed(&x, 2, &params, &|t, l| seen.lock().unwrap().push((t, l))).unwrap();
        let expected: Vec<(usize, f64)> = g.log_likelihood.iter().copied().enumerate().collect();
        assert_eq!(seen.into_inner().unwrap(), expected);
        assert_eq!(g, GmmEm::fit(&x, 2, &params).unwrap());
    }

    #[test]
    fn the_printed_stopping_rule_stops_at_once() {
        let x = data();
        let p = GmmEmParams {
            stop_rule: StopRule::PrintedRatio,
            ..GmmEmParams::new(2).with_init(GmmInit::Random)
        };
        let g = GmmEm::fit(&x, 2, &p).unwrap();
        assert!(g.converged);
        assert_eq!(g.iterations, 1, "{:?}", g.log_likelihood);
        assert!(StopRule::Relative.stops(-100.0, -100.05, 1e-3));
        assert!(!StopRule::Relative.stops(-100.0, -99.0, 1e-3));
        assert!(StopRule::PrintedRatio.stops(-100.0, -99.0, 1e-3));
    }

    #[test]
    fn k_one_is_a_single_gaussian_fit() {
        let x = data();
        let g = GmmEm::fit(&x, 2, &GmmEmParams::new(1).with_init(GmmInit::Random)).unwrap();
        let one = single_gaussian(&x, 2, 1e-6).unwrap();
        assert_eq!(g.model.weights, vec![1.0]);
        for (a, b) in g.model.components[0]
            .mean
            .iter()
            .zip(&one.components[0].mean)
        {
            assert!((a - b).abs() < 1e-13);
        }
        for (a, b) in g.model.components[0]
            .chol
            .iter()
            .zip(&one.components[0].chol)
        {
            assert!((a - b).abs() < 1e-13);
        }
        assert!(g.converged && g.iterations <= 2);
        assert!(g.labels.iter().all(|&l| l == 0));
    }

    #[test]
    fn zero_iterations_evaluate_the_init_and_restarts_are_reproducible() {
        let x = data();
        let p = GmmEmParams {
            max_iter: 0,
            ..GmmEmParams::new(2)
        };
        let g = GmmEm::fit(&x, 2, &p).unwrap();
        assert_eq!(g.iterations, 0);
        assert_eq!(g.log_likelihood.len(), 1);
        let p = GmmEmParams {
            restarts: 4,
            ..GmmEmParams::new(3).with_init(GmmInit::Random)
        };
        let a = GmmEm::fit(&x, 2, &p).unwrap();
        let b = GmmEm::fit(&x, 2, &p).unwrap();
        assert_eq!(a, b);
        for r in 0..4 {
            let init = random_mixture(&x, 2, 3, 0, r, 1e-6, RandomCovariance::Global).unwrap();
            let one = run(&x, 2, init, &p).unwrap();
            assert!(a.final_log_likelihood() >= one.final_log_likelihood());
        }
    }

    #[test]
    fn data_errors() {
        let x = data();
        assert!(matches!(
            GmmEm::fit(&x[..4], 2, &GmmEmParams::new(3)),
            Err(ClusterError::TooFewWindows {
                got: 2,
                needed: 3,
                ..
            })
        ));
        let mut bad = x.clone();
        bad[7] = f64::NAN;
        assert!(matches!(
            GmmEm::fit(&bad, 2, &GmmEmParams::new(2)),
            Err(ClusterError::Check(CheckError::NonFinite {
                index: 7,
                width: 2,
                ..
            }))
        ));
        let one = single_gaussian(&x, 2, 1e-6).unwrap();
        assert!(matches!(
            GmmEm::fit(&[1.0, 2.0, 3.0], 1, &GmmEmParams::from_model(one)),
            Err(ClusterError::Check(CheckError::Length { .. }))
        ));
    }
}
