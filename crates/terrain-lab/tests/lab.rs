//! `terrain-lab` end to end on the bundled BorealTC subset: every subcommand
//! runs with few reruns, writes its report (head with the command that
//! regenerates it, tables, plots beside it), and bad choices are usage errors.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use std::path::Path;
use std::process::Command;

/// Runs `terrain-lab SUB ARGS --report DIR/SUB.md` and returns the report.
fn report(sub: &str, args: &[&str], dir: &Path) -> String {
    let path = dir.join(format!("{sub}.md"));
    let path_s = path.display().to_string();
    let mut all = vec![sub];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--report", &path_s]);
    let o = lab(&all);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{all:?}: {err}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains(&format!("report written to {path_s}")),
        "{out}"
    );
    let md = std::fs::read_to_string(&path).unwrap();
    // The head: title, then the command that regenerates the report.
    let want = format!(
        "\n\nRegenerate with:\n\n```\ncargo run --release -p terrain-lab -- {}\n```\n\n",
        all.join(" ")
    );
    assert!(md.starts_with("# ") && md.contains(&want), "{md}");
    md
}

#[test]
fn filter_writes_tables_claims_and_plots() {
    let dir = scratch("filter");
    let md = report(
        "filter",
        &["--input", &mini(), "--classifier", "gmm", "--reruns", "1"],
        &dir,
    );
    assert!(md.starts_with("# Temporally coherent filtering on BorealTC, runs held out"));
    assert!(
        md.contains("## gmm") && md.contains("| patches | single |"),
        "{md}"
    );
    assert!(md.contains("Claims of chapter 4"), "{md}");
    for svg in ["filter_gmm_tpr.svg", "filter_gmm_path.svg"] {
        let text = std::fs::read_to_string(dir.join(svg)).unwrap();
        assert!(text.starts_with("<svg"), "{svg}");
    }
}

#[test]
fn classifiers_writes_every_table_and_the_confusion_matrix() {
    let dir = scratch("classifiers");
    let md = report(
        "classifiers",
        &["--input", &mini(), "--classifier", "gmm", "--folds", "3"],
        &dir,
    );
    for section in [
        "## Average per-class TPR",
        "## Per configuration, with per-class TPR",
        "| method | TPR | Δ sk | ASPHALT | FLOORING | ICE | SANDY_LOAM | SNOW | fit s/fold |",
        "## Best configuration: gmm on",
        "| true \\ predicted | ASPHALT |",
        "- gmm: ",
    ] {
        assert!(md.contains(section), "{section}: {md}");
    }
    assert!(
        md.contains("| classifier | LB az | LB six | logLB az | logLB six | LB az noDC |"),
        "{md}"
    );
    assert!(md.contains("### logDAS six\n"), "{md}");
    assert!(md.contains("made without `--sklearn`"), "{md}");
    // The wheel configurations, their effect and the speed table.
    assert!(
        md.contains("| wheel | logLB az + wheel | logLB six + wheel | logDAS six + wheel |"),
        "{md}"
    );
    assert!(md.contains("wheel − IMU, logLB six"), "{md}");
    assert!(
        md.contains("## By speed: what the wheel features do"),
        "{md}"
    );
    assert!(md.contains("### logLB six → logLB six + wheel\n"), "{md}");
}

/// The scikit-learn line: the lab exports each configuration's windows and
/// folds and runs scripts/sklearn_classifiers.py on them. Skipped, with the
/// reason printed, only where python3 with scikit-learn is missing.
#[test]
fn classifiers_add_the_sklearn_line_on_the_same_folds() {
    match Command::new("python3")
        .args(["-c", "import numpy, sklearn"])
        .output()
    {
        Ok(o) if o.status.success() => {}
        Ok(o) => {
            eprintln!(
                "skipped: python3 cannot import numpy and scikit-learn: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            return;
        }
        Err(e) => {
            eprintln!("skipped: no python3: {e}");
            return;
        }
    }
    let dir = scratch("classifiers-sklearn");
    let md = report(
        "classifiers",
        &[
            "--input",
            &mini(),
            "--classifier",
            "gmm",
            "--folds",
            "3",
            "--configs",
            "lb/az,loglb/az/nodc",
            "--sklearn",
        ],
        &dir,
    );
    assert!(md.contains("scikit-learn 1."), "{md}");
    assert!(!md.contains("absent"), "{md}");
    // In the summary and in each configuration's table, with per-class
    // rates that average to the line's TPR.
    let lines: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| *sklearn svc* |"))
        .collect();
    assert_eq!(lines.len(), 3, "{md}");
    for table in [&lines[1], &lines[2]] {
        let cells: Vec<&str> = table.split('|').map(str::trim).collect();
        let tpr: f64 = cells[2].parse().unwrap();
        let rates: Vec<f64> = cells[4..9].iter().map(|c| c.parse().unwrap()).collect();
        let mean = rates.iter().sum::<f64>() / 5.0;
        assert!((tpr - mean).abs() <= 0.003, "{table}");
        assert!(tpr > 0.2 && tpr <= 1.0, "{table}");
    }
    assert!(md.contains("| *sklearn rf* |"), "{md}");
    assert!(md.contains("## Below the scikit-learn SVC line"), "{md}");

    // A missing interpreter: the report says the line is absent, and why.
    let md = report(
        "classifiers",
        &[
            "--input",
            &mini(),
            "--classifier",
            "gmm",
            "--folds",
            "2",
            "--configs",
            "lb/az",
            "--sklearn",
            "--python",
            "/nonexistent/python3",
            "--force",
        ],
        &dir,
    );
    assert!(
        md.contains("**The scikit-learn line is absent** from every table: cannot run `/nonexistent/python3`"),
        "{md}"
    );
    assert!(md.contains("scikit-learn line absent: cannot run"), "{md}");
}

#[test]
fn clustering_reports_every_patch_length() {
    let dir = scratch("clustering");
    let md = report("clustering", &["--input", &mini(), "--reruns", "1"], &dir);
    for delta in [1, 2, 4, 8, 16, 32] {
        assert!(md.contains(&format!("\n| {delta} | ")), "δ = {delta}: {md}");
    }
    assert!(md.contains("## Initialisations at δ = 16"), "{md}");
    // Issue 14: the scikit-learn line and the guard counts per δ.
    assert!(md.contains("| δ | scikit-learn GMM | GMM |"), "{md}");
    assert!(
        md.contains("## When MRF ended below its GMM start, and why")
            && md.contains("\n| 16 | bounded | "),
        "{md}"
    );
    assert!(dir.join("clustering.svg").exists());
}

#[test]
fn selection_and_k_report_the_methods_asked_for() {
    let dir = scratch("selection-k");
    let common = [
        "--input",
        &mini(),
        "--reruns",
        "1",
        "--max-path-windows",
        "80",
    ];
    let mut args = common.to_vec();
    args.extend_from_slice(&["--selection-methods", "lb,pca"]);
    let md = report("selection", &args, &dir);
    assert!(
        md.contains("| LB | 1 |") && md.contains("| PCA6 | 1 |"),
        "{md}"
    );
    assert!(md.contains("**Subsampled:**"), "{md}");
    assert!(!md.contains("J_SSE"), "a method not asked for: {md}");

    let mut args = common.to_vec();
    args.extend_from_slice(&["--k-methods", "bic,xmeans", "--k-max", "6"]);
    let md = report("k", &args, &dir);
    assert!(
        md.contains("| aggregation | criterion | bic | xmeans |"),
        "{md}"
    );
    assert!(md.contains("## Histogram of k̂"), "{md}");
    assert!(dir.join("k.svg").exists());
}

#[test]
fn ceiling_prints_its_table() {
    let o = lab(&[
        "ceiling",
        "--input",
        &mini(),
        "--channels",
        "az",
        "--reruns",
        "1",
        "--patch-len",
        "16",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.starts_with(
            "LB of az (6 columns), δ = 16, k = 5, 1 paths (0 failed)\n| model | TPR | AMI |\n"
        ),
        "{out}"
    );
    assert_eq!(
        out.lines().filter(|l| l.starts_with("| MRF-EM")).count(),
        10,
        "{out}"
    );
}

#[test]
fn bad_choices_are_usage_errors_and_bad_settings_errors() {
    let dir = scratch("bad");
    let report = dir.join("r.md");
    let report = report.to_str().unwrap();
    let m = mini();
    for (args, code, want) in [
        (
            vec![
                "filter", "--input", &m, "--paths", "curvy", "--report", report,
            ],
            2,
            "'curvy'",
        ),
        (
            vec![
                "filter",
                "--input",
                &m,
                "--classifier",
                "gmm,lda",
                "--report",
                report,
            ],
            2,
            "'lda'",
        ),
        (
            vec![
                "k",
                "--input",
                &m,
                "--k-methods",
                "elbow",
                "--report",
                report,
            ],
            2,
            "'elbow'",
        ),
        (
            vec![
                "selection",
                "--input",
                &m,
                "--selection-methods",
                "mi-backward-3",
                "--report",
                report,
            ],
            2,
            "'mi-backward-3'",
        ),
        (
            vec![
                "selection",
                "--input",
                &m,
                "--features",
                "lb",
                "--report",
                report,
            ],
            1,
            "full DAS stack",
        ),
        (
            vec![
                "selection",
                "--input",
                &m,
                "--compression",
                "log",
                "--report",
                report,
            ],
            1,
            "no --compression",
        ),
        (
            vec!["k", "--input", &m, "--k-max", "1", "--report", report],
            1,
            "--k-max 1",
        ),
    ] {
        let o = lab(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    assert!(!Path::new(report).exists(), "no failing run wrote a report");
}

// Issue #15 row 8: a report that exists is refused without --force (before
// the experiment runs) and replaced with it; a file of the input folder is
// refused always.
#[test]
fn an_existing_report_is_refused_unless_force_and_an_input_always() {
    let dir = scratch("force");
    let path = dir.join("classifiers.md");
    let path_s = path.to_str().unwrap();
    std::fs::write(&path, "keep").unwrap();
    let m = mini();
    let args = |report: &str, force: bool| {
        let mut a = vec!["classifiers", "--input", &m, "--classifier", "gmm"];
        a.extend(["--folds", "2", "--report", report]);
        if force {
            a.push("--force");
        }
        lab(&a)
    };
    let o = args(path_s, false);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("exists") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "keep");

    let runs = format!("{m}/runs.csv");
    let before = std::fs::read(&runs).unwrap();
    let o = args(&runs, true);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("destroy the input"), "{err}");
    assert_eq!(std::fs::read(&runs).unwrap(), before);

    let o = args(path_s, true);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(&path).unwrap();
    assert!(md.starts_with("# ") && md.contains("--force"), "{md}");
}
