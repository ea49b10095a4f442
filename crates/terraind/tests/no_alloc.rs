//! No heap allocation per sample or per window in steady state.
//!
//! The engine path (`terrain_filter::Engine::push`: checks, framer, features,
//! normaliser, posterior, filter, MSPRT) allocates nothing for any classifier
//! kind under any transition scheme
//! ([`every_classifier_kind_and_scheme_allocates_nothing_per_sample`]).
//!
//! The daemon's
//! ingest → checks → engine → publish → recorder-queue path (with a wheel
//! service reading every 10 samples: receive, merge, engine, recorder queue)
//! runs a thousand windows under a counting global allocator that counts only this thread's
//! allocations (the recorder's writer thread builds JSON and may allocate;
//! it is off the estimate path by design).
//!
//! One allocation per published sample is iceoryx2 0.10's own:
//! `Publisher::loan_uninit` (and `send_copy`, which loans) creates an `Arc`
//! for the loan's shared state (`ChunkMutSharedState::new`). The test
//! measures that cost on a bare publisher and requires the daemon's path to
//! add nothing to it: zero allocations per sample, and per window exactly
//! what the one publish costs.

#![allow(clippy::unwrap_used, clippy::expect_used)]
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use common::*;
use terrain_daemon::config::{Config, ServiceNames, WheelMode};
use terrain_daemon::services;
use terrain_msgs::{ImuSample, WheelState};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // const-initialised and without Drop: reading it never allocates.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static THIS_THREAD: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    if !COUNTING.with(Cell::get) {
        return;
    }
    THIS_THREAD.with(|c| c.set(c.get() + 1));
    let first = ALLOCATIONS.fetch_add(1, Ordering::Relaxed) == 0;
    if first && std::env::var_os("NO_ALLOC_TRACE").is_some() {
        // Where the first one comes from (the trace itself is not counted).
        COUNTING.with(|c| c.set(false));
        eprintln!(
            "first allocation:\n{}",
            std::backtrace::Backtrace::force_capture()
        );
        COUNTING.with(|c| c.set(true));
    }
}

// SAFETY: every method forwards to `System` with the caller's arguments
// unchanged; counting touches only an atomic and a const thread-local, which
// neither allocate nor unwind.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded contract.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: forwarded contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded contract.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<T>(f: impl FnOnce() -> T) -> T {
    COUNTING.with(|c| c.set(true));
    let v = f();
    COUNTING.with(|c| c.set(false));
    v
}

/// This thread's allocations while `f` runs (the global count is shared with
/// the daemon test, which may run at the same time on another thread).
fn allocations_in(f: impl FnOnce()) -> u64 {
    let before = THIS_THREAD.with(Cell::get);
    counted(f);
    THIS_THREAD.with(Cell::get) - before
}

#[test]
fn steady_state_allocates_nothing_per_sample_or_window() {
    let dir = scratch("no-alloc");
    let model = model(&dir, "az,ax");
    let base = format!("terrain-test/no-alloc/{}", std::process::id());
    let mut cfg = Config {
        model: Some(model),
        services: ServiceNames::with_base(&base),
        ..Config::default()
    };
    cfg.record.dir = Some(dir.join("rec"));
    cfg.record.queue_capacity = 1 << 16;
    cfg.status_period_ms = 60_000;
    cfg.wheel.enabled = WheelMode::On;
    let mut daemon = terrain_daemon::Daemon::new(&cfg).unwrap();

    let node = services::node("no-alloc-client").unwrap();
    let publisher = services::imu_publisher(&node, &cfg.services, &cfg.limits).unwrap();
    let wheels = services::wheel_publisher(&node, &cfg.services, &cfg.wheel, &cfg.limits).unwrap();
    wheels.update_connections().unwrap();
    let (estimates, attrs) =
        services::estimate_subscriber(&node, &cfg.services, &cfg.limits, 16).unwrap();
    assert_eq!(attrs.unwrap().class_names.len(), 5);
    publisher.update_connections().unwrap();

    let data = terrain_eval::dataset::read_imu_csv(&mini().join("SNOW/imu_01.csv")).unwrap();
    let n = data.samples.len() as u64;
    let sample = |i: u64| {
        let r = &data.samples[(i % n) as usize];
        ImuSample::new(i * 10_000_000, i, r.accel, r.gyro)
    };
    let mut run = |from: u64, to: u64, count: bool| {
        let mut received = 0u64;
        for i in from..to {
            if i.is_multiple_of(10) {
                // Between IMU samples i and i + 1, on the IMU's clock.
                let w = WheelState::two_sided(
                    i * 10_000_000 + 5_000_000,
                    i / 10,
                    [0.5, 0.4],
                    [3.0, 2.5],
                );
                wheels.publish(w, true).unwrap();
            }
            publisher.publish(sample(i), true).unwrap();
            let processed = if count {
                counted(|| daemon.process_available())
            } else {
                daemon.process_available()
            };
            assert_eq!(processed, 1, "sample {i}");
            while estimates.try_receive().unwrap().is_some() {
                received += 1;
            }
            if !count {
                daemon.tick(std::time::Instant::now());
            }
        }
        received
    };
    // Warm-up: the first windows size every lazily grown buffer.
    run(0, 5_000, false);
    // 100 000 samples = 1000 windows, counted.
    let windows = run(5_000, 105_000, true);
    let allocations = ALLOCATIONS.swap(0, Ordering::Relaxed);
    assert_eq!(windows, 1000, "every window published");

    // What one iceoryx2 publish costs, on a bare publisher of the same type.
    let names = ServiceNames::with_base(&format!("{base}/bare"));
    let svc = services::status_service(&node, &names.status, &cfg.limits).unwrap();
    let ev = services::event_service(&node, &names.status_event, &cfg.limits).unwrap();
    let bare = services::NotifyingPublisher::new(&svc, &ev, &names.status).unwrap();
    for _ in 0..10 {
        bare.publish(terrain_msgs::Status::default(), true).unwrap();
    }
    counted(|| {
        for _ in 0..100 {
            bare.publish(terrain_msgs::Status::default(), true).unwrap();
        }
    });
    let per_publish = ALLOCATIONS.swap(0, Ordering::Relaxed) / 100;
    assert!(
        per_publish <= 1,
        "iceoryx2 publish allocates {per_publish} times"
    );
    assert_eq!(
        allocations,
        windows * per_publish,
        "{allocations} allocations in 100000 samples / {windows} windows; iceoryx2's publish accounts for {}",
        windows * per_publish
    );
    std::thread::sleep(Duration::from_millis(10));
    let report = daemon.finish().unwrap();
    assert_eq!(report.status.samples_in, 105_000);
    let rec = report.recording.unwrap();
    assert_eq!(rec.write_errors, 0, "{:?}", rec.first_error);
    assert_eq!(report.status.fault_recorder_queue_full, 0);
    // Every wheel reading received and in the engine (the last one, 5 ms
    // after sample 104 990, went in before sample 104 991).
    let wheel = report.wheel.unwrap();
    assert_eq!(
        (wheel.readings_in, wheel.seq_lost, wheel.receive_faults),
        (10_500, 0, 0)
    );
    assert_eq!(
        (wheel.accepted, wheel.invalid, wheel.time_faults),
        (10_500, 0, 0)
    );
}

/// Every classifier kind (its documented defaults, fitted on the bundled
/// runs) under every transition scheme of the §3.4 candidates: after a
/// warm-up, 200 windows pushed sample by sample through `Engine::push`
/// allocate nothing.
#[test]
fn every_classifier_kind_and_scheme_allocates_nothing_per_sample() {
    use std::sync::Arc;
    use terrain_dsp::{Channel, FeatureConfig, ImuReading, RawSample};
    use terrain_filter::bayes_filter::{BayesFilterParams, TransitionScheme};
    use terrain_filter::model::ClassifierKind;
    use terrain_filter::training::LabelledRows;
    use terrain_filter::{Engine, EngineParams};

    let data = terrain_eval::dataset::open(&[mini()]).unwrap();
    let config = FeatureConfig {
        channels: vec![Channel::Az, Channel::Ax],
        ..FeatureConfig::default()
    };
    let set = terrain_eval::dataset::extract_windows(&data, &config).unwrap();
    let labels = set.labels().unwrap();
    let rows = LabelledRows {
        x: &set.features,
        d: set.dim(),
        labels: &labels,
        groups: &set.run,
        n_classes: set.class_names.len(),
    };
    let all: Vec<usize> = (0..labels.len()).collect();
    let samples: &[ImuReading] = &data.recordings[0].samples;
    let n = samples.len();
    let sample = |i: usize| {
        let mut r = samples[i % n];
        // One clock across the wrap-around, 10 ms apart.
        r.timestamp_ns = i as u64 * 10_000_000;
        RawSample::from(r)
    };
    let mut failures = vec![];
    for kind in ClassifierKind::ALL {
        let (z, model) = rows.fit(&all, &kind.default_params(), 0).unwrap();
        let model = Arc::new(model);
        for scheme in TransitionScheme::CANDIDATES {
            let filter = BayesFilterParams::new(set.class_names.len()).with_scheme(scheme);
            let mut engine = Engine::new(
                config.clone(),
                z.clone(),
                model.clone(),
                filter,
                EngineParams::default(),
            )
            .unwrap();
            // Warm-up: 50 windows fill the framer and the scheme's window.
            for i in 0..5_000 {
                engine.push(&sample(i)).unwrap();
            }
            let mut estimates = 0u32;
            let allocations = allocations_in(|| {
                for i in 5_000..25_000 {
                    if engine.push(&sample(i)).unwrap().estimate().is_some() {
                        estimates += 1;
                    }
                }
            });
            assert_eq!(estimates, 200, "{kind} {scheme:?}");
            if allocations != 0 {
                failures.push(format!("{kind} {scheme:?}: {allocations} allocations"));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "allocations in 20000 samples / 200 windows (NO_ALLOC_TRACE=1 prints the first):\n{}",
        failures.join("\n")
    );
}

/// The wheel path: a model with wheel features (log LB of six axes + the
/// eight wheel features), every classifier kind; wheel readings (a BorealTC
/// run's, at its 6.5 Hz) are pushed between the IMU samples through
/// `Engine::push_wheel`, and the wheel features computed at each window end.
/// After a warm-up, 200 windows allocate nothing, and none is stale.
#[test]
fn a_wheel_model_allocates_nothing_per_sample_or_wheel_reading() {
    use std::sync::Arc;
    use terrain_dsp::{
        Channel, Compression, FeatureConfig, ImuReading, RawSample, WheelFeatureParams,
        WheelReading,
    };
    use terrain_filter::bayes_filter::BayesFilterParams;
    use terrain_filter::model::ClassifierKind;
    use terrain_filter::training::LabelledRows;
    use terrain_filter::{Engine, EngineParams};

    let data = terrain_eval::dataset::open(&[mini()]).unwrap();
    let config = FeatureConfig {
        channels: Channel::SIX_AXES.to_vec(),
        compression: Compression::LOG,
        wheel: Some(WheelFeatureParams::default()),
        ..FeatureConfig::default()
    };
    let set = terrain_eval::dataset::extract_windows(&data, &config).unwrap();
    let labels = set.labels().unwrap();
    let rows = LabelledRows {
        x: &set.features,
        d: set.dim(),
        labels: &labels,
        groups: &set.run,
        n_classes: set.class_names.len(),
    };
    let all: Vec<usize> = (0..labels.len()).collect();
    let rec = &data.recordings[0];
    let samples: &[ImuReading] = &rec.samples;
    let wheel: &[WheelReading] = &rec.wheel;
    let sample = |i: usize| {
        let mut r = samples[i % samples.len()];
        r.timestamp_ns = i as u64 * 10_000_000;
        RawSample::from(r)
    };
    // The run's readings, looped on the same clock, 1/6.5 s apart.
    let reading = |j: usize| {
        let mut w = wheel[j % wheel.len()];
        w.timestamp_ns = j as u64 * 153_846_154;
        w
    };
    let mut failures = vec![];
    for kind in ClassifierKind::ALL {
        let (z, model) = rows.fit(&all, &kind.default_params(), 0).unwrap();
        let filter = BayesFilterParams::new(set.class_names.len());
        let mut engine = Engine::new(
            config.clone(),
            z,
            Arc::new(model),
            filter,
            EngineParams::default(),
        )
        .unwrap();
        let mut next = 0usize;
        let mut step = |engine: &mut Engine, i: usize| {
            let s = sample(i);
            while reading(next).timestamp_ns <= s.reading.timestamp_ns {
                engine.push_wheel(&reading(next)).unwrap();
                next += 1;
            }
            engine.push(&s).unwrap().estimate().is_some()
        };
        for i in 0..5_000 {
            step(&mut engine, i);
        }
        let mut estimates = 0u32;
        let allocations = allocations_in(|| {
            for i in 5_000..25_000 {
                if step(&mut engine, i) {
                    estimates += 1;
                }
            }
        });
        assert_eq!(estimates, 200, "{kind}");
        assert_eq!(engine.counters().wheel_stale, 0, "{kind}");
        assert!(engine.wheel_counters().accepted > 1600, "{kind}");
        if allocations != 0 {
            failures.push(format!("{kind}: {allocations} allocations"));
        }
    }
    assert!(
        failures.is_empty(),
        "allocations in 20000 samples + 1300 wheel readings / 200 windows (NO_ALLOC_TRACE=1 prints the first):\n{}",
        failures.join("\n")
    );
}
