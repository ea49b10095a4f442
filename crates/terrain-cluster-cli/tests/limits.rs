//! Issue #15 row 3 as the fuzz campaign ran it: `terrain-cluster --features
//! le:64 --window 1000000000000` aborted allocating 16 TB; now a clean error
//! naming the flag's field (docs/limits.md).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{fail, mini, scratch};

#[test]
fn a_window_beyond_the_limit_is_an_error_not_an_abort() {
    let dir = scratch("limits");
    let input = mini().join("SNOW/imu_01.csv");
    let out = dir.join("clusters.csv");
    for window in ["1000000000000", "4611686018427387904", "65538"] {
        let args = [
            "--input",
            input.to_str().unwrap(),
            "--k",
            "2",
            "--features",
            "le:64",
            "--window",
            window,
            "--out",
            out.to_str().unwrap(),
        ];
        let (code, err) = fail(&args);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(&format!("`window` = {window}")) && err.contains("65536"),
            "{err}"
        );
        assert!(!out.exists());
    }
}
