//! `terrain-cluster`: temporally coherent clustering of logged drives
//! (dissertation chapters 6–9).
//!
//! ```text
//! terrain-cluster --input FILES --k 5|auto [--model mrf|gmm|kmeans]
//!     [--init pca-mrf|pca-gmm|pca-kmeans|pca|kmeans|random] [--neighbours auto|N]
//!     [--neighbour-bound dwell|none] [--vanish last-good|continue]
//!     [--features lb --channels az,...] [--seed N] --out clusters.csv|clusters.mcap
//!     [--report report.json]
//! terrain-cluster select --input FILES --method mi-backward --r 8 --target 6 --out features.toml
//! ```
//!
//! Raw clap arguments → validated job → `run(job)`; only `main` turns errors
//! into an exit code.

mod cluster;
mod input;
mod output;
mod select;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use terrain_cli::FeatureOpts;
use terrain_cli::choices::{InitArg, KMethodArg};

/// Temporally coherent clustering of logged drives: windows of the same
/// terrain land in the same cluster.
#[derive(Debug, Parser)]
#[command(
    name = "terrain-cluster",
    version,
    about,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    cluster: ClusterArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Unsupervised feature selection (chapter 8): writes a feature file
    /// that `terraind` and `terrain-cluster` take with `--feature-config`.
    Select(select::SelectArgs),
}

#[derive(Debug, Args)]
struct ClusterArgs {
    /// Inputs: MCAP logs (ours or rosbag2 with sensor_msgs/msg/Imu), IMU CSV
    /// files, or one BorealTC folder. Each file is its own time sequence.
    #[arg(long, short, num_args = 1..)]
    input: Vec<PathBuf>,
    /// Number of clusters, or `auto` to estimate it (see --k-method).
    #[arg(long, default_value = "5")]
    k: String,
    /// How to estimate k with `--k auto` (the consensus methods cluster eight
    /// representations of the first --channels channel's DAS at every k,
    /// k from 2; --k-max at least 2).
    #[arg(long, value_enum, default_value = "bic")]
    k_method: KMethodArg,
    /// Largest k considered by `--k auto`.
    #[arg(long, default_value_t = 10)]
    k_max: usize,
    /// Model.
    #[arg(long, value_enum, default_value_t = cluster::Model::Mrf)]
    model: cluster::Model,
    /// Initialisation of GMM/MRF.
    #[arg(long, value_enum, default_value_t = InitArg::PcaMrf)]
    init: InitArg,
    /// Neighbour-set size of MRF-EM: `auto` (estimated S̄) or an even number.
    #[arg(long, default_value = "auto")]
    neighbours: String,
    /// Cap on the estimated S̄: `dwell` (by the labels' dwell statistic and
    /// the longest recording) or `none` (the dissertation's estimate).
    #[arg(long, value_enum, default_value = "dwell")]
    neighbour_bound: cluster::BoundArg,
    /// MRF-EM when a cluster vanishes: `last-good` (stop at the last iterate
    /// without one) or `continue`. Either way, an MRF result with fewer
    /// clusters than its GMM start is replaced by the GMM result, and the
    /// summary and the report say so.
    #[arg(long, value_enum, default_value = "last-good")]
    vanish: cluster::VanishArg,
    /// IMU topic of MCAP inputs (default: the one with schema sensor_msgs/msg/Imu).
    #[arg(long)]
    topic: Option<String>,
    #[command(flatten)]
    feature: FeatureOpts,
    /// Seed of every randomised step.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output: a CSV file (`-` for stdout) or an MCAP file (`/terrain/cluster`;
    /// with several recordings, one `NAME_<run>.mcap` per recording, since
    /// each recording has its own time base).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// JSON report: model, objective per iteration, S̄, cluster sizes and means,
    /// and TPR/ARI/AMI when the inputs carry labels.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Replace existing --out and --report files (an output that is an input
    /// is refused always).
    #[arg(long)]
    force: bool,
}

fn run_cluster(a: ClusterArgs) -> Result<()> {
    if a.input.is_empty() {
        bail!("--input is required (MCAP, CSV files or a BorealTC folder)");
    }
    let Some(out) = a.out.clone() else {
        bail!("--out is required (clusters.csv, clusters.mcap or -)");
    };
    let config = a.feature.config()?;
    let outputs = output::Outputs::new(a.force, &a.input, a.feature.feature_config.as_deref());
    outputs.check(&out)?;
    if let Some(report) = &a.report {
        if *report == out {
            bail!("--report {}: the same file as --out", report.display());
        }
        outputs.check(report)?;
    }
    let (model, init) = (a.model, a.init);
    let neighbours = match a.neighbours.as_str() {
        "auto" => cluster::Neighbours::Auto,
        n => {
            let s: usize = n
                .parse()
                .with_context(|| format!("--neighbours {n}: expected auto or an even number"))?;
            if !s.is_multiple_of(2) {
                bail!("--neighbours {s}: the neighbour set is symmetric, so S must be even");
            }
            cluster::Neighbours::Fixed(s)
        }
    };
    // Everything that can be checked without the data is checked before reading it.
    let k_fixed: Option<usize> = if a.k == "auto" {
        None
    } else {
        let k: usize =
            a.k.parse()
                .with_context(|| format!("--k {}: expected a number or auto", a.k))?;
        if k == 0 {
            bail!("--k 0: at least one cluster is needed");
        }
        Some(k)
    };
    let progress = terrain_cli::Progress::stderr();
    let data = input::load_with_progress(&a.input, a.topic.as_deref(), &progress)?;
    progress.phase("features");
    let set = terrain_eval::dataset::extract_windows(&data, &config)?;
    progress.done(&format!("{} windows × {}", set.len(), set.dim()));
    let mut checked = input::check_windows(&set, &data, k_fixed.unwrap_or(1))?;
    let k_auto = if k_fixed.is_none() {
        progress.phase(&format!("k estimation ({})", a.k_method.0.name()));
        let e = output::estimate_k(
            &data,
            &set,
            &checked.sequences,
            a.k_method.into(),
            a.k_max,
            a.seed,
        )?;
        progress.done(&format!("k = {}", e.k));
        checked = input::check_windows(&set, &data, e.k)?;
        Some(e)
    } else {
        None
    };
    let k = k_auto.as_ref().map_or(k_fixed.unwrap_or(1), |e| e.k);
    for w in &checked.warnings {
        progress.note(&format!("terrain-cluster: warning: {w}"));
    }
    progress.note(&format!(
        "terrain-cluster: {} windows of {} features from {} recordings, k = {k}, model {}",
        set.len(),
        set.dim(),
        checked.sequences.len(),
        model.name()
    ));
    let c = cluster::cluster(
        &set.features,
        set.dim(),
        &checked.sequences,
        cluster::Spec {
            k,
            model,
            init,
            neighbours,
            seed: a.seed,
            bound: a.neighbour_bound,
            vanish: a.vanish,
        },
        &progress,
    )?;
    let written = output::write_clusters(&set, &c, &out, &outputs)?;
    let summary = output::summary(&set, &c, k_auto.as_ref())?;
    if let Some(report) = &a.report {
        outputs.write(report, serde_json::to_string_pretty(&summary)?.as_bytes())?;
    }
    progress.finish();
    for f in &written {
        eprintln!("terrain-cluster: wrote {}", f.display());
    }
    // With the CSV on stdout the summary goes to stderr, so stdout stays one table.
    if out.as_os_str() == "-" {
        eprintln!("{}", output::summary_text(&summary));
    } else {
        println!("{}", output::summary_text(&summary));
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Select(a)) => select::run(a),
        None => run_cluster(cli.cluster),
    };
    terrain_cli::exit_code("terrain-cluster", result)
}
