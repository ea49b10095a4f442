//! The BorealTC folder layout: `runs.csv` (columns `run_id`, `terrain`,
//! `imu_file`, optionally `pro_file`, …) indexing `<CLASS>/imu_XX.csv` files
//! of one run each (columns `time, wx, wy, wz, ax, ay, az`) and their
//! wheel-service ("proprioception") files `<CLASS>/pro_XX.csv` (`time, curL,
//! curR, velL, velR`, ≈ 6.5 Hz, the IMU's clock; read by `csv_wheel`; a
//! run whose `pro_file` is absent from the folder reads as IMU only). Every
//! run is one terrain; its `run_id` is the cross-validation group. Runs are
//! read in parallel.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::csv_imu::{FaultyRows, csv_error, read_imu_csv_with};
use super::csv_wheel::{check_same_clock, read_wheel_csv_with};
use super::error::DataError;
use super::recording::{Dataset, Labels, Recording};
use crate::input_file::open_regular;
use crate::limits::{LineLimit, MAX_HEADER_FIELDS, MAX_LINE_BYTES};

/// One row of `runs.csv`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunEntry {
    /// `TERRAIN/XX`.
    pub run_id: String,
    /// The class label.
    pub terrain: String,
    /// The IMU file, relative to the folder.
    pub imu_file: String,
    /// The wheel-service file, relative to the folder (column `pro_file`;
    /// `None` if the column is absent or the cell empty).
    pub pro_file: Option<String>,
}

/// Whether `dir` looks like a BorealTC folder (it holds a `runs.csv`).
pub fn is_borealtc_dir(dir: &Path) -> bool {
    dir.is_dir() && dir.join("runs.csv").is_file()
}

/// Reads `runs.csv` of a BorealTC folder, with the limits of
/// [`crate::limits`] on lines and header width.
pub fn read_run_index(dir: &Path) -> Result<Vec<RunEntry>, DataError> {
    let path = dir.join("runs.csv");
    let file = open_regular(&path).map_err(|error| DataError::Io {
        path: path.clone(),
        error,
    })?;
    let mut reader = csv::Reader::from_reader(LineLimit::new(file, MAX_LINE_BYTES));
    let header = reader.headers().map_err(|e| csv_error(&path, e))?.clone();
    if header.len() > MAX_HEADER_FIELDS {
        return Err(DataError::TooManyColumns {
            path,
            columns: header.len(),
            limit: MAX_HEADER_FIELDS,
        });
    }
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h.trim() == name)
            .ok_or_else(|| DataError::MissingColumn {
                path: path.clone(),
                wanted: name.to_string(),
                header: header.iter().collect::<Vec<_>>().join(","),
            })
    };
    let (c_run, c_terrain, c_imu) = (col("run_id")?, col("terrain")?, col("imu_file")?);
    let c_pro = col("pro_file").ok();
    let mut runs: Vec<RunEntry> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(&path, e))?;
        let line = record.position().map_or(0, |p| p.line());
        let get = |i: usize, name: &str| -> Result<String, DataError> {
            let v = record.get(i).unwrap_or_default().trim();
            if v.is_empty() {
                Err(DataError::BadValue {
                    path: path.clone(),
                    line,
                    column: name.to_string(),
                    value: String::new(),
                    reason: "is empty",
                })
            } else {
                Ok(v.to_string())
            }
        };
        let entry = RunEntry {
            run_id: get(c_run, "run_id")?,
            terrain: get(c_terrain, "terrain")?,
            imu_file: get(c_imu, "imu_file")?,
            pro_file: c_pro
                .and_then(|i| record.get(i))
                .map(str::trim)
                .filter(|v| !v.is_empty())
                .map(str::to_string),
        };
        if runs.iter().any(|r| r.run_id == entry.run_id) {
            return Err(DataError::BadValue {
                path: path.clone(),
                line,
                column: "run_id".into(),
                value: entry.run_id,
                reason: "appears twice",
            });
        }
        runs.push(entry);
    }
    if runs.is_empty() {
        return Err(DataError::Empty { path });
    }
    Ok(runs)
}

/// Reads every run of a BorealTC folder. Class names are the sorted distinct
/// `terrain` values; recordings keep the order of `runs.csv`. A faulty row is
/// an error.
pub fn read_borealtc(dir: &Path) -> Result<Dataset, DataError> {
    read_borealtc_with(dir, FaultyRows::Refuse)
}

/// [`read_borealtc`], faulty rows of the run files as `faulty` says.
pub fn read_borealtc_with(dir: &Path, faulty: FaultyRows) -> Result<Dataset, DataError> {
    let runs = read_run_index(dir)?;
    let mut class_names: Vec<String> = runs.iter().map(|r| r.terrain.clone()).collect();
    class_names.sort();
    class_names.dedup();
    let recordings = runs
        .par_iter()
        .map(|run| {
            let path: PathBuf = dir.join(&run.imu_file);
            let csv = read_imu_csv_with(&path, faulty)?;
            // A run whose wheel file is absent (an IMU-only copy of the
            // set) reads as IMU only, as before wheel data was read; a model
            // with wheel features then refuses it (`DataError::NoWheelData`).
            let wheel = match &run.pro_file {
                Some(pro) if dir.join(pro).exists() => {
                    let pro = dir.join(pro);
                    let wheel = read_wheel_csv_with(&pro, faulty)?;
                    check_same_clock(&path, &csv.samples, &pro, &wheel)?;
                    wheel
                }
                _ => Vec::new(),
            };
            let class = class_names
                .binary_search(&run.terrain)
                .map_err(|_| DataError::Layout {
                    path: dir.join("runs.csv"),
                    reason: format!("terrain {} of run {} vanished", run.terrain, run.run_id),
                })?;
            Ok(Recording {
                run_id: run.run_id.clone(),
                path,
                samples: csv.samples,
                has_gyro: csv.has_gyro,
                labels: Labels::Constant(class as u32),
                wheel,
            })
        })
        .collect::<Result<Vec<_>, DataError>>()?;
    Ok(Dataset {
        class_names,
        recordings,
        sources: vec![dir.to_path_buf()],
    })
}
