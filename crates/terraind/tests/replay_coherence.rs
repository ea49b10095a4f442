//! `terraind --replay` of labelled inputs prints the TPR and the coherence
//! measures, and they are what terrain-eval computes from the written
//! estimate CSV and the input's labels; an MCAP log with `/terrain/label`
//! gives the same numbers as the CSV it was made from; a BorealTC run is
//! labelled by its folder.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};

use common::*;
use terrain_eval::dataset::read_imu_csv;
use terrain_eval::metrics::{Coherence, CoherenceParams, DelayQuantiles, average_tpr};
use terrain_log::cdr::{Imu, Time};
use terrain_log::{LabelRecord, LogWriter, LogWriterParams};

const NAMES: [&str; 5] = ["ASPHALT", "FLOORING", "ICE", "SANDY_LOAM", "SNOW"];

fn demo() -> PathBuf {
    root().join("data/demo/drive.csv")
}

fn class(name: &str) -> u32 {
    NAMES.iter().position(|n| *n == name).unwrap() as u32
}

/// The lines of stderr that come from the coherence report.
fn coherence_lines(err: &str) -> Vec<String> {
    err.lines()
        .filter(|l| {
            l.starts_with("terraind: against the labels")
                || l.starts_with("terraind: filtered:")
                || l.starts_with("terraind: single observation:")
        })
        .map(str::to_string)
        .collect()
}

fn delay(q: &DelayQuantiles) -> String {
    let one = |w: Option<usize>, s: Option<f64>| match (w, s) {
        (Some(w), Some(s)) => format!("{w} windows ({s:.2} s)"),
        _ => "censored".to_string(),
    };
    format!(
        "median {}, p90 {}, {}/{} censored",
        one(q.median_windows, q.median_seconds),
        one(q.p90_windows, q.p90_seconds),
        q.censored,
        q.changes
    )
}

/// The measures recomputed here: each window's true class is the majority
/// label of the drive's samples in [start, end] (the drive is labelled
/// throughout, so no window is unlabelled), window times are the ends
/// after the first sample.
fn expected(drive: &Path, estimates: &Path) -> Vec<String> {
    let data = read_imu_csv(drive).unwrap();
    let labels = data.labels.as_ref().unwrap();
    let stamps: Vec<u64> = data.samples.iter().map(|s| s.timestamp_ns).collect();
    let origin = stamps[0];
    let text = std::fs::read_to_string(estimates).unwrap();
    let (mut truth, mut single, mut filtered, mut times) = (vec![], vec![], vec![], vec![]);
    for line in text.lines().skip(1) {
        let r: Vec<&str> = line.split(',').collect();
        let (start, end): (u64, u64) = (r[0].parse().unwrap(), r[1].parse().unwrap());
        let mut votes = [0usize; 5];
        for (i, &t) in stamps.iter().enumerate() {
            if (start..=end).contains(&t) {
                votes[class(labels[i].as_deref().unwrap()) as usize] += 1;
            }
        }
        let best = (0..5).fold(0, |b, c| if votes[c] > votes[b] { c } else { b });
        truth.push(best as u32);
        single.push(class(r[2]));
        filtered.push(class(r[3]));
        times.push((end - origin) as f64 / 1e9);
    }
    let p = CoherenceParams::default();
    let f = Coherence::new(&truth, &filtered, &times, &p).unwrap();
    let s = Coherence::new(&truth, &single, &times, &p).unwrap();
    let n = truth.len();
    let mut out = vec![format!(
        "terraind: against the labels: {n} of {n} windows labelled, {} true segments ({} changes); short = wrong in a segment < {} windows, delay = until the new class holds {} windows",
        f.true_segments(),
        f.true_changes,
        p.short_segment,
        p.hold
    )];
    for (name, pred, c) in [
        ("filtered", &filtered, &f),
        ("single observation", &single, &s),
    ] {
        out.push(format!(
            "terraind: {name}: TPR {:.3}, {} segments ({} changes), short wrong {}/{} windows ({:.1} %), delay {}",
            average_tpr(&truth, pred).unwrap(),
            c.pred_segments(),
            c.pred_changes,
            c.short_wrong_windows,
            c.windows,
            100.0 * c.short_wrong_fraction(),
            delay(&c.delay_quantiles())
        ));
    }
    out
}

#[test]
fn a_labelled_drive_prints_the_measures_of_its_estimate_csv() {
    let dir = scratch("replay-coherence");
    let model = model(&dir, "az,ax");
    let csv = dir.join("est.csv");
    let o = replay(&demo(), &model, &["--out", csv.to_str().unwrap()]);
    ok(&o);
    let got = coherence_lines(&String::from_utf8_lossy(&o.stderr));
    let want = expected(&demo(), &csv);
    assert_eq!(got, want);
    // The demo drive has 3 true segments.
    assert!(got[0].contains("3 true segments (2 changes)"), "{got:?}");

    // The same drive as an MCAP log with /terrain/label spans at its
    // label changes: the same windows, the same measures.
    let data = read_imu_csv(&demo()).unwrap();
    let labels = data.labels.as_ref().unwrap();
    let sub = dir.join("log");
    std::fs::create_dir_all(&sub).unwrap();
    let mut w = LogWriter::create(LogWriterParams {
        dir: sub,
        ..LogWriterParams::default()
    })
    .unwrap();
    for (i, s) in data.samples.iter().enumerate() {
        if i == 0 || labels[i] != labels[i - 1] {
            let record = LabelRecord {
                start_ns: s.timestamp_ns,
                end_ns: None,
                label: labels[i].clone().unwrap(),
            };
            w.write_record(s.timestamp_ns, &record).unwrap();
        }
        let msg = Imu::from_reading(
            Time::from_ns(s.timestamp_ns).unwrap(),
            "imu_link",
            s.accel,
            s.gyro,
        );
        w.write_imu(s.timestamp_ns, &msg).unwrap();
    }
    let log = w.finish().unwrap()[0].clone();
    let o = replay(&log, &model, &[]);
    ok(&o);
    assert_eq!(coherence_lines(&String::from_utf8_lossy(&o.stderr)), want);
}

#[test]
fn a_borealtc_run_is_labelled_by_its_folder_and_unlabelled_input_has_no_measures() {
    let dir = scratch("replay-coherence-run");
    let model = model(&dir, "az");
    let o = replay(&mini().join("SNOW/imu_01.csv"), &model, &[]);
    ok(&o);
    let got = coherence_lines(&String::from_utf8_lossy(&o.stderr));
    assert_eq!(got.len(), 3, "{got:?}");
    assert!(
        got[0].contains("33 of 33 windows labelled, 1 true segments (0 changes)"),
        "{got:?}"
    );
    assert!(got[1].contains("delay none (no true change)"), "{got:?}");

    // The same samples outside a BorealTC folder carry no label.
    let copy = dir.join("imu_01.csv");
    std::fs::copy(mini().join("SNOW/imu_01.csv"), &copy).unwrap();
    let o = replay(&copy, &model, &[]);
    ok(&o);
    assert!(coherence_lines(&String::from_utf8_lossy(&o.stderr)).is_empty());
}
