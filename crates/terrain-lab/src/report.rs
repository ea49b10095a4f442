//! What every report shares: the head with the command that regenerates it,
//! writing it, and the small summaries and notes beside the tables.

use std::path::Path;

use std::io::Write;

use anyhow::{Context, Result};
use terrain_eval::output_file::{OutputFile, Overwrite, check_output};

/// The title line and the command that regenerates the report, as every
/// report starts.
pub fn report_head(title: &str) -> String {
    format!(
        "# {title}\n\nRegenerate with:\n\n```\n{}\n```\n\n",
        command_line()
    )
}

/// The command that regenerates a report: this run's arguments behind
/// `cargo run --release -p terrain-lab --`, so the line works from the
/// workspace root whatever target folder the binary was built in.
pub fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("cargo run --release -p terrain-lab -- {}", args.join(" "))
}

/// Creates the folder of `report`, so that plots can be written beside it
/// before the report itself.
pub fn create_parent(report: &Path) -> Result<()> {
    if let Some(dir) = report.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    Ok(())
}

/// Checks the report path before the experiment, so that a refused report
/// costs nothing: an existing file only with `force`, never inside `input`.
pub fn check_report(path: &Path, force: bool, input: &Path) -> Result<()> {
    check_output(path, Overwrite::from_force(force), &[input])?;
    Ok(())
}

/// Writes the report through a temporary file ([`OutputFile`]), creating its
/// folder; `force` and `input` as in [`check_report`].
pub fn write_report(path: &Path, md: &str, force: bool, input: &Path) -> Result<()> {
    create_parent(path)?;
    let mut file = OutputFile::create(path, Overwrite::from_force(force), &[input])?;
    file.write_all(md.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    file.commit()?;
    println!("report written to {}", path.display());
    Ok(())
}

/// The sentence that says a report's paths were cut (`--max-path-windows`),
/// or nothing.
pub fn subsample_note(path_len: usize, max_path_windows: Option<usize>) -> String {
    match max_path_windows {
        Some(m) => format!(
            " **Subsampled:** every path is cut to its first {path_len} windows (--max-path-windows {m})."
        ),
        None => String::new(),
    }
}

/// Mean and (sample) standard deviation; sd 0 for fewer than 2 values.
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
    (m, var.sqrt())
}

/// The 1-minute load average, as a note beside the timings.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_owned))
        .unwrap_or_else(|| "unknown".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_head_names_the_title_and_the_lab_command() {
        let h = report_head("Some table");
        assert!(
            h.starts_with(
                "# Some table\n\nRegenerate with:\n\n```\ncargo run --release -p terrain-lab -- "
            ),
            "{h}"
        );
        assert!(h.ends_with("\n```\n\n"), "{h}");
    }

    #[test]
    fn mean_sd_is_the_sample_statistic() {
        let (m, sd) = mean_sd(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // Sample variance 5/3.
        assert!(
            (sd - (5.0f64 / 3.0).sqrt()).abs() <= 4.0 * f64::EPSILON,
            "{sd}"
        );
        assert_eq!(mean_sd(&[7.0]), (7.0, 0.0));
        assert!(mean_sd(&[]).0.is_nan());
    }

    #[test]
    fn the_subsample_note_names_the_cut() {
        assert_eq!(subsample_note(80, None), "");
        let n = subsample_note(80, Some(90));
        assert!(
            n.contains("first 80 windows") && n.contains("--max-path-windows 90"),
            "{n}"
        );
    }
}
