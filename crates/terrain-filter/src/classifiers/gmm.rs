//! GMM classifier (ALGORITHMS.md §2.5, dissertation §5.2.4): one full-covariance
//! Gaussian per class with the ML (1/n_j) covariance plus the ridge `reg·I`
//! (A1), class priors equal to the training class frequencies (A17), and the
//! posterior by Bayes' rule in the log domain:
//!
//! `p(c = j | x) ∝ exp(ln π_j + ln N(x; μ_j, Σ_j))`, normalised by
//! [`log_normalize`](terrain_dsp::log_space::log_normalize).
//!
//! **Variance floor** ([`GmmParams::var_floor`], issue 12): every diagonal
//! entry of a class covariance is raised to at least `var_floor`. The
//! classifier sees z-scored features, so the floor is a fraction of the
//! normaliser's variance of the feature (its training spread, or the square of
//! the normaliser's sd floor for a near-constant feature). Without it a class
//! whose spread in one feature is tiny (the gravity bin on one drive) gets a
//! density that collapses when a second drive shifts that feature by a few of
//! those tiny sds, and every window goes to whichever class is broadest in it
//! (issue 12: every window one class, average TPR 0.33 on three terrains).
//! A full-covariance Gaussian is invariant to rescaling a feature, so no
//! normaliser can fix this: only a floor in the normaliser's units can. The
//! default 0.1 (class sd at least 0.32 of the feature's normaliser sd) was
//! chosen by held-out-run evaluation (`docs/results/transfer.md`); 0 is the
//! dissertation's classifier. Raising the diagonal of a positive
//! semi-definite matrix keeps it positive semi-definite, so the floor never
//! makes a fit fail.
//!
//! No randomness: the seed of [`Fit::fit`] is ignored.

use serde::{Deserialize, Serialize};
use terrain_dsp::{DEFAULT_RIDGE, Gaussian};

use crate::classifier::{
    ClassifierResult, Fit, PosteriorClassifier, TrainingSet, check_input, posterior_from_log_scores,
};
use terrain_math::CheckError;

use crate::error::{ClassifierError, check_len, invalid};

/// The default [`GmmParams::var_floor`] (see the module documentation).
pub const DEFAULT_VAR_FLOOR: f64 = 0.1;

/// Hyper-parameters of the GMM classifier. The method has none of its own
/// (E9); the numerical ridge and the variance floor are exposed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GmmParams {
    /// Ridge added to every class covariance's diagonal (default
    /// [`DEFAULT_RIDGE`] = 1e-6, ALGORITHMS.md A1). Finite and ≥ 0; with 0 a
    /// class with fewer than d + 1 distinct rows has a singular covariance and
    /// fitting fails.
    pub ridge: f64,
    /// Floor of every class covariance's diagonal, in the units of the
    /// (z-scored) features (default [`DEFAULT_VAR_FLOOR`] = 0.1; 0 is the
    /// dissertation's classifier). Finite and ≥ 0. A model file written
    /// before the floor existed reads as 0 here; its fitted Gaussians are
    /// stored, so its posteriors do not change.
    #[serde(default)] // absent = 0, not DEFAULT_VAR_FLOOR: what old files meant
    pub var_floor: f64,
}

impl Default for GmmParams {
    fn default() -> Self {
        GmmParams {
            ridge: DEFAULT_RIDGE,
            var_floor: DEFAULT_VAR_FLOOR,
        }
    }
}

impl GmmParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(invalid("ridge", self.ridge, "must be finite and ≥ 0"));
        }
        if !(self.var_floor.is_finite() && self.var_floor >= 0.0) {
            return Err(invalid(
                "var_floor",
                self.var_floor,
                "must be finite and ≥ 0",
            ));
        }
        Ok(())
    }
}

/// A fitted GMM classifier: one Gaussian and one log-prior per class.
/// Serialisable; [`GmmClassifier::validate`] checks a deserialised one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GmmClassifier {
    /// `ln π_j`, the log training frequency of class j.
    pub log_priors: Vec<f64>,
    /// The class-conditional densities, one per class, all of dimension d.
    pub classes: Vec<Gaussian>,
}

impl GmmClassifier {
    /// Checks a deserialised model: at least two classes, one Gaussian per
    /// prior, equal dimensions, valid Gaussians, finite log-priors ≤ 0 whose
    /// probabilities sum to 1 (within 1e-9).
    pub fn validate(&self) -> Result<(), ClassifierError> {
        let k = self.log_priors.len();
        if k < 2 {
            return Err(invalid("log_priors", k, "at least 2 classes"));
        }
        check_len("class Gaussians", self.classes.len(), k)?;
        let d = self.classes[0].dim();
        if d == 0 {
            return Err(invalid("classes", 0, "dimension must be at least 1"));
        }
        for (j, g) in self.classes.iter().enumerate() {
            check_len("class Gaussian mean", g.dim(), d)?;
            g.validate().map_err(|e| ClassifierError::Numerical {
                what: "GMM model validation",
                detail: format!("class {j}: {e}"),
            })?;
        }
        if let Some((i, v)) = self
            .log_priors
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v <= 0.0))
        {
            return Err(CheckError::NonFinite {
                what: "log_priors (must be finite and ≤ 0)",
                index: i,
                width: 1,
                value: *v,
            }
            .into());
        }
        let total: f64 = self.log_priors.iter().map(|v| v.exp()).sum();
        if (total - 1.0).abs() > 1e-9 {
            return Err(invalid("log_priors", total, "priors must sum to 1"));
        }
        Ok(())
    }
}

impl Fit for GmmClassifier {
    type Params = GmmParams;

    fn fit(data: &TrainingSet<'_>, params: &GmmParams, _seed: u64) -> ClassifierResult<Self> {
        params.validate()?;
        let (n, d, k) = (data.len(), data.dim(), data.n_classes());
        let counts = data.class_counts();
        let mut weights = vec![0.0; n];
        let mut classes = Vec::with_capacity(k);
        for (class, &count) in counts.iter().enumerate() {
            // Indicator weights give exactly the ML estimate over the class's
            // rows: the zero-weight rows add exact zeros to the sums.
            for (w, &y) in weights.iter_mut().zip(data.y()) {
                *w = if y as usize == class { 1.0 } else { 0.0 };
            }
            let numerical = |e: terrain_dsp::DspError| ClassifierError::Numerical {
                what: "GMM class covariance",
                detail: format!(
                    "class {class} ({} rows, d = {d}, ridge {}, variance floor {}): {e}",
                    count, params.ridge, params.var_floor
                ),
            };
            let mut g =
                Gaussian::fit_weighted(data.x(), d, &weights, params.ridge).map_err(numerical)?;
            if params.var_floor > 0.0 {
                let mut cov = g.covariance();
                let mut raised = false;
                for i in 0..d {
                    if cov[i * d + i] < params.var_floor {
                        cov[i * d + i] = params.var_floor;
                        raised = true;
                    }
                }
                if raised {
                    // The ridge is already in `cov`.
                    g = Gaussian::new(g.mean.clone(), &cov, 0.0).map_err(numerical)?;
                }
            }
            classes.push(g);
        }
        let log_priors = counts.iter().map(|&c| (c as f64 / n as f64).ln()).collect();
        Ok(GmmClassifier {
            log_priors,
            classes,
        })
    }
}

impl PosteriorClassifier for GmmClassifier {
    fn n_classes(&self) -> usize {
        self.log_priors.len()
    }

    fn dim(&self) -> usize {
        self.classes.first().map_or(0, Gaussian::dim)
    }

    fn scratch_len(&self) -> usize {
        self.dim()
    }

    fn posterior(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) -> ClassifierResult<()> {
        check_input(self, x, scratch, out)?;
        for ((o, lp), g) in out.iter_mut().zip(&self.log_priors).zip(&self.classes) {
            *o = lp + g.log_pdf(x, scratch);
        }
        // Fails only for a row so far out that every Mahalanobis term overflows.
        posterior_from_log_scores(out, "GMM posterior")
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    fn toy() -> (Vec<f64>, Vec<u32>, Vec<u32>) {
        // Two classes in 2-D, 6 and 4 rows.
        let x = vec![
            0.0, 0.1, 0.5, -0.2, -0.3, 0.4, 0.2, 0.9, 1.0, 0.0, -0.6, -0.5, // class 0
            3.0, 3.1, 2.5, 3.9, 3.3, 2.2, 4.1, 3.0, // class 1
        ];
        let y = vec![0, 0, 0, 0, 0, 0, 1, 1, 1, 1];
        let g = vec![0; 10];
        (x, y, g)
    }

    #[test]
    fn params_are_validated() {
        assert!(GmmParams::default().validate().is_ok());
        assert_eq!(GmmParams::default().ridge, 1e-6);
        assert_eq!(GmmParams::default().var_floor, 0.1);
        for ridge in [-1e-9, f64::NAN, f64::INFINITY] {
            let e = GmmParams {
                ridge,
                ..GmmParams::default()
            }
            .validate()
            .unwrap_err();
            assert!(matches!(
                e,
                ClassifierError::Check(CheckError::InvalidParam { field: "ridge", .. })
            ));
            let e = GmmParams {
                var_floor: ridge,
                ..GmmParams::default()
            }
            .validate()
            .unwrap_err();
            assert!(matches!(
                e,
                ClassifierError::Check(CheckError::InvalidParam {
                    field: "var_floor",
                    ..
                })
            ));
        }
        assert!(
            GmmParams {
                ridge: 0.0,
                var_floor: 0.0
            }
            .validate()
            .is_ok()
        );
        // Old model files have no var_floor: it reads as 0 (their Gaussians are stored).
        let old: GmmParams = serde_json::from_str(r#"{"ridge":1e-6}"#).unwrap();
        assert_eq!(old.var_floor, 0.0);
    }

    #[test]
    fn fits_priors_and_normalised_posteriors() {
        let (x, y, g) = toy();
        let t = TrainingSet::new(&x, 2, &y, &g, 2).unwrap();
        let m = GmmClassifier::fit(&t, &GmmParams::default(), 0).unwrap();
        assert!((m.log_priors[0] - 0.6f64.ln()).abs() < 1e-15);
        m.validate().unwrap();
        let mut s = vec![0.0; m.scratch_len()];
        let mut p = [0.0; 2];
        m.posterior(&[0.1, 0.1], &mut s, &mut p).unwrap();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(p[0] > 0.99);
        m.posterior(&[3.2, 3.0], &mut s, &mut p).unwrap();
        assert!(p[1] > 0.99);
    }

    #[test]
    fn bad_inputs_and_models() {
        let (x, y, g) = toy();
        let t = TrainingSet::new(&x, 2, &y, &g, 2).unwrap();
        let m = GmmClassifier::fit(&t, &GmmParams::default(), 0).unwrap();
        let mut s = vec![0.0; 2];
        let mut p = [0.0; 2];
        assert!(matches!(
            m.posterior(&[f64::NAN, 0.0], &mut s, &mut p),
            Err(ClassifierError::Check(CheckError::NonFinite {
                index: 0,
                ..
            }))
        ));
        assert!(m.posterior(&[0.0], &mut s, &mut p).is_err());
        assert!(m.posterior(&[0.0, 0.0], &mut s[..1], &mut p).is_err());
        let mut bad = m.clone();
        bad.log_priors[0] = f64::NAN;
        assert!(bad.validate().is_err());
        let mut bad = m.clone();
        bad.log_priors[0] = 0.0;
        assert!(bad.validate().is_err(), "priors must sum to 1");
        let mut bad = m.clone();
        bad.classes.pop();
        assert!(bad.validate().is_err());
        let mut bad = m.clone();
        bad.classes[1].chol[0] = -1.0;
        assert!(bad.validate().is_err());
        let mut bad = m;
        bad.classes[1].mean.push(0.0);
        assert!(bad.validate().is_err());
    }

    #[test]
    fn a_singleton_class_needs_the_ridge() {
        let x = [0.0, 0.0, 1.0, 1.0, 5.0, 5.0];
        let y = [0, 0, 1];
        let t = TrainingSet::new(&x, 2, &y, &[0, 0, 0], 2).unwrap();
        assert!(GmmClassifier::fit(&t, &GmmParams::default(), 0).is_ok());
        let bare = GmmParams {
            ridge: 0.0,
            var_floor: 0.0,
        };
        assert!(matches!(
            GmmClassifier::fit(&t, &bare, 0),
            Err(ClassifierError::Numerical { .. })
        ));
    }

    #[test]
    fn the_variance_floor_keeps_a_near_constant_feature_from_deciding() {
        // Feature 1 separates the classes; feature 0 is nearly constant with a
        // class-dependent tiny spread (sd 0.014 for class 0, 0.0035 for
        // class 1) that means nothing.
        let mut x = vec![];
        let mut y = vec![];
        for i in 0..40 {
            let c = (i % 2) as u32;
            let t = i as f64;
            let spread = if c == 0 { 0.02 } else { 0.005 };
            x.push(spread * (t * 1.7).sin());
            x.push(2.0 * f64::from(c) + 0.5 * (t * 0.7).cos());
            y.push(c);
        }
        let g = vec![0; 40];
        let t = TrainingSet::new(&x, 2, &y, &g, 2).unwrap();
        let bare = GmmParams {
            var_floor: 0.0,
            ..GmmParams::default()
        };
        let plain = GmmClassifier::fit(&t, &bare, 0).unwrap();
        let floored = GmmClassifier::fit(&t, &GmmParams::default(), 0).unwrap();
        floored.validate().unwrap();
        for c in &floored.classes {
            let cov = c.covariance();
            assert!(cov[0] >= 0.1 - 1e-12, "{}", cov[0]);
        }
        // Feature 1's variance was above the floor: unchanged.
        for (a, b) in plain.classes.iter().zip(&floored.classes) {
            let (ca, cb) = (a.covariance(), b.covariance());
            assert!((ca[3] - cb[3]).abs() < 1e-12 && ca[3] > 0.1);
        }
        // A plain class-1 row with feature 0 offset by 0.1: the bare
        // classifier sends it to class 0, the one broad in feature 0.
        let mut s = vec![0.0; 2];
        let mut p = [0.0; 2];
        plain.posterior(&[0.1, 2.0], &mut s, &mut p).unwrap();
        assert!(p[1] < 0.01, "bare {p:?}");
        floored.posterior(&[0.1, 2.0], &mut s, &mut p).unwrap();
        assert!(p[1] > 0.9, "floored {p:?}");
    }

    #[test]
    fn serde_round_trip() {
        let (x, y, g) = toy();
        let t = TrainingSet::new(&x, 2, &y, &g, 2).unwrap();
        let m = GmmClassifier::fit(&t, &GmmParams::default(), 0).unwrap();
        let s = serde_json::to_string(&m).unwrap();
        let back: GmmClassifier = serde_json::from_str(&s).unwrap();
        back.validate().unwrap();
        assert_eq!(back, m);
    }
}
