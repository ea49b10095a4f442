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
//!
//! **Guards (issue 14).** MRF-EM runs with its default guards (stop at the
//! last good iterate when a component vanishes, objective decreases counted)
//! and the pipeline's fallback (an MRF result that labels fewer clusters than
//! its GMM start is replaced by the GMM result, as `terrain-cluster` does).
//! S̄ is reported bounded (dwell and length caps, the pipeline default) and
//! unbounded (§6.3.2); per δ the report counts the paths on which MRF ended
//! below its GMM start and what the guards saw on them.
//!
//! **Baseline.** Every path's raw features also go to
//! `scripts/sklearn_clustering.py` (`GaussianMixture(n_components=k,
//! covariance_type="full", random_state=0)` on the path z-scored the same
//! way); its labels are scored here with the same metrics.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use rayon::prelude::*;
use terrain_cli::FeatureOpts;
use terrain_cluster::{
    GmmEm, GmmEmParams, Init, InitParams, InitialModel, MrfEm, MrfEmParams, NeighbourSize,
    NeighbourSizeParams, SizeBound,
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

/// What the guards saw on one MRF run with S̄, and whether it ended below its
/// GMM start (TPR).
#[derive(Default, Clone, Copy)]
struct Guard {
    below: bool,
    fallback: bool,
    stopped_vanished: bool,
    decreased: bool,
}

/// Counts of [`Guard`] over paths: below the start, and among those with a
/// fallback, a vanishing stop, a decrease, none of these; and the totals of
/// fallbacks, vanishing stops and decreases over all paths.
#[derive(Default, Clone, Copy)]
struct GuardCounts {
    below: usize,
    below_fallback: usize,
    below_vanished: usize,
    below_decreased: usize,
    below_unflagged: usize,
    fallbacks: usize,
    vanished: usize,
    decreased: usize,
}

impl GuardCounts {
    fn add(&mut self, g: Guard) {
        self.fallbacks += usize::from(g.fallback);
        self.vanished += usize::from(g.stopped_vanished);
        self.decreased += usize::from(g.decreased);
        if g.below {
            self.below += 1;
            self.below_fallback += usize::from(g.fallback);
            self.below_vanished += usize::from(g.stopped_vanished);
            self.below_decreased += usize::from(g.decreased);
            self.below_unflagged += usize::from(!(g.fallback || g.stopped_vanished || g.decreased));
        }
    }
}

#[derive(Default, Clone)]
struct Scores {
    gmm: (f64, f64),
    mrf_auto: (f64, f64),
    s_bar: f64,
    mrf_bounded: (f64, f64),
    s_bounded: f64,
    guard_bounded: Guard,
    guard_unbounded: Guard,
    sklearn: (f64, f64),
    mrf_fixed: Vec<(f64, f64)>,
    inits: Vec<(f64, f64)>,
}

/// MRF-EM from `gmm` with S neighbours and the default guards, and the
/// pipeline's fallback to the GMM result when MRF labels fewer clusters than
/// its start: the labels used and what the guards saw (`below` unset).
fn guarded_mrf(
    x: &[f64],
    d: usize,
    seq: &[usize],
    gmm: &GmmEm,
    s: usize,
) -> Result<(Vec<u32>, Guard)> {
    if s == 0 {
        return Ok((gmm.labels.clone(), Guard::default()));
    }
    let m = MrfEm::fit(x, d, seq, &gmm.model, &MrfEmParams::new(s))?;
    Ok(guard_of(m, gmm))
}

fn guard_of(m: MrfEm, gmm: &GmmEm) -> (Vec<u32>, Guard) {
    let fallback = m.checks.below_start();
    let g = Guard {
        below: false,
        fallback,
        stopped_vanished: matches!(
            m.checks.stopped,
            Some(
                terrain_cluster::MrfStop::Vanished { .. }
                    | terrain_cluster::MrfStop::EmptyWeight { .. }
            )
        ),
        decreased: m.checks.decreases > 0,
    };
    let labels = if fallback {
        gmm.labels.clone()
    } else {
        m.labels
    };
    (labels, g)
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
    let gmm_score = score(truth, &gmm.labels)?;
    let (unbounded_labels, mut guard_unbounded) = guard_of(mrf, &gmm);
    let mrf_auto = score(truth, &unbounded_labels)?;
    guard_unbounded.below = mrf_auto.0 < gmm_score.0;
    // The same test on the same k-means labels, capped (the pipeline default).
    let bounded = NeighbourSize::from_labels(
        &x,
        d,
        &seq,
        &s.labels,
        &NeighbourSizeParams {
            seed,
            bound: SizeBound::DwellAndLength,
            ..NeighbourSizeParams::new(k)
        },
    )?;
    let (bounded_labels, mut guard_bounded) = guarded_mrf(&x, d, &seq, &gmm, bounded.size)?;
    let mrf_bounded = score(truth, &bounded_labels)?;
    guard_bounded.below = mrf_bounded.0 < gmm_score.0;
    let mut out = Scores {
        gmm: gmm_score,
        mrf_auto,
        s_bar: s.size as f64,
        mrf_bounded,
        s_bounded: bounded.size as f64,
        guard_bounded,
        guard_unbounded,
        ..Scores::default()
    };
    for &sf in &FIXED_S {
        let (l, _) = guarded_mrf(&x, d, &seq, &gmm, sf)?;
        out.mrf_fixed.push(score(truth, &l)?);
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
            let (l, _) = guarded_mrf(&x, d, &seq, &g, bounded.size)?;
            out.inits.push(score(truth, &l)?);
        }
    }
    Ok(out)
}

/// The scikit-learn line: writes every path's raw features to a CSV, runs
/// `scripts/sklearn_clustering.py` on it, and scores the labels it returns
/// against each path's truth. `paths` are (seed index, features, truth).
fn sklearn_scores(
    paths: &[(usize, Vec<f64>, Vec<u32>)],
    d: usize,
    k: usize,
    tag: &str,
) -> Result<Vec<(usize, (f64, f64))>> {
    use anyhow::{Context, bail};
    use std::io::Write as _;
    let dir = std::env::temp_dir().join(format!("terrain-lab-sklearn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let input = dir.join(format!("paths_{tag}.csv"));
    let output = dir.join(format!("labels_{tag}.csv"));
    {
        let mut w = std::io::BufWriter::new(
            std::fs::File::create(&input)
                .with_context(|| format!("creating {}", input.display()))?,
        );
        write!(w, "path")?;
        for j in 0..d {
            write!(w, ",f{j}")?;
        }
        writeln!(w)?;
        for (id, x, _) in paths {
            for row in x.chunks_exact(d) {
                write!(w, "{id}")?;
                for v in row {
                    write!(w, ",{v:?}")?;
                }
                writeln!(w)?;
            }
        }
        w.flush()?;
    }
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scripts/sklearn_clustering.py"
    );
    let status = std::process::Command::new("python3")
        .arg(script)
        .arg("--input")
        .arg(&input)
        .arg("--k")
        .arg(k.to_string())
        .arg("--out")
        .arg(&output)
        .status()
        .with_context(|| format!("running python3 {script}"))?;
    if !status.success() {
        bail!("python3 {script} on {} failed: {status}", input.display());
    }
    let text = std::fs::read_to_string(&output)
        .with_context(|| format!("reading {}", output.display()))?;
    let mut labels: Vec<Vec<u32>> = vec![vec![]; paths.len()];
    let index: std::collections::HashMap<usize, usize> =
        paths.iter().enumerate().map(|(i, p)| (p.0, i)).collect();
    for (line_no, line) in text.lines().enumerate().skip(1) {
        let mut f = line.split(',');
        let (Some(id), Some(l), None) = (f.next(), f.next(), f.next()) else {
            bail!(
                "{} line {}: expected path,label, got {line:?}",
                output.display(),
                line_no + 1
            );
        };
        let id: usize = id
            .parse()
            .with_context(|| format!("{} line {}: path {id:?}", output.display(), line_no + 1))?;
        let l: u32 = l
            .parse()
            .with_context(|| format!("{} line {}: label {l:?}", output.display(), line_no + 1))?;
        let Some(&i) = index.get(&id) else {
            bail!(
                "{} line {}: unknown path {id}",
                output.display(),
                line_no + 1
            );
        };
        labels[i].push(l);
    }
    let _ = std::fs::remove_file(&input);
    let _ = std::fs::remove_file(&output);
    let _ = std::fs::remove_dir(&dir);
    paths
        .iter()
        .zip(labels)
        .map(|((id, _, truth), l)| {
            if l.len() != truth.len() {
                bail!(
                    "{script}: {} labels for path {id} of {} windows",
                    l.len(),
                    truth.len()
                );
            }
            Ok((*id, score(truth, &l)?))
        })
        .collect()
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
        m.mrf_bounded = add(m.mrf_bounded, s.mrf_bounded);
        m.s_bounded += s.s_bounded / n;
        m.sklearn = add(m.sklearn, s.sklearn);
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
        let results: Vec<(usize, Result<Scores>)> = seeds
            .par_iter()
            .enumerate()
            .map(|(id, &seed)| {
                let r = path_of(&pool, delta, seed, None).and_then(|(windows, labels)| {
                    let x = gather_rows(&set.features, d, &windows);
                    one_path(&x, d, &labels, k, seed, delta == 16)
                });
                (id, r)
            })
            .collect();
        // A path whose EM degenerates (a component collapsing onto identical
        // windows) is counted and left out rather than ending the experiment.
        let mut ok = vec![];
        let mut failed = vec![];
        for (id, r) in results {
            match r {
                Ok(s) => ok.push((id, s)),
                Err(e) => failed.push(format!("{e:#}")),
            }
        }
        // The scikit-learn line on exactly the paths kept.
        let sk_paths: Vec<(usize, Vec<f64>, Vec<u32>)> = ok
            .iter()
            .map(|(id, _)| {
                let (windows, labels) = path_of(&pool, delta, seeds[*id], None)?;
                Ok((*id, gather_rows(&set.features, d, &windows), labels))
            })
            .collect::<Result<_>>()?;
        // (No path kept, no line: the row says every path failed.)
        let sk = if sk_paths.is_empty() {
            vec![]
        } else {
            sklearn_scores(&sk_paths, d, k, &delta.to_string())?
        };
        for ((id, s), (sk_id, sks)) in ok.iter_mut().zip(sk) {
            anyhow::ensure!(*id == sk_id, "scikit-learn scores out of order");
            s.sklearn = sks;
        }
        let ok: Vec<Scores> = ok.into_iter().map(|(_, s)| s).collect();
        let mut guards = (GuardCounts::default(), GuardCounts::default());
        for s in &ok {
            guards.0.add(s.guard_bounded);
            guards.1.add(s.guard_unbounded);
        }
        eprintln!(
            "terrain-lab clustering: patches of {delta}: {} paths, {} failed",
            ok.len(),
            failed.len()
        );
        rows.push(PatchRow {
            delta,
            mean: mean(&ok),
            paths: ok.len(),
            failed,
            guards,
        });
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
         neighbour size S̄ (§6), bounded by the labels' dwell statistic and the path length (the pipeline \
         default) or unbounded (the dissertation's rule), or with a fixed S. Every MRF-EM run has the \
         guards of issue 14: it stops at its last good iterate when a cluster vanishes, and an MRF result \
         that labels fewer clusters than its GMM start is replaced by the GMM result (a counted fallback, \
         as `terrain-cluster` does). scikit-learn: `GaussianMixture(n_components={k}, \
         covariance_type=\"full\", random_state=0)` on the same paths and features, z-scored the same way \
         (`scripts/sklearn_clustering.py`, which the lab calls). Scores: Hungarian-matched average per-class \
         TPR and AMI (sqrt), means over reruns. Caveat: BorealTC runs are single-terrain, so every patch \
         boundary is an artificial join.\n",
        config.features,
        config.channel_list(),
        set.len(),
        a.reruns,
        a.seed
    );
    let _ = writeln!(md, "## GMM vs MRF (Tables 6.1–6.4): TPR / AMI\n");
    let _ = writeln!(
        md,
        "| δ | scikit-learn GMM | GMM | MRF S̄ bounded | mean S̄ bounded | MRF S̄ unbounded | mean S̄ unbounded | {} |",
        FIXED_S
            .iter()
            .map(|s| format!("MRF S={s}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|{}",
        "---|".repeat(FIXED_S.len())
    );
    for r in &rows {
        let (delta, s) = (r.delta, &r.mean);
        if r.paths == 0 {
            let _ = writeln!(
                md,
                "| {delta} | — (all {} paths failed: {}) |",
                r.failed.len(),
                r.failed.first().map_or("", String::as_str)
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
            "| {delta} | {:.3} / {:.3} | {:.3} / {:.3} | {:.3} / {:.3} | {:.1} | {:.3} / {:.3} | {:.1} | {} |",
            s.sklearn.0,
            s.sklearn.1,
            s.gmm.0,
            s.gmm.1,
            s.mrf_bounded.0,
            s.mrf_bounded.1,
            s.s_bounded,
            s.mrf_auto.0,
            s.mrf_auto.1,
            s.s_bar,
            fixed.join(" | ")
        );
    }
    let failures: usize = rows.iter().map(|r| r.failed.len()).sum();
    if failures > 0 {
        let _ = writeln!(
            md,
            "\n{failures} paths were left out because EM failed on them; first error: {}.",
            rows.iter()
                .flat_map(|r| r.failed.first())
                .next()
                .map_or("", String::as_str)
        );
    }
    let _ = writeln!(
        md,
        "\n## When MRF ended below its GMM start, and why\n\n\
         Per δ and S̄ variant: paths on which MRF's TPR is below its own GMM start's, and among them \
         those with a fallback to the GMM (MRF labelled fewer clusters than the start even at its last \
         good iterate), a stop at the last good iterate because a cluster vanished, and at least one \
         objective decrease beyond 1e-3·|L2| (iterations ≥ 2; counted, not acted on); \"none\" is a loss \
         with no guard event (the smoothing itself cost accuracy). The last three columns count the \
         events over all paths. A fallback returns the GMM, so it never ends below the start.\n"
    );
    let _ = writeln!(
        md,
        "| δ | S̄ | paths | MRF < GMM | of which fallback | vanish stop | decrease | none | fallbacks (all) | vanish stops (all) | paths with decreases (all) |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows.iter().filter(|r| r.paths > 0) {
        for (name, g) in [("bounded", &r.guards.0), ("unbounded", &r.guards.1)] {
            let _ = writeln!(
                md,
                "| {} | {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                r.delta,
                r.paths,
                g.below,
                g.below_fallback,
                g.below_vanished,
                g.below_decreased,
                g.below_unflagged,
                g.fallbacks,
                g.vanished,
                g.decreased
            );
        }
    }
    if let Some(r) = rows.iter().find(|r| r.delta == 16 && r.paths > 0) {
        let s = &r.mean;
        let _ = writeln!(
            md,
            "\n## Initialisations at δ = 16 (Tables 7.1–7.2): MRF-EM (S̄ bounded) TPR / AMI\n"
        );
        let _ = writeln!(md, "| init | TPR | AMI |\n|---|---|---|");
        let _ = writeln!(
            md,
            "| scikit-learn GaussianMixture (its own k-means init) | {:.3} | {:.3} |",
            s.sklearn.0, s.sklearn.1
        );
        for ((name, _), (t, m)) in INITS.iter().zip(&s.inits) {
            let _ = writeln!(md, "| {name} | {t:.3} | {m:.3} |");
        }
        let gain = s.mrf_bounded.0 - s.gmm.0;
        let _ = writeln!(
            md,
            "\nTarget at δ = 16 (MRF with S̄ and PCA-MRF init ≥ GMM + 0.08 TPR, AMI ≥ 0.45): MRF (S̄ bounded) − GMM = {gain:+.3} TPR \
             ({}), AMI {:.3} ({}); unbounded S̄: {:+.3} TPR, AMI {:.3}.\n",
            if gain >= 0.08 { "met" } else { "missed" },
            s.mrf_bounded.1,
            if s.mrf_bounded.1 >= 0.45 {
                "met"
            } else {
                "missed"
            },
            s.mrf_auto.0 - s.gmm.0,
            s.mrf_auto.1
        );
        let _ = writeln!(
            md,
            "What Gaussian clustering of these features can reach at all, and why the targets are \
             missed: [clustering-ceiling.md](clustering-ceiling.md) (an in-sample class-Gaussian \
             oracle on the same paths).\n"
        );
    }
    let worst = rows
        .iter()
        .filter(|r| r.paths > 0)
        .map(|r| (r.delta, r.mean.mrf_bounded.0 - r.mean.gmm.0))
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    if worst.1.is_finite() {
        let _ = writeln!(
            md,
            "Target at every δ (MRF ≥ GMM − 0.01 TPR on average): worst MRF (S̄ bounded) − GMM = {:+.3} at δ = {} ({}).\n",
            worst.1,
            worst.0,
            if worst.1 >= -0.01 { "met" } else { "missed" }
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

/// One patch length's results.
struct PatchRow {
    delta: usize,
    mean: Scores,
    /// Paths used.
    paths: usize,
    /// Errors of the failed ones.
    failed: Vec<String>,
    /// Guard counts of MRF with the bounded and the unbounded S̄.
    guards: (GuardCounts, GuardCounts),
}

fn plot(path: &Path, rows: &[PatchRow]) -> Result<()> {
    let rows: Vec<(usize, &Scores)> = rows
        .iter()
        .filter(|r| r.paths > 0)
        .map(|r| (r.delta, &r.mean))
        .collect();
    let series = [
        Series {
            label: "GMM-EM".into(),
            points: rows.iter().map(|(d, s)| (*d as f64, s.gmm.0)).collect(),
            colour: Some(BLUE),
        },
        Series {
            label: "MRF-EM (S̄ bounded)".into(),
            points: rows
                .iter()
                .map(|(d, s)| (*d as f64, s.mrf_bounded.0))
                .collect(),
            colour: Some(RED),
        },
        Series {
            label: "MRF-EM (S̄ unbounded)".into(),
            points: rows
                .iter()
                .map(|(d, s)| (*d as f64, s.mrf_auto.0))
                .collect(),
            colour: None,
        },
        Series {
            label: "scikit-learn GaussianMixture".into(),
            points: rows.iter().map(|(d, s)| (*d as f64, s.sklearn.0)).collect(),
            colour: None,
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
