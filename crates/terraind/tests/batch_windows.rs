//! The batch tools cut exactly the windows `--replay` cuts: on a CSV file with
//! duplicate timestamps, NaNs, a gap, a single sample back in time and a
//! restarted clock, the rows of `terraind features` (times and feature
//! values) are the windows of `terraind --replay --out x.csv` and of the
//! features in `--replay --out x.mcap`, and `terraind train` trains on
//! exactly those windows. All three run the sample checks in front of the
//! framer (`terrain_dsp::CheckedFeatureStream`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};

use common::*;
use terrain_log::{FeaturesRecord, LogReader, ReadOptions};

/// Rows of a BorealTC run (`time,wx,wy,wz,ax,ay,az`) with a `terrain`
/// column, the first `n`.
fn rows_of(run: &str, n: usize) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(mini().join(run)).unwrap();
    text.lines()
        .skip(1)
        .take(n)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn write_csv(path: &Path, rows: &[Vec<String>], terrain: &str) {
    let mut text = String::from("time,wx,wy,wz,ax,ay,az,terrain\n");
    for r in rows {
        text.push_str(&r.join(","));
        text.push(',');
        text.push_str(terrain);
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

fn shift(row: &mut [String], dt_s: f64) {
    let t: f64 = row[0].parse().unwrap();
    row[0] = format!("{:.2}", t + dt_s);
}

/// 3000 samples of SNOW with every kind of fault the checks handle.
fn faulty_rows() -> Vec<Vec<String>> {
    let mut rows = rows_of("SNOW/imu_01.csv", 3000);
    // Samples 1000.. come 0.5 s late: a gap.
    for r in &mut rows[1000..] {
        shift(r, 0.5);
    }
    // Samples 2200.. restart their clock 20 s earlier: the first 7 are
    // rejected as going back, the 8th becomes the new time base.
    for r in &mut rows[2200..] {
        shift(r, -20.0);
    }
    // A NaN in a used channel (ax), one in an unused one (wx, kept).
    rows[700][4] = "NaN".into();
    rows[1500][1] = "nan".into();
    // One sample 2 s back in time (rejected alone).
    let mut back = rows[1800].clone();
    shift(&mut back, -2.0);
    rows.insert(1801, back);
    // Duplicate timestamps with other values (the second is rejected).
    let mut dup = rows[400].clone();
    dup[6] = "12.5".into();
    rows.insert(401, dup);
    let mut dup = rows[1200].clone();
    dup[5] = "-3.0".into();
    rows.insert(1201, dup);
    rows
}

/// `(start_ns, end_ns)` and the remaining columns from column `skip` on, of
/// a CSV with a header.
fn csv_rows(path: &Path, skip: usize) -> Vec<(u64, u64, Vec<String>)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (
                c[0].parse().unwrap(),
                c[1].parse().unwrap(),
                c[skip..].iter().map(|s| s.to_string()).collect(),
            )
        })
        .collect()
}

fn mcap_features(path: &Path) -> Vec<FeaturesRecord> {
    let reader = LogReader::open(path, &ReadOptions::default()).unwrap();
    let mut cursor = reader.messages_on(&["/terrain/features"]).unwrap();
    let mut out = vec![];
    while let Some(m) = cursor.next_message() {
        out.push(serde_json::from_slice(m.unwrap().data).unwrap());
    }
    out
}

#[test]
fn features_and_train_cut_the_windows_replay_cuts() {
    let dir = scratch("batch-windows");
    let model = model(&dir, "az,ax");
    let faulty: PathBuf = dir.join("faulty.csv");
    write_csv(&faulty, &faulty_rows(), "SNOW");

    // --replay: estimates (CSV) and features (MCAP).
    let est = dir.join("est.csv");
    let log = dir.join("est.mcap");
    for out in [&est, &log] {
        let o = terraind()
            .arg("--replay")
            .arg(&faulty)
            .arg("--model")
            .arg(&model)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        ok(&o);
    }
    // features, with the model's feature options.
    let feat = dir.join("features.csv");
    let o = terraind()
        .args(["features", "--channels", "az,ax", "--input"])
        .arg(&faulty)
        .arg("--out")
        .arg(&feat)
        .output()
        .unwrap();
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    // 2 duplicates, 1 NaN, 1 + 7 back in time rejected; the 8th back is the
    // new time base (counted as back, accepted).
    assert!(
        err.contains(
            "11 of 3003 samples rejected (1 non-finite, 2 duplicate, 9 time backwards, 0 invalid flags)"
        ),
        "{err}"
    );

    let replayed = csv_rows(&est, 2);
    let batch = csv_rows(&feat, 3); // start, end, label, features
    let logged = mcap_features(&log);
    let times = |v: &[(u64, u64, Vec<String>)]| -> Vec<(u64, u64)> {
        v.iter().map(|r| (r.0, r.1)).collect()
    };
    assert_eq!(times(&batch), times(&replayed));
    // The log is read in log-time order, which for a CSV input is sample
    // time, so the windows after the clock restart come first there.
    let mut logged: Vec<(u64, u64, Vec<f64>)> = logged
        .iter()
        .map(|r| {
            let values = r.features.0.iter().map(|(_, v)| *v).collect();
            (r.window_start_ns, r.window_end_ns, values)
        })
        .collect();
    let mut parsed: Vec<(u64, u64, Vec<f64>)> = batch
        .iter()
        .map(|(s, e, v)| (*s, *e, v.iter().map(|x| x.parse().unwrap()).collect()))
        .collect();
    let by_time = |a: &(u64, u64, Vec<f64>), b: &(u64, u64, Vec<f64>)| (a.0, a.1).cmp(&(b.0, b.1));
    logged.sort_by(by_time);
    parsed.sort_by(by_time);
    assert_eq!(parsed, logged);
    // The faults shaped the windows: the duplicates and the single sample
    // back in time were rejected without restarting the framer (the window
    // from 3 s spans the duplicate at 4 s, the one from 18 s the step back);
    // the step over the rejected NaN (2 periods) and the 0.5 s gap restarted
    // it, and so did the new clock.
    let starts: Vec<u64> = batch.iter().map(|r| r.0).collect();
    for s in [3_000_000_000, 11_500_000_000, 17_500_000_000] {
        assert!(starts.contains(&s), "{s}: {starts:?}");
    }
    assert!(starts.contains(&7_010_000_000), "after the NaN: {starts:?}");
    assert!(
        starts.contains(&10_500_000_000),
        "after the gap: {starts:?}"
    );
    assert!(batch.windows(2).any(|w| w[1].0 < w[0].0), "new time base");
    // The clean stream's 29 windows minus those lost to the restarts.
    assert!(batch.len() < 29 && batch.len() >= 20, "{}", batch.len());

    // train: the same windows. Four labelled runs (the faulty one and three
    // clean ones), so that two folds can hold out one run of each class.
    let mut inputs = vec![faulty.clone()];
    for (run, n, terrain) in [
        ("SNOW/imu_08.csv", 2000, "SNOW"),
        ("ICE/imu_03.csv", 3000, "ICE"),
        ("ICE/imu_07.csv", 1800, "ICE"),
    ] {
        let path = dir.join(run.replace('/', "-"));
        write_csv(&path, &rows_of(run, n), terrain);
        inputs.push(path);
    }
    let all = dir.join("all.csv");
    let o = terraind()
        .args(["features", "--channels", "az,ax", "--input"])
        .args(&inputs)
        .arg("--out")
        .arg(&all)
        .output()
        .unwrap();
    ok(&o);
    // start, end, run_id, label, features: the faulty run's rows are `batch`.
    let rows = csv_rows(&all, 2);
    let of_faulty: Vec<(u64, u64)> = rows
        .iter()
        .filter(|r| r.2[0] == "faulty")
        .map(|r| (r.0, r.1))
        .collect();
    assert_eq!(of_faulty, times(&batch));
    let labelled = rows.iter().filter(|r| !r.2[1].is_empty()).count();
    // The clean runs give (n − 128)/100 + 1 windows each: 19 + 29 + 17.
    assert_eq!(labelled, batch.len() + 65);
    let trained = dir.join("two.json");
    let o = train_small("az,ax")
        .args(["--folds", "2", "--input"])
        .args(&inputs)
        .arg("--out")
        .arg(&trained)
        .output()
        .unwrap();
    ok(&o);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trained).unwrap()).unwrap();
    assert_eq!(m["provenance"]["windows"], labelled as u64);
}
