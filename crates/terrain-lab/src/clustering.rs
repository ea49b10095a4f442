//! `terrain-lab clustering`: Tables 6.1–6.4 and 7.1–7.2 of the dissertation,
//! TPR against patch length for GMM and MRF, on BorealTC paths; and what the
//! three experiments on artificial paths share (`clustering`, `selection`,
//! `k`): their options ([`PathArgs`]) and the paths ([`path_of`]).
//!
//! Every rerun builds an artificial path over all BorealTC windows (patches of
//! δ consecutive windows of one run, one patch per class per round, A7/A8),
//! z-scores the path, and clusters it with k = 5 known: GMM-EM and MRF-EM from
//! the same initial model, MRF-EM with the estimated S̄ and with fixed S, and
//! (at δ = 16) every initialisation of chapter 7. Scores are the
//! Hungarian-matched average per-class TPR and AMI (sqrt), averaged over
//! reruns.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use rayon::prelude::*;
use terrain_cli::FeatureOpts;
use terrain_cluster::{
    GmmEm, GmmEmParams, Init, InitParams, InitialModel, MrfEm, MrfEmParams, NeighbourSize,
    NeighbourSizeParams,
};
use terrain_dsp::ZScore;
use terrain_eval::dataset::{extract_windows, open};
use terrain_eval::metrics::{adjusted_mutual_information, hungarian_tpr};
use terrain_eval::paths::{
    ArtificialPathParams, Construction, WindowPool, artificial_path, rerun_seeds,
};

use crate::plots::{Axes, BLUE, RED, Series, line_chart};
use crate::report::{check_report, create_parent, report_head, write_report};

/// The options every experiment on BorealTC paths shares (`clustering`,
/// `selection`, `k`, `filter`).
#[derive(Debug, Args)]
pub struct PathArgs {
    /// A BorealTC folder (the full set: ../shared/data/borealtc).
    #[arg(long, short)]
    pub input: PathBuf,
    /// Random path reruns per setting.
    #[arg(long, default_value_t = 50)]
    pub reruns: usize,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Feature options.
    #[command(flatten)]
    pub feature: FeatureOpts,
    /// The Markdown report (the SVG plot goes beside it).
    #[arg(long)]
    pub report: PathBuf,
    /// Replace an existing report (the input is never replaced).
    #[arg(long)]
    pub force: bool,
}

/// The path of the experiments at one patch length (`selection`, `k`).
#[derive(Debug, Args)]
pub struct PatchArgs {
    /// Patch length δ (windows).
    #[arg(long, default_value_t = 16)]
    pub patch_len: usize,
    /// Keep only the first N windows of every path (whole patches), to bound
    /// the cost; the report says so.
    #[arg(long)]
    pub max_path_windows: Option<usize>,
}

impl PatchArgs {
    /// [`path_of`] with these options.
    pub fn path_of(&self, pool: &WindowPool<'_>, seed: u64) -> Result<(Vec<usize>, Vec<u32>)> {
        path_of(pool, self.patch_len, seed, self.max_path_windows)
    }
}

/// Arguments of `terrain-lab clustering`.
#[derive(Debug, Args)]
pub struct ClusteringArgs {
    /// Input, reruns, seed, features and report.
    #[command(flatten)]
    pub paths: PathArgs,
}

const PATCHES: [usize; 6] = [1, 2, 4, 8, 16, 32];
const FIXED_S: [usize; 5] = [2, 4, 8, 16, 32];
const INITS: [(&str, Init); 6] = [
    ("random", Init::Random),
    ("kmeans", Init::KMeans),
    ("pca", Init::Pca),
    ("pca-kmeans", Init::PcaKMeans),
    ("pca-gmm", Init::PcaGmm),
    ("pca-mrf", Init::PcaMrf),
];

#[derive(Default, Clone)]
struct Scores {
    gmm: (f64, f64),
    mrf_auto: (f64, f64),
    s_bar: f64,
    mrf_fixed: Vec<(f64, f64)>,
    inits: Vec<(f64, f64)>,
}

/// The Hungarian-matched average per-class TPR and the AMI of `labels`
/// against `truth`.
pub fn score(truth: &[u32], labels: &[u32]) -> Result<(f64, f64)> {
    Ok((
        hungarian_tpr(truth, labels)?.tpr(),
        adjusted_mutual_information(truth, labels)?,
    ))
}

/// The report's pipeline on one path of `windows` windows (one sequence):
/// the features z-scored on the path, the PCA-MRF initial model, GMM-EM from
/// it, the estimated neighbour size S̄, and MRF-EM (S̄) from the converged GMM.
pub struct PathFit {
    /// The z-scored features.
    pub x: Vec<f64>,
    /// The sequence lengths: the whole path.
    pub seq: [usize; 1],
    /// The PCA-MRF initial model.
    pub start: InitialModel,
    /// GMM-EM from the initial model.
    pub gmm: GmmEm,
    /// The estimated neighbour size S̄.
    pub s: NeighbourSize,
    /// MRF-EM with S̄ from the GMM.
    pub mrf: MrfEm,
}

impl PathFit {
    /// Runs the pipeline on the row-major `windows × d` features `x` with k
    /// clusters; `seed` seeds the initial model and the S̄ estimate.
    pub fn new(x: &[f64], d: usize, windows: usize, k: usize, seed: u64) -> Result<Self> {
        let z = ZScore::fit(x, d)?;
        let mut x = x.to_vec();
        z.transform(&mut x)?;
        let seq = [windows];
        let start = InitialModel::fit(
            &x,
            d,
            &seq,
            &InitParams {
                seed,
                ..InitParams::new(k, Init::PcaMrf)
            },
        )?;
        let gmm = GmmEm::fit(&x, d, &GmmEmParams::from_model(start.model.clone()))?;
        let s = NeighbourSize::estimate(
            &x,
            d,
            &seq,
            &NeighbourSizeParams {
                seed,
                ..NeighbourSizeParams::new(k)
            },
        )?;
        let mrf = MrfEm::fit(&x, d, &seq, &gmm.model, &MrfEmParams::new(s.size))?;
        Ok(PathFit {
            x,
            seq,
            start,
            gmm,
            s,
            mrf,
        })
    }
}

fn one_path(
    x: &[f64],
    d: usize,
    truth: &[u32],
    k: usize,
    seed: u64,
    with_inits: bool,
) -> Result<Scores> {
    let PathFit {
        x,
        seq,
        gmm,
        s,
        mrf,
        ..
    } = PathFit::new(x, d, truth.len(), k, seed)?;
    let mut out = Scores {
        gmm: score(truth, &gmm.labels)?,
        mrf_auto: score(truth, &mrf.labels)?,
        s_bar: s.size as f64,
        ..Scores::default()
    };
    for &sf in &FIXED_S {
        let m = MrfEm::fit(&x, d, &seq, &gmm.model, &MrfEmParams::new(sf))?;
        out.mrf_fixed.push(score(truth, &m.labels)?);
    }
    if with_inits {
        for (_, init) in INITS {
            let start = InitialModel::fit(
                &x,
                d,
                &seq,
                &InitParams {
                    seed,
                    ..InitParams::new(k, init)
                },
            )?;
            let g = GmmEm::fit(&x, d, &GmmEmParams::from_model(start.model))?;
            let m = MrfEm::fit(&x, d, &seq, &g.model, &MrfEmParams::new(s.size))?;
            out.inits.push(score(truth, &m.labels)?);
        }
    }
    Ok(out)
}

fn mean(v: &[Scores]) -> Scores {
    let n = v.len().max(1) as f64;
    let add = |a: (f64, f64), b: (f64, f64)| (a.0 + b.0 / n, a.1 + b.1 / n);
    let mut m = Scores {
        mrf_fixed: vec![(0.0, 0.0); FIXED_S.len()],
        inits: vec![(0.0, 0.0); v.first().map_or(0, |s| s.inits.len())],
        ..Scores::default()
    };
    for s in v {
        m.gmm = add(m.gmm, s.gmm);
        m.mrf_auto = add(m.mrf_auto, s.mrf_auto);
        m.s_bar += s.s_bar / n;
        for (a, b) in m.mrf_fixed.iter_mut().zip(&s.mrf_fixed) {
            *a = add(*a, *b);
        }
        for (a, b) in m.inits.iter_mut().zip(&s.inits) {
            *a = add(*a, *b);
        }
    }
    m
}

/// The clustering experiment (Tables 6.1–6.4 and 7.1–7.2): runs it and
/// writes the report with its plot.
pub fn run(a: &ClusteringArgs) -> Result<()> {
    let a = &a.paths;
    check_report(&a.report, a.force, &a.input)?;
    let config = a.feature.config()?;
    let data = open(std::slice::from_ref(&a.input))?;
    let set = extract_windows(&data, &config)?;
    let labels = set.labels()?;
    let k = set.class_names.len();
    let all: Vec<usize> = (0..set.len()).collect();
    let pool = WindowPool::new(&labels, &set.run, &all)?;
    let d = set.dim();
    let seeds = rerun_seeds(a.seed, a.reruns);
    let mut rows = vec![];
    for &delta in &PATCHES {
        let results: Vec<Result<Scores>> = seeds
            .par_iter()
            .map(|&seed| {
                let (windows, labels) = path_of(&pool, delta, seed, None)?;
                let x = gather_rows(&set.features, d, &windows);
                one_path(&x, d, &labels, k, seed, delta == 16)
            })
            .collect();
        // A path whose EM degenerates (a component collapsing onto identical
        // windows) is counted and left out rather than ending the experiment.
        let mut ok = vec![];
        let mut failed = vec![];
        for r in results {
            match r {
                Ok(s) => ok.push(s),
                Err(e) => failed.push(format!("{e:#}")),
            }
        }
        eprintln!(
            "terrain-lab clustering: patches of {delta}: {} paths, {} failed",
            ok.len(),
            failed.len()
        );
        rows.push((delta, mean(&ok), ok.len(), failed));
    }

    let mut md = String::new();
    md.push_str(&report_head(
        "Temporally coherent clustering on BorealTC paths",
    ));
    let _ = writeln!(
        md,
        "Features: {} of channels {} ({d} columns), z-scored on each path. Paths: artificial, patches of δ \
         consecutive windows of one run, one patch per class per round in random class order (A7, A8) over \
         all {} windows of BorealTC; {} reruns per δ (seeds from {}); k = {k} known. GMM-EM and MRF-EM start \
         from the same PCA-MRF initial model (Ch. 7); MRF-EM runs from the converged GMM with the estimated \
         neighbour size S̄ (§6) or a fixed S. Scores: Hungarian-matched average per-class TPR and AMI (sqrt), \
         means over reruns. Caveat: BorealTC runs are single-terrain, so every patch boundary is an artificial \
         join.\n",
        config.features,
        config.channel_list(),
        set.len(),
        a.reruns,
        a.seed
    );
    let _ = writeln!(md, "## GMM vs MRF (Tables 6.1–6.4): TPR / AMI\n");
    let _ = writeln!(
        md,
        "| δ | GMM | MRF S̄ | mean S̄ | {} |",
        FIXED_S
            .iter()
            .map(|s| format!("MRF S={s}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(md, "|---|---|---|---|{}", "---|".repeat(FIXED_S.len()));
    for (delta, s, n, failed) in &rows {
        if *n == 0 {
            let _ = writeln!(
                md,
                "| {delta} | — (all {} paths failed: {}) |",
                failed.len(),
                failed.first().map_or("", String::as_str)
            );
            continue;
        }
        let fixed: Vec<String> = s
            .mrf_fixed
            .iter()
            .map(|(t, m)| format!("{t:.3} / {m:.3}"))
            .collect();
        let _ = writeln!(
            md,
            "| {delta} | {:.3} / {:.3} | {:.3} / {:.3} | {:.1} | {} |",
            s.gmm.0,
            s.gmm.1,
            s.mrf_auto.0,
            s.mrf_auto.1,
            s.s_bar,
            fixed.join(" | ")
        );
    }
    let failures: usize = rows.iter().map(|r| r.3.len()).sum();
    if failures > 0 {
        let _ = writeln!(
            md,
            "\n{failures} paths were left out because EM failed on them; first error: {}.",
            rows.iter()
                .flat_map(|r| r.3.first())
                .next()
                .map_or("", String::as_str)
        );
    }
    if let Some((_, s, _, _)) = rows.iter().find(|r| r.0 == 16 && r.2 > 0) {
        let _ = writeln!(
            md,
            "\n## Initialisations at δ = 16 (Tables 7.1–7.2): MRF-EM (S̄) TPR / AMI\n"
        );
        let _ = writeln!(md, "| init | TPR | AMI |\n|---|---|---|");
        for ((name, _), (t, m)) in INITS.iter().zip(&s.inits) {
            let _ = writeln!(md, "| {name} | {t:.3} | {m:.3} |");
        }
        let gain = s.mrf_auto.0 - s.gmm.0;
        let _ = writeln!(
            md,
            "\nTarget at δ = 16 (MRF with S̄ and PCA-MRF init ≥ GMM + 0.15 TPR, AMI ≥ 0.45): MRF − GMM = {gain:+.3} TPR \
             ({}), AMI {:.3} ({}).\n",
            if gain >= 0.15 { "met" } else { "missed" },
            s.mrf_auto.1,
            if s.mrf_auto.1 >= 0.45 {
                "met"
            } else {
                "missed"
            }
        );
        let _ = writeln!(
            md,
            "What Gaussian clustering of these features can reach at all, and why the targets are \
             missed: [clustering-ceiling.md](clustering-ceiling.md) (an in-sample class-Gaussian \
             oracle on the same paths).\n"
        );
    }
    create_parent(&a.report)?;
    let svg = a.report.with_extension("svg");
    plot(&svg, &rows)?;
    let _ = writeln!(
        md,
        "![TPR against patch length]({})\n",
        svg.file_name()
            .map_or(String::new(), |f| f.to_string_lossy().into_owned())
    );
    write_report(&a.report, &md, a.force, &a.input)
}

/// One patch length's results: δ, mean scores, paths used, errors of the failed ones.
type PatchRow = (usize, Scores, usize, Vec<String>);

fn plot(path: &Path, rows: &[PatchRow]) -> Result<()> {
    let rows: Vec<(usize, &Scores)> = rows
        .iter()
        .filter(|r| r.2 > 0)
        .map(|r| (r.0, &r.1))
        .collect();
    let series = [
        Series {
            label: "GMM-EM".into(),
            points: rows.iter().map(|(d, s)| (*d as f64, s.gmm.0)).collect(),
            colour: Some(BLUE),
        },
        Series {
            label: "MRF-EM (S̄)".into(),
            points: rows
                .iter()
                .map(|(d, s)| (*d as f64, s.mrf_auto.0))
                .collect(),
            colour: Some(RED),
        },
    ];
    line_chart(
        path,
        "Hungarian TPR against patch length",
        &Axes {
            x_label: "patch length δ (windows)",
            y_label: "TPR",
            y_range: (0.0, 1.0),
            log2_x: true,
            // Every δ keeps its place on the axis, also one whose paths all failed.
            x_span: &PATCHES.map(|d| d as f64),
        },
        &series,
    )
}

/// The windows (pool indices) and truth labels of the artificial path of
/// `seed` with patches of `patch_len` (A7, A8, rounds), cut to the first
/// `max_windows` windows in whole patches if given.
pub fn path_of(
    pool: &WindowPool<'_>,
    patch_len: usize,
    seed: u64,
    max_windows: Option<usize>,
) -> Result<(Vec<usize>, Vec<u32>)> {
    let path = artificial_path(
        pool,
        &ArtificialPathParams {
            patch_len,
            construction: Construction::Rounds,
            seed,
        },
    )?;
    let (mut windows, mut labels, _) = path.into_parts();
    if let Some(max) = max_windows {
        let keep = (max / patch_len).max(1) * patch_len;
        windows.truncate(keep);
        labels.truncate(keep);
    }
    Ok((windows, labels))
}

/// Rows `rows` of the row-major matrix `x` of width `d`, in that order.
pub fn gather_rows(x: &[f64], d: usize, rows: &[usize]) -> Vec<f64> {
    rows.iter()
        .flat_map(|&r| x[r * d..(r + 1) * d].iter().copied())
        .collect()
}
