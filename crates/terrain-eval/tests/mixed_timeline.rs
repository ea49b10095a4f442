//! Public-API tests of the mixed-run timeline reader
//! (`terrain_eval::paths::MixedTimeline`): a small CSV written by the test, its
//! segments and dwell lengths driving a natural path, errors that name file,
//! line, column and value, and the real BorealTC file where present.

// Test and bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod path_checks;

use std::path::PathBuf;

use path_checks::{check_natural_segments, three_class_data};
use terrain_eval::paths::{
    DEFAULT_HOP_S, Dwell, LabelledSegment, MixedTimeline, NaturalPathParams, PathError, WindowPool,
    natural_path,
};

/// A unique scratch directory under the system temp dir.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "terrain-eval-paths-{name}-{}-{nanos}",
            std::process::id()
        ));
        if let Err(err) = std::fs::create_dir_all(&dir) {
            panic!("cannot create {}: {err}", dir.display());
        }
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const SMALL_MIXED_CSV: &str = "\
time,curL,curR,velL,velR,terrain
0.0,0.59,0.59,0.0,0.0,
1.0,0.59,0.59,0.1,0.1,FLOORING
2.0,0.59,0.59,0.1,0.1,FLOORING
3.0,0.59,0.59,0.1,0.1,FLOORING
4.0,0.59,0.59,0.1,0.1,ASPHALT
5.0,0.59,0.59,0.1,0.1,ASPHALT
6.0,0.59,0.59,0.0,0.0,
7.0,0.59,0.59,0.2,0.2,SNOW
8.0,0.59,0.59,0.2,0.2,SNOW
9.0,0.59,0.59,0.2,0.2,SNOW
10.0,0.59,0.59,0.2,0.2,SNOW
11.0,0.59,0.59,0.2,0.2,ASPHALT
";

#[test]
fn mixed_timeline_reads_a_small_file_into_segments_and_dwell_lengths() {
    let dir = TempDir::new("mixed");
    let file = dir.0.join("MIXED").join("pro_00.csv");
    std::fs::create_dir_all(file.parent().unwrap()).unwrap();
    std::fs::write(&file, SMALL_MIXED_CSV).unwrap();

    let timeline = MixedTimeline::read_borealtc(&dir.0).unwrap();
    assert_eq!(timeline, MixedTimeline::read(&file).unwrap());
    let want: Vec<LabelledSegment> = [
        ("FLOORING", 1.0, 3.0, 3),
        ("ASPHALT", 4.0, 2.0, 2),
        ("SNOW", 7.0, 4.0, 4),
        ("ASPHALT", 11.0, 1.0, 1),
    ]
    .into_iter()
    .map(|(terrain, start_s, duration_s, samples)| LabelledSegment {
        terrain: terrain.into(),
        start_s,
        duration_s,
        samples,
    })
    .collect();
    assert_eq!(timeline.segments(), want);
    assert_eq!(
        timeline.lengths_in_windows(DEFAULT_HOP_S).unwrap(),
        vec![3, 2, 4, 1]
    );
    // 3 s at a 2 s hop is 1.5 windows, rounded to 2; 1 s rounds to 1 (min 1).
    assert_eq!(timeline.lengths_in_windows(2.0).unwrap(), vec![2, 1, 2, 1]);
    assert!(matches!(
        timeline.lengths_in_windows(0.0),
        Err(PathError::InvalidParameter { field: "hop_s", .. })
    ));

    // The lengths drive a natural path.
    let dwell = timeline.dwell(DEFAULT_HOP_S).unwrap();
    assert_eq!(dwell, Dwell::Segments(vec![3, 2, 4, 1]));
    let data = three_class_data();
    let pool = data.all();
    let view = WindowPool::new(&data.labels, &data.runs, &pool).unwrap();
    let path = natural_path(&view, &NaturalPathParams { dwell, seed: 3 }).unwrap();
    check_natural_segments(&data, &pool, &path, &[3, 2, 4, 1]);
}

#[test]
fn mixed_timeline_errors_name_file_line_column_and_value() {
    let dir = TempDir::new("mixed-errors");
    let write = |name: &str, text: &str| {
        let file = dir.0.join(name);
        std::fs::write(&file, text).unwrap();
        file
    };

    let file = write("no_terrain.csv", "time,curL,curR,velL,velR\n0.0,0,0,0,0\n");
    let err = MixedTimeline::read(&file).unwrap_err();
    assert!(matches!(
        err,
        PathError::MissingColumn {
            column: "terrain",
            ..
        }
    ));
    assert!(err.to_string().contains("no_terrain.csv"), "{err}");

    let file = write(
        "bad_time.csv",
        "time,curL,curR,velL,velR,terrain\n0.0,0,0,0,0,\nx1,0,0,0,0,SNOW\n",
    );
    let err = MixedTimeline::read(&file).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(
        err,
        PathError::NotANumber {
            line: 3,
            column: "time",
            ..
        }
    ));
    assert!(
        msg.contains("bad_time.csv") && msg.contains("line 3") && msg.contains("x1"),
        "{msg}"
    );

    let file = write(
        "backwards.csv",
        "time,curL,curR,velL,velR,terrain\n1.0,0,0,0,0,\n0.5,0,0,0,0,\n",
    );
    let err = MixedTimeline::read(&file).unwrap_err();
    assert!(matches!(
        err,
        PathError::TimeNotIncreasing {
            line: 3,
            previous: 1.0,
            time: 0.5,
            ..
        }
    ));
    assert!(err.to_string().contains("backwards.csv"));

    let missing = dir.0.join("absent.csv");
    assert!(matches!(
        MixedTimeline::read(&missing),
        Err(PathError::Io { .. })
    ));
}

/// The real BorealTC timeline (README: 1151.8 s, 15 labelled segments of 9–84 s,
/// FLOORING first, then ASPHALT/SNOW), from the copy bundled in
/// `data/borealtc-mini` (the same file as the full set's), so it runs on
/// every checkout.
#[test]
fn mixed_timeline_of_the_real_file() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini");
    let timeline = MixedTimeline::read_borealtc(&root).unwrap();
    let segments = timeline.segments();
    assert_eq!(segments.len(), 15);
    assert_eq!(segments[0].terrain, "FLOORING");
    for s in &segments[1..] {
        assert!(s.terrain == "ASPHALT" || s.terrain == "SNOW", "{s:?}");
    }
    for s in segments {
        assert!((9.0..=85.0).contains(&s.duration_s), "{s:?}");
    }
    let lengths = timeline.lengths_in_windows(DEFAULT_HOP_S).unwrap();
    assert_eq!(lengths.len(), 15);
    assert_eq!(lengths[0], 31); // FLOORING from 41.8 s for 31.2 s
    assert_eq!(lengths[1], 84); // the longest, ASPHALT for 84.3 s
}
