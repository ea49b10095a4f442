//! `terraind train`: grouped CV grid search, filter selection and the final
//! fit, written as a model file; prints the cross-validated TPR per class and
//! the chosen hyper-parameters.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};
use terrain_cli::FeatureDefaults;
use terrain_dsp::{Channel, Compression, DcBin, FeatureConfig, FeatureKind};
use terrain_eval::dataset::{
    Dataset, FaultyRows, extract_windows, open_with, read_run_index, wheel_sibling,
};
use terrain_eval::output_file::{OutputFile, Overwrite, check_output};
use terrain_filter::model::{
    ClassifierKind, CvSummary, InputFile, MODEL_FORMAT, MODEL_VERSION, Model, Provenance,
};
use terrain_filter::training::{TrainOptions, TrainOutcome, train};

use super::features::{checks_note, input_paths};
use crate::cli::TrainArgs;
use terrain_cli::Progress;

/// The features `train` computes when no feature flag says otherwise: the
/// DAS of the six axes, log-compressed (ln(v + 0.001)), DC bin kept. Chosen
/// by held-out-run evaluation (docs/results/classifiers.md: leave-runs-out
/// average per-class TPR on BorealTC, 5 folds of whole runs): log DAS of six
/// axes is the best configuration for the SVM (0.803; raw LB six 0.765, log
/// LB six 0.789), the MLP and the scikit-learn SVC line, and dropping the DC
/// bin lowers every classifier. The other commands keep the raw `az` LB of
/// [`FeatureDefaults::raw`].
pub fn train_feature_defaults() -> FeatureDefaults {
    FeatureDefaults {
        channels: Channel::SIX_AXES.to_vec(),
        features: FeatureKind::Das,
        compression: Compression::LOG,
        dc: DcBin::Keep,
    }
}

/// A validated `train` invocation.
#[derive(Debug, Clone)]
pub struct TrainJob {
    /// Labelled inputs.
    pub inputs: Vec<PathBuf>,
    /// Feature configuration.
    pub config: FeatureConfig,
    /// Training options.
    pub options: TrainOptions,
    /// Output model file.
    pub out: PathBuf,
    /// The `--feature-config` file, if any (an input too).
    pub config_file: Option<PathBuf>,
    /// Whether an existing output is replaced (`--force`).
    pub overwrite: Overwrite,
    /// Run ids left out of training (`--exclude-runs`).
    pub exclude_runs: Vec<String>,
}

impl TrainJob {
    /// Validates the arguments.
    pub fn from_args(a: TrainArgs) -> Result<Self> {
        let kind: ClassifierKind = a.classifier.into();
        let mut options = TrainOptions::new(kind);
        options.grid = a.grid.into();
        options.folds = a.folds;
        options.seed = a.seed;
        options.select_filter = !a.no_filter_selection;
        options.calibrate = !a.no_calibration;
        options.filter_protocol = a.filter_selection.into();
        options.natural_reruns = a.selection_reruns;
        options.coherence_weights.segment_weight = a.segment_weight;
        options.blind_rule = a.single_recording_rule.into();
        if a.folds < 2 {
            bail!("--folds {}: at least 2 folds", a.folds);
        }
        if a.selection_reruns == 0 {
            bail!("--selection-reruns 0: at least one natural path");
        }
        if !(a.segment_weight.is_finite() && a.segment_weight >= 0.0) {
            bail!(
                "--segment-weight {}: must be finite and at least 0",
                a.segment_weight
            );
        }
        Ok(TrainJob {
            inputs: a.input,
            config: a.feature.config_with(&train_feature_defaults())?,
            options,
            out: a.out,
            config_file: a.feature.feature_config,
            overwrite: Overwrite::from_force(a.force),
            exclude_runs: a.exclude_runs,
        })
    }
}

/// Input files with their hashes: a BorealTC folder's index and every run
/// file, and for a model with wheel features the wheel files it read
/// (`pro_file` of each run, `X.wheel.csv` beside a CSV input).
fn input_files(inputs: &[PathBuf], data: &Dataset, wheel: bool) -> Result<Vec<InputFile>> {
    let mut files: Vec<PathBuf> = vec![];
    for p in inputs {
        if p.is_dir() {
            files.push(p.join("runs.csv"));
        }
    }
    files.extend(data.recordings.iter().map(|r| r.path.clone()));
    if wheel {
        for p in inputs {
            if p.is_dir() {
                for run in read_run_index(p)? {
                    let pro = run.pro_file.map(|f| p.join(f));
                    files.extend(pro.filter(|f| f.is_file()));
                }
            } else {
                let sibling = wheel_sibling(p);
                if sibling.is_file() {
                    files.push(sibling);
                }
            }
        }
    }
    files
        .iter()
        .map(|p| InputFile::hash(p).map_err(Into::into))
        .collect()
}

/// Drops the recordings of the `--exclude-runs` ids; an id that names no run
/// is an error (a typo would otherwise train on the run it meant to hold out).
fn exclude_runs(data: &mut Dataset, ids: &[String]) -> Result<()> {
    for id in ids {
        if !data.recordings.iter().any(|r| &r.run_id == id) {
            let mut known: Vec<&str> = data.recordings.iter().map(|r| r.run_id.as_str()).collect();
            known.truncate(8);
            bail!(
                "--exclude-runs {id}: no run of the input has this id (runs: {}{})",
                known.join(", "),
                if data.recordings.len() > known.len() {
                    ", …"
                } else {
                    ""
                }
            );
        }
    }
    data.recordings.retain(|r| !ids.contains(&r.run_id));
    if data.recordings.is_empty() {
        bail!("--exclude-runs leaves no run to train on");
    }
    if !ids.is_empty() {
        eprintln!(
            "terraind train: left out {} runs: {}",
            ids.len(),
            ids.join(", ")
        );
    }
    Ok(())
}

/// Trains and writes the model; returns it with the training outcome.
pub fn run(job: &TrainJob) -> Result<(Model, TrainOutcome)> {
    // Refused before the training, which takes minutes, rather than after.
    let mut inputs = input_paths(&job.inputs, job.config_file.as_deref());
    check_output(&job.out, job.overwrite, &inputs)?;
    let mut data = open_with(&job.inputs, FaultyRows::Keep)?;
    exclude_runs(&mut data, &job.exclude_runs)?;
    inputs.extend(data.recordings.iter().map(|r| r.path.clone()));
    let set = extract_windows(&data, &job.config)?;
    let labelled = set.label.iter().filter(|l| l.is_some()).count();
    eprintln!(
        "terraind train: {} windows ({labelled} labelled) from {} recordings, {} classes, {} features, classifier {}",
        set.len(),
        set.run_ids.len(),
        set.class_names.len(),
        set.dim(),
        job.options.kind
    );
    if let Some(note) = checks_note(&set) {
        eprintln!("terraind train: {note}");
    }
    let points = job.options.kind.grid(job.options.grid).len();
    let bar = Progress::bar((points * job.options.folds) as u64, "grid search");
    let outcome = train(&set, &job.options, &|done, _| bar.set(done as u64))?;
    bar.finish();
    // On stderr as it happens, so that a pipe or a log keeps it; the summary
    // repeats it on stdout.
    if let Some(w) = &outcome.drive_shift {
        eprintln!("terraind train: warning: {}", w.message());
    }
    for e in &outcome.grid_edges {
        eprintln!(
            "terraind train: note: the grid's choice is on its edge: {e} (the best value may lie outside the grid)"
        );
    }

    let provenance = Provenance {
        tool: format!("terraind {}", env!("CARGO_PKG_VERSION")),
        created_unix_s: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        command: std::env::args().collect::<Vec<_>>().join(" "),
        inputs: input_files(&job.inputs, &data, job.config.needs_wheel())?,
        windows: outcome.rows.len(),
        cv: Some(CvSummary {
            folds: job.options.folds,
            groups: outcome.groups.clone(),
            grid: format!("{:?}", job.options.grid).to_lowercase(),
            points,
            tpr: outcome.cv_tpr,
            per_class_tpr: outcome.cv_per_class.clone(),
            seed: job.options.seed,
            drive_shift: outcome.drive_shift.clone(),
            grid_edges: outcome.grid_edges.clone(),
        }),
        filter_selection: outcome.filter_choice.clone(),
        calibration: outcome.calibration_summary,
    };
    let model = Model {
        format: MODEL_FORMAT.into(),
        version: MODEL_VERSION,
        class_names: set.class_names.clone(),
        features: job.config.clone(),
        normaliser: outcome.normaliser.clone(),
        hyper_parameters: outcome.params.clone(),
        classifier: outcome.classifier.clone(),
        filter: outcome.filter,
        calibration: outcome.calibration,
        provenance,
    };
    let saving = || format!("saving {}", job.out.display());
    model.validate(&job.out).with_context(saving)?;
    let mut file = OutputFile::create(&job.out, job.overwrite, &inputs)?;
    file.write_all(model.to_json().with_context(saving)?.as_bytes())
        .with_context(saving)?;
    file.commit()?;
    Ok((model, outcome))
}

/// Prints the summary a user reads after training.
pub fn print_summary(model: &Model, outcome: &TrainOutcome, out: &Path) {
    println!(
        "cross-validated ({}, grouped by {}) average per-class TPR: {:.4}",
        model.provenance.cv.as_ref().map_or(0, |c| c.folds),
        outcome.groups,
        outcome.cv_tpr
    );
    for (name, tpr) in model.class_names.iter().zip(&outcome.cv_per_class) {
        println!("  {name:<12} {tpr:.4}");
    }
    if let Some(w) = &outcome.drive_shift {
        println!("warning: {}", w.message());
    }
    println!(
        "chosen: {} {}",
        outcome.params.kind(),
        outcome.params.summary()
    );
    if outcome.grid_best.0 != outcome.params {
        println!(
            "  (the grid's best was {} with CV {:.4}; not used, see the warning)",
            outcome.grid_best.0.summary(),
            outcome.grid_best.1
        );
    }
    for e in &outcome.grid_edges {
        println!("  grid edge: {e}; the best value may lie outside the grid");
    }
    match &outcome.calibration_summary {
        Some(c) => println!(
            "calibration: temperature {:.3}, floor {:.0e}, on {} out-of-fold windows (NLL {:.4} -> {:.4}; ECE, {} bins, {:.4} -> {:.4}){}",
            c.fit.scaling.temperature,
            c.fit.scaling.floor,
            c.fit.windows,
            c.fit.nll_before,
            c.fit.nll_after,
            c.ece_bins,
            c.ece_before,
            c.ece_after,
            if c.fit.at_bound {
                " (at the end of the search bracket)"
            } else {
                ""
            }
        ),
        None => println!("calibration: none (identity)"),
    }
    match &outcome.filter_choice {
        Some(c) => match &c.coherence {
            Some(h)
                if c.paths.as_ref().is_some_and(|p| {
                    matches!(
                        p,
                        terrain_filter::bayes_filter::EstimationPaths::Natural { .. }
                    )
                }) =>
            {
                let delay =
                    |d: Option<usize>| d.map_or("censored".to_string(), |d| format!("{d} windows"));
                println!(
                    "filter: {:?}, MSPRT threshold {:.2}, chosen on {} natural paths of the calibrated out-of-fold posteriors ({:?})",
                    c.scheme, c.threshold, c.n_paths, h.verdict
                );
                println!(
                    "  estimated gain over the single observation: criterion {:+.4} ({:.4} vs {:.4}); TPR {:.4} vs {:.4} ({:+.4}); segments {:.2}x vs {:.2}x the true ones; median delay {} vs {}",
                    c.score - c.single_observation_score,
                    c.score,
                    c.single_observation_score,
                    h.tpr,
                    h.single_tpr,
                    h.tpr - h.single_tpr,
                    h.segments_per_true,
                    h.single_segments_per_true,
                    delay(h.median_delay_windows),
                    delay(h.single_median_delay_windows),
                );
                if !h.eligible {
                    println!(
                        "  note: no candidate reached the single observation's TPR on these paths"
                    );
                }
            }
            _ => println!(
                "filter: {:?}, MSPRT threshold {:.2} (filtered TPR {:.4} vs single-observation {:.4} on the estimation paths)",
                c.scheme, c.threshold, c.score, c.single_observation_score
            ),
        },
        None => println!(
            "filter: {:?}, threshold {:.2}",
            model.filter.scheme, model.filter.threshold
        ),
    }
    println!(
        "time: grid search {:.1} s, calibration and filter selection {:.1} s, final fit {:.1} s",
        outcome.seconds[0], outcome.seconds[1], outcome.seconds[2]
    );
    println!("model {:016x} written to {}", model.id(), out.display());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use clap::Parser;

    fn job(extra: &[&str]) -> TrainJob {
        let args = ["terraind", "train", "--input", "d", "--out", "m.json"];
        let cli = Cli::try_parse_from(args.iter().chain(extra)).unwrap();
        match cli.command {
            Some(Command::Train(a)) => TrainJob::from_args(a).unwrap(),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_default_features_are_log_das_of_six_axes_and_flags_override_them() {
        let c = job(&[]).config;
        assert_eq!(c.channels, Channel::SIX_AXES);
        assert_eq!(
            (c.features, c.compression, c.dc),
            (FeatureKind::Das, Compression::LOG, DcBin::Keep)
        );
        assert_eq!(c.column_names()[0], "ax.logdas0");
        let c = job(&[
            "--channels",
            "az",
            "--features",
            "lb",
            "--compression",
            "none",
        ])
        .config;
        assert_eq!(c, FeatureConfig::default());
        assert_eq!(job(&["--dc", "drop"]).config.dc, DcBin::Drop);
    }
}
