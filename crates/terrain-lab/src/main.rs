//! `terrain-lab`: the dissertation's experiments on BorealTC with runs held
//! out or on artificial paths, each written as a Markdown report (with SVG
//! plots beside it) that starts with the command that regenerates it.
//!
//! ```text
//! terrain-lab filter      --input DIR --classifier gmm,svm --report docs/results/filter.md
//! terrain-lab classifiers --input DIR --classifier all --sklearn --report docs/results/classifiers.md
//! terrain-lab clustering  --input DIR --report docs/results/clustering.md
//! terrain-lab ceiling     --input DIR --channels az --reruns 50 --patch-len 16
//! terrain-lab selection   --input DIR --reruns 12 --wrapper-reruns 3 --report docs/results/selection.md
//! terrain-lab k           --input DIR --report docs/results/k.md
//! ```
//!
//! Raw clap arguments → the experiment's `run`; only `main` turns errors into
//! an exit code (0 success, 1 failure, 2 usage error from clap).

mod ceiling;
mod classifiers;
mod clustering;
mod filter;
mod k;
mod plots;
mod report;
mod selection;
mod sklearn;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Reproduces the dissertation's tables on real data and writes them as
/// Markdown reports with SVG plots.
#[derive(Debug, Parser)]
#[command(name = "terrain-lab", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Filtered vs single-observation TPR per travel distance and scheme,
    /// runs held out (Tables 4.3, 4.4, 5.5).
    Filter(filter::FilterArgs),
    /// Every classifier × feature configurations (LB, DAS; log; DC bin; az,
    /// six channels), runs held out, beside a scikit-learn line (Tables
    /// 5.4–5.7).
    Classifiers(classifiers::ClassifiersArgs),
    /// GMM vs MRF and the initialisations on artificial paths (Tables
    /// 6.1–6.4, 7.1–7.2).
    Clustering(clustering::ClusteringArgs),
    /// The in-sample class-Gaussian ceiling of the clustering experiment
    /// (Markdown tables on stdout).
    Ceiling(ceiling::CeilingArgs),
    /// Feature selection to 6 features (Table 8.1).
    Selection(selection::SelectionArgs),
    /// Estimating the number of terrains (Tables 9.1–9.4).
    K(k::KArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Filter(a) => filter::run(&a),
        Command::Classifiers(a) => classifiers::run(&a),
        Command::Clustering(a) => clustering::run(&a),
        Command::Ceiling(a) => ceiling::run(&a),
        Command::Selection(a) => selection::run(&a),
        Command::K(a) => k::run(&a),
    };
    terrain_cli::exit_code("terrain-lab", result)
}
