//! [`PosteriorBayesFilter`]: Algorithm 1 of the dissertation, corrected as in
//! ALGORITHMS.md §3.1–3.3 (E18–E22), one window per step.

use terrain_dsp::log_space::{argmax, normalize};

use super::dwell::predict_dwell;
use super::msprt::{Msprt, MsprtDecision, WindowAction};
use super::params::{MAX_CLASSES, MsprtScope, WindowReading};
use super::posterior::{Posterior, check_posterior};
use super::transition::predict;
use super::window::PredictionWindow;
use super::{BayesFilterParams, FilterError, TransitionScheme};

/// The result of one filter step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterStep {
    /// The filtered posterior `p_t` in entries `0..n_classes` (sums to 1); the
    /// rest are 0. Fixed size, like `TerrainEstimate.filtered` (DESIGN.md).
    pub filtered: [f64; MAX_CLASSES],
    /// Number of classes k.
    pub n_classes: usize,
    /// The filtered prediction `ã_t` after the MSPRT hold (E21: Algorithm 1
    /// outputs predictions).
    pub filtered_class: usize,
    /// The unfiltered prediction `a_t = argmax P_t` (ties to the lowest index).
    pub single_class: usize,
    /// `c_max = argmax p_t` (ties to the lowest index); differs from
    /// `filtered_class` when the MSPRT holds.
    pub max_class: usize,
    /// Whether the MSPRT accepted a change of the filtered class at this step.
    pub msprt_switched: bool,
    /// `|W|`, the number of predictions in the window that built this step's
    /// transition matrix (including `a_t`); 1 at the first window of the window
    /// schemes, 0 for the static scheme (no window).
    pub window_size: usize,
    /// The branch of Fig. 4.2 taken.
    pub decision: MsprtDecision,
}

impl FilterStep {
    /// The filtered posterior, `n_classes` entries.
    pub fn filtered(&self) -> &[f64] {
        &self.filtered[..self.n_classes]
    }

    /// The filtered posterior of the filtered class, `p_t(ã_t)`
    /// (`TerrainEstimate.confidence`).
    pub fn confidence(&self) -> f64 {
        self.filtered[self.filtered_class]
    }
}

/// The values of `posterior`, checked again only if its tolerance is looser
/// than `tolerance`.
#[inline]
fn posterior_within<'a>(
    posterior: Posterior<'a>,
    k: usize,
    tolerance: f64,
) -> Result<&'a [f64], FilterError> {
    if posterior.tolerance() > tolerance {
        check_posterior(posterior.values(), k, tolerance)?;
    }
    Ok(posterior.values())
}

/// The posterior-based Bayes filter with the MSPRT hold (dissertation Ch. 4).
///
/// Streaming: [`step`](Self::step) takes the checked classifier posterior
/// `P_t` ([`Posterior`]) of one window and returns a [`FilterStep`]. All memory (the window ring of
/// `max_window` or `w` predictions) is allocated in [`new`](Self::new); a step
/// allocates nothing and costs O(k) plus amortised O(1) window trimming.
///
/// Per step, with `a_t = argmax P_t`:
///
/// 1. first window: `p_1 = P_1`, `ã_1 = a_1`, `W = [a_1]`;
/// 2. otherwise push `a_t` into `W` (constant window: keep the last w;
///    [`WindowReading::BareInteger`]: keep the last w of the adaptive size);
/// 3. `p_t ∝ P_t ⊙ (M p_{t−1})` with `M` from `W` ([`predict`](super::predict));
///    the static scheme's prediction is uniform, so `p_t = P_t` exactly;
/// 4. the MSPRT hold of Fig. 4.2 ([`Msprt`]) sets `ã_t`; the adaptive scheme then
///    resets, halves or keeps `W`.
///
/// Classifier posteriors are used as they are: they are not divided by class
/// priors (ALGORITHMS.md §3.1).
#[derive(Debug, Clone)]
pub struct PosteriorBayesFilter {
    params: BayesFilterParams,
    msprt: Msprt,
    window: PredictionWindow,
    /// The adaptive size `w` of [`WindowReading::BareInteger`].
    bare_w: usize,
    /// `p_{t−1}`; meaningful once `started`.
    filtered: [f64; MAX_CLASSES],
    started: bool,
}

impl PosteriorBayesFilter {
    /// Validates `params` and allocates the window.
    ///
    /// # Errors
    ///
    /// As [`BayesFilterParams::validate`].
    pub fn new(params: BayesFilterParams) -> Result<Self, FilterError> {
        params.validate()?;
        let capacity = match params.scheme {
            TransitionScheme::Static | TransitionScheme::ExpectedDwell(_) => 1,
            TransitionScheme::ConstantWindow(w) => w,
            TransitionScheme::AdaptiveWindow => params.max_window,
        };
        let hold = match params.msprt_scope {
            MsprtScope::AllSchemes => true,
            MsprtScope::AdaptiveOnly => params.scheme == TransitionScheme::AdaptiveWindow,
        };
        let msprt = if hold {
            Msprt::new(params.threshold)?
        } else {
            Msprt::without_hold()
        };
        Ok(Self {
            params,
            msprt,
            window: PredictionWindow::with_capacity(capacity),
            bare_w: 1,
            filtered: [0.0; MAX_CLASSES],
            started: false,
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &BayesFilterParams {
        &self.params
    }

    /// Number of classes k.
    pub fn n_classes(&self) -> usize {
        self.params.n_classes
    }

    /// The filtered posterior of the last step, `None` before the first step
    /// (or after [`reset`](Self::reset)).
    pub fn filtered(&self) -> Option<&[f64]> {
        self.started
            .then(|| &self.filtered[..self.params.n_classes])
    }

    /// The filtered class `ã` of the last step, `None` before the first step.
    pub fn filtered_class(&self) -> Option<usize> {
        self.msprt.current()
    }

    /// The number of predictions the window holds now (after the last step's
    /// Fig. 4.2 update; before the next push). 0 for the static scheme.
    pub fn window_len(&self) -> usize {
        self.window.len()
    }

    /// Forgets the past, for a gap in the data (e.g. the framer reset): clears the
    /// filtered posterior `p_{t−1}`, the filtered class `ã`, the window `W` and
    /// the bare-integer window size (back to 1). The parameters and the allocated
    /// window are kept. The next step is treated as the first window (`p = P`,
    /// `ã = a`, [`MsprtDecision::Initial`]).
    pub fn reset(&mut self) {
        self.msprt.reset();
        self.window.clear();
        self.bare_w = 1;
        self.filtered = [0.0; MAX_CLASSES];
        self.started = false;
    }

    /// Filters the classifier posterior `posterior` (k entries) of the next
    /// window.
    ///
    /// The [`Posterior`] was checked where it was made (finite, non-negative,
    /// sums to 1 within its tolerance), so a step only compares its length
    /// with k; one checked with a looser tolerance than this filter's
    /// `sum_tolerance` is checked again against that. It is renormalised. On
    /// an input error the filter state is unchanged.
    ///
    /// # Errors
    ///
    /// [`FilterError::PosteriorLength`] for a posterior of another k; as
    /// [`check_posterior`] for a looser-checked one that fails this filter's
    /// tolerance; [`FilterError::Degenerate`] (which valid input cannot
    /// produce) after resetting the filter.
    #[inline]
    pub fn step(&mut self, posterior: Posterior<'_>) -> Result<FilterStep, FilterError> {
        let k = self.params.n_classes;
        if posterior.n_classes() != k {
            return Err(FilterError::PosteriorLength {
                got: posterior.n_classes(),
                expected: k,
            });
        }
        let posterior = posterior_within(posterior, k, self.params.sum_tolerance)?;
        let scheme = self.params.scheme;
        let mut observed = [0.0; MAX_CLASSES];
        observed[..k].copy_from_slice(posterior);
        // The window schemes' update (normalise P_t ⊙ M p) does not depend on
        // the scale of P_t; only outputs that are P_t itself need it renormalised.
        if !self.started || scheme == TransitionScheme::Static {
            normalize(&mut observed[..k]);
        }
        let single_class = argmax(&observed[..k]);

        if !self.started {
            // p_1 = P_1, ã_1 = a_1, W = [a_1] (E20).
            self.window.clear();
            self.bare_w = 1;
            if scheme.uses_window() {
                self.window.push(single_class);
            }
            self.filtered = observed;
            self.started = true;
            let decision = self
                .msprt
                .decide(single_class, observed[single_class], single_class);
            return Ok(self.output(observed, single_class, single_class, decision));
        }

        let mut filtered = [0.0; MAX_CLASSES];
        match scheme {
            // M p = 1/k: the filter is memoryless, p_t = P_t (§3.2).
            TransitionScheme::Static => filtered = observed,
            TransitionScheme::ConstantWindow(_)
            | TransitionScheme::AdaptiveWindow
            | TransitionScheme::ExpectedDwell(_) => {
                if let TransitionScheme::ExpectedDwell(d) = scheme {
                    predict_dwell(d, &self.filtered[..k], &mut filtered[..k]);
                } else {
                    self.window.push(single_class);
                    if scheme == TransitionScheme::AdaptiveWindow
                        && self.params.window_reading == WindowReading::BareInteger
                    {
                        self.window.keep_last(self.bare_w);
                    }
                    predict(
                        &self.window.counts()[..k],
                        self.window.len(),
                        &self.filtered[..k],
                        &mut filtered[..k],
                    );
                }
                for (f, o) in filtered[..k].iter_mut().zip(&observed[..k]) {
                    *f *= o;
                }
                let sum = normalize(&mut filtered[..k]);
                if !(sum.is_finite() && sum > 0.0) {
                    self.reset();
                    return Err(FilterError::Degenerate { sum });
                }
            }
        }
        let max_class = argmax(&filtered[..k]);
        let decision = self
            .msprt
            .decide(max_class, filtered[max_class], single_class);
        let step = self.output(filtered, single_class, max_class, decision);
        if scheme == TransitionScheme::AdaptiveWindow {
            self.update_window(decision.window_action());
        }
        self.filtered = filtered;
        Ok(step)
    }

    /// Fig. 4.2's window update of the adaptive scheme (A24).
    fn update_window(&mut self, action: WindowAction) {
        match self.params.window_reading {
            WindowReading::Deque => match action {
                WindowAction::Reset => self.window.keep_last(1),
                WindowAction::Halve => self.window.keep_last(self.window.len().div_ceil(2)),
                WindowAction::Keep | WindowAction::Grow => {}
            },
            WindowReading::BareInteger => {
                self.bare_w = match action {
                    WindowAction::Reset => 1,
                    WindowAction::Halve => self.bare_w.div_ceil(2),
                    WindowAction::Grow => (self.bare_w + 1).min(self.params.max_window),
                    WindowAction::Keep => self.bare_w,
                }
            }
        }
    }

    fn output(
        &self,
        filtered: [f64; MAX_CLASSES],
        single_class: usize,
        max_class: usize,
        decision: MsprtDecision,
    ) -> FilterStep {
        FilterStep {
            filtered,
            n_classes: self.params.n_classes,
            filtered_class: self.msprt.current().unwrap_or(single_class),
            single_class,
            max_class,
            msprt_switched: decision.switched(),
            window_size: self.window.len(),
            decision,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bayes_filter::DEFAULT_SUM_TOLERANCE;
    use crate::bayes_filter::MsprtDecision::*;

    fn p(values: &[f64]) -> Posterior<'_> {
        Posterior::new(values, values.len(), DEFAULT_SUM_TOLERANCE).unwrap()
    }

    fn adaptive(k: usize, t: f64) -> PosteriorBayesFilter {
        PosteriorBayesFilter::new(BayesFilterParams::new(k).with_threshold(t)).unwrap()
    }

    #[test]
    fn first_window_is_the_classifier_posterior() {
        let mut f = adaptive(3, 0.6);
        assert_eq!(f.filtered(), None);
        let s = f.step(p(&[0.2, 0.5, 0.3])).unwrap();
        assert_eq!(s.filtered(), &[0.2, 0.5, 0.3]);
        assert_eq!((s.filtered_class, s.single_class, s.max_class), (1, 1, 1));
        assert_eq!(
            (s.decision, s.window_size, s.msprt_switched),
            (Initial, 1, false)
        );
        assert_eq!(s.confidence(), 0.5);
        assert_eq!(f.filtered(), Some(&[0.2, 0.5, 0.3][..]));
        assert_eq!(f.filtered_class(), Some(1));
    }

    #[test]
    fn bad_input_is_an_error_and_leaves_the_state() {
        let mut f = adaptive(3, 0.6);
        f.step(p(&[0.8, 0.1, 0.1])).unwrap();
        let before = f.clone();
        assert!(matches!(
            f.step(p(&[0.5, 0.5])),
            Err(FilterError::PosteriorLength {
                got: 2,
                expected: 3
            })
        ));
        // Checked with a looser tolerance than the filter's: checked again.
        let loose = Posterior::new(&[0.5, 0.5, 0.01], 3, 0.1).unwrap();
        let err = f.step(loose).unwrap_err();
        assert!(matches!(err, FilterError::NotNormalised { sum, .. } if sum == 1.01));
        assert_eq!(f.filtered(), before.filtered());
        assert_eq!(f.window_len(), before.window_len());
        // Within the tolerance, the input is renormalised.
        let s = f.step(p(&[0.8, 0.1, 0.1 + 5e-7])).unwrap();
        assert!((s.filtered().iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn static_scheme_is_memoryless_and_held() {
        let params = BayesFilterParams::new(3)
            .with_scheme(TransitionScheme::Static)
            .with_threshold(0.7);
        let mut f = PosteriorBayesFilter::new(params).unwrap();
        let s = f.step(p(&[0.8, 0.1, 0.1])).unwrap();
        assert_eq!((s.window_size, s.decision), (0, Initial));
        // p_t = P_t, but 0.6 ≤ T holds class 0.
        let s = f.step(p(&[0.2, 0.6, 0.2])).unwrap();
        assert_eq!(s.filtered(), &[0.2, 0.6, 0.2]);
        assert_eq!(
            (s.max_class, s.filtered_class, s.decision),
            (1, 0, HoldRejected)
        );
        let s = f.step(p(&[0.1, 0.75, 0.15])).unwrap();
        assert_eq!((s.filtered_class, s.decision), (1, Switch));
        assert!(s.msprt_switched);
        assert_eq!(f.window_len(), 0);
    }

    #[test]
    fn msprt_scope_adaptive_only_follows_the_argmax() {
        let mut params = BayesFilterParams::new(3)
            .with_scheme(TransitionScheme::Static)
            .with_threshold(0.99);
        params.msprt_scope = MsprtScope::AdaptiveOnly;
        let mut f = PosteriorBayesFilter::new(params).unwrap();
        f.step(p(&[0.8, 0.1, 0.1])).unwrap();
        let s = f.step(p(&[0.3, 0.4, 0.3])).unwrap();
        assert_eq!((s.filtered_class, s.decision), (1, Switch));
        // The adaptive scheme keeps its hold under AdaptiveOnly.
        params.scheme = TransitionScheme::AdaptiveWindow;
        let mut f = PosteriorBayesFilter::new(params).unwrap();
        f.step(p(&[0.8, 0.1, 0.1])).unwrap();
        let s = f.step(p(&[0.01, 0.98, 0.01])).unwrap();
        assert!(s.filtered[1] > 0.97 && s.filtered[1] <= 0.99);
        assert_eq!((s.filtered_class, s.decision), (0, HoldRejected));
    }

    #[test]
    fn constant_window_holds_the_last_w() {
        let params = BayesFilterParams::new(3).with_scheme(TransitionScheme::ConstantWindow(3));
        let mut f = PosteriorBayesFilter::new(params).unwrap();
        let sizes: Vec<usize> = (0..6)
            .map(|_| f.step(p(&[0.6, 0.3, 0.1])).unwrap().window_size)
            .collect();
        assert_eq!(sizes, [1, 2, 3, 3, 3, 3]);
        assert_eq!(f.window.to_vec(), vec![0, 0, 0]);
        f.step(p(&[0.1, 0.3, 0.6])).unwrap();
        assert_eq!(f.window.to_vec(), vec![0, 0, 2]);
    }

    #[test]
    fn adaptive_window_is_capped() {
        let mut params = BayesFilterParams::new(2);
        params.max_window = 4;
        for reading in [WindowReading::Deque, WindowReading::BareInteger] {
            params.window_reading = reading;
            let mut f = PosteriorBayesFilter::new(params).unwrap();
            let sizes: Vec<usize> = (0..8)
                .map(|_| f.step(p(&[0.9, 0.1])).unwrap().window_size)
                .collect();
            let expected: &[usize] = match reading {
                WindowReading::Deque => &[1, 2, 3, 4, 4, 4, 4, 4],
                WindowReading::BareInteger => &[1, 1, 2, 3, 4, 4, 4, 4],
            };
            assert_eq!(sizes, expected, "{reading:?}");
        }
    }

    #[test]
    fn reset_restarts_at_the_first_window() {
        let mut f = adaptive(3, 0.6);
        for _ in 0..5 {
            f.step(p(&[0.8, 0.1, 0.1])).unwrap();
        }
        assert_eq!(f.window_len(), 5);
        f.reset();
        assert_eq!(
            (f.filtered(), f.filtered_class(), f.window_len()),
            (None, None, 0)
        );
        let s = f.step(p(&[0.1, 0.2, 0.7])).unwrap();
        assert_eq!(s.filtered(), &[0.1, 0.2, 0.7]);
        assert_eq!(
            (s.filtered_class, s.decision, s.window_size),
            (2, Initial, 1)
        );
        // The same as a fresh filter.
        let mut fresh = adaptive(3, 0.6);
        let a = fresh.step(p(&[0.1, 0.2, 0.7])).unwrap();
        assert_eq!(a, s);
        let (x, y) = (
            f.step(p(&[0.3, 0.3, 0.4])).unwrap(),
            fresh.step(p(&[0.3, 0.3, 0.4])).unwrap(),
        );
        assert_eq!(x, y);
    }
}
