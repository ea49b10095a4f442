//! Command-line arguments (clap). Only syntax lives here; meaning and validation
//! are in each command's job type.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// Tells a ground vehicle which terrain it drives on from the vibration its IMU
/// feels.
#[derive(Debug, Parser)]
#[command(name = "terraind", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Compute the window features the engine computes, one CSV row per window.
    Features(FeaturesArgs),
    /// Train a terrain model from labelled data (grouped CV grid search, filter
    /// selection, final fit) and write the model file.
    Train(TrainArgs),
    /// Reproduce the dissertation's experiments on real data, held out by runs,
    /// and write a Markdown report with SVG plots.
    Eval(EvalArgs),
}

/// Arguments of `terraind eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A BorealTC folder (the full set for reports: ../shared/data/borealtc).
    #[arg(long, short, required = true)]
    pub input: PathBuf,
    /// Experiment: `filter` (Tables 4.3, 4.4, 5.5: filtered vs single-observation
    /// TPR per travel distance and scheme) or `classifiers` (Tables 5.4–5.7:
    /// every classifier × {DAS, LB} × {az, six channels}).
    #[arg(long, default_value = "filter")]
    pub experiment: String,
    /// Classifiers, comma-separated (filter experiment); `all` for every kind.
    #[arg(long, default_value = "svm")]
    pub classifier: String,
    /// Paths of the filter experiment: artificial, var or natural.
    #[arg(long, default_value = "artificial")]
    pub paths: String,
    /// Random reruns per path setting.
    #[arg(long, default_value_t = 50)]
    pub reruns: usize,
    /// Folds of the leave-runs-out evaluation.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Feature options (filter experiment).
    #[command(flatten)]
    pub feature: FeatureOpts,
    /// The Markdown report to write (SVG plots go beside it).
    #[arg(long)]
    pub report: PathBuf,
}

/// The feature options shared by every command that computes features.
#[derive(Debug, Clone, Args)]
pub struct FeatureOpts {
    /// Channels, comma-separated: ax, ay, az, gx, gy, gz, amag, or `all` (six axes).
    #[arg(long, default_value = "az")]
    pub channels: String,
    /// Descriptor per channel: das (64-bin amplitude spectrum), lb (6-bin log
    /// binning), ld (low-dimensional descriptor) or le:M (first M DAS bins).
    #[arg(long, default_value = "lb")]
    pub features: String,
    /// Samples per window.
    #[arg(long, default_value_t = 128)]
    pub window: usize,
    /// Samples between window starts.
    #[arg(long, default_value_t = 100)]
    pub hop: usize,
    /// Nominal IMU sample rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub sample_rate: f64,
}

/// Arguments of `terraind features`.
#[derive(Debug, Args)]
pub struct FeaturesArgs {
    /// Input: an IMU CSV file (or several), or a BorealTC folder (with runs.csv).
    #[arg(long, short, required = true, num_args = 1..)]
    pub input: Vec<PathBuf>,
    /// Feature options.
    #[command(flatten)]
    pub feature: FeatureOpts,
    /// Output CSV file, or `-` for standard output.
    #[arg(long, short)]
    pub out: PathBuf,
}

/// Arguments of `terraind train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Labelled input: a BorealTC folder, or CSV files with a `terrain`/`label` column.
    #[arg(long, short, required = true, num_args = 1..)]
    pub input: Vec<PathBuf>,
    /// Classifier: svm, mlp, knn, pnn, gmm, forest or ferns.
    #[arg(long, default_value = "svm")]
    pub classifier: String,
    /// Hyper-parameter grid: default (coarse, documented) or full (§5.4.1).
    #[arg(long, default_value = "default")]
    pub grid: String,
    /// Grouped cross-validation folds.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Seed of folds, fits and filter selection.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Skip the filter selection and use the static scheme.
    #[arg(long)]
    pub no_filter_selection: bool,
    /// Feature options.
    #[command(flatten)]
    pub feature: FeatureOpts,
    /// Output model file (JSON).
    #[arg(long, short)]
    pub out: PathBuf,
}
