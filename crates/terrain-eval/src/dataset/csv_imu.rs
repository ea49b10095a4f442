//! Generic IMU CSV input (DESIGN.md "CSV input").
//!
//! A header row; time in seconds in a column named `time`, `t`, `t_s` or
//! `timestamp`; accelerations `ax, ay, az` (m/s²); angular rates `gx, gy, gz` or
//! `wx, wy, wz` (rad/s, optional); an optional label column `terrain` or `label`
//! (empty cells are unlabelled). Names are matched case-insensitively; other
//! columns are ignored. Every cell must be a number and time finite and at
//! least 0; otherwise the error names file, line, column and value.
//!
//! A row with a non-finite value or a time that does not increase is a
//! faulty sample; [`FaultyRows`] says what happens to it. [`read_imu_csv`]
//! refuses it (for the tools that want clean input). The engine's tools
//! (`--replay`, `features`, `train`) read it as it is, [`FaultyRows::Keep`],
//! like a faulty sample of a live source: the sample checks in front of the
//! framer (`terrain_dsp::SampleChecker`) reject and count it, the same way in
//! each of them, so they all cut the same windows from the file.
//!
//! **Limits** ([`crate::limits`]): a line or record longer than
//! [`MAX_LINE_BYTES`] or a header of more than [`MAX_HEADER_FIELDS`] columns
//! is an error before it is held in memory, and so is a header that names one
//! of the columns read here twice (e.g. `ax` at columns 2 and 5).

use std::path::Path;

use terrain_dsp::ImuReading;

use super::csv_cells::{CsvRow, TIME_NAMES, find, header_names};
use super::error::DataError;
use crate::input_file::open_regular;
use crate::limits::{LineLimit, MAX_LINE_BYTES, line_too_long};

const LABEL_NAMES: [&str; 2] = ["terrain", "label"];

/// What a reader does with a faulty row (a non-finite value, a time that does
/// not increase).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FaultyRows {
    /// An error naming the file, line, column and value (the default).
    #[default]
    Refuse,
    /// Read it as it is, for the sample checks to reject and count.
    Keep,
}

/// One parsed CSV file before class names are resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuCsv {
    /// The samples in file order; time strictly increasing and every value
    /// finite unless read with [`FaultyRows::Keep`].
    pub samples: Vec<ImuReading>,
    /// Whether angular-rate columns were present (else gyro values are NaN).
    pub has_gyro: bool,
    /// The raw label cell of each sample (`None` if empty), when a label column exists.
    pub labels: Option<Vec<Option<String>>>,
}

struct Columns {
    time: usize,
    time_name: String,
    accel: [usize; 3],
    gyro: Option<[usize; 3]>,
    label: Option<usize>,
    names: Vec<String>,
}

/// Every name this reader looks for; a header naming one twice is refused.
fn is_read(name: &str) -> bool {
    TIME_NAMES
        .iter()
        .chain(&LABEL_NAMES)
        .chain(&["ax", "ay", "az", "gx", "gy", "gz", "wx", "wy", "wz"])
        .any(|n| name.eq_ignore_ascii_case(n))
}

fn columns(path: &Path, header: &csv::StringRecord) -> Result<Columns, DataError> {
    let names = header_names(path, header, is_read)?;
    let missing = |wanted: &str| DataError::MissingColumn {
        path: path.to_path_buf(),
        wanted: wanted.to_string(),
        header: names.join(","),
    };
    let time = find(&names, &TIME_NAMES).ok_or_else(|| missing("time (or t, t_s, timestamp)"))?;
    let mut accel = [0; 3];
    for (slot, n) in accel.iter_mut().zip(["ax", "ay", "az"]) {
        *slot = find(&names, &[n]).ok_or_else(|| missing(n))?;
    }
    let gyro_g = ["gx", "gy", "gz"].map(|n| find(&names, &[n]));
    let gyro_w = ["wx", "wy", "wz"].map(|n| find(&names, &[n]));
    let gyro = match (gyro_g, gyro_w) {
        ([Some(x), Some(y), Some(z)], _) | (_, [Some(x), Some(y), Some(z)]) => Some([x, y, z]),
        ([None, None, None], [None, None, None]) => None,
        _ => return Err(missing("gx, gy, gz (or wx, wy, wz): only some are present")),
    };
    Ok(Columns {
        time_name: names[time].clone(),
        time,
        accel,
        gyro,
        label: find(&names, &LABEL_NAMES),
        names,
    })
}

/// The error for a failure of the CSV layer over a [`LineLimit`] reader.
pub(super) fn csv_error(path: &Path, e: csv::Error) -> DataError {
    if let csv::ErrorKind::Io(io) = e.kind()
        && let Some(long) = line_too_long(io)
    {
        return DataError::LineTooLong {
            path: path.to_path_buf(),
            line: long.line,
            limit: long.limit,
        };
    }
    DataError::Csv {
        path: path.to_path_buf(),
        line: e.position().map_or(1, |p| p.line()),
        message: e.to_string(),
    }
}

/// Reads one IMU CSV file; a faulty row is an error ([`FaultyRows::Refuse`]).
pub fn read_imu_csv(path: &Path) -> Result<ImuCsv, DataError> {
    read_imu_csv_with(path, FaultyRows::Refuse)
}

/// Reads one IMU CSV file, faulty rows as `faulty` says.
pub fn read_imu_csv_with(path: &Path, faulty: FaultyRows) -> Result<ImuCsv, DataError> {
    let keep = faulty == FaultyRows::Keep;
    let file = open_regular(path).map_err(|error| DataError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    // BorealTC files are 0.1–3 MB; a large buffer keeps syscalls off the profile.
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .buffer_capacity(1 << 20)
        .from_reader(LineLimit::new(file, MAX_LINE_BYTES));
    let csv_err = |e: csv::Error| csv_error(path, e);
    let header = reader.headers().map_err(csv_err)?.clone();
    let cols = columns(path, &header)?;

    let mut samples = Vec::new();
    let mut labels = cols.label.map(|_| Vec::new());
    let mut record = csv::ByteRecord::new();
    let mut previous: Option<(f64, u64)> = None;
    while reader.read_byte_record(&mut record).map_err(csv_err)? {
        let row = CsvRow::new(path, &record, &cols.names, keep)?;
        let line = row.line();
        let cell = |i: usize| row.number(i);
        let (t, t_ns) = row.time(cols.time)?;
        if let Some((prev_s, prev_ns)) = previous
            && t_ns <= prev_ns
            && !keep
        {
            return Err(DataError::TimeNotIncreasing {
                path: path.to_path_buf(),
                line,
                column: cols.time_name.clone(),
                value: t,
                previous: prev_s,
            });
        }
        previous = Some((t, t_ns));
        let accel = [
            cell(cols.accel[0])?,
            cell(cols.accel[1])?,
            cell(cols.accel[2])?,
        ];
        let gyro = match cols.gyro {
            Some([x, y, z]) => [cell(x)?, cell(y)?, cell(z)?],
            None => [f64::NAN; 3],
        };
        samples.push(ImuReading {
            timestamp_ns: t_ns,
            accel,
            gyro,
        });
        if let (Some(labels), Some(i)) = (labels.as_mut(), cols.label) {
            let text = String::from_utf8_lossy(row.raw(i));
            let text = text.trim();
            labels.push((!text.is_empty()).then(|| text.to_string()));
        }
    }
    if samples.is_empty() {
        return Err(DataError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(ImuCsv {
        samples,
        has_gyro: cols.gyro.is_some(),
        labels,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::limits::MAX_HEADER_FIELDS;
    use std::io::Write;

    pub(crate) fn temp_csv(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("terrain-eval-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::File::create(&path)
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
        path
    }

    #[test]
    fn reads_columns_in_any_order_with_labels() {
        let p = temp_csv(
            "ok.csv",
            "Label,az,ay,ax,T,wz,wy,wx,extra\nsnow,9.8,0.1,0.2,0.00,3,2,1,x\n,9.7,0.1,0.2,0.01,3,2,1,y\n",
        );
        let c = read_imu_csv(&p).unwrap();
        assert_eq!(c.samples.len(), 2);
        assert_eq!(c.samples[1].timestamp_ns, 10_000_000);
        assert_eq!(c.samples[0].accel, [0.2, 0.1, 9.8]);
        assert_eq!(c.samples[0].gyro, [1.0, 2.0, 3.0]);
        assert!(c.has_gyro);
        assert_eq!(c.labels, Some(vec![Some("snow".to_string()), None]));
    }

    #[test]
    fn gyro_is_optional() {
        let p = temp_csv("nogyro.csv", "time,ax,ay,az\n0,1,2,3\n");
        let c = read_imu_csv(&p).unwrap();
        assert!(!c.has_gyro && c.samples[0].gyro[0].is_nan());
        let p = temp_csv("halfgyro.csv", "time,ax,ay,az,gx\n0,1,2,3,4\n");
        assert!(matches!(
            read_imu_csv(&p),
            Err(DataError::MissingColumn { .. })
        ));
    }

    fn err(name: &str, text: &str) -> String {
        read_imu_csv(&temp_csv(name, text)).unwrap_err().to_string()
    }

    #[test]
    fn faulty_rows_are_kept_for_the_checks_or_refused() {
        // A NaN, an infinity, time going back and a duplicate time.
        let text = "time,ax,ay,az\n0,1,2,NaN\n0.02,inf,2,3\n0.01,1,2,3\n0.01,1,2,3\n";
        let p = temp_csv("faulty.csv", text);
        let c = read_imu_csv_with(&p, FaultyRows::Keep).unwrap();
        let t: Vec<u64> = c.samples.iter().map(|s| s.timestamp_ns).collect();
        assert_eq!(t, [0, 20_000_000, 10_000_000, 10_000_000]);
        assert!(c.samples[0].accel[2].is_nan());
        assert_eq!(c.samples[1].accel[0], f64::INFINITY);
        let e = read_imu_csv(&p).unwrap_err().to_string();
        assert!(
            e.contains("faulty.csv:2") && e.contains("not finite"),
            "{e}"
        );
        // A time that is not a number of seconds is an error either way.
        let p = temp_csv("nantime.csv", "time,ax,ay,az\n0,1,2,3\nNaN,1,2,3\n");
        let e = read_imu_csv_with(&p, FaultyRows::Keep)
            .unwrap_err()
            .to_string();
        assert!(e.contains(":3") && e.contains("not finite"), "{e}");
    }

    #[test]
    fn errors_name_file_line_column_value() {
        let e = err("nocol.csv", "time,ax,ay\n0,1,2\n");
        assert!(e.contains("nocol.csv") && e.contains("no column az"), "{e}");
        let e = err("notnum.csv", "time,ax,ay,az\n0,1,2,3\n0.01,1,x2,3\n");
        assert!(
            e.contains("notnum.csv:3") && e.contains("column ay") && e.contains("\"x2\""),
            "{e}"
        );
        let e = err("nan.csv", "time,ax,ay,az\n0,1,2,NaN\n");
        assert!(
            e.contains(":2") && e.contains("az") && e.contains("not finite"),
            "{e}"
        );
        let e = err("inf.csv", "time,ax,ay,az\n0,inf,2,3\n");
        assert!(e.contains("ax") && e.contains("not finite"), "{e}");
        let e = err(
            "back.csv",
            "time,ax,ay,az\n0,1,2,3\n0.02,1,2,3\n0.01,1,2,3\n",
        );
        assert!(
            e.contains("back.csv:4") && e.contains("0.01") && e.contains("previous row: 0.02"),
            "{e}"
        );
        let e = err("dup.csv", "t,ax,ay,az\n0.5,1,2,3\n0.5,1,2,3\n");
        assert!(e.contains("does not increase"), "{e}");
        let e = err("neg.csv", "t,ax,ay,az\n-1,1,2,3\n");
        assert!(e.contains("negative"), "{e}");
        let e = err("empty.csv", "t,ax,ay,az\n");
        assert!(e.contains("no data rows"), "{e}");
        let e = err("ragged.csv", "t,ax,ay,az\n0,1,2,3\n0.01,1,2\n");
        assert!(e.contains("ragged.csv:3"), "{e}");
        let missing = std::env::temp_dir().join("terrain-eval-no-such-file.csv");
        let e = read_imu_csv(&missing).unwrap_err().to_string();
        assert!(e.contains("terrain-eval-no-such-file.csv"), "{e}");
    }

    // Issue #15 row 6: an endless line without a newline (`/dev/zero` as
    // input) is an error after MAX_LINE_BYTES, not an abort on memory. A
    // device is now refused before it is opened (`input_file`); a regular
    // file holding one line longer than the limit stands in for it.
    #[cfg(unix)]
    #[test]
    fn an_endless_line_is_an_error() {
        let e = read_imu_csv(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a regular file"), "{e}");
        let path =
            std::env::temp_dir().join(format!("terrain-eval-endless-{}.csv", std::process::id()));
        std::fs::write(&path, vec![b'0'; MAX_LINE_BYTES + 10]).unwrap();
        let e = read_imu_csv(&path).unwrap_err();
        let _ = std::fs::remove_file(&path);
        assert!(
            matches!(
                e,
                DataError::LineTooLong {
                    line: 1,
                    limit: MAX_LINE_BYTES,
                    ..
                }
            ),
            "{e}"
        );
        // A long data line names its own line.
        let long = format!(
            "time,ax,ay,az\n0,1,2,3\n0.01,{},2,3\n",
            "1".repeat(MAX_LINE_BYTES)
        );
        let e = err("longline.csv", &long);
        assert!(
            e.contains("longline.csv:3") && e.contains("longer than"),
            "{e}"
        );
    }

    // Issue #15 row 5: a header of 52 M fields was collected into a
    // Vec<String>; a header wider than MAX_HEADER_FIELDS is refused before,
    // and one longer than a line too.
    #[test]
    fn a_wide_header_is_refused() {
        let wide = format!("time,ax,ay,az{}\n0,1,2,3\n", ",x".repeat(MAX_HEADER_FIELDS));
        let e = read_imu_csv(&temp_csv("wide.csv", &wide)).unwrap_err();
        assert!(
            matches!(e, DataError::TooManyColumns { columns, limit: MAX_HEADER_FIELDS, .. } if columns == MAX_HEADER_FIELDS + 4),
            "{e}"
        );
        let huge = format!("time,ax,ay,az{}\n0,1,2,3\n", ",".repeat(MAX_LINE_BYTES));
        let e = read_imu_csv(&temp_csv("huge.csv", &huge)).unwrap_err();
        assert!(matches!(e, DataError::LineTooLong { line: 1, .. }), "{e}");
        // At the limit it is read.
        let at = format!(
            "time,ax,ay,az{}\n0,1,2,3{}\n",
            ",x".repeat(MAX_HEADER_FIELDS - 4),
            ",".repeat(MAX_HEADER_FIELDS - 4)
        );
        assert_eq!(
            read_imu_csv(&temp_csv("at.csv", &at))
                .unwrap()
                .samples
                .len(),
            1
        );
    }

    // Issue #15 row 14b: duplicate header names were accepted, first wins.
    #[test]
    fn a_column_named_twice_is_refused_with_both_positions() {
        let e = err("dupcol.csv", "time,ax,ay,az,AX\n0,1,2,3,4\n");
        assert!(
            e.contains("dupcol.csv") && e.contains("\"AX\"") && e.contains("positions 2 and 5"),
            "{e}"
        );
        let e = err("duptime.csv", "time,ax,ay,az, time\n0,1,2,3,4\n");
        assert!(e.contains("positions 1 and 5"), "{e}");
        // Columns the reader does not read may repeat.
        let c = read_imu_csv(&temp_csv(
            "dupextra.csv",
            "time,ax,ay,az,x,x,,\n0,1,2,3,4,5,,\n",
        ))
        .unwrap();
        assert_eq!(c.samples[0].accel, [1.0, 2.0, 3.0]);
    }

    // Issue #15 row 10: a 100 MB cell was quoted whole on stderr; the
    // message quotes MAX_QUOTED_CHARS characters and the length.
    #[test]
    fn a_long_bad_value_is_quoted_in_part() {
        let cell = "y".repeat(200_000);
        let e = err("bigcell.csv", &format!("time,ax,ay,az\n0,1,{cell},3\n"));
        assert!(
            e.len() < 300,
            "{} bytes: {}",
            e.len(),
            &e[..300.min(e.len())]
        );
        assert!(
            e.contains("bigcell.csv:2")
                && e.contains("column ay")
                && e.contains(&format!(
                    "{:?}… (200000 bytes)",
                    "y".repeat(crate::limits::MAX_QUOTED_CHARS)
                )),
            "{e}"
        );
    }
}
