#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The whole `--k auto` estimate on one hour of driving: every k-estimation
//! method of Ch. 9 on the same 3 600 windows, k ≤ 10, timed end to end
//! (issue 7's target: ≤ 10 s on the 2-core machine).
//!
//! Data: BorealTC's `az` channel (M = 128, hop 100), all runs, cut into an
//! artificial path of patches of 16 windows (global shuffle, seed 0; the
//! patch length of the k-estimation targets), and the first `--windows` of
//! it as one time-ordered sequence. The clustering features are LB (§9.4.1);
//! consensus builds its representations from the DAS and raw windows of the
//! same windows ([`SpectralWindows`]).
//!
//! Each method is run `--reps` times (after one untimed warm-up run if
//! `--warmup`); wall time and process CPU time (all threads) per run are
//! printed with k̂ and every candidate's score, and the load average before
//! and after. consensus-ARI and consensus-AMI come out of one consensus run
//! (the library computes both indices); both are timed, as the CLI runs
//! one of them.
//!
//! Run: `cargo bench -p terrain-cluster
//! --bench k_estimation -- [--data DIR] [--windows 3600] [--k-max 10]
//! [--methods bic,xmeans,gmeans,pgmeans,consensus-ari,consensus-ami] [--reps 1]`.
//! `DIR` defaults to `../shared/data/borealtc` beside the workspace, else the
//! bundled `data/borealtc-mini` (about 500 windows).

use std::path::PathBuf;
use std::time::Instant;

use terrain_cluster::feature_selection::SpectralWindows;
use terrain_cluster::k_estimation::{KInput, KMethod, KParams, estimate_k_with};
use terrain_dsp::{FeatureConfig, FeatureKind};
use terrain_eval::dataset::{extract_windows, open};
use terrain_eval::paths::{ArtificialPathParams, Construction, WindowPool, artificial_path};

#[path = "common/cpu.rs"]
mod cpu;
use cpu::cpu_seconds;

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

struct Args {
    data: PathBuf,
    windows: usize,
    k_max: usize,
    methods: Vec<KMethod>,
    reps: usize,
    warmup: bool,
    seed: u64,
}

fn args() -> Args {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let full = root.join("../shared/data/borealtc");
    let mut a = Args {
        data: if full.is_dir() {
            full
        } else {
            root.join("data/borealtc-mini")
        },
        windows: 3600,
        k_max: 10,
        methods: KMethod::ALL.to_vec(),
        reps: 1,
        warmup: false,
        seed: 0,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().unwrap_or_else(|| panic!("{flag} needs a value"));
        match flag.as_str() {
            "--data" => a.data = value().into(),
            "--windows" => a.windows = value().parse().unwrap(),
            "--k-max" => a.k_max = value().parse().unwrap(),
            "--reps" => a.reps = value().parse().unwrap(),
            "--seed" => a.seed = value().parse().unwrap(),
            "--warmup" => a.warmup = true,
            "--methods" => {
                a.methods = value()
                    .split(',')
                    .map(|m| KMethod::from_name(m).unwrap())
                    .collect();
            }
            // `cargo bench` passes --bench to every bench binary.
            "--bench" => {}
            other => panic!("unknown argument {other}"),
        }
    }
    a
}

fn main() {
    let a = args();
    let data = open(std::slice::from_ref(&a.data)).unwrap();
    let lb_config = FeatureConfig {
        features: FeatureKind::Lb,
        ..FeatureConfig::default()
    };
    let lb_set = extract_windows(&data, &lb_config).unwrap();
    let spectra = SpectralWindows::extract(&data, &lb_config).unwrap();
    assert_eq!(spectra.len(), lb_set.len());
    let labels = lb_set.labels().unwrap();
    let everything: Vec<usize> = (0..labels.len()).collect();
    let pool = WindowPool::new(&labels, &lb_set.run, &everything).unwrap();
    let path = artificial_path(
        &pool,
        &ArtificialPathParams {
            patch_len: 16,
            construction: Construction::GlobalShuffle,
            seed: 0,
        },
    )
    .unwrap();
    let rows: Vec<usize> = path.windows().iter().copied().take(a.windows).collect();
    let n = rows.len();
    let gather = |x: &[f64], w: usize| -> Vec<f64> {
        rows.iter()
            .flat_map(|&i| x[i * w..(i + 1) * w].iter().copied())
            .collect()
    };
    let lb = gather(&lb_set.features, lb_set.dim());
    let das = gather(&spectra.das, spectra.das_bins);
    let windows = gather(&spectra.windows, spectra.window);
    let seq = [n];
    let own = SpectralWindows {
        das,
        das_bins: spectra.das_bins,
        windows,
        window: spectra.window,
        per_recording: vec![n],
        sequences: seq.to_vec(),
    };
    let input = KInput {
        x: &lb,
        d: lb_set.dim(),
        sequences: &seq,
        spectra: Some(own.data()),
    };
    let classes = {
        let mut l: Vec<u32> = rows.iter().map(|&i| labels[i]).collect();
        l.sort_unstable();
        l.dedup();
        l.len()
    };
    println!(
        "k_estimation: {} ({} windows of {} runs) → path of {n} windows, {classes} terrains, \
         patches of 16; LB d = {}, DAS {} bins; k ≤ {}; {} rayon threads; load {}",
        a.data.display(),
        lb_set.len(),
        data.recordings.len(),
        lb_set.dim(),
        own.das_bins,
        a.k_max,
        rayon::current_num_threads(),
        load_average()
    );
    for &method in &a.methods {
        let params = KParams::new(method, a.k_max, a.seed);
        if a.warmup {
            estimate_k_with(&input, &params).unwrap();
        }
        for rep in 0..a.reps {
            let (c0, t0) = (cpu_seconds(), Instant::now());
            let est = estimate_k_with(&input, &params).unwrap();
            let wall = t0.elapsed().as_secs_f64();
            let cpu = cpu_seconds().zip(c0).map(|(b, a)| b - a);
            let scores: Vec<String> = est
                .scores
                .iter()
                .map(|(k, s)| format!("{k}:{s:.4}"))
                .collect();
            println!(
                "{:>14} rep {rep}: {wall:8.3} s wall, {} CPU, k̂ = {}{}  [{}]",
                method.name(),
                cpu.map_or("?".into(), |c| format!("{c:7.2} s")),
                est.k,
                if est.capped { " (capped)" } else { "" },
                scores.join(" ")
            );
        }
    }
    println!("load after: {}", load_average());
}
