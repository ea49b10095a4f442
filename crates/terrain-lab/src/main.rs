//! `terraind eval`: the dissertation's experiments on BorealTC with runs held
//! out, written as Markdown reports with SVG plots beside them.

use anyhow::{Context, Result, bail};
use terrain_eval::dataset::open;
use terrain_filter::model::ClassifierKind;

use super::eval_filter::Paths;
use super::features::feature_config;
use crate::cli::EvalArgs;

/// Runs the chosen experiment and writes its report.
pub fn run(a: EvalArgs) -> Result<()> {
    let kinds = ClassifierKind::parse_list(&a.classifier).context("--classifier")?;
    let data = open(std::slice::from_ref(&a.input))?;
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    if let Some(dir) = a.report.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let md = match a.experiment.as_str() {
        "classifiers" => super::eval_classifiers::run(&data, &kinds, a.folds, a.seed, &command)?,
        "filter" => {
            let paths = match a.paths.as_str() {
                "artificial" => Paths::Artificial,
                "var" => Paths::Var,
                "natural" => Paths::Natural,
                other => bail!("--paths {other}: expected artificial, var or natural"),
            };
            let config = feature_config(&a.feature)?;
            super::eval_filter::run(
                &data, &a.input, &config, &kinds, paths, a.reruns, a.folds, a.seed, &a.report,
                &command,
            )?
        }
        other => bail!("--experiment {other}: expected filter or classifiers"),
    };
    std::fs::write(&a.report, md).with_context(|| format!("writing {}", a.report.display()))?;
    println!("report written to {}", a.report.display());
    Ok(())
}
