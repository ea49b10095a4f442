//! Helpers of the terrain-lab tests: the binary, the bundled data, scratch
//! folders.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// `terrain-lab ARGS…`, run to completion.
pub fn lab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_terrain-lab"))
        .args(args)
        .output()
        .unwrap()
}

/// The bundled BorealTC subset, as a `--input` argument.
pub fn mini() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/borealtc-mini")
        .display()
        .to_string()
}

/// A fresh, empty folder for `name`.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("terrain-lab-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
