//! Data sets: BorealTC folders and generic IMU CSV files, read into
//! [`Dataset`]s of [`Recording`]s and cut into a [`WindowSet`] of feature rows.
//!
//! Every window keeps the run it came from ([`WindowSet::run`]), the group of
//! every grouped split (ALGORITHMS.md A5: consecutive windows share 28 samples,
//! so splits are made by runs, never by shuffling windows). Malformed input is
//! an error naming file, line, column and value ([`DataError`]).
//!
//! ```no_run
//! use terrain_dsp::FeatureConfig;
//! use terrain_eval::dataset::{Dataset, extract_windows, open};
//! let data: Dataset = open(&["data/borealtc-mini".into()])?;
//! let windows = extract_windows(&data, &FeatureConfig::default())?;
//! println!("{} windows of {} features", windows.len(), windows.dim());
//! # Ok::<(), terrain_eval::dataset::DataError>(())
//! ```

mod borealtc;
mod csv_cells;
mod csv_imu;
mod csv_wheel;
mod error;
mod recording;
mod windows;

use std::path::{Path, PathBuf};

use rayon::prelude::*;

pub use borealtc::{RunEntry, is_borealtc_dir, read_borealtc, read_borealtc_with, read_run_index};
pub use csv_imu::{FaultyRows, ImuCsv, read_imu_csv, read_imu_csv_with};
pub use csv_wheel::{
    WHEEL_GAP_LIMIT_S, check_same_clock, read_wheel_csv, read_wheel_csv_with, wheel_sibling,
};
pub use error::DataError;
pub use recording::{Dataset, Labels, Recording};
pub use windows::{WindowSet, extract_windows};

/// Reads IMU CSV files as one data set, one recording per file; class names are
/// the sorted distinct label cells over all files. A file `drive.csv` with a
/// `drive.wheel.csv` beside it ([`wheel_sibling`]) gets that file's wheel
/// readings. A faulty row is an error.
pub fn read_csv_files(paths: &[PathBuf]) -> Result<Dataset, DataError> {
    read_csv_files_with(paths, FaultyRows::Refuse)
}

/// [`read_csv_files`], faulty rows as `faulty` says.
pub fn read_csv_files_with(paths: &[PathBuf], faulty: FaultyRows) -> Result<Dataset, DataError> {
    let parsed: Vec<(ImuCsv, Vec<terrain_dsp::WheelReading>)> = paths
        .par_iter()
        .map(|p| {
            let imu = read_imu_csv_with(p, faulty)?;
            let sibling = wheel_sibling(p);
            let wheel = if sibling.is_file() {
                let wheel = read_wheel_csv_with(&sibling, faulty)?;
                check_same_clock(p, &imu.samples, &sibling, &wheel)?;
                wheel
            } else {
                Vec::new()
            };
            Ok((imu, wheel))
        })
        .collect::<Result<_, DataError>>()?;
    let mut class_names: Vec<String> = parsed
        .iter()
        .filter_map(|(c, _)| c.labels.as_ref())
        .flatten()
        .flatten()
        .cloned()
        .collect();
    class_names.sort();
    class_names.dedup();
    let recordings = parsed
        .into_iter()
        .zip(paths)
        .map(|((c, wheel), path)| {
            let labels = match c.labels {
                None => Labels::None,
                Some(cells) => Labels::PerSample(
                    cells
                        .iter()
                        .map(|l| {
                            l.as_ref()
                                .and_then(|l| class_names.binary_search(l).ok())
                                .map(|i| i as u32)
                        })
                        .collect(),
                ),
            };
            Recording {
                run_id: run_id_of(path),
                path: path.clone(),
                samples: c.samples,
                has_gyro: c.has_gyro,
                labels,
                wheel,
            }
        })
        .collect();
    Ok(Dataset {
        class_names,
        recordings,
        sources: paths.to_vec(),
    })
}

/// The run id of a recording read from `path`: its file stem (`imu_03` of
/// `SNOW/imu_03.csv`, `drive` of `drive.mcap`), or the whole path if it has none.
pub fn run_id_of(path: &Path) -> String {
    path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// Opens inputs as one data set: a single BorealTC folder (one holding
/// `runs.csv`), or one or more IMU CSV files. A faulty row is an error.
pub fn open(inputs: &[PathBuf]) -> Result<Dataset, DataError> {
    open_with(inputs, FaultyRows::Refuse)
}

/// [`open`], faulty rows as `faulty` says: [`FaultyRows::Keep`] reads a file
/// as `terraind --replay` does, for the sample checks of
/// [`extract_windows`] to reject and count.
pub fn open_with(inputs: &[PathBuf], faulty: FaultyRows) -> Result<Dataset, DataError> {
    match inputs {
        [] => Err(DataError::Layout {
            path: PathBuf::from("."),
            reason: "no input given".into(),
        }),
        [one] if one.is_dir() => {
            if is_borealtc_dir(one) {
                read_borealtc_with(one, faulty)
            } else {
                Err(DataError::Layout {
                    path: one.clone(),
                    reason: "a folder input must hold runs.csv (the BorealTC layout)".into(),
                })
            }
        }
        many => {
            if let Some(dir) = many.iter().find(|p| p.is_dir()) {
                return Err(DataError::Layout {
                    path: dir.clone(),
                    reason: "a folder cannot be mixed with other inputs".into(),
                });
            }
            let mut ids: Vec<String> = many.iter().map(|p| run_id_of(p)).collect();
            ids.sort();
            if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
                return Err(DataError::Layout {
                    path: PathBuf::from(&w[0]),
                    reason: "two input files have the same name, so their run ids would clash"
                        .into(),
                });
            }
            read_csv_files_with(many, faulty)
        }
    }
}
