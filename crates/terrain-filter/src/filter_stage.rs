//! [`FilterStage`]: the one place where a classifier posterior becomes a
//! filtered estimate, posterior → calibration ([`TemperatureScaling`]) →
//! Bayes filter + MSPRT → [`FilterStep`].
//!
//! The [`Engine`](crate::Engine) owns one and steps it once per window; the
//! batch users (the §3.4 selection scoring its candidates on estimation
//! paths, the filter experiment of `terraind eval` on held-out paths) run
//! the same type over a [`Posteriors`] matrix with
//! [`FilterStage::run_path`], so live, replayed and evaluated estimates are
//! made by the same code.
//!
//! **Calibration** (issue #13 item 3) sits in [`FilterStage::step`], between
//! the checked posterior and the filter: every user calibrates the same way,
//! and the selection chooses its threshold on calibrated posteriors, as the
//! deployed filter will see them. [`FilterStage::new`] uses the identity
//! (T = 1, an exact copy); [`FilterStage::with_calibration`] sets the
//! model's map. The calibrated posterior goes into a buffer of the stage
//! ([`MAX_CLASSES`] entries), so the step still does not allocate.

use crate::bayes_filter::{
    BayesFilterParams, FilterError, FilterStep, MAX_CLASSES, Posterior, PosteriorBayesFilter,
    Posteriors,
};
use crate::calibration::TemperatureScaling;

/// Posterior in, filter step out; see the module docs. After construction
/// nothing allocates.
#[derive(Debug, Clone)]
pub struct FilterStage {
    filter: PosteriorBayesFilter,
    calibration: TemperatureScaling,
    calibrated: [f64; MAX_CLASSES],
}

impl FilterStage {
    /// Validates `params` and plans the filter.
    ///
    /// # Errors
    ///
    /// As [`BayesFilterParams::validate`].
    pub fn new(params: BayesFilterParams) -> Result<Self, FilterError> {
        Ok(FilterStage {
            filter: PosteriorBayesFilter::new(params)?,
            calibration: TemperatureScaling::IDENTITY,
            calibrated: [0.0; MAX_CLASSES],
        })
    }

    /// [`FilterStage::new`] with the calibration map `calibration`.
    ///
    /// # Errors
    ///
    /// As [`BayesFilterParams::validate`], and
    /// [`FilterError::InvalidParameter`] naming `calibration` for a
    /// temperature that is not finite and > 0.
    pub fn with_calibration(
        params: BayesFilterParams,
        calibration: TemperatureScaling,
    ) -> Result<Self, FilterError> {
        calibration.validate().map_err(|_| {
            FilterError::invalid(
                "calibration",
                calibration.temperature,
                "the temperature must be finite and > 0",
            )
        })?;
        let mut stage = FilterStage::new(params)?;
        stage.calibration = calibration;
        Ok(stage)
    }

    /// The calibration map.
    pub fn calibration(&self) -> TemperatureScaling {
        self.calibration
    }

    /// The filter's parameters.
    pub fn params(&self) -> &BayesFilterParams {
        self.filter.params()
    }

    /// Number of classes k.
    pub fn n_classes(&self) -> usize {
        self.filter.n_classes()
    }

    /// The classifier posterior of the next window, calibrated, through the
    /// filter.
    ///
    /// # Errors
    ///
    /// As [`PosteriorBayesFilter::step`].
    #[inline]
    pub fn step(&mut self, posterior: Posterior<'_>) -> Result<FilterStep, FilterError> {
        if self.calibration.is_identity() {
            return self.filter.step(posterior);
        }
        let k = posterior.n_classes();
        let out = self
            .calibrated
            .get_mut(..k)
            .ok_or(FilterError::LengthMismatch {
                what: "posterior",
                got: k,
                expected: MAX_CLASSES,
            })?;
        self.calibration.apply(posterior.values(), out);
        // The map keeps a distribution a distribution (log-space
        // normalisation); the check is O(k) and keeps the filter's contract.
        let calibrated = Posterior::new(out, k, posterior.tolerance())?;
        self.filter.step(calibrated)
    }

    /// Forgets the past (a gap in the data, a new path).
    pub fn reset(&mut self) {
        self.filter.reset();
    }

    /// Runs one path from a fresh start: resets, then steps the rows
    /// `windows` of `posteriors` in order and hands each step to `each`.
    ///
    /// # Errors
    ///
    /// [`FilterError::AtWindow`] naming the row, around
    /// [`FilterError::LengthMismatch`] for a row `posteriors` does not have or
    /// an error of [`step`](Self::step).
    pub fn run_path<S: AsRef<[f64]>>(
        &mut self,
        posteriors: &Posteriors<S>,
        windows: &[usize],
        mut each: impl FnMut(&FilterStep),
    ) -> Result<(), FilterError> {
        self.reset();
        for &w in windows {
            let posterior = posteriors.get(w).ok_or_else(|| {
                FilterError::LengthMismatch {
                    what: "posteriors",
                    got: posteriors.len(),
                    expected: w + 1,
                }
                .at_window(w)
            })?;
            let step = self.step(posterior).map_err(|e| e.at_window(w))?;
            each(&step);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bayes_filter::{DEFAULT_SUM_TOLERANCE, TransitionScheme};

    #[test]
    fn a_path_is_the_filter_from_a_fresh_start() {
        let rows = vec![0.7, 0.3, 0.6, 0.4, 0.2, 0.8, 0.1, 0.9, 0.3, 0.7];
        let m = Posteriors::new(&rows[..], 2, DEFAULT_SUM_TOLERANCE).unwrap();
        let params = BayesFilterParams::new(2)
            .with_scheme(TransitionScheme::ConstantWindow(2))
            .with_threshold(0.6);
        let mut stage = FilterStage::new(params).unwrap();
        let path = [4, 0, 1, 2, 3];
        let mut got = vec![];
        // Twice: the second run must not see the first one's memory.
        for _ in 0..2 {
            got.clear();
            stage.run_path(&m, &path, |s| got.push(*s)).unwrap();
        }
        let mut filter = PosteriorBayesFilter::new(params).unwrap();
        let expected: Vec<FilterStep> = path
            .iter()
            .map(|&w| filter.step(m.get(w).unwrap()).unwrap())
            .collect();
        assert_eq!(got, expected);
        assert_eq!(stage.n_classes(), 2);
        let err = stage.run_path(&m, &[0, 5], |_| {}).unwrap_err();
        assert!(
            matches!(err, FilterError::AtWindow { window: 5, .. }),
            "{err}"
        );
    }

    #[test]
    fn a_calibrated_stage_filters_the_calibrated_posteriors() {
        let rows = vec![0.99, 0.01, 0.95, 0.05, 0.02, 0.98, 0.9, 0.1, 0.97, 0.03];
        let m = Posteriors::new(&rows[..], 2, DEFAULT_SUM_TOLERANCE).unwrap();
        let params = BayesFilterParams::new(2)
            .with_scheme(TransitionScheme::ExpectedDwell(10))
            .with_threshold(0.8);
        let t = TemperatureScaling::new(3.0).unwrap();
        let mut stage = FilterStage::with_calibration(params, t).unwrap();
        assert_eq!(stage.calibration(), t);
        let path = [0, 1, 2, 3, 4];
        let mut got = vec![];
        stage.run_path(&m, &path, |s| got.push(*s)).unwrap();
        // The oracle: calibrate every row first, then the plain filter.
        let calibrated = t.apply_rows(&rows, 2).unwrap();
        let mut filter = PosteriorBayesFilter::new(params).unwrap();
        let expected: Vec<FilterStep> = path
            .iter()
            .map(|&w| {
                let p = Posterior::new(&calibrated[2 * w..2 * w + 2], 2, 1e-6).unwrap();
                filter.step(p).unwrap()
            })
            .collect();
        assert_eq!(got, expected);
        // The calibration is really applied: the filtered posteriors differ
        // from the uncalibrated stage's.
        let mut plain = FilterStage::new(params).unwrap();
        let mut raw = vec![];
        plain.run_path(&m, &path, |s| raw.push(*s)).unwrap();
        assert_ne!(raw, got);
        let bad = TemperatureScaling {
            temperature: 0.0,
            ..TemperatureScaling::IDENTITY
        };
        assert!(matches!(
            FilterStage::with_calibration(params, bad),
            Err(FilterError::InvalidParameter {
                field: "calibration",
                ..
            })
        ));
    }
}
