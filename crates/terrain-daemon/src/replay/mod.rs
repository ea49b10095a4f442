//! `terraind --replay`: a recorded drive through the daemon's [`Pipeline`].
//!
//! Inputs: an IMU CSV file (DESIGN.md "CSV input"), one of our MCAP logs,
//! a rosbag2 MCAP file, or a rosbag2 bag directory (its `metadata.yaml`
//! `relative_file_paths`, in order, as one continuous stream). The IMU topic
//! is the one channel with schema `sensor_msgs/msg/Imu`, or `--topic`.
//! Samples reach the pipeline in log-time order, which for our logs is the
//! daemon's arrival order (see the crate docs), so replaying a live
//! recording with the same model reproduces the live estimates exactly.
//!
//! Wheel readings: `sensor_msgs/msg/JointState` on `/joint_states` (or the
//! one JointState topic, or `--wheel-topic`) of our logs and of rosbag2 bags
//! are read in the same pass, merged with the IMU by log time, and given to
//! the pipeline, which hands each to the engine before the first IMU sample
//! not earlier than it (`crate::wheel_merge`, the daemon's rule). A JointState
//! that is not a wheel reading (no joint or more than 4, arrays of other
//! lengths, neither velocity nor effort) is skipped and counted
//! ([`ReplayReport::bad_wheel_messages`], the first named in a warning); a
//! non-finite value is the engine's to refuse and count, and the first is
//! named (topic, message, field) in a warning.
//! A recording cut by a crash is read up to its last complete chunk, with a
//! warning in [`ReplayReport::warnings`].
//!
//! Outputs: `--out x.csv` (one row per window: `window_start_ns,
//! window_end_ns,class,filtered_class,confidence,p_<name>...,f_<name>...`,
//! classes by name), `--out x.mcap` (`/imu/data`, `/terrain/features`,
//! `/terrain/estimate`, at the input's log times), and always a
//! [`Timeline`] of filtered-class segments. `--publish` also sends every
//! estimate (and a status per second) on iceoryx2 like the daemon.
//!
//! Labels: when the input carries terrain labels — a CSV label column
//! (`terrain` or `label`), a BorealTC run (`<dir>/<CLASS>/imu_XX.csv` listed
//! in `<dir>/runs.csv`), or `/terrain/label` records in our MCAP logs — the
//! report has [`ReplayCoherence`]: the average per-class TPR and the
//! coherence measures of `terrain_eval::metrics::Coherence` (changes and
//! segments against the true ones, short wrong windows, detection delay),
//! for the filtered class and for the single observation. The true class of
//! a window is the majority label (ALGORITHMS.md A4) of the input samples
//! whose timestamps lie in `[window_start_ns, window_end_ns]`; windows
//! without one are left out, and label names the model does not know are
//! unlabelled (with a warning).
//!
//! Speed: as fast as possible unless [`ReplayJob::rate`] is set (1.0 = the
//! recorded pace, by sample timestamps).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use terrain_eval::output_file::{OutputFile, Overwrite, check_output, rename_onto};
use terrain_filter::model::Model;
use terrain_log::{
    LABEL_TOPIC, LabelRecord, LogError, LogReader, LogWriter, ReadOptions, SensorRecord,
    WheelRecord, log_files,
};
use terrain_msgs::{ImuSample, Status, TerrainEstimate, WheelState};

mod coherence;
mod csv_input;
mod timeline;

pub use self::coherence::ReplayCoherence;
use self::coherence::Truth;
pub use self::timeline::{Segment, Timeline};
use crate::config::{Compression, IngestConfig, ServiceLimits, ServiceNames};
use crate::daemon::{DaemonCounters, IntervalHistograms};
use crate::error::Error;
use crate::ingest::IngestCounters;
use crate::pipeline::{Pipeline, Step};
use crate::recording::{RecordContext, wheel_record_of, wheel_state_of};
use crate::services::{self, ModelAttributes, NotifyingPublisher};

/// Where estimates go besides the timeline.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReplayOutput {
    /// Only the timeline.
    None,
    /// The estimate CSV.
    Csv(PathBuf),
    /// An MCAP log (IMU, features, estimates).
    Mcap(PathBuf),
}

impl ReplayOutput {
    /// The output for `--out PATH` by its extension (`.csv`, `.mcap`).
    pub fn from_path(path: &Path) -> Result<Self, Error> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("csv") => Ok(ReplayOutput::Csv(path.to_path_buf())),
            Some(e) if e.eq_ignore_ascii_case("mcap") => Ok(ReplayOutput::Mcap(path.to_path_buf())),
            _ => Err(Error::Config {
                field: "out",
                reason: format!(
                    "{}: the output must end in .csv (estimates) or .mcap (log)",
                    path.display()
                ),
            }),
        }
    }
}

/// Publishing estimates while replaying.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PublishTarget {
    /// Service names.
    pub names: ServiceNames,
    /// Service limits.
    pub limits: ServiceLimits,
}

/// A validated replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayJob {
    /// CSV file, MCAP file or rosbag2 directory.
    pub input: PathBuf,
    /// Model file.
    pub model: PathBuf,
    /// Output.
    pub output: ReplayOutput,
    /// IMU topic (MCAP inputs); `None`: the one with the Imu schema.
    pub topic: Option<String>,
    /// Wheel topic (MCAP inputs); `None`: `/joint_states`, or the one with
    /// the JointState schema, or none.
    pub wheel_topic: Option<String>,
    /// Pace: `None` as fast as possible, `Some(r)` r × the recorded pace.
    pub rate: Option<f64>,
    /// Publish on iceoryx2 too.
    pub publish: Option<PublishTarget>,
    /// Sample checks (as the daemon's).
    pub ingest: IngestConfig,
    /// Chunk compression of an MCAP output.
    pub compression: Compression,
    /// Whether an existing output is replaced (`--force`); an output that is
    /// the input is refused always.
    pub overwrite: Overwrite,
}

impl ReplayJob {
    /// The slowest pace, × the recorded one (docs/limits.md).
    pub const MIN_RATE: f64 = 1e-3;
    /// The fastest pace, × the recorded one (beyond it, replay runs as fast as
    /// it can anyway).
    pub const MAX_RATE: f64 = 1e6;

    /// A replay of `input` with `model`, defaults elsewhere.
    pub fn new(input: impl Into<PathBuf>, model: impl Into<PathBuf>) -> Self {
        ReplayJob {
            input: input.into(),
            model: model.into(),
            output: ReplayOutput::None,
            topic: None,
            wheel_topic: None,
            rate: None,
            publish: None,
            ingest: IngestConfig::default(),
            compression: Compression::Zstd,
            overwrite: Overwrite::Refuse,
        }
    }

    /// Checks the values that are not checked elsewhere.
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(r) = self.rate
            && !(r.is_finite() && (Self::MIN_RATE..=Self::MAX_RATE).contains(&r))
        {
            return Err(Error::Config {
                field: "rate",
                reason: format!(
                    "{r:?} must be between {} and {} (1.0 = recorded pace)",
                    Self::MIN_RATE,
                    Self::MAX_RATE
                ),
            });
        }
        Ok(())
    }
}

/// What a replay did.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayReport {
    /// Files read, in order.
    pub inputs: Vec<PathBuf>,
    /// The IMU topic (MCAP inputs).
    pub topic: Option<String>,
    /// The model id.
    pub model_id: u64,
    /// IMU messages read (decodable ones).
    pub samples: u64,
    /// Estimates produced.
    pub windows: u64,
    /// Degraded estimates.
    pub degraded: u64,
    /// Sample-check counters.
    pub ingest: IngestCounters,
    /// Engine failures.
    pub engine_errors: u64,
    /// IMU messages that did not decode (skipped).
    pub bad_messages: u64,
    /// The wheel topic read (MCAP inputs with one).
    pub wheel_topic: Option<String>,
    /// Wheel readings read (decodable JointState messages).
    pub wheel_readings: u64,
    /// JointState messages that did not decode or are not wheel readings (skipped).
    pub bad_wheel_messages: u64,
    /// The engine's wheel counters (readings given to it, kept, refused).
    pub wheel: terrain_dsp::WheelCounters,
    /// Warnings: truncated files, the first undecodable message, inputs
    /// that gave no window.
    pub warnings: Vec<String>,
    /// Files written (the output).
    pub outputs: Vec<PathBuf>,
    /// Wall time of the replay.
    pub elapsed: Duration,
    /// The terrain timeline.
    pub timeline: Timeline,
    /// TPR and coherence against the input's labels, when it has labels.
    pub coherence: Option<ReplayCoherence>,
}

impl ReplayReport {
    /// Samples per second of wall time.
    pub fn samples_per_second(&self) -> f64 {
        self.samples as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }
}

enum Sink {
    None,
    Csv(OutputFile, PathBuf),
    Mcap(Box<McapSink>),
}

struct McapSink {
    writer: LogWriter,
    ctx: RecordContext,
    path: PathBuf,
}

struct Publisher {
    estimates: NotifyingPublisher<TerrainEstimate>,
    status: NotifyingPublisher<Status>,
    next_status: Instant,
    counters: DaemonCounters,
    histograms: IntervalHistograms,
    started: Instant,
    // Keeps the services alive.
    _node: iceoryx2::node::Node<services::Ipc>,
}

struct Run<'a> {
    job: &'a ReplayJob,
    pipeline: Pipeline,
    class_names: Vec<String>,
    sink: Sink,
    publisher: Option<Publisher>,
    report: ReplayReport,
    pace: Option<(Instant, u64)>,
    last_t: u64,
    stop: Option<&'a AtomicBool>,
    seq: u64,
    wheel_seq: u64,
    /// A non-finite wheel value was named in a warning already.
    wheel_non_finite_named: bool,
    /// The first undecodable message, for the error when none decodes.
    first_bad: Option<String>,
    /// The labels, when the input has them.
    truth: Option<Truth>,
}

fn io_err<'p>(path: &'p Path, op: &'static str) -> impl Fn(std::io::Error) -> Error + 'p {
    move |error| Error::Io {
        path: path.to_path_buf(),
        op,
        error,
    }
}

/// Whether `path` is an MCAP input (a directory, `.mcap`, or the MCAP magic).
fn is_mcap(path: &Path) -> bool {
    path.is_dir() || terrain_log::is_mcap_file(path)
}

/// Runs `job`; `stop` (a signal flag) ends it early but cleanly.
pub fn run(job: &ReplayJob, stop: Option<&AtomicBool>) -> Result<ReplayReport, Error> {
    job.validate()?;
    let model = Model::load(&job.model)?;
    let pipeline = Pipeline::new(&model, &job.model, &job.ingest)?;
    let class_names = model.class_names.clone();
    let sink = match &job.output {
        ReplayOutput::None => Sink::None,
        ReplayOutput::Csv(path) => {
            let mut w = OutputFile::create(path, job.overwrite, &[&job.input, &job.model])?;
            write_csv_header(&mut w, &class_names).map_err(io_err(path, "write"))?;
            Sink::Csv(w, path.clone())
        }
        ReplayOutput::Mcap(path) => Sink::Mcap(Box::new(McapSink {
            writer: {
                check_output(path, job.overwrite, &[&job.input, &job.model])?;
                mcap_writer(path, job.compression)?
            },
            ctx: RecordContext::new(class_names.clone(), model.features.column_names()),
            path: path.clone(),
        })),
    };
    let publisher = match &job.publish {
        None => None,
        Some(t) => Some(open_publisher(t, &model)?),
    };
    let started = Instant::now();
    let mut run = Run {
        job,
        report: ReplayReport {
            inputs: Vec::new(),
            topic: None,
            model_id: pipeline.model_id(),
            samples: 0,
            windows: 0,
            degraded: 0,
            ingest: IngestCounters::default(),
            engine_errors: 0,
            bad_messages: 0,
            wheel_topic: None,
            wheel_readings: 0,
            bad_wheel_messages: 0,
            wheel: terrain_dsp::WheelCounters::default(),
            warnings: Vec::new(),
            outputs: Vec::new(),
            elapsed: Duration::ZERO,
            timeline: Timeline {
                class_names: class_names.clone(),
                ..Timeline::default()
            },
            coherence: None,
        },
        pipeline,
        class_names,
        sink,
        publisher,
        pace: None,
        last_t: 0,
        stop,
        seq: 0,
        wheel_seq: 0,
        wheel_non_finite_named: false,
        first_bad: None,
        truth: None,
    };
    if is_mcap(&job.input) {
        run.read_mcap(model.features.needs_wheel())?;
        if model.features.needs_wheel() && run.report.wheel_readings == 0 {
            // Our logs always carry the channel, so an empty one passes the
            // refusal above; the estimates are then all stale.
            run.report.warnings.push(
                "the model uses wheel features but the log's JointState topic has no \
                 message: every estimate is degraded (stale wheel data)"
                    .to_string(),
            );
        }
        run.some_message_decoded()?;
    } else {
        run.read_csv(&model)?;
    }
    run.finish(started)
}

impl Run<'_> {
    fn stopped(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
    }

    fn read_mcap(&mut self, needs_wheel: bool) -> Result<(), Error> {
        let files = log_files(&self.job.input)?;
        if files.is_empty() {
            return Err(Error::Incompatible {
                path: self.job.input.clone(),
                detail: "no MCAP file in this directory (and no metadata.yaml naming one)"
                    .to_string(),
            });
        }
        let options = ReadOptions {
            allow_truncated: true,
            ..ReadOptions::default()
        };
        for file in files {
            if self.stopped() {
                break;
            }
            let reader = LogReader::open(&file, &options)?;
            if let Some(t) = reader.truncation() {
                self.report
                    .warnings
                    .push(format!("reading the complete chunks only: {t}"));
            }
            let topic = reader.imu_channel(self.job.topic.as_deref())?.topic.clone();
            if reader.channel(LABEL_TOPIC).is_some() {
                let truth = self.truth.get_or_insert_with(Truth::default);
                for r in reader.records::<LabelRecord>()? {
                    let (_, label) = r?;
                    let class = truth.class_of(&self.class_names, &label.label);
                    truth.spans.push((label.start_ns, label.end_ns, class));
                }
            }
            self.report.inputs.push(file.clone());
            self.report.topic.get_or_insert_with(|| topic.clone());
            let wheel_topic = reader
                .wheel_channel(self.job.wheel_topic.as_deref())?
                .map(|c| c.topic.clone());
            if let Some(w) = &wheel_topic {
                self.report.wheel_topic.get_or_insert_with(|| w.clone());
            } else if needs_wheel {
                return Err(Error::Incompatible {
                    path: file.clone(),
                    detail: "the model uses wheel features (wheel.*) but this log has no \
                             sensor_msgs/msg/JointState topic (/joint_states); replay it with \
                             an IMU-only model"
                        .to_string(),
                });
            }
            let stream = reader.sensors(Some(&topic), wheel_topic.as_deref())?;
            for (n, record) in stream.enumerate() {
                if (n + 1).is_multiple_of(4096) && self.stopped() {
                    break;
                }
                match record {
                    Ok(SensorRecord::Imu(r)) => {
                        let mut flags = 0;
                        if r.accel_valid {
                            flags |= ImuSample::ACCEL_VALID;
                        }
                        if r.gyro_valid {
                            flags |= ImuSample::GYRO_VALID;
                        }
                        let s = ImuSample {
                            timestamp_ns: r.timestamp_ns,
                            seq: self.seq,
                            accel: r.accel,
                            gyro: r.gyro,
                            flags,
                            reserved: 0,
                        };
                        if let Some(truth) = self.truth.as_mut() {
                            truth.samples.push((r.timestamp_ns, None));
                        }
                        self.sample(&s, r.log_time_ns)?;
                    }
                    Ok(SensorRecord::Wheel(w)) => self.wheel(&w, wheel_topic.as_deref())?,
                    // One message that does not decode: skipped and counted.
                    Err(
                        e @ (LogError::Cdr { .. }
                        | LogError::BadStamp { .. }
                        | LogError::Wheel { .. }),
                    ) => {
                        let on_imu = match &e {
                            LogError::Cdr { topic: t, .. }
                            | LogError::BadStamp { topic: t, .. } => *t == topic,
                            _ => false,
                        };
                        if on_imu {
                            self.bad_message(e.to_string());
                        } else {
                            self.bad_wheel_message(e.to_string());
                        }
                    }
                    // Damage to the file ends it.
                    Err(e) => return Err(e.into()),
                }
            }
        }
        self.pipeline.flush_wheels();
        Ok(())
    }

    /// One wheel reading: to the MCAP output and the pipeline.
    fn wheel(&mut self, r: &WheelRecord, topic: Option<&str>) -> Result<(), Error> {
        self.report.wheel_readings += 1;
        if !self.wheel_non_finite_named {
            let n = (r.n_wheels as usize).min(r.velocity.len());
            let bad = [
                ("velocity", r.velocity_valid, &r.velocity),
                ("effort", r.effort_valid, &r.effort),
            ]
            .into_iter()
            .filter(|(_, valid, _)| *valid)
            .find_map(|(field, _, v)| {
                v[..n]
                    .iter()
                    .position(|x| !x.is_finite())
                    .map(|i| (field, i, v[i]))
            });
            if let Some((field, i, v)) = bad {
                self.wheel_non_finite_named = true;
                self.report.warnings.push(format!(
                    "wheel reading {} on topic {}, log time {} ns: {field}[{i}] is {v}; the engine refuses such readings (counted)",
                    self.report.wheel_readings,
                    topic.unwrap_or("?"),
                    r.log_time_ns
                ));
            }
        }
        let s: WheelState = wheel_state_of(r, self.wheel_seq);
        self.wheel_seq += 1;
        if let Sink::Mcap(m) = &mut self.sink {
            m.writer
                .write_wheel_reading(&wheel_record_of(&s, r.log_time_ns))?;
        }
        self.pipeline.push_wheel(&s);
        Ok(())
    }

    fn bad_wheel_message(&mut self, text: String) {
        if self.report.bad_wheel_messages == 0 {
            self.report.warnings.push(format!(
                "skipped a JointState message that is not a wheel reading: {text}"
            ));
        }
        self.report.bad_wheel_messages += 1;
    }

    fn bad_message(&mut self, text: String) {
        if self.report.bad_messages == 0 {
            self.report.warnings.push(format!(
                "skipped an IMU message that does not decode: {text}"
            ));
            self.first_bad = Some(text);
        }
        self.report.bad_messages += 1;
    }

    /// An input whose IMU messages all fail to decode replayed nothing: an
    /// error, not a success with a warning (#15).
    fn some_message_decoded(&self) -> Result<(), Error> {
        if self.report.samples > 0 || self.report.bad_messages == 0 {
            return Ok(());
        }
        Err(Error::Incompatible {
            path: self.job.input.clone(),
            detail: format!(
                "none of the {} IMU messages on topic {} decodes, nothing was replayed; the first: {}",
                self.report.bad_messages,
                self.report.topic.as_deref().unwrap_or("?"),
                self.first_bad.as_deref().unwrap_or("?")
            ),
        })
    }

    fn pace(&mut self, t: u64) -> Result<(), Error> {
        let Some(rate) = self.job.rate else {
            return Ok(());
        };
        let now = Instant::now();
        let (t0_wall, t0) = match self.pace {
            Some(p) if t >= self.last_t => p,
            _ => {
                self.pace = Some((now, t));
                (now, t)
            }
        };
        self.last_t = t;
        let due = due_at(t0_wall, t.saturating_sub(t0), rate)?;
        while !self.stopped() {
            let now = Instant::now();
            if now >= due {
                break;
            }
            std::thread::sleep((due - now).min(Duration::from_millis(100)));
        }
        Ok(())
    }

    #[inline]
    fn sample(&mut self, s: &ImuSample, log_time_ns: u64) -> Result<(), Error> {
        self.seq += 1;
        self.report.samples += 1;
        if self.report.samples == 1 {
            self.report.timeline.origin_ns = s.timestamp_ns;
        }
        self.pace(s.timestamp_ns)?;
        let received = Instant::now();
        if let Sink::Mcap(m) = &mut self.sink {
            m.ctx.write_imu(&mut m.writer, log_time_ns, s)?;
        }
        let mut estimate = match self.pipeline.push(s) {
            Step::Window(e) => e,
            Step::Accepted | Step::Rejected(_) | Step::EngineFailed(_) => {
                self.publish_status_if_due();
                return Ok(());
            }
        };
        self.report.windows += 1;
        self.report.degraded += u64::from(estimate.degraded());
        self.report.timeline.add(&estimate);
        if let Some(t) = self.truth.as_mut() {
            t.windows.push((
                estimate.window_start_ns,
                estimate.window_end_ns,
                estimate.class,
                estimate.filtered_class,
            ));
        }
        match &mut self.sink {
            Sink::None => {}
            Sink::Csv(w, path) => {
                write_csv_row(w, &self.class_names, &estimate).map_err(io_err(path, "write"))?;
            }
            Sink::Mcap(m) => {
                m.ctx.write_features_values(
                    &mut m.writer,
                    log_time_ns,
                    estimate.window_start_ns,
                    estimate.window_end_ns,
                    self.pipeline.window_features(),
                )?;
                let record = m.ctx.estimate_record(&estimate);
                m.writer.write_record(log_time_ns, &record)?;
            }
        }
        if let Some(p) = self.publisher.as_mut() {
            let done = Instant::now();
            estimate.latency_ns =
                u64::try_from(done.duration_since(received).as_nanos()).unwrap_or(u64::MAX);
            match p.estimates.publish(estimate, true) {
                Ok(_) => p.counters.estimates_out += 1,
                Err(_) => p.counters.fault_publish += 1,
            }
            p.counters.estimates_degraded += u64::from(estimate.degraded());
            p.histograms
                .record(estimate.latency_ns, estimate.latency_ns);
            self.publish_status_if_due();
        }
        Ok(())
    }

    fn publish_status_if_due(&mut self) {
        let Some(p) = self.publisher.as_mut() else {
            return;
        };
        let now = Instant::now();
        if now < p.next_status {
            return;
        }
        p.next_status = now + Duration::from_secs(1);
        publish_status(p, &self.pipeline, now);
    }

    fn finish(mut self, started: Instant) -> Result<ReplayReport, Error> {
        match std::mem::replace(&mut self.sink, Sink::None) {
            Sink::None => {}
            Sink::Csv(w, path) => {
                w.commit()?;
                self.report.outputs.push(path);
            }
            Sink::Mcap(m) => {
                let McapSink { writer, path, .. } = *m;
                let files = writer.finish()?;
                // One file (rotation is off): give it the requested name.
                if let Some(first) = files.first() {
                    rename_onto(first, &path, self.job.overwrite)?;
                    self.report.outputs.push(path);
                }
            }
        }
        if let Some(p) = self.publisher.as_mut() {
            publish_status(p, &self.pipeline, Instant::now());
        }
        self.report.ingest = self.pipeline.counters();
        self.report.engine_errors = self.pipeline.engine_errors();
        self.report.wheel = self.pipeline.wheel_counters();
        let w = self.report.wheel;
        if let Some((t, fault)) = self.pipeline.first_wheel_fault() {
            self.report.warnings.push(format!(
                "the engine refused {} of {} wheel readings; the first, at {t} ns: {fault}",
                w.invalid + w.time_faults,
                w.readings_in
            ));
        }
        if self.report.windows == 0 && self.report.samples > 0 {
            let c = self.report.ingest;
            self.report.warnings.push(format!(
                "no complete window from {} samples ({} accepted, {} gaps, {} rejected): too short, or a sample rate other than the model's ({} Hz)?",
                self.report.samples,
                c.accepted,
                c.gap,
                c.samples_in - c.accepted,
                1e9 / self.pipeline_period_ns()
            ));
        }
        if let Some(truth) = self.truth.take() {
            if !truth.unknown.is_empty() {
                self.report.warnings.push(format!(
                    "labels that are not classes of the model (their samples count as unlabelled): {}",
                    truth.unknown.join(", ")
                ));
            }
            let k = self.class_names.len();
            match truth.measure(k, self.report.timeline.origin_ns) {
                Ok(c) => self.report.coherence = Some(c),
                Err(w) if self.report.windows > 0 => self.report.warnings.push(w),
                Err(_) => {}
            }
        }
        self.report.elapsed = started.elapsed();
        Ok(self.report)
    }

    fn pipeline_period_ns(&self) -> f64 {
        1e9 / self.pipeline.engine().features().sample_rate_hz
    }
}

/// When a sample `dt_ns` after the first (sent at `t0_wall`) is due at
/// `rate` × the recorded pace. Checked: with the rate validated no real
/// recording gets near the limits, but a duration or instant out of range is
/// an error, not a panic (#15: `--rate 1e-300`, `--rate 1e-21`).
fn due_at(t0_wall: Instant, dt_ns: u64, rate: f64) -> Result<Instant, Error> {
    let secs = dt_ns as f64 / 1e9 / rate;
    Duration::try_from_secs_f64(secs)
        .ok()
        .and_then(|d| t0_wall.checked_add(d))
        .ok_or_else(|| Error::Config {
            field: "rate",
            reason: format!(
                "at {rate:?} × the recorded pace, the sample {dt_ns} ns after the first is due in {secs:?} s, more than the clock can represent"
            ),
        })
}

fn publish_status(p: &mut Publisher, pipeline: &Pipeline, now: Instant) {
    let wall = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    let status = crate::daemon::status_of(
        pipeline,
        &p.counters,
        &p.histograms,
        wall,
        u64::try_from(now.duration_since(p.started).as_nanos()).unwrap_or(u64::MAX),
    );
    p.counters.status_seq += 1;
    p.histograms.reset();
    if p.status.publish(status, true).is_err() {
        p.counters.fault_publish += 1;
    }
}

fn open_publisher(t: &PublishTarget, model: &Model) -> Result<Publisher, Error> {
    let node = services::node(&format!("terraind-replay-{}", std::process::id()))?;
    services::cleanup_dead_nodes(&node);
    let attributes = ModelAttributes {
        model_id: model.id(),
        class_names: model.class_names.clone(),
    };
    let es = services::estimate_service(&node, &t.names.estimate, &t.limits, &attributes)?;
    let ee = services::event_service(&node, &t.names.estimate_event, &t.limits)?;
    let ss = services::status_service(&node, &t.names.status, &t.limits)?;
    let se = services::event_service(&node, &t.names.status_event, &t.limits)?;
    let now = Instant::now();
    Ok(Publisher {
        estimates: NotifyingPublisher::new(&es, &ee, &t.names.estimate)?,
        status: NotifyingPublisher::new(&ss, &se, &t.names.status)?,
        next_status: now + Duration::from_secs(1),
        counters: DaemonCounters::default(),
        histograms: IntervalHistograms::new()?,
        started: now,
        _node: node,
    })
}

/// A writer for `path`: one file (no rotation) in its directory, renamed to
/// `path` when finished.
fn mcap_writer(path: &Path, compression: Compression) -> Result<LogWriter, Error> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .unwrap_or("replay");
    let params = terrain_log::LogWriterParams {
        dir,
        prefix: format!(".{stem}.partial"),
        rotate_bytes: None,
        rotate_after: None,
        compression: compression.into(),
        ..terrain_log::LogWriterParams::default()
    };
    Ok(LogWriter::create(params)?)
}

/// Writes the header of the estimate CSV.
pub fn write_csv_header(w: &mut impl Write, class_names: &[String]) -> std::io::Result<()> {
    w.write_all(b"window_start_ns,window_end_ns,class,filtered_class,confidence")?;
    for n in class_names {
        write!(w, ",p_{n}")?;
    }
    for n in class_names {
        write!(w, ",f_{n}")?;
    }
    w.write_all(b"\n")
}

/// Writes one row of the estimate CSV (floats in shortest round-trip form).
pub fn write_csv_row(
    w: &mut impl Write,
    class_names: &[String],
    e: &TerrainEstimate,
) -> std::io::Result<()> {
    let name = |i: u32| class_names.get(i as usize).map_or("?", String::as_str);
    write!(
        w,
        "{},{},{},{},{}",
        e.window_start_ns,
        e.window_end_ns,
        name(e.class),
        name(e.filtered_class),
        e.confidence
    )?;
    for p in e.posterior() {
        write!(w, ",{p}")?;
    }
    for p in e.filtered() {
        write!(w, ",{p}")?;
    }
    w.write_all(b"\n")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn rate_is_validated_to_its_range() {
        let job = |rate| ReplayJob {
            rate,
            ..ReplayJob::new("in.csv", "m.json")
        };
        for ok in [
            None,
            Some(ReplayJob::MIN_RATE),
            Some(1.0),
            Some(ReplayJob::MAX_RATE),
        ] {
            assert!(job(ok).validate().is_ok(), "{ok:?}");
        }
        // The fuzz campaign's rates (issue #15 row 4) and the edges.
        for bad in [
            1e-300,
            1e-21,
            ReplayJob::MIN_RATE * 0.999,
            ReplayJob::MAX_RATE * 1.001,
            0.0,
            -1.0,
            f64::NAN,
            f64::INFINITY,
        ] {
            match job(Some(bad)).validate() {
                Err(Error::Config { field, reason }) => {
                    assert_eq!(field, "rate");
                    assert!(reason.contains("between 0.001 and 1000000"), "{reason}");
                }
                other => panic!("{bad} gave {other:?}"),
            }
        }
    }

    #[test]
    fn due_times_are_checked() {
        let now = Instant::now();
        let d = due_at(now, 2_000_000_000, 2.0).unwrap();
        assert_eq!(d - now, Duration::from_secs(1));
        assert_eq!(due_at(now, 0, ReplayJob::MIN_RATE).unwrap(), now);
        // The longest time span a u64 clock holds, at the slowest rate: fine.
        assert!(due_at(now, u64::MAX, ReplayJob::MIN_RATE).is_ok());
        // Beyond Duration (from_secs_f64 panicked) and beyond Instant
        // (the addition overflowed): errors naming the rate.
        for (dt, rate) in [(1_000_000_000, 1e-300), (1_000_000_000, 1e-19)] {
            match due_at(now, dt, rate) {
                Err(Error::Config { field: "rate", .. }) => {}
                other => panic!("{dt} ns at {rate} gave {other:?}"),
            }
        }
    }
}
