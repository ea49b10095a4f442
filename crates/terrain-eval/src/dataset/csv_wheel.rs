//! Wheel-service CSV input: BorealTC's `pro_XX.csv` and a generic wheel CSV.
//!
//! A header row; time in seconds in a column named as the IMU CSV's (`time`,
//! `t`, `t_s` or `timestamp`), **on the IMU's clock**; wheel velocities (m/s)
//! in the columns whose names start with `vel`, and motor currents (A) or
//! efforts in those starting with `cur` or `effort`, each group in header
//! order, **left first** (BorealTC: `time, curL, curR, velL, velR`). At least
//! one group must be present; with both, they have the same number of
//! columns, 1 to 4 (`terrain_dsp::MAX_WHEELS`). Names are matched
//! case-insensitively; other columns are ignored.
//!
//! A generic IMU CSV `drive.csv` takes its wheel data from `drive.wheel.csv`
//! beside it, if that file exists ([`wheel_sibling`]); a BorealTC run from
//! the file in its `runs.csv` column `pro_file`, if the column and cell are
//! there.
//!
//! **Bad input.** Read with [`FaultyRows::Refuse`], a non-finite value, a
//! time that does not increase, or a **gap** (a step of more than
//! [`WHEEL_GAP_LIMIT_S`] = 1 s, the default `wheel.max_age_ms`) is an error
//! naming the file, line, column and value. Read with [`FaultyRows::Keep`]
//! (the engine's tools), such rows are kept as they are: the wheel ring of
//! the windowing (`terrain_dsp::WheelTrack`) refuses and counts a NaN or a
//! time that does not increase exactly as the live engine does, and the
//! windows inside a gap have no wheel reading within the maximum age, so they
//! are stale (degraded) by the wheel features' rule. Either way, a wheel file
//! whose time range does not overlap its IMU file's is refused
//! ([`check_same_clock`]): it is on another clock, and aligning it by
//! timestamp would pair the wrong readings.

use std::path::{Path, PathBuf};

use terrain_dsp::{ImuReading, MAX_WHEELS, WHEEL_EFFORT_VALID, WHEEL_VELOCITY_VALID, WheelReading};

use super::csv_cells::{CsvRow, TIME_NAMES, find, header_names};
use super::csv_imu::{FaultyRows, csv_error};
use super::error::DataError;
use crate::input_file::open_regular;
use crate::limits::{LineLimit, MAX_LINE_BYTES};

/// The longest step between two wheel readings that is not a gap, s (the
/// default maximum age of the wheel features).
pub const WHEEL_GAP_LIMIT_S: f64 = 1.0;

/// The wheel file of a generic IMU CSV: `drive.wheel.csv` for `drive.csv`.
pub fn wheel_sibling(imu_path: &Path) -> PathBuf {
    let stem = imu_path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    imu_path.with_file_name(format!("{stem}.wheel.csv"))
}

struct Columns {
    time: usize,
    time_name: String,
    velocity: Vec<usize>,
    effort: Vec<usize>,
    names: Vec<String>,
}

fn columns(path: &Path, header: &csv::StringRecord) -> Result<Columns, DataError> {
    let names = header_names(path, header, |_| true)?;
    let missing = |wanted: &str| DataError::MissingColumn {
        path: path.to_path_buf(),
        wanted: wanted.to_string(),
        header: names.join(","),
    };
    let time = find(&names, &TIME_NAMES).ok_or_else(|| missing("time (or t, t_s, timestamp)"))?;
    let starts = |h: &str, p: &str| h.len() >= p.len() && h[..p.len()].eq_ignore_ascii_case(p);
    let velocity: Vec<usize> = (0..names.len())
        .filter(|&i| starts(&names[i], "vel"))
        .collect();
    let effort: Vec<usize> = (0..names.len())
        .filter(|&i| starts(&names[i], "cur") || starts(&names[i], "effort"))
        .collect();
    if velocity.is_empty() && effort.is_empty() {
        return Err(missing(
            "vel* (wheel velocities) or cur*/effort* (motor currents), left first",
        ));
    }
    let n = velocity.len().max(effort.len());
    if n > MAX_WHEELS {
        return Err(DataError::Layout {
            path: path.to_path_buf(),
            reason: format!("{n} wheel columns per group, at most {MAX_WHEELS} are read"),
        });
    }
    if !velocity.is_empty() && !effort.is_empty() && velocity.len() != effort.len() {
        return Err(DataError::Layout {
            path: path.to_path_buf(),
            reason: format!(
                "{} velocity columns but {} current/effort columns; they must pair up, left first",
                velocity.len(),
                effort.len()
            ),
        });
    }
    Ok(Columns {
        time_name: names[time].clone(),
        time,
        velocity,
        effort,
        names,
    })
}

/// Reads one wheel CSV file, faulty rows as `faulty` says (see the module
/// docs).
pub fn read_wheel_csv_with(
    path: &Path,
    faulty: FaultyRows,
) -> Result<Vec<WheelReading>, DataError> {
    let keep = faulty == FaultyRows::Keep;
    let file = open_regular(path).map_err(|error| DataError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(LineLimit::new(file, MAX_LINE_BYTES));
    let csv_err = |e: csv::Error| csv_error(path, e);
    let header = reader.headers().map_err(csv_err)?.clone();
    let cols = columns(path, &header)?;
    let n_wheels = cols.velocity.len().max(cols.effort.len());
    let mut flags = 0;
    if !cols.velocity.is_empty() {
        flags |= WHEEL_VELOCITY_VALID;
    }
    if !cols.effort.is_empty() {
        flags |= WHEEL_EFFORT_VALID;
    }
    let mut out = Vec::new();
    let mut record = csv::ByteRecord::new();
    let mut previous: Option<(f64, u64)> = None;
    while reader.read_byte_record(&mut record).map_err(csv_err)? {
        let row = CsvRow::new(path, &record, &cols.names, keep)?;
        let line = row.line();
        let cell = |i: usize| row.number(i);
        let (t, t_ns) = row.time(cols.time)?;
        if let Some((prev_s, prev_ns)) = previous
            && !keep
        {
            if t_ns <= prev_ns {
                return Err(DataError::TimeNotIncreasing {
                    path: path.to_path_buf(),
                    line,
                    column: cols.time_name.clone(),
                    value: t,
                    previous: prev_s,
                });
            }
            if t - prev_s > WHEEL_GAP_LIMIT_S {
                return Err(row.bad_time(
                    cols.time,
                    t,
                    "is more than 1 s after the previous reading: a gap in the wheel data",
                ));
            }
        }
        previous = Some((t, t_ns));
        let mut w = WheelReading {
            timestamp_ns: t_ns,
            n_wheels: n_wheels as u32,
            flags,
            ..WheelReading::default()
        };
        for (slot, &i) in w.velocity.iter_mut().zip(&cols.velocity) {
            *slot = cell(i)?;
        }
        for (slot, &i) in w.effort.iter_mut().zip(&cols.effort) {
            *slot = cell(i)?;
        }
        out.push(w);
    }
    if out.is_empty() {
        return Err(DataError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(out)
}

/// Reads one wheel CSV file; a faulty row is an error.
pub fn read_wheel_csv(path: &Path) -> Result<Vec<WheelReading>, DataError> {
    read_wheel_csv_with(path, FaultyRows::Refuse)
}

/// Refuses wheel readings on another clock than their IMU samples: their
/// time ranges must overlap.
pub fn check_same_clock(
    imu_path: &Path,
    imu: &[ImuReading],
    wheel_path: &Path,
    wheel: &[WheelReading],
) -> Result<(), DataError> {
    let (Some(i0), Some(i1), Some(w0), Some(w1)) =
        (imu.first(), imu.last(), wheel.first(), wheel.last())
    else {
        return Ok(());
    };
    let (i0, i1) = (i0.timestamp_ns, i1.timestamp_ns.max(i0.timestamp_ns));
    let (w0, w1) = (w0.timestamp_ns, w1.timestamp_ns.max(w0.timestamp_ns));
    if w1 < i0 || w0 > i1 {
        let s = |t: u64| t as f64 * 1e-9;
        return Err(DataError::Layout {
            path: wheel_path.to_path_buf(),
            reason: format!(
                "wheel time {:.3} s to {:.3} s does not overlap the IMU's {:.3} s to {:.3} s ({}): another clock",
                s(w0),
                s(w1),
                s(i0),
                s(i1),
                imu_path.display()
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::csv_imu::tests::temp_csv;

    #[test]
    fn reads_borealtc_and_generic_layouts() {
        let p = temp_csv(
            "pro.csv",
            "time,curL,curR,velL,velR\n0.0,0.86,-0.59,0.19,0.2\n0.15384615384615385,10.18,2.04,0.23,-0.22\n",
        );
        let w = read_wheel_csv(&p).unwrap();
        assert_eq!(w.len(), 2);
        assert_eq!(w[1].timestamp_ns, 153_846_154);
        assert_eq!(w[0].velocities(), [0.19, 0.2]);
        assert_eq!(w[0].efforts(), [0.86, -0.59]);
        assert!(w[0].complete());
        // Generic: `t`, effort names, extra columns, velocities only.
        let p = temp_csv(
            "g.wheel.csv",
            "x,T,effort_l,effort_r,vel_l,vel_r\n1,0.5,1,2,3,4\n",
        );
        let w = read_wheel_csv(&p).unwrap();
        assert_eq!(
            (w[0].velocities(), w[0].efforts()),
            (&[3.0, 4.0][..], &[1.0, 2.0][..])
        );
        let p = temp_csv("v.wheel.csv", "time,vel_left,vel_right\n0,1,2\n");
        let w = read_wheel_csv(&p).unwrap();
        assert_eq!((w[0].flags, w[0].n_wheels), (WHEEL_VELOCITY_VALID, 2));
        assert_eq!(
            wheel_sibling(Path::new("a/drive.csv")),
            Path::new("a/drive.wheel.csv")
        );
    }

    fn err(name: &str, text: &str) -> String {
        read_wheel_csv(&temp_csv(name, text))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bad_input_names_file_line_and_value() {
        let e = err(
            "nan.csv",
            "time,curL,curR,velL,velR\n0,1,2,3,4\n0.1,1,NaN,3,4\n",
        );
        assert!(
            e.contains("nan.csv:3") && e.contains("curR") && e.contains("NaN"),
            "{e}"
        );
        let e = err("back.csv", "time,velL,velR\n0,1,2\n0.2,1,2\n0.1,1,2\n");
        assert!(
            e.contains("back.csv:4") && e.contains("0.1") && e.contains("does not increase"),
            "{e}"
        );
        let e = err("gap.csv", "time,velL,velR\n0,1,2\n0.2,1,2\n1.5,1,2\n");
        assert!(
            e.contains("gap.csv:4") && e.contains("1.5") && e.contains("gap"),
            "{e}"
        );
        let e = err("none.csv", "time,ax\n0,1\n");
        assert!(e.contains("vel*"), "{e}");
        let e = err("odd.csv", "time,velL,velR,curL\n0,1,2,3\n");
        assert!(e.contains("2 velocity columns but 1"), "{e}");
        let e = err(
            "five.csv",
            "time,v1,vel1,vel2,vel3,vel4,vel5\n0,0,1,2,3,4,5\n",
        );
        assert!(e.contains("at most 4"), "{e}");
        let e = err("empty.csv", "time,velL\n");
        assert!(e.contains("no data rows"), "{e}");
        // Kept for the wheel ring to refuse and count.
        let p = temp_csv(
            "keep.csv",
            "time,velL,velR\n0,1,2\n0.1,NaN,2\n0.05,1,2\n3,1,2\n",
        );
        let w = read_wheel_csv_with(&p, FaultyRows::Keep).unwrap();
        assert_eq!(w.len(), 4);
        assert!(w[1].velocity[0].is_nan());
    }

    #[test]
    fn another_clock_is_refused() {
        let imu: Vec<ImuReading> = (0..100)
            .map(|i| ImuReading {
                timestamp_ns: i * 10_000_000,
                ..ImuReading::default()
            })
            .collect();
        let at = |s: f64| WheelReading::two_sided((s * 1e9) as u64, [0.0; 2], [0.0; 2]);
        let (ip, wp) = (Path::new("imu.csv"), Path::new("pro.csv"));
        assert!(check_same_clock(ip, &imu, wp, &[at(0.5), at(1.5)]).is_ok());
        let e = check_same_clock(ip, &imu, wp, &[at(1e6), at(1e6 + 1.0)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("pro.csv")
                && e.contains("1000000.000 s")
                && e.contains("0.990 s")
                && e.contains("another clock"),
            "{e}"
        );
    }
}
