//! Hyper-parameters of the SVM ([`SvmParams`]) and its named choices
//! ([`Gamma`], [`PlattFolds`], [`Coupling`]), with their defaults in one place.

use serde::{Deserialize, Serialize};

use crate::error::{ClassifierError, invalid};

/// The RBF width γ of `K(a, b) = exp(−γ‖a − b‖²)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gamma {
    /// γ = 1/d. On z-scored features (unit column variance) this is scikit-learn's
    /// `gamma="scale"` (1/(d·Var X)) up to the ddof of the variance.
    InverseDim,
    /// A fixed γ > 0 (the grids of ALGORITHMS.md §2.1 use γ ∈ 10^linspace(−4, 1, 32);
    /// A13: §4.5.1's σ maps to γ = 1/(2σ²)).
    Value(f64),
}

impl Gamma {
    /// γ for features of dimension `dim`.
    pub fn resolve(self, dim: usize) -> f64 {
        match self {
            Gamma::InverseDim => 1.0 / dim.max(1) as f64,
            Gamma::Value(g) => g,
        }
    }
}

/// How the internal cross-validation that produces the decision values for the
/// Platt sigmoids (ALGORITHMS.md §2.1) splits a pair's rows into folds.
///
/// The default is LIBSVM's shuffle, not the whole runs that A5 asks of every
/// split, because held-out-run evaluation chose it: on BorealTC
/// (`terrain-lab classifiers`, 5 folds of whole runs) the SVM on log DAS of
/// six axes scores 0.826 with shuffled Platt folds against 0.796 with run
/// folds, and on log LB six 0.782 against 0.787; scikit-learn's SVC (which
/// shuffles) scores 0.829 and 0.788. Run folds make the sigmoids depend on
/// which one or two runs of a class land in each internal fold: in a
/// scikit-learn replica on the same matrices (docs/results/classifiers-notes.md)
/// four seeds of the run-fold assignment gave 0.778–0.816 on log DAS six, the
/// shuffle 0.824. The shuffle's leak across overlapping windows makes the
/// decision values optimistic, i.e. the sigmoids too steep; it produces no
/// reported estimate, and the over-confidence it leaves is what the model's
/// temperature calibration, fitted on run-grouped out-of-fold posteriors,
/// corrects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlattFolds {
    /// Whole groups (runs, [`TrainingSet::groups`](crate::TrainingSet::groups)) per
    /// fold, so that no fold is fitted on windows overlapping its held-out ones
    /// (ALGORITHMS.md A5). The groups of the pair are shuffled with the seed and
    /// each one goes to the fold with the fewest rows so far. When the pair has
    /// fewer groups than folds, or some fold would leave a class out of its
    /// training part, each class's rows are cut into contiguous time blocks
    /// instead (block f of every class forms fold f).
    ByGroup,
    /// LIBSVM's `svm_binary_svc_probability`: a seeded shuffle of the pair's
    /// rows, cut into equal consecutive parts. Leaks across overlapping windows;
    /// use it only to compare against LIBSVM / scikit-learn.
    Shuffled,
}

/// How the pairwise probabilities r_ij are coupled into class posteriors
/// (Wu, Lin and Weng 2004, method 2; ALGORITHMS.md §2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coupling {
    /// The exact solution of the (k+1)×(k+1) KKT system `[Q e; eᵀ 0]·[p; −λ] = [0; 1]`.
    Exact,
    /// LIBSVM's fixed-point iteration (`multiclass_probability`: start p = 1/k,
    /// stop when max_t |(Qp)_t − pᵀQp| < 0.005/k or after max(100, k) sweeps).
    /// Agrees with [`Coupling::Exact`] to about 1e-3.
    LibsvmIteration,
}

/// Hyper-parameters of [`Svm`](super::Svm): an RBF C-SVC per class pair, trained by
/// SMO, with Platt sigmoids and pairwise coupling. See [`SvmParams::default`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SvmParams {
    /// Box constraint C > 0 of every pairwise machine (default 10; grid
    /// 10^linspace(−2, 2, 16) in ALGORITHMS.md §2.1).
    pub c: f64,
    /// RBF width (default [`Gamma::InverseDim`], γ = 1/d).
    pub gamma: Gamma,
    /// SMO stopping tolerance on the maximal KKT violation m(α) − M(α)
    /// (LIBSVM `-e`, scikit-learn `tol`; default 1e-3).
    pub tol: f64,
    /// LIBSVM's shrinking heuristic (default on). It changes the path, not the
    /// optimum.
    pub shrinking: bool,
    /// Kernel-row cache per class pair, MiB (default 200, scikit-learn's
    /// `cache_size`). Rows are computed on demand in f64 and shared by the
    /// internal-CV machines and the final machine of the pair; a pair of n rows
    /// never holds more than n rows, i.e. 8n² bytes (32 MiB for n = 2000), and the
    /// cache always holds at least two rows.
    pub cache_mb: f64,
    /// SMO iteration limit per binary problem (default 10⁷, LIBSVM's limit for
    /// up to 10⁵ rows). Reaching it is not an error: the machine is kept, as
    /// LIBSVM does, and the fit report says so.
    pub max_iter: usize,
    /// Fold assignment of the internal CV for the Platt sigmoids (default
    /// [`PlattFolds::Shuffled`]; see there why).
    pub platt_folds: PlattFolds,
    /// Number of internal-CV folds, ≥ 2 (default 5, as LIBSVM).
    pub cv_folds: usize,
    /// Pairwise coupling (default [`Coupling::Exact`]).
    pub coupling: Coupling,
}

impl Default for SvmParams {
    fn default() -> Self {
        SvmParams {
            c: 10.0,
            gamma: Gamma::InverseDim,
            tol: 1e-3,
            shrinking: true,
            cache_mb: 200.0,
            max_iter: 10_000_000,
            platt_folds: PlattFolds::Shuffled,
            cv_folds: 5,
            coupling: Coupling::Exact,
        }
    }
}

impl SvmParams {
    /// The defaults with the given C and a fixed γ (one point of a grid search).
    pub fn with_c_gamma(c: f64, gamma: f64) -> Self {
        SvmParams {
            c,
            gamma: Gamma::Value(gamma),
            ..SvmParams::default()
        }
    }

    /// Checks every field; the error names the first invalid one.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        if !(self.c.is_finite() && self.c > 0.0) {
            return Err(invalid("c", self.c, "must be finite and > 0"));
        }
        if let Gamma::Value(g) = self.gamma
            && !(g.is_finite() && g > 0.0)
        {
            return Err(invalid("gamma", g, "must be finite and > 0"));
        }
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(invalid("tol", self.tol, "must be finite and > 0"));
        }
        if !(self.cache_mb.is_finite() && self.cache_mb > 0.0) {
            return Err(invalid("cache_mb", self.cache_mb, "must be finite and > 0"));
        }
        if self.max_iter == 0 {
            return Err(invalid("max_iter", self.max_iter, "must be at least 1"));
        }
        if self.cv_folds < 2 {
            return Err(invalid("cv_folds", self.cv_folds, "must be at least 2"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_math::CheckError;

    fn field_of(p: &SvmParams) -> &'static str {
        match p.validate() {
            Err(ClassifierError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("expected InvalidParam, got {other:?}"),
        }
    }

    #[test]
    fn defaults_are_valid_and_documented_values() {
        let p = SvmParams::default();
        p.validate().unwrap();
        assert_eq!(p.c, 10.0);
        assert_eq!(p.gamma.resolve(36), 1.0 / 36.0);
        assert_eq!(p.tol, 1e-3);
        assert_eq!(p.cv_folds, 5);
        assert_eq!(p.platt_folds, PlattFolds::Shuffled);
        assert_eq!(p.coupling, Coupling::Exact);
        SvmParams::with_c_gamma(0.5, 2.0).validate().unwrap();
    }

    #[test]
    fn c_must_be_positive_and_finite() {
        for c in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let p = SvmParams {
                c,
                ..SvmParams::default()
            };
            assert_eq!(field_of(&p), "c");
        }
    }

    #[test]
    fn gamma_must_be_positive_and_finite() {
        for g in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            assert_eq!(field_of(&SvmParams::with_c_gamma(1.0, g)), "gamma");
        }
    }

    #[test]
    fn tol_must_be_positive_and_finite() {
        for tol in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            let p = SvmParams {
                tol,
                ..SvmParams::default()
            };
            assert_eq!(field_of(&p), "tol");
        }
    }

    #[test]
    fn cache_must_be_positive_and_finite() {
        for cache_mb in [0.0, -5.0, f64::NAN, f64::INFINITY] {
            let p = SvmParams {
                cache_mb,
                ..SvmParams::default()
            };
            assert_eq!(field_of(&p), "cache_mb");
        }
    }

    #[test]
    fn max_iter_must_be_positive() {
        let p = SvmParams {
            max_iter: 0,
            ..SvmParams::default()
        };
        assert_eq!(field_of(&p), "max_iter");
    }

    #[test]
    fn cv_folds_must_be_at_least_two() {
        for cv_folds in [0, 1] {
            let p = SvmParams {
                cv_folds,
                ..SvmParams::default()
            };
            assert_eq!(field_of(&p), "cv_folds");
        }
    }

    #[test]
    fn params_round_trip_through_json_and_reject_unknown_fields() {
        let p = SvmParams {
            gamma: Gamma::Value(0.25),
            platt_folds: PlattFolds::ByGroup,
            coupling: Coupling::LibsvmIteration,
            ..SvmParams::default()
        };
        let text = serde_json::to_string(&p).unwrap();
        let back: SvmParams = serde_json::from_str(&text).unwrap();
        assert_eq!(back, p);
        let partial: SvmParams = serde_json::from_str(r#"{"c": 3.0}"#).unwrap();
        assert_eq!(partial.c, 3.0);
        assert_eq!(partial.gamma, Gamma::InverseDim);
        assert!(serde_json::from_str::<SvmParams>(r#"{"cost": 3.0}"#).is_err());
    }
}
