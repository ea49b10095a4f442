//! The plain scikit-learn line of a report: the lab exports a window set
//! with its folds (`fold,run,label,<features>` per window) and runs
//! `scripts/sklearn_classifiers.py` on it, so that scikit-learn sees exactly
//! the lab's feature matrix and grouped folds.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use serde_json::Value;
use terrain_eval::dataset::WindowSet;
use terrain_filter::model_selection::Fold;

/// The committed script, found from this crate's folder (the lab runs from
/// a checkout of the workspace).
pub fn script_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scripts/sklearn_classifiers.py")
}

/// One scikit-learn model's leave-runs-out result.
#[derive(Debug, Clone)]
pub struct SklearnLine {
    /// `sklearn svc`, `sklearn rf`.
    pub name: String,
    /// The pipeline, as Python source.
    pub pipeline: String,
    /// Average per-class TPR of the pooled out-of-fold predictions.
    pub tpr: f64,
    /// Per-class TPR by class index (NaN for a class without windows).
    pub per_class: Vec<f64>,
    /// Mean fit time per fold, s.
    pub fit_s: f64,
}

/// What running the script gave: its lines, or why there are none.
#[derive(Debug, Clone)]
pub enum SklearnOutcome {
    /// The script ran: scikit-learn's version and one line per model.
    Lines {
        /// `sklearn.__version__`.
        version: String,
        /// One per model asked for, in order.
        lines: Vec<SklearnLine>,
    },
    /// Python or scikit-learn is missing; the reason, for the report.
    Absent(String),
}

/// Writes `set` with each window's test fold as the script's CSV.
pub fn export(set: &WindowSet, labels: &[u32], folds: &[Fold], path: &Path) -> Result<()> {
    let mut fold_of = vec![usize::MAX; set.len()];
    for (f, fold) in folds.iter().enumerate() {
        for &i in &fold.test {
            if let Some(slot) = fold_of.get_mut(i) {
                *slot = f;
            }
        }
    }
    if let Some(i) = fold_of.iter().position(|&f| f == usize::MAX) {
        bail!("window {i} is in no test fold: the folds do not partition the windows");
    }
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    let mut line = String::with_capacity(16 * (set.dim() + 3));
    line.push_str("fold,run,label");
    for c in &set.columns {
        line.push(',');
        line.push_str(c);
    }
    writeln!(w, "{line}")?;
    for i in 0..set.len() {
        line.clear();
        let _ = write!(line, "{},{},{}", fold_of[i], set.run[i], labels[i]);
        for v in set.row(i) {
            // `{}` of an f64 reads back to the same value.
            let _ = write!(line, ",{v}");
        }
        writeln!(w, "{line}").with_context(|| format!("writing {}", path.display()))?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// What the exported file holds, checked against what the script read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exported {
    /// Windows (rows).
    pub windows: usize,
    /// Folds.
    pub folds: usize,
    /// Feature columns.
    pub dim: usize,
    /// Classes.
    pub classes: usize,
}

/// Runs the script on an exported file; `models` as the script takes them
/// (`svc,rf`). Python or scikit-learn missing is an [`SklearnOutcome::Absent`];
/// any other failure of the script, or a script that read another shape
/// than `shape`, is an error.
pub fn run_script(
    python: &str,
    csv: &Path,
    shape: Exported,
    models: &str,
) -> Result<SklearnOutcome> {
    let classes = shape.classes;
    let script = script_path();
    if !script.is_file() {
        return Ok(SklearnOutcome::Absent(format!(
            "{} not found",
            script.display()
        )));
    }
    let out = match Command::new(python)
        .arg(&script)
        .arg(csv)
        .args(["--classes", &classes.to_string(), "--models", models])
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            return Ok(SklearnOutcome::Absent(format!(
                "cannot run `{python}`: {e}"
            )));
        }
    };
    let stderr = String::from_utf8_lossy(&out.stderr).trim().to_string();
    match out.status.code() {
        Some(0) => {}
        Some(3) => return Ok(SklearnOutcome::Absent(stderr)),
        _ => bail!(
            "{} {} failed ({}): {stderr}",
            python,
            script.display(),
            out.status
        ),
    }
    let v: Value = serde_json::from_slice(&out.stdout)
        .with_context(|| format!("reading the output of {}", script.display()))?;
    let read = Exported {
        windows: v["windows"].as_u64().unwrap_or(0) as usize,
        folds: v["folds"].as_u64().unwrap_or(0) as usize,
        dim: v["dim"].as_u64().unwrap_or(0) as usize,
        classes,
    };
    if read != shape {
        bail!(
            "{}: read {} windows, {} folds, {} columns from {}; the lab exported {} windows, {} folds, {} columns",
            script.display(),
            read.windows,
            read.folds,
            read.dim,
            csv.display(),
            shape.windows,
            shape.folds,
            shape.dim
        );
    }
    let field = |v: &Value, k: &str| -> Result<f64> {
        v[k].as_f64()
            .with_context(|| format!("{}: no number `{k}` in its output", script.display()))
    };
    let mut lines = vec![];
    for m in v["models"].as_array().into_iter().flatten() {
        lines.push(SklearnLine {
            name: m["name"].as_str().unwrap_or("sklearn ?").to_string(),
            pipeline: m["pipeline"].as_str().unwrap_or("").to_string(),
            tpr: field(m, "tpr")?,
            per_class: m["per_class"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|r| r.as_f64().unwrap_or(f64::NAN))
                .collect(),
            fit_s: field(m, "fit_s")?,
        });
    }
    Ok(SklearnOutcome::Lines {
        version: v["sklearn"].as_str().unwrap_or("?").to_string(),
        lines,
    })
}
