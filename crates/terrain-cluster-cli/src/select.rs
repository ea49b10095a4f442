//! `terrain-cluster select`: unsupervised feature selection (dissertation
//! Ch. 8; ALGORITHMS.md §8) from the command line.
//!
//! ```text
//! terrain-cluster select --input FILES --method mi-backward --r 8 --target 6 --out features.toml
//! ```
//!
//! The candidate columns are a full feature stack (by default the 64 DAS bins
//! of `az`; `--channels az,gz` for a multi-channel stack). The chosen columns
//! are written as a feature file: the base configuration with `columns`, so
//! `terraind train|features --feature-config features.toml`, `terrain-lab
//! filter --feature-config …` and `terrain-cluster --feature-config …`
//! compute exactly those columns. The file's header comments name the bands in Hz.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use serde::Serialize;
use terrain_cluster::feature_selection::{
    Criterion, ForwardParams, ForwardSelection, MiBackward, MiBackwardParams, PosteriorKl,
    PosteriorKlParams, SelectedFeatures,
};
use terrain_dsp::{FeatureConfig, FeatureKind};

use terrain_cli::FeatureOpts;

use crate::input;
use crate::output::Outputs;

/// Arguments of `terrain-cluster select`.
#[derive(Debug, Args)]
pub struct SelectArgs {
    /// Inputs: MCAP logs, IMU CSV files or one BorealTC folder (labels unused).
    #[arg(long, short, required = true, num_args = 1..)]
    input: Vec<PathBuf>,
    /// IMU topic of MCAP inputs (default: the one with schema sensor_msgs/msg/Imu).
    #[arg(long)]
    topic: Option<String>,
    /// Selection: MI backward (the thesis's best), posterior-KL, or a forward
    /// wrapper.
    #[arg(long, value_enum, default_value_t = MethodArg::MiBackward)]
    method: MethodArg,
    /// Columns removed per MI-backward step (the thesis compares 1, 2, 4, 8, 56).
    #[arg(long, default_value_t = 8)]
    r: usize,
    /// Columns to keep.
    #[arg(long, default_value_t = 6)]
    target: usize,
    /// Clusters of the clustering pipeline that judges a subset.
    #[arg(long, default_value_t = 5)]
    k: usize,
    /// Seed of every randomised step.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    feature: FeatureOpts,
    /// The feature file to write (TOML).
    #[arg(long, short)]
    out: PathBuf,
    /// JSON report: the selection's steps and scores.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Replace existing --out and --report files (an output that is an input
    /// is refused always).
    #[arg(long)]
    force: bool,
}

/// The selection methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Method {
    MiBackward,
    PosteriorKl,
    Forward(Criterion),
}

/// `--method`: the selection method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// KSG mutual-information backward elimination (§8.3).
    MiBackward,
    /// Backward posterior-KL (§8.5).
    PosteriorKl,
    /// Forward wrapper, J_MI.
    JMi,
    /// Forward wrapper, J_SSE.
    JSse,
    /// Forward wrapper, J_LL.
    JLl,
    /// Forward wrapper, J_MRF.
    JMrf,
    /// Forward wrapper, J_cost.
    JCost,
    /// Forward wrapper, J_NIP (incoherent pairs).
    JNip,
}

impl MethodArg {
    /// The command-line name.
    fn name(self) -> &'static str {
        match self {
            MethodArg::MiBackward => "mi-backward",
            MethodArg::PosteriorKl => "posterior-kl",
            MethodArg::JMi => "j-mi",
            MethodArg::JSse => "j-sse",
            MethodArg::JLl => "j-ll",
            MethodArg::JMrf => "j-mrf",
            MethodArg::JCost => "j-cost",
            MethodArg::JNip => "j-nip",
        }
    }
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::MiBackward => Method::MiBackward,
            MethodArg::PosteriorKl => Method::PosteriorKl,
            MethodArg::JMi => Method::Forward(Criterion::MutualInformation),
            MethodArg::JSse => Method::Forward(Criterion::Sse),
            MethodArg::JLl => Method::Forward(Criterion::LogLikelihood),
            MethodArg::JMrf => Method::Forward(Criterion::Mrf),
            MethodArg::JCost => Method::Forward(Criterion::Cost),
            MethodArg::JNip => Method::Forward(Criterion::IncoherentPairs),
        }
    }
}

/// What the JSON report holds.
#[derive(Debug, Serialize)]
struct Report<'a> {
    method: &'a str,
    windows: usize,
    k: usize,
    seed: u64,
    selected: &'a SelectedFeatures,
    /// Per step: the columns still active (or the candidates) and their scores.
    steps: Vec<Step>,
}

#[derive(Debug, Serialize)]
struct Step {
    columns: Vec<usize>,
    scores: Vec<f64>,
    chosen: Vec<usize>,
}

/// Runs the selection and writes the feature file.
pub fn run(a: SelectArgs) -> Result<()> {
    let method = Method::from(a.method);
    let base = a.feature.config_or(FeatureKind::Das)?;
    if !base.compression.is_none() || !base.dc.is_keep() {
        // The selection ranks the raw spectrum's bins and writes indices
        // into the base stack; a compressed or DC-less base would shift them.
        bail!(
            "select picks bins of the raw spectrum: --compression {} and --dc {} are not taken \
             here (leave them out)",
            base.compression,
            base.dc
        );
    }
    if base.columns.is_some() {
        bail!(
            "--feature-config: the file already keeps columns {:?}; select picks from a full \
             stack (give its base: the same file without `columns`, or the flags)",
            base.columns.as_deref().unwrap_or_default()
        );
    }
    let d = base.dim();
    if a.target == 0 || a.target > d {
        bail!(
            "--target {}: must be between 1 and the {d} candidate columns",
            a.target
        );
    }
    let outputs = Outputs::new(a.force, &a.input, a.feature.feature_config.as_deref());
    outputs.check(&a.out)?;
    if let Some(report) = &a.report {
        if *report == a.out {
            bail!("--report {}: the same file as --out", report.display());
        }
        outputs.check(report)?;
    }
    let data = input::load(&a.input, a.topic.as_deref())?;
    let set = terrain_eval::dataset::extract_windows(&data, &base)?;
    let sequences: Vec<usize> = (0..set.run_ids.len() as u32)
        .map(|r| set.rows_of_run(r).len())
        .filter(|&n| n > 0)
        .collect();
    if set.len() < 2 * a.k {
        bail!(
            "{} windows are too few for the k = {} clusters that judge a subset",
            set.len(),
            a.k
        );
    }
    eprintln!(
        "terrain-cluster select: {} windows of {d} columns ({} {}) from {} recordings, {} to {}",
        set.len(),
        base.features,
        base.channel_list(),
        sequences.len(),
        a.method.name(),
        a.target
    );
    let (selected, steps) = match method {
        Method::MiBackward => {
            let mut p = MiBackwardParams {
                r: a.r,
                target: a.target,
                ..MiBackwardParams::new(a.k)
            };
            p.pipeline.seed = a.seed;
            let s = MiBackward::run(&set.features, d, &sequences, &p)?;
            let steps = s
                .steps
                .iter()
                .map(|st| Step {
                    columns: st.active.clone(),
                    scores: st.mi.clone(),
                    chosen: st.removed.clone(),
                })
                .collect();
            (s.to_features(base.clone())?, steps)
        }
        Method::PosteriorKl => {
            let mut p = PosteriorKlParams {
                target: a.target,
                ..PosteriorKlParams::new(a.k)
            };
            p.pipeline.seed = a.seed;
            let s = PosteriorKl::run(&set.features, d, &sequences, &p)?;
            let steps = s
                .steps
                .iter()
                .map(|st| Step {
                    columns: st.active.clone(),
                    scores: st.divergence.clone(),
                    chosen: st.removed.clone(),
                })
                .collect();
            (s.to_features(base.clone())?, steps)
        }
        Method::Forward(criterion) => {
            let mut p = ForwardParams {
                target: a.target,
                ..ForwardParams::new(a.k, criterion)
            };
            p.pipeline.seed = a.seed;
            let s = ForwardSelection::run(&set.features, d, &sequences, &p)?;
            let steps = s
                .steps
                .iter()
                .map(|st| Step {
                    columns: st.candidates.clone(),
                    scores: st.scores.clone(),
                    chosen: vec![st.added],
                })
                .collect();
            (s.to_features(base.clone())?, steps)
        }
    };
    let config = FeatureConfig {
        columns: Some(selected.columns.clone()),
        ..base
    };
    let header = header_text(&a, &selected, set.len());
    let text = config.to_toml_string(&header)?;
    outputs.write(&a.out, text.as_bytes())?;
    println!("{}", bands_text(&selected));
    eprintln!("terrain-cluster select: wrote {}", a.out.display());
    if let Some(path) = &a.report {
        let report = Report {
            method: a.method.name(),
            windows: set.len(),
            k: a.k,
            seed: a.seed,
            selected: &selected,
            steps,
        };
        outputs.write(path, serde_json::to_string_pretty(&report)?.as_bytes())?;
    }
    Ok(())
}

/// `az.das3  2.34 Hz` per selected column.
fn bands_text(s: &SelectedFeatures) -> String {
    let mut t = String::from("selected columns:");
    for (i, name) in s.names.iter().enumerate() {
        match s.bands_hz.get(i) {
            Some(hz) => {
                let _ = write!(t, "\n  {name:<12} {hz:7.2} Hz");
            }
            None => {
                let _ = write!(t, "\n  {name}");
            }
        }
    }
    t
}

fn header_text(a: &SelectArgs, s: &SelectedFeatures, windows: usize) -> String {
    let inputs: Vec<String> = a.input.iter().map(|p| p.display().to_string()).collect();
    let mut h = format!(
        "Feature file written by terrain-cluster select {}.\n\
         --method {} --r {} --target {} --k {} --seed {} on {windows} windows of\n  {}\n\
         Use with: terraind train --feature-config FILE, terrain-cluster --feature-config FILE.\n",
        env!("CARGO_PKG_VERSION"),
        a.method.name(),
        a.r,
        a.target,
        a.k,
        a.seed,
        inputs.join(" ")
    );
    h.push_str(&bands_text(s));
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_are_the_clap_spellings() {
        for m in MethodArg::value_variants() {
            let name = m.to_possible_value().map(|v| v.get_name().to_owned());
            assert_eq!(name.as_deref(), Some(m.name()));
        }
        assert_eq!(
            Method::from(MethodArg::JNip),
            Method::Forward(Criterion::IncoherentPairs)
        );
    }
}
