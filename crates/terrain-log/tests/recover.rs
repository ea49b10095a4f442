//! `recover`: a cut file or a killed writer's file becomes a finished file
//! holding exactly the complete chunks' messages, which strict readers (ours
//! without `allow_truncated`, Python `mcap`'s `make_reader`) open.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;
use terrain_log::{
    IMU_TOPIC, LogError, LogReader, LogWriter, LogWriterParams, ReadOptions, RecoverOptions,
    StatusRecord, recover,
};

fn lenient() -> ReadOptions {
    ReadOptions {
        allow_truncated: true,
        ..ReadOptions::default()
    }
}

/// Every message of `path` as (topic, log time, sequence, bytes), in log-time order.
fn all_messages(path: &Path, options: &ReadOptions) -> Vec<(String, u64, u32, Vec<u8>)> {
    let log = LogReader::open(path, options).unwrap();
    let mut cursor = log.messages();
    let mut out = Vec::new();
    while let Some(m) = cursor.next_message() {
        let m = m.unwrap();
        out.push((
            m.channel.topic.clone(),
            m.log_time,
            m.sequence,
            m.data.to_vec(),
        ));
    }
    out
}

#[test]
fn recovering_a_cut_file_keeps_exactly_its_complete_chunks() {
    let dir = scratch("recover-cuts");
    let full = write_drive(
        LogWriterParams {
            dir: dir.clone(),
            chunk_bytes: 4 << 10,
            ..LogWriterParams::default()
        },
        2000,
    )
    .remove(0);
    let bytes = std::fs::read(&full).unwrap();
    let len = bytes.len();
    let everything = all_messages(&full, &ReadOptions::default());
    let mut cuts: Vec<usize> = (1..20).map(|k| k * len / 20).collect();
    cuts.extend([9, 200, len - 38, len - 1]);
    cuts.sort_unstable();
    let mut python_checked = 0;
    let mut previous = 0;
    for cut in cuts {
        let cut_path = dir.join(format!("cut-{cut}.mcap"));
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        // The oracle: what our lenient reader gets from the complete chunks.
        let lenient_log =
            LogReader::open(&cut_path, &lenient()).unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
        let channels = lenient_log.channels().count();
        let expected = all_messages(&cut_path, &lenient());
        let out = dir.join(format!("recovered-{cut}.mcap"));
        let report = recover(&cut_path, &out, &RecoverOptions::default())
            .unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
        assert!(
            !report.input_was_finished && report.stopped.is_some(),
            "{report:?}"
        );
        assert_eq!(report.messages as usize, expected.len(), "cut at {cut}");
        let log = LogReader::open(&out, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("cut at {cut}: recovered file: {e}"));
        assert!(log.has_summary() && log.truncation().is_none());
        // Every channel defined before the cut survives, even one whose
        // messages were all cut off.
        assert_eq!(log.channels().count(), channels, "cut at {cut}");
        let got = all_messages(&out, &ReadOptions::default());
        assert_eq!(got, expected, "cut at {cut}");
        assert!(
            got.len() >= previous,
            "cut at {cut}: fewer than a shorter cut"
        );
        previous = got.len();
        if cut == len / 2 || cut == len - 38 {
            let py = python_validates(&out);
            assert_eq!(py["messages"], got.len(), "{py}");
            python_checked += 1;
        }
    }
    assert_eq!(python_checked, 2);
    // Cut inside the summary (len - 38, len - 1): every chunk is complete.
    assert_eq!(previous, everything.len());
}

#[test]
fn recovering_a_killed_writers_file_keeps_every_flushed_message() {
    let dir = scratch("recover-killed");
    let mut log = LogWriter::create(LogWriterParams {
        dir: dir.clone(),
        flush_interval: Duration::from_secs(60),
        ..LogWriterParams::default()
    })
    .unwrap();
    for i in 0..300 {
        let (t, a, g) = reading(i);
        log.write_imu_reading(t, a, g).unwrap();
        if i == 10 {
            log.write_record(t, &status(1)).unwrap();
        }
    }
    log.flush().unwrap();
    // 50 more in the open chunk: its length is still the placeholder, as
    // after SIGKILL.
    for i in 300..350 {
        let (t, a, g) = reading(i);
        log.write_imu_reading(t, a, g).unwrap();
    }
    let path = log.current_path().unwrap().to_path_buf();
    let killed = dir.join("killed.mcap");
    std::fs::copy(&path, &killed).unwrap();
    drop(log);
    match LogReader::open(&killed, &ReadOptions::default()) {
        Err(e @ LogError::Truncated { .. }) => {
            let text = e.to_string();
            assert!(text.contains("terraind log recover"), "{text}");
            assert!(!text.contains("allow_truncated"), "{text}");
        }
        other => panic!("expected Truncated, got {other:?}"),
    }

    let out = dir.join("recovered.mcap");
    let report = recover(&killed, &out, &RecoverOptions::default()).unwrap();
    assert_eq!(report.messages, 301, "{report:?}");
    assert_eq!(report.messages_by_topic[IMU_TOPIC], 300);
    assert_eq!(report.chunks, 1);
    // Imu, JointState and the five JSON records.
    assert_eq!((report.schemas, report.channels), (7, 7));
    let log = LogReader::open(&out, &ReadOptions::default()).unwrap();
    let stamps: Vec<u64> = log
        .imu(None)
        .unwrap()
        .map(|r| r.unwrap().timestamp_ns)
        .collect();
    assert_eq!(stamps, (0..300).map(|i| reading(i).0).collect::<Vec<_>>());
    let statuses: Vec<_> = log
        .records::<StatusRecord>()
        .unwrap()
        .map(|r| r.unwrap().1)
        .collect();
    assert_eq!(statuses, [status(1)]);
    let py = python_validates(&out);
    assert_eq!(py["messages"], 301, "{py}");
    assert_eq!(py["topics"][IMU_TOPIC], 300, "{py}");

    // An existing output is refused without force, replaced with it.
    let before = std::fs::read(&out).unwrap();
    match recover(&killed, &out, &RecoverOptions::default()) {
        Err(LogError::Io { error, .. }) => {
            assert_eq!(error.kind(), std::io::ErrorKind::AlreadyExists)
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    assert_eq!(std::fs::read(&out).unwrap(), before, "untouched");
    let again = recover(&killed, &out, &RecoverOptions { force: true }).unwrap();
    assert_eq!(again.messages, 301);
    // The input itself is never the output.
    assert!(recover(&killed, &killed, &RecoverOptions { force: true }).is_err());
    assert_eq!(
        LogReader::open(&killed, &lenient())
            .unwrap()
            .segment_count(),
        1
    );
    // No temporary files are left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(names.is_empty(), "{names:?}");
}

#[test]
fn recovering_a_finished_file_copies_it() {
    let dir = scratch("recover-finished");
    let full = write_drive(
        LogWriterParams {
            dir: dir.clone(),
            chunk_bytes: 4 << 10,
            ..LogWriterParams::default()
        },
        500,
    )
    .remove(0);
    let out = dir.join("copy.mcap");
    let report = recover(&full, &out, &RecoverOptions::default()).unwrap();
    assert!(
        report.input_was_finished && report.stopped.is_none(),
        "{report:?}"
    );
    assert_eq!(
        all_messages(&out, &ReadOptions::default()),
        all_messages(&full, &ReadOptions::default())
    );
}

#[test]
fn recovering_what_is_not_mcap_is_an_error() {
    let dir = scratch("recover-not-mcap");
    let path = dir.join("text.mcap");
    std::fs::write(&path, "time,ax\n1,2\n").unwrap();
    let out = dir.join("out.mcap");
    assert!(recover(&path, &out, &RecoverOptions::default()).is_err());
    assert!(!out.exists());
    assert!(recover(dir.join("missing.mcap"), &out, &RecoverOptions::default()).is_err());
}
