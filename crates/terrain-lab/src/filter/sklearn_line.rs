//! The plain scikit-learn line of the filter report (issue #13): held-out
//! posteriors of a scikit-learn SVC on the lab's features and folds,
//! filtered by the engine's filter stage.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use terrain_dsp::FeatureConfig;
use terrain_eval::dataset::{Dataset, extract_windows};
use terrain_filter::bayes_filter::{
    BayesFilterParams, DEFAULT_SUM_TOLERANCE, Posteriors, TransitionScheme,
};
use terrain_filter::model_selection::grouped_k_fold;

use super::tables::write_coherence_table;
use super::{Evaluation, Fold, Paths, dwell_filter, evaluate};

/// The fixed threshold of the scikit-learn line's filters (issue #13's
/// comparison: the adaptive-window filter at 0.6).
const SKLEARN_THRESHOLD: f64 = 0.6;

/// The plain scikit-learn line on natural paths: held-out posteriors of
/// `SVC(probability=True)` from scripts/sklearn_posteriors.py on the lab's
/// features and folds, filtered by the adaptive and the expected-dwell
/// scheme at [`SKLEARN_THRESHOLD`]; a section of the report, or a sentence
/// saying why it is absent.
pub(super) fn sklearn_line(
    data: &Dataset,
    config: &FeatureConfig,
    eval: &Evaluation,
    python: &str,
    tick: &dyn Fn(),
) -> Result<String> {
    use crate::sklearn::{Exported, export};
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scripts/sklearn_posteriors.py");
    let set = extract_windows(data, config)?;
    let labels = set.labels()?;
    let k = set.class_names.len();
    let folds = grouped_k_fold(&set.run, &labels, &set.run, eval.n_folds, eval.seed)?;
    let tmp = std::env::temp_dir().join(format!("terrain-lab-sklearn-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let (csv, out) = (tmp.join("windows.csv"), tmp.join("posteriors.csv"));
    export(&set, &labels, &folds, &csv)?;
    let shape = Exported {
        windows: set.len(),
        folds: folds.len(),
        dim: set.dim(),
        classes: k,
    };
    let mut md = String::from("### scikit-learn SVC, the plain line\n\n");
    let run = std::process::Command::new(python)
        .arg(&script)
        .arg(&csv)
        .args(["--classes", &k.to_string(), "--out"])
        .arg(&out)
        .output();
    let o = match run {
        Ok(o) if o.status.success() => o,
        Ok(o) if o.status.code() == Some(3) => {
            let _ = writeln!(
                md,
                "Absent: {}\n",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            return Ok(md);
        }
        Ok(o) => anyhow::bail!(
            "{python} {} failed ({}): {}",
            script.display(),
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => {
            let _ = writeln!(md, "Absent: cannot run `{python}`: {e}\n");
            return Ok(md);
        }
    };
    let v: serde_json::Value = serde_json::from_slice(&o.stdout)
        .with_context(|| format!("reading the output of {}", script.display()))?;
    let read = Exported {
        windows: v["windows"].as_u64().unwrap_or(0) as usize,
        folds: v["folds"].as_u64().unwrap_or(0) as usize,
        dim: v["dim"].as_u64().unwrap_or(0) as usize,
        classes: k,
    };
    if read != shape {
        anyhow::bail!(
            "{}: read {read:?} from {}, the lab exported {shape:?}",
            script.display(),
            csv.display()
        );
    }
    let text =
        std::fs::read_to_string(&out).with_context(|| format!("reading {}", out.display()))?;
    let mut posteriors = Vec::with_capacity(set.len() * k);
    for (n, line) in text.lines().enumerate().skip(1) {
        let row: Vec<f64> = line
            .split(',')
            .map(str::parse)
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: line {}: not numbers", out.display(), n + 1))?;
        if row.len() != k {
            anyhow::bail!(
                "{}: line {}: {} columns, expected {k}",
                out.display(),
                n + 1,
                row.len()
            );
        }
        posteriors.extend(row);
    }
    if posteriors.len() != set.len() * k {
        anyhow::bail!(
            "{}: {} posterior rows, expected {}",
            out.display(),
            posteriors.len() / k,
            set.len()
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
    let mut lab_folds = vec![];
    for f in folds {
        let (_, dwell) = dwell_filter(BayesFilterParams::new(k), &set.run, &f.train);
        let rows: Vec<f64> = f
            .test
            .iter()
            .flat_map(|&w| posteriors[w * k..(w + 1) * k].iter().copied())
            .collect();
        let held_out = Posteriors::new(rows, k, DEFAULT_SUM_TOLERANCE)
            .with_context(|| format!("{}: a posterior row is not a distribution", out.display()))?;
        let at = |s| {
            BayesFilterParams::new(k)
                .with_scheme(s)
                .with_threshold(SKLEARN_THRESHOLD)
        };
        lab_folds.push(Fold {
            test: f.test,
            calibrated: held_out.clone(),
            posteriors: held_out,
            filters: vec![
                (at(TransitionScheme::AdaptiveWindow), false),
                (at(TransitionScheme::ExpectedDwell(dwell)), false),
            ],
            dwell,
            selection: None,
        });
    }
    let (rows, _, _) = evaluate(
        &labels,
        &set.run,
        &lab_folds,
        k,
        Paths::Natural,
        None,
        eval,
        tick,
    )?;
    let _ = writeln!(
        md,
        "`{}` (scikit-learn {}), fitted per fold on the training runs of the same folds and features, mean fit {:.1} s; its held-out posteriors, uncalibrated (Platt scaling inside scikit-learn), through the engine's filter stage at the fixed threshold {SKLEARN_THRESHOLD} (issue #13's comparison), on the same natural paths.\n",
        v["pipeline"].as_str().unwrap_or("?"),
        v["sklearn"].as_str().unwrap_or("?"),
        v["fit_s"].as_f64().unwrap_or(f64::NAN)
    );
    if let Some(row) = rows.first() {
        let names = [
            format!("adaptive, T = {SKLEARN_THRESHOLD}"),
            format!("dwell, T = {SKLEARN_THRESHOLD}"),
        ];
        write_coherence_table(&mut md, row, &names, eval.coherence);
    }
    Ok(md)
}
