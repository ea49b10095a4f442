//! `terraind features`: the engine's window features as CSV (DESIGN.md "CSV
//! output").
//!
//! Columns: `window_start_ns,window_end_ns`, then `run_id` when the input holds
//! more than one recording (a BorealTC folder or several files: each run has its
//! own clock, so times alone would be ambiguous), then `label` when the input
//! carries terrain labels (the window's majority label, empty if unlabelled),
//! then the named feature columns (`az.lb0 … az.lb5, ax.lb0 …`). Floats are
//! written in the shortest form that reads back to the same f64 (exponent
//! notation for very small or large values).
//!
//! The windows are the engine's: the samples pass the same sample checks as
//! in the daemon and `--replay` (a duplicate time, time going backwards, a NaN
//! is rejected and counted, see [`checks_note`]), so the rows are exactly the
//! windows `terraind --replay FILE --out x.csv` estimates.

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use terrain_dsp::FeatureConfig;
use terrain_eval::dataset::{FaultyRows, WindowSet, extract_windows, open_with};
use terrain_eval::output_file::{OutputFile, Overwrite, check_output};

use crate::cli::FeaturesArgs;

/// A validated `features` invocation.
#[derive(Debug, Clone)]
pub struct FeaturesJob {
    /// Input files or folder.
    pub inputs: Vec<PathBuf>,
    /// Feature configuration.
    pub config: FeatureConfig,
    /// Output path; `None` is standard output.
    pub out: Option<PathBuf>,
    /// The `--feature-config` file, if any (an input too).
    pub config_file: Option<PathBuf>,
    /// Whether an existing output is replaced (`--force`).
    pub overwrite: Overwrite,
}

impl FeaturesJob {
    /// Validates the arguments.
    pub fn from_args(a: FeaturesArgs) -> Result<Self> {
        let config = a.feature.config()?;
        let config_file = a.feature.feature_config.clone();
        let out = (a.out.as_os_str() != "-").then_some(a.out);
        Ok(FeaturesJob {
            inputs: a.input,
            config,
            out,
            config_file,
            overwrite: Overwrite::from_force(a.force),
        })
    }
}

/// What the sample checks rejected over all recordings, if anything (for
/// standard error; `--replay` reports the same counts).
pub fn checks_note(set: &WindowSet) -> Option<String> {
    let total: terrain_dsp::SampleCounters = set.checks.iter().sum();
    (total.rejected() > 0 || total.gap > 0).then(|| {
        format!(
            "sample checks: {} of {} samples rejected ({} non-finite, {} duplicate, {} time backwards, {} invalid flags), {} gaps",
            total.rejected(),
            total.samples_in,
            total.non_finite,
            total.duplicate,
            total.time_backwards,
            total.invalid_flags,
            total.gap
        )
    })
}

/// Reads the input, computes the features and writes the CSV.
pub fn run(job: &FeaturesJob) -> Result<()> {
    // A refused output costs nothing: checked before the input is read.
    let inputs = input_paths(&job.inputs, job.config_file.as_deref());
    if let Some(path) = &job.out {
        check_output(path, job.overwrite, &inputs)?;
    }
    let data = open_with(&job.inputs, FaultyRows::Keep)?;
    let set = extract_windows(&data, &job.config)?;
    if let Some(note) = checks_note(&set) {
        eprintln!("terraind features: {note}");
    }
    match &job.out {
        None => {
            let stdout = io::stdout();
            write_csv(&set, &mut BufWriter::new(stdout.lock()))
                .context("writing to standard output")
        }
        Some(path) => {
            let mut inputs = inputs;
            inputs.extend(data.recordings.iter().map(|r| r.path.clone()));
            let mut file = OutputFile::create(path, job.overwrite, &inputs)?;
            write_csv(&set, &mut file).with_context(|| format!("writing {}", path.display()))?;
            Ok(file.commit()?)
        }
    }
}

/// The files and folders a command reads: `inputs` and the feature
/// configuration file, if any (an output must be none of them).
pub fn input_paths(inputs: &[PathBuf], config_file: Option<&Path>) -> Vec<PathBuf> {
    let mut all = inputs.to_vec();
    all.extend(config_file.map(Path::to_path_buf));
    all
}

/// Writes a window set in the documented CSV layout.
pub fn write_csv(set: &WindowSet, w: &mut impl Write) -> io::Result<()> {
    let with_run = set.run_ids.len() > 1;
    let with_label = !set.class_names.is_empty();
    w.write_all(b"window_start_ns,window_end_ns")?;
    if with_run {
        w.write_all(b",run_id")?;
    }
    if with_label {
        w.write_all(b",label")?;
    }
    for c in &set.columns {
        write!(w, ",{c}")?;
    }
    w.write_all(b"\n")?;
    for i in 0..set.len() {
        write!(w, "{},{}", set.start_ns[i], set.end_ns[i])?;
        if with_run {
            write!(w, ",{}", set.run_ids[set.run[i] as usize])?;
        }
        if with_label {
            match set.label[i] {
                Some(c) => write!(w, ",{}", set.class_names[c as usize])?,
                None => w.write_all(b",")?,
            }
        }
        for v in set.row(i) {
            write!(w, ",{v:?}")?;
        }
        w.write_all(b"\n")?;
    }
    w.flush()
}
