//! No command destroys data (issue #15 row 8): an existing output is refused
//! without `--force` and replaced with it, an output that is an input (also
//! through a symlink) is refused always and the input stays byte for byte.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;

use common::*;

fn snow_copy(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("same.csv");
    std::fs::copy(mini().join("SNOW/imu_01.csv"), &p).unwrap();
    p
}

#[test]
fn replay_onto_its_input_or_model_is_refused_and_both_unchanged() {
    let dir = scratch("out-same");
    let model = model(&dir, "az");
    let input = snow_copy(&dir);
    let before = std::fs::read(&input).unwrap();
    let model_before = std::fs::read(&model).unwrap();
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&input, &link).unwrap();
    // The output must end in .csv or .mcap: the model through a link so named.
    let model_link = dir.join("model.csv");
    std::os::unix::fs::symlink(&model, &model_link).unwrap();
    for out in [&input, &link, &model_link] {
        for force in [false, true] {
            let mut cmd = terraind();
            cmd.arg("--replay").arg(&input).arg("--model").arg(&model);
            cmd.arg("--out").arg(out);
            if force {
                cmd.arg("--force");
            }
            let err = fails(&cmd.output().unwrap());
            assert!(err.contains("destroy the input"), "{err}");
        }
    }
    assert_eq!(std::fs::read(&input).unwrap(), before);
    assert_eq!(std::fs::read(&model).unwrap(), model_before);
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
}

#[test]
fn replay_refuses_an_existing_output_unless_force() {
    let dir = scratch("out-exists");
    let model = model(&dir, "az");
    let input = snow_copy(&dir);
    for name in ["est.csv", "est.mcap"] {
        let out = dir.join(name);
        std::fs::write(&out, b"keep me").unwrap();
        let run = |force: bool| {
            let mut cmd = terraind();
            cmd.arg("--replay").arg(&input).arg("--model").arg(&model);
            cmd.arg("--out").arg(&out);
            if force {
                cmd.arg("--force");
            }
            cmd.output().unwrap()
        };
        let err = fails(&run(false));
        assert!(err.contains("exists") && err.contains("--force"), "{err}");
        assert_eq!(std::fs::read(&out).unwrap(), b"keep me");
        ok(&run(true));
        let written = std::fs::read(&out).unwrap();
        assert!(written.len() > 100 && written != b"keep me", "{name}");
        // Nothing else is left in the folder (no temporary file).
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        names.sort();
        assert!(names.is_empty(), "{names:?}");
    }
}

#[test]
fn features_refuses_its_input_and_an_existing_output_unless_force() {
    let dir = scratch("out-features");
    let input = snow_copy(&dir);
    let before = std::fs::read(&input).unwrap();
    let features = |out: &Path, force: bool| {
        let mut cmd = terraind();
        cmd.args(["features", "--channels", "az", "--input"])
            .arg(&input);
        cmd.arg("--out").arg(out);
        if force {
            cmd.arg("--force");
        }
        cmd.output().unwrap()
    };
    for force in [false, true] {
        let err = fails(&features(&input, force));
        assert!(err.contains("destroy the input"), "{err}");
    }
    assert_eq!(std::fs::read(&input).unwrap(), before);

    let out = dir.join("features.csv");
    ok(&features(&out, false));
    let first = std::fs::read(&out).unwrap();
    let err = fails(&features(&out, false));
    assert!(err.contains("exists"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), first);
    std::fs::write(&out, b"old").unwrap();
    ok(&features(&out, true));
    assert_eq!(std::fs::read(&out).unwrap(), first);
    // Standard output is not a file.
    let text = ok(&features(Path::new("-"), false));
    assert_eq!(text.as_bytes(), first);
}

#[test]
fn train_refuses_an_existing_model_before_training_and_an_input_always() {
    let dir = scratch("out-train");
    let train = |out: &Path, force: bool| {
        let mut cmd = terraind();
        cmd.args(["train", "--classifier", "gmm", "--no-filter-selection"]);
        cmd.args(["--channels", "az", "--input"]).arg(mini());
        cmd.arg("--out").arg(out);
        if force {
            cmd.arg("--force");
        }
        cmd.output().unwrap()
    };
    let out = dir.join("model.json");
    std::fs::write(&out, b"old model").unwrap();
    let err = fails(&train(&out, false));
    assert!(err.contains("exists") && err.contains("--force"), "{err}");
    // Refused before the data were read: nothing was trained.
    assert!(!err.contains("windows"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), b"old model");
    // A run file of the input folder is an input.
    let run_file = mini().join("SNOW/imu_01.csv");
    let before = std::fs::read(&run_file).unwrap();
    let err = fails(&train(&run_file, true));
    assert!(err.contains("destroy the input"), "{err}");
    assert_eq!(std::fs::read(&run_file).unwrap(), before);
    ok(&train(&out, true));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("\"format\""), "{text}");
}
