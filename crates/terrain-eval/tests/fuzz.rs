//! Bounded fuzzing of the data readers (issue 15 item 5): the generic IMU
//! CSV (with and without a label column), the BorealTC layout (`runs.csv`
//! and its run files) and the wheel-service label timeline
//! (`MIXED/pro_00.csv`). Seeds are cut from the bundled
//! `data/borealtc-mini`; each case is mutated by `terrain_fuzz` (values
//! replaced by NaN, 1e400, 2⁶⁴, empty cells and quotes; lines dropped,
//! repeated, swapped, cut or made very long; sometimes raw byte damage). The
//! property: reading, and cutting windows from what was read through the
//! engine's `CheckedFeatureStream`, ends in a value or an error, never a
//! panic. A failing case prints its seed; replay it with
//! `terrain_fuzz::mutate_text(seed_text, seed, max_len)`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use proptest::prelude::*;
use terrain_dsp::{Channel, FeatureConfig};
use terrain_eval::dataset::{FaultyRows, extract_windows, open_with, read_borealtc_with};
use terrain_eval::paths::MixedTimeline;

const CASES: u32 = 400;
const MAX_LEN: usize = 4 << 20;

fn mini() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini")
}

/// The first `lines` lines of a bundled file.
fn head(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out: String = text.lines().take(lines).collect::<Vec<_>>().join("\n");
    out.push('\n');
    out
}

/// Seed CSVs: a BorealTC IMU file (time in s, gyro first) and the same with
/// a label column that changes half way.
fn csv_seeds() -> &'static [String; 2] {
    static SEEDS: OnceLock<[String; 2]> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let plain = head(&mini().join("ASPHALT/imu_00.csv"), 400);
        let mut labelled = String::new();
        for (i, line) in plain.lines().enumerate() {
            let label = match i {
                0 => "terrain",
                i if i < 200 => "ASPHALT",
                _ => "SNOW",
            };
            labelled.push_str(&format!("{line},{label}\n"));
        }
        [plain, labelled]
    })
}

fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("terrain-eval-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    })
}

/// Six axes with gyro, the configuration that reads the most columns.
fn six_axes() -> FeatureConfig {
    FeatureConfig {
        channels: vec![
            Channel::Ax,
            Channel::Ay,
            Channel::Az,
            Channel::Gx,
            Channel::Gy,
            Channel::Gz,
        ],
        ..FeatureConfig::default()
    }
}

/// What `features`, `train` and `--replay` do with an input: read it, then
/// cut windows through the sample checks.
fn read_and_cut(inputs: &[PathBuf]) {
    for faulty in [FaultyRows::Refuse, FaultyRows::Keep] {
        if let Ok(data) = open_with(inputs, faulty) {
            let _ = extract_windows(&data, &FeatureConfig::default());
            let _ = extract_windows(&data, &six_axes());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: CASES, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_imu_csv_never_panics(which in 0usize..2, seed in any::<u64>()) {
        let path = scratch().join(format!("imu-{which}.csv"));
        std::fs::write(&path, terrain_fuzz::mutate_text(&csv_seeds()[which], seed, MAX_LEN)).unwrap();
        read_and_cut(&[path]);
    }

    /// A BorealTC folder whose `runs.csv` or one run file is mutated.
    #[test]
    fn mutated_borealtc_layout_never_panics(seed in any::<u64>(), target in 0usize..3) {
        let (index, imu_a) = layout_seeds();
        let pro = head(&mini().join("ASPHALT/pro_00.csv"), 40);
        let mutate = |t: &str, i| if target == i {
            terrain_fuzz::mutate_text(t, seed, MAX_LEN)
        } else {
            t.as_bytes().to_vec()
        };
        let dir = write_layout("borealtc", &mutate(&index, 0), &mutate(&imu_a, 1));
        // The wheel file of the first run: mutated too (target 2).
        std::fs::write(dir.join("ASPHALT/pro_00.csv"), mutate(&pro, 2)).unwrap();
        if let Ok(data) = read_borealtc_with(&dir, FaultyRows::Keep) {
            let _ = extract_windows(&data, &six_axes());
        }
        read_and_cut(&[dir]);
    }

    /// The label timeline of the mixed run (wheel-service CSV).
    #[test]
    fn mutated_mixed_timeline_never_panics(seed in any::<u64>()) {
        let seed_text = head(&mini().join("MIXED/pro_00.csv"), 300);
        let bytes = terrain_fuzz::mutate_text(&seed_text, seed, MAX_LEN);
        if let Ok(t) = MixedTimeline::from_reader(bytes.as_slice(), Path::new("pro_00.csv")) {
            let _ = t.lengths_in_windows(1.0);
            let _ = t.dwell(1.0);
        }
    }
}

/// `runs.csv` with two runs (ASPHALT/00, SNOW/01) and the first run file,
/// both cut from the bundled set.
fn layout_seeds() -> (String, String) {
    let runs = head(&mini().join("runs.csv"), 14);
    let lines: Vec<&str> = runs.lines().collect();
    let index = format!("{}\n{}\n{}\n", lines[0], lines[1], lines[13]);
    (index, head(&mini().join("ASPHALT/imu_00.csv"), 300))
}

/// Writes a two-run BorealTC folder and returns it.
fn write_layout(name: &str, index: &[u8], imu_a: &[u8]) -> PathBuf {
    // One folder per test: the tests of this file run in parallel threads.
    let dir = scratch().join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("ASPHALT")).unwrap();
    std::fs::create_dir_all(dir.join("SNOW")).unwrap();
    std::fs::write(dir.join("runs.csv"), index).unwrap();
    std::fs::write(dir.join("ASPHALT/imu_00.csv"), imu_a).unwrap();
    std::fs::write(
        dir.join("SNOW/imu_01.csv"),
        head(&mini().join("SNOW/imu_01.csv"), 300),
    )
    .unwrap();
    dir
}

/// The unmutated seeds read and give windows, so the properties above start
/// from inputs that reach the feature code.
#[test]
fn seeds_read() {
    for (i, text) in csv_seeds().iter().enumerate() {
        let path = scratch().join(format!("seed-{i}.csv"));
        std::fs::write(&path, text).unwrap();
        let data = open_with(&[path], FaultyRows::Refuse).unwrap();
        assert!(extract_windows(&data, &six_axes()).unwrap().len() >= 3);
    }
    let (index, imu_a) = layout_seeds();
    let dir = write_layout("borealtc-seed", index.as_bytes(), imu_a.as_bytes());
    let data = read_borealtc_with(&dir, FaultyRows::Refuse).unwrap();
    assert_eq!(data.recordings.len(), 2);
    assert!(
        data.recordings.iter().all(|r| r.wheel.is_empty()),
        "no pro file in the folder: IMU only"
    );
    std::fs::write(
        dir.join("ASPHALT/pro_00.csv"),
        head(&mini().join("ASPHALT/pro_00.csv"), 40),
    )
    .unwrap();
    let data = read_borealtc_with(&dir, FaultyRows::Refuse).unwrap();
    assert_eq!(data.recordings[0].wheel.len(), 39);
    assert!(extract_windows(&data, &six_axes()).unwrap().len() >= 4);
}

/// The mutations reach the readers' error paths (a fuzz test whose every
/// case parses tests nothing).
#[test]
fn mutations_reach_errors() {
    let path = scratch().join("reach.csv");
    let mut errors = 0;
    for seed in 0..100u64 {
        std::fs::write(
            &path,
            terrain_fuzz::mutate_text(&csv_seeds()[0], seed, MAX_LEN),
        )
        .unwrap();
        errors += usize::from(open_with(std::slice::from_ref(&path), FaultyRows::Refuse).is_err());
    }
    assert!(
        errors > 25,
        "only {errors} of 100 mutated CSV files were refused"
    );
}
