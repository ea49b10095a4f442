//! Cross-crate checks on real data: the batch window set of terrain-eval is
//! exactly what the streaming feature path of terrain-dsp computes sample by
//! sample, run by run, for every feature kind.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use terrain_dsp::{Channel, FeatureConfig, FeatureKind, FeatureStream};
use terrain_eval::dataset::{extract_windows, open};
use terrain_tests::bundled_borealtc;

#[test]
fn batch_windows_equal_the_streaming_path_on_real_runs() {
    let data = open(&[bundled_borealtc()]).unwrap();
    for kind in [
        FeatureKind::Das,
        FeatureKind::Lb,
        FeatureKind::Ld,
        FeatureKind::Le(8),
    ] {
        let config = FeatureConfig {
            channels: vec![Channel::Az, Channel::Gx, Channel::Amag],
            features: kind,
            ..FeatureConfig::default()
        };
        let set = extract_windows(&data, &config).unwrap();
        let mut row = 0;
        for rec in &data.recordings {
            let mut stream = FeatureStream::new(config.clone()).unwrap();
            for s in &rec.samples {
                if stream.push(s).unwrap().window_ready {
                    assert_eq!(set.row(row), stream.features(), "{kind} {}", rec.run_id);
                    assert_eq!(set.start_ns[row], stream.framer().window_start_ns());
                    assert_eq!(set.run_ids[set.run[row] as usize], rec.run_id);
                    row += 1;
                }
            }
        }
        assert_eq!(row, set.len(), "{kind}: every window accounted for");
    }
}

#[test]
fn a_run_cut_in_two_files_never_frames_across_the_cut() {
    let data = open(&[bundled_borealtc()]).unwrap();
    let rec = &data.recordings[0];
    let dir = std::env::temp_dir().join(format!("terrain-tests-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, samples: &[terrain_dsp::ImuReading]| {
        let mut text = String::from("time,ax,ay,az,gx,gy,gz\n");
        for s in samples {
            text.push_str(&format!(
                "{},{},{},{},{},{},{}\n",
                s.timestamp_ns as f64 / 1e9,
                s.accel[0],
                s.accel[1],
                s.accel[2],
                s.gyro[0],
                s.gyro[1],
                s.gyro[2]
            ));
        }
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let cut = 1000 + 50;
    let a = write("part_a.csv", &rec.samples[..cut]);
    let b = write("part_b.csv", &rec.samples[cut..]);
    let whole = open(&[write("whole.csv", &rec.samples)]).unwrap();
    let parts = open(&[a, b]).unwrap();
    let config = FeatureConfig::default();
    let w = extract_windows(&whole, &config).unwrap();
    let p = extract_windows(&parts, &config).unwrap();
    let n = rec.samples.len();
    assert_eq!(w.len(), (n - 128) / 100 + 1);
    assert_eq!(p.len(), (cut - 128) / 100 + 1 + (n - cut - 128) / 100 + 1);
    // The first part's windows are the whole file's first windows.
    let first = p.rows_of_run(0);
    for i in first.clone() {
        assert_eq!(p.row(i), w.row(i));
    }
    // The second part starts its own clock of windows at its first sample.
    assert_eq!(p.start_ns[first.end], rec.samples[cut].timestamp_ns);
}
