//! [`Recorder`]: a [`LogWriter`] on its own thread, fed by a bounded
//! lock-free single-producer single-consumer queue (`rtrb`).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::LogError;
use crate::writer::{LogWriter, LogWriterStats};

/// Parameters of a [`Recorder`]. Defaults in [`Default`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecorderParams {
    /// Queue capacity, items. Default 16384 (16 s of 1 kHz IMU samples).
    pub capacity: usize,
    /// How long the writer thread sleeps when the queue is empty. It never
    /// delays the producer, only how soon items reach the file. Default 2 ms.
    pub idle_wait: Duration,
}

impl Default for RecorderParams {
    fn default() -> Self {
        Self {
            capacity: 16_384,
            idle_wait: Duration::from_millis(2),
        }
    }
}

impl RecorderParams {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), LogError> {
        if !(16..=1 << 24).contains(&self.capacity) {
            return Err(LogError::InvalidParams {
                field: "capacity",
                reason: format!("{} must be in 16..=16777216 items", self.capacity),
            });
        }
        if self.idle_wait.is_zero() || self.idle_wait > Duration::from_millis(100) {
            return Err(LogError::InvalidParams {
                field: "idle_wait",
                reason: format!("{:?} must be in (0, 100 ms]", self.idle_wait),
            });
        }
        Ok(())
    }
}

/// Counters of a [`Recorder`], for the daemon's `Status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RecorderStats {
    /// Items accepted into the queue.
    pub pushed: u64,
    /// Items refused because the queue was full (each one is lost).
    pub queue_full: u64,
    /// Highest queue occupancy seen right after a push, items.
    pub high_water: usize,
    /// Queue capacity, items.
    pub capacity: usize,
    /// Items the writer thread handled without error.
    pub written: u64,
    /// Items whose handling failed (I/O errors, invalid records).
    pub write_errors: u64,
}

/// What the writer thread did, returned by [`Recorder::close`].
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecorderReport {
    /// Every file written, in order (summaries written).
    pub files: Vec<PathBuf>,
    /// Items handled without error.
    pub written: u64,
    /// Items whose handling failed.
    pub write_errors: u64,
    /// The first failure, if any.
    pub first_error: Option<String>,
    /// The writer's counters.
    pub writer: LogWriterStats,
}

#[derive(Default)]
struct Shared {
    written: AtomicU64,
    write_errors: AtomicU64,
}

/// Runs a [`LogWriter`] on its own thread. The producer (the engine) calls
/// [`Self::push`], which never blocks: when the queue is full the item is
/// handed back and counted in [`RecorderStats::queue_full`]. The thread turns
/// items into log writes with the handler given to [`Self::spawn`], closes
/// chunks on the flush timer while idle, and on [`Self::close`] (or drop)
/// drains the queue and finishes the file (summary and index written).
///
/// `T` is the producer's own item type, typically a small `Copy` enum of
/// fixed-size payloads, so that pushing allocates nothing; the handler, on
/// the writer thread, builds the records (class names, JSON).
///
/// ```no_run
/// use terrain_log::{LogWriter, LogWriterParams, Recorder, RecorderParams};
/// let writer = LogWriter::create(LogWriterParams::default())?;
/// let mut rec = Recorder::spawn(writer, RecorderParams::default(), |w, (t, a, g): (u64, [f64; 3], [f64; 3])| {
///     w.write_imu_reading(t, a, g)
/// })?;
/// if rec.push((0, [0.0, 0.0, 9.81], [0.0; 3])).is_err() {
///     // full: already counted in rec.stats().queue_full
/// }
/// let report = rec.close()?;
/// # Ok::<(), terrain_log::LogError>(())
/// ```
pub struct Recorder<T: Send + 'static> {
    producer: Option<rtrb::Producer<T>>,
    thread: Option<JoinHandle<RecorderReport>>,
    shared: Arc<Shared>,
    pushed: u64,
    queue_full: u64,
    high_water: usize,
    capacity: usize,
}

impl<T: Send + 'static> Recorder<T> {
    /// Validates `params` and starts the writer thread.
    pub fn spawn<F>(
        mut writer: LogWriter,
        params: RecorderParams,
        mut handler: F,
    ) -> Result<Self, LogError>
    where
        F: FnMut(&mut LogWriter, T) -> Result<(), LogError> + Send + 'static,
    {
        params.validate()?;
        let (producer, mut consumer) = rtrb::RingBuffer::<T>::new(params.capacity);
        let shared = Arc::new(Shared::default());
        let thread_shared = Arc::clone(&shared);
        let idle_wait = params.idle_wait;
        let thread = std::thread::Builder::new()
            .name("terrain-recorder".to_string())
            .spawn(move || {
                let mut report = RecorderReport::default();
                let fail = |report: &mut RecorderReport, e: LogError| {
                    report.write_errors += 1;
                    thread_shared.write_errors.fetch_add(1, Ordering::Relaxed);
                    report.first_error.get_or_insert_with(|| e.to_string());
                };
                loop {
                    // Read before draining: once abandoned, no item can follow.
                    let abandoned = consumer.is_abandoned();
                    let mut handled = false;
                    while let Ok(item) = consumer.pop() {
                        handled = true;
                        match handler(&mut writer, item) {
                            Ok(()) => {
                                report.written += 1;
                                thread_shared.written.fetch_add(1, Ordering::Relaxed);
                            }
                            Err(e) => fail(&mut report, e),
                        }
                    }
                    if let Err(e) = writer.flush_if_due(Instant::now()) {
                        fail(&mut report, e);
                    }
                    if abandoned {
                        break;
                    }
                    if !handled {
                        std::thread::sleep(idle_wait);
                    }
                }
                report.writer = writer.stats();
                match writer.finish() {
                    Ok(files) => report.files = files,
                    Err(e) => fail(&mut report, e),
                }
                report
            })
            .map_err(|e| LogError::Recorder {
                detail: format!("cannot start the writer thread: {e}"),
            })?;
        Ok(Self {
            producer: Some(producer),
            thread: Some(thread),
            shared,
            pushed: 0,
            queue_full: 0,
            high_water: 0,
            capacity: params.capacity,
        })
    }

    /// Queues `item` without blocking. `Err(item)` when the queue is full
    /// (counted in [`RecorderStats::queue_full`]).
    pub fn push(&mut self, item: T) -> Result<(), T> {
        let Some(producer) = self.producer.as_mut() else {
            return Err(item);
        };
        match producer.push(item) {
            Ok(()) => {
                self.pushed += 1;
                self.high_water = self.high_water.max(self.capacity - producer.slots());
                Ok(())
            }
            Err(rtrb::PushError::Full(item)) => {
                self.queue_full += 1;
                Err(item)
            }
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> RecorderStats {
        RecorderStats {
            pushed: self.pushed,
            queue_full: self.queue_full,
            high_water: self.high_water,
            capacity: self.capacity,
            written: self.shared.written.load(Ordering::Relaxed),
            write_errors: self.shared.write_errors.load(Ordering::Relaxed),
        }
    }

    /// Stops accepting items, lets the thread drain the queue and finish the
    /// file, and returns its report.
    pub fn close(mut self) -> Result<RecorderReport, LogError> {
        self.stop().unwrap_or_else(|| {
            Err(LogError::Recorder {
                detail: "already stopped".to_string(),
            })
        })
    }

    fn stop(&mut self) -> Option<Result<RecorderReport, LogError>> {
        drop(self.producer.take());
        let thread = self.thread.take()?;
        Some(thread.join().map_err(|_| LogError::Recorder {
            detail: "the writer thread panicked (in the item handler?)".to_string(),
        }))
    }
}

impl<T: Send + 'static> Drop for Recorder<T> {
    /// Drains the queue and finishes the file, like [`Recorder::close`].
    fn drop(&mut self) {
        let _ = self.stop();
    }
}
