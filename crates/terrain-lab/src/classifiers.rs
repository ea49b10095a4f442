//! `terrain-lab classifiers`: every classifier × {DAS, LB} ×
//! {az alone, six channels}, leave-runs-out (grouped k-fold by run)
//! single-observation average per-class TPR, with training time, posterior
//! time per window and model size (the dissertation's Tables 5.4–5.7), and the
//! confusion matrix of the best configuration.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use terrain_cli::Progress;
use terrain_cli::choices::{ClassifierItem, classifiers_of};
use terrain_dsp::{Channel, FeatureConfig, FeatureKind};
use terrain_eval::dataset::{Dataset, WindowSet, extract_windows, open};
use terrain_eval::metrics::{ConfusionMatrix, average_tpr, per_class_tpr};
use terrain_filter::PosteriorClassifier;
use terrain_filter::model::{ClassifierKind, ClassifierParams};
use terrain_filter::model_selection::grouped_k_fold;
use terrain_filter::training::LabelledRows;

use crate::report::{check_report, report_head, write_report};

/// Arguments of `terrain-lab classifiers`.
#[derive(Debug, Args)]
pub struct ClassifiersArgs {
    /// A BorealTC folder (the full set for reports: ../shared/data/borealtc).
    #[arg(long, short)]
    pub input: PathBuf,
    /// Classifiers, comma-separated, or `all` for every kind.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "svm")]
    pub classifier: Vec<ClassifierItem>,
    /// Folds of the leave-runs-out evaluation.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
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

/// The four feature configurations of the tables.
pub fn configs() -> Vec<(String, FeatureConfig)> {
    let mut v = vec![];
    for (fname, kind) in [("DAS", FeatureKind::Das), ("LB", FeatureKind::Lb)] {
        for (cname, channels) in [
            ("az", vec![Channel::Az]),
            ("six", Channel::SIX_AXES.to_vec()),
        ] {
            v.push((
                format!("{fname} {cname}"),
                FeatureConfig {
                    channels,
                    features: kind,
                    ..FeatureConfig::default()
                },
            ));
        }
    }
    v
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

/// Leave-runs-out evaluation of one classifier on one window set.
pub fn evaluate(
    data: &Dataset,
    config: &FeatureConfig,
    kind: ClassifierKind,
    folds: usize,
    seed: u64,
) -> Result<Cell> {
    let set = extract_windows(data, config)?;
    let labels = set.labels()?;
    let k = set.class_names.len();
    let folds = grouped_k_fold(&set.run, &labels, &set.run, folds, seed)?;
    let rows = labelled_rows(&set, &labels);
    let params = kind.default_params();
    let mut pred = vec![0u32; labels.len()];
    let (mut fit_s, mut predict_s, mut predicted, mut model_bytes) = (0.0, 0.0, 0usize, 0);
    for f in &folds {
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
    let tpr = average_tpr(&labels, &pred)?;
    let mut per_class = vec![f64::NAN; k];
    for r in per_class_tpr(&labels, &pred)? {
        per_class[r.class as usize] = r.recall;
    }
    Ok(Cell {
        kind,
        params,
        tpr,
        per_class,
        fit_s: fit_s / folds.len() as f64,
        predict_us: predict_s / predicted.max(1) as f64 * 1e6,
        model_bytes,
        truth_pred: (labels, pred),
    })
}

/// Runs the experiment and writes the report.
pub fn run(a: &ClassifiersArgs) -> Result<()> {
    check_report(&a.report, a.force, &a.input)?;
    let kinds = classifiers_of(&a.classifier)?;
    let data = open(std::slice::from_ref(&a.input))?;
    let md = experiment(&data, &kinds, a.folds, a.seed)?;
    write_report(&a.report, &md, a.force, &a.input)
}

/// Evaluates every kind on every configuration and returns the report.
fn experiment(data: &Dataset, kinds: &[ClassifierKind], folds: usize, seed: u64) -> Result<String> {
    let configs = configs();
    let bar = Progress::bar((configs.len() * kinds.len()) as u64, "classifiers");
    let mut cells: Vec<Vec<Cell>> = vec![];
    for kind in kinds {
        let mut row = vec![];
        for (name, config) in &configs {
            row.push(
                evaluate(data, config, *kind, folds, seed)
                    .with_context(|| format!("{kind} on {name}"))?,
            );
            bar.set((cells.len() * configs.len() + row.len()) as u64);
        }
        cells.push(row);
    }
    bar.finish();

    let mut md = report_head("Classifiers on BorealTC, runs held out");
    let header: Vec<&str> = configs.iter().map(|c| c.0.as_str()).collect();
    let _ = writeln!(
        md,
        "Leave-runs-out: {folds}-fold grouped cross-validation with whole runs as groups \
         (seed {seed}); the z-score normaliser is fitted on each fold's training runs. \
         Single-observation average per-class TPR (eq. 2.1) of the pooled out-of-fold \
         predictions over {} windows of {} runs. Every classifier runs with its documented \
         default hyper-parameters (listed at the end; `terraind train` searches a grid). \
         Posterior time is one window at a time through the same call the engine makes, \
         on this 2-core machine; training time is the mean per fold.\n",
        data.recordings
            .iter()
            .map(|r| (r.samples.len().saturating_sub(128)) / 100 + 1)
            .sum::<usize>(),
        data.recordings.len()
    );
    let table = |md: &mut String, title: &str, f: &dyn Fn(&Cell) -> String| {
        let _ = writeln!(md, "## {title}\n\n| classifier | {} |", header.join(" | "));
        let _ = writeln!(md, "|---|{}", "---|".repeat(header.len()));
        for row in &cells {
            let vals: Vec<String> = row.iter().map(f).collect();
            let _ = writeln!(md, "| {} | {} |", row[0].kind, vals.join(" | "));
        }
        let _ = writeln!(md);
    };
    table(&mut md, "Average per-class TPR", &|c| {
        format!("{:.3}", c.tpr)
    });
    table(&mut md, "Training time per fold (s)", &|c| {
        format!("{:.2}", c.fit_s)
    });
    table(&mut md, "Posterior time per window (µs)", &|c| {
        format!("{:.1}", c.predict_us)
    });
    table(&mut md, "Model size (KiB of JSON)", &|c| {
        format!("{:.0}", c.model_bytes as f64 / 1024.0)
    });

    let (bi, bj) = (0..cells.len())
        .flat_map(|i| (0..configs.len()).map(move |j| (i, j)))
        .fold((0, 0), |b, (i, j)| {
            if cells[i][j].tpr > cells[b.0][b.1].tpr {
                (i, j)
            } else {
                b
            }
        });
    let best = &cells[bi][bj];
    let names = &data.class_names;
    let _ = writeln!(
        md,
        "## Best configuration: {} on {} (TPR {:.3})\n\nConfusion matrix (rows: true terrain, columns: predicted; counts of windows):\n",
        best.kind, configs[bj].0, best.tpr
    );
    let cm = ConfusionMatrix::new(&best.truth_pred.0, &best.truth_pred.1)?;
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
            best.per_class[i]
        );
    }
    let _ = writeln!(md, "\n## Hyper-parameters\n");
    for row in &cells {
        let _ = writeln!(md, "- {}: {}", row[0].kind, row[0].params.summary());
    }
    Ok(md)
}
