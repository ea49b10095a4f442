//! [`Daemon`]: IMU samples in over iceoryx2, checks and engine
//! ([`Pipeline`]), one `TerrainEstimate` per window out, `Status` every
//! [`Config::status_period_ms`], everything recorded through
//! `terrain_log::Recorder`.
//!
//! One thread does ingest, engine and publishing; the recorder's writer runs
//! on its own thread behind a bounded SPSC queue. In steady state the
//! per-sample and per-window path allocates nothing and takes no lock: the
//! sample is copied out of shared memory, checked, framed; a window's
//! estimate is written into a loaned shared-memory sample; the recorder gets
//! fixed-size items (a full queue drops and counts the item, never waits).
//! The status tick (1 Hz) may allocate (dead-node cleanup, fault logs).
//!
//! Publishing never blocks: see [`crate::services`]. Signals: the caller
//! passes a stop flag (see [`stop_flag_on_signals`]); iceoryx2's own signal
//! handling is disabled on every node and WaitSet, so SIGINT/SIGTERM only set
//! the flag and interrupt a WaitSet wait, which the loop treats as "check the
//! flag". On stop the daemon drains what the subscriber still holds,
//! publishes a last status, and finishes the recording (summary and index).
//!
//! **Wheel service.** When [`crate::config::subscribe_wheel`] says so, the
//! daemon also subscribes to `terrain/wheel` (`WheelState`). On every
//! wake-up, before the IMU samples, it takes what the wheel subscriber holds
//! (at most [`MAX_WHEEL_BATCH`]) without blocking: each reading is counted
//! (and its `seq` checked), recorded on `/joint_states`, and given to the
//! pipeline, which hands it to the engine before the first IMU sample later
//! than it. A wheel process that is absent, stops or fails changes nothing
//! for the IMU path: there is nothing to take, or a counted receive failure.
//! The wheel counters go to the JSON `/terrain/status` record and to
//! [`DaemonReport::wheel`] (the shared-memory `Status.v1` is frozen).

mod stats;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use iceoryx2::node::Node;
use iceoryx2::prelude::{CallbackProgression, SignalHandlingMode, WaitSetBuilder};
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use terrain_filter::model::Model;
use terrain_log::{LogWriter, Recorder, RecorderReport, WheelStatus};
use terrain_msgs::{ImuSample, Status, TerrainEstimate, WheelState};
use tracing::{info, warn};

pub use self::stats::{DaemonCounters, IntervalHistograms};
use self::stats::{StatusInputs, build_status, wheel_status};
use crate::config::{Config, WaitStrategy, subscribe_wheel};
use crate::error::Error;
use crate::ingest::IngestCounters;
use crate::pipeline::{Pipeline, Step};
use crate::recording::{RecordContext, RecordItem, push_features};
use crate::services::{self, Ipc, ListeningSubscriber, ModelAttributes, NotifyingPublisher};

/// Most samples taken per wake-up before the status tick gets a turn.
const MAX_BATCH: usize = 4096;

/// Most wheel readings taken per wake-up (the subscriber's buffer is smaller
/// by default; this bounds the time a flood can take from the IMU path).
pub const MAX_WHEEL_BATCH: usize = 1024;

/// How often the polling strategies consume the wheel service's wake-up
/// notifications.
const WHEEL_DRAIN_PERIOD: Duration = Duration::from_millis(100);

/// Installs SIGINT and SIGTERM handlers (signal-hook) that set the returned
/// flag; a second signal while the flag is set exits at once with status 1.
pub fn stop_flag_on_signals() -> Result<Arc<AtomicBool>, Error> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Order matters: the conditional shutdown sees the flag as it was
        // before this signal set it.
        signal_hook::flag::register_conditional_shutdown(sig, 1, Arc::clone(&flag))
            .map_err(Error::Signals)?;
        signal_hook::flag::register(sig, Arc::clone(&flag)).map_err(Error::Signals)?;
    }
    Ok(flag)
}

/// What a daemon run did.
#[derive(Debug)]
pub struct DaemonReport {
    /// The last status (published at shutdown).
    pub status: Status,
    /// Pipeline counters (including those `Status` has no field for).
    pub ingest: IngestCounters,
    /// Engine failures.
    pub engine_errors: u64,
    /// The recorder's report, when recording.
    pub recording: Option<RecorderReport>,
    /// The wheel counters, when subscribed to the wheel service.
    pub wheel: Option<WheelStatus>,
}

struct Core {
    pipeline: Pipeline,
    estimates: NotifyingPublisher<TerrainEstimate>,
    status: NotifyingPublisher<Status>,
    recorder: Option<Recorder<RecordItem>>,
    record_imu: bool,
    record_wheel: bool,
    record_features: bool,
    record_estimates: bool,
    record_status: bool,
    counters: DaemonCounters,
    histograms: IntervalHistograms,
    started: Instant,
    status_period: Duration,
    next_status: Instant,
    last_log_time: u64,
    logged: (IngestCounters, DaemonCounters, u64, u64, u64),
    imu_publishers: usize,
    /// Subscribed to the wheel service.
    wheel_on: bool,
    wheel_last_seq: Option<u64>,
}

/// The daemon; see the module docs. [`Daemon::run`] is the loop; tests drive
/// [`Daemon::process_available`] and [`Daemon::tick`] themselves.
pub struct Daemon {
    core: Core,
    imu: ListeningSubscriber<ImuSample>,
    imu_service: PubSubFactory<Ipc, ImuSample, ()>,
    wheel: Option<ListeningSubscriber<WheelState>>,
    next_wheel_drain: Instant,
    node: Node<Ipc>,
    wait: crate::config::WaitConfig,
    model_path: PathBuf,
}

impl std::fmt::Debug for Daemon {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Daemon")
            .field("model", &self.model_path)
            .field("pipeline", &self.core.pipeline)
            .field("counters", &self.core.counters)
            .finish()
    }
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

fn elapsed_ns(since: Instant, now: Instant) -> u64 {
    u64::try_from(now.saturating_duration_since(since).as_nanos()).unwrap_or(u64::MAX)
}

impl Daemon {
    /// Validates `cfg`, loads the model, cleans dead iceoryx2 nodes, creates
    /// the services and ports, and starts the recorder.
    pub fn new(cfg: &Config) -> Result<Daemon, Error> {
        cfg.validate()?;
        let model_path = cfg.model.clone().ok_or_else(|| Error::Config {
            field: "model",
            reason: "no model: set `model` in the configuration or pass --model".to_string(),
        })?;
        let model = Model::load(&model_path)?;
        let pipeline = Pipeline::new(&model, &model_path, &cfg.ingest)?;
        let attributes = ModelAttributes {
            model_id: model.id(),
            class_names: model.class_names.clone(),
        };

        let node = services::node(&format!("terraind-{}", std::process::id()))?;
        let (cleaned, failed) = services::cleanup_dead_nodes(&node);
        if cleaned + failed > 0 {
            info!(
                cleaned,
                failed, "removed the resources of dead iceoryx2 nodes"
            );
        }
        let names = &cfg.services;
        let limits = &cfg.limits;
        let imu_service = services::imu_service(&node, &names.imu, limits)?;
        let imu_event = services::event_service(&node, &names.imu_event, limits)?;
        let imu =
            ListeningSubscriber::new(&imu_service, &imu_event, &names.imu, limits.imu_buffer)?;
        let estimate_service =
            services::estimate_service(&node, &names.estimate, limits, &attributes)?;
        let estimate_event = services::event_service(&node, &names.estimate_event, limits)?;
        let estimates =
            NotifyingPublisher::new(&estimate_service, &estimate_event, &names.estimate)?;
        if !names.allow_second_instance {
            services::ensure_single_instance(&estimate_service, &node, &names.estimate)?;
        }
        let status_service = services::status_service(&node, &names.status, limits)?;
        let status_event = services::event_service(&node, &names.status_event, limits)?;
        let status = NotifyingPublisher::new(&status_service, &status_event, &names.status)?;
        // A model with wheel features needs the wheel service; without it
        // every estimate is degraded (stale wheel data), so say so at start.
        let model_needs_wheel = model.features.needs_wheel();
        if model_needs_wheel && !subscribe_wheel(cfg.wheel.enabled, true) {
            warn!(
                model = %model_path.display(),
                "the model uses wheel features but [wheel] enabled = off: every estimate \
                 will be marked degraded (stale wheel data)"
            );
        }
        let wheel = if subscribe_wheel(cfg.wheel.enabled, model_needs_wheel) {
            let service = services::wheel_service(&node, &names.wheel, &cfg.wheel, limits)?;
            let event = services::event_service(&node, &names.wheel_event, limits)?;
            Some(ListeningSubscriber::new(
                &service,
                &event,
                &names.wheel,
                cfg.wheel.buffer,
            )?)
        } else {
            None
        };

        let recorder = match &cfg.record.dir {
            None => None,
            Some(dir) => {
                std::fs::create_dir_all(dir).map_err(|error| Error::Io {
                    path: dir.clone(),
                    op: "create the recording directory",
                    error,
                })?;
                let writer = LogWriter::create(cfg.record.writer_params(dir))?;
                let mut ctx =
                    RecordContext::new(model.class_names.clone(), model.features.column_names());
                let rec = Recorder::spawn(writer, cfg.record.recorder_params(), move |w, item| {
                    ctx.write(w, item)
                })?;
                Some(rec)
            }
        };
        info!(
            model = %model_path.display(),
            model_id = %format_args!("{:016x}", attributes.model_id),
            classes = %attributes.class_names.join(","),
            imu = %names.imu,
            estimate = %names.estimate,
            status = %names.status,
            wheel = %if wheel.is_some() { names.wheel.as_str() } else { "off" },
            wait = %cfg.wait.strategy,
            record = %cfg.record.dir.as_ref().map_or("off".to_string(), |d| d.display().to_string()),
            "terraind started"
        );
        let now = Instant::now();
        let status_period = Duration::from_millis(cfg.status_period_ms);
        Ok(Daemon {
            core: Core {
                pipeline,
                estimates,
                status,
                recorder,
                record_imu: cfg.record.imu,
                record_wheel: cfg.record.wheel,
                record_features: cfg.record.features,
                record_estimates: cfg.record.estimates,
                record_status: cfg.record.status,
                counters: DaemonCounters::default(),
                histograms: IntervalHistograms::new()?,
                started: now,
                status_period,
                next_status: now + status_period,
                last_log_time: 0,
                logged: Default::default(),
                imu_publishers: 0,
                wheel_on: wheel.is_some(),
                wheel_last_seq: None,
            },
            imu,
            imu_service,
            wheel,
            next_wheel_drain: now,
            node,
            wait: cfg.wait.clone(),
            model_path,
        })
    }

    /// Takes every wheel reading and then every sample the IMU subscriber
    /// holds (at most a few thousand) and processes them; returns how many
    /// IMU samples.
    pub fn process_available(&mut self) -> usize {
        self.core.process_wheel(self.wheel.as_ref());
        self.core.process_available(&self.imu)
    }

    /// The wheel counters, when subscribed to the wheel service.
    pub fn wheel_status(&self) -> Option<WheelStatus> {
        self.core.wheel_status()
    }

    /// Publishes the status if due and does the periodic maintenance.
    pub fn tick(&mut self, now: Instant) {
        tick(&mut self.core, &self.node, &self.imu_service, now);
        // Wheel notifications are only waited on by the event strategy; the
        // others drain them every 100 ms (not on every spin: it is a
        // syscall), so that the datagrams never fill the listener's queue.
        if self.wait.strategy != WaitStrategy::Event
            && now >= self.next_wheel_drain
            && let Some(w) = &self.wheel
        {
            self.next_wheel_drain = now + WHEEL_DRAIN_PERIOD;
            if w.drain_notifications().is_err() {
                self.core.counters.wheel_receive_faults += 1;
            }
        }
    }

    /// The status as it would be published now.
    pub fn status(&self) -> Status {
        self.core.status_now(Instant::now())
    }

    /// The pipeline (counters, engine).
    pub fn pipeline(&self) -> &Pipeline {
        &self.core.pipeline
    }

    /// Runs until `stop` is set, then drains and finishes; see the module docs.
    pub fn run(mut self, stop: &AtomicBool) -> Result<DaemonReport, Error> {
        match self.wait.strategy {
            WaitStrategy::BusyPoll => {
                while !stop.load(Ordering::Relaxed) {
                    if self.process_available() == 0 {
                        std::hint::spin_loop();
                    }
                    self.tick(Instant::now());
                }
            }
            WaitStrategy::Sleep => {
                let nap = Duration::from_micros(self.wait.sleep_us);
                while !stop.load(Ordering::Relaxed) {
                    if self.process_available() == 0 {
                        std::thread::sleep(nap);
                    }
                    self.tick(Instant::now());
                }
            }
            WaitStrategy::Event => self.run_event(stop)?,
        }
        self.finish()
    }

    fn run_event(&mut self, stop: &AtomicBool) -> Result<(), Error> {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| Error::ipc("create waitset", "imu", e))?;
        let Daemon {
            core,
            imu,
            node,
            imu_service,
            wheel,
            wait,
            ..
        } = self;
        let _imu_guard = waitset
            .attach_notification(imu.listener())
            .map_err(|e| Error::ipc("attach listener", "imu", e))?;
        // Wheel readings also wake the loop, so they are recorded promptly
        // even while the IMU is quiet.
        let _wheel_guard = match wheel.as_ref() {
            Some(w) => Some(
                waitset
                    .attach_notification(w.listener())
                    .map_err(|e| Error::ipc("attach listener", "wheel", e))?,
            ),
            None => None,
        };
        // Also polls for publishers that do not notify, and keeps the status tick.
        let _tick = waitset
            .attach_interval(Duration::from_millis(wait.fallback_ms))
            .map_err(|e| Error::ipc("attach interval", "imu", e))?;
        while !stop.load(Ordering::Relaxed) {
            // Interrupt (EINTR from our own signal handler) just means: look at the flag.
            let waited = waitset.wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                core.status_period,
            );
            if let Err(e) = waited {
                return Err(Error::ipc("wait", "imu", e));
            }
            // Consume the notifications, or the WaitSet wakes again at once.
            if let Err(e) = imu.drain_notifications() {
                warn!("{e}");
            }
            if let Some(w) = wheel.as_ref()
                && w.drain_notifications().is_err()
            {
                core.counters.wheel_receive_faults += 1;
            }
            core.process_wheel(wheel.as_ref());
            core.process_available(imu);
            tick(core, node, imu_service, Instant::now());
        }
        Ok(())
    }

    /// Stops ingest: processes what the subscriber still holds, publishes
    /// and records a last status, finishes the recording.
    pub fn finish(mut self) -> Result<DaemonReport, Error> {
        self.process_available();
        let now = Instant::now();
        let status = self.core.publish_status(now);
        self.core.log_faults();
        let recording = match self.core.recorder.take() {
            Some(r) => Some(r.close()?),
            None => None,
        };
        if let Some(r) = &recording {
            info!(
                files = r.files.len(),
                written = r.written,
                write_errors = r.write_errors,
                "recording finished"
            );
            if let Some(e) = &r.first_error {
                warn!("first recording error: {e}");
            }
        }
        let wheel = self.core.wheel_status();
        match &wheel {
            Some(w) => info!(
                samples = status.samples_in,
                estimates = status.estimates_out,
                wheel_readings = w.readings_in,
                wheel_accepted = w.accepted,
                wheel_refused = w.invalid + w.time_faults,
                wheel_seq_lost = w.seq_lost,
                "terraind stopped"
            ),
            None => info!(
                samples = status.samples_in,
                estimates = status.estimates_out,
                "terraind stopped"
            ),
        }
        Ok(DaemonReport {
            status,
            ingest: self.core.pipeline.counters(),
            engine_errors: self.core.pipeline.engine_errors(),
            recording,
            wheel,
        })
    }
}

/// The status tick: publish, clean dead nodes, follow the publishers.
fn tick(
    core: &mut Core,
    node: &Node<Ipc>,
    imu_service: &PubSubFactory<Ipc, ImuSample, ()>,
    now: Instant,
) {
    if now < core.next_status {
        return;
    }
    core.next_status = now + core.status_period;
    core.publish_status(now);
    // Dead publishers keep their port slots until cleaned; a restarted IMU
    // process needs one.
    let (cleaned, failed) = services::cleanup_dead_nodes(node);
    if cleaned + failed > 0 {
        info!(
            cleaned,
            failed, "removed the resources of dead iceoryx2 nodes"
        );
    }
    let publishers = imu_service.dynamic_config().number_of_publishers();
    if publishers != core.imu_publishers {
        info!(
            before = core.imu_publishers,
            now = publishers,
            "IMU publishers changed"
        );
        core.imu_publishers = publishers;
    }
    // Late joiners get their history on the next send or on this.
    for e in [
        core.estimates.update_connections(),
        core.status.update_connections(),
    ] {
        if let Err(e) = e {
            warn!("{e}");
        }
    }
    core.log_faults();
}

impl Core {
    /// Takes the wheel readings the subscriber holds (never waits).
    fn process_wheel(&mut self, wheel: Option<&ListeningSubscriber<WheelState>>) {
        let Some(wheel) = wheel else {
            return;
        };
        for _ in 0..MAX_WHEEL_BATCH {
            let w = match wheel.try_receive() {
                Ok(Some(w)) => w,
                Ok(None) => break,
                Err(_) => {
                    self.counters.wheel_receive_faults += 1;
                    break;
                }
            };
            self.handle_wheel(&w);
        }
    }

    /// One wheel reading: counted, recorded, to the pipeline.
    #[inline]
    fn handle_wheel(&mut self, w: &WheelState) {
        self.counters.wheel_in += 1;
        // A jump forward is readings lost; a smaller seq is a restarted publisher.
        if let Some(last) = self.wheel_last_seq
            && w.seq > last
        {
            self.counters.wheel_seq_lost += w.seq - last - 1;
        }
        self.wheel_last_seq = Some(w.seq);
        let log_time_ns = wall_ns().max(self.last_log_time);
        self.last_log_time = log_time_ns;
        if self.record_wheel
            && let Some(rec) = self.recorder.as_mut()
        {
            let _ = rec.push(RecordItem::Wheel {
                log_time_ns,
                state: *w,
            });
        }
        self.pipeline.push_wheel(w);
    }

    fn wheel_status(&self) -> Option<WheelStatus> {
        self.wheel_on
            .then(|| wheel_status(&self.pipeline, &self.counters))
    }

    fn process_available(&mut self, imu: &ListeningSubscriber<ImuSample>) -> usize {
        let mut n = 0;
        while n < MAX_BATCH {
            let sample = match imu.try_receive() {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(_) => {
                    self.counters.fault_receive += 1;
                    break;
                }
            };
            n += 1;
            self.handle(&sample, Instant::now());
        }
        self.counters.ingest_batch_hwm = self.counters.ingest_batch_hwm.max(n as u64);
        n
    }

    /// One sample, received at `received`.
    #[inline]
    fn handle(&mut self, s: &ImuSample, received: Instant) {
        // Log time: receive time on the wall clock, never decreasing, so that
        // the log keeps the arrival order.
        let log_time_ns = wall_ns().max(self.last_log_time);
        self.last_log_time = log_time_ns;
        if self.record_imu
            && let Some(rec) = self.recorder.as_mut()
        {
            let _ = rec.push(RecordItem::Imu {
                log_time_ns,
                sample: *s,
            });
        }
        match self.pipeline.push(s) {
            Step::Window(mut estimate) => {
                let done = Instant::now();
                estimate.latency_ns = elapsed_ns(received, done);
                match self.estimates.publish(estimate, true) {
                    Ok(_) => {
                        self.counters.estimates_out += 1;
                        if estimate.degraded() {
                            self.counters.estimates_degraded += 1;
                        }
                    }
                    Err(_) => self.counters.fault_publish += 1,
                }
                let published = Instant::now();
                self.histograms
                    .record(elapsed_ns(received, done), elapsed_ns(received, published));
                if let Some(rec) = self.recorder.as_mut() {
                    if self.record_features {
                        push_features(
                            rec,
                            log_time_ns,
                            estimate.window_start_ns,
                            estimate.window_end_ns,
                            self.pipeline.window_features(),
                        );
                    }
                    if self.record_estimates {
                        let _ = rec.push(RecordItem::Estimate {
                            log_time_ns,
                            estimate,
                        });
                    }
                }
            }
            Step::Accepted | Step::Rejected(_) | Step::EngineFailed(_) => {}
        }
    }

    fn status_now(&self, now: Instant) -> Status {
        build_status(&StatusInputs {
            pipeline: &self.pipeline,
            counters: &self.counters,
            recorder: self.recorder.as_ref().map(Recorder::stats),
            histograms: &self.histograms,
            wall_ns: wall_ns(),
            uptime_ns: elapsed_ns(self.started, now),
        })
    }

    fn publish_status(&mut self, now: Instant) -> Status {
        let status = self.status_now(now);
        self.counters.status_seq += 1;
        self.histograms.reset();
        if self.status.publish(status, true).is_err() {
            self.counters.fault_publish += 1;
        }
        let wheel = self.wheel_status();
        if self.record_status
            && let Some(rec) = self.recorder.as_mut()
        {
            let log_time_ns = status.timestamp_ns.max(self.last_log_time);
            self.last_log_time = log_time_ns;
            let _ = rec.push(RecordItem::Status {
                log_time_ns,
                status,
                wheel,
            });
        }
        status
    }

    /// Logs the faults that appeared since the last call (at most once per tick).
    fn log_faults(&mut self) {
        let p = self.pipeline.counters();
        let c = self.counters;
        let queue_full = self.recorder.as_ref().map_or(0, |r| r.stats().queue_full);
        let engine_errors = self.pipeline.engine_errors();
        let w = self.pipeline.wheel_counters();
        let wheel_refused = w.invalid + w.time_faults;
        let (lp, lc, lq, le, lw) = self.logged;
        let d = |now: u64, before: u64| now.saturating_sub(before);
        let faults = [
            ("non-finite", d(p.non_finite, lp.non_finite)),
            ("time backwards", d(p.time_backwards, lp.time_backwards)),
            ("duplicate", d(p.duplicate, lp.duplicate)),
            ("gap", d(p.gap, lp.gap)),
            ("rate drift", d(p.rate_drift, lp.rate_drift)),
            ("invalid flags", d(p.invalid_flags, lp.invalid_flags)),
            ("samples lost before ingest", d(p.seq_lost, lp.seq_lost)),
            ("new time base", d(p.time_rebases, lp.time_rebases)),
            ("publisher restarts", d(p.seq_restarts, lp.seq_restarts)),
            ("publish failures", d(c.fault_publish, lc.fault_publish)),
            ("receive failures", d(c.fault_receive, lc.fault_receive)),
            ("recorder queue full", d(queue_full, lq)),
            ("engine failures", d(engine_errors, le)),
            ("wheel readings refused", d(wheel_refused, lw)),
            (
                "wheel readings lost before ingest",
                d(c.wheel_seq_lost, lc.wheel_seq_lost),
            ),
            (
                "wheel receive failures",
                d(c.wheel_receive_faults, lc.wheel_receive_faults),
            ),
        ];
        if faults.iter().any(|(_, n)| *n > 0) {
            let text: Vec<String> = faults
                .iter()
                .filter(|(_, n)| *n > 0)
                .map(|(what, n)| format!("{n} {what}"))
                .collect();
            warn!("input faults since the last status: {}", text.join(", "));
        }
        self.logged = (p, c, queue_full, engine_errors, wheel_refused);
    }
}

/// The `Status` of a pipeline without a recorder (replay `--publish`).
pub(crate) fn status_of(
    pipeline: &Pipeline,
    counters: &DaemonCounters,
    histograms: &IntervalHistograms,
    wall_ns: u64,
    uptime_ns: u64,
) -> Status {
    build_status(&StatusInputs {
        pipeline,
        counters,
        recorder: None,
        histograms,
        wall_ns,
        uptime_ns,
    })
}

/// Runs the daemon of `cfg` until `stop` is set.
pub fn run(cfg: &Config, stop: &AtomicBool) -> Result<DaemonReport, Error> {
    Daemon::new(cfg)?.run(stop)
}
