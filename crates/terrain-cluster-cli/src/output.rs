//! Outputs of terrain-cluster: the per-window CSV or MCAP `/terrain/cluster`
//! channel, the JSON summary, and k estimation.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;
use terrain_cluster::k_estimation::{KEstimate, KMethod, estimate_k as estimate};
use terrain_eval::dataset::WindowSet;
use terrain_eval::metrics::{adjusted_mutual_information, adjusted_rand_index, hungarian_tpr};
use terrain_log::{ClusterRecord, LogWriter, LogWriterParams};

use crate::cluster::Clustering;

/// Writes one row per window: `window_start_ns,window_end_ns,[run_id,]cluster,q_0…`
/// to a CSV file (or `-`), or `/terrain/cluster` records to an MCAP log when
/// the path ends in `.mcap`.
pub fn write_clusters(set: &WindowSet, c: &Clustering, out: &Path) -> Result<()> {
    let k = c.sizes.len();
    if out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
    {
        let dir = out
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let prefix = out
            .file_stem()
            .map_or("clusters".into(), |s| s.to_string_lossy().into_owned());
        let mut w = LogWriter::create(LogWriterParams {
            dir: dir.to_path_buf(),
            prefix,
            rotate_bytes: None,
            rotate_after: None,
            ..LogWriterParams::default()
        })?;
        for i in 0..set.len() {
            let rec = ClusterRecord {
                window_start_ns: set.start_ns[i],
                window_end_ns: set.end_ns[i],
                cluster: c.labels[i],
                posterior: c
                    .posteriors
                    .as_ref()
                    .map(|p| p[i * k..(i + 1) * k].to_vec()),
            };
            w.write_record(set.end_ns[i], &rec)?;
        }
        let files = w.finish()?;
        for f in files {
            eprintln!("terrain-cluster: wrote {}", f.display());
        }
        return Ok(());
    }
    let sink: Box<dyn Write> = if out.as_os_str() == "-" {
        Box::new(std::io::stdout().lock())
    } else {
        Box::new(File::create(out).with_context(|| format!("creating {}", out.display()))?)
    };
    let mut w = BufWriter::new(sink);
    let with_run = set.run_ids.len() > 1;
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
            for v in &p[i * k..(i + 1) * k] {
                write!(w, ",{v:?}")?;
            }
        }
        writeln!(w)?;
    }
    w.flush()
        .with_context(|| format!("writing {}", out.display()))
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

/// Estimates k on the z-scored windows.
pub fn estimate_k(
    set: &WindowSet,
    sequences: &[usize],
    method: &str,
    k_max: usize,
    seed: u64,
) -> Result<KEstimate> {
    let m = KMethod::from_name(method).context("--k-method")?;
    Ok(estimate(
        &set.features,
        set.dim(),
        sequences,
        k_max,
        m,
        seed,
    )?)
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
            t.push_str(&format!(" (estimated mean {m:.2})"));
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
