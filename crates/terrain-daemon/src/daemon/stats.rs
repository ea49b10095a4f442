//! Counters and per-interval percentiles of the daemon, and the `Status`
//! message built from them.

use hdrhistogram::Histogram;
use terrain_log::{RecorderStats, WheelStatus};
use terrain_msgs::Status;

use crate::error::Error;
use crate::pipeline::Pipeline;

/// Largest time a histogram records exactly, ns (10 s); longer ones saturate.
const HIST_MAX_NS: u64 = 10_000_000_000;

/// What the daemon counts beyond the pipeline and the recorder.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DaemonCounters {
    /// Estimates published.
    pub estimates_out: u64,
    /// Estimates published with the degraded flag.
    pub estimates_degraded: u64,
    /// Publish failures (estimates and status).
    pub fault_publish: u64,
    /// Receive failures on the IMU subscriber.
    pub fault_receive: u64,
    /// Most samples taken in one wake-up.
    pub ingest_batch_hwm: u64,
    /// Status messages published.
    pub status_seq: u64,
    /// Readings received on the wheel service.
    pub wheel_in: u64,
    /// Wheel readings missing according to `WheelState::seq` jumps.
    pub wheel_seq_lost: u64,
    /// Receive failures on the wheel subscriber.
    pub wheel_receive_faults: u64,
}

/// Per-interval histograms of the window processing time and the latency.
pub struct IntervalHistograms {
    window: Histogram<u64>,
    latency: Histogram<u64>,
}

impl std::fmt::Debug for IntervalHistograms {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IntervalHistograms")
            .field("windows", &self.window.len())
            .finish()
    }
}

impl IntervalHistograms {
    /// Allocates both histograms (1 ns .. 10 s, 3 significant digits) once.
    pub fn new() -> Result<Self, Error> {
        let h = || {
            Histogram::new_with_bounds(1, HIST_MAX_NS, 3).map_err(|e| Error::Internal {
                detail: format!("histogram: {e:?}"),
            })
        };
        Ok(IntervalHistograms {
            window: h()?,
            latency: h()?,
        })
    }

    /// Records one window. No allocation (values are within the bounds).
    #[inline]
    pub fn record(&mut self, window_ns: u64, latency_ns: u64) {
        self.window
            .saturating_record(window_ns.clamp(1, HIST_MAX_NS));
        self.latency
            .saturating_record(latency_ns.clamp(1, HIST_MAX_NS));
    }

    /// Windows recorded since the last reset.
    pub fn len(&self) -> u64 {
        self.window.len()
    }

    /// Whether nothing was recorded since the last reset.
    pub fn is_empty(&self) -> bool {
        self.window.is_empty()
    }

    /// Writes the percentiles into `s` (zeros when empty).
    pub fn fill(&self, s: &mut Status) {
        s.interval_windows = self.window.len();
        if self.window.is_empty() {
            return;
        }
        s.window_time_p50_ns = self.window.value_at_quantile(0.5);
        s.window_time_p99_ns = self.window.value_at_quantile(0.99);
        s.window_time_max_ns = self.window.max();
        s.latency_p50_ns = self.latency.value_at_quantile(0.5);
        s.latency_p99_ns = self.latency.value_at_quantile(0.99);
        s.latency_max_ns = self.latency.max();
    }

    /// Starts the next interval.
    pub fn reset(&mut self) {
        self.window.reset();
        self.latency.reset();
    }
}

/// Everything a `Status` is made of, at one moment.
pub struct StatusInputs<'a> {
    /// The pipeline.
    pub pipeline: &'a Pipeline,
    /// The daemon's counters.
    pub counters: &'a DaemonCounters,
    /// Recorder counters, when recording.
    pub recorder: Option<RecorderStats>,
    /// The interval's histograms.
    pub histograms: &'a IntervalHistograms,
    /// Wall clock, ns since the UNIX epoch.
    pub wall_ns: u64,
    /// Since daemon start, ns.
    pub uptime_ns: u64,
}

/// The wheel counters of the JSON status record and the daemon's report:
/// received and lost by the daemon, kept and refused by the engine.
pub fn wheel_status(pipeline: &Pipeline, counters: &DaemonCounters) -> WheelStatus {
    let w = pipeline.wheel_counters();
    WheelStatus {
        readings_in: counters.wheel_in,
        accepted: w.accepted,
        invalid: w.invalid,
        time_faults: w.time_faults,
        seq_lost: counters.wheel_seq_lost,
        receive_faults: counters.wheel_receive_faults,
    }
}

/// Builds the `Status` message.
pub fn build_status(i: &StatusInputs<'_>) -> Status {
    let p = i.pipeline.counters();
    let e = i.pipeline.engine().counters();
    let mut s = Status {
        timestamp_ns: i.wall_ns,
        seq: i.counters.status_seq,
        uptime_ns: i.uptime_ns,
        model_id: i.pipeline.model_id(),
        samples_in: p.samples_in,
        samples_accepted: p.accepted,
        windows: e.windows,
        estimates_out: i.counters.estimates_out,
        estimates_degraded: i.counters.estimates_degraded,
        fault_non_finite: p.non_finite,
        fault_time_backwards: p.time_backwards,
        fault_duplicate: p.duplicate,
        fault_gap: p.gap,
        fault_rate_drift: p.rate_drift,
        fault_invalid_flags: p.invalid_flags,
        fault_seq_lost: p.seq_lost,
        fault_publish: i.counters.fault_publish,
        framer_resets: e.gaps + e.time_regressions + e.non_finite,
        ingest_batch_hwm: i.counters.ingest_batch_hwm,
        ..Status::default()
    };
    if let Some(r) = i.recorder {
        s.fault_recorder_queue_full = r.queue_full;
        s.fault_recorder_write = r.write_errors;
        s.recorder_queue_hwm = r.high_water as u64;
        s.recorder_queue_capacity = r.capacity as u64;
        s.flags |= Status::RECORDING;
    }
    if i.pipeline.degraded_now() {
        s.flags |= Status::DEGRADED;
    }
    i.histograms.fill(&mut s);
    s
}
