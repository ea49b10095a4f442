//! `terrain-cluster eval`: the dissertation's experiments on BorealTC paths →
//! Markdown reports with SVG plots. `--experiment` picks one:
//!
//! - `clustering` (default): Tables 6.1–6.4 and 7.1–7.2, TPR against patch
//!   length for GMM and MRF (this file);
//! - `selection`: Table 8.1, feature selection to 6 features
//!   (`eval_selection.rs`);
//! - `k`: Tables 9.1–9.4, k estimation with ARI/AMI before and after purity
//!   aggregation and Split per terrain (`eval_k.rs`).
//!
//! In the clustering experiment every rerun builds an artificial path over all BorealTC windows (patches of
//! δ consecutive windows of one run, one patch per class per round, A7/A8),
//! z-scores the path, and clusters it with k = 5 known: GMM-EM and MRF-EM from
//! the same initial model, MRF-EM with the estimated S̄ and with fixed S, and
//! (at δ = 16) every initialisation of chapter 7. Scores are the
//! Hungarian-matched average per-class TPR and AMI (sqrt), averaged over
//! reruns.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use plotters::prelude::*;
use rayon::prelude::*;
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

use crate::FeatureOpts;

#[path = "eval_k.rs"]
mod k_estimation;
#[path = "eval_selection.rs"]
mod selection;

/// The experiments of `terrain-cluster eval`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Experiment {
    /// GMM vs MRF and the initialisations (Tables 6.1–6.4, 7.1–7.2).
    Clustering,
    /// Feature selection to 6 features (Table 8.1).
    Selection,
    /// k estimation (Tables 9.1–9.4).
    K,
}

/// Arguments of `terrain-cluster eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Which experiment to run.
    #[arg(long, value_enum, default_value_t = Experiment::Clustering)]
    experiment: Experiment,
    /// A BorealTC folder (the full set: ../shared/data/borealtc).
    #[arg(long, short)]
    input: PathBuf,
    /// Random path reruns per setting.
    #[arg(long, default_value_t = 50)]
    reruns: usize,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    feature: FeatureOpts,
    /// The Markdown report (the SVG plot goes beside it).
    #[arg(long)]
    report: PathBuf,
    /// Patch length δ of the selection and k experiments (windows).
    #[arg(long, default_value_t = 16)]
    patch_len: usize,
    /// Keep only the first N windows of every path (whole patches), to bound
    /// the cost of the selection and k experiments; the report says so.
    #[arg(long)]
    max_path_windows: Option<usize>,
    /// Selection experiment: the methods, comma-separated (mi-backward-R for R
    /// in 1, 2, 4, 8, 56; j-sse, j-ll, j-mrf, j-cost, j-nip, j-mi;
    /// posterior-kl; le, ld, lb, pca, mi-binning, pca-mi, pca-mi-binning)
    /// [default: all].
    #[arg(long)]
    selection_methods: Option<String>,
    /// Selection experiment: reruns of the six forward wrappers (the first N
    /// seeds) [default: --reruns].
    #[arg(long)]
    wrapper_reruns: Option<usize>,
    /// k experiment: the methods, comma-separated (bic, xmeans, gmeans,
    /// pgmeans, consensus-ari, consensus-ami) [default: all].
    #[arg(long)]
    k_methods: Option<String>,
    /// k experiment: largest candidate k.
    #[arg(long, default_value_t = 10)]
    k_max: usize,
    /// k experiment: reruns of the consensus methods (the first N seeds)
    /// [default: --reruns].
    #[arg(long)]
    consensus_reruns: Option<usize>,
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

fn score(truth: &[u32], labels: &[u32]) -> Result<(f64, f64)> {
    Ok((
        hungarian_tpr(truth, labels)?.tpr(),
        adjusted_mutual_information(truth, labels)?,
    ))
}

fn one_path(
    x: &[f64],
    d: usize,
    truth: &[u32],
    k: usize,
    seed: u64,
    with_inits: bool,
) -> Result<Scores> {
    let z = ZScore::fit(x, d)?;
    let mut x = x.to_vec();
    z.transform(&mut x)?;
    let seq = [truth.len()];
    let start = InitialModel::fit(
        &x,
        d,
        &seq,
        &InitParams {
            seed,
            ..InitParams::new(k, Init::PcaMrf)
        },
    )?;
    let gmm = GmmEm::fit(&x, d, &GmmEmParams::from_model(start.model))?;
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

/// Runs the chosen experiment and writes its report.
pub fn run(a: EvalArgs) -> Result<()> {
    match a.experiment {
        Experiment::Clustering => run_clustering(a),
        Experiment::Selection => selection::run(&a),
        Experiment::K => k_estimation::run(&a),
    }
}

/// The clustering experiment (Tables 6.1–6.4 and 7.1–7.2).
fn run_clustering(a: EvalArgs) -> Result<()> {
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
            "terrain-cluster eval: patches of {delta}: {} paths, {} failed",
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
    if let Some(dir) = a.report.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let svg = a.report.with_extension("svg");
    plot(&svg, &rows)?;
    let _ = writeln!(
        md,
        "![TPR against patch length]({})\n",
        svg.file_name()
            .map_or(String::new(), |f| f.to_string_lossy().into_owned())
    );
    std::fs::write(&a.report, md).with_context(|| format!("writing {}", a.report.display()))?;
    println!("report written to {}", a.report.display());
    Ok(())
}

/// One patch length's results: δ, mean scores, paths used, errors of the failed ones.
type PatchRow = (usize, Scores, usize, Vec<String>);

fn plot(path: &Path, rows: &[PatchRow]) -> Result<()> {
    let rows: Vec<(usize, &Scores)> = rows
        .iter()
        .filter(|r| r.2 > 0)
        .map(|r| (r.0, &r.1))
        .collect();
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("plot {}: {e}", path.display());
    let root = SVGBackend::new(path, (760, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Hungarian TPR against patch length", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.3f64..5.3f64, 0f64..1f64)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("patch length δ (windows)")
        .y_desc("TPR")
        .x_label_formatter(&|x| format!("{}", 2f64.powf(*x).round()))
        .draw()
        .map_err(|e| err(&e))?;
    type Line<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);
    let series: [Line<'_>; 2] = [
        (
            "GMM-EM",
            RGBColor(31, 119, 180),
            rows.iter()
                .map(|(d, s)| ((*d as f64).log2(), s.gmm.0))
                .collect(),
        ),
        (
            "MRF-EM (S̄)",
            RGBColor(214, 39, 40),
            rows.iter()
                .map(|(d, s)| ((*d as f64).log2(), s.mrf_auto.0))
                .collect(),
        ),
    ];
    for (label, c, pts) in series {
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
            .map_err(|e| err(&e))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The windows (pool indices) and truth labels of the artificial path of
/// `seed` with patches of `patch_len` (A7, A8, rounds), cut to the first
/// `max_windows` windows in whole patches if given.
fn path_of(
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
fn gather_rows(x: &[f64], d: usize, rows: &[usize]) -> Vec<f64> {
    rows.iter()
        .flat_map(|&r| x[r * d..(r + 1) * d].iter().copied())
        .collect()
}

/// Mean and (sample) standard deviation; sd 0 for fewer than 2 values.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
    (m, var.sqrt())
}

/// Writes the report, creating its folder.
fn write_report(path: &Path, md: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(path, md).with_context(|| format!("writing {}", path.display()))?;
    println!("report written to {}", path.display());
    Ok(())
}

/// The title line and the command that regenerates the report, as every
/// report of `terrain-cluster eval` starts.
fn report_head(title: &str) -> String {
    format!(
        "# {title}\n\nRegenerate with:\n\n```\n{}\n```\n\n",
        command_line()
    )
}

/// The sentence that says a report's paths were cut (`--max-path-windows`),
/// or nothing.
fn subsample_note(path_len: usize, max_path_windows: Option<usize>) -> String {
    match max_path_windows {
        Some(m) => format!(
            " **Subsampled:** every path is cut to its first {path_len} windows (--max-path-windows {m})."
        ),
        None => String::new(),
    }
}

/// The command that regenerates a report: this run's arguments behind
/// `cargo run --release`, so the line works from the workspace root whatever
/// target folder the binary was built in.
fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!(
        "cargo run --release -p terrain-cluster-cli -- {}",
        args.join(" ")
    )
}
