//! The label timeline of BorealTC's mixed-terrain run, `MIXED/pro_00.csv`, as
//! realistic dwell times for [`Dwell::Segments`].
//!
//! The file has the columns `time,curL,curR,velL,velR,terrain` at ≈6.5 Hz; `terrain`
//! is `FLOORING`, `ASPHALT`, `SNOW` or empty where no label was given. Its IMU
//! recording is not in the data set, so only the timeline is used: the labelled
//! segments (maximal runs of consecutive samples with the same non-empty label)
//! and their durations. Only `time` and `terrain` are read; the wheel columns may
//! hold anything.
//!
//! **Durations.** Each sample stands for the time until the next sample. A
//! segment starts at its first sample's time and ends at the time of the first
//! sample after it; a segment that reaches the end of the file ends one sample step
//! (the last two times' difference) after its last sample, or at its last sample if
//! the file has a single row. Two segments with the same label separated by
//! unlabelled samples stay two segments.

use std::io;
use std::path::Path as FsPath;

use super::{Dwell, PathError};
use crate::input_file::open_regular;
use crate::limits::{LineLimit, MAX_HEADER_FIELDS, MAX_LINE_BYTES, line_too_long};

/// Location of the mixed-run timeline inside a BorealTC folder.
pub const BOREALTC_MIXED_TIMELINE: &str = "MIXED/pro_00.csv";

/// Default hop between windows, in seconds: 100 samples at 100 Hz (ALGORITHMS.md
/// §1.1), one window per second of travel.
pub const DEFAULT_HOP_S: f64 = 1.0;

/// A maximal run of consecutive samples with the same non-empty terrain label.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledSegment {
    /// The label as written in the file (trimmed), e.g. `"ASPHALT"`.
    pub terrain: String,
    /// Time of the segment's first sample, in seconds.
    pub start_s: f64,
    /// Duration in seconds (see the module docs for the rule at the end of the file).
    pub duration_s: f64,
    /// Number of samples.
    pub samples: usize,
}

/// The labelled segments of a mixed run, in time order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MixedTimeline {
    segments: Vec<LabelledSegment>,
}

impl MixedTimeline {
    /// Reads a timeline file with the `MIXED/pro_00.csv` layout.
    ///
    /// # Errors
    ///
    /// [`PathError::Io`] if the file cannot be opened, and every error of
    /// [`MixedTimeline::from_reader`], naming this file.
    pub fn read(file: &FsPath) -> Result<Self, PathError> {
        let reader = open_regular(file).map_err(|source| PathError::Io {
            file: file.to_path_buf(),
            source,
        })?;
        Self::from_reader(io::BufReader::new(reader), file)
    }

    /// Reads [`BOREALTC_MIXED_TIMELINE`] under a BorealTC folder.
    ///
    /// # Errors
    ///
    /// As [`MixedTimeline::read`].
    pub fn read_borealtc(root: &FsPath) -> Result<Self, PathError> {
        Self::read(&root.join(BOREALTC_MIXED_TIMELINE))
    }

    /// Parses timeline CSV from any reader; `file` only names the source in errors.
    ///
    /// Fields are trimmed. The header must have `time` and `terrain` columns; other
    /// columns are ignored.
    ///
    /// # Errors
    ///
    /// - [`PathError::MissingColumn`] if `time` or `terrain` is absent;
    /// - [`PathError::NotANumber`] if a `time` is not a finite number;
    /// - [`PathError::TimeNotIncreasing`] if a `time` is not after the previous one;
    /// - [`PathError::Csv`] for malformed CSV (e.g. a row with a different number of
    ///   fields than the header), a line longer than
    ///   [`crate::limits::MAX_LINE_BYTES`] or a header of more than
    ///   [`crate::limits::MAX_HEADER_FIELDS`] columns, and [`PathError::Io`] for
    ///   read failures.
    pub fn from_reader<R: io::Read>(reader: R, file: &FsPath) -> Result<Self, PathError> {
        let mut csv = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .from_reader(LineLimit::new(reader, MAX_LINE_BYTES));
        let csv_error = |err: csv::Error| -> PathError {
            let line = err.position().map_or(0, csv::Position::line);
            let message = err.to_string();
            if let csv::ErrorKind::Io(source) = err.kind()
                && let Some(long) = line_too_long(source)
            {
                return PathError::Csv {
                    file: file.to_path_buf(),
                    line: long.line,
                    message: long.to_string(),
                };
            }
            match err.into_kind() {
                csv::ErrorKind::Io(source) => PathError::Io {
                    file: file.to_path_buf(),
                    source,
                },
                _ => PathError::Csv {
                    file: file.to_path_buf(),
                    line,
                    message,
                },
            }
        };
        let headers = csv.headers().map_err(csv_error)?.clone();
        if headers.len() > MAX_HEADER_FIELDS {
            return Err(PathError::Csv {
                file: file.to_path_buf(),
                line: 1,
                message: format!(
                    "the header has {} columns, more than the {MAX_HEADER_FIELDS} accepted",
                    headers.len()
                ),
            });
        }
        let column = |name: &'static str| {
            headers
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| PathError::MissingColumn {
                    file: file.to_path_buf(),
                    column: name,
                })
        };
        let time_col = column("time")?;
        let terrain_col = column("terrain")?;

        let mut builder = SegmentBuilder::default();
        let mut record = csv::StringRecord::new();
        let mut previous_time: Option<f64> = None;
        while csv.read_record(&mut record).map_err(csv_error)? {
            let line = record.position().map_or(0, csv::Position::line);
            // Both columns exist in the header and the reader rejects rows of another
            // length, so these lookups only fail on a reader bug; treat as empty.
            let time_field = record.get(time_col).unwrap_or("");
            let terrain = record.get(terrain_col).unwrap_or("");
            let time = time_field
                .parse::<f64>()
                .ok()
                .filter(|t| t.is_finite())
                .ok_or_else(|| PathError::NotANumber {
                    file: file.to_path_buf(),
                    line,
                    column: "time",
                    value: time_field.to_owned(),
                })?;
            if let Some(previous) = previous_time
                && time <= previous
            {
                return Err(PathError::TimeNotIncreasing {
                    file: file.to_path_buf(),
                    line,
                    previous,
                    time,
                });
            }
            builder.sample(time, terrain);
            previous_time = Some(time);
        }
        Ok(Self {
            segments: builder.finish(),
        })
    }

    /// Builds a timeline from segments (e.g. a hand-written dwell profile).
    pub fn from_segments(segments: Vec<LabelledSegment>) -> Self {
        Self { segments }
    }

    /// The labelled segments, in time order.
    pub fn segments(&self) -> &[LabelledSegment] {
        &self.segments
    }

    /// The segments' lengths in windows at a hop of `hop_s` seconds:
    /// `max(1, round(duration_s / hop_s))` ([`DEFAULT_HOP_S`] = 1 s gives one
    /// window per second).
    ///
    /// # Errors
    ///
    /// [`PathError::InvalidParameter`] naming `hop_s` unless it is finite and > 0.
    pub fn lengths_in_windows(&self, hop_s: f64) -> Result<Vec<usize>, PathError> {
        if !hop_s.is_finite() || hop_s <= 0.0 {
            return Err(PathError::invalid(
                "hop_s",
                hop_s,
                "the hop must be finite and > 0 s",
            ));
        }
        Ok(self
            .segments
            .iter()
            // Saturating float-to-int cast; durations are finite and ≥ 0.
            .map(|s| ((s.duration_s / hop_s).round() as usize).max(1))
            .collect())
    }

    /// [`Dwell::Segments`] with [`MixedTimeline::lengths_in_windows`].
    ///
    /// # Errors
    ///
    /// As [`MixedTimeline::lengths_in_windows`], and
    /// [`PathError::InvalidParameter`] naming `dwell` if the timeline has no
    /// labelled segment.
    pub fn dwell(&self, hop_s: f64) -> Result<Dwell, PathError> {
        let lengths = self.lengths_in_windows(hop_s)?;
        if lengths.is_empty() {
            return Err(PathError::invalid(
                "dwell",
                "Segments([])",
                "the timeline has no labelled segment",
            ));
        }
        Ok(Dwell::Segments(lengths))
    }
}

/// Accumulates samples into labelled segments.
#[derive(Default)]
struct SegmentBuilder {
    done: Vec<LabelledSegment>,
    open: Option<LabelledSegment>,
    last_time: Option<f64>,
    last_step: Option<f64>,
}

impl SegmentBuilder {
    /// Adds a sample at `time` (after the previous one) with label `terrain`
    /// (empty = unlabelled).
    fn sample(&mut self, time: f64, terrain: &str) {
        if let Some(last) = self.last_time {
            self.last_step = Some(time - last);
        }
        self.last_time = Some(time);
        if let Some(open) = self.open.as_mut()
            && open.terrain == terrain
        {
            open.samples += 1;
            return;
        }
        if let Some(mut closed) = self.open.take() {
            // The segment ends where this sample starts.
            closed.duration_s = time - closed.start_s;
            self.done.push(closed);
        }
        if !terrain.is_empty() {
            self.open = Some(LabelledSegment {
                terrain: terrain.to_owned(),
                start_s: time,
                duration_s: 0.0,
                samples: 1,
            });
        }
    }

    /// Closes the last segment one sample step after the last sample.
    fn finish(mut self) -> Vec<LabelledSegment> {
        if let Some(mut open) = self.open.take() {
            let end = self.last_time.unwrap_or(open.start_s) + self.last_step.unwrap_or(0.0);
            open.duration_s = end - open.start_s;
            self.done.push(open);
        }
        self.done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "time,curL,curR,velL,velR,terrain\n";

    fn parse(body: &str) -> Result<MixedTimeline, PathError> {
        let text = format!("{HEADER}{body}");
        MixedTimeline::from_reader(text.as_bytes(), FsPath::new("test.csv"))
    }

    #[test]
    fn segments_are_runs_of_equal_non_empty_labels() {
        let timeline = parse(
            "0.0,0,0,0,0,\n\
             0.5,0,0,0,0,ASPHALT\n\
             1.0,0,0,0,0,ASPHALT\n\
             1.5,0,0,0,0,\n\
             2.0,0,0,0,0,SNOW\n\
             2.5,0,0,0,0,SNOW\n\
             3.0,0,0,0,0,ASPHALT\n",
        )
        .unwrap();
        let got: Vec<(&str, f64, f64, usize)> = timeline
            .segments()
            .iter()
            .map(|s| (s.terrain.as_str(), s.start_s, s.duration_s, s.samples))
            .collect();
        // The last segment runs to the end of the file: one step (0.5 s) long.
        assert_eq!(
            got,
            vec![
                ("ASPHALT", 0.5, 1.0, 2),
                ("SNOW", 2.0, 1.0, 2),
                ("ASPHALT", 3.0, 0.5, 1)
            ]
        );
        assert_eq!(timeline.lengths_in_windows(0.25).unwrap(), vec![4, 4, 2]);
        // 0.5 s at a 1 s hop rounds to 1 (half away from zero); 1 s is 1 window.
        assert_eq!(
            timeline.lengths_in_windows(DEFAULT_HOP_S).unwrap(),
            vec![1, 1, 1]
        );
        assert_eq!(timeline.lengths_in_windows(10.0).unwrap(), vec![1, 1, 1]);
        assert_eq!(
            timeline.dwell(0.25).unwrap(),
            Dwell::Segments(vec![4, 4, 2])
        );
    }

    #[test]
    fn same_label_after_a_gap_is_a_new_segment_and_whitespace_is_trimmed() {
        let timeline =
            parse("0,0,0,0,0,SNOW\n1,0,0,0,0, \n2,0,0,0,0, SNOW \n3,0,0,0,0,\n").unwrap();
        let got: Vec<(&str, f64, f64)> = timeline
            .segments()
            .iter()
            .map(|s| (s.terrain.as_str(), s.start_s, s.duration_s))
            .collect();
        assert_eq!(got, vec![("SNOW", 0.0, 1.0), ("SNOW", 2.0, 1.0)]);
    }

    #[test]
    fn a_single_row_has_zero_duration_and_one_window() {
        let timeline = parse("4.0,0,0,0,0,ICE\n").unwrap();
        assert_eq!(timeline.segments()[0].duration_s, 0.0);
        assert_eq!(timeline.lengths_in_windows(1.0).unwrap(), vec![1]);
    }

    #[test]
    fn empty_and_unlabelled_files_have_no_segments() {
        assert!(parse("").unwrap().segments().is_empty());
        let unlabelled = parse("0,0,0,0,0,\n1,0,0,0,0,\n").unwrap();
        assert!(unlabelled.segments().is_empty());
        assert!(matches!(
            unlabelled.dwell(1.0),
            Err(PathError::InvalidParameter { field: "dwell", .. })
        ));
    }

    #[test]
    fn missing_columns_are_named() {
        let text = "t,curL,curR,velL,velR,terrain\n0,0,0,0,0,\n";
        let err = MixedTimeline::from_reader(text.as_bytes(), FsPath::new("x.csv")).unwrap_err();
        assert!(
            matches!(err, PathError::MissingColumn { column: "time", .. }),
            "{err:?}"
        );
        let text = "time,curL\n0,0\n";
        let err = MixedTimeline::from_reader(text.as_bytes(), FsPath::new("x.csv")).unwrap_err();
        assert!(matches!(
            err,
            PathError::MissingColumn {
                column: "terrain",
                ..
            }
        ));
        assert_eq!(err.to_string(), "x.csv: the header has no column `terrain`");
    }

    #[test]
    fn non_numbers_name_line_column_and_value() {
        let err = parse("0.0,0,0,0,0,\nabc,0,0,0,0,SNOW\n").unwrap_err();
        match &err {
            PathError::NotANumber {
                line,
                column,
                value,
                ..
            } => assert_eq!((*line, *column, value.as_str()), (3, "time", "abc")),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            err.to_string(),
            "test.csv, line 3, column `time`: \"abc\" is not a finite number"
        );
        for bad in ["NaN", "inf", ""] {
            let err = parse(&format!("{bad},0,0,0,0,\n")).unwrap_err();
            assert!(
                matches!(err, PathError::NotANumber { line: 2, .. }),
                "{bad}: {err:?}"
            );
        }
    }

    #[test]
    fn time_must_increase() {
        let err = parse("0.0,0,0,0,0,\n1.0,0,0,0,0,\n1.0,0,0,0,0,\n").unwrap_err();
        assert!(
            matches!(
                err,
                PathError::TimeNotIncreasing {
                    line: 4,
                    previous: 1.0,
                    time: 1.0,
                    ..
                }
            ),
            "{err:?}"
        );
        let err = parse("2.0,0,0,0,0,\n1.0,0,0,0,0,\n").unwrap_err();
        assert!(err.to_string().contains("line 3"), "{err}");
    }

    #[test]
    fn malformed_rows_name_the_line() {
        let err = parse("0.0,0,0,0,0,\n1.0,0,0\n").unwrap_err();
        match &err {
            PathError::Csv { line, .. } => assert_eq!(*line, 3),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn hop_must_be_positive_and_finite() {
        let timeline = parse("0,0,0,0,0,SNOW\n").unwrap();
        for hop in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                timeline.lengths_in_windows(hop),
                Err(PathError::InvalidParameter { field: "hop_s", .. })
            ));
        }
    }

    #[test]
    fn read_names_a_missing_file() {
        let file = std::env::temp_dir().join(format!(
            "terrain-eval-paths-missing-{}.csv",
            std::process::id()
        ));
        let err = MixedTimeline::read(&file).unwrap_err();
        assert!(matches!(err, PathError::Io { .. }));
        assert!(
            err.to_string().contains("terrain-eval-paths-missing"),
            "{err}"
        );
    }

    // Issue #15 row 6: an endless line (here `/dev/zero`) is an error after
    // MAX_LINE_BYTES; a header wider than MAX_HEADER_FIELDS is refused.
    #[test]
    fn an_endless_line_and_a_wide_header_are_errors() {
        let e = MixedTimeline::from_reader(std::io::repeat(0), FsPath::new("zero.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("zero.csv, line 1") && e.contains("longer than"),
            "{e}"
        );
        let wide = format!("time,terrain{}\n", ",x".repeat(MAX_HEADER_FIELDS));
        let e = MixedTimeline::from_reader(wide.as_bytes(), FsPath::new("wide.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1026 columns"), "{e}");
        let cell = "9".repeat(100_000) + "x";
        let e = parse(&format!("{cell},0,0,0,0,SNOW\n"))
            .unwrap_err()
            .to_string();
        assert!(e.len() < 300 && e.contains("(100001 bytes)"), "{e}");
    }
}
