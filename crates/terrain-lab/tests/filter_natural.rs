//! `terrain-lab filter` on the bundled BorealTC subset: natural paths come
//! first with the coherence measures for the single observation and every
//! scheme, the artificial-patch tables after them, and bad coherence
//! parameters are errors naming the value.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;

/// The cells of the table row that starts with `| name |`.
fn row<'a>(md: &'a str, name: &str) -> Vec<&'a str> {
    let line = md
        .lines()
        .find(|l| l.starts_with(&format!("| {name} |")))
        .unwrap_or_else(|| panic!("no row {name}: {md}"));
    line.trim_matches('|').split('|').map(str::trim).collect()
}

#[test]
fn natural_paths_first_with_coherence_for_every_estimate() {
    let dir = scratch("filter-natural");
    let report = dir.join("filter.md");
    let r = report.display().to_string();
    let o = lab(&[
        "filter",
        "--input",
        &mini(),
        "--classifier",
        "gmm",
        "--reruns",
        "2",
        "--report",
        &r,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(&report).unwrap();
    let natural = md.find("## Natural paths").expect("natural section");
    let artificial = md.find("## Artificial paths").expect("artificial section");
    assert!(natural < artificial, "{md}");
    let head = &md[natural..artificial];
    for name in [
        "single observation",
        "static",
        "w=2",
        "w=8",
        "w=32",
        "adaptive",
        "dwell",
        "cal. static",
        "cal. adaptive",
        "cal. dwell",
        "selected",
    ] {
        let cells = row(head, name);
        assert_eq!(cells.len(), 11, "{name}: {cells:?}");
        // TPR in [0, 1]; segments per path at least the true ones' 1; the
        // ratio is segments ÷ true segments.
        let tpr: f64 = cells[1].split(' ').next().unwrap().parse().unwrap();
        assert!((0.0..=1.0).contains(&tpr), "{cells:?}");
        let segs: f64 = cells[4].parse().unwrap();
        let truth: f64 = cells[5].parse().unwrap();
        let ratio: f64 = cells[6].trim_end_matches('×').parse().unwrap();
        assert!(segs >= 1.0 && truth >= 1.0, "{cells:?}");
        assert!((ratio - segs / truth).abs() < 0.02, "{cells:?}");
        assert!(cells[7].ends_with(" %"), "{cells:?}");
        // 2 reruns × 5 folds of the mini set's 15 runs.
        assert!(cells[10].contains('/'), "{cells:?}");
    }
    assert!(head.contains("On 10 paths:"), "{head}");
    assert!(head.contains("Issue #13 targets"), "{head}");
    assert!(head.contains("| gmm | "), "summary row: {head}");
    // Issue #13 items 3 and 4: the selection per fold and the calibration.
    assert!(
        head.contains("The out-of-fold selection per fold (gmm)"),
        "{head}"
    );
    assert!(
        head.contains("No selected filter below its own single observation"),
        "{head}"
    );
    let cal = md
        .find("## Calibration of the posteriors")
        .expect("calibration");
    assert!(natural < cal && cal < artificial, "{md}");
    let all = row(&md[cal..artificial], "all");
    assert_eq!(all.len(), 9, "{all:?}");
    let (before, after): (f64, f64) = (all[5].parse().unwrap(), all[6].parse().unwrap());
    assert!(
        (0.0..=1.0).contains(&before) && (0.0..=1.0).contains(&after),
        "{all:?}"
    );
    for fold in 0..5 {
        let cells = row(&md[cal..artificial], &fold.to_string());
        let t: f64 = cells[1].split(' ').next().unwrap().parse().unwrap();
        assert!(t > 0.0, "{cells:?}");
    }
    // The reproduction keeps its tables and claims after it.
    assert!(md[artificial..].contains("| patches | single |"), "{md}");
    assert!(md[artificial..].contains("Claims of chapter 4"), "{md}");
    for svg in [
        "filter_gmm_natural.svg",
        "filter_gmm_tpr.svg",
        "filter_gmm_path.svg",
        "filter_gmm_reliability.svg",
    ] {
        let text = std::fs::read_to_string(dir.join(svg)).unwrap();
        assert!(text.starts_with("<svg"), "{svg}");
    }
}

#[test]
fn only_the_paths_asked_for_and_checked_coherence_parameters() {
    let dir = scratch("filter-only");
    let report = dir.join("f.md");
    let r = report.display().to_string();
    let o = lab(&[
        "filter",
        "--input",
        &mini(),
        "--classifier",
        "gmm",
        "--reruns",
        "1",
        "--paths",
        "natural",
        "--hold",
        "5",
        "--report",
        &r,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(&report).unwrap();
    assert!(
        md.contains("## Natural paths") && !md.contains("## Artificial"),
        "{md}"
    );
    assert!(md.contains("median delay (H = 5)"), "{md}");
    let o = lab(&[
        "filter",
        "--input",
        &mini(),
        "--hold",
        "0",
        "--force",
        "--report",
        &r,
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("coherence parameter hold = 0: must be at least 1 window"),
        "{err}"
    );
}
