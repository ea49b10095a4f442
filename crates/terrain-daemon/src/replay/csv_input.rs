//! CSV input of a replay: an IMU CSV (or a BorealTC run file) with its
//! labels (a label column, or the run's terrain) and its wheel-service
//! readings (`X.wheel.csv` beside `X.csv`, or the run's `pro_file`),
//! interleaved with the samples by time as a recording of the live daemon
//! would hold them.

use std::path::{Path, PathBuf};

use terrain_dsp::Channel;
use terrain_eval::dataset::{
    FaultyRows, RunEntry, check_same_clock, is_borealtc_dir, read_imu_csv_with, read_run_index,
    read_wheel_csv_with, wheel_sibling,
};
use terrain_filter::model::Model;
use terrain_msgs::ImuSample;

use super::Run;
use super::coherence::Truth;
use crate::error::Error;
use crate::ingest::wheel_state;
use crate::recording::wheel_record_of;

impl Run<'_> {
    pub(super) fn read_csv(&mut self, model: &Model) -> Result<(), Error> {
        let path = &self.job.input;
        // Faulty rows are samples for the checks, as in `features` and `train`.
        let csv = read_imu_csv_with(path, FaultyRows::Keep)?;
        let gyro_used: Vec<&Channel> = model
            .features
            .channels
            .iter()
            .filter(|c| matches!(c, Channel::Gx | Channel::Gy | Channel::Gz))
            .collect();
        if !csv.has_gyro && !gyro_used.is_empty() {
            return Err(Error::Incompatible {
                path: path.clone(),
                detail: format!(
                    "the model uses angular rates ({}) but the file has no gx,gy,gz (or wx,wy,wz) columns",
                    gyro_used
                        .iter()
                        .map(|c| c.to_string())
                        .collect::<Vec<_>>()
                        .join(",")
                ),
            });
        }
        self.report.inputs.push(path.clone());
        let mut wheel_readings = Vec::new();
        let mut wheel = self.csv_wheel(
            path,
            &csv,
            model.features.needs_wheel(),
            &mut wheel_readings,
        )?;
        let sample_labels = self.csv_labels(path, &csv)?;
        let flags = ImuSample::ACCEL_VALID
            | if csv.has_gyro {
                ImuSample::GYRO_VALID
            } else {
                0
            };
        for (i, r) in csv.samples.iter().enumerate() {
            if i.is_multiple_of(4096) && self.stopped() {
                break;
            }
            let s = ImuSample {
                timestamp_ns: r.timestamp_ns,
                seq: i as u64,
                accel: r.accel,
                gyro: r.gyro,
                flags,
                reserved: 0,
            };
            if let (Some(t), Some(labels)) = (self.truth.as_mut(), sample_labels.as_ref()) {
                t.samples
                    .push((r.timestamp_ns, labels.get(i).copied().flatten()));
            }
            // The wheel readings up to this sample's time go first, in the
            // order a recording of the live daemon would hold them.
            while let Some(w) = wheel.next_if(|w| w.timestamp_ns <= r.timestamp_ns) {
                let record = wheel_record_of(&wheel_state(w, self.wheel_seq), w.timestamp_ns);
                self.wheel(&record, None)?;
            }
            self.sample(&s, r.timestamp_ns)?;
        }
        for w in wheel {
            let record = wheel_record_of(&wheel_state(w, self.wheel_seq), w.timestamp_ns);
            self.wheel(&record, None)?;
        }
        self.pipeline.flush_wheels();
        Ok(())
    }

    /// The wheel-service readings of a CSV input: `drive.wheel.csv` beside
    /// `drive.csv`, or a BorealTC run's `pro_file`. A model that needs them
    /// is refused without them, and a wheel file that does not read (or is
    /// on another clock) is an error for it; for an IMU-only model the wheel
    /// file only goes to an MCAP output, so a bad one is a warning.
    fn csv_wheel<'w>(
        &mut self,
        path: &Path,
        csv: &terrain_eval::dataset::ImuCsv,
        needs_wheel: bool,
        wheel: &'w mut Vec<terrain_dsp::WheelReading>,
    ) -> Result<std::iter::Peekable<std::slice::Iter<'w, terrain_dsp::WheelReading>>, Error> {
        let file = match borealtc_run(path)? {
            Some((root, run)) => run.pro_file.map(|p| root.join(p)),
            None => Some(wheel_sibling(path)),
        }
        .filter(|p| p.is_file());
        let read = file.as_ref().map(|p| {
            read_wheel_csv_with(p, FaultyRows::Keep)
                .and_then(|w| check_same_clock(path, &csv.samples, p, &w).map(|()| w))
        });
        match (read, needs_wheel) {
            (None, true) => {
                return Err(Error::Incompatible {
                    path: path.to_path_buf(),
                    detail: format!(
                        "the model uses wheel features (wheel.*) but this input has no \
                         wheel-service data: expected {} beside it (or a BorealTC run with a \
                         pro_file); replay it with an IMU-only model",
                        wheel_sibling(path).display()
                    ),
                });
            }
            (None, false) => {}
            (Some(Err(e)), true) => return Err(e.into()),
            (Some(Err(e)), false) => self.report.warnings.push(format!(
                "wheel-service data not replayed (the model does not use it): {e}"
            )),
            (Some(Ok(w)), _) => {
                if let Some(p) = file {
                    self.report.inputs.push(p);
                }
                *wheel = w;
            }
        }
        Ok(wheel.iter().peekable())
    }

    /// The class of every sample of a CSV input: its label column, or a
    /// BorealTC run's terrain; `None` (and no truth) for an unlabelled file.
    fn csv_labels(
        &mut self,
        path: &Path,
        csv: &terrain_eval::dataset::ImuCsv,
    ) -> Result<Option<Vec<Option<u32>>>, Error> {
        let mut truth = Truth::default();
        let names = &self.class_names;
        let labels = if let Some(cells) = &csv.labels {
            cells
                .iter()
                .map(|c| c.as_deref().and_then(|c| truth.class_of(names, c)))
                .collect()
        } else {
            let Some(terrain) = borealtc_terrain(path)? else {
                return Ok(None);
            };
            let class = truth.class_of(names, &terrain);
            vec![class; csv.samples.len()]
        };
        self.truth = Some(truth);
        Ok(Some(labels))
    }
}

/// The terrain of a BorealTC run file (`<dir>/<CLASS>/imu_XX.csv` listed in
/// `<dir>/runs.csv`), or `None` for any other file.
fn borealtc_terrain(path: &Path) -> Result<Option<String>, Error> {
    Ok(borealtc_run(path)?.map(|(_, run)| run.terrain))
}

/// The BorealTC folder and `runs.csv` row of a run file
/// (`<dir>/<CLASS>/imu_XX.csv`), or `None` for any other file.
fn borealtc_run(path: &Path) -> Result<Option<(PathBuf, RunEntry)>, Error> {
    let (Some(class_dir), Some(file)) = (path.parent(), path.file_name()) else {
        return Ok(None);
    };
    let (Some(root), Some(class)) = (class_dir.parent(), class_dir.file_name()) else {
        return Ok(None);
    };
    if !is_borealtc_dir(root) {
        return Ok(None);
    }
    let rel = Path::new(class).join(file);
    Ok(read_run_index(root)?
        .into_iter()
        .find(|r| Path::new(&r.imu_file) == rel)
        .map(|r| (root.to_path_buf(), r)))
}
