//! Damaged and hostile input: truncated files, a writer killed mid-write,
//! wrong schemas, oversized records, corrupt bytes, short CDR. Each gives a
//! clear error (or, where asked, the complete part), never a panic.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::*;
use terrain_log::{
    EstimateRecord, IMU_SCHEMA_NAME, IMU_SCHEMA_TEXT, IMU_TOPIC, LabelRecord, LogError, LogReader,
    LogWriter, LogWriterParams, ReadOptions,
};

fn lenient() -> ReadOptions {
    ReadOptions {
        allow_truncated: true,
        ..ReadOptions::default()
    }
}

fn small_chunks(dir: &Path) -> LogWriterParams {
    LogWriterParams {
        dir: dir.to_path_buf(),
        chunk_bytes: 4 << 10,
        ..LogWriterParams::default()
    }
}

fn imu_times(log: &LogReader) -> Vec<u64> {
    log.imu(None)
        .unwrap()
        .map(|r| r.unwrap().timestamp_ns)
        .collect()
}

fn write_cut(src: &[u8], dir: &Path, cut: usize) -> PathBuf {
    let path = dir.join(format!("cut-{cut}.mcap"));
    std::fs::write(&path, &src[..cut]).unwrap();
    path
}

#[test]
fn truncated_files_read_up_to_the_last_complete_chunk() {
    let dir = scratch("truncated");
    let full_path = write_drive(small_chunks(&dir), 2000).remove(0);
    let bytes = std::fs::read(&full_path).unwrap();
    let all = imu_times(&LogReader::open(&full_path, &ReadOptions::default()).unwrap());
    assert_eq!(all.len(), 2000);
    python_validates(&full_path);
    let len = bytes.len();
    let mut cuts: Vec<usize> = vec![
        0,
        3,
        8,
        9,
        30,
        200,
        len / 7,
        len / 3,
        len / 2,
        2 * len / 3,
        len - 200,
        len - 38,
        len - 37,
        len - 1,
    ];
    cuts.extend((1..40).map(|k| k * len / 40));
    cuts.sort_unstable();
    let mut previous = 0;
    for cut in cuts {
        let path = write_cut(&bytes, &dir, cut);
        // Strict: a clear error naming file and offset.
        match LogReader::open(&path, &ReadOptions::default()) {
            Err(e @ LogError::Truncated { .. }) => {
                let text = e.to_string();
                assert!(
                    text.contains(&path.display().to_string()) && text.contains("truncated"),
                    "{text}"
                );
            }
            Err(LogError::NotMcap { .. }) if cut == 0 => {}
            other => panic!("cut at {cut}: expected Truncated, got {other:?}"),
        }
        if cut == 0 {
            continue;
        }
        // Lenient: a prefix of the messages, growing with the cut.
        let log =
            LogReader::open(&path, &lenient()).unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
        let got = match log.imu_channel(None) {
            Ok(_) => imu_times(&log),
            Err(LogError::NoImuTopic { .. }) => Vec::new(), // cut before the first chunk
            Err(e) => panic!("cut at {cut}: {e}"),
        };
        assert_eq!(got, all[..got.len()], "cut at {cut}: not a prefix");
        assert!(
            got.len() >= previous,
            "cut at {cut}: fewer messages than a shorter cut"
        );
        previous = got.len();
        if cut >= len - 200 {
            assert_eq!(got.len(), 2000, "cut at {cut} is past the data section");
        }
    }
    assert!(previous == 2000);
}

/// The writer of `killed_writer_leaves_a_readable_file`, flushing every 100
/// samples and saying so. As that test's child (`TERRAIN_LOG_CHILD_DIR` set)
/// it writes until killed; as a test of its own it writes 2000 samples and
/// checks, with the file still open, that every flushed sample reads back.
#[test]
fn child_writer_until_killed() {
    let child_dir = std::env::var_os("TERRAIN_LOG_CHILD_DIR");
    let own = child_dir.is_none();
    let dir = child_dir.map_or_else(|| scratch("flushed-open"), PathBuf::from);
    let mut log = LogWriter::create(LogWriterParams {
        dir,
        ..LogWriterParams::default()
    })
    .unwrap();
    let file = log.current_path().unwrap().to_path_buf();
    println!("file {}", file.display());
    let samples = if own { 2000 } else { u64::MAX };
    for i in 0..samples {
        let (t, a, g) = reading(i);
        log.write_imu_reading(t, a, g).unwrap();
        if i % 100 == 99 {
            log.flush().unwrap();
            println!("flushed {}", i + 1);
        }
        if i.is_multiple_of(10) {
            let e = estimate(i / 10);
            log.write_record(e.window_end_ns, &e).unwrap();
        }
    }
    // Only reached as a test of its own: the writer is still open.
    let got = imu_times(&LogReader::open(&file, &lenient()).unwrap());
    assert_eq!(got.len(), 2000, "every flushed sample reads back");
    assert_eq!(
        got,
        (0..got.len() as u64)
            .map(|i| reading(i).0)
            .collect::<Vec<_>>()
    );
    drop(log);
}

#[test]
fn killed_writer_leaves_a_readable_file() {
    require_python_packages();
    let dir = scratch("killed");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_writer_until_killed",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("TERRAIN_LOG_CHILD_DIR", &dir)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut file = None;
    let mut flushed = 0u64;
    for line in lines.by_ref() {
        let line = line.unwrap();
        // The harness prints "test … ... " on the same line before ours.
        if let Some(at) = line.find("file /") {
            file = Some(PathBuf::from(&line[at + 5..]));
        }
        if let Some(n) = line.strip_prefix("flushed ") {
            flushed = n.parse().unwrap();
            if flushed >= 3000 {
                break;
            }
        }
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let file = file.expect("the child names its file");
    assert!(flushed >= 3000, "child stopped early");

    match LogReader::open(&file, &ReadOptions::default()) {
        Err(LogError::Truncated { .. }) => {}
        other => panic!("expected Truncated, got {other:?}"),
    }
    let log = LogReader::open(&file, &lenient()).unwrap();
    let got = imu_times(&log);
    assert!(
        got.len() as u64 >= flushed,
        "{} messages read, {flushed} were flushed",
        got.len()
    );
    assert_eq!(
        got,
        (0..got.len() as u64)
            .map(|i| reading(i).0)
            .collect::<Vec<_>>()
    );
    let estimates: Vec<_> = log
        .records::<EstimateRecord>()
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert!(estimates.len() as u64 >= flushed / 10);

    // The independent reader reads the same complete chunks, then stops at the cut.
    let py = python_read(&file, "partial");
    let py_imu = py["imu"][IMU_TOPIC].as_array().unwrap();
    assert!(
        py_imu.len() as u64 >= flushed,
        "Python read {} of {flushed} flushed messages",
        py_imu.len()
    );
    assert!(
        py_imu.len() <= got.len() + 1000,
        "Python read more than a chunk past us"
    );
    assert!(
        !py["error"].is_null(),
        "the file has no end, Python must notice"
    );
}

#[test]
fn wrong_schema_is_named() {
    let dir = scratch("wrong-schema");
    let path = write_drive(small_chunks(&dir), 300).remove(0);
    python_validates(&path);
    let log = LogReader::open(&path, &ReadOptions::default()).unwrap();
    let err = log.imu(Some("/terrain/estimate")).err().unwrap();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: topic /terrain/estimate has schema \"terrain.Estimate.v1\" (\"jsonschema\") with message encoding \"json\"; \
             expected schema \"sensor_msgs/msg/Imu\" with message encoding \"cdr\"",
            path.display()
        )
    );
    assert!(matches!(
        log.json::<serde_json::Value>(IMU_TOPIC),
        Err(LogError::WrongSchema { .. })
    ));
    assert!(matches!(
        log.json::<serde_json::Value>("/nope"),
        Err(LogError::TopicNotFound { .. })
    ));
    // A JSON channel parsed as the wrong record: the message is named.
    let err = log
        .json::<LabelRecord>("/terrain/estimate")
        .unwrap()
        .next()
        .unwrap()
        .unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, LogError::Json { .. })
            && text.contains("/terrain/estimate")
            && text.contains("chunk at file offset"),
        "{text}"
    );
}

#[test]
fn a_file_without_an_imu_channel_says_so() {
    let dir = scratch("no-imu");
    let path = dir.join("json-only.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&path).unwrap(),
    ))
    .unwrap();
    let s = w
        .add_schema("terrain.Label.v1", "jsonschema", b"{}")
        .unwrap();
    let c = w
        .add_channel(s, "/terrain/label", "json", &BTreeMap::new())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: c,
        sequence: 0,
        log_time: 5,
        publish_time: 5,
    };
    w.write_to_known_channel(&header, br#"{"start_ns":5,"label":"grass"}"#)
        .unwrap();
    w.finish().unwrap();
    drop(w);
    python_validates(&path);
    let log = LogReader::open(&path, &ReadOptions::default()).unwrap();
    let err = log.imu_channel(None).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: no topic with schema sensor_msgs/msg/Imu (topics: /terrain/label (terrain.Label.v1))",
            path.display()
        )
    );
    let labels: Vec<_> = log
        .records::<LabelRecord>()
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(
        labels,
        [(
            5,
            LabelRecord {
                start_ns: 5,
                end_ns: None,
                label: "grass".into()
            }
        )]
    );
}

#[test]
fn oversized_records_are_refused_before_allocation() {
    let dir = scratch("oversized");
    let mut log = LogWriter::create(small_chunks(&dir)).unwrap();
    let (t, a, g) = reading(0);
    log.write_imu_reading(t, a, g).unwrap();
    let big = LabelRecord {
        start_ns: t,
        end_ns: None,
        label: "x".repeat(200_000),
    };
    log.write_record(t, &big).unwrap();
    let path = log.finish().unwrap().remove(0);
    python_validates(&path);
    let limit = ReadOptions {
        max_record_bytes: 64 << 10,
        ..ReadOptions::default()
    };
    let err = LogReader::open(&path, &limit).unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, LogError::RecordTooLarge { limit: 65536, .. }),
        "{err:?}"
    );
    assert!(
        text.contains("file offset") && text.contains("over the limit of 65536 bytes"),
        "{text}"
    );
    // With room for it, the same file reads.
    let log = LogReader::open(&path, &ReadOptions::default()).unwrap();
    let labels: Vec<_> = log
        .records::<LabelRecord>()
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(labels[0].1.label.len(), 200_000);
}

/// Writes a file whose IMU channel carries one good and one short message.
fn file_with_short_cdr(path: &Path) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let s = w
        .add_schema(IMU_SCHEMA_NAME, "ros2msg", IMU_SCHEMA_TEXT.as_bytes())
        .unwrap();
    let c = w
        .add_channel(s, IMU_TOPIC, "cdr", &BTreeMap::new())
        .unwrap();
    let mut good = Vec::new();
    let (t, a, g) = reading(0);
    let stamp = terrain_log::cdr::Time::from_ns(t).unwrap();
    terrain_log::cdr::encode_imu(
        &terrain_log::cdr::Imu::from_reading(stamp, "imu", a, g),
        &mut good,
    );
    let h = |seq, log_time| mcap::records::MessageHeader {
        channel_id: c,
        sequence: seq,
        log_time,
        publish_time: log_time,
    };
    w.write_to_known_channel(&h(0, t), &good).unwrap();
    w.write_to_known_channel(&h(1, t + 1), &good[..100])
        .unwrap();
    w.finish().unwrap();
}

#[test]
fn short_cdr_names_topic_offset_and_lengths() {
    let dir = scratch("short-cdr");
    let path = dir.join("short.mcap");
    file_with_short_cdr(&path);
    let log = LogReader::open(&path, &ReadOptions::default()).unwrap();
    let mut imu = log.imu(None).unwrap();
    assert!(imu.next().unwrap().is_ok());
    let err = imu.next().unwrap().unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, LogError::Cdr { .. }), "{err:?}");
    assert!(
        text.contains(&format!("{}: topic /imu/data, record at byte", path.display()))
            && text.contains("of the chunk at file offset")
            && text.contains("CDR message too short: orientation_covariance needs bytes 100..108, message has 100"),
        "{text}"
    );
    assert!(
        imu.next().is_none(),
        "a bad message does not end the stream; this was the last"
    );
    // The independent reader: CRCs fine, and it fails to decode the same message.
    let py = python_read(&path, "complete");
    assert!(py["error"].as_str().is_some_and(|e| !e.is_empty()), "{py}");
}

#[test]
fn corrupt_bytes_give_errors_not_panics() {
    let dir = scratch("corrupt");
    let path = write_drive(small_chunks(&dir), 400).remove(0);
    python_validates(&path);
    let bytes = std::fs::read(&path).unwrap();

    // Not an MCAP file at all.
    let mut not = bytes.clone();
    not[1] = b'X';
    let p = dir.join("not.mcap");
    std::fs::write(&p, &not).unwrap();
    assert!(matches!(
        LogReader::open(&p, &ReadOptions::default()),
        Err(LogError::NotMcap { .. })
    ));

    // A byte flipped inside the first chunk's compressed data: the CRC or the
    // decompressor notices, and the error names the chunk's offset.
    let log = LogReader::open(&path, &ReadOptions::default()).unwrap();
    let first_chunk = log
        .messages()
        .next_message()
        .unwrap()
        .unwrap()
        .location
        .offset as usize;
    let mut bad = bytes.clone();
    bad[first_chunk + 200] ^= 0x55;
    let p = dir.join("flipped.mcap");
    std::fs::write(&p, &bad).unwrap();
    let log = LogReader::open(&p, &ReadOptions::default()).unwrap();
    let err = log
        .imu(None)
        .unwrap()
        .find_map(Result::err)
        .expect("corruption must be reported");
    match &err {
        LogError::Corrupt { location, .. } => assert_eq!(location.offset as usize, first_chunk),
        other => panic!("{other:?}"),
    }
    assert!(
        err.to_string().contains(&format!(
            "at file offset {first_chunk}: chunk does not decode"
        )),
        "{err}"
    );

    // Every single-byte corruption, everywhere (strided): errors at open or
    // while reading are fine, panics are not.
    let stride = (bytes.len() / 400).max(1);
    let mut errors = 0;
    for (k, at) in (0..bytes.len()).step_by(stride).enumerate() {
        let mut bad = bytes.clone();
        bad[at] ^= 0xA5;
        std::fs::write(&p, &bad).unwrap();
        let options = if k.is_multiple_of(2) {
            ReadOptions::default()
        } else {
            lenient()
        };
        {
            let Ok(log) = LogReader::open(&p, &options) else {
                errors += 1;
                continue;
            };
            let mut cursor = log.messages();
            while let Some(m) = cursor.next_message() {
                if m.is_err() {
                    errors += 1;
                }
            }
            if let Ok(imu) = log.imu(None) {
                errors += imu.filter(Result::is_err).count();
            }
        }
    }
    assert!(errors > 50, "only {errors} corruptions noticed");
}
