//! Inputs of terrain-cluster: MCAP logs (ours and rosbag2 with
//! `sensor_msgs/msg/Imu`, through terrain-log), IMU CSV files and BorealTC
//! folders (through terrain-eval). Every file is its own time sequence.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use terrain_dsp::ImuReading;
use terrain_eval::dataset::{Dataset, Labels, Recording, open};
use terrain_log::{LogReader, ReadOptions};

fn is_mcap(p: &Path) -> bool {
    p.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// Reads the IMU samples of one MCAP file (IMU topic found by schema name).
pub fn read_mcap(path: &Path, topic: Option<&str>) -> Result<Recording> {
    let reader = LogReader::open(path, &ReadOptions::default())?;
    let mut samples = Vec::new();
    for r in reader.imu(topic)? {
        let r = r?;
        samples.push(ImuReading {
            timestamp_ns: r.timestamp_ns,
            accel: r.accel,
            gyro: r.gyro,
        });
    }
    if samples.is_empty() {
        bail!("{}: the IMU topic has no messages", path.display());
    }
    Ok(Recording {
        run_id: path.file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        ),
        path: path.to_path_buf(),
        samples,
        has_gyro: true,
        labels: Labels::None,
    })
}

/// Opens the inputs as one data set: MCAP files are read here, everything else
/// by terrain-eval (CSV files, one BorealTC folder). MCAP and CSV may be mixed.
pub fn load(inputs: &[PathBuf], topic: Option<&str>) -> Result<Dataset> {
    let (mcap, other): (Vec<PathBuf>, Vec<PathBuf>) =
        inputs.iter().cloned().partition(|p| is_mcap(p));
    let mut data = if other.is_empty() {
        Dataset::default()
    } else {
        open(&other)?
    };
    for p in &mcap {
        let rec = read_mcap(p, topic).with_context(|| format!("reading {}", p.display()))?;
        data.recordings.push(rec);
        data.sources.push(p.clone());
    }
    if data.recordings.is_empty() {
        bail!("no input recordings");
    }
    Ok(data)
}
