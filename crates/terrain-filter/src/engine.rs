//! The engine: one type that turns IMU readings into terrain estimates,
//! framer → features → z-score → classifier posterior → Bayes filter + MSPRT.
//!
//! The live daemon, `--replay`, training's threshold selection and `eval` all
//! run this same type, so a replay of a recorded drive reproduces the live
//! estimates exactly (DESIGN.md). After construction, [`Engine::push`] does not
//! allocate and takes no lock.
//!
//! Discontinuities: a gap, a time regression or a non-finite sample resets the
//! framer (a window never spans one), and the first estimate after it is marked
//! `degraded`. A gap longer than [`EngineParams::filter_reset_after_ns`] or a
//! time regression also resets the Bayes filter, because the terrain may have
//! changed while no data came; a short gap keeps the filter's memory.

use std::sync::Arc;

use terrain_dsp::{DspError, FeatureConfig, FeatureStream, ImuReading, ResetReason, ZScore};
use thiserror::Error;

use crate::bayes_filter::{BayesFilterParams, FilterError, MAX_CLASSES, PosteriorBayesFilter};
use crate::classifier::PosteriorClassifier;
use crate::error::ClassifierError;

/// Engine options beyond the model; see [`EngineParams::default`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EngineParams {
    /// A gap longer than this (ns) also resets the Bayes filter (default 5 s).
    pub filter_reset_after_ns: u64,
}

impl Default for EngineParams {
    fn default() -> Self {
        EngineParams {
            filter_reset_after_ns: 5_000_000_000,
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
    /// Whether the input was discontinuous just before this window.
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

/// Counters of what the engine has seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EngineCounters {
    /// Readings pushed.
    pub samples: u64,
    /// Estimates produced.
    pub windows: u64,
    /// Framer resets by a gap.
    pub gaps: u64,
    /// Framer resets by a time that did not increase.
    pub time_regressions: u64,
    /// Readings dropped for a non-finite framed value.
    pub non_finite: u64,
    /// Bayes-filter resets.
    pub filter_resets: u64,
    /// Estimates flagged degraded.
    pub degraded: u64,
}

/// Samples in, estimates out. See the module docs.
pub struct Engine {
    stream: FeatureStream,
    zscore: ZScore,
    classifier: Arc<dyn PosteriorClassifier>,
    filter: PosteriorBayesFilter,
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
            .field("features", self.stream.config())
            .field("n_classes", &self.classifier.n_classes())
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
        let stream = FeatureStream::new(features)?;
        let dim = stream.config().dim();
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
        let filter = PosteriorBayesFilter::new(filter)?;
        Ok(Engine {
            row: vec![0.0; dim],
            scratch: vec![0.0; classifier.scratch_len()],
            posterior: vec![0.0; classifier.n_classes()],
            stream,
            zscore,
            classifier,
            filter,
            params,
            degraded_next: false,
            last_reset: None,
            counters: EngineCounters::default(),
        })
    }

    /// Adds one reading; returns the estimate of the window it completes.
    pub fn push(&mut self, r: &ImuReading) -> Result<Option<Estimate>, EngineError> {
        self.counters.samples += 1;
        let out = self.stream.push(r)?;
        if let Some(reason) = out.reset {
            self.on_reset(reason);
        }
        if !out.window_ready {
            return Ok(None);
        }
        self.row.copy_from_slice(self.stream.features());
        self.zscore.transform_row(&mut self.row)?;
        self.classifier
            .posterior(&self.row, &mut self.scratch, &mut self.posterior)?;
        let step = self.filter.step(&self.posterior)?;
        let f = self.stream.framer();
        let mut posterior = [0.0; MAX_CLASSES];
        posterior[..self.posterior.len()].copy_from_slice(&self.posterior);
        let degraded = std::mem::take(&mut self.degraded_next);
        self.counters.windows += 1;
        self.counters.degraded += u64::from(degraded);
        Ok(Some(Estimate {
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

    /// Drops the partial window and the filter's memory (a new source, a
    /// replayed file's start).
    pub fn reset(&mut self) {
        self.stream.framer_mut().reset();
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

    /// The feature configuration.
    pub fn features(&self) -> &FeatureConfig {
        self.stream.config()
    }

    /// Features of the latest window (before normalisation).
    pub fn window_features(&self) -> &[f64] {
        self.stream.features()
    }

    /// Number of classes.
    pub fn n_classes(&self) -> usize {
        self.classifier.n_classes()
    }
}
