//! Helpers of the terrain-cluster end-to-end tests.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_terrain-cluster");

/// The bundled BorealTC subset.
pub fn mini() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini")
}

/// A fresh, empty directory under the target's tmp dir.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("terrain-cluster-cli")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn run<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

/// Runs the binary, which must succeed; returns its stdout.
pub fn succeed<S: AsRef<OsStr>>(args: &[S]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "terrain-cluster {:?} failed:\n{}",
        args.iter().map(|a| a.as_ref()).collect::<Vec<_>>(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs the binary, which must fail; returns its exit code and stderr.
pub fn fail<S: AsRef<OsStr>>(args: &[S]) -> (i32, String) {
    let out = run(args);
    let code = out.status.code().unwrap();
    assert_ne!(code, 0, "terrain-cluster succeeded where it should fail");
    assert!(out.stdout.is_empty(), "an error run printed on stdout");
    (code, String::from_utf8(out.stderr).unwrap())
}
