//! `terrain-lab ceiling`: how far can Gaussian clustering of these features
//! go? An in-sample
//! supervised ceiling for the clustering experiment of
//! `docs/results/clustering.md`.
//!
//! On each artificial BorealTC path (patches of δ windows, k = 5) this fits,
//! beside the unsupervised GMM-EM → MRF-EM pipeline of the report, the five
//! *class* Gaussians from the true labels of that same path (a QDA fitted
//! in sample: no clustering can beat its likelihood structure by much), and
//! runs MRF-EM from that oracle model. If the oracle's TPR is below the
//! target, the target is out of reach of any Gaussian clustering of these
//! features; if MRF-EM started at the oracle drifts below it, the
//! unsupervised objective prefers other structure than terrain.
//!
//! ```text
//! cargo run --release -p terrain-lab -- ceiling --input ../shared/data/borealtc \
//!     --channels az --reruns 20 --patch-len 16
//! ```
//!
//! The Markdown tables go to stdout; `docs/results/clustering-ceiling.md`
//! holds them with their discussion.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use rayon::prelude::*;
use terrain_cli::{ChannelArg, channels_of};
use terrain_cluster::{GaussianMixture, MrfEm, MrfEmParams, MrfLabels, NeighbourKernel};
use terrain_dsp::log_space::argmax;
use terrain_dsp::{DEFAULT_RIDGE, FeatureConfig, FeatureKind};
use terrain_eval::dataset::{extract_windows, open};
use terrain_eval::paths::{WindowPool, rerun_seeds};

use crate::clustering::{PathFit, gather_rows, path_of, score};

/// Arguments of `terrain-lab ceiling`.
#[derive(Debug, Args)]
pub struct CeilingArgs {
    /// A BorealTC folder (the full set: ../shared/data/borealtc).
    #[arg(long, short)]
    pub input: PathBuf,
    /// Channels of the LB features, comma-separated, or `all` (the six axes).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "az")]
    pub channels: Vec<ChannelArg>,
    /// Random path reruns (seeds from 0).
    #[arg(long, default_value_t = 50)]
    pub reruns: usize,
    /// Patch length δ (windows).
    #[arg(long, default_value_t = 16)]
    pub patch_len: usize,
}

const ROWS: [&str; 12] = [
    "GMM-EM (PCA-MRF init)",
    "MRF-EM (S̄) from the GMM",
    "class Gaussians from the true labels (in-sample QDA)",
    "MRF-EM (S̄) from the class Gaussians",
    "MRF-EM, tolerance 1e-6 instead of 1e-3",
    "MRF-EM, β = 1",
    "MRF-EM, β = 2",
    "MRF-EM, S = 2",
    "MRF-EM, S = 4",
    "MRF-EM, labels argmax p instead of q (A32)",
    "MRF-EM, box kernel",
    "MRF-EM from the initial model (no GMM-EM first)",
];

fn one_path(x: &[f64], d: usize, truth: &[u32], k: usize, seed: u64) -> Result<Vec<(f64, f64)>> {
    let PathFit {
        x,
        seq,
        start,
        gmm,
        s,
        mrf,
    } = PathFit::new(x, d, truth.len(), k, seed)?;
    let oracle = GaussianMixture::from_labels(&x, d, truth, k, DEFAULT_RIDGE)?;
    let (post, _) = oracle.posteriors(&x, d)?;
    let oracle_labels: Vec<u32> = post
        .as_slice()
        .chunks_exact(k)
        .map(|r| argmax(r) as u32)
        .collect();
    let from_oracle = MrfEm::fit(&x, d, &seq, &oracle, &MrfEmParams::new(s.size))?;
    let mut rows = vec![
        score(truth, &gmm.labels)?,
        score(truth, &mrf.labels)?,
        score(truth, &oracle_labels)?,
        score(truth, &from_oracle.labels)?,
    ];
    let base = MrfEmParams::new(s.size);
    let variants = [
        MrfEmParams { tol: 1e-6, ..base },
        MrfEmParams { beta: 1.0, ..base },
        MrfEmParams { beta: 2.0, ..base },
        MrfEmParams::new(2),
        MrfEmParams::new(4),
        MrfEmParams {
            labels: MrfLabels::Posterior,
            ..base
        },
        MrfEmParams {
            kernel: NeighbourKernel::Box,
            ..base
        },
    ];
    for p in &variants {
        rows.push(score(
            truth,
            &MrfEm::fit(&x, d, &seq, &gmm.model, p)?.labels,
        )?);
    }
    let direct = MrfEm::fit(&x, d, &seq, &start.model, &base)?;
    rows.push(score(truth, &direct.labels)?);
    Ok(rows)
}

/// Runs the ceiling on every path and prints the table.
pub fn run(a: &CeilingArgs) -> Result<()> {
    let (reruns, delta) = (a.reruns, a.patch_len);
    // The channels as typed, for the table's heading.
    let channels = a
        .channels
        .iter()
        .filter_map(|c| c.to_possible_value().map(|v| v.get_name().to_owned()))
        .collect::<Vec<_>>()
        .join(",");
    let config = FeatureConfig {
        channels: channels_of(&a.channels)?,
        features: FeatureKind::Lb,
        window: 128,
        hop: 100,
        sample_rate_hz: 100.0,
        ..FeatureConfig::default()
    };
    config.validate()?;
    let data = open(std::slice::from_ref(&a.input))?;
    let set = extract_windows(&data, &config)?;
    let labels = set.labels()?;
    let k = set.class_names.len();
    let all: Vec<usize> = (0..set.len()).collect();
    let pool = WindowPool::new(&labels, &set.run, &all)?;
    let d = set.dim();
    let results: Vec<Result<Vec<(f64, f64)>>> = rerun_seeds(0, reruns)
        .par_iter()
        .map(|&seed| {
            let (windows, truth) = path_of(&pool, delta, seed, None)?;
            let x = gather_rows(&set.features, d, &windows);
            one_path(&x, d, &truth, k, seed)
        })
        .collect();
    let (ok, failed): (Vec<_>, Vec<_>) = results.into_iter().partition(Result::is_ok);
    let ok: Vec<Vec<(f64, f64)>> = ok.into_iter().filter_map(Result::ok).collect();
    if ok.is_empty() {
        bail!("every path failed");
    }
    let n = ok.len() as f64;
    println!(
        "LB of {channels} ({d} columns), δ = {delta}, k = {k}, {} paths ({} failed)",
        ok.len(),
        failed.len()
    );
    println!("| model | TPR | AMI |\n|---|---|---|");
    for (j, name) in ROWS.iter().enumerate() {
        let tpr = ok.iter().map(|r| r[j].0).sum::<f64>() / n;
        let ami = ok.iter().map(|r| r[j].1).sum::<f64>() / n;
        println!("| {name} | {tpr:.3} | {ami:.3} |");
    }
    Ok(())
}
