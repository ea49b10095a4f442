//! [`Pipeline`]: the engine (sample checks included) behind the daemon's
//! message types, producing one `TerrainEstimate` per window. The live
//! daemon and `--replay` both run it, which is what makes a replay of a live
//! recording reproduce the live estimates exactly; the batch tools run the
//! same checks and framer ([`terrain_dsp::CheckedFeatureStream`]), so they
//! cut the same windows. Wheel-service readings ([`Pipeline::push_wheel`])
//! reach the engine by the rule of [`crate::wheel_merge`]. [`Pipeline::push`]
//! and [`Pipeline::push_wheel`] do not allocate.

use std::path::Path;

use terrain_dsp::{WheelCounters, WheelFault, WheelReading};
use terrain_filter::model::Model;
use terrain_filter::{Engine, EngineError, EngineParams, EngineStep, Estimate};
use terrain_msgs::{ImuSample, MAX_CLASSES, TerrainEstimate, WheelState};

use crate::config::IngestConfig;
use crate::error::Error;
use crate::ingest::{Fault, IngestCounters, check_options, raw_sample, wheel_reading};
use crate::wheel_merge::WheelMerge;

/// What one sample did.
#[derive(Debug)]
// Boxing the estimate would allocate once per window; it is moved, not stored.
#[allow(clippy::large_enum_variant)]
pub enum Step {
    /// Rejected by the checks (counted).
    Rejected(Fault),
    /// Accepted; no window completed.
    Accepted,
    /// Accepted and completed a window: its estimate (`latency_ns` 0; the
    /// publisher fills it in). The window's features are
    /// [`Pipeline::window_features`].
    Window(TerrainEstimate),
    /// Accepted, but the engine failed on it (counted; the stream goes on).
    EngineFailed(Box<EngineError>),
}

/// The engine with the daemon's message types; see the module docs.
pub struct Pipeline {
    engine: Engine,
    wheel: WheelMerge,
    /// The first wheel reading the engine refused: its time and why.
    first_wheel_fault: Option<(u64, WheelFault)>,
    model_id: u64,
    seq: u64,
    engine_errors: u64,
}

/// Gives `w` to the engine, keeping the first refusal.
fn give_wheel(engine: &mut Engine, first: &mut Option<(u64, WheelFault)>, w: &WheelReading) {
    if let Err(fault) = engine.push_wheel(w) {
        first.get_or_insert((w.timestamp_ns, fault));
    }
}

impl std::fmt::Debug for Pipeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pipeline")
            .field("model_id", &format_args!("{:016x}", self.model_id))
            .field("engine", &self.engine)
            .finish()
    }
}

impl Pipeline {
    /// Plans the pipeline of a loaded model; `path` names the model in errors.
    pub fn new(model: &Model, path: &Path, ingest: &IngestConfig) -> Result<Self, Error> {
        let k = model.class_names.len();
        if k > MAX_CLASSES {
            return Err(Error::Incompatible {
                path: path.to_path_buf(),
                detail: format!(
                    "the model has {k} classes; a TerrainEstimate carries at most {MAX_CLASSES}"
                ),
            });
        }
        let params = EngineParams {
            filter_reset_after_ns: (ingest.filter_reset_after_s * 1e9) as u64,
            checks: check_options(ingest),
        };
        let engine = model.engine(params).map_err(|e| Error::Engine {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
        Ok(Pipeline {
            engine,
            wheel: WheelMerge::new(),
            first_wheel_fault: None,
            model_id: model.id(),
            seq: 0,
            engine_errors: 0,
        })
    }

    /// Takes one wheel-service reading as it arrives; it reaches the engine
    /// before the first IMU sample not earlier than it ([`crate::wheel_merge`]).
    #[inline]
    pub fn push_wheel(&mut self, w: &WheelState) {
        let Pipeline {
            engine,
            wheel,
            first_wheel_fault,
            ..
        } = self;
        wheel.offer(&wheel_reading(w), |r| {
            give_wheel(engine, first_wheel_fault, r)
        });
    }

    /// Gives the engine every wheel reading still waiting (end of input).
    pub fn flush_wheels(&mut self) {
        let Pipeline {
            engine,
            wheel,
            first_wheel_fault,
            ..
        } = self;
        wheel.flush(|r| give_wheel(engine, first_wheel_fault, r));
    }

    /// The engine's wheel counters (readings given to it, kept, refused).
    pub fn wheel_counters(&self) -> WheelCounters {
        self.engine.wheel_counters()
    }

    /// The first wheel reading the engine refused: its timestamp and why.
    pub fn first_wheel_fault(&self) -> Option<(u64, WheelFault)> {
        self.first_wheel_fault
    }

    /// Checks one sample and feeds it to the engine (after the wheel
    /// readings due before it).
    #[inline]
    pub fn push(&mut self, s: &ImuSample) -> Step {
        let Pipeline {
            engine,
            wheel,
            first_wheel_fault,
            ..
        } = self;
        wheel.before_imu(s.timestamp_ns, |r| give_wheel(engine, first_wheel_fault, r));
        match self.engine.push(&raw_sample(s)) {
            Ok(EngineStep::Rejected(fault)) => Step::Rejected(fault),
            Ok(EngineStep::Accepted) => Step::Accepted,
            Ok(EngineStep::Window(e)) => {
                let out = to_message(&e, self.seq, self.model_id);
                self.seq += 1;
                Step::Window(out)
            }
            Err(e) => {
                self.engine_errors += 1;
                Step::EngineFailed(Box::new(e))
            }
        }
    }

    /// Features of the latest window, before normalisation (column order of
    /// the model's `features.column_names()`).
    pub fn window_features(&self) -> &[f64] {
        self.engine.window_features()
    }

    /// The checks' counters.
    pub fn counters(&self) -> IngestCounters {
        self.engine.check_counters()
    }

    /// Whether the input is degraded right now (faults since the last estimate).
    pub fn degraded_now(&self) -> bool {
        self.engine.input_degraded()
    }

    /// Engine failures so far.
    pub fn engine_errors(&self) -> u64 {
        self.engine_errors
    }

    /// The engine (its counters, features, classes).
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// The model id carried by every estimate.
    pub fn model_id(&self) -> u64 {
        self.model_id
    }

    /// Estimates produced so far.
    pub fn estimates(&self) -> u64 {
        self.seq
    }
}

/// The shared-memory message of an engine estimate.
pub fn to_message(e: &Estimate, seq: u64, model_id: u64) -> TerrainEstimate {
    let k = e.n_classes.min(MAX_CLASSES);
    let mut m = TerrainEstimate {
        window_start_ns: e.window_start_ns,
        window_end_ns: e.window_end_ns,
        seq,
        model_id,
        latency_ns: 0,
        n_classes: k as u32,
        class: e.class as u32,
        filtered_class: e.filtered_class as u32,
        window_size: u32::try_from(e.window_size).unwrap_or(u32::MAX),
        flags: 0,
        reserved: 0,
        confidence: e.confidence,
        posterior: [0.0; MAX_CLASSES],
        filtered: [0.0; MAX_CLASSES],
    };
    m.posterior[..k].copy_from_slice(&e.posterior[..k]);
    m.filtered[..k].copy_from_slice(&e.filtered[..k]);
    if e.msprt_switched {
        m.flags |= TerrainEstimate::MSPRT_SWITCHED;
    }
    if e.degraded {
        m.flags |= TerrainEstimate::DEGRADED;
    }
    m
}
