//! [`BayesFilterParams`] and the named options for the ambiguities of §3 of
//! ALGORITHMS.md, with their defaults in one place.
//!
//! | field | default | rule checked by [`BayesFilterParams::validate`] |
//! |---|---|---|
//! | `n_classes` (k) | – (required) | 2 ≤ k ≤ [`MAX_CLASSES`] = 16 |
//! | `scheme` | [`TransitionScheme::AdaptiveWindow`] | `ConstantWindow(w)`: 1 ≤ w ≤ [`MAX_WINDOW_LIMIT`]; `ExpectedDwell(D)`: 2 ≤ D ≤ [`MAX_WINDOW_LIMIT`] |
//! | `threshold` (T) | [`DEFAULT_THRESHOLD`] = 0.51 | finite, 0 < T < 1 |
//! | `window_reading` (A24) | [`WindowReading::Deque`] | – |
//! | `msprt_scope` (A25) | [`MsprtScope::AllSchemes`] | – |
//! | `max_window` | [`DEFAULT_MAX_WINDOW`] = 4096 | 1 ≤ `max_window` ≤ [`MAX_WINDOW_LIMIT`] |
//! | `sum_tolerance` | [`DEFAULT_SUM_TOLERANCE`] = 1e-6 | finite, 0 < tol < 1 |
//!
//! k has no default: it comes from the model. k ≥ 2 because the off-diagonal
//! entries divide by k − 1; k ≤ 16 because the filter keeps fixed-size arrays
//! (the `TerrainEstimate` message carries 16 classes, DESIGN.md).
//!
//! T = 0.51 is the smallest value of the dissertation's grid (§4.4.2), the weakest
//! hold for which at most one class can pass (eq. 4.7); in practice T comes from
//! the selection of §3.4 ([`select_filter`](super::select_filter)).
//!
//! `max_window` is not in the dissertation, whose adaptive window may grow without
//! bound: it caps the adaptive window so that the filter's memory is fixed at
//! construction. At the cap a push drops the oldest prediction. A window of 4096
//! predictions (68 min at one window per second) of one class already gives
//! `1 − m_ii = (k − 1)/(4096 + k) < 0.4 %`, and the dissertation's mean adaptive
//! windows are 4–26 (Tables 4.2 and 4.4), so the cap does not change its
//! experiments.

use serde::{Deserialize, Serialize};

use super::{FilterError, TransitionScheme};

/// Largest number of classes the filter supports.
pub const MAX_CLASSES: usize = 16;
/// Largest window (constant `w` or `max_window`) accepted, 2²⁰ predictions.
pub const MAX_WINDOW_LIMIT: usize = 1 << 20;
/// Default MSPRT threshold T.
pub const DEFAULT_THRESHOLD: f64 = 0.51;
/// Default cap on the adaptive window, in predictions.
pub const DEFAULT_MAX_WINDOW: usize = 4096;
/// Default accepted deviation of an input posterior's sum from 1.
pub const DEFAULT_SUM_TOLERANCE: f64 = 1e-6;

/// A24: what the adaptive window's size means (ALGORITHMS.md §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum WindowReading {
    /// The window is a deque of predictions that includes the current one
    /// (t* ∈ [0, w−1] includes t* = 0). Fig. 4.2 trims the stored predictions
    /// after the step (reset keeps `[a_t]`, halving keeps the last ⌈|W|/2⌉), and
    /// the next step pushes `a_{t+1}`, so "grow by 1" is that push. The default;
    /// matches "all but the current entry are rejected".
    #[default]
    Deque,
    /// Algorithm 1's bare integer: `w = 1` at the start, Fig. 4.2 sets
    /// `w ← 1`, `⌈w/2⌉` or `w + 1`, and the next step's window is the last
    /// `min(w, available)` predictions including `a_{t+1}`. Window sizes are one
    /// smaller than with [`WindowReading::Deque`] after every update.
    BareInteger,
}

/// A25: which schemes the MSPRT hold of Fig. 4.2 applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum MsprtScope {
    /// Every scheme: the hold sits after the filter in Fig. 4.1(b), so the static
    /// and constant-window schemes are thresholded too. The default; the static
    /// scheme's gains in Tables 4.1 and 4.3 require it.
    #[default]
    AllSchemes,
    /// Only the adaptive scheme; the static and constant-window schemes output
    /// `argmax p_t` directly.
    AdaptiveOnly,
}

/// Parameters of [`PosteriorBayesFilter`](super::PosteriorBayesFilter); the
/// defaults are listed in the module table above.
///
/// Plain serde data: missing fields (other than `n_classes`) take the defaults,
/// unknown fields are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BayesFilterParams {
    /// Number of classes k, 2..=16. Class `i` is entry `i` of every posterior.
    pub n_classes: usize,
    /// Transition matrix scheme (§3.2).
    #[serde(default)]
    pub scheme: TransitionScheme,
    /// MSPRT threshold T in (0, 1): the filtered class changes only if the
    /// filtered posterior of the new class is strictly greater than T (eq. 4.7).
    #[serde(default = "default_threshold")]
    pub threshold: f64,
    /// A24: deque or bare-integer window size.
    #[serde(default)]
    pub window_reading: WindowReading,
    /// A25: which schemes the MSPRT hold applies to.
    #[serde(default)]
    pub msprt_scope: MsprtScope,
    /// Cap on the adaptive window, in predictions (not used by the other schemes).
    #[serde(default = "default_max_window")]
    pub max_window: usize,
    /// Accepted |Σ P − 1| of an input posterior; the posterior is renormalised.
    #[serde(default = "default_sum_tolerance")]
    pub sum_tolerance: f64,
}

fn default_threshold() -> f64 {
    DEFAULT_THRESHOLD
}

fn default_max_window() -> usize {
    DEFAULT_MAX_WINDOW
}

fn default_sum_tolerance() -> f64 {
    DEFAULT_SUM_TOLERANCE
}

impl BayesFilterParams {
    /// The defaults for `n_classes` classes (not validated; see
    /// [`BayesFilterParams::validate`]).
    pub fn new(n_classes: usize) -> Self {
        Self {
            n_classes,
            scheme: TransitionScheme::default(),
            threshold: DEFAULT_THRESHOLD,
            window_reading: WindowReading::default(),
            msprt_scope: MsprtScope::default(),
            max_window: DEFAULT_MAX_WINDOW,
            sum_tolerance: DEFAULT_SUM_TOLERANCE,
        }
    }

    /// The same parameters with another scheme.
    #[must_use]
    pub fn with_scheme(mut self, scheme: TransitionScheme) -> Self {
        self.scheme = scheme;
        self
    }

    /// The same parameters with another MSPRT threshold.
    #[must_use]
    pub fn with_threshold(mut self, threshold: f64) -> Self {
        self.threshold = threshold;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`FilterError::InvalidParameter`] naming the first bad field: `n_classes`
    /// outside 2..=16, `scheme` with a constant window of 0 or more than
    /// [`MAX_WINDOW_LIMIT`], `threshold` not in (0, 1), `max_window` outside
    /// 1..=[`MAX_WINDOW_LIMIT`], `sum_tolerance` not in (0, 1).
    pub fn validate(&self) -> Result<(), FilterError> {
        check_n_classes(self.n_classes)?;
        check_scheme(self.scheme)?;
        check_threshold("threshold", self.threshold)?;
        check_max_window(self.max_window)?;
        check_sum_tolerance(self.sum_tolerance)
    }
}

pub(crate) fn check_n_classes(n_classes: usize) -> Result<(), FilterError> {
    if !(2..=MAX_CLASSES).contains(&n_classes) {
        return Err(FilterError::invalid(
            "n_classes",
            n_classes,
            "the filter supports 2 to 16 classes",
        ));
    }
    Ok(())
}

pub(crate) fn check_scheme(scheme: TransitionScheme) -> Result<(), FilterError> {
    if let TransitionScheme::ConstantWindow(w) = scheme
        && !(1..=MAX_WINDOW_LIMIT).contains(&w)
    {
        return Err(FilterError::invalid(
            "scheme",
            format!("ConstantWindow({w})"),
            "the constant window w must be in 1..=1048576",
        ));
    }
    if let TransitionScheme::ExpectedDwell(d) = scheme
        && !(2..=MAX_WINDOW_LIMIT).contains(&d)
    {
        return Err(FilterError::invalid(
            "scheme",
            format!("ExpectedDwell({d})"),
            "the expected dwell D must be in 2..=1048576 windows",
        ));
    }
    Ok(())
}

pub(crate) fn check_threshold(field: &'static str, threshold: f64) -> Result<(), FilterError> {
    if !(threshold.is_finite() && threshold > 0.0 && threshold < 1.0) {
        return Err(FilterError::invalid(
            field,
            threshold,
            "the MSPRT threshold must be in (0, 1)",
        ));
    }
    Ok(())
}

pub(crate) fn check_max_window(max_window: usize) -> Result<(), FilterError> {
    if !(1..=MAX_WINDOW_LIMIT).contains(&max_window) {
        return Err(FilterError::invalid(
            "max_window",
            max_window,
            "the adaptive window cap must be in 1..=1048576",
        ));
    }
    Ok(())
}

pub(crate) fn check_sum_tolerance(tolerance: f64) -> Result<(), FilterError> {
    if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
        return Err(FilterError::invalid(
            "sum_tolerance",
            tolerance,
            "the tolerance on Σ P − 1 must be in (0, 1)",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(p: BayesFilterParams) -> &'static str {
        match p.validate() {
            Err(FilterError::InvalidParameter { field, .. }) => field,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn defaults_are_valid_and_documented() {
        let p = BayesFilterParams::new(5);
        p.validate().unwrap();
        assert_eq!(p.scheme, TransitionScheme::AdaptiveWindow);
        assert_eq!(p.threshold, 0.51);
        assert_eq!(p.window_reading, WindowReading::Deque);
        assert_eq!(p.msprt_scope, MsprtScope::AllSchemes);
        assert_eq!(p.max_window, 4096);
        assert_eq!(p.sum_tolerance, 1e-6);
    }

    #[test]
    fn n_classes_must_be_2_to_16() {
        assert_eq!(field_of(BayesFilterParams::new(1)), "n_classes");
        assert_eq!(field_of(BayesFilterParams::new(0)), "n_classes");
        assert_eq!(field_of(BayesFilterParams::new(17)), "n_classes");
        BayesFilterParams::new(2).validate().unwrap();
        BayesFilterParams::new(16).validate().unwrap();
    }

    #[test]
    fn constant_window_must_be_at_least_1() {
        let p = BayesFilterParams::new(3).with_scheme(TransitionScheme::ConstantWindow(0));
        assert_eq!(field_of(p), "scheme");
        let err = p.validate().unwrap_err();
        assert!(err.to_string().contains("ConstantWindow(0)"), "{err}");
        let p = p.with_scheme(TransitionScheme::ConstantWindow(MAX_WINDOW_LIMIT + 1));
        assert_eq!(field_of(p), "scheme");
        for d in [0, 1, MAX_WINDOW_LIMIT + 1] {
            let q = BayesFilterParams::new(3).with_scheme(TransitionScheme::ExpectedDwell(d));
            let err = q.validate().unwrap_err();
            assert!(
                err.to_string().contains(&format!("ExpectedDwell({d})")),
                "{err}"
            );
        }
        p.with_scheme(TransitionScheme::ConstantWindow(1))
            .validate()
            .unwrap();
    }

    #[test]
    fn threshold_must_be_in_open_unit_interval() {
        for t in [0.0, 1.0, -0.1, 1.5, f64::NAN, f64::INFINITY] {
            assert_eq!(
                field_of(BayesFilterParams::new(3).with_threshold(t)),
                "threshold"
            );
        }
        for t in [1e-9, 0.3, 0.96, 1.0 - 1e-9] {
            BayesFilterParams::new(3)
                .with_threshold(t)
                .validate()
                .unwrap();
        }
    }

    #[test]
    fn max_window_must_be_in_range() {
        let mut p = BayesFilterParams::new(3);
        p.max_window = 0;
        assert_eq!(field_of(p), "max_window");
        p.max_window = MAX_WINDOW_LIMIT + 1;
        assert_eq!(field_of(p), "max_window");
        p.max_window = 1;
        p.validate().unwrap();
    }

    #[test]
    fn sum_tolerance_must_be_in_open_unit_interval() {
        let mut p = BayesFilterParams::new(3);
        for tol in [0.0, -1e-6, 1.0, f64::NAN] {
            p.sum_tolerance = tol;
            assert_eq!(field_of(p), "sum_tolerance");
        }
        p.sum_tolerance = 1e-12;
        p.validate().unwrap();
    }

    #[test]
    fn params_are_plain_serde_data() {
        let p: BayesFilterParams = serde_json::from_str(r#"{"n_classes": 5}"#).unwrap();
        assert_eq!(p, BayesFilterParams::new(5));
        let p: BayesFilterParams = serde_json::from_str(
            r#"{"n_classes": 3, "scheme": {"ConstantWindow": 8}, "threshold": 0.76,
                "window_reading": "BareInteger", "msprt_scope": "AdaptiveOnly"}"#,
        )
        .unwrap();
        assert_eq!(p.scheme, TransitionScheme::ConstantWindow(8));
        assert_eq!(p.window_reading, WindowReading::BareInteger);
        assert_eq!(p.msprt_scope, MsprtScope::AdaptiveOnly);
        let back: BayesFilterParams =
            serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
        assert!(
            serde_json::from_str::<BayesFilterParams>(r#"{"n_classes": 3, "treshold": 0.6}"#)
                .is_err()
        );
        assert!(serde_json::from_str::<BayesFilterParams>(r#"{"threshold": 0.6}"#).is_err());
    }
}
