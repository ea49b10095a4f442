//! `terrain-lab k`: Tables 9.1–9.4 of the dissertation
//! (estimating the number of terrains) on BorealTC paths.
//!
//! Every rerun builds an artificial path (patches of δ consecutive windows of
//! one run, one patch per class per round, A7/A8) over all windows and
//! estimates k̂ ≤ k_max with each method of §9 on the path's features (LB of
//! az by default). The final clustering follows §9.4.1: BIC, pg-means and the
//! consensus methods cluster the features with the MRF pipeline of §8.1 at k̂;
//! x-means and g-means keep their own k-means partitions. That clustering is
//! scored by ARI and AMI before and after the purity aggregation of §9.3.2
//! (threshold 0.95, A55), and by Split per terrain (bare majority, E50).
//!
//! Both consensus indices come out of one consensus run (its steps hold the
//! ARI and the AMI index of every k), so cons_ARI and cons_AMI share one
//! estimate per path; they can run on fewer reruns (`--consensus-reruns`, the
//! first seeds) because each costs a pipeline per representation per k.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use rayon::prelude::*;
use terrain_cli::choices::KMethodArg;
use terrain_cluster::feature_selection::{
    ClusteringPipeline, PipelineParams, SpectralData, SpectralWindows,
};
use terrain_cluster::k_estimation::{
    Agreement, Consensus, ConsensusParams, KInput, KMethod, KParams, estimate_k_with,
};
use terrain_eval::dataset::{extract_windows, open};
use terrain_eval::metrics::{
    AggregationParams, Contingency, adjusted_mutual_information, adjusted_rand_index,
    purity_aggregation,
};
use terrain_eval::paths::{WindowPool, rerun_seeds};

use crate::clustering::{PatchArgs, PathArgs, gather_rows};
use crate::plots::{Panel, score_panels};
use crate::report::{
    check_report, create_parent, load_average, mean_sd, report_head, subsample_note, write_report,
};

/// Arguments of `terrain-lab k`.
#[derive(Debug, Args)]
pub struct KArgs {
    /// Input, reruns, seed, features and report.
    #[command(flatten)]
    pub paths: PathArgs,
    /// Patch length and path cut.
    #[command(flatten)]
    pub patch: PatchArgs,
    /// The methods, comma-separated [default: all].
    #[arg(long, value_enum, value_delimiter = ',')]
    pub k_methods: Vec<KMethodArg>,
    /// Largest candidate k.
    #[arg(long, default_value_t = 10)]
    pub k_max: usize,
    /// Reruns of the consensus methods (the first N seeds) [default: --reruns].
    #[arg(long)]
    pub consensus_reruns: Option<usize>,
}

/// The outcome of one method on one path.
#[derive(Debug, Clone)]
struct Outcome {
    k: usize,
    /// (k, score) of every candidate or round.
    scores: Vec<(usize, f64)>,
    capped: bool,
    ari: f64,
    ami: f64,
    k_agg: usize,
    ari_agg: f64,
    ami_agg: f64,
    /// Split per class index (clusters whose bare majority is the class).
    split: Vec<usize>,
    secs: f64,
}

/// One path's features (and spectra for consensus).
struct PathData {
    x: Vec<f64>,
    das: Vec<f64>,
    windows: Vec<f64>,
    truth: Vec<u32>,
    sequences: [usize; 1],
}

/// The outcomes of one job: per method.
type JobOutcome = Result<Vec<(KMethod, Outcome)>>;

/// A method's scores against k on one path, and its k̂.
type ScoreCurve = (KMethod, Vec<(usize, f64)>, usize);

/// A unit of work: one method, or the consensus run that serves both
/// consensus methods, on one path.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Job {
    Single(KMethod),
    Consensus,
}

/// The methods of a `--k-methods` list, each once, in the order given;
/// every method when the list is empty.
fn methods_of(list: &[KMethodArg]) -> Vec<KMethod> {
    if list.is_empty() {
        return KMethod::ALL.to_vec();
    }
    let mut out: Vec<KMethod> = vec![];
    for &m in list {
        if !out.contains(&m.into()) {
            out.push(m.into());
        }
    }
    out
}

/// argmax, ties to the smaller k, ignoring non-finite scores (failed candidates).
fn argmax_first(scores: &[(usize, f64)]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for &(k, s) in scores {
        if s.is_finite() && best.is_none_or(|(bk, bs)| s > bs || (s == bs && k < bk)) {
            best = Some((k, s));
        }
    }
    best.map(|b| b.0)
}

/// Scores a final clustering against the truth.
fn score(
    truth: &[u32],
    labels: &[u32],
    classes: usize,
    k: usize,
    scores: Vec<(usize, f64)>,
    capped: bool,
    secs: f64,
) -> Result<Outcome> {
    let agg = purity_aggregation(truth, labels, &AggregationParams::default())?;
    let mut split = vec![0usize; classes];
    for s in Contingency::new(truth, labels)?.split() {
        if let Some(n) = split.get_mut(s.class as usize) {
            *n = s.clusters;
        }
    }
    Ok(Outcome {
        k,
        scores,
        capped,
        ari: adjusted_rand_index(truth, labels)?,
        ami: adjusted_mutual_information(truth, labels)?,
        k_agg: agg.k_est(),
        ari_agg: adjusted_rand_index(truth, agg.labels())?,
        ami_agg: adjusted_mutual_information(truth, agg.labels())?,
        split,
        secs,
    })
}

/// The §8.1 MRF pipeline on the path's features at k̂ (§9.4.1).
fn mrf_labels(p: &PathData, d: usize, k: usize, seed: u64) -> Result<Vec<u32>> {
    let params = PipelineParams {
        seed,
        ..PipelineParams::new(k)
    };
    Ok(ClusteringPipeline::run(&p.x, d, &p.sequences, &params)
        .with_context(|| format!("MRF pipeline at k̂ = {k}"))?
        .labels)
}

/// What every job shares.
struct Setup<'a> {
    methods: &'a [KMethod],
    /// Feature dimension.
    d: usize,
    /// DAS bins per channel.
    das_bins: usize,
    k_max: usize,
    classes: usize,
}

/// Runs one job; consensus gives two outcomes.
fn run_job(job: Job, s: &Setup<'_>, p: &PathData, seed: u64) -> JobOutcome {
    let start = Instant::now();
    let (methods, d, das_bins, k_max, classes) = (s.methods, s.d, s.das_bins, s.k_max, s.classes);
    match job {
        Job::Single(method) => {
            let input = KInput {
                x: &p.x,
                d,
                sequences: &p.sequences,
                spectra: None,
            };
            let est = estimate_k_with(&input, &KParams::new(method, k_max, seed))?;
            let labels = match est.labels {
                Some(l) => l,
                None => mrf_labels(p, d, est.k, seed)?,
            };
            let secs = start.elapsed().as_secs_f64();
            Ok(vec![(
                method,
                score(
                    &p.truth, &labels, classes, est.k, est.scores, est.capped, secs,
                )?,
            )])
        }
        Job::Consensus => {
            let data = SpectralData::new(&p.das, das_bins, &p.sequences).with_windows(&p.windows);
            let mut params = ConsensusParams::default();
            params.transform.pipeline.seed = seed;
            let c = Consensus::estimate(&data, k_max, &params)?;
            let est_secs = start.elapsed().as_secs_f64();
            let mut out = vec![];
            let mut cached: Vec<(usize, Vec<u32>)> = vec![];
            for (method, agreement) in [
                (KMethod::ConsensusAri, Agreement::Ari),
                (KMethod::ConsensusAmi, Agreement::Ami),
            ] {
                if !methods.contains(&method) {
                    continue;
                }
                let scores = c.scores(agreement);
                let k = argmax_first(&scores).context("every consensus candidate failed")?;
                let labels = match cached.iter().find(|(ck, _)| *ck == k) {
                    Some((_, l)) => l.clone(),
                    None => {
                        let l = mrf_labels(p, d, k, seed)?;
                        cached.push((k, l.clone()));
                        l
                    }
                };
                out.push((
                    method,
                    score(&p.truth, &labels, classes, k, scores, false, est_secs)?,
                ));
            }
            Ok(out)
        }
    }
}

/// Per-method summary over reruns.
struct Row {
    method: KMethod,
    outcomes: Vec<Outcome>,
    failed: Vec<String>,
}

impl Row {
    fn mean(&self, f: impl Fn(&Outcome) -> f64) -> f64 {
        mean_sd(&self.outcomes.iter().map(f).collect::<Vec<_>>()).0
    }

    fn fraction(&self, f: impl Fn(&Outcome) -> bool) -> f64 {
        self.outcomes.iter().filter(|o| f(o)).count() as f64 / self.outcomes.len().max(1) as f64
    }

    fn max_error(&self, truth: usize) -> usize {
        self.outcomes
            .iter()
            .map(|o| o.k.abs_diff(truth))
            .max()
            .unwrap_or(usize::MAX)
    }
}

/// Runs the k experiment and writes the report and the plot.
pub fn run(a: &KArgs) -> Result<()> {
    check_report(&a.paths.report, a.paths.force, &a.paths.input)?;
    let wall = Instant::now();
    let load = load_average();
    let methods = methods_of(&a.k_methods);
    if a.k_max < 2 {
        bail!("--k-max {}: must be at least 2", a.k_max);
    }
    let config = a.paths.feature.config()?;
    let data = open(std::slice::from_ref(&a.paths.input))?;
    let set = extract_windows(&data, &config)?;
    let with_consensus = methods.iter().any(|m| m.needs_spectra());
    let spectra = if with_consensus {
        let s = SpectralWindows::extract(&data, &config)?;
        if s.len() != set.len() {
            bail!(
                "spectra of {} windows for a window set of {}: the framings differ",
                s.len(),
                set.len()
            );
        }
        Some(s)
    } else {
        None
    };
    let labels = set.labels()?;
    let classes = set.class_names.len();
    let all: Vec<usize> = (0..set.len()).collect();
    let pool = WindowPool::new(&labels, &set.run, &all)?;
    let d = set.dim();
    let reruns = a.paths.reruns.max(1);
    let consensus_reruns = a.consensus_reruns.unwrap_or(reruns).min(reruns);
    let seeds = rerun_seeds(a.paths.seed, reruns);
    let (das_bins, das_cols, win_cols) = spectra.as_ref().map_or((0, 0, 0), |s| {
        let c = config.channels.len();
        (s.das_bins, s.das_bins * c, s.window * c)
    });

    let paths: Vec<PathData> = seeds
        .iter()
        .enumerate()
        .map(|(r, &seed)| {
            let (rows, truth) = a.patch.path_of(&pool, seed)?;
            let (das, windows) = match &spectra {
                Some(s) if r < consensus_reruns => (
                    gather_rows(&s.das, das_cols, &rows),
                    gather_rows(&s.windows, win_cols, &rows),
                ),
                _ => (vec![], vec![]),
            };
            Ok(PathData {
                x: gather_rows(&set.features, d, &rows),
                das,
                windows,
                sequences: [truth.len()],
                truth,
            })
        })
        .collect::<Result<_>>()?;
    let path_len = paths.first().map_or(0, |p| p.truth.len());

    // Consensus first: it is by far the most expensive job.
    let mut jobs: Vec<(Job, usize)> = vec![];
    if with_consensus {
        jobs.extend((0..consensus_reruns).map(|r| (Job::Consensus, r)));
    }
    for &m in methods.iter().filter(|m| !m.needs_spectra()) {
        jobs.extend((0..reruns).map(|r| (Job::Single(m), r)));
    }
    eprintln!(
        "terrain-lab k: k estimation on {} windows ({path_len} per path, δ = {}), {} jobs",
        set.len(),
        a.patch.patch_len,
        jobs.len()
    );
    let setup = Setup {
        methods: &methods,
        d,
        das_bins,
        k_max: a.k_max,
        classes,
    };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<(Job, usize, JobOutcome)> = jobs
        .par_iter()
        .map(|&(job, r)| {
            let out = run_job(job, &setup, &paths[r], seeds[r])
                .with_context(|| format!("{job:?} on path {r} (seed {})", seeds[r]));
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            match &out {
                Ok(v) => {
                    for (m, o) in v {
                        eprintln!(
                            "  [{n}/{}] {} rerun {r}: k̂ {}, ARI {:.3}, AMI {:.3}, {:.1} s",
                            jobs.len(),
                            m.name(),
                            o.k,
                            o.ari,
                            o.ami,
                            o.secs
                        );
                    }
                }
                Err(e) => eprintln!("  [{n}/{}] {e:#}", jobs.len()),
            }
            (job, r, out)
        })
        .collect();

    let mut rows: Vec<Row> = methods
        .iter()
        .map(|&method| Row {
            method,
            outcomes: vec![],
            failed: vec![],
        })
        .collect();
    // The outcomes of rerun 0, for the plot.
    let mut first_path: Vec<ScoreCurve> = vec![];
    for (job, r, out) in results {
        match out {
            Ok(v) => {
                for (m, o) in v {
                    if r == 0 {
                        first_path.push((m, o.scores.clone(), o.k));
                    }
                    if let Some(row) = rows.iter_mut().find(|row| row.method == m) {
                        row.outcomes.push(o);
                    }
                }
            }
            Err(e) => {
                let e = format!("{e:#}");
                for row in rows.iter_mut().filter(|row| match job {
                    Job::Single(m) => row.method == m,
                    Job::Consensus => row.method.needs_spectra(),
                }) {
                    row.failed.push(e.clone());
                }
            }
        }
    }
    first_path.sort_by_key(|(m, _, _)| methods.iter().position(|x| x == m));

    let md = report(
        a,
        &set.class_names,
        &rows,
        classes,
        path_len,
        reruns,
        consensus_reruns,
        set.len(),
    )?;
    let svg = a.paths.report.with_extension("svg");
    create_parent(&svg)?;
    plot(&svg, &first_path, classes, a.k_max, seeds[0])?;
    let md = format!(
        "{md}![Score against k for every method on the path of seed {}]({})\n\nWall time: {:.1} min \
         (1-minute load average before the run: {load}).\n",
        seeds[0],
        svg.file_name()
            .map_or(String::new(), |f| f.to_string_lossy().into_owned()),
        wall.elapsed().as_secs_f64() / 60.0
    );
    write_report(&a.paths.report, &md, a.paths.force, &a.paths.input)
}

#[allow(clippy::too_many_arguments)]
fn report(
    a: &KArgs,
    class_names: &[String],
    rows: &[Row],
    k: usize,
    path_len: usize,
    reruns: usize,
    consensus_reruns: usize,
    windows: usize,
) -> Result<String> {
    let config = a.paths.feature.config()?;
    let mut md = String::new();
    md.push_str(&report_head(
        "Estimating the number of terrains on BorealTC paths (Tables 9.1–9.4)",
    ));
    let subsample = subsample_note(path_len, a.patch.max_path_windows);
    let _ = writeln!(
        md,
        "Features: {} of channels {} ({} columns), z-scored on each path. Paths: artificial, patches of \
         δ = {} consecutive windows of one run, one patch per class per round in random class order (A7, \
         A8) over all {windows} windows of BorealTC, {path_len} windows per path; true k = {k} ({}).{subsample} \
         Candidates k ≤ {} (consensus from 2). Reruns: {reruns} (seeds from {}), {consensus_reruns} for the \
         consensus methods (the first seeds; one consensus run gives both cons_ARI and cons_AMI). Final \
         clustering (§9.4.1): BIC, pg-means and consensus run the §8.1 MRF pipeline (PCA-MRF init, GMM-EM, \
         MRF-EM with S̄) on the features at k̂; x-means and g-means keep their own k-means partition. ARI \
         (Hubert–Arabie) and AMI (sqrt) of that clustering, before (none) and after (applied) the purity \
         aggregation of §9.3.2 (purity > 0.95 merges a cluster into its majority class's label, A55); \
         Split per terrain = clusters whose bare majority is that terrain (E50), before aggregation. \
         Means over reruns. Time: seconds per estimate including the final clustering (for consensus: \
         the shared estimate), with reruns in parallel on 2 shared cores. Caveat: BorealTC runs are \
         single-terrain, so every patch boundary is an artificial join.\n",
        config.features,
        config.channel_list(),
        config.dim(),
        a.patch.patch_len,
        class_names.join(", "),
        a.k_max,
        a.paths.seed
    );

    let header: Vec<&str> = rows.iter().map(|r| r.method.name()).collect();
    let _ = writeln!(
        md,
        "## k̂ and clustering quality (Tables 9.1/9.3)\n\n| aggregation | criterion | {} |\n|---|---|{}",
        header.join(" | "),
        "---|".repeat(rows.len())
    );
    type Cell<'a> = (&'a str, &'a str, Box<dyn Fn(&Row) -> String + 'a>);
    let f3 = |x: f64| {
        if x.is_finite() {
            format!("{x:.3}")
        } else {
            "—".to_owned()
        }
    };
    let cells: Vec<Cell<'_>> = vec![
        (
            "",
            "reruns",
            Box::new(|r: &Row| {
                if r.failed.is_empty() {
                    r.outcomes.len().to_string()
                } else {
                    format!("{} ({} failed)", r.outcomes.len(), r.failed.len())
                }
            }),
        ),
        (
            "none",
            "mean k̂",
            Box::new(move |r: &Row| format!("{:.2}", r.mean(|o| o.k as f64))),
        ),
        (
            "none",
            "k̂ = k",
            Box::new(move |r: &Row| format!("{:.0}%", 100.0 * r.fraction(|o| o.k == k))),
        ),
        (
            "none",
            "k̂ within ±1",
            Box::new(move |r: &Row| {
                format!("{:.0}%", 100.0 * r.fraction(|o| o.k.abs_diff(k) <= 1))
            }),
        ),
        (
            "none",
            "k̂ range",
            Box::new(|r: &Row| {
                let lo = r.outcomes.iter().map(|o| o.k).min();
                let hi = r.outcomes.iter().map(|o| o.k).max();
                match (lo, hi) {
                    (Some(lo), Some(hi)) => format!("{lo}–{hi}"),
                    _ => "—".to_owned(),
                }
            }),
        ),
        (
            "none",
            "capped at k_max",
            Box::new(|r: &Row| r.outcomes.iter().filter(|o| o.capped).count().to_string()),
        ),
        (
            "none",
            "ARI",
            Box::new(move |r: &Row| f3(r.mean(|o| o.ari))),
        ),
        (
            "none",
            "AMI",
            Box::new(move |r: &Row| f3(r.mean(|o| o.ami))),
        ),
        (
            "applied",
            "mean k̂",
            Box::new(|r: &Row| format!("{:.2}", r.mean(|o| o.k_agg as f64))),
        ),
        (
            "applied",
            "ARI",
            Box::new(move |r: &Row| f3(r.mean(|o| o.ari_agg))),
        ),
        (
            "applied",
            "AMI",
            Box::new(move |r: &Row| f3(r.mean(|o| o.ami_agg))),
        ),
        (
            "",
            "s / estimate",
            Box::new(|r: &Row| format!("{:.1}", r.mean(|o| o.secs))),
        ),
    ];
    for (agg, crit, f) in &cells {
        let vals: Vec<String> = rows.iter().map(f).collect();
        let _ = writeln!(md, "| {agg} | {crit} | {} |", vals.join(" | "));
    }

    let k_max = a.k_max;
    let _ = writeln!(
        md,
        "\n## Histogram of k̂ (reruns per k̂)\n\n| k̂ | {} |\n|---|{}",
        header.join(" | "),
        "---|".repeat(rows.len())
    );
    for kh in 1..=k_max {
        let vals: Vec<String> = rows
            .iter()
            .map(|r| {
                let n = r.outcomes.iter().filter(|o| o.k == kh).count();
                if kh == k {
                    format!("**{n}**")
                } else {
                    n.to_string()
                }
            })
            .collect();
        let _ = writeln!(md, "| {kh} | {} |", vals.join(" | "));
    }

    let _ = writeln!(
        md,
        "\n## Split per terrain (Tables 9.2/9.4): mean number of clusters whose bare majority is the terrain\n\n| terrain | {} |\n|---|{}",
        header.join(" | "),
        "---|".repeat(rows.len())
    );
    for (c, name) in class_names.iter().enumerate() {
        let vals: Vec<String> = rows
            .iter()
            .map(|r| {
                f3(r.mean(|o| o.split.get(c).copied().unwrap_or(0) as f64))
                    .trim_end_matches('0')
                    .trim_end_matches('.')
                    .to_owned()
            })
            .map(|s| if s.is_empty() { "0".to_owned() } else { s })
            .collect();
        let _ = writeln!(md, "| {name} | {} |", vals.join(" | "));
    }

    let failures: Vec<&String> = rows.iter().flat_map(|r| r.failed.iter()).collect();
    if let Some(first) = failures.first() {
        let _ = writeln!(
            md,
            "\n{} estimates failed and are left out; first error: {first}.",
            failures.len()
        );
    }

    // The best method: most often exactly right, then most often within ±1,
    // then the smallest worst error.
    let best = rows
        .iter()
        .filter(|r| !r.outcomes.is_empty())
        .max_by(|x, y| {
            x.fraction(|o| o.k == k)
                .total_cmp(&y.fraction(|o| o.k == k))
                .then(
                    x.fraction(|o| o.k.abs_diff(k) <= 1)
                        .total_cmp(&y.fraction(|o| o.k.abs_diff(k) <= 1)),
                )
                .then(y.max_error(k).cmp(&x.max_error(k)))
        });
    if let Some(b) = best {
        let exact = b.fraction(|o| o.k == k);
        let worst = b.max_error(k);
        let n = b.outcomes.len();
        let met = exact >= 0.7 && worst <= 1 && n >= 50;
        let _ = writeln!(
            md,
            "\nTarget (best method right in ≥ 70% of 50 reruns and never off by more than 1): best is {} \
             with k̂ = {k} in {} of {n} reruns ({:.0}%), worst |k̂ − {k}| = {worst}{} → **{}**.\n",
            b.method.name(),
            b.outcomes.iter().filter(|o| o.k == k).count(),
            100.0 * exact,
            if n < 50 {
                format!(" (only {n} reruns, fewer than the 50 the target asks for)")
            } else {
                String::new()
            },
            if met { "met" } else { "missed" }
        );
    }
    Ok(md)
}

/// What a method's score is, for the panel titles.
fn score_name(m: KMethod) -> &'static str {
    match m {
        KMethod::Bic => "bic: BIC(k), argmax",
        KMethod::XMeans => "xmeans: global BIC per round",
        KMethod::GMeans => "gmeans: max A*² per round",
        KMethod::PgMeans => "pgmeans: max D/D_cv, first < 1",
        KMethod::ConsensusAri => "consensus-ari: CI_ARI(k), argmax",
        _ => "consensus-ami: CI_AMI(k), argmax",
    }
}

/// One panel per method: its score against k on one path, the true k as a
/// dashed line and k̂ as a filled marker.
fn plot(path: &Path, series: &[ScoreCurve], k_true: usize, k_max: usize, seed: u64) -> Result<()> {
    let panels: Vec<Panel> = series
        .iter()
        .map(|(method, scores, k_hat)| Panel {
            caption: score_name(*method).to_owned(),
            scores: scores.clone(),
            chosen: *k_hat,
        })
        .collect();
    score_panels(
        path,
        &format!("Score against k on the path of seed {seed} (true k = {k_true}; ● = k̂)"),
        k_true,
        k_max,
        &panels,
    )
}
