//! Random forest and random ferns: the posterior of one window (steady state:
//! fitted model, one call per window, cycling through held-out windows) and the
//! fit time, on LB features of the bundled BorealTC subset, z-scored with
//! training statistics.
//!
//! Training rows come from 12 of the 15 runs, queries from the other 3 (every
//! fifth run, starting at the third), so no query is a training row:
//!
//! - `hop100`: the standard framing (128 samples, hop 100): ~400 training rows;
//! - `hop9`: the same runs framed with hop 9: ~4 700 training rows, the size of
//!   the full BorealTC training set that the forest budget (≤ 5 µs per window
//!   with 100 trees) is set for. Overlapping windows make deeper trees than
//!   4 700 independent windows would, so this errs on the slow side.
//!
//! Feature sets: `d36` is all six channels (6 LB bins each), `d6` the thesis's
//! single channel az. Forest: 100 trees (the default), each read-out (F, L, V).
//! Ferns: the defaults (256 tests, n_B = 8, n_P = 100, Fisher, "post") for each
//! test type, "vot", and the grid's largest (640 tests, n_B = 16).
//! The held-out accuracy of each model is printed once, as a sanity check.
//!
//! Measures that survive a shared machine: a posterior's time is the median
//! over sub-batches of 16 windows of the wall time per window (preempted
//! sub-batches are outliers); a fit's is the process CPU time, all threads,
//! from `/proc/self/stat` (Linux; wall time elsewhere), i.e. total work, about
//! twice the wall time on 2 idle cores for the parallel parts.
//!
//! Run: `CARGO_TARGET_DIR=/work/targets/trees cargo bench -p terrain-filter --bench trees`.

// Bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod held_out;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{Criterion, criterion_group, criterion_main};
use terrain_dsp::Channel;
use terrain_filter::classifiers::ferns::{FernParams, FernPosterior, FernTest, RandomFerns};
use terrain_filter::classifiers::forest::{ForestParams, ForestPosterior, RandomForest};
use terrain_filter::{Fit, PosteriorClassifier};

use held_out::{Split, bundled_subset, split};

/// Per-call wall time of `f` over `iters` calls, as criterion's `iter_custom`
/// wants it: the **median** over sub-batches of 16 calls (a few tens of µs each)
/// times `iters`. This machine is shared (load average ~11 on 2 cores while
/// these numbers were taken): a sub-batch that loses its time slice to another
/// process is an outlier the median ignores, where criterion's mean over
/// millisecond samples would count the other processes' time as ours. On an
/// idle machine the median and the mean agree.
fn median_of_sub_batches(iters: u64, mut f: impl FnMut()) -> Duration {
    const SUB: u64 = 16;
    let mut per_call = Vec::with_capacity(iters.div_ceil(SUB) as usize);
    let mut left = iters;
    while left > 0 {
        let m = left.min(SUB);
        let t = Instant::now();
        for _ in 0..m {
            f();
        }
        per_call.push(t.elapsed().as_nanos() as f64 / m as f64);
        left -= m;
    }
    per_call.sort_by(f64::total_cmp);
    Duration::from_nanos((per_call[per_call.len() / 2] * iters as f64) as u64)
}

/// CPU time of the whole process (all threads, user + system), from
/// `/proc/self/stat` fields 14–15 in clock ticks of 10 ms (USER_HZ = 100):
/// a fit runs for 0.1–3 s on 2 rayon threads, so ticks are fine enough, and
/// the total work is what a loaded machine cannot distort.
fn process_cpu_ns() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name, which may hold spaces.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(ticks * 10_000_000)
}

/// A criterion measurement of process CPU time, falling back to wall time.
struct ProcessCpuTime;

static WALL: WallTime = WallTime;

impl Measurement for ProcessCpuTime {
    type Intermediate = (Option<u64>, Instant);
    type Value = u64;

    fn start(&self) -> Self::Intermediate {
        (process_cpu_ns(), Instant::now())
    }

    fn end(&self, (cpu, wall): Self::Intermediate) -> u64 {
        match (cpu, process_cpu_ns()) {
            // A zero would stop criterion; one tick is the resolution.
            (Some(a), Some(b)) => b.saturating_sub(a).max(1),
            _ => wall.elapsed().as_nanos() as u64,
        }
    }

    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }

    fn zero(&self) -> u64 {
        0
    }

    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }

    fn formatter(&self) -> &dyn ValueFormatter {
        WALL.formatter()
    }
}

/// Held-out accuracy (argmax, ties to the lowest index).
fn accuracy(m: &dyn PosteriorClassifier, s: &Split) -> f64 {
    let p = m.predict_batch(&s.test_x).unwrap();
    let right = p
        .chunks_exact(s.k)
        .zip(&s.test_y)
        .filter(|(row, y)| {
            let mut best = 0;
            for j in 1..row.len() {
                if row[j] > row[best] {
                    best = j;
                }
            }
            best == **y as usize
        })
        .count();
    right as f64 / s.test_y.len() as f64
}

fn time_posterior(c: &mut Criterion, name: &str, m: &dyn PosteriorClassifier, s: &Split) {
    eprintln!("{name}: held-out accuracy {:.3}", accuracy(m, s));
    let mut scratch = vec![0.0; m.scratch_len()];
    let mut out = vec![0.0; m.n_classes()];
    let mut rows = s.test_x.chunks_exact(s.d).cycle();
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            median_of_sub_batches(iters, || {
                let q = rows.next().unwrap();
                m.posterior(black_box(q), &mut scratch, &mut out).unwrap();
                black_box(&out);
            })
        })
    });
}

const SIX: [Channel; 6] = Channel::SIX_AXES;

/// Every fern test type and its name in the benchmark ids.
const FERN_TESTS: [(FernTest, &str); 4] = [
    (FernTest::FisherLda, "fisher"),
    (FernTest::Compare, "compare"),
    (FernTest::RandomLinear, "random_linear"),
    (FernTest::LinearSvm, "linear_svm"),
];

fn posteriors(c: &mut Criterion) {
    let data = bundled_subset();
    for (channels, hop) in [
        (SIX.to_vec(), 100),
        (SIX.to_vec(), 9),
        (vec![Channel::Az], 9),
    ] {
        let s = split(&data, channels, hop);
        let t = s.training_set();
        let tag = s.tag();
        let forest = RandomForest::fit(&t, &ForestParams::default(), 0).unwrap();
        eprintln!(
            "{tag}: {} training rows, {} queries; forest of {} nodes",
            s.train_y.len(),
            s.test_y.len(),
            forest.n_nodes()
        );
        for (kind, name) in [
            (ForestPosterior::Vote, "vote"),
            (ForestPosterior::Frequency, "frequency"),
            (ForestPosterior::Laplace, "laplace"),
        ] {
            let f = forest.clone().with_posterior(kind);
            time_posterior(c, &format!("forest100_{name}/{tag}"), &f, &s);
        }
        if s.d == 6 {
            // The az-only rows are there for the forest budget's lower end.
            continue;
        }
        for (test, name) in FERN_TESTS {
            let params = FernParams {
                test,
                ..FernParams::default()
            };
            let ferns = RandomFerns::fit(&t, &params, 0).unwrap();
            time_posterior(c, &format!("ferns256_b8_{name}_post/{tag}"), &ferns, &s);
            if test == FernTest::FisherLda {
                let vote = ferns.with_posterior(FernPosterior::Vote);
                time_posterior(c, &format!("ferns256_b8_{name}_vot/{tag}"), &vote, &s);
            }
        }
        let largest = FernParams {
            n_tests: 640,
            tests_per_fern: 16,
            ..FernParams::default()
        };
        let ferns = RandomFerns::fit(&t, &largest, 0).unwrap();
        time_posterior(c, &format!("ferns640_b16_fisher_post/{tag}"), &ferns, &s);
    }
}

fn fits(c: &mut Criterion<ProcessCpuTime>) {
    let data = bundled_subset();
    let mut g = c.benchmark_group("fit");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for hop in [100, 9] {
        let s = split(&data, SIX.to_vec(), hop);
        let t = s.training_set();
        let tag = s.tag();
        g.bench_function(format!("forest100/{tag}"), |b| {
            b.iter(|| RandomForest::fit(&t, &ForestParams::default(), black_box(0)).unwrap())
        });
        for (test, name) in FERN_TESTS {
            let params = FernParams {
                test,
                ..FernParams::default()
            };
            g.bench_function(format!("ferns256_b8_{name}/{tag}"), |b| {
                b.iter(|| RandomFerns::fit(&t, &params, black_box(0)).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(posterior_benches, posteriors);
criterion_group! {
    name = fit_benches;
    config = Criterion::default().with_measurement(ProcessCpuTime);
    targets = fits
}
criterion_main!(posterior_benches, fit_benches);
