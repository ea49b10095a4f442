//! Recordings cut into windows with features: the matrix every classifier,
//! clustering and evaluation works on.
//!
//! Each recording is framed on its own (windows never cross a file or run
//! boundary) with the same front end the daemon's engine runs, the sample
//! checks and the framer of [`CheckedFeatureStream`] (default
//! [`CheckOptions`]; sample `i` carries sequence number `i`, the
//! accelerations are valid, the angular rates are valid iff the file has
//! them, as `terraind --replay` reads a CSV file), so a file gives the
//! windows a replay of it gives: duplicate, backward and non-finite samples
//! are rejected and counted ([`WindowSet::checks`]), gaps restart the window.
//!
//! Wheel features (`FeatureConfig::wheel`) come from the same stream: each
//! recording's wheel readings ([`Recording::wheel`]) are pushed into it in
//! time order, every reading at or before an IMU sample's time before that
//! sample, as a replay interleaves them, so the wheel ring and the wheel
//! features of every window are the engine's. A recording without wheel data
//! is refused ([`DataError::NoWheelData`]) when the features need it.
//! Recordings are framed in parallel; the rows are then laid out run-major in
//! time order, so that two windows are consecutive in time iff they have the
//! same run and adjacent row indices (what path generation and the MRF rely
//! on).

use rayon::prelude::*;
use terrain_dsp::{
    Channel, CheckOptions, CheckedFeatureStream, FeatureConfig, RawSample, SampleCounters, Verdict,
};

use super::error::DataError;
use super::recording::{Dataset, Recording};

/// Windows of a data set with their features, times, runs and labels.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowSet {
    /// The feature configuration that made them.
    pub config: FeatureConfig,
    /// Feature column names (`az.lb0` …).
    pub columns: Vec<String>,
    /// Row-major `len × dim` feature matrix.
    pub features: Vec<f64>,
    /// First sample time of each window, ns (each run's own clock).
    pub start_ns: Vec<u64>,
    /// Last sample time of each window, ns.
    pub end_ns: Vec<u64>,
    /// Run index of each window (into [`WindowSet::run_ids`]): the CV group.
    pub run: Vec<u32>,
    /// Majority terrain label of each window (A4), if labelled.
    pub label: Vec<Option<u32>>,
    /// Run ids, one per recording of the data set, in its order.
    pub run_ids: Vec<String>,
    /// Class names of the data set.
    pub class_names: Vec<String>,
    /// Framer resets per run (gaps, new time bases).
    pub resets: Vec<u64>,
    /// Sample-check counters per run (rejected samples and their reasons).
    pub checks: Vec<SampleCounters>,
}

impl WindowSet {
    /// Number of windows.
    pub fn len(&self) -> usize {
        self.run.len()
    }

    /// Whether there are no windows.
    pub fn is_empty(&self) -> bool {
        self.run.is_empty()
    }

    /// Feature dimension.
    pub fn dim(&self) -> usize {
        self.columns.len()
    }

    /// Features of window `i`.
    ///
    /// # Panics
    /// If `i >= self.len()` (a caller bug).
    pub fn row(&self, i: usize) -> &[f64] {
        let d = self.dim();
        &self.features[i * d..(i + 1) * d]
    }

    /// The row range of run `r` (rows are run-major).
    pub fn rows_of_run(&self, r: u32) -> std::ops::Range<usize> {
        let start = self.run.partition_point(|&x| x < r);
        let end = self.run.partition_point(|&x| x <= r);
        start..end
    }

    /// Labels as plain class indices, or an error naming the first unlabelled
    /// window's run and time.
    pub fn labels(&self) -> Result<Vec<u32>, DataError> {
        self.label
            .iter()
            .enumerate()
            .map(|(i, l)| {
                l.ok_or_else(|| DataError::Layout {
                    path: self.run_ids[self.run[i] as usize].clone().into(),
                    reason: format!(
                        "window {i} ({} ns to {} ns) has no terrain label",
                        self.start_ns[i], self.end_ns[i]
                    ),
                })
            })
            .collect()
    }
}

struct RunWindows {
    features: Vec<f64>,
    start_ns: Vec<u64>,
    end_ns: Vec<u64>,
    label: Vec<Option<u32>>,
    resets: u64,
    checks: SampleCounters,
}

fn frame_recording(
    rec: &Recording,
    config: &FeatureConfig,
    n_classes: usize,
) -> Result<RunWindows, DataError> {
    if !rec.has_gyro {
        let gyro = [
            (Channel::Gx, "gx"),
            (Channel::Gy, "gy"),
            (Channel::Gz, "gz"),
        ];
        for (c, col) in gyro {
            if config.channels.contains(&c) {
                return Err(DataError::MissingChannel {
                    path: rec.path.clone(),
                    channel: c.to_string(),
                    column: col,
                });
            }
        }
    }
    if config.needs_wheel() && rec.wheel.is_empty() {
        return Err(DataError::NoWheelData {
            path: rec.path.clone(),
        });
    }
    let mut stream = CheckedFeatureStream::new(config.clone(), &CheckOptions::default())?;
    let mut wheel = rec.wheel.iter().peekable();
    let expect = (rec.samples.len() / config.hop.max(1)) + 1;
    let mut out = RunWindows {
        features: Vec::with_capacity(expect * config.dim()),
        start_ns: Vec::with_capacity(expect),
        end_ns: Vec::with_capacity(expect),
        label: Vec::with_capacity(expect),
        resets: 0,
        checks: SampleCounters::default(),
    };
    // The recording index of every accepted sample: the framer counts only
    // those, and a window's label is the majority of its own samples.
    let mut accepted: Vec<usize> = Vec::with_capacity(rec.samples.len());
    for (i, s) in rec.samples.iter().enumerate() {
        let raw = RawSample {
            reading: *s,
            seq: Some(i as u64),
            accel_valid: true,
            gyro_valid: rec.has_gyro,
        };
        // A faulty reading is refused and counted by the ring, as live.
        while let Some(w) = wheel.next_if(|w| w.timestamp_ns <= s.timestamp_ns) {
            let _ = stream.push_wheel(w);
        }
        let pushed = stream.push(&raw)?;
        if pushed.verdict == Verdict::Accept {
            accepted.push(i);
        }
        if pushed.window_ready {
            let f = stream.framer();
            out.features.extend_from_slice(stream.features());
            out.start_ns.push(f.window_start_ns());
            out.end_ns.push(f.window_end_ns());
            let first = f.window_first_push() as usize;
            let samples = accepted
                .get(first..first + config.window)
                .unwrap_or_default();
            out.label.push(rec.majority_label_of(samples, n_classes));
        }
    }
    out.resets = stream.framer().resets();
    out.checks = stream.counters();
    Ok(out)
}

/// Frames every recording of `data` with `config` and computes the features.
pub fn extract_windows(data: &Dataset, config: &FeatureConfig) -> Result<WindowSet, DataError> {
    config.validate()?;
    let n_classes = data.class_names.len();
    let per_run: Vec<RunWindows> = data
        .recordings
        .par_iter()
        .map(|r| frame_recording(r, config, n_classes))
        .collect::<Result<_, _>>()?;
    let n: usize = per_run.iter().map(|r| r.start_ns.len()).sum();
    let mut set = WindowSet {
        config: config.clone(),
        columns: config.column_names(),
        features: Vec::with_capacity(n * config.dim()),
        start_ns: Vec::with_capacity(n),
        end_ns: Vec::with_capacity(n),
        run: Vec::with_capacity(n),
        label: Vec::with_capacity(n),
        run_ids: data.recordings.iter().map(|r| r.run_id.clone()).collect(),
        class_names: data.class_names.clone(),
        resets: Vec::with_capacity(per_run.len()),
        checks: Vec::with_capacity(per_run.len()),
    };
    for (i, r) in per_run.into_iter().enumerate() {
        set.run
            .extend(std::iter::repeat_n(i as u32, r.start_ns.len()));
        set.features.extend(r.features);
        set.start_ns.extend(r.start_ns);
        set.end_ns.extend(r.end_ns);
        set.label.extend(r.label);
        set.resets.push(r.resets);
        set.checks.push(r.checks);
    }
    Ok(set)
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use terrain_dsp::ImuReading;

    use super::*;
    use crate::dataset::Labels;

    fn data(samples: Vec<ImuReading>, labels: Vec<Option<u32>>) -> Dataset {
        Dataset {
            class_names: vec!["a".into(), "b".into()],
            recordings: vec![Recording {
                run_id: "r".into(),
                path: PathBuf::from("r.csv"),
                samples,
                has_gyro: false,
                labels: Labels::PerSample(labels),
                wheel: vec![],
            }],
            sources: vec![],
        }
    }

    #[test]
    fn rejected_samples_change_neither_windows_nor_labels() {
        let n = 600u64;
        let reading = |i: u64| ImuReading {
            timestamp_ns: i * 10_000_000,
            accel: [0.1, 0.0, 9.81 + (i as f64 * 0.37).sin()],
            gyro: [f64::NAN; 3],
        };
        let clean: Vec<ImuReading> = (0..n).map(reading).collect();
        let label = |i: u64| Some(u32::from(i >= 250));
        let clean_labels: Vec<Option<u32>> = (0..n).map(label).collect();
        // A duplicate time inside window 1 and one sample back in time in
        // window 3, each with the other class's label: rejected, so they
        // neither restart the framer nor vote.
        let (mut samples, mut labels) = (clean.clone(), clean_labels.clone());
        for (at, t) in [(151usize, 150u64), (331, 200)] {
            let mut bad = reading(t);
            bad.accel[2] = 100.0;
            samples.insert(at, bad);
            labels.insert(at, Some(u32::from(at < 250)));
        }
        let config = FeatureConfig::default();
        let a = extract_windows(&data(clean, clean_labels), &config).unwrap();
        let b = extract_windows(&data(samples, labels), &config).unwrap();
        assert_eq!(a.start_ns, b.start_ns);
        assert_eq!(a.features, b.features);
        assert_eq!(a.label, b.label);
        let c = b.checks[0];
        assert_eq!((c.duplicate, c.time_backwards, c.rejected()), (1, 1, 2));
        assert_eq!(b.resets, [0]);
    }
}
