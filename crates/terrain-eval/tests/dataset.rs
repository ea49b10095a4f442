//! The data-set readers on the bundled BorealTC subset and on malformed input.

// Test and bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use serde_json::Value;
use terrain_dsp::{Channel, FeatureConfig, FeatureKind};
use terrain_eval::dataset::{DataError, Labels, extract_windows, open, read_borealtc};

fn mini() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("terrain-eval-ds-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bundled_subset_reads_with_runs_and_classes() {
    let data = open(&[mini()]).unwrap();
    assert_eq!(
        data.class_names,
        ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"]
    );
    assert_eq!(data.recordings.len(), 15);
    let windows = extract_windows(&data, &FeatureConfig::default()).unwrap();
    // runs.csv's windows_128_hop100 column, summed by hand: see data/borealtc-mini/README.md.
    assert_eq!(windows.len(), 141 + 65 + 84 + 113 + 100);
    assert_eq!(windows.dim(), 6);
    assert!(
        windows.resets.iter().all(|&r| r == 0),
        "BorealTC has no gaps"
    );
    // ...and no sample the checks reject: every sample is framed.
    for (c, rec) in windows.checks.iter().zip(&data.recordings) {
        assert_eq!(c.rejected(), 0, "{}: {c:?}", rec.run_id);
        assert_eq!(c.accepted, rec.samples.len() as u64);
    }
    // Rows are run-major and every window carries its run's class.
    for (r, rec) in data.recordings.iter().enumerate() {
        let rows = windows.rows_of_run(r as u32);
        assert_eq!(
            rows.len(),
            (rec.samples.len() - 128) / 100 + 1,
            "{}",
            rec.run_id
        );
        let Labels::Constant(c) = rec.labels else {
            panic!("BorealTC labels are per run")
        };
        assert!(rows.clone().all(|i| windows.label[i] == Some(c)));
        let class = &data.class_names[c as usize];
        assert!(rec.run_id.starts_with(class.as_str()));
        assert_eq!(windows.start_ns[rows.start], 0);
        assert_eq!(windows.end_ns[rows.start], 1_270_000_000);
        assert_eq!(windows.start_ns[rows.start + 1], 1_000_000_000);
    }
    assert_eq!(windows.labels().unwrap().len(), windows.len());
}

#[test]
fn csv_reading_and_framing_agree_with_numpy_golden_values() {
    let fx: Value =
        serde_json::from_str(include_str!("../../terrain-dsp/tests/fixtures/golden.json")).unwrap();
    let data = read_borealtc(&mini()).unwrap();
    let config = FeatureConfig {
        channels: vec![Channel::Az, Channel::Ax, Channel::Gz],
        features: FeatureKind::Das,
        ..FeatureConfig::default()
    };
    let set = extract_windows(&data, &config).unwrap();
    let mut checked = 0;
    for w in fx["windows"].as_array().unwrap() {
        let run = data
            .recordings
            .iter()
            .position(|r| r.run_id == w["run_id"].as_str().unwrap())
            .unwrap();
        let row = set.rows_of_run(run as u32).start + w["window"].as_u64().unwrap() as usize;
        let ch = ["az", "ax", "gz"]
            .iter()
            .position(|c| *c == w["channel"].as_str().unwrap())
            .unwrap();
        let got = &set.row(row)[ch * 64..(ch + 1) * 64];
        let samples: Vec<f64> = w["samples"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let floor = terrain_dsp::oracle::dft_tolerance(&samples);
        for (g, e) in got.iter().zip(w["das"].as_array().unwrap()) {
            let e = e.as_f64().unwrap();
            assert!((g - e).abs() <= (1e-9 * e.abs()).max(floor), "{g} vs {e}");
        }
        checked += 1;
    }
    assert!(checked >= 30);
}

#[test]
fn csv_files_with_label_columns_give_majority_window_labels() {
    let dir = temp_dir("labels");
    let mut text = String::from("time,ax,ay,az,gx,gy,gz,terrain\n");
    for i in 0..300 {
        let label = if i < 170 { "grass" } else { "asphalt" };
        let z = 9.81 + ((i as f64) * 0.37).sin();
        text.push_str(&format!("{},0.1,0.2,{z},0,0,0,{label}\n", i as f64 * 0.01));
    }
    let a = dir.join("drive_a.csv");
    std::fs::write(&a, &text).unwrap();
    let b = dir.join("drive_b.csv");
    std::fs::write(&b, text.replace("grass", "snow")).unwrap();
    let data = open(&[a, b]).unwrap();
    assert_eq!(data.class_names, ["asphalt", "grass", "snow"]);
    let set = extract_windows(&data, &FeatureConfig::default()).unwrap();
    assert_eq!(set.run_ids, ["drive_a", "drive_b"]);
    // Windows start at samples 0 and 100: 128 and 70 of their samples are grass.
    // The third would start at 200 and needs 328 samples.
    assert_eq!(set.len(), 4);
    assert_eq!(set.label, [Some(1), Some(1), Some(2), Some(2)]);
}

#[test]
fn accel_only_csv_rejects_gyro_channels_by_name() {
    let dir = temp_dir("nogyro");
    let p = dir.join("accel.csv");
    let rows: String = (0..200)
        .map(|i| format!("{},0,0,9.8\n", i as f64 * 0.01))
        .collect();
    std::fs::write(&p, format!("t,ax,ay,az\n{rows}")).unwrap();
    let data = open(std::slice::from_ref(&p)).unwrap();
    assert!(extract_windows(&data, &FeatureConfig::default()).is_ok());
    let config = FeatureConfig {
        channels: vec![Channel::Az, Channel::Gz],
        ..FeatureConfig::default()
    };
    let e = extract_windows(&data, &config).unwrap_err().to_string();
    assert!(e.contains("accel.csv") && e.contains("gz"), "{e}");
}

#[test]
fn broken_borealtc_folders_are_named() {
    let dir = temp_dir("broken");
    std::fs::write(dir.join("runs.csv"), "run_id,imu_file\nA/00,A/imu_00.csv\n").unwrap();
    let e = open(std::slice::from_ref(&dir)).unwrap_err();
    assert!(matches!(e, DataError::MissingColumn { .. }), "{e}");
    assert!(e.to_string().contains("terrain"), "{e}");

    std::fs::write(
        dir.join("runs.csv"),
        "run_id,terrain,imu_file\nA/00,A,A/imu_00.csv\n",
    )
    .unwrap();
    let e = open(std::slice::from_ref(&dir)).unwrap_err().to_string();
    assert!(e.contains("imu_00.csv"), "{e}");

    std::fs::create_dir_all(dir.join("A")).unwrap();
    std::fs::write(
        dir.join("A/imu_00.csv"),
        "time,wx,wy,wz,ax,ay,az\n0.0,0,0,0,0,0,oops\n",
    )
    .unwrap();
    let e = open(std::slice::from_ref(&dir)).unwrap_err().to_string();
    assert!(
        e.contains("imu_00.csv:2") && e.contains("column az") && e.contains("oops"),
        "{e}"
    );

    std::fs::write(
        dir.join("runs.csv"),
        "run_id,terrain,imu_file\nA/00,A,A/imu_00.csv\nA/00,A,A/imu_00.csv\n",
    )
    .unwrap();
    let e = open(std::slice::from_ref(&dir)).unwrap_err().to_string();
    assert!(
        e.contains("runs.csv:3") && e.contains("appears twice"),
        "{e}"
    );

    let plain = temp_dir("plain");
    let e = open(&[plain]).unwrap_err().to_string();
    assert!(e.contains("runs.csv"), "{e}");
    let e = open(&[]).unwrap_err().to_string();
    assert!(e.contains("no input"), "{e}");
}

// Issue #15 row 6: `runs.csv` as an endless line (`/dev/zero`) or with a line
// longer than the limit is an error naming it, not an abort on memory. A
// device is refused before it is opened (`terrain_eval::input_file`); a
// regular file of one over-long line stands in for the endless one.
#[cfg(unix)]
#[test]
fn an_endless_run_index_is_an_error() {
    use terrain_eval::dataset::read_run_index;
    use terrain_eval::limits::MAX_LINE_BYTES;
    let dir = temp_dir("zero");
    std::os::unix::fs::symlink("/dev/zero", dir.join("runs.csv")).unwrap();
    let e = read_run_index(&dir).unwrap_err().to_string();
    assert!(
        e.contains("runs.csv") && e.contains("not a regular file"),
        "{e}"
    );
    std::fs::remove_file(dir.join("runs.csv")).unwrap();
    std::fs::write(dir.join("runs.csv"), vec![b'a'; MAX_LINE_BYTES + 10]).unwrap();
    let e = read_run_index(&dir).unwrap_err();
    assert!(
        matches!(
            e,
            DataError::LineTooLong {
                line: 1,
                limit: MAX_LINE_BYTES,
                ..
            }
        ),
        "{e}"
    );
    std::fs::remove_file(dir.join("runs.csv")).unwrap();
    let long = format!(
        "run_id,terrain,imu_file\nA/00,A,{}\n",
        "a".repeat(MAX_LINE_BYTES)
    );
    std::fs::write(dir.join("runs.csv"), long).unwrap();
    let e = read_run_index(&dir).unwrap_err().to_string();
    assert!(e.contains("runs.csv:2") && e.contains("longer than"), "{e}");
}

#[test]
fn bundled_runs_carry_their_wheel_data() {
    let data = open(&[mini()]).unwrap();
    // runs.csv's `pro_samples` column (8th) counts each run's wheel rows.
    let index = std::fs::read_to_string(mini().join("runs.csv")).unwrap();
    let counts: Vec<usize> = index
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(7).unwrap().parse().unwrap())
        .collect();
    for (rec, &n) in data.recordings.iter().zip(&counts) {
        assert_eq!(rec.wheel.len(), n, "{}", rec.run_id);
        let (first, last) = (
            rec.wheel[0].timestamp_ns,
            rec.wheel.last().unwrap().timestamp_ns,
        );
        assert!(first <= rec.samples.last().unwrap().timestamp_ns && last >= first);
        assert!(rec.wheel.iter().all(|w| w.complete() && w.n_wheels == 2));
    }
    // ASPHALT/pro_00.csv row 2: `0.15384615384615385,10.18,2.04,0.236…,0.236…`.
    let w = data.recordings[0].wheel[1];
    assert_eq!(w.timestamp_ns, 153_846_154);
    assert_eq!(w.efforts(), [10.18, 2.04]);
}

/// A BorealTC folder of one run, its wheel file given as `pro`.
fn one_run(name: &str, pro: Option<&str>) -> PathBuf {
    let dir = temp_dir(name);
    std::fs::create_dir_all(dir.join("A")).unwrap();
    let imu: String = (0..300)
        .map(|i| {
            format!(
                "{},0,0,0,0.1,0.2,{}\n",
                i as f64 * 0.01,
                9.8 + (i as f64).sin()
            )
        })
        .collect();
    std::fs::write(
        dir.join("A/imu_00.csv"),
        format!("time,wx,wy,wz,ax,ay,az\n{imu}"),
    )
    .unwrap();
    let index = match pro {
        Some(text) => {
            std::fs::write(dir.join("A/pro_00.csv"), text).unwrap();
            "run_id,terrain,imu_file,pro_file\nA/00,A,A/imu_00.csv,A/pro_00.csv\n"
        }
        None => "run_id,terrain,imu_file\nA/00,A,A/imu_00.csv\n",
    };
    std::fs::write(dir.join("runs.csv"), index).unwrap();
    dir
}

#[test]
fn wheel_files_bad_input_is_named() {
    let head = "time,curL,curR,velL,velR\n";
    let imu_only = read_borealtc(&one_run("nopro", None)).unwrap();
    assert!(
        imu_only.recordings[0].wheel.is_empty(),
        "no pro_file column: IMU only"
    );
    let ok = read_borealtc(&one_run(
        "pro",
        Some(&format!("{head}0,1,2,0.1,0.1\n0.5,1,2,0.1,0.1\n")),
    ))
    .unwrap();
    assert_eq!(ok.recordings[0].wheel.len(), 2);
    for (name, text, want) in [
        (
            "nan",
            format!("{head}0,1,2,0.1,0.1\n0.15,1,nan,0.1,0.1\n"),
            "pro_00.csv:3: column curR: value \"nan\" is not finite",
        ),
        (
            "back",
            format!("{head}0,1,2,0.1,0.1\n0.3,1,2,0.1,0.1\n0.15,1,2,0.1,0.1\n"),
            "pro_00.csv:4: column time: time 0.15 s does not increase",
        ),
        (
            "gap",
            format!("{head}0,1,2,0.1,0.1\n2.5,1,2,0.1,0.1\n"),
            "pro_00.csv:3: column time: value \"2.5\" is more than 1 s after",
        ),
        (
            "clock",
            format!("{head}1700000000,1,2,0.1,0.1\n1700000000.2,1,2,0.1,0.1\n"),
            "does not overlap the IMU's 0.000 s to 2.990 s",
        ),
    ] {
        let e = read_borealtc(&one_run(name, Some(&text)))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{name}: {e}");
    }
}

#[test]
fn a_generic_csv_takes_the_wheel_file_beside_it() {
    let dir = temp_dir("sibling");
    let imu: String = (0..300)
        .map(|i| format!("{},0.1,0.2,{}\n", i as f64 * 0.01, 9.8 + (i as f64).sin()))
        .collect();
    std::fs::write(dir.join("drive.csv"), format!("t,ax,ay,az\n{imu}")).unwrap();
    std::fs::write(dir.join("plain.csv"), format!("t,ax,ay,az\n{imu}")).unwrap();
    std::fs::write(
        dir.join("drive.wheel.csv"),
        "t,vel_l,vel_r,effort_l,effort_r\n0.5,0.2,0.3,4,5\n",
    )
    .unwrap();
    let data = open(&[dir.join("drive.csv"), dir.join("plain.csv")]).unwrap();
    assert_eq!(data.recordings[0].wheel.len(), 1);
    assert_eq!(data.recordings[0].wheel[0].efforts(), [4.0, 5.0]);
    assert!(data.recordings[1].wheel.is_empty());
}

#[test]
fn wheel_features_are_windowed_from_the_runs_wheel_data() {
    let data = open(&[mini()]).unwrap();
    let config = FeatureConfig {
        channels: Channel::SIX_AXES.to_vec(),
        wheel: Some(terrain_dsp::WheelFeatureParams::default()),
        ..FeatureConfig::default()
    };
    let set = extract_windows(&data, &config).unwrap();
    let imu = extract_windows(
        &data,
        &FeatureConfig {
            wheel: None,
            ..config.clone()
        },
    )
    .unwrap();
    assert_eq!((set.dim(), set.len()), (44, imu.len()));
    assert_eq!(set.columns[36], "wheel.cur_l");
    for i in (0..set.len()).step_by(37) {
        let (row, plain) = (set.row(i), imu.row(i));
        assert_eq!(&row[..36], plain, "the IMU columns are unchanged");
        // wheel.speed by hand: mean |velL + velR| of the run's readings in
        // the window's time span.
        let rec = &data.recordings[set.run[i] as usize];
        let span = set.start_ns[i]..=set.end_ns[i];
        let inside: Vec<f64> = rec
            .wheel
            .iter()
            .filter(|w| span.contains(&w.timestamp_ns))
            .map(|w| (w.velocity[0] + w.velocity[1]).abs())
            .collect();
        assert!(inside.len() >= 7, "≈ 6.5 Hz over 1.27 s: {}", inside.len());
        let speed = inside.iter().sum::<f64>() / inside.len() as f64;
        assert!(
            (row[42] - speed).abs() < 1e-12,
            "window {i}: {} vs {speed}",
            row[42]
        );
    }
    // Wheel alone: no IMU column kept.
    let alone = FeatureConfig {
        columns: Some(vec![]),
        ..config.clone()
    };
    let w = extract_windows(&data, &alone).unwrap();
    assert_eq!(w.dim(), 8);
    assert_eq!(w.row(5), &set.row(5)[36..]);
    // Data without wheel readings is refused, naming the file and the reason.
    let mut bare = data.clone();
    bare.recordings[2].wheel.clear();
    let e = extract_windows(&bare, &config).unwrap_err();
    assert!(matches!(e, DataError::NoWheelData { .. }), "{e}");
    let e = e.to_string();
    assert!(
        e.contains("imu_06.csv") && e.contains("no wheel-service data"),
        "{e}"
    );
}
