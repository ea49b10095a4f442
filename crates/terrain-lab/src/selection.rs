//! `terrain-lab selection`: Table 8.1 of the
//! dissertation (feature selection and extraction to 6 features) on BorealTC
//! paths.
//!
//! Every rerun builds an artificial path (patches of δ consecutive windows of
//! one run, one patch per class per round, A7/A8) over all windows of the data
//! set and takes the 64 DAS bins of the configured channel (az by default).
//! Each method reduces them to 6 features: MI backward with r ∈ {1, 2, 4, 8,
//! 56} (§8.3), the six forward wrappers (§8.4), backward posterior-KL (§8.5),
//! and the transforms LE6, LD, LB, PCA6, MI-binning, PCA-MI, PCA-MI-binning
//! (§8.6, §9.5). The 6 features are then clustered with the MRF pipeline of
//! §8.1 (z-score, outliers, PCA-MRF init, GMM-EM, MRF-EM with S̄) at the known
//! k, and scored by Hungarian-matched TPR and AMI against the path's labels.
//!
//! The forward wrappers cluster up to 64 candidate subsets per step, so they
//! can run on fewer reruns (`--wrapper-reruns`, the first seeds) than the rest.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::builder::PossibleValue;
use clap::{Args, ValueEnum};
use rayon::prelude::*;
use terrain_cluster::feature_selection::{
    ClusteringPipeline, Criterion, ForwardParams, ForwardSelection, MiBackward, MiBackwardParams,
    PipelineParams, PosteriorKl, PosteriorKlParams, SpectralData, SpectralWindows, Transform,
    TransformParams, column_frequencies_hz, transforms,
};
use terrain_dsp::FeatureKind;
use terrain_eval::dataset::{extract_windows, open};
use terrain_eval::metrics::{adjusted_mutual_information, hungarian_tpr};
use terrain_eval::paths::{WindowPool, rerun_seeds};

use crate::clustering::{PatchArgs, PathArgs, gather_rows};
use crate::report::{
    check_report, load_average, mean_sd, report_head, subsample_note, write_report,
};

/// Arguments of `terrain-lab selection`.
#[derive(Debug, Args)]
pub struct SelectionArgs {
    /// Input, reruns, seed, features (the DAS stack: `--features das` or
    /// none) and report.
    #[command(flatten)]
    pub paths: PathArgs,
    /// Patch length and path cut.
    #[command(flatten)]
    pub patch: PatchArgs,
    /// The methods, comma-separated (mi-backward-R for R in 1, 2, 4, 8, 56;
    /// j-sse, j-ll, j-mrf, j-cost, j-nip, j-mi; posterior-kl; le, ld, lb, pca,
    /// mi-binning, pca-mi, pca-mi-binning) [default: all].
    #[arg(long, value_enum, value_delimiter = ',', hide_possible_values = true)]
    pub selection_methods: Vec<Method>,
    /// Reruns of the six forward wrappers (the first N seeds) [default: --reruns].
    #[arg(long)]
    pub wrapper_reruns: Option<usize>,
}

/// Output dimension of every method (Table 8.1).
const TARGET: usize = 6;

/// One reduction to 6 features.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    MiBackward(usize),
    Forward(Criterion),
    PosteriorKl,
    Transform(Transform),
}

/// Every method, in the order of Table 8.1 (a), (b), (c).
const ALL: [Method; 19] = [
    Method::Forward(Criterion::Sse),
    Method::Forward(Criterion::LogLikelihood),
    Method::Forward(Criterion::Mrf),
    Method::Forward(Criterion::Cost),
    Method::Forward(Criterion::IncoherentPairs),
    Method::Forward(Criterion::MutualInformation),
    Method::MiBackward(1),
    Method::MiBackward(2),
    Method::MiBackward(4),
    Method::MiBackward(8),
    Method::MiBackward(56),
    Method::PosteriorKl,
    Method::Transform(Transform::Le),
    Method::Transform(Transform::Ld),
    Method::Transform(Transform::Lb),
    Method::Transform(Transform::Pca),
    Method::Transform(Transform::MiBinning),
    Method::Transform(Transform::PcaMi),
    Method::Transform(Transform::PcaMiBinning),
];

/// The `--selection-methods` names of [`ALL`], in its order.
const NAMES: [&str; 19] = [
    "j-sse",
    "j-ll",
    "j-mrf",
    "j-cost",
    "j-nip",
    "j-mi",
    "mi-backward-1",
    "mi-backward-2",
    "mi-backward-4",
    "mi-backward-8",
    "mi-backward-56",
    "posterior-kl",
    "le",
    "ld",
    "lb",
    "pca",
    "mi-binning",
    "pca-mi",
    "pca-mi-binning",
];

impl ValueEnum for Method {
    fn value_variants<'a>() -> &'a [Self] {
        &ALL
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        let i = ALL.iter().position(|m| m == self)?;
        Some(PossibleValue::new(NAMES[i]))
    }
}

impl Method {
    /// The `--selection-methods` name.
    fn name(self) -> String {
        match self {
            Method::MiBackward(r) => format!("mi-backward-{r}"),
            Method::Forward(c) => match c {
                Criterion::Sse => "j-sse",
                Criterion::LogLikelihood => "j-ll",
                Criterion::Mrf => "j-mrf",
                Criterion::Cost => "j-cost",
                Criterion::IncoherentPairs => "j-nip",
                _ => "j-mi",
            }
            .to_owned(),
            Method::PosteriorKl => "posterior-kl".to_owned(),
            Method::Transform(t) => t.name().to_owned(),
        }
    }

    /// The row label of the report, in the thesis's notation.
    fn label(self) -> String {
        match self {
            Method::MiBackward(r) => format!("MI backward, r = {r} (MI_{r})"),
            Method::Forward(c) => match c {
                Criterion::Sse => "J_SSE",
                Criterion::LogLikelihood => "J_LL",
                Criterion::Mrf => "J_MRF",
                Criterion::Cost => "J_cost",
                Criterion::IncoherentPairs => "J_NIP (ICP)",
                _ => "J_MI",
            }
            .to_owned(),
            Method::PosteriorKl => "posterior-KL (post_8)".to_owned(),
            Method::Transform(t) => match t {
                Transform::Le => "LE6",
                Transform::Ld => "LD",
                Transform::Lb => "LB",
                Transform::Pca => "PCA6",
                Transform::MiBinning => "MI-binning",
                Transform::PcaMi => "PCA-MI",
                _ => "PCA-MI-binning",
            }
            .to_owned(),
        }
    }

    /// The thesis's 5-class TPR (%), mean over speeds (Table 8.1; ALGORITHMS.md
    /// Ch. 8 summary), where it has one.
    fn thesis_5class(self) -> Option<f64> {
        Some(match self {
            Method::Forward(Criterion::Sse) => 66.3,
            Method::Forward(Criterion::Mrf) => 67.1,
            Method::Forward(Criterion::Cost) => 74.6,
            Method::Forward(Criterion::IncoherentPairs) => 64.7,
            Method::Forward(Criterion::MutualInformation) => 74.6,
            Method::MiBackward(1) => 75.8,
            Method::MiBackward(2) => 78.9,
            Method::MiBackward(4) => 79.1,
            Method::MiBackward(8) => 79.9,
            Method::MiBackward(56) => 76.8,
            Method::PosteriorKl => 66.7,
            Method::Transform(Transform::Le) => 77.5,
            Method::Transform(Transform::Pca) => 78.3,
            Method::Transform(Transform::Ld) => 75.8,
            Method::Transform(Transform::Lb) => 88.6,
            _ => return None,
        })
    }

    fn is_wrapper(self) -> bool {
        matches!(self, Method::Forward(_))
    }
}

/// The methods of a `--selection-methods` list, each once, in the order
/// given; every method when the list is empty.
fn methods_of(list: &[Method]) -> Vec<Method> {
    if list.is_empty() {
        return ALL.to_vec();
    }
    let mut out: Vec<Method> = vec![];
    for &m in list {
        if !out.contains(&m) {
            out.push(m);
        }
    }
    out
}

/// The DAS and raw windows of one path.
struct PathData {
    das: Vec<f64>,
    windows: Vec<f64>,
    truth: Vec<u32>,
    sequences: [usize; 1],
}

/// The outcome of one method on one path.
struct Outcome {
    tpr: f64,
    ami: f64,
    /// The chosen DAS columns, for the methods that pick columns.
    columns: Option<Vec<usize>>,
    secs: f64,
}

fn columns_of(x: &[f64], d: usize, cols: &[usize]) -> Vec<f64> {
    x.chunks_exact(d)
        .flat_map(|row| cols.iter().map(move |&c| row[c]))
        .collect()
}

/// Reduces the path's DAS to 6 features with `method`, clusters them with the
/// §8.1 pipeline at k, and scores the labels.
fn one(method: Method, p: &PathData, das_bins: usize, k: usize, seed: u64) -> Result<Outcome> {
    let start = Instant::now();
    let pipeline = PipelineParams {
        seed,
        ..PipelineParams::new(k)
    };
    let seq = &p.sequences[..];
    let d = das_bins;
    let (x, xd, columns) = match method {
        Method::MiBackward(r) => {
            let params = MiBackwardParams {
                r,
                target: TARGET,
                pipeline,
                ..MiBackwardParams::new(k)
            };
            let s = MiBackward::run(&p.das, d, seq, &params)?;
            (columns_of(&p.das, d, &s.selected), TARGET, Some(s.selected))
        }
        Method::Forward(criterion) => {
            let params = ForwardParams {
                target: TARGET,
                pipeline,
                ..ForwardParams::new(k, criterion)
            };
            let s = ForwardSelection::run(&p.das, d, seq, &params)?;
            (columns_of(&p.das, d, &s.selected), TARGET, Some(s.selected))
        }
        Method::PosteriorKl => {
            let params = PosteriorKlParams {
                target: TARGET,
                pipeline,
                ..PosteriorKlParams::new(k)
            };
            let s = PosteriorKl::run(&p.das, d, seq, &params)?;
            (columns_of(&p.das, d, &s.selected), TARGET, Some(s.selected))
        }
        Method::Transform(t) => {
            let data = SpectralData::new(&p.das, das_bins, seq).with_windows(&p.windows);
            let params = TransformParams {
                m: TARGET,
                pipeline,
                ..TransformParams::new(k)
            };
            let out = transforms::apply(t, &data, &params)?;
            let columns = (t == Transform::PcaMi)
                .then(|| out.bins.iter().flat_map(|b| b.first().copied()).collect());
            (out.x, out.d, columns)
        }
    };
    let run = ClusteringPipeline::run(&x, xd, seq, &pipeline)?;
    Ok(Outcome {
        tpr: hungarian_tpr(&p.truth, &run.labels)?.tpr(),
        ami: adjusted_mutual_information(&p.truth, &run.labels)?,
        columns: columns.map(|mut c: Vec<usize>| {
            c.sort_unstable();
            c
        }),
        secs: start.elapsed().as_secs_f64(),
    })
}

/// Runs the selection experiment and writes the report.
pub fn run(a: &SelectionArgs) -> Result<()> {
    check_report(&a.paths.report, a.paths.force, &a.paths.input)?;
    let wall = Instant::now();
    let load = load_average();
    let methods = methods_of(&a.selection_methods);
    let base = a.paths.feature.config_or(FeatureKind::Das)?;
    if base.features != FeatureKind::Das
        || base.columns.is_some()
        || !base.compression.is_none()
        || !base.dc.is_keep()
    {
        bail!(
            "terrain-lab selection selects from the full DAS stack of raw amplitudes: give \
             --features das (or leave it out), no column list, no --compression and no --dc"
        );
    }
    let data = open(std::slice::from_ref(&a.paths.input))?;
    let set = extract_windows(&data, &base)?;
    let spectra = SpectralWindows::extract(&data, &base)?;
    if spectra.len() != set.len() {
        bail!(
            "spectra of {} windows for a window set of {}: the framings differ",
            spectra.len(),
            set.len()
        );
    }
    let labels = set.labels()?;
    let k = set.class_names.len();
    let all: Vec<usize> = (0..set.len()).collect();
    let pool = WindowPool::new(&labels, &set.run, &all)?;
    let das_cols = spectra.das_bins * base.channels.len();
    let win_cols = spectra.window * base.channels.len();
    let freqs = column_frequencies_hz(&base).unwrap_or_default();
    let reruns = a.paths.reruns.max(1);
    let wrapper_reruns = a.wrapper_reruns.unwrap_or(reruns).min(reruns);
    let seeds = rerun_seeds(a.paths.seed, reruns);

    let paths: Vec<PathData> = seeds
        .iter()
        .map(|&seed| {
            let (rows, truth) = a.patch.path_of(&pool, seed)?;
            Ok(PathData {
                das: gather_rows(&spectra.das, das_cols, &rows),
                windows: gather_rows(&spectra.windows, win_cols, &rows),
                sequences: [truth.len()],
                truth,
            })
        })
        .collect::<Result<_>>()?;
    let path_len = paths.first().map_or(0, |p| p.truth.len());

    // Expensive jobs first, so the last jobs running are short ones.
    let mut jobs: Vec<(Method, usize)> = vec![];
    for &m in methods.iter().filter(|m| m.is_wrapper()) {
        jobs.extend((0..wrapper_reruns).map(|r| (m, r)));
    }
    for &m in methods.iter().filter(|m| !m.is_wrapper()) {
        jobs.extend((0..reruns).map(|r| (m, r)));
    }
    eprintln!(
        "terrain-lab selection: selection on {} windows ({} per path, δ = {}), {} jobs",
        set.len(),
        path_len,
        a.patch.patch_len,
        jobs.len()
    );
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<(Method, Result<Outcome>)> = jobs
        .par_iter()
        .map(|&(m, r)| {
            let out = one(m, &paths[r], das_cols, k, seeds[r])
                .with_context(|| format!("{} on path {r} (seed {})", m.name(), seeds[r]));
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            match &out {
                Ok(o) => eprintln!(
                    "  [{n}/{}] {} rerun {r}: TPR {:.3}, AMI {:.3}, {:.1} s",
                    jobs.len(),
                    m.name(),
                    o.tpr,
                    o.ami,
                    o.secs
                ),
                Err(e) => eprintln!("  [{n}/{}] {e:#}", jobs.len()),
            }
            (m, out)
        })
        .collect();

    let mut md = String::new();
    md.push_str(&report_head(
        "Feature selection to 6 features on BorealTC paths (Table 8.1)",
    ));
    let subsample = subsample_note(path_len, a.patch.max_path_windows);
    let _ = writeln!(
        md,
        "Candidates: the {das_cols} DAS bins of channel {} (window {}, hop {}, {} Hz; bin n ↔ n·fs/M). \
         Paths: artificial, patches of δ = {} consecutive windows of one run, one patch per class per \
         round in random class order (A7, A8) over all {} windows of BorealTC, {path_len} windows per \
         path; k = {k} known ({}).{subsample} Every method reduces the DAS to 6 features (z-scored on \
         the path by the pipeline), which are clustered with the §8.1 MRF pipeline (z-score, k-NN/MCD \
         outliers, PCA-MRF init, GMM-EM, MRF-EM with S̄). Scores: Hungarian-matched average per-class \
         TPR and AMI (sqrt), mean ± sd over reruns (seeds from {}). Reruns: {reruns} per method, \
         {wrapper_reruns} for the forward wrappers (the first seeds; a wrapper clusters every remaining \
         candidate at each of its 6 steps). Time: mean seconds per rerun of selection + clustering, \
         with the reruns running in parallel on 2 shared cores. The thesis column is its 5-class TPR \
         (%, mean over speeds) on its own robot data, for orientation only.\n",
        base.channel_list(),
        base.window,
        base.hop,
        base.sample_rate_hz,
        a.patch.patch_len,
        set.len(),
        set.class_names.join(", "),
        a.paths.seed
    );

    struct Row {
        method: Method,
        tpr: (f64, f64),
        ami: (f64, f64),
        n: usize,
        secs: f64,
        columns: Vec<Vec<usize>>,
        failed: Vec<String>,
    }
    let rows: Vec<Row> = methods
        .iter()
        .map(|&m| {
            let mut ok = vec![];
            let mut failed = vec![];
            for (_, r) in results.iter().filter(|(mm, _)| *mm == m) {
                match r {
                    Ok(o) => ok.push(o),
                    Err(e) => failed.push(format!("{e:#}")),
                }
            }
            let tprs: Vec<f64> = ok.iter().map(|o| o.tpr).collect();
            let amis: Vec<f64> = ok.iter().map(|o| o.ami).collect();
            Row {
                method: m,
                tpr: mean_sd(&tprs),
                ami: mean_sd(&amis),
                n: ok.len(),
                secs: mean_sd(&ok.iter().map(|o| o.secs).collect::<Vec<_>>()).0,
                columns: ok.iter().filter_map(|o| o.columns.clone()).collect(),
                failed,
            }
        })
        .collect();

    type Section = (&'static str, fn(Method) -> bool);
    let sections: [Section; 3] = [
        ("(a) Forward wrappers (SFS)", |m| {
            matches!(m, Method::Forward(_))
        }),
        ("(b) Backward selection", |m| {
            matches!(m, Method::MiBackward(_) | Method::PosteriorKl)
        }),
        ("(c) Extraction", |m| matches!(m, Method::Transform(_))),
    ];
    for (title, belongs) in sections {
        let part: Vec<&Row> = rows.iter().filter(|r| belongs(r.method)).collect();
        if part.is_empty() {
            continue;
        }
        let _ = writeln!(
            md,
            "## {title}\n\n| method | reruns | TPR | AMI | thesis 5-class TPR % | s / rerun | selected bands (most frequent set) |\n|---|---|---|---|---|---|---|"
        );
        for r in part {
            let thesis = r
                .method
                .thesis_5class()
                .map_or("—".to_owned(), |t| format!("{t:.1}"));
            if r.n == 0 {
                let _ = writeln!(
                    md,
                    "| {} | 0 | — | — | {thesis} | — | all {} reruns failed: {} |",
                    r.method.label(),
                    r.failed.len(),
                    r.failed.first().map_or("", String::as_str)
                );
                continue;
            }
            let _ = writeln!(
                md,
                "| {} | {}{} | {:.3} ± {:.3} | {:.3} ± {:.3} | {thesis} | {:.1} | {} |",
                r.method.label(),
                r.n,
                if r.failed.is_empty() {
                    String::new()
                } else {
                    format!(" ({} failed)", r.failed.len())
                },
                r.tpr.0,
                r.tpr.1,
                r.ami.0,
                r.ami.1,
                r.secs,
                bands_text(&r.columns, &freqs)
            );
        }
        let _ = writeln!(md);
    }

    let failures: Vec<&String> = rows.iter().flat_map(|r| r.failed.iter()).collect();
    if let Some(first) = failures.first() {
        let _ = writeln!(
            md,
            "{} runs failed and are left out of the means; first error: {first}.\n",
            failures.len()
        );
    }

    // Which bands MI backward keeps, over all its reruns and r.
    let mi_rows: Vec<&Row> = rows
        .iter()
        .filter(|r| matches!(r.method, Method::MiBackward(_)))
        .collect();
    if !mi_rows.is_empty() {
        let _ = writeln!(
            md,
            "## Bands kept by MI backward\n\nHow often each DAS bin is among the 6 kept (over reruns), per r:\n"
        );
        let _ = writeln!(
            md,
            "| r | bins kept in ≥ 25% of reruns: Hz (fraction) |\n|---|---|"
        );
        for r in &mi_rows {
            let mut count = vec![0usize; das_cols];
            for cols in &r.columns {
                for &c in cols {
                    if let Some(n) = count.get_mut(c) {
                        *n += 1;
                    }
                }
            }
            let mut order: Vec<usize> = (0..das_cols).collect();
            order.sort_by_key(|&c| std::cmp::Reverse(count[c]));
            let total = r.columns.len().max(1) as f64;
            let list: Vec<String> = order
                .iter()
                .filter(|&&c| count[c] as f64 / total >= 0.25)
                .map(|&c| format!("{} ({:.2})", hz(&freqs, c), count[c] as f64 / total))
                .collect();
            let _ = writeln!(md, "| {} | {} |", r.method.label(), list.join(", "));
        }
        let _ = writeln!(md);
    }

    let lb = rows
        .iter()
        .find(|r| r.method == Method::Transform(Transform::Lb) && r.n > 0);
    let mi8 = rows
        .iter()
        .find(|r| r.method == Method::MiBackward(8) && r.n > 0);
    let best_mi = mi_rows
        .iter()
        .filter(|r| r.n > 0)
        .max_by(|x, y| x.tpr.0.total_cmp(&y.tpr.0));
    if let (Some(lb), Some(mi8)) = (lb, mi8) {
        let diff = mi8.tpr.0 - lb.tpr.0;
        let _ = write!(
            md,
            "Target (MI backward to 6 DAS components within 2 TPR points of LB): MI_8 TPR {:.3} − LB TPR \
             {:.3} = {:+.1} points ({}).",
            mi8.tpr.0,
            lb.tpr.0,
            100.0 * diff,
            if diff >= -0.02 { "met" } else { "missed" }
        );
        if let Some(best) = best_mi.filter(|b| b.method != mi8.method) {
            let d = best.tpr.0 - lb.tpr.0;
            let _ = write!(
                md,
                " Best r: {} with {:.3}, {:+.1} points ({}).",
                best.method.label(),
                best.tpr.0,
                100.0 * d,
                if d >= -0.02 { "met" } else { "missed" }
            );
        }
        let _ = writeln!(
            md,
            " For scale, the thesis's own Table 8.1 has MI_8 at 79.9% and LB at 88.6% (−8.7 \
             points): six single DAS bins (0.78 Hz wide each) carry less of the terrain than \
             six log-spaced bands that average the whole spectrum.\n"
        );
    }
    let _ = writeln!(
        md,
        "Wall time: {:.1} min (`uptime` load before the run: {}).",
        wall.elapsed().as_secs_f64() / 60.0,
        load
    );
    write_report(&a.paths.report, &md, a.paths.force, &a.paths.input)
}

fn hz(freqs: &[f64], c: usize) -> String {
    freqs
        .get(c)
        .map_or(format!("col {c}"), |f| format!("{f:.2} Hz"))
}

/// The most frequent selected set, in Hz, with how often it was chosen.
fn bands_text(sets: &[Vec<usize>], freqs: &[f64]) -> String {
    if sets.is_empty() {
        return "—".to_owned();
    }
    let mut count: HashMap<&[usize], usize> = HashMap::new();
    for s in sets {
        *count.entry(s.as_slice()).or_default() += 1;
    }
    // Ties to the set seen first, so the text is deterministic.
    let mut best: Option<(&[usize], usize)> = None;
    for s in sets {
        let n = count[s.as_slice()];
        if best.is_none_or(|(_, b)| n > b) {
            best = Some((s, n));
        }
    }
    let Some((set, n)) = best else {
        return "—".to_owned();
    };
    let bands: Vec<String> = set
        .iter()
        .map(|&c| {
            freqs
                .get(c)
                .map_or(format!("col {c}"), |f| format!("{f:.2}"))
        })
        .collect();
    format!("{} Hz ({n}/{})", bands.join(", "), sets.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_names_are_the_methods_names_and_lists_keep_their_order() {
        for (m, name) in ALL.iter().zip(NAMES) {
            assert_eq!(m.name(), name);
            assert_eq!(Method::from_str(name, false), Ok(*m));
        }
        assert_eq!(methods_of(&[]), ALL.to_vec());
        let lb = Method::Transform(Transform::Lb);
        let mi8 = Method::MiBackward(8);
        assert_eq!(methods_of(&[lb, mi8, lb]), vec![lb, mi8]);
        assert!(Method::from_str("mi-backward-3", false).is_err());
    }
}
