//! Helpers of terraind's CLI tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn terraind() -> Command {
    Command::new(env!("CARGO_BIN_EXE_terraind"))
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn mini() -> PathBuf {
    root().join("data/borealtc-mini")
}

pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("terraind")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `terraind train` of the small test model: GMM on the raw LB features of
/// `channels` (`--features lb --compression none`: the tests compare them
/// with `terraind features`, whose default is raw LB), no filter selection (input
/// and output still to add).
pub fn train_small(channels: &str) -> Command {
    let mut c = terraind();
    c.args([
        "train",
        "--classifier",
        "gmm",
        "--no-filter-selection",
        "--features",
        "lb",
        "--compression",
        "none",
        "--channels",
        channels,
    ]);
    c
}

/// The small test model of [`train_small`], trained on the mini data set.
pub fn model(dir: &Path, channels: &str) -> PathBuf {
    let out = dir.join(format!("model-{}.json", channels.replace(',', "")));
    let o = train_small(channels)
        .arg("--input")
        .arg(mini())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Asserts exit code 1 (a runtime error, not a panic = 101) and returns stderr.
pub fn fails(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "stderr:\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// Runs the Python `mcap` reference reader (terrain-log's script).
pub fn python_mcap(path: &Path, mode: &str) -> serde_json::Value {
    let out = Command::new("python3")
        .arg("-B")
        .arg(root().join("crates/terrain-log/tests/python/check_mcap.py"))
        .arg(path)
        .arg(mode)
        .output()
        .expect("python3 (pip install -r scripts/requirements-test.txt)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// `terraind --replay INPUT --model MODEL EXTRA…`, run to completion.
pub fn replay(input: &Path, model: &Path, extra: &[&str]) -> Output {
    terraind()
        .arg("--replay")
        .arg(input)
        .arg("--model")
        .arg(model)
        .args(extra)
        .output()
        .unwrap()
}
