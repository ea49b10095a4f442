//! The engine: one type that turns IMU samples into terrain estimates,
//! sample checks → framer → features → z-score → classifier posterior →
//! Bayes filter + MSPRT.
//!
//! The stages are the shared ones: the front end is terrain-dsp's
//! [`CheckedFeatureStream`] (the sample checks and the framer that the batch
//! windowing of data sets runs too, so `terraind features` and `train` cut
//! the windows a replay cuts), and the back end is the [`FilterStage`] that
//! training's filter selection and the filter experiment run over batches of
//! posteriors. The live daemon and `--replay` run this type, so a replay of
//! a recorded drive reproduces the live estimates exactly (DESIGN.md). After
//! construction, [`Engine::push`] does not allocate and takes no lock.
//!
//! The posterior the classifier writes is checked once, into a
//! [`Posterior`]; a calibration stage (a later issue) will sit between it
//! and the filter, inside [`FilterStage::step`].
//!
//! Discontinuities: a rejected sample (duplicate time, time going backwards,
//! a NaN, an invalid flag) never reaches the framer; a gap or a new time base
//! resets the framer (a window never spans one). Either marks the first
//! estimate after it `degraded`. A gap longer than
//! [`EngineParams::filter_reset_after_ns`] or a new time base also resets the
//! Bayes filter, because the terrain may have changed while no data came; a
//! short gap keeps the filter's memory.
//!
//! Wheel-service readings ([`Engine::push_wheel`], any time between samples)
//! go to the front end's wheel ring; a model with wheel features
//! ([`Engine::needs_wheel`]) gets them appended to each window's IMU
//! features at its end (terrain-dsp `wheel_features`), and a window without
//! a recent reading is still estimated but marked degraded and counted.

use std::sync::Arc;

use terrain_dsp::{
    CheckOptions, CheckedFeatureStream, DspError, Fault, FeatureConfig, RawSample, ResetReason,
    SampleCounters, Verdict, WheelCounters, WheelFault, WheelReading, ZScore,
};
use thiserror::Error;

use crate::bayes_filter::{BayesFilterParams, FilterError, MAX_CLASSES, Posterior};
use crate::classifier::PosteriorClassifier;
use crate::error::ClassifierError;
use crate::filter_stage::FilterStage;

/// Engine options beyond the model; see [`EngineParams::default`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineParams {
    /// A gap longer than this (ns) also resets the Bayes filter (default 5 s).
    pub filter_reset_after_ns: u64,
    /// The sample checks' options (defaults of [`CheckOptions`]).
    pub checks: CheckOptions,
}

impl Default for EngineParams {
    fn default() -> Self {
        EngineParams {
            filter_reset_after_ns: 5_000_000_000,
            checks: CheckOptions::default(),
        }
    }
}

/// Errors of the engine: a model whose parts do not fit together, or a stage
/// that failed on data.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum EngineError {
    /// Two parts of the model disagree on a size.
    #[error("model mismatch: {what} is {got}, expected {expected}")]
    Mismatch {
        /// Which size.
        what: &'static str,
        /// Its value.
        got: usize,
        /// The value the other parts imply.
        expected: usize,
    },
    /// Framing or features failed.
    #[error(transparent)]
    Dsp(#[from] DspError),
    /// The classifier failed.
    #[error(transparent)]
    Classifier(#[from] ClassifierError),
    /// The Bayes filter failed.
    #[error(transparent)]
    Filter(#[from] FilterError),
}

/// The terrain estimate of one window (DESIGN.md `TerrainEstimate`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// First sample time of the window, ns.
    pub window_start_ns: u64,
    /// Last sample time of the window, ns.
    pub window_end_ns: u64,
    /// Number of classes k (entries used in the arrays).
    pub n_classes: usize,
    /// Single-observation class, `argmax` of the classifier posterior.
    pub class: usize,
    /// Filtered class after the MSPRT hold.
    pub filtered_class: usize,
    /// Filtered posterior of the filtered class.
    pub confidence: f64,
    /// Classifier posterior, first `n_classes` entries.
    pub posterior: [f64; MAX_CLASSES],
    /// Filtered posterior, first `n_classes` entries.
    pub filtered: [f64; MAX_CLASSES],
    /// Window size |W| the transition matrix used.
    pub window_size: usize,
    /// Whether the MSPRT accepted a change at this window.
    pub msprt_switched: bool,
    /// Whether the input was discontinuous or faulty since the previous
    /// estimate (a gap, a new time base, a rejected sample, rate drift), or,
    /// for a model with wheel features, no wheel reading within the maximum
    /// age of this window (`EngineCounters::wheel_stale`).
    pub degraded: bool,
}

impl Estimate {
    /// The classifier posterior, `n_classes` entries.
    pub fn posterior(&self) -> &[f64] {
        &self.posterior[..self.n_classes]
    }

    /// The filtered posterior, `n_classes` entries.
    pub fn filtered(&self) -> &[f64] {
        &self.filtered[..self.n_classes]
    }
}

/// What one [`Engine::push`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
// Boxing the estimate would allocate once per window; it is moved, not stored.
#[allow(clippy::large_enum_variant)]
pub enum EngineStep {
    /// The sample checks rejected the sample (counted in
    /// [`Engine::check_counters`]); it went no further.
    Rejected(Fault),
    /// Accepted and framed; no window completed.
    Accepted,
    /// Accepted and completed a window: its estimate.
    Window(Estimate),
}

impl EngineStep {
    /// The estimate, if a window completed.
    pub fn estimate(self) -> Option<Estimate> {
        match self {
            EngineStep::Window(e) => Some(e),
            EngineStep::Rejected(_) | EngineStep::Accepted => None,
        }
    }
}

/// Counters of what the engine has seen after the sample checks (theirs are
/// [`Engine::check_counters`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EngineCounters {
    /// Readings accepted by the checks and framed.
    pub samples: u64,
    /// Estimates produced.
    pub windows: u64,
    /// Framer resets by a gap.
    pub gaps: u64,
    /// Framer resets by a time that did not increase (a new time base).
    pub time_regressions: u64,
    /// Framer resets for a non-finite framed value (the checks reject those
    /// first, so this stays 0).
    pub non_finite: u64,
    /// Bayes-filter resets.
    pub filter_resets: u64,
    /// Estimates flagged degraded.
    pub degraded: u64,
    /// Estimates of a wheel model whose window had no wheel reading within
    /// the maximum age (`wheel.max_age_ms`; also counted in `degraded`).
    pub wheel_stale: u64,
}

/// Samples in, estimates out. See the module docs.
pub struct Engine {
    front: CheckedFeatureStream,
    zscore: ZScore,
    classifier: Arc<dyn PosteriorClassifier>,
    filter: FilterStage,
    params: EngineParams,
    row: Vec<f64>,
    scratch: Vec<f64>,
    posterior: Vec<f64>,
    degraded_next: bool,
    last_reset: Option<ResetReason>,
    counters: EngineCounters,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine")
            .field("features", self.front.config())
            .field("n_classes", &self.classifier.n_classes())
            .field("checks", &self.front.counters())
            .field("counters", &self.counters)
            .finish()
    }
}

impl Engine {
    /// Checks that the parts fit together and plans every stage.
    pub fn new(
        features: FeatureConfig,
        zscore: ZScore,
        classifier: Arc<dyn PosteriorClassifier>,
        filter: BayesFilterParams,
        params: EngineParams,
    ) -> Result<Self, EngineError> {
        let front = CheckedFeatureStream::new(features, &params.checks)?;
        let dim = front.config().dim();
        let mismatch = |what, got, expected| {
            if got == expected {
                Ok(())
            } else {
                Err(EngineError::Mismatch {
                    what,
                    got,
                    expected,
                })
            }
        };
        zscore.validate()?;
        mismatch("normaliser dimension", zscore.dim(), dim)?;
        mismatch("classifier dimension", classifier.dim(), dim)?;
        mismatch("filter classes", filter.n_classes, classifier.n_classes())?;
        let filter = FilterStage::new(filter)?;
        Ok(Engine {
            row: vec![0.0; dim],
            scratch: vec![0.0; classifier.scratch_len()],
            posterior: vec![0.0; classifier.n_classes()],
            front,
            zscore,
            classifier,
            filter,
            params,
            degraded_next: false,
            last_reset: None,
            counters: EngineCounters::default(),
        })
    }

    /// The engine with the posterior calibration `calibration` in its
    /// filter stage ([`FilterStage::with_calibration`]; [`Engine::new`] uses
    /// the identity). The model file's map goes in here.
    ///
    /// # Errors
    ///
    /// [`EngineError::Filter`] for a temperature that is not finite and > 0.
    pub fn with_calibration(
        mut self,
        calibration: crate::calibration::TemperatureScaling,
    ) -> Result<Self, EngineError> {
        self.filter = FilterStage::with_calibration(*self.filter.params(), calibration)?;
        Ok(self)
    }

    /// Checks one sample and, if it is accepted, frames it; returns the
    /// estimate of the window it completes.
    ///
    /// # Errors
    ///
    /// A stage that failed on this window ([`EngineError`]); the stream may
    /// go on with the next sample.
    #[inline]
    pub fn push(&mut self, s: &RawSample) -> Result<EngineStep, EngineError> {
        let out = self.front.push(s)?;
        if let Verdict::Reject(fault) = out.verdict {
            return Ok(EngineStep::Rejected(fault));
        }
        self.counters.samples += 1;
        if let Some(reason) = out.reset {
            self.on_reset(reason);
        }
        if !out.window_ready {
            return Ok(EngineStep::Accepted);
        }
        self.row.copy_from_slice(self.front.features());
        self.zscore.transform_row(&mut self.row)?;
        self.classifier
            .posterior(&self.row, &mut self.scratch, &mut self.posterior)?;
        let tolerance = self.filter.params().sum_tolerance;
        let checked = Posterior::new(&self.posterior, self.posterior.len(), tolerance)?;
        let step = self.filter.step(checked)?;
        let mut posterior = [0.0; MAX_CLASSES];
        posterior[..self.posterior.len()].copy_from_slice(&self.posterior);
        // Both marks are taken only for a window that is produced, so a
        // failed window passes them on to the next one.
        let framer_degraded = std::mem::take(&mut self.degraded_next);
        let input_degraded = self.front.checker_mut().take_degraded();
        // A wheel model's window without a recent wheel reading: its wheel
        // columns were filled by the documented rule, so the estimate is
        // still made, but flagged.
        let wheel_stale = self.front.wheel_window().is_some_and(|w| w.is_stale());
        let degraded = framer_degraded || input_degraded || wheel_stale;
        let f = self.front.framer();
        self.counters.windows += 1;
        self.counters.degraded += u64::from(degraded);
        self.counters.wheel_stale += u64::from(wheel_stale);
        Ok(EngineStep::Window(Estimate {
            window_start_ns: f.window_start_ns(),
            window_end_ns: f.window_end_ns(),
            n_classes: step.n_classes,
            class: step.single_class,
            filtered_class: step.filtered_class,
            confidence: step.confidence(),
            posterior,
            filtered: step.filtered,
            window_size: step.window_size,
            msprt_switched: step.msprt_switched,
            degraded,
        }))
    }

    fn on_reset(&mut self, reason: ResetReason) {
        self.last_reset = Some(reason);
        self.degraded_next = true;
        let reset_filter = match reason {
            ResetReason::Gap { dt_ns, .. } => {
                self.counters.gaps += 1;
                dt_ns > self.params.filter_reset_after_ns
            }
            ResetReason::TimeRegression { .. } => {
                self.counters.time_regressions += 1;
                true
            }
            ResetReason::NonFinite { .. } => {
                self.counters.non_finite += 1;
                false
            }
            _ => true,
        };
        if reset_filter {
            self.filter.reset();
            self.counters.filter_resets += 1;
        }
    }

    /// Offers one wheel-service reading (any time between IMU samples; the
    /// streams are not synchronised). It is checked and kept for the wheel
    /// features of the windows it falls in (terrain-dsp's `wheel_features`:
    /// the readings inside the window, else the latest within the maximum
    /// age, else the window is stale and degraded). Readings are kept even
    /// for a model without wheel features (they are only counted then).
    /// Does not allocate.
    ///
    /// # Errors
    ///
    /// The [`WheelFault`] it was refused for; it is counted in
    /// [`Engine::wheel_counters`] and the IMU path is untouched.
    #[inline]
    pub fn push_wheel(&mut self, w: &WheelReading) -> Result<(), WheelFault> {
        self.front.push_wheel(w)
    }

    /// The wheel readings' counters.
    pub fn wheel_counters(&self) -> WheelCounters {
        self.front.wheel_counters()
    }

    /// Whether the model uses wheel features, so the input must carry
    /// wheel-service readings (without them every estimate is degraded).
    pub fn needs_wheel(&self) -> bool {
        self.front.config().needs_wheel()
    }

    /// Drops the partial window, the checks' clock and the filter's memory
    /// (a new source, a replayed file's start).
    pub fn reset(&mut self) {
        self.front.reset();
        self.filter.reset();
        self.degraded_next = false;
    }

    /// The most recent discontinuity, if any.
    pub fn last_reset(&self) -> Option<ResetReason> {
        self.last_reset
    }

    /// What the engine has counted so far.
    pub fn counters(&self) -> EngineCounters {
        self.counters
    }

    /// The sample checks' counters.
    pub fn check_counters(&self) -> SampleCounters {
        self.front.counters()
    }

    /// Whether the input is degraded right now: a rejected sample or rate
    /// drift since the last estimate.
    pub fn input_degraded(&self) -> bool {
        self.front.checker().degraded()
    }

    /// The feature configuration.
    pub fn features(&self) -> &FeatureConfig {
        self.front.config()
    }

    /// Features of the latest window (before normalisation).
    pub fn window_features(&self) -> &[f64] {
        self.front.features()
    }

    /// Number of classes.
    pub fn n_classes(&self) -> usize {
        self.classifier.n_classes()
    }
}
