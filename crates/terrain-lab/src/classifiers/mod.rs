//! `terrain-lab classifiers`: every classifier × feature configurations
//! (descriptor, log compression, DC bin, az alone or six channels),
//! leave-runs-out (grouped k-fold by run) single-observation average
//! per-class TPR with the per-class rates, training time, posterior time per
//! window and model size (the dissertation's Tables 5.4–5.7), beside a plain
//! scikit-learn line computed on the same folds and feature matrices
//! (`--sklearn`, [`crate::sklearn`]), and the confusion matrix of the best
//! configuration. Configurations with `/wheel` append the eight wheel-service
//! features (terrain-dsp's `wheel_features`) to the IMU ones, `wheel` alone
//! uses only them; a table then shows what they do on runs of different
//! speeds (held-out runs by tercile of runs.csv's `mean_abs_linear_speed`).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use terrain_cli::Progress;
use terrain_cli::choices::{ClassifierItem, classifiers_of};
use terrain_dsp::FeatureConfig;
use terrain_eval::dataset::{Dataset, WindowSet, extract_windows, open};
use terrain_eval::metrics::{ConfusionMatrix, average_tpr, per_class_tpr};
use terrain_filter::PosteriorClassifier;
use terrain_filter::model::{ClassifierKind, ClassifierParams};
use terrain_filter::model_selection::{Fold, grouped_k_fold};
use terrain_filter::training::LabelledRows;

mod config_spec;
mod protocol;

pub use config_spec::ConfigSpec;
pub use protocol::{PAPER_SEED, Protocol, paper_pieces};

use crate::report::{check_report, load_average, report_head, write_report};
use crate::sklearn::{Exported, SklearnLine, SklearnOutcome, export, run_script};

/// The configurations of the report, cheap first (the LB families take
/// seconds per fold, the DAS of six axes minutes for the SVM and the MLP).
pub const DEFAULT_CONFIGS: &str = "lb/az,lb/six,loglb/az,loglb/six,lb/az/nodc,lb/six/nodc,\
loglb/az/nodc,loglb/six/nodc,logdas/az,logdas/six,wheel,loglb/az/wheel,loglb/six/wheel,\
logdas/six/wheel";

/// Arguments of `terrain-lab classifiers`.
#[derive(Debug, Args)]
pub struct ClassifiersArgs {
    /// A BorealTC folder (the full set for reports: ../shared/data/borealtc).
    #[arg(long, short)]
    pub input: PathBuf,
    /// Classifiers, comma-separated, or `all` for every kind.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "svm")]
    pub classifier: Vec<ClassifierItem>,
    /// Feature configurations, comma-separated, in table order: each is
    /// `[log]KIND/CHANNELS[/nodc][/wheel]` with KIND das, lb, le:M or ld,
    /// CHANNELS az or six (the six axes), `log` for log compression with the
    /// default floor (ln(v + 0.001)), `/nodc` for the DC bin dropped and
    /// `/wheel` for the eight wheel features appended; or `wheel` alone (the
    /// wheel features only).
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_CONFIGS)]
    pub configs: Vec<ConfigSpec>,
    /// Add the plain scikit-learn line of `scripts/sklearn_classifiers.py`,
    /// on the same folds and feature matrices, to every table (the report
    /// says so when Python or scikit-learn is missing).
    #[arg(long)]
    pub sklearn: bool,
    /// The scikit-learn models: svc (`StandardScaler` + `SVC(C=10,
    /// gamma="scale")`), rf (`RandomForestClassifier(n_estimators=200,
    /// random_state=0)`).
    #[arg(long, default_value = "svc,rf")]
    pub sklearn_models: String,
    /// Keep the exported feature matrices (`config<i>.csv`: fold, run,
    /// label, features per window) in this folder rather than a temporary
    /// one, for the script to be rerun on them by hand.
    #[arg(long, value_name = "DIR")]
    pub export: Option<PathBuf>,
    /// The Python interpreter for `--sklearn`.
    #[arg(long, default_value = "python3")]
    pub python: String,
    /// Write the report after each configuration (marked incomplete until
    /// the last), for long runs.
    #[arg(long)]
    pub partial: bool,
    /// Folds of the leave-runs-out evaluation.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// How windows are split into folds: `runs` (whole runs held out, the
    /// honest default) or `paper` (the BorealTC paper's protocol: 5 s pieces
    /// dealt to stratified shuffled folds, so that pieces of one run are on
    /// both sides — leaky across runs, for comparing with its 94 % only).
    #[arg(long, value_enum, default_value_t = Protocol::Runs)]
    pub protocol: Protocol,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The Markdown report to write.
    #[arg(long)]
    pub report: PathBuf,
    /// Replace an existing report (the input is never replaced).
    #[arg(long)]
    pub force: bool,
}

/// One classifier on one feature configuration.
pub struct Cell {
    /// Classifier.
    pub kind: ClassifierKind,
    /// Hyper-parameters used.
    pub params: ClassifierParams,
    /// Leave-runs-out average per-class TPR.
    pub tpr: f64,
    /// Per-class TPRs.
    pub per_class: Vec<f64>,
    /// Mean training time per fold, s.
    pub fit_s: f64,
    /// Mean posterior time per window, µs (one window at a time, steady state).
    pub predict_us: f64,
    /// Size of the fitted classifier's JSON, bytes (last fold).
    pub model_bytes: usize,
    /// Truth and out-of-fold prediction of every window.
    pub truth_pred: (Vec<u32>, Vec<u32>),
}

/// The rows a classifier is trained on: the features of `set`, `labels`,
/// the runs as groups.
pub fn labelled_rows<'a>(set: &'a WindowSet, labels: &'a [u32]) -> LabelledRows<'a> {
    LabelledRows {
        x: &set.features,
        d: set.dim(),
        labels,
        groups: &set.run,
        n_classes: set.class_names.len(),
    }
}

/// The windows of one configuration, their labels and the grouped folds.
pub struct Prepared {
    /// The windows.
    pub set: WindowSet,
    /// Class index per window.
    pub labels: Vec<u32>,
    /// The folds (whole runs as groups, or the paper's pieces).
    pub folds: Vec<Fold>,
}

/// Extracts the windows of `config` and cuts the folds.
pub fn prepare(
    data: &Dataset,
    config: &FeatureConfig,
    folds: usize,
    seed: u64,
    protocol: Protocol,
) -> Result<Prepared> {
    let set = extract_windows(data, config)?;
    let labels = set.labels()?;
    // Under the paper's protocol the groups are 5 s pieces; the grouped
    // k-fold then deals them stratified by class after a seeded shuffle, and
    // purges from training the windows that overlap a test window in time.
    let folds = match protocol {
        Protocol::Runs => grouped_k_fold(&set.run, &labels, &set.run, folds, seed)?,
        Protocol::Paper => {
            let pieces = paper_pieces(&set.run, &set.start_ns);
            grouped_k_fold(&pieces, &labels, &set.run, folds, PAPER_SEED)?
        }
    };
    Ok(Prepared { set, labels, folds })
}

/// Leave-runs-out evaluation of one classifier on prepared windows.
pub fn evaluate(p: &Prepared, kind: ClassifierKind, seed: u64) -> Result<Cell> {
    let (set, labels) = (&p.set, &p.labels);
    let k = set.class_names.len();
    let rows = labelled_rows(set, labels);
    let params = kind.default_params();
    let mut pred = vec![0u32; labels.len()];
    let (mut fit_s, mut predict_s, mut predicted, mut model_bytes) = (0.0, 0.0, 0usize, 0);
    for f in &p.folds {
        let t0 = Instant::now();
        let (z, model) = rows.fit(&f.train, &params, seed)?;
        fit_s += t0.elapsed().as_secs_f64();
        model_bytes = serde_json::to_vec(&model).map_or(0, |v| v.len());
        let d = set.dim();
        let mut x = vec![0.0; d];
        let mut scratch = vec![0.0; model.scratch_len()];
        let mut p = vec![0.0; k];
        let t1 = Instant::now();
        for &i in &f.test {
            x.copy_from_slice(set.row(i));
            z.transform_row(&mut x)?;
            model.posterior(&x, &mut scratch, &mut p)?;
            pred[i] = terrain_dsp::log_space::argmax(&p) as u32;
        }
        predict_s += t1.elapsed().as_secs_f64();
        predicted += f.test.len();
    }
    let tpr = average_tpr(labels, &pred)?;
    let mut per_class = vec![f64::NAN; k];
    for r in per_class_tpr(labels, &pred)? {
        per_class[r.class as usize] = r.recall;
    }
    Ok(Cell {
        kind,
        params,
        tpr,
        per_class,
        fit_s: fit_s / p.folds.len() as f64,
        predict_us: predict_s / predicted.max(1) as f64 * 1e6,
        model_bytes,
        truth_pred: (labels.clone(), pred),
    })
}

/// Runs the experiment and writes the report.
pub fn run(a: &ClassifiersArgs) -> Result<()> {
    check_report(&a.report, a.force, &a.input)?;
    let kinds = classifiers_of(&a.classifier)?;
    if a.configs.is_empty() {
        bail!("--configs: name at least one configuration");
    }
    let data = open(std::slice::from_ref(&a.input))?;
    let needs_wheel = a.configs.iter().any(|c| c.wheel);
    if needs_wheel && let Some(r) = data.recordings.iter().find(|r| r.wheel.is_empty()) {
        bail!(
            "--configs names wheel configurations, but run {} has no wheel data (runs.csv pro_file)",
            r.run_id
        );
    }
    let md = experiment(&data, &kinds, a)?;
    write_report(
        &a.report,
        &md,
        a.force || (a.partial && a.configs.len() > 1),
        &a.input,
    )
}

/// One configuration's results: the classifiers' cells and the
/// scikit-learn outcome.
struct Group {
    spec: ConfigSpec,
    cells: Vec<Cell>,
    sklearn: Option<SklearnOutcome>,
    /// Run index of every window (into the data set's recordings).
    runs: Vec<u32>,
}

impl Group {
    fn sklearn_lines(&self) -> &[SklearnLine] {
        match &self.sklearn {
            Some(SklearnOutcome::Lines { lines, .. }) => lines,
            _ => &[],
        }
    }
}

/// Evaluates every kind on every configuration and returns the report.
fn experiment(data: &Dataset, kinds: &[ClassifierKind], a: &ClassifiersArgs) -> Result<String> {
    let bar = Progress::bar((a.configs.len() * kinds.len()) as u64, "classifiers");
    let tmp = a.export.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("terrain-lab-sklearn-{}", std::process::id()))
    });
    if a.sklearn || a.export.is_some() {
        std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    }
    let mut groups: Vec<Group> = vec![];
    let mut windows = 0;
    for (ci, spec) in a.configs.iter().enumerate() {
        let p = prepare(data, &spec.config(), a.folds, a.seed, a.protocol)
            .with_context(|| spec.to_string())?;
        windows = p.set.len();
        let mut cells = vec![];
        for kind in kinds {
            cells.push(evaluate(&p, *kind, a.seed).with_context(|| format!("{kind} on {spec}"))?);
            bar.set((ci * kinds.len() + cells.len()) as u64);
        }
        let csv = tmp.join(format!("config{ci}.csv"));
        if a.sklearn || a.export.is_some() {
            export(&p.set, &p.labels, &p.folds, &csv)?;
        }
        let sklearn = if a.sklearn {
            let shape = Exported {
                windows: p.set.len(),
                folds: p.folds.len(),
                dim: p.set.dim(),
                classes: p.set.class_names.len(),
            };
            let out = run_script(&a.python, &csv, shape, &a.sklearn_models)
                .with_context(|| format!("scikit-learn on {spec}"))?;
            if a.export.is_none() {
                let _ = std::fs::remove_file(&csv);
            }
            Some(out)
        } else {
            None
        };
        groups.push(Group {
            spec: spec.clone(),
            cells,
            sklearn,
            runs: p.set.run.clone(),
        });
        // A long report is written after each configuration, marked
        // incomplete until the last, so that an interrupted run leaves the
        // configurations it finished.
        if a.partial && ci + 1 < a.configs.len() {
            let mut md = render(data, &groups, a, windows);
            let _ = writeln!(
                md,
                "\n**Incomplete:** {} of {} configurations done when this was written; the run \
                 was still going or was interrupted.",
                ci + 1,
                a.configs.len()
            );
            write_report(&a.report, &md, a.force || ci > 0, &a.input)?;
        }
    }
    bar.finish();
    if a.sklearn && a.export.is_none() {
        let _ = std::fs::remove_dir(&tmp);
    }
    Ok(render(data, &groups, a, windows))
}

/// The report's Markdown.
fn render(data: &Dataset, groups: &[Group], a: &ClassifiersArgs, windows: usize) -> String {
    let names = &data.class_names;
    let mut md = report_head(match a.protocol {
        Protocol::Runs => "Classifiers on BorealTC, runs held out",
        Protocol::Paper => "Classifiers on BorealTC under the paper's leaky protocol",
    });
    if a.protocol == Protocol::Paper {
        let _ = writeln!(
            md,
            "**Leaky protocol, not a held-out result** (`--protocol paper`, issue #12 item 4). \
             The BorealTC paper (LaRocque et al., IROS 2024: 93.96 % CNN, 93.68 % Mamba, IMU + \
             wheel) cuts runs into 5 s pieces and splits the pieces with \
             `StratifiedKFold(5, shuffle=True, random_state=21)`, so pieces of one run land in \
             both training and test. Here each run is cut into 5 s pieces (the windows whose \
             start lies in the same 5 s of the run) and the pieces are dealt to {} folds \
             stratified by class after a shuffle with seed {PAPER_SEED} of our generator (not \
             scikit-learn's permutation); windows that share samples with a test window are \
             purged from training. Each 1.28 s window is classified on its own (the paper \
             classifies whole 5 s pieces). Read this only against the paper's number; the \
             honest figures are the leave-runs-out tables of `docs/results/classifiers.md`.\n",
            a.folds
        );
    }
    let _ = writeln!(
        md,
        "{}: {}-fold grouped cross-validation with {} as groups \
         (seed {}); the z-score normaliser is fitted on each fold's training windows. \
         Single-observation average per-class TPR (eq. 2.1) of the pooled out-of-fold \
         predictions over {windows} windows of {} runs (IMU only unless the configuration \
         says `wheel`). Every classifier runs \
         with its documented default hyper-parameters (listed at the end; `terraind train` \
         searches a grid). Posterior time is one window at a time through the same call \
         the engine makes, on this 2-core machine shared with other jobs (1-minute load \
         average {} when the report was written); training time is the mean per fold.\n",
        match a.protocol {
            Protocol::Runs => "Leave-runs-out",
            Protocol::Paper => "Paper protocol",
        },
        a.folds,
        match a.protocol {
            Protocol::Runs => "whole runs",
            Protocol::Paper => "5 s pieces of runs",
        },
        match a.protocol {
            Protocol::Runs => a.seed,
            Protocol::Paper => PAPER_SEED,
        },
        data.recordings.len(),
        load_average()
    );
    let _ = writeln!(
        md,
        "Feature configurations: `LB`/`DAS` raw amplitudes; `log` = ln(v + 0.001) of every \
         value (`--compression log`); `noDC` = the DC bin (DAS/LB bin 0, the window mean: \
         gravity on the axis) dropped (`--dc drop`); `az` alone or the six axes; `+ wheel` \
         = the eight wheel-service features of `pro_XX.csv` appended (`--wheel on`: mean \
         |current| left and right, current sd, mean |velocity| left and right, mean |vL − vR|, \
         mean |vL + vR|, mean current per speed, over the readings inside each window; \
         terrain-dsp `wheel_features`), `wheel` = those eight alone. Configurations without \
         `wheel` are IMU only.\n"
    );
    sklearn_note(&mut md, groups, a);

    // Summary: classifiers (and scikit-learn lines) × configurations.
    let _ = writeln!(
        md,
        "## Average per-class TPR\n\n| classifier | {} |\n|---|{}",
        groups
            .iter()
            .map(|g| g.spec.to_string())
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(groups.len())
    );
    let n_kinds = groups.first().map_or(0, |g| g.cells.len());
    for i in 0..n_kinds {
        let vals: Vec<String> = groups
            .iter()
            .map(|g| format!("{:.3}", g.cells[i].tpr))
            .collect();
        let _ = writeln!(md, "| {} | {} |", groups[0].cells[i].kind, vals.join(" | "));
    }
    let n_sk = groups
        .iter()
        .map(|g| g.sklearn_lines().len())
        .max()
        .unwrap_or(0);
    for j in 0..n_sk {
        let name = groups
            .iter()
            .find_map(|g| g.sklearn_lines().get(j).map(|l| l.name.clone()))
            .unwrap_or_default();
        let vals: Vec<String> = groups
            .iter()
            .map(|g| {
                g.sklearn_lines()
                    .get(j)
                    .map_or("–".to_string(), |l| format!("{:.3}", l.tpr))
            })
            .collect();
        let _ = writeln!(md, "| *{name}* | {} |", vals.join(" | "));
    }
    let _ = writeln!(md);

    effects(&mut md, groups);

    // One table per configuration: the classifiers, then the scikit-learn lines.
    let _ = writeln!(
        md,
        "## Per configuration, with per-class TPR\n\n`Δ sk` is the classifier's TPR minus the \
         scikit-learn SVC line of the same table (negative: it loses to the plain baseline).\n"
    );
    for g in groups {
        let _ = writeln!(
            md,
            "### {}\n\n| method | TPR | Δ sk | {} | fit s/fold | posterior µs | KiB |\n|---|---|---|{}---|---|---|",
            g.spec,
            names.join(" | "),
            "---|".repeat(names.len())
        );
        let sk = g.sklearn_lines().first().map(|l| l.tpr);
        let delta = |t: f64| sk.map_or("–".to_string(), |s| format!("{:+.3}", t - s));
        for c in &g.cells {
            let _ = writeln!(
                md,
                "| {} | {:.3} | {} | {} | {:.2} | {:.1} | {:.0} |",
                c.kind,
                c.tpr,
                delta(c.tpr),
                rates(&c.per_class),
                c.fit_s,
                c.predict_us,
                c.model_bytes as f64 / 1024.0
            );
        }
        for l in g.sklearn_lines() {
            let _ = writeln!(
                md,
                "| *{}* | {:.3} | {} | {} | {:.2} | – | – |",
                l.name,
                l.tpr,
                delta(l.tpr),
                rates(&l.per_class),
                l.fit_s
            );
        }
        if let Some(SklearnOutcome::Absent(why)) = &g.sklearn {
            let _ = writeln!(md, "\nscikit-learn line absent: {why}");
        }
        let _ = writeln!(md);
    }

    speed_tables(&mut md, data, groups, &a.input);
    losers(&mut md, groups);
    best_confusion(&mut md, groups, names);

    let _ = writeln!(md, "## Hyper-parameters\n");
    if let Some(g) = groups.first() {
        for c in &g.cells {
            let _ = writeln!(md, "- {}: {}", c.kind, c.params.summary());
        }
        for l in g.sklearn_lines() {
            let _ = writeln!(md, "- {}: `{}`", l.name, l.pipeline);
        }
    }
    md
}

/// Per-class rates, `|`-separated.
fn rates(per_class: &[f64]) -> String {
    per_class
        .iter()
        .map(|r| {
            if r.is_nan() {
                "–".to_string()
            } else {
                format!("{r:.3}")
            }
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

/// Where the scikit-learn line comes from, or why it is absent.
fn sklearn_note(md: &mut String, groups: &[Group], a: &ClassifiersArgs) {
    if !a.sklearn {
        let _ = writeln!(
            md,
            "**No scikit-learn line:** this report was made without `--sklearn`.\n"
        );
        return;
    }
    let version = groups.iter().find_map(|g| match &g.sklearn {
        Some(SklearnOutcome::Lines { version, .. }) => Some(version.clone()),
        _ => None,
    });
    match version {
        Some(v) => {
            let _ = writeln!(
                md,
                "The *sklearn* lines (italic) are plain scikit-learn {v} models run by \
                 `scripts/sklearn_classifiers.py` on exactly the same feature matrices and \
                 folds (the lab exports each configuration's windows with their fold, run and \
                 label); each standardises inside its pipeline, fitted on the training runs.\n"
            );
        }
        None => {
            let why = groups
                .iter()
                .find_map(|g| match &g.sklearn {
                    Some(SklearnOutcome::Absent(w)) => Some(w.clone()),
                    _ => None,
                })
                .unwrap_or_default();
            let _ = writeln!(
                md,
                "**The scikit-learn line is absent** from every table: {why}\n"
            );
        }
    }
}

/// TPR differences between configurations that differ in one option only:
/// log compression (log − raw) and the DC bin (dropped − kept).
fn effects(md: &mut String, groups: &[Group]) {
    let mut pairs: Vec<(String, usize, usize)> = vec![];
    for (i, a) in groups.iter().enumerate() {
        for (j, b) in groups.iter().enumerate() {
            let (x, y) = (&a.spec, &b.spec);
            if !x.wheel && y.wheel && x.imu_part().is_some() && y.imu_part().as_ref() == Some(x) {
                pairs.push((format!("wheel − IMU, {}", x), i, j));
            }
            let same = x.kind == y.kind
                && x.six == y.six
                && x.wheel == y.wheel
                && !x.wheel_only
                && !y.wheel_only;
            if same && x.no_dc == y.no_dc && !x.log && y.log {
                pairs.push((format!("log − raw, {}", x), i, j));
            }
            if same && x.log == y.log && !x.no_dc && y.no_dc {
                pairs.push((format!("noDC − DC, {}", x), i, j));
            }
        }
    }
    if pairs.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "## Effect of log compression, of dropping the DC bin and of the wheel features\n\nTPR of the second \
         configuration minus the first, per method (positive: the option helps on runs \
         held out).\n\n| method | {} |\n|---|{}",
        pairs
            .iter()
            .map(|p| p.0.as_str())
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(pairs.len())
    );
    let n_kinds = groups.first().map_or(0, |g| g.cells.len());
    for k in 0..n_kinds {
        let vals: Vec<String> = pairs
            .iter()
            .map(|&(_, i, j)| format!("{:+.3}", groups[j].cells[k].tpr - groups[i].cells[k].tpr))
            .collect();
        let _ = writeln!(md, "| {} | {} |", groups[0].cells[k].kind, vals.join(" | "));
    }
    let n_sk = groups
        .iter()
        .map(|g| g.sklearn_lines().len())
        .min()
        .unwrap_or(0);
    for s in 0..n_sk {
        let vals: Vec<String> = pairs
            .iter()
            .map(|&(_, i, j)| {
                format!(
                    "{:+.3}",
                    groups[j].sklearn_lines()[s].tpr - groups[i].sklearn_lines()[s].tpr
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "| *{}* | {} |",
            groups[0].sklearn_lines()[s].name,
            vals.join(" | ")
        );
    }
    let _ = writeln!(md);
}

/// Each held-out run's mean |linear speed| (runs.csv column
/// `mean_abs_linear_speed`), by run id; `None` if the column is absent.
fn run_speeds(input: &std::path::Path) -> Option<std::collections::HashMap<String, f64>> {
    let text = std::fs::read_to_string(input.join("runs.csv")).ok()?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').map(str::trim).collect();
    let id = header.iter().position(|h| *h == "run_id")?;
    let speed = header.iter().position(|h| *h == "mean_abs_linear_speed")?;
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            Some((
                c.get(id)?.trim().to_string(),
                c.get(speed)?.trim().parse().ok()?,
            ))
        })
        .collect()
}

/// What the wheel features do on runs of different speeds: the runs split
/// into terciles by their mean |linear speed|, and each classifier's TPR
/// over the held-out windows of each tercile, IMU only beside IMU + wheel.
fn speed_tables(md: &mut String, data: &Dataset, groups: &[Group], input: &std::path::Path) {
    let pairs: Vec<(&Group, &Group)> = groups
        .iter()
        .filter(|g| g.spec.wheel && !g.spec.wheel_only)
        .filter_map(|g| {
            let imu = g.spec.imu_part()?;
            groups.iter().find(|h| h.spec == imu).map(|h| (h, g))
        })
        .collect();
    if pairs.is_empty() {
        return;
    }
    let Some(speeds) = run_speeds(input) else {
        let _ = writeln!(
            md,
            "## By speed\n\nNo table: runs.csv has no `mean_abs_linear_speed` column.\n"
        );
        return;
    };
    let speed_of: Vec<f64> = data
        .recordings
        .iter()
        .map(|r| speeds.get(&r.run_id).copied().unwrap_or(f64::NAN))
        .collect();
    let mut order: Vec<usize> = (0..speed_of.len()).collect();
    order.sort_by(|&a, &b| speed_of[a].total_cmp(&speed_of[b]));
    let n = order.len();
    let mut tercile = vec![0usize; n];
    for (rank, &r) in order.iter().enumerate() {
        tercile[r] = (rank * 3 / n.max(1)).min(2);
    }
    let range = |t: usize| {
        let v: Vec<f64> = (0..n)
            .filter(|&r| tercile[r] == t)
            .map(|r| speed_of[r])
            .collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{lo:.2}–{hi:.2} m/s, {} runs", v.len())
    };
    let names = ["slow", "middle", "fast"];
    let _ = writeln!(
        md,
        "## By speed: what the wheel features do\n\nThe {n} runs split into terciles by their mean \
         |linear speed| (runs.csv `mean_abs_linear_speed`): slow {}, middle {}, fast {}. Each \
         cell is the average per-class TPR over the held-out windows of that tercile's runs \
         (the same out-of-fold predictions as above), IMU only → IMU + wheel.\n",
        range(0),
        range(1),
        range(2)
    );
    // The TPR of one cell over the windows of tercile `t`'s runs.
    let tpr_in = |g: &Group, c: &Cell, t: usize| -> Option<f64> {
        let (truth, pred): (Vec<u32>, Vec<u32>) = g
            .runs
            .iter()
            .zip(c.truth_pred.0.iter().zip(&c.truth_pred.1))
            .filter(|(r, _)| tercile.get(**r as usize) == Some(&t))
            .map(|(_, (a, b))| (*a, *b))
            .unzip();
        average_tpr(&truth, &pred).ok()
    };
    for (imu, wheel) in pairs {
        let _ = writeln!(
            md,
            "### {} → {}\n\n| classifier | {} | all |\n|---|---|---|---|---|",
            imu.spec,
            wheel.spec,
            names.join(" | ")
        );
        for (a, b) in imu.cells.iter().zip(&wheel.cells) {
            let cells: Vec<String> = (0..3)
                .map(|t| match (tpr_in(imu, a, t), tpr_in(wheel, b, t)) {
                    (Some(x), Some(y)) => format!("{x:.3} → {y:.3} ({:+.3})", y - x),
                    _ => "–".to_string(),
                })
                .collect();
            let _ = writeln!(
                md,
                "| {} | {} | {:.3} → {:.3} ({:+.3}) |",
                a.kind,
                cells.join(" | "),
                a.tpr,
                b.tpr,
                b.tpr - a.tpr
            );
        }
        let _ = writeln!(md);
    }
}

/// Every classifier below the scikit-learn SVC line of its configuration.
fn losers(md: &mut String, groups: &[Group]) {
    let mut v = vec![];
    for g in groups {
        if let Some(sk) = g.sklearn_lines().first() {
            for c in &g.cells {
                if c.tpr < sk.tpr {
                    v.push(format!(
                        "{} on {}: {:.3} < {:.3} ({:+.3})",
                        c.kind,
                        g.spec,
                        c.tpr,
                        sk.tpr,
                        c.tpr - sk.tpr
                    ));
                }
            }
        }
    }
    if groups.iter().all(|g| g.sklearn_lines().is_empty()) {
        return;
    }
    let _ = writeln!(
        md,
        "## Below the scikit-learn SVC line\n\n{} of {} classifier × configuration cells lose to \
         the plain scikit-learn SVC of the same features and folds (reasons: \
         docs/results/classifiers-notes.md):\n",
        v.len(),
        groups.iter().map(|g| g.cells.len()).sum::<usize>()
    );
    for l in v {
        let _ = writeln!(md, "- {l}");
    }
    let _ = writeln!(md);
}

/// The confusion matrix of the best classifier × configuration.
fn best_confusion(md: &mut String, groups: &[Group], names: &[String]) {
    let Some((g, c)) = groups
        .iter()
        .flat_map(|g| g.cells.iter().map(move |c| (g, c)))
        .max_by(|x, y| x.1.tpr.total_cmp(&y.1.tpr))
    else {
        return;
    };
    let _ = writeln!(
        md,
        "## Best configuration: {} on {} (TPR {:.3})\n\nConfusion matrix (rows: true terrain, columns: predicted; counts of windows):\n",
        c.kind, g.spec, c.tpr
    );
    let Ok(cm) = ConfusionMatrix::new(&c.truth_pred.0, &c.truth_pred.1) else {
        return;
    };
    let _ = writeln!(md, "| true \\ predicted | {} | TPR |", names.join(" | "));
    let _ = writeln!(md, "|---|{}---|", "---|".repeat(names.len()));
    for (i, n) in names.iter().enumerate() {
        let counts: Vec<String> = (0..names.len())
            .map(|j| cm.get(i as u32, j as u32).to_string())
            .collect();
        let _ = writeln!(
            md,
            "| {n} | {} | {:.3} |",
            counts.join(" | "),
            c.per_class.get(i).copied().unwrap_or(f64::NAN)
        );
    }
    let _ = writeln!(md);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_protocol_puts_pieces_of_one_run_on_both_sides() {
        let data = terrain_eval::dataset::open(&[std::path::PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../data/borealtc-mini"
        ))])
        .unwrap();
        let config = "lb/az".parse::<ConfigSpec>().unwrap().config();
        let runs = prepare(&data, &config, 5, 0, Protocol::Runs).unwrap();
        let paper = prepare(&data, &config, 5, 0, Protocol::Paper).unwrap();
        let shares_a_run = |p: &Prepared| {
            p.folds.iter().any(|f| {
                f.test
                    .iter()
                    .any(|&i| f.train.iter().any(|&j| p.set.run[j] == p.set.run[i]))
            })
        };
        assert!(!shares_a_run(&runs), "leave-runs-out keeps runs apart");
        assert!(shares_a_run(&paper), "the paper's pieces leak across runs");
        for f in &paper.folds {
            // No training window overlaps a test window in time.
            for &i in &f.test {
                for &j in &f.train {
                    let same_run = paper.set.run[i] == paper.set.run[j];
                    let overlap = paper.set.start_ns[j] <= paper.set.end_ns[i]
                        && paper.set.start_ns[i] <= paper.set.end_ns[j];
                    assert!(!(same_run && overlap), "windows {i} and {j} overlap");
                }
            }
        }
    }
}
