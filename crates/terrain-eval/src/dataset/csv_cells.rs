//! What the IMU and wheel CSV readers share: the header's names (limit,
//! duplicates, the time column's names) and the cells of one data row (the
//! record's length limit, a numeric cell whose error names file, line,
//! column and value, and the time column validated into nanoseconds).

use std::path::Path;

use super::error::DataError;
use crate::limits::{MAX_HEADER_FIELDS, MAX_RECORD_BYTES};

/// Names of the time column, in seconds (the first present is used).
pub(super) const TIME_NAMES: [&str; 4] = ["time", "t", "t_s", "timestamp"];

/// The first column of `header` named one of `names` (case-insensitive).
pub(super) fn find(header: &[String], names: &[&str]) -> Option<usize> {
    names
        .iter()
        .find_map(|n| header.iter().position(|h| h.eq_ignore_ascii_case(n)))
}

/// The header's column names, trimmed; refuses more than
/// [`MAX_HEADER_FIELDS`] columns and a name that `checked` accepts twice
/// (case-insensitive: which of the two would be read is ambiguous).
pub(super) fn header_names(
    path: &Path,
    header: &csv::StringRecord,
    checked: impl Fn(&str) -> bool,
) -> Result<Vec<String>, DataError> {
    if header.len() > MAX_HEADER_FIELDS {
        return Err(DataError::TooManyColumns {
            path: path.to_path_buf(),
            columns: header.len(),
            limit: MAX_HEADER_FIELDS,
        });
    }
    let names: Vec<String> = header.iter().map(|h| h.trim().to_string()).collect();
    for (second, name) in names.iter().enumerate() {
        if !checked(name) {
            continue;
        }
        if let Some(first) = names[..second]
            .iter()
            .position(|n| n.eq_ignore_ascii_case(name))
        {
            return Err(DataError::DuplicateColumn {
                path: path.to_path_buf(),
                name: name.clone(),
                first: first + 1,
                second: second + 1,
            });
        }
    }
    Ok(names)
}

/// One data row of a CSV file being read.
pub(super) struct CsvRow<'r> {
    path: &'r Path,
    record: &'r csv::ByteRecord,
    names: &'r [String],
    line: u64,
    keep: bool,
}

impl<'r> CsvRow<'r> {
    /// The row of `record` (its columns named by `names`); refuses a record
    /// longer than [`MAX_RECORD_BYTES`]. With `keep`, a non-finite value is
    /// returned for the sample checks to judge rather than refused.
    pub(super) fn new(
        path: &'r Path,
        record: &'r csv::ByteRecord,
        names: &'r [String],
        keep: bool,
    ) -> Result<Self, DataError> {
        let line = record.position().map_or(0, |p| p.line());
        if record.as_slice().len() > MAX_RECORD_BYTES {
            return Err(DataError::LineTooLong {
                path: path.to_path_buf(),
                line,
                limit: MAX_RECORD_BYTES,
            });
        }
        Ok(CsvRow {
            path,
            record,
            names,
            line,
            keep,
        })
    }

    /// The file line of the row.
    pub(super) fn line(&self) -> u64 {
        self.line
    }

    /// The raw text of cell `i` (empty if the row is short).
    pub(super) fn raw(&self, i: usize) -> &'r [u8] {
        self.record.get(i).unwrap_or_default()
    }

    /// Cell `i` as a number.
    pub(super) fn number(&self, i: usize) -> Result<f64, DataError> {
        let raw = self.raw(i);
        let bad = |reason| DataError::BadValue {
            path: self.path.to_path_buf(),
            line: self.line,
            column: self.names[i].clone(),
            value: String::from_utf8_lossy(raw).into_owned(),
            reason,
        };
        // fast-float2 parses the shortest-round-trip decimals of IMU logs
        // about 1.5× faster than `str::parse`, and the float parsing is most
        // of the time spent reading a data set.
        let v: f64 = fast_float2::parse(raw.trim_ascii()).map_err(|_| bad("is not a number"))?;
        if v.is_finite() || self.keep {
            Ok(v)
        } else {
            Err(bad("is not finite"))
        }
    }

    /// The error of time `t` (seconds) in column `i`.
    pub(super) fn bad_time(&self, i: usize, t: f64, reason: &'static str) -> DataError {
        DataError::BadValue {
            path: self.path.to_path_buf(),
            line: self.line,
            column: self.names[i].clone(),
            value: t.to_string(),
            reason,
        }
    }

    /// The time in column `i`: seconds, finite, ≥ 0 and below 1.8e10 (2^64
    /// ns is 584 years; seconds since the Unix epoch fit easily), and the
    /// same in nanoseconds.
    pub(super) fn time(&self, i: usize) -> Result<(f64, u64), DataError> {
        let t = self.number(i)?;
        if !t.is_finite() {
            return Err(self.bad_time(i, t, "is not finite"));
        }
        if t < 0.0 {
            return Err(self.bad_time(i, t, "is negative (time is in seconds from a start ≥ 0)"));
        }
        if t >= 1.8e10 {
            return Err(self.bad_time(i, t, "is too large for nanoseconds in u64"));
        }
        Ok((t, (t * 1e9).round() as u64))
    }
}
