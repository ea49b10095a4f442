//! No heap allocation per window on the calibrated filter path: a
//! [`FilterStage`] with a temperature other than 1 (the calibration writes
//! into the stage's own buffer), under every scheme, and an [`Engine`] that
//! carries the calibration, window after window, under a counting global
//! allocator that counts only this thread's allocations. (The daemon's
//! whole path per classifier kind is `crates/terraind/tests/no_alloc.rs`.)

#![allow(clippy::unwrap_used)]
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

use terrain_dsp::{Channel, FeatureConfig, ImuReading, RawSample};
use terrain_filter::bayes_filter::{
    BayesFilterParams, DEFAULT_SUM_TOLERANCE, Posterior, TransitionScheme,
};
use terrain_filter::calibration::TemperatureScaling;
use terrain_filter::model::ClassifierKind;
use terrain_filter::training::LabelledRows;
use terrain_filter::{Engine, EngineParams, FilterStage};

struct Counting;

thread_local! {
    // const-initialised and without Drop: reading it never allocates.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static THIS_THREAD: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    if COUNTING.with(Cell::get) {
        THIS_THREAD.with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: every method forwards to `System` with the caller's arguments
// unchanged; counting touches only const thread-locals, which neither
// allocate nor unwind.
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

fn allocations_in(f: impl FnOnce()) -> u64 {
    let before = THIS_THREAD.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    THIS_THREAD.with(Cell::get) - before
}

#[test]
fn a_calibrated_filter_stage_allocates_nothing_per_window() {
    // The counter works: it sees an allocation.
    assert_eq!(
        allocations_in(|| drop(std::hint::black_box(vec![1u8; 3]))),
        1
    );
    let k = 5;
    let rows: Vec<[f64; 5]> = (0..64)
        .map(|i| {
            let mut p = [0.02; 5];
            p[(i / 7) % k] = 0.92;
            p
        })
        .collect();
    let schemes = TransitionScheme::CANDIDATES
        .iter()
        .copied()
        .chain([TransitionScheme::ExpectedDwell(30)]);
    for scheme in schemes {
        let params = BayesFilterParams::new(k)
            .with_scheme(scheme)
            .with_threshold(0.8);
        let mut stage =
            FilterStage::with_calibration(params, TemperatureScaling::new(2.5).unwrap()).unwrap();
        // Warm-up fills the scheme's window.
        for p in &rows {
            stage
                .step(Posterior::new(p, k, DEFAULT_SUM_TOLERANCE).unwrap())
                .unwrap();
        }
        let mut sum = 0.0;
        let allocations = allocations_in(|| {
            for _ in 0..20 {
                for p in &rows {
                    let p = Posterior::new(p, k, DEFAULT_SUM_TOLERANCE).unwrap();
                    let step = stage.step(p).unwrap();
                    sum += step.filtered().iter().sum::<f64>();
                }
            }
        });
        assert_eq!(allocations, 0, "{scheme:?}");
        assert!(
            (sum / (20.0 * 64.0) - 1.0).abs() < 1e-9,
            "{scheme:?}: {sum}"
        );
    }
}

#[test]
fn an_engine_with_calibration_allocates_nothing_per_sample() {
    let data = terrain_eval::dataset::open(&[common::mini()]).unwrap();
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
    let kind = ClassifierKind::Gmm;
    let (z, model) = rows.fit(&all, &kind.default_params(), 0).unwrap();
    let filter = BayesFilterParams::new(set.class_names.len())
        .with_scheme(TransitionScheme::ExpectedDwell(60));
    let mut engine = Engine::new(config, z, Arc::new(model), filter, EngineParams::default())
        .unwrap()
        .with_calibration(TemperatureScaling::new(1.7).unwrap())
        .unwrap();
    let samples: &[ImuReading] = &data.recordings[0].samples;
    let n = samples.len();
    let sample = |i: usize| {
        let mut r = samples[i % n];
        r.timestamp_ns = i as u64 * 10_000_000;
        RawSample::from(r)
    };
    for i in 0..5_000 {
        engine.push(&sample(i)).unwrap();
    }
    let mut estimates = 0;
    let allocations = allocations_in(|| {
        for i in 5_000..15_000 {
            if engine.push(&sample(i)).unwrap().estimate().is_some() {
                estimates += 1;
            }
        }
    });
    assert_eq!(estimates, 100);
    assert_eq!(allocations, 0);
}
