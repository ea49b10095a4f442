//! The committed example configuration parses and validates, and the
//! command line reports configuration errors by field.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use terrain_daemon::config::{Config, WaitStrategy};

#[test]
fn the_committed_example_parses_and_lists_the_defaults() {
    let path = root().join("terraind.toml");
    let cfg = Config::load(&path).unwrap();
    cfg.validate().unwrap();
    // Every value in the example is the default, except the model and the
    // recording directory it names.
    let mut expected = Config {
        model: Some("models/default.json".into()),
        ..Config::default()
    };
    expected.record.dir = Some("recordings".into());
    assert_eq!(cfg, expected);
    assert_eq!(cfg.wait.strategy, WaitStrategy::Event);
}

#[test]
fn bad_configuration_names_the_field_and_exits_1() {
    let dir = scratch("config");
    let cases = [
        ("[wait]\nstrategy = \"spin\"\n", "spin"),
        ("[limits]\nimu_buffer = 3\n", "limits.imu_buffer"),
        ("[record]\nqueue = 5\n", "unknown field `queue`"),
        ("[services]\nimu = \"\"\n", "services.imu"),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, text).unwrap();
        let o = terraind().arg("--config").arg(&path).output().unwrap();
        let err = fails(&o);
        assert!(err.contains(needle), "{text:?}: {err}");
    }
    // A flag overrides the file, and is checked too: a choice flag by clap
    // (usage error, exit 2, naming the value and the choices).
    let o = terraind().args(["--wait", "slow"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("slow") && err.contains("busy-poll"), "{err}");
    let o = terraind().args(["--imu-buffer", "1"]).output().unwrap();
    assert!(fails(&o).contains("limits.imu_buffer"));
    // No model: a clear error, not a crash.
    let o = terraind().args(["--no-record"]).output().unwrap();
    assert!(fails(&o).contains("no model"));
    // Replay-only flags need --replay (clap usage error, exit 2).
    let o = terraind().args(["--out", "x.csv"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    // Subcommands and top-level flags do not mix.
    let o = terraind()
        .args(["--model", "m.json", "features"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
