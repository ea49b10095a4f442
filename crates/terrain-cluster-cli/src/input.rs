//! Inputs of terrain-cluster: MCAP logs (ours and rosbag2 with
//! `sensor_msgs/msg/Imu`, through terrain-log; a rosbag2 bag folder is one
//! recording), IMU CSV files and BorealTC folders (through terrain-eval).
//! Every file is its own time sequence.
//!
//! Files are read in parallel (rayon, one task per file; terrain-eval does the
//! same for CSV files and BorealTC runs) and kept in the order given, so the
//! window rows, and with them the clustering, do not depend on the thread count.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use rayon::prelude::*;
use terrain_dsp::ImuReading;
use terrain_eval::dataset::{
    Dataset, Labels, Recording, WindowSet, is_borealtc_dir, open, run_id_of,
};
use terrain_log::{LogReader, ReadOptions, is_mcap_file, log_files};

use terrain_cli::Progress;

/// A folder that is not a BorealTC folder but holds MCAP files: a rosbag2 bag.
fn is_bag_dir(p: &Path) -> bool {
    p.is_dir() && !is_borealtc_dir(p) && log_files(p).is_ok_and(|f| !f.is_empty())
}

/// Reads the IMU samples of one MCAP file, or of the files of a rosbag2 bag
/// folder in order (the IMU topic found by schema name unless given).
///
/// A truncated file (a recording whose daemon was killed) is read up to its
/// last complete chunk, as `terraind --replay` reads it, with a warning on
/// stderr; `terraind log recover` makes a finished copy.
pub fn read_mcap(path: &Path, topic: Option<&str>) -> Result<Recording> {
    let files = log_files(path)?;
    let mut samples = Vec::new();
    let options = ReadOptions {
        allow_truncated: true,
        ..ReadOptions::default()
    };
    for file in &files {
        let reader = LogReader::open(file, &options)?;
        if let Some(t) = reader.truncation() {
            eprintln!("terrain-cluster: warning: reading the complete chunks only: {t}");
        }
        let channel = reader.imu_channel(topic)?.topic.clone();
        let before = samples.len();
        for r in reader.imu(topic)? {
            let r = r?;
            samples.push(ImuReading {
                timestamp_ns: r.timestamp_ns,
                accel: r.accel,
                gyro: r.gyro,
            });
        }
        if samples.len() == before {
            bail!(
                "{}: IMU topic {channel} has no messages, so there is nothing to cluster",
                file.display()
            );
        }
    }
    if samples.is_empty() {
        bail!("{}: no MCAP files in this folder", path.display());
    }
    Ok(Recording {
        run_id: run_id_of(path),
        path: path.to_path_buf(),
        samples,
        has_gyro: true,
        labels: Labels::None,
        wheel: Vec::new(),
    })
}

/// Opens the inputs as one data set: MCAP files and rosbag2 bag folders are
/// read here, everything else by terrain-eval (CSV files, one BorealTC
/// folder). They may be mixed; recordings keep the order of the CSV/BorealTC
/// part followed by the MCAP part, each in the order given.
pub fn load(inputs: &[PathBuf], topic: Option<&str>) -> Result<Dataset> {
    load_with_progress(inputs, topic, &Progress::hidden())
}

/// [`load`], counting the files read on `progress`.
pub fn load_with_progress(
    inputs: &[PathBuf],
    topic: Option<&str>,
    progress: &Progress,
) -> Result<Dataset> {
    if let Some(missing) = inputs.iter().find(|p| !p.exists()) {
        bail!("--input {}: no such file or folder", missing.display());
    }
    let (mcap, other): (Vec<PathBuf>, Vec<PathBuf>) = inputs
        .iter()
        .cloned()
        .partition(|p| is_mcap_file(p) || is_bag_dir(p));
    progress.items(
        "reading inputs",
        mcap.len() as u64 + u64::from(!other.is_empty()),
    );
    let mut data = if other.is_empty() {
        Dataset::default()
    } else {
        let d = open(&other)?;
        progress.item_done();
        d
    };
    let logs: Vec<Recording> = mcap
        .par_iter()
        .map(|p| {
            let r = read_mcap(p, topic);
            progress.item_done();
            r
        })
        .collect::<Result<_>>()?;
    for (rec, p) in logs.into_iter().zip(mcap) {
        data.recordings.push(rec);
        data.sources.push(p);
    }
    let mut ids: Vec<(&str, &Path)> = data
        .recordings
        .iter()
        .map(|r| (r.run_id.as_str(), r.path.as_path()))
        .collect();
    ids.sort();
    if let Some(w) = ids.windows(2).find(|w| w[0].0 == w[1].0) {
        bail!(
            "{} and {} have the same run id {:?}: rename one so their rows can be told apart",
            w[0].1.display(),
            w[1].1.display(),
            w[0].0
        );
    }
    progress.done(&format!(
        "{} recordings, {} samples",
        data.recordings.len(),
        data.samples()
    ));
    Ok(data)
}

/// The windows, checked for what clustering needs.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedWindows {
    /// Window count of every recording with windows, in row order: the time
    /// sequences (MRF neighbours never cross from one to the next).
    pub sequences: Vec<usize>,
    /// Things to tell the user that do not stop the run.
    pub warnings: Vec<String>,
}

/// The sequence lengths of `set` (rows are run-major, so run r's windows
/// are one block) without the recordings that gave no window.
pub fn sequences(set: &WindowSet) -> Vec<usize> {
    (0..set.run_ids.len() as u32)
        .map(|r| set.rows_of_run(r).len())
        .filter(|&n| n > 0)
        .collect()
}

/// Checks that `set` (cut from `data`) can be clustered into `k` clusters:
/// at least 2k windows, finite features, not every column constant, at
/// least k distinct windows. Errors name the files, counts, columns and values.
pub fn check_windows(set: &WindowSet, data: &Dataset, k: usize) -> Result<CheckedWindows> {
    let c = &set.config;
    let mut warnings = Vec::new();
    for (r, rec) in data.recordings.iter().enumerate() {
        if set.rows_of_run(r as u32).is_empty() {
            warnings.push(format!(
                "{}: {} samples give no window of {} samples; the file is left out",
                rec.path.display(),
                rec.samples.len(),
                c.window
            ));
        }
    }
    let n = set.len();
    if n == 0 {
        bail!(
            "no windows: every input is shorter than one window of {} samples ({})",
            c.window,
            data.recordings
                .iter()
                .map(|r| format!("{}: {} samples", r.path.display(), r.samples.len()))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if n < 2 * k {
        bail!(
            "{n} windows are too few for k = {k} clusters: at least {} (2 per cluster) are needed",
            2 * k
        );
    }
    let d = set.dim();
    let row_place = |i: usize| {
        format!(
            "{} window {} ({} ns to {} ns)",
            set.run_ids[set.run[i] as usize],
            i - set.rows_of_run(set.run[i]).start,
            set.start_ns[i],
            set.end_ns[i]
        )
    };
    if let Some(at) = set.features.iter().position(|v| !v.is_finite()) {
        bail!(
            "feature {} of {} is {}: the input holds non-finite or out-of-range samples",
            set.columns[at % d],
            row_place(at / d),
            set.features[at]
        );
    }
    let constant: Vec<usize> = (0..d)
        .filter(|&j| {
            let first = set.features[j];
            (1..n).all(|i| set.features[i * d + j] == first)
        })
        .collect();
    // The first few columns with their value; 36 columns would bury the message.
    let described = |cols: &[usize]| {
        let mut text = cols
            .iter()
            .take(6)
            .map(|&j| format!("{} = {}", set.columns[j], set.features[j]))
            .collect::<Vec<_>>()
            .join(", ");
        if cols.len() > 6 {
            text.push_str(&format!(" and {} more", cols.len() - 6));
        }
        text
    };
    if constant.len() == d {
        bail!(
            "degenerate features: every feature column is constant over the {n} windows ({}); \
             the signal of --channels {} does not vary, so there is nothing to cluster",
            described(&constant),
            set.config.channel_list()
        );
    }
    if !constant.is_empty() {
        warnings.push(format!(
            "feature columns constant over all {n} windows, which carry no information: {}",
            described(&constant)
        ));
    }
    let distinct = distinct_rows(&set.features, d);
    if distinct < k {
        bail!(
            "degenerate features: the {n} windows have only {distinct} distinct feature rows, \
             fewer than k = {k} clusters"
        );
    }
    Ok(CheckedWindows {
        sequences: sequences(set),
        warnings,
    })
}

/// Number of distinct rows of the `n × d` matrix `x` of finite values (on
/// which `partial_cmp` is a total order, with −0 = +0 as the models see them).
fn distinct_rows(x: &[f64], d: usize) -> usize {
    let mut rows: Vec<&[f64]> = x.chunks_exact(d).collect();
    let cmp = |a: &&[f64], b: &&[f64]| {
        a.iter()
            .zip(b.iter())
            .map(|(u, v)| u.partial_cmp(v).unwrap_or(std::cmp::Ordering::Equal))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    };
    rows.sort_unstable_by(cmp);
    rows.dedup_by(|a, b| cmp(a, b).is_eq());
    rows.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_dsp::FeatureConfig;
    use terrain_eval::dataset::extract_windows;

    fn recording(id: &str, n: usize, f: impl Fn(usize) -> f64) -> Recording {
        Recording {
            run_id: id.into(),
            path: PathBuf::from(format!("{id}.csv")),
            samples: (0..n)
                .map(|i| ImuReading {
                    timestamp_ns: i as u64 * 10_000_000,
                    accel: [0.0, 0.0, 9.81 + f(i)],
                    gyro: [0.0; 3],
                })
                .collect(),
            has_gyro: true,
            labels: Labels::None,
            wheel: Vec::new(),
        }
    }

    fn noise(i: usize) -> f64 {
        ((i as f64) * 12.9898).sin() * 43758.5453 % 1.0
    }

    fn windows(recs: Vec<Recording>) -> (Dataset, WindowSet) {
        let data = Dataset {
            class_names: vec![],
            recordings: recs,
            sources: vec![],
        };
        let set = extract_windows(&data, &FeatureConfig::default()).unwrap();
        (data, set)
    }

    #[test]
    fn sequences_are_the_window_counts_of_the_recordings_with_windows() {
        // 128-sample windows, hop 100: n samples give (n − 128)/100 + 1 windows.
        let (data, set) = windows(vec![
            recording("a", 1028, noise),
            recording("short", 100, noise),
            recording("b", 528, noise),
        ]);
        let checked = check_windows(&set, &data, 2).unwrap();
        assert_eq!(checked.sequences, [10, 5]);
        assert_eq!(checked.sequences.iter().sum::<usize>(), set.len());
        assert!(
            checked
                .warnings
                .iter()
                .any(|w| w.contains("short.csv") && w.contains("100 samples") && w.contains("128")),
            "{:?}",
            checked.warnings
        );
    }

    #[test]
    fn too_few_windows_name_the_count_and_k() {
        let (data, set) = windows(vec![recording("a", 1028, noise)]);
        let e = check_windows(&set, &data, 6).unwrap_err().to_string();
        assert!(
            e.contains("10 windows") && e.contains("k = 6") && e.contains("12"),
            "{e}"
        );
        let (data, set) = windows(vec![recording("tiny", 50, noise)]);
        let e = check_windows(&set, &data, 2).unwrap_err().to_string();
        assert!(
            e.contains("tiny.csv: 50 samples") && e.contains("128"),
            "{e}"
        );
    }

    #[test]
    fn a_constant_signal_is_named_as_degenerate() {
        let (data, set) = windows(vec![recording("flat", 2028, |_| 0.0)]);
        let e = check_windows(&set, &data, 2).unwrap_err().to_string();
        assert!(
            e.contains("every feature column is constant")
                && e.contains("az.lb0 = ")
                && e.contains("--channels az"),
            "{e}"
        );
    }

    #[test]
    fn distinct_rows_counts_equal_rows_once() {
        assert_eq!(distinct_rows(&[1.0, 2.0, 1.0, 2.0, 1.0, 3.0], 2), 2);
        assert_eq!(distinct_rows(&[0.0, -0.0], 1), 1, "−0 and +0 are one value");
        assert_eq!(distinct_rows(&[5.0; 8], 4), 1);
    }
}
