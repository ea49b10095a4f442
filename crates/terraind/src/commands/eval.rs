//! `terraind eval`: the dissertation's experiments on BorealTC with runs held
//! out, written as Markdown reports with SVG plots.

use anyhow::{Result, bail};

use crate::cli::EvalArgs;

/// Runs the chosen experiment.
pub fn run(a: EvalArgs) -> Result<()> {
    match a.experiment.as_str() {
        other => bail!("--experiment {other}: expected filter or classifiers"),
    }
}
