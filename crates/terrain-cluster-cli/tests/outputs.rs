//! No output destroys data (issue #15 row 8): `--out`, `--report` and
//! `select --out` refuse an existing file without `--force` and replace it
//! with it, and refuse an input (also through a symlink) always.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use common::*;

fn copy_run(dir: &Path) -> PathBuf {
    let p = dir.join("run.csv");
    std::fs::copy(mini().join("SNOW/imu_01.csv"), &p).unwrap();
    p
}

fn cluster_args(input: &Path, out: &Path, extra: &[&str]) -> Vec<OsString> {
    let mut a: Vec<OsString> = vec!["--input".into(), input.into(), "--out".into(), out.into()];
    a.extend(
        ["--k", "2", "--model", "kmeans", "--channels", "az"]
            .iter()
            .chain(extra)
            .map(OsString::from),
    );
    a
}

#[test]
fn cluster_refuses_its_input_and_existing_outputs_unless_force() {
    let dir = scratch("outputs-cluster");
    let input = copy_run(&dir);
    let before = std::fs::read(&input).unwrap();
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&input, &link).unwrap();
    for out in [&input, &link] {
        for extra in [&[][..], &["--force"][..]] {
            let (code, err) = fail(&cluster_args(&input, out, extra));
            assert_eq!(code, 1, "{err}");
            assert!(err.contains("destroy the input"), "{err}");
        }
    }
    let report = dir.join("report.json");
    let (_, err) = fail(&cluster_args(
        &input,
        &dir.join("c.csv"),
        &["--report", input.to_str().unwrap()],
    ));
    assert!(err.contains("destroy the input"), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), before);

    let out = dir.join("clusters.csv");
    let r = report.to_str().unwrap();
    succeed(&cluster_args(&input, &out, &["--report", r]));
    let (first, first_report) = (
        std::fs::read(&out).unwrap(),
        std::fs::read(&report).unwrap(),
    );
    for existing in [&out, &report] {
        std::fs::write(existing, b"keep").unwrap();
        let (_, err) = fail(&cluster_args(&input, &out, &["--report", r]));
        assert!(err.contains("exists") && err.contains("--force"), "{err}");
        assert_eq!(std::fs::read(existing).unwrap(), b"keep");
    }
    succeed(&cluster_args(&input, &out, &["--report", r, "--force"]));
    assert_eq!(std::fs::read(&out).unwrap(), first);
    assert_eq!(std::fs::read(&report).unwrap(), first_report);
    let (_, err) = fail(&cluster_args(
        &input,
        &out,
        &["--report", out.to_str().unwrap(), "--force"],
    ));
    assert!(err.contains("same file"), "{err}");
    // An MCAP output too.
    let mcap = dir.join("clusters.mcap");
    std::fs::write(&mcap, b"keep").unwrap();
    let (_, err) = fail(&cluster_args(&input, &mcap, &[]));
    assert!(err.contains("exists"), "{err}");
    assert_eq!(std::fs::read(&mcap).unwrap(), b"keep");
    succeed(&cluster_args(&input, &mcap, &["--force"]));
    assert!(std::fs::read(&mcap).unwrap().starts_with(b"\x89MCAP"));
    let hidden: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "temporary files left: {hidden:?}");
}

#[test]
fn select_refuses_its_input_and_an_existing_feature_file_unless_force() {
    let dir = scratch("outputs-select");
    let input = copy_run(&dir);
    let before = std::fs::read(&input).unwrap();
    let select = |input: &Path, out: &Path, force: bool| {
        let mut a: Vec<OsString> = vec!["select".into(), "--input".into(), input.into()];
        a.extend(
            [
                "--channels",
                "az",
                "--target",
                "4",
                "--r",
                "8",
                "--k",
                "3",
                "--out",
            ]
            .iter()
            .map(OsString::from),
        );
        a.push(out.into());
        if force {
            a.push("--force".into());
        }
        a
    };
    for force in [false, true] {
        let (_, err) = fail(&select(&input, &input, force));
        assert!(err.contains("destroy the input"), "{err}");
    }
    assert_eq!(std::fs::read(&input).unwrap(), before);
    let out = dir.join("features.toml");
    std::fs::write(&out, b"keep").unwrap();
    let (_, err) = fail(&select(&input, &out, false));
    assert!(err.contains("exists"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), b"keep");
    // 64 DAS columns need clusters of at least 66 windows: the bundled set.
    succeed(&select(&mini(), &out, true));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("columns"), "{text}");
}
