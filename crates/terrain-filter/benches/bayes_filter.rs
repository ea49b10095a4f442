//! One step of the posterior Bayes filter (`PosteriorBayesFilter::step`:
//! renormalisation, window push, `M·p`, normalisation, MSPRT and the adaptive
//! window update; the input is a `Posterior` checked once beforehand, as the
//! engine checks it once after the classifier), steady state, for k = 5 and k = 8 (and k = 16 for
//! reference) with each transition scheme: static, constant windows w = 8 and
//! w = 32, adaptive. Target: ≤ 200 ns per step for k ≤ 8 (issue 4).
//!
//! The input cycles through 4096 synthetic classifier posteriors of a path with
//! patches of 8 windows, 85 % of them peaked on the true class and 15 % on a
//! random class, with random confidences, so that every branch of Fig. 4.2 and
//! the window trimming occur at realistic rates. The filter is warmed over the
//! whole cycle before timing.
//!
//! Two groups time the same steps: `bayes_filter_step` in wall-clock time
//! (criterion's default) and `bayes_filter_step_cpu` in the CPU time of the
//! benchmark thread (`/proc/thread-self/schedstat`, Linux), which is what to
//! read on a shared, loaded machine: wall time there includes the time the
//! thread waits for a core. That clock advances only at scheduler events, so the
//! group takes flat samples of ~0.1 s (10 s per benchmark).
//!
//! Run: `CARGO_TARGET_DIR=/work/targets/filter cargo bench -p terrain-filter --bench bayes_filter`.

// Bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::hint::black_box;

use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrain_filter::bayes_filter::{
    BayesFilterParams, DEFAULT_SUM_TOLERANCE, PosteriorBayesFilter, Posteriors, TransitionScheme,
};

const CYCLE: usize = 4096;

fn posteriors(k: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(CYCLE * k);
    let mut class = 0;
    for t in 0..CYCLE {
        if t % 8 == 0 {
            class = rng.random_range(0..k);
        }
        let shown = if rng.random_bool(0.15) {
            rng.random_range(0..k)
        } else {
            class
        };
        let mut row: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..1.0)).collect();
        row[shown] += rng.random_range(0.5..4.0);
        let s: f64 = row.iter().sum();
        out.extend(row.iter().map(|x| x / s));
    }
    out
}

/// CPU time of the calling thread in ns, from `/proc/thread-self/schedstat`
/// (first field: time spent on a CPU).
struct ThreadCpuTime {
    wall: WallTime,
}

fn thread_cpu_ns() -> u64 {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    stat.split_whitespace().next().unwrap().parse().unwrap()
}

impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = u64;

    fn start(&self) -> u64 {
        thread_cpu_ns()
    }

    fn end(&self, start: u64) -> u64 {
        thread_cpu_ns().saturating_sub(start)
    }

    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }

    fn zero(&self) -> u64 {
        0
    }

    fn to_f64(&self, value: &u64) -> f64 {
        *value as f64
    }

    fn formatter(&self) -> &dyn ValueFormatter {
        // Values are nanoseconds, as for wall time.
        self.wall.formatter()
    }
}

fn bench(c: &mut Criterion) {
    steps(c, "bayes_filter_step", SamplingMode::Auto);
}

fn bench_cpu(c: &mut Criterion<ThreadCpuTime>) {
    // Flat sampling: every sample runs ~0.1 s, far above the clock's granularity.
    steps(c, "bayes_filter_step_cpu", SamplingMode::Flat);
}

fn steps<M: Measurement>(c: &mut Criterion<M>, name: &str, mode: SamplingMode) {
    let mut group = c.benchmark_group(name);
    group.sampling_mode(mode);
    for k in [5, 8, 16] {
        let input = Posteriors::new(posteriors(k, 42), k, DEFAULT_SUM_TOLERANCE).unwrap();
        for scheme in [
            TransitionScheme::Static,
            TransitionScheme::ConstantWindow(8),
            TransitionScheme::ConstantWindow(32),
            TransitionScheme::AdaptiveWindow,
            TransitionScheme::ExpectedDwell(30),
        ] {
            let params = BayesFilterParams::new(k)
                .with_scheme(scheme)
                .with_threshold(0.76);
            let mut filter = PosteriorBayesFilter::new(params).unwrap();
            for i in 0..input.len() {
                filter.step(input.get(i).unwrap()).unwrap();
            }
            let mut rows = (0..input.len()).cycle().map(|i| input.get(i).unwrap());
            group.bench_function(format!("k={k}/{scheme}"), |b| {
                b.iter(|| {
                    let row = rows.next().unwrap();
                    black_box(filter.step(black_box(row)).unwrap())
                });
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_group! {
    name = benches_cpu;
    config = Criterion::default()
        .with_measurement(ThreadCpuTime { wall: WallTime })
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(10));
    targets = bench_cpu
}
criterion_main!(benches, benches_cpu);
