//! Outputs of terrain-cluster: the per-window CSV or MCAP `/terrain/cluster`
//! channel, the JSON summary, and k estimation.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::Serialize;
use terrain_cluster::k_estimation::{KEstimate, KMethod, estimate_k as estimate};
use terrain_eval::dataset::WindowSet;
use terrain_eval::metrics::{adjusted_mutual_information, adjusted_rand_index, hungarian_tpr};
use terrain_eval::output_file::{OutputFile, Overwrite, check_output, rename_onto};
use terrain_log::{ClusterRecord, LogWriter, LogWriterParams};

use crate::cluster::Clustering;

/// How the outputs are written: whether an existing file is replaced
/// (`--force`) and the files and folders read, which no output may be.
#[derive(Debug, Clone)]
pub struct Outputs {
    /// `--force` or not.
    pub overwrite: Overwrite,
    /// `--input` and `--feature-config`.
    pub inputs: Vec<PathBuf>,
}

impl Outputs {
    /// `inputs` plus the feature file, replaced if `force`.
    pub fn new(force: bool, inputs: &[PathBuf], feature_config: Option<&Path>) -> Self {
        let mut all = inputs.to_vec();
        all.extend(feature_config.map(Path::to_path_buf));
        Self {
            overwrite: Overwrite::from_force(force),
            inputs: all,
        }
    }

    /// Checks `path` (not `-`) before any work, so a refused output costs nothing.
    pub fn check(&self, path: &Path) -> Result<()> {
        if path.as_os_str() != "-" {
            check_output(path, self.overwrite, &self.inputs)?;
        }
        Ok(())
    }

    /// Creates `path` through a temporary file ([`OutputFile`]).
    pub fn create(&self, path: &Path) -> Result<OutputFile> {
        Ok(OutputFile::create(path, self.overwrite, &self.inputs)?)
    }

    /// Writes `bytes` to `path` through a temporary file.
    pub fn write(&self, path: &Path, bytes: &[u8]) -> Result<()> {
        let mut f = self.create(path)?;
        f.write_all(bytes)
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(f.commit()?)
    }
}

/// Writes one row per window, `window_start_ns,window_end_ns,[run_id,]cluster,q_0…`
/// (run_id when there are several recordings; q for the models with a
/// posterior, see [`Clustering::posteriors`]), to a CSV file or `-` (stdout);
/// or, when the path ends in `.mcap`, the `/terrain/cluster` records of
/// [`write_mcap`]. Returns the files written.
pub fn write_clusters(
    set: &WindowSet,
    c: &Clustering,
    out: &Path,
    outputs: &Outputs,
) -> Result<Vec<PathBuf>> {
    if out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
    {
        return write_mcap(set, c, out, outputs);
    }
    let k = c.sizes.len();
    let to_stdout = out.as_os_str() == "-";
    let mut file = None;
    let sink: Box<dyn Write + '_> = if to_stdout {
        Box::new(std::io::stdout().lock())
    } else {
        Box::new(file.insert(outputs.create(out)?))
    };
    let mut w = BufWriter::new(sink);
    let with_run = set.run_ids.len() > 1;
    let written = (|| -> std::io::Result<()> {
        write!(w, "window_start_ns,window_end_ns")?;
        if with_run {
            write!(w, ",run_id")?;
        }
        write!(w, ",cluster")?;
        if c.posteriors.is_some() {
            for j in 0..k {
                write!(w, ",q_{j}")?;
            }
        }
        writeln!(w)?;
        for i in 0..set.len() {
            write!(w, "{},{}", set.start_ns[i], set.end_ns[i])?;
            if with_run {
                write!(w, ",{}", set.run_ids[set.run[i] as usize])?;
            }
            write!(w, ",{}", c.labels[i])?;
            if let Some(p) = &c.posteriors {
                // `{:?}` prints the shortest decimal that reads back to the same f64.
                for v in &p[i * k..(i + 1) * k] {
                    write!(w, ",{v:?}")?;
                }
            }
            writeln!(w)?;
        }
        w.flush()
    })();
    written.with_context(|| format!("writing {}", out.display()))?;
    drop(w);
    if let Some(f) = file {
        f.commit()?;
    }
    Ok(if to_stdout {
        Vec::new()
    } else {
        vec![out.to_path_buf()]
    })
}

/// A run id as a file-name part: `ASPHALT/00` → `ASPHALT_00`.
fn file_part(run_id: &str) -> String {
    run_id
        .chars()
        .map(|ch| {
            if ch.is_ascii_alphanumeric() || matches!(ch, '-' | '_' | '.') {
                ch
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes `/terrain/cluster` (one [`ClusterRecord`] per window, log time =
/// window end) to `out` itself for one recording. Several recordings get one
/// file each, `<stem>_<run id>.mcap` beside `out`: a record has no run field
/// and every recording has its own clock (BorealTC runs all start at 0), so in
/// one log-time ordered file the windows of different runs could not be told
/// apart.
pub fn write_mcap(
    set: &WindowSet,
    c: &Clustering,
    out: &Path,
    outputs: &Outputs,
) -> Result<Vec<PathBuf>> {
    let dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let stem = out
        .file_stem()
        .map_or("clusters".into(), |s| s.to_string_lossy().into_owned());
    let runs: Vec<u32> = (0..set.run_ids.len() as u32)
        .filter(|&r| !set.rows_of_run(r).is_empty())
        .collect();
    let targets: Vec<PathBuf> = if runs.len() == 1 {
        vec![out.to_path_buf()]
    } else {
        runs.iter()
            .map(|&r| {
                dir.join(format!(
                    "{stem}_{}.mcap",
                    file_part(&set.run_ids[r as usize])
                ))
            })
            .collect()
    };
    let mut sorted = targets.clone();
    sorted.sort();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        bail!(
            "two runs would both be written to {}: their ids differ only in characters \
             that cannot be part of a file name",
            w[0].display()
        );
    }
    for target in &targets {
        outputs.check(target)?;
    }
    let k = c.sizes.len();
    for (&r, target) in runs.iter().zip(&targets) {
        // LogWriter names its files itself (prefix, clock, sequence); write
        // under a name of this process and move the one file into place.
        let mut w = LogWriter::create(LogWriterParams {
            dir: dir.to_path_buf(),
            prefix: format!(".{stem}.partial{}", std::process::id()),
            rotate_bytes: None,
            rotate_after: None,
            ..LogWriterParams::default()
        })
        .with_context(|| format!("creating an MCAP log in {}", dir.display()))?;
        for i in set.rows_of_run(r) {
            let rec = ClusterRecord {
                window_start_ns: set.start_ns[i],
                window_end_ns: set.end_ns[i],
                cluster: c.labels[i],
                posterior: c
                    .posteriors
                    .as_ref()
                    .map(|p| p[i * k..(i + 1) * k].to_vec()),
            };
            w.write_record(set.end_ns[i], &rec)
                .with_context(|| format!("writing {}", target.display()))?;
        }
        let files = w
            .finish()
            .with_context(|| format!("writing {}", target.display()))?;
        let [file] = files.as_slice() else {
            bail!(
                "writing {}: the log writer made {} files, expected one",
                target.display(),
                files.len()
            );
        };
        rename_onto(file, target, outputs.overwrite)?;
    }
    Ok(targets)
}

/// Scores against labels, when the input has them.
#[derive(Debug, Clone, Serialize)]
pub struct LabelScores {
    /// Hungarian-matched average per-class TPR (only when k equals the number of classes).
    pub tpr: Option<f64>,
    /// Adjusted Rand index.
    pub ari: f64,
    /// Adjusted mutual information (sqrt normalisation).
    pub ami: f64,
    /// Windows with labels.
    pub labelled: usize,
}

/// The JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Windows clustered.
    pub windows: usize,
    /// Feature columns.
    pub columns: Vec<String>,
    /// The clustering (model, objective, sizes, means, normaliser).
    pub clustering: Clustering,
    /// The k estimation, with every candidate's score, if `--k auto`.
    pub k_estimation: Option<KSummary>,
    /// Scores against labels.
    pub labels: Option<LabelScores>,
}

/// k estimation in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct KSummary {
    /// Method.
    pub method: String,
    /// Chosen k.
    pub k: usize,
    /// Score of every candidate k.
    pub scores: Vec<(usize, f64)>,
}

/// Estimates k on the z-scored windows of `set` (time sequences
/// `sequences`, candidates up to `k_max`). The consensus methods build their
/// eight representations (ALGORITHMS.md §9.5, A52) from the DAS spectra and
/// raw windows of the first configured channel of `data` (the thesis uses
/// `az`), framed exactly as `set` was, so that they describe the same
/// windows; every method's candidates and scores are in the estimate.
pub fn estimate_k(
    data: &terrain_eval::dataset::Dataset,
    set: &WindowSet,
    sequences: &[usize],
    m: KMethod,
    k_max: usize,
    seed: u64,
) -> Result<KEstimate> {
    use terrain_cluster::feature_selection::{SpectralData, SpectralWindows};
    use terrain_cluster::k_estimation::{KInput, KParams, estimate_k_with};
    let method = m.name();
    if !m.needs_spectra() {
        return Ok(estimate(
            &set.features,
            set.dim(),
            sequences,
            k_max,
            m,
            seed,
        )?);
    }
    let Some(&channel) = set.config.channels.first() else {
        bail!("--k-method {method}: the feature configuration has no channel");
    };
    let config = terrain_dsp::FeatureConfig {
        channels: vec![channel],
        ..set.config.clone()
    };
    let spectra = SpectralWindows::extract(data, &config)
        .with_context(|| format!("--k-method {method}: DAS spectra of channel {channel}"))?;
    if spectra.len() != set.len() {
        bail!(
            "--k-method {method}: the DAS of channel {channel} has {} windows, the features {}",
            spectra.len(),
            set.len()
        );
    }
    let input = KInput {
        x: &set.features,
        d: set.dim(),
        sequences,
        spectra: Some(
            SpectralData::new(&spectra.das, spectra.das_bins, sequences)
                .with_windows(&spectra.windows),
        ),
    };
    estimate_k_with(&input, &KParams::new(m, k_max, seed))
        .with_context(|| format!("--k-method {method} on the DAS of channel {channel}"))
}

/// Builds the summary, scoring against the window labels where present.
pub fn summary(set: &WindowSet, c: &Clustering, k_est: Option<&KEstimate>) -> Result<Summary> {
    let (truth, pred): (Vec<u32>, Vec<u32>) = set
        .label
        .iter()
        .zip(&c.labels)
        .filter_map(|(l, p)| l.map(|l| (l, *p)))
        .unzip();
    let labels = if truth.is_empty() {
        None
    } else {
        let classes = set.class_names.len();
        Some(LabelScores {
            tpr: (c.sizes.len() == classes)
                .then(|| hungarian_tpr(&truth, &pred).map(|h| h.tpr()))
                .transpose()?,
            ari: adjusted_rand_index(&truth, &pred)?,
            ami: adjusted_mutual_information(&truth, &pred)?,
            labelled: truth.len(),
        })
    };
    Ok(Summary {
        windows: set.len(),
        columns: set.columns.clone(),
        clustering: c.clone(),
        k_estimation: k_est.map(|e| KSummary {
            method: e.method.name().into(),
            k: e.k,
            scores: e.scores.clone(),
        }),
        labels,
    })
}

/// A few lines for the terminal.
pub fn summary_text(s: &Summary) -> String {
    let c = &s.clustering;
    let mut t = format!(
        "clusters: {} (sizes {:?}), iterations {}{}",
        c.sizes.len(),
        c.sizes,
        c.iterations,
        if c.converged { "" } else { " (not converged)" }
    );
    if let Some(n) = c.neighbours {
        t.push_str(&format!(", neighbour size S = {n}"));
        if let Some(m) = c.neighbours_mean {
            t.push_str(&format!(" (estimated mean {m:.2}"));
            if let Some(u) = c.neighbours_unbounded {
                t.push_str(&format!(", {u} before the dwell/length bound"));
            }
            t.push(')');
        }
    }
    if let Some(m) = &c.mrf {
        if let Some(r) = &m.fallback_reason {
            t.push_str(&format!("\nFALLBACK to the GMM start: {r}"));
        }
        if let Some(r) = &m.checks.stopped {
            t.push_str(&format!("\nMRF-EM stopped at its last good iterate: {r}"));
        }
        if m.checks.decreases > 0 {
            t.push_str(&format!(
                "\nMRF-EM objective fell beyond 1e-3·|L2| {} times (largest {:.3e}·|L2|)",
                m.checks.decreases, m.checks.largest_decrease
            ));
        }
    }
    if let Some(k) = &s.k_estimation {
        t.push_str(&format!(
            "\nk estimated by {}: {} (scores {:?})",
            k.method, k.k, k.scores
        ));
    }
    if let Some(l) = &s.labels {
        t.push_str(&format!(
            "\nagainst labels ({} windows): ARI {:.3}, AMI {:.3}",
            l.labelled, l.ari, l.ami
        ));
        if let Some(tpr) = l.tpr {
            t.push_str(&format!(", Hungarian TPR {tpr:.3}"));
        }
    }
    t
}
