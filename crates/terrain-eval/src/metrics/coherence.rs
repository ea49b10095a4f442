//! Temporal coherence of a filtered class sequence (issue #13): how often it
//! changes against the truth, how much of it is short wrong blips, and how long
//! it takes to follow a true change of terrain.
//!
//! TPR counts windows and is blind to *where* the errors are: ten isolated
//! wrong windows on a drive and one late switch of ten windows score the same,
//! but the first is a flickering estimate and the second a steady one. These
//! measures separate them. Inputs are the true class per window `truth`, the
//! estimated (filtered, or single-observation) class per window `pred`, in
//! path order, and the window times in seconds `times` (non-decreasing; for a
//! path joined from several runs, the position × the hop). Definitions:
//!
//! - **changes** of a sequence: indices `i ≥ 1` with `x[i] ≠ x[i−1]`;
//!   **segments** = changes + 1 (maximal stretches of one class). Reported for
//!   the truth and for `pred`.
//! - **short wrong windows**: windows `i` with `pred[i] ≠ truth[i]` whose
//!   `pred` segment (the maximal stretch of equal `pred` containing `i`) has
//!   fewer than [`CoherenceParams::short_segment`] windows, N (default
//!   [`DEFAULT_SHORT_SEGMENT`] = 5): the flicker. Their fraction is over all
//!   windows. A long wrong segment (a late switch, a confused terrain) is not
//!   counted here; it shows in the TPR and in the delay.
//! - **detection delay** at each true change `c` (a change of `truth`; the
//!   next one, or the end, is `c'`): the smallest `d ≥ 0` such that
//!   `pred[c+d .. c+d+H]` all equal `truth[c]` and `c+d+H ≤ c'`, with the hold
//!   H = [`CoherenceParams::hold`] (default [`DEFAULT_HOLD`] = 3 windows); in
//!   seconds, `times[c+d] − times[c]`. If there is no such `d` the change is
//!   **censored** (never detected before the next change). A true segment
//!   shorter than H windows is therefore always censored; on natural paths of
//!   whole runs there are none.
//! - **delay quantiles** ([`DelayQuantiles`]): median and 90th percentile by the
//!   nearest-rank rule (the value at rank ⌈p·m⌉ of the m changes sorted
//!   ascending), with censored changes ranked last, as longer than every
//!   detected one; a quantile whose rank falls on a censored change is `None`
//!   (unbounded). The median and the percentile in seconds are ranked on the
//!   seconds independently of the windows. Nearest rank keeps a quantile an
//!   observed delay (a whole number of windows).
//!
//! Pooling over many paths: [`Coherence::merge`] adds the counts and joins
//! the delays, and the quantiles of the pooled delays are
//! [`Coherence::delay_quantiles`].
//!
//! ```
//! use terrain_eval::metrics::{Coherence, CoherenceParams};
//!
//! let truth = [0, 0, 0, 0, 0, 1, 1, 1, 1, 1];
//! let pred = [0, 1, 0, 0, 0, 0, 0, 1, 1, 1];
//! let times: Vec<f64> = (0..10).map(|i| i as f64 * 0.5).collect();
//! let c = Coherence::new(&truth, &pred, &times, &CoherenceParams::default())?;
//! assert_eq!((c.true_changes, c.pred_changes), (1, 3));
//! assert_eq!(c.short_wrong_windows, 1); // the blip at window 1
//! assert_eq!(c.delays[0].windows, Some(2)); // class 1 from window 7 on
//! assert_eq!(c.delays[0].seconds, Some(1.0));
//! # Ok::<(), terrain_eval::metrics::MetricsError>(())
//! ```

use serde::Serialize;

use super::MetricsError;

/// Default N of [`CoherenceParams::short_segment`]: a wrong segment of fewer
/// than 5 windows (5 s at BorealTC's 1 s hop) is flicker, not a terrain.
pub const DEFAULT_SHORT_SEGMENT: usize = 5;

/// Default H of [`CoherenceParams::hold`]: a change is detected once the
/// estimate has held the new class for 3 windows, so a one- or two-window
/// blip of the right class does not count as following the change.
pub const DEFAULT_HOLD: usize = 3;

/// Parameters of the coherence measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct CoherenceParams {
    /// N: a wrong segment shorter than this many windows is flicker; ≥ 1
    /// (1 counts nothing). Default [`DEFAULT_SHORT_SEGMENT`].
    pub short_segment: usize,
    /// H: windows the estimate must hold the new class to detect a change;
    /// ≥ 1. Default [`DEFAULT_HOLD`].
    pub hold: usize,
}

impl Default for CoherenceParams {
    fn default() -> Self {
        CoherenceParams {
            short_segment: DEFAULT_SHORT_SEGMENT,
            hold: DEFAULT_HOLD,
        }
    }
}

impl CoherenceParams {
    /// Checks both are at least 1.
    ///
    /// # Errors
    ///
    /// [`MetricsError::InvalidCoherenceParameter`] naming the field.
    pub fn validate(&self) -> Result<(), MetricsError> {
        for (field, value) in [("short_segment", self.short_segment), ("hold", self.hold)] {
            if value == 0 {
                return Err(MetricsError::InvalidCoherenceParameter {
                    field,
                    value,
                    reason: "must be at least 1 window",
                });
            }
        }
        Ok(())
    }
}

/// The delay at one true change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChangeDelay {
    /// Index of the first window of the new true segment.
    pub at: usize,
    /// Windows until detection; `None` if censored.
    pub windows: Option<usize>,
    /// Seconds until detection (window times); `None` if censored.
    pub seconds: Option<f64>,
}

/// Median and 90th percentile of detection delays (nearest rank, censored
/// changes last; see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DelayQuantiles {
    /// True changes.
    pub changes: usize,
    /// Of which censored.
    pub censored: usize,
    /// Median delay, windows; `None` if no change or the median is censored.
    pub median_windows: Option<usize>,
    /// 90th percentile, windows.
    pub p90_windows: Option<usize>,
    /// Median delay, seconds.
    pub median_seconds: Option<f64>,
    /// 90th percentile, seconds.
    pub p90_seconds: Option<f64>,
}

/// The value at nearest rank ⌈p·m⌉ of `values` (ascending, `None` last).
fn nearest_rank<T: Copy + PartialOrd>(mut values: Vec<Option<T>>, p: f64) -> Option<T> {
    if values.is_empty() {
        return None;
    }
    // None (censored) after every Some; values are finite, so partial_cmp
    // never fails (a NaN would compare equal, never panic).
    values.sort_by(|a, b| match (a, b) {
        (Some(x), Some(y)) => x.partial_cmp(y).unwrap_or(std::cmp::Ordering::Equal),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    let m = values.len();
    let rank = ((p * m as f64).ceil() as usize).clamp(1, m);
    values[rank - 1]
}

impl DelayQuantiles {
    /// Quantiles of `delays`.
    pub fn of(delays: &[ChangeDelay]) -> Self {
        let w: Vec<Option<usize>> = delays.iter().map(|d| d.windows).collect();
        let s: Vec<Option<f64>> = delays.iter().map(|d| d.seconds).collect();
        DelayQuantiles {
            changes: delays.len(),
            censored: w.iter().filter(|d| d.is_none()).count(),
            median_windows: nearest_rank(w.clone(), 0.5),
            p90_windows: nearest_rank(w, 0.9),
            median_seconds: nearest_rank(s.clone(), 0.5),
            p90_seconds: nearest_rank(s, 0.9),
        }
    }
}

/// The coherence measures of one estimated sequence against the truth, or of
/// several pooled with [`merge`](Self::merge).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[non_exhaustive]
pub struct Coherence {
    /// Sequences pooled (1 for [`Coherence::new`]).
    pub sequences: usize,
    /// Windows.
    pub windows: usize,
    /// Changes of the truth.
    pub true_changes: usize,
    /// Changes of the estimate.
    pub pred_changes: usize,
    /// Wrong windows in estimate segments shorter than N.
    pub short_wrong_windows: usize,
    /// The delay at each true change, in order (pooled: sequence by sequence).
    pub delays: Vec<ChangeDelay>,
}

impl Coherence {
    /// The measures of `pred` against `truth` with window times `times` (s).
    ///
    /// # Errors
    ///
    /// [`MetricsError::Empty`] for no windows, [`MetricsError::LengthMismatch`]
    /// if `pred` or `times` differs in length from `truth`,
    /// [`MetricsError::InvalidWindowTime`] for a time that is not finite or
    /// decreases, and what [`CoherenceParams::validate`] returns.
    pub fn new(
        truth: &[u32],
        pred: &[u32],
        times: &[f64],
        params: &CoherenceParams,
    ) -> Result<Self, MetricsError> {
        params.validate()?;
        let n = truth.len();
        for len in [pred.len(), times.len()] {
            if len != n {
                return Err(MetricsError::LengthMismatch {
                    truth: n,
                    pred: len,
                });
            }
        }
        if n == 0 {
            return Err(MetricsError::Empty);
        }
        for (i, &t) in times.iter().enumerate() {
            let previous = if i > 0 { times[i - 1] } else { t };
            if !t.is_finite() || t < previous {
                return Err(MetricsError::InvalidWindowTime {
                    index: i,
                    value: t,
                    previous,
                });
            }
        }
        let changes = |x: &[u32]| x.windows(2).filter(|w| w[0] != w[1]).count();
        // Short wrong windows: walk the estimate's segments.
        let mut short_wrong_windows = 0;
        let mut start = 0;
        while start < n {
            let mut end = start + 1;
            while end < n && pred[end] == pred[start] {
                end += 1;
            }
            if end - start < params.short_segment {
                short_wrong_windows += (start..end).filter(|&i| pred[i] != truth[i]).count();
            }
            start = end;
        }
        // Delays: for each true segment after the first, the first run of H
        // windows of its class inside it.
        let mut delays = vec![];
        let mut c = 1;
        while c < n {
            if truth[c] == truth[c - 1] {
                c += 1;
                continue;
            }
            let mut next = c + 1;
            while next < n && truth[next] == truth[c] {
                next += 1;
            }
            let mut held = 0;
            let mut found = None;
            for (j, &p) in pred.iter().enumerate().take(next).skip(c) {
                held = if p == truth[c] { held + 1 } else { 0 };
                if held == params.hold {
                    found = Some(j + 1 - params.hold);
                    break;
                }
            }
            delays.push(ChangeDelay {
                at: c,
                windows: found.map(|j| j - c),
                seconds: found.map(|j| times[j] - times[c]),
            });
            c = next;
        }
        Ok(Coherence {
            sequences: 1,
            windows: n,
            true_changes: changes(truth),
            pred_changes: changes(pred),
            short_wrong_windows,
            delays,
        })
    }

    /// Pools `other` into `self`: counts add, delays are appended.
    pub fn merge(&mut self, other: &Coherence) {
        self.sequences += other.sequences;
        self.windows += other.windows;
        self.true_changes += other.true_changes;
        self.pred_changes += other.pred_changes;
        self.short_wrong_windows += other.short_wrong_windows;
        self.delays.extend_from_slice(&other.delays);
    }

    /// Segments of the truth (summed over pooled sequences).
    pub fn true_segments(&self) -> usize {
        self.true_changes + self.sequences
    }

    /// Segments of the estimate (summed over pooled sequences).
    pub fn pred_segments(&self) -> usize {
        self.pred_changes + self.sequences
    }

    /// Short wrong windows / windows.
    pub fn short_wrong_fraction(&self) -> f64 {
        self.short_wrong_windows as f64 / self.windows.max(1) as f64
    }

    /// Median and 90th percentile of the delays.
    pub fn delay_quantiles(&self) -> DelayQuantiles {
        DelayQuantiles::of(&self.delays)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn unit_times(n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64).collect()
    }

    /// The oracle: each measure by the most literal reading of its
    /// definition, window by window, without the segment walks of the fast
    /// code.
    fn oracle(
        truth: &[u32],
        pred: &[u32],
        p: &CoherenceParams,
    ) -> (usize, usize, Vec<Option<usize>>) {
        let n = truth.len();
        let changes = (1..n).filter(|&i| pred[i] != pred[i - 1]).count();
        let short = (0..n)
            .filter(|&i| {
                if pred[i] == truth[i] {
                    return false;
                }
                let mut lo = i;
                while lo > 0 && pred[lo - 1] == pred[i] {
                    lo -= 1;
                }
                let mut hi = i;
                while hi + 1 < n && pred[hi + 1] == pred[i] {
                    hi += 1;
                }
                hi - lo + 1 < p.short_segment
            })
            .count();
        let mut delays = vec![];
        for c in (1..n).filter(|&i| truth[i] != truth[i - 1]) {
            let next = (c + 1..n).find(|&i| truth[i] != truth[c]).unwrap_or(n);
            let d = (0..)
                .take_while(|d| c + d + p.hold <= next)
                .find(|&d| (c + d..c + d + p.hold).all(|j| pred[j] == truth[c]));
            delays.push(d);
        }
        (changes, short, delays)
    }

    #[test]
    fn hand_made_sequences() {
        let p = CoherenceParams {
            short_segment: 3,
            hold: 2,
        };
        // truth: 0×6, 1×5, 2×4, 0×2 — 3 changes, 4 segments.
        let truth = [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 2, 2, 2, 2, 0, 0];
        // pred:  a blip of 2 at 2, a late switch to 1 (delay 2), class 2
        //        flickers (2,1,2,2: first hold of 2 at 13, delay 2), and the
        //        last true segment (0×2) is never followed: censored.
        let pred = [0, 0, 2, 0, 0, 0, 0, 0, 1, 1, 1, 2, 1, 2, 2, 2, 2];
        let times = unit_times(truth.len());
        let c = Coherence::new(&truth, &pred, &times, &p).unwrap();
        assert_eq!(c.true_changes, 3);
        assert_eq!(c.true_segments(), 4);
        // pred changes at 2, 3, 8, 11, 12, 13.
        assert_eq!(c.pred_changes, 6);
        assert_eq!(c.pred_segments(), 7);
        // Wrong and in a segment < 3: window 2 (blip, len 1), window 12 (len
        // 1); windows 6, 7 are wrong in a long 0 segment; 15, 16 wrong in a
        // segment of 4 (13..17).
        assert_eq!(c.short_wrong_windows, 2);
        assert_eq!(c.short_wrong_fraction(), 2.0 / 17.0);
        let d: Vec<Option<usize>> = c.delays.iter().map(|d| d.windows).collect();
        assert_eq!(d, vec![Some(2), Some(2), None]);
        assert_eq!(
            c.delays.iter().map(|d| d.at).collect::<Vec<_>>(),
            vec![6, 11, 15]
        );
        let q = c.delay_quantiles();
        assert_eq!((q.changes, q.censored), (3, 1));
        // Sorted: 2, 2, censored; median rank ⌈1.5⌉ = 2 → 2; p90 rank 3 → censored.
        assert_eq!(q.median_windows, Some(2));
        assert_eq!(q.p90_windows, None);
        assert_eq!(q.median_seconds, Some(2.0));
        let o = oracle(&truth, &pred, &p);
        assert_eq!((o.0, o.1, o.2), (c.pred_changes, c.short_wrong_windows, d));
    }

    #[test]
    fn perfect_and_constant_estimates() {
        let truth = [1, 1, 1, 0, 0, 0, 0, 2, 2, 2];
        let times = unit_times(truth.len());
        let p = CoherenceParams::default();
        let c = Coherence::new(&truth, &truth, &times, &p).unwrap();
        assert_eq!(c.pred_changes, c.true_changes);
        assert_eq!(c.short_wrong_windows, 0);
        assert!(c.delays.iter().all(|d| d.windows == Some(0)));
        // Constant estimate: no changes, both later changes censored, and
        // nothing is short (one segment of 10).
        let c = Coherence::new(&truth, &[1; 10], &times, &p).unwrap();
        assert_eq!((c.pred_changes, c.short_wrong_windows), (0, 0));
        assert_eq!(c.delay_quantiles().median_windows, None);
        assert_eq!(c.delay_quantiles().censored, 2);
        // No change at all: no delays, quantiles None.
        let c = Coherence::new(&[3; 4], &[3; 4], &times[..4], &p).unwrap();
        assert_eq!(c.delays.len(), 0);
        assert_eq!(c.delay_quantiles().median_windows, None);
    }

    #[test]
    fn seconds_follow_the_window_times() {
        let truth = [0, 0, 1, 1, 1, 1];
        let pred = [0, 0, 0, 1, 1, 1];
        let times = [0.0, 1.0, 2.0, 2.5, 4.0, 9.0];
        let p = CoherenceParams {
            short_segment: 2,
            hold: 3,
        };
        let c = Coherence::new(&truth, &pred, &times, &p).unwrap();
        assert_eq!(c.delays[0].windows, Some(1));
        assert_eq!(c.delays[0].seconds, Some(0.5));
    }

    #[test]
    fn pooled_quantiles_are_nearest_rank() {
        let d = |w: Option<usize>| ChangeDelay {
            at: 0,
            windows: w,
            seconds: w.map(|w| w as f64 * 2.0),
        };
        // 10 changes: delays 0..=8 and one censored.
        let mut delays: Vec<ChangeDelay> = (0..9).rev().map(|w| d(Some(w))).collect();
        delays.push(d(None));
        let q = DelayQuantiles::of(&delays);
        // Rank ⌈5⌉ = 5 → 4; rank ⌈9⌉ = 9 → 8.
        assert_eq!((q.median_windows, q.p90_windows), (Some(4), Some(8)));
        assert_eq!((q.median_seconds, q.p90_seconds), (Some(8.0), Some(16.0)));
        let a = Coherence::new(
            &[0, 1, 1, 1],
            &[0, 1, 1, 1],
            &unit_times(4),
            &CoherenceParams::default(),
        )
        .unwrap();
        let mut pooled = a.clone();
        pooled.merge(&a);
        assert_eq!(pooled.sequences, 2);
        assert_eq!(pooled.true_segments(), 4);
        assert_eq!(pooled.delays.len(), 2);
    }

    #[test]
    fn matches_the_oracle_on_many_sequences() {
        // A fixed LCG: sequences of 3 classes with dwell, random blips.
        let mut s: u64 = 12345;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as u32
        };
        for case in 0..300 {
            let n = 1 + (next() % 40) as usize;
            let mut truth = vec![];
            let mut class = next() % 3;
            while truth.len() < n {
                if next() % 5 == 0 {
                    class = next() % 3;
                }
                truth.push(class);
            }
            let pred: Vec<u32> = truth
                .iter()
                .map(|&t| if next() % 4 == 0 { next() % 3 } else { t })
                .collect();
            let p = CoherenceParams {
                short_segment: 1 + case % 5,
                hold: 1 + case % 4,
            };
            let c = Coherence::new(&truth, &pred, &unit_times(n), &p).unwrap();
            let o = oracle(&truth, &pred, &p);
            let d: Vec<Option<usize>> = c.delays.iter().map(|d| d.windows).collect();
            assert_eq!(
                (o.0, o.1, o.2),
                (c.pred_changes, c.short_wrong_windows, d),
                "{truth:?} {pred:?} {p:?}"
            );
            assert_eq!(
                c.true_changes,
                (1..n).filter(|&i| truth[i] != truth[i - 1]).count()
            );
        }
    }

    #[test]
    fn bad_input_is_an_error_with_numbers() {
        let p = CoherenceParams::default();
        assert_eq!(
            Coherence::new(&[0, 1], &[0], &[0.0, 1.0], &p),
            Err(MetricsError::LengthMismatch { truth: 2, pred: 1 })
        );
        assert_eq!(
            Coherence::new(&[0, 1], &[0, 1], &[0.0], &p),
            Err(MetricsError::LengthMismatch { truth: 2, pred: 1 })
        );
        assert_eq!(Coherence::new(&[], &[], &[], &p), Err(MetricsError::Empty));
        let e = Coherence::new(&[0, 1, 1], &[0, 1, 1], &[0.0, 2.0, 1.5], &p).unwrap_err();
        assert_eq!(
            e.to_string(),
            "window time 2 is 1.5 s, not finite or before the previous window's 2 s"
        );
        let e = Coherence::new(&[0], &[0], &[f64::NAN], &p).unwrap_err();
        assert!(
            matches!(e, MetricsError::InvalidWindowTime { index: 0, .. }),
            "{e}"
        );
        let e = CoherenceParams { hold: 0, ..p }.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "coherence parameter hold = 0: must be at least 1 window"
        );
    }
}
