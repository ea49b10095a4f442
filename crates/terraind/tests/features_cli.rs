//! `terraind features` as a user runs it: a real process on real files.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn terraind() -> Command {
    Command::new(env!("CARGO_BIN_EXE_terraind"))
}

fn mini() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini")
}

#[test]
fn one_file_to_stdout() {
    let out = terraind()
        .args(["features", "--channels", "az,ax", "--out", "-", "--input"])
        .arg(mini().join("SNOW/imu_01.csv"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..3], ["window_start_ns", "window_end_ns", "az.lb0"]);
    assert_eq!(header.len(), 2 + 12);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // SNOW/01 has 3333 samples: (3333 − 128) / 100 + 1 windows.
    assert_eq!(rows.len(), 33);
    assert_eq!(rows[1][0], 1e9);
    assert!(rows.iter().all(|r| r.len() == 14 && r[2] > 0.0));
}

#[test]
fn borealtc_folder_to_file_with_runs_and_labels() {
    let dir = std::env::temp_dir().join(format!("terraind-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("features.csv");
    let status = terraind()
        .args([
            "features",
            "--channels",
            "all",
            "--features",
            "le:4",
            "--input",
        ])
        .arg(mini())
        .arg("--out")
        .arg(&path)
        .status()
        .unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(&path).unwrap();
    let header = text.lines().next().unwrap();
    assert!(header.starts_with("window_start_ns,window_end_ns,run_id,label,ax.le0,"));
    assert_eq!(header.split(',').count(), 4 + 6 * 4);
    assert_eq!(text.lines().count(), 1 + 503);
    let first = text.lines().nth(1).unwrap();
    assert!(
        first.starts_with("0,1270000000,ASPHALT/00,ASPHALT,"),
        "{first}"
    );
}

#[test]
fn bad_input_and_options_fail_with_a_clear_message() {
    let dir = std::env::temp_dir().join(format!("terraind-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.csv");
    // A cell that is not a number is an error; a NaN is a faulty sample for
    // the sample checks (tests/batch_windows.rs).
    std::fs::write(&bad, "time,ax,ay,az\n0,1,2,3\n0.01,1,2,x\n").unwrap();
    // (arguments, exit code, what stderr says): 1 for bad data or a value the
    // configuration rejects, 2 for clap's usage errors (a choice flag's
    // unknown value, named with the flag).
    let cases: Vec<(Vec<String>, i32, &str)> = vec![
        (
            vec!["--input".into(), bad.display().to_string()],
            1,
            "bad.csv:3: column az: value \"x\" is not a number",
        ),
        (
            vec![
                "--input".into(),
                bad.display().to_string(),
                "--channels".into(),
                "az,zz".into(),
            ],
            2,
            "invalid value 'zz' for '--channels",
        ),
        (
            vec![
                "--input".into(),
                bad.display().to_string(),
                "--features".into(),
                "le:99".into(),
            ],
            1,
            "`le.m` = 99",
        ),
        (
            vec![
                "--input".into(),
                bad.display().to_string(),
                "--window".into(),
                "100".into(),
            ],
            1,
            "log binning",
        ),
    ];
    for (args, code, want) in cases {
        let out = terraind()
            .arg("features")
            .args(&args)
            .args(["--out", "-"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(code), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
    }
}
