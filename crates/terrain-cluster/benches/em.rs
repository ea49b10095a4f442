#![allow(clippy::unwrap_used, clippy::expect_used)]
//! EM kernels on 100 000 windows × 6 features × k = 5 (the size of a long drive).
//!
//! - `gmm_em/iteration`: one GMM-EM iteration, i.e. an E-step
//!   ([`GaussianMixture::posteriors`], log-densities, log-normalisation and the
//!   log-likelihood) plus an M-step ([`GaussianMixture::m_step`], weights, means
//!   and centred covariances with their Cholesky factors). Compare with
//!   `benches/python/gmm_iteration.py`, which times scikit-learn's
//!   `GaussianMixture._e_step` + `_m_step` on the same data and model.
//! - `mrf_em/100_iterations_s8` and `_s2`: `MrfEm::fit` with S = 8 (resp. the
//!   default S = 2), `max_iter` 100 and `tol` 0, i.e. 101 E-steps (with the
//!   neighbour mixtures and the L2 objective) and 100 M-steps, from the same
//!   model (the run is checked to do all 100).
//!
//! Before each group, the wall and the process CPU time (all threads) per call
//! are printed: on a loaded machine, CPU time / threads estimates the idle wall
//! time better than criterion's wall clock.
//!
//! Data: five classes in patches of 40 windows, Gaussian noise from SplitMix64 +
//! Box–Muller (identical in the Python script). The model is the member
//! statistics of the true labels. Steady state: inputs are built once, outside
//! the timed closures; the timed code allocates its outputs as the library does.
//!
//! Run: `CARGO_TARGET_DIR=/work/targets/cluster cargo bench -p terrain-cluster --bench em`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use terrain_cluster::{GaussianMixture, MrfEm, MrfEmParams};

#[path = "common/cpu.rs"]
mod cpu;
use cpu::cpu_seconds;

const N: usize = 100_000;
const D: usize = 6;
const K: usize = 5;
const PATCH: usize = 40;

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in (0, 1]: 53 random bits, plus one ulp so that ln never sees 0.
fn uniform(i: u64) -> f64 {
    ((splitmix64(i) >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
}

/// The synthetic drive: (x, true labels). Mirrors `benches/python/gmm_iteration.py`.
fn drive() -> (Vec<f64>, Vec<u32>) {
    let mut x = Vec::with_capacity(N * D);
    let mut labels = Vec::with_capacity(N);
    for i in 0..N {
        let c = ((i / PATCH) * 3 + (i / (PATCH * 7))) % K;
        labels.push(c as u32);
        for j in 0..D {
            let e = 2 * (i * D + j) as u64;
            let (u1, u2) = (uniform(e), uniform(e + 1));
            let z = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
            let mean = ((c * 7 + j * 3) % 5) as f64;
            x.push(mean + (1.2 + 0.1 * j as f64) * z);
        }
    }
    (x, labels)
}

/// Wall and CPU seconds of `f`, printed: on a loaded machine the CPU time
/// divided by the threads used is the better estimate of the idle wall time.
fn report<T>(what: &str, reps: usize, mut f: impl FnMut() -> T) {
    let c0 = cpu_seconds();
    let t0 = std::time::Instant::now();
    for _ in 0..reps {
        black_box(f());
    }
    let wall = t0.elapsed().as_secs_f64() / reps as f64;
    let cpu = c0.zip(cpu_seconds()).map(|(a, b)| (b - a) / reps as f64);
    eprintln!(
        "{what}: wall {:.2} ms, cpu {} per call ({} rayon threads)",
        1e3 * wall,
        cpu.map_or("n/a".into(), |c| format!("{:.2} ms", 1e3 * c)),
        rayon::current_num_threads()
    );
}

fn em(c: &mut Criterion) {
    let (x, labels) = drive();
    eprintln!("data: {N} x {D}, k = {K}; x[0, :3] = {:?}", &x[..3]);
    let model = GaussianMixture::from_labels(&x, D, &labels, K, 1e-6).expect("model");
    let (posteriors, _) = model.posteriors(&x, D).expect("posteriors");

    report("gmm_em iteration", 20, || {
        let (p, _) = model.posteriors(&x, D).expect("e-step");
        GaussianMixture::m_step(&x, D, &p, 1e-6, 1).expect("m-step")
    });
    let mut g = c.benchmark_group("gmm_em");
    g.sample_size(30);
    g.bench_function("iteration", |b| {
        b.iter(|| {
            let (p, ll) = model.posteriors(black_box(&x), D).expect("e-step");
            let m = GaussianMixture::m_step(&x, D, &p, 1e-6, 1).expect("m-step");
            black_box((m, ll))
        })
    });
    g.bench_function("e_step", |b| {
        b.iter(|| black_box(model.posteriors(black_box(&x), D).expect("e-step")))
    });
    g.bench_function("m_step", |b| {
        b.iter(|| {
            black_box(
                GaussianMixture::m_step(black_box(&x), D, &posteriors, 1e-6, 1).expect("m-step"),
            )
        })
    });
    g.finish();

    for s in [8, 2] {
        let params = MrfEmParams {
            max_iter: 100,
            tol: 0.0,
            ..MrfEmParams::new(s)
        };
        let check = MrfEm::fit(&x, D, &[N], &model, &params).expect("mrf");
        eprintln!(
            "mrf_em S={s}: {} M-steps, L2 {:.6e} → {:.6e}",
            check.iterations,
            check.objective[0],
            check.final_objective()
        );
        report(&format!("mrf_em S={s} 100 iterations"), 2, || {
            MrfEm::fit(&x, D, &[N], &model, &params).expect("mrf")
        });
        let mut g = c.benchmark_group("mrf_em");
        g.sample_size(10);
        g.measurement_time(Duration::from_secs(15));
        g.bench_function(format!("100_iterations_s{s}"), |b| {
            b.iter(|| black_box(MrfEm::fit(black_box(&x), D, &[N], &model, &params).expect("mrf")))
        });
        g.finish();
    }
}

criterion_group!(benches, em);
criterion_main!(benches);
