//! Steady-state cost of the feature path per window (ISSUE targets: framer +
//! DAS + LB ≤ 2 µs for one channel, ≤ 8 µs for six; within about 3× of the
//! 128-point real FFT alone).
//!
//! "Per window" means: push one hop (100 readings) into the framer, then compute
//! the features of the window that completes: exactly the work of the streaming
//! path for one window.
//!
//! Run: `cargo bench -p terrain-dsp --bench features`

// Test and bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use realfft::RealFftPlanner;
use terrain_dsp::{
    AmplitudeSpectrum, Channel, FeatureConfig, FeatureKind, FeatureStream, ImuReading, LogBinning,
};

fn readings(n: usize) -> Vec<ImuReading> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.01;
            ImuReading {
                timestamp_ns: i as u64 * 10_000_000,
                accel: [
                    0.3 * (13.0 * t).sin(),
                    0.2 * (29.0 * t).cos(),
                    9.81 + 0.5 * (41.0 * t).sin(),
                ],
                gyro: [
                    0.01 * (7.0 * t).sin(),
                    0.02 * t.cos(),
                    0.03 * (3.0 * t).sin(),
                ],
            }
        })
        .collect()
}

fn bench_stream(c: &mut Criterion, name: &str, channels: Vec<Channel>, kind: FeatureKind) {
    let config = FeatureConfig {
        channels,
        features: kind,
        ..FeatureConfig::default()
    };
    let hop = config.hop;
    let mut stream = FeatureStream::new(config).unwrap();
    // A small pool of readings (in cache, as samples arriving over IPC are),
    // restamped on the fly so that time keeps increasing across iterations.
    let pool = readings(4096);
    let mut next = 0usize;
    let mut t_ns = 0u64;
    let mut push = |stream: &mut FeatureStream| {
        let mut r = pool[next];
        next = if next + 1 == pool.len() { 0 } else { next + 1 };
        r.timestamp_ns = t_ns;
        t_ns += 10_000_000;
        stream.push(&r).unwrap().window_ready
    };
    for _ in 0..128 {
        push(&mut stream);
    }
    c.bench_function(name, |b| {
        b.iter(|| {
            let mut ready = false;
            for _ in 0..hop {
                ready = push(&mut stream);
            }
            assert!(ready);
            black_box(stream.features()[0])
        })
    });
}

fn kernels(c: &mut Criterion) {
    let x: Vec<f64> = readings(128).iter().map(|r| r.accel[2]).collect();

    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(128);
    let mut input = x.clone();
    let mut spectrum = fft.make_output_vec();
    let mut scratch = fft.make_scratch_vec();
    c.bench_function("realfft 128 alone", |b| {
        b.iter(|| {
            input.copy_from_slice(&x);
            fft.process_with_scratch(&mut input, &mut spectrum, &mut scratch)
                .unwrap();
            black_box(spectrum[3])
        })
    });

    let mut das = AmplitudeSpectrum::new(128).unwrap();
    let mut a = vec![0.0; 64];
    c.bench_function("DAS 128", |b| {
        b.iter(|| {
            das.compute(black_box(&x), &mut a).unwrap();
            black_box(a[3])
        })
    });
    let lb = LogBinning::new(64).unwrap();
    let mut out = [0.0; 6];
    c.bench_function("LB of a DAS", |b| {
        b.iter(|| {
            lb.compute(black_box(&a), &mut out).unwrap();
            black_box(out[3])
        })
    });

    bench_stream(
        c,
        "window: framer + DAS + LB, 1 channel (az)",
        vec![Channel::Az],
        FeatureKind::Lb,
    );
    bench_stream(
        c,
        "window: framer + DAS + LB, 6 channels",
        Channel::SIX_AXES.to_vec(),
        FeatureKind::Lb,
    );
    bench_stream(
        c,
        "window: framer + DAS, 6 channels",
        Channel::SIX_AXES.to_vec(),
        FeatureKind::Das,
    );
}

criterion_group!(benches, kernels);
criterion_main!(benches);
