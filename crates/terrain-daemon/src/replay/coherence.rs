//! The true class of each window of a labelled input, and the
//! [`ReplayCoherence`] of the estimates against it (see the module docs of
//! `replay`).

use terrain_eval::metrics::{Coherence, CoherenceParams, DelayQuantiles, average_tpr};

/// The estimates of a replay against the input's labels (see the module
/// docs for the true class of a window). `Display` prints two lines, the
/// filtered class's and the single observation's.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayCoherence {
    /// Windows with a true class (the measures are over these, in order).
    pub labelled_windows: usize,
    /// All windows.
    pub windows: usize,
    /// The parameters (defaults of `CoherenceParams`).
    pub params: CoherenceParams,
    /// Average per-class TPR of the filtered class.
    pub filtered_tpr: f64,
    /// Average per-class TPR of the single observation.
    pub single_tpr: f64,
    /// Coherence of the filtered class.
    pub filtered: Coherence,
    /// Coherence of the single observation (the classifier's argmax).
    pub single: Coherence,
}

fn delay_text(q: &DelayQuantiles) -> String {
    if q.changes == 0 {
        return "none (no true change)".to_string();
    }
    let one = |w: Option<usize>, s: Option<f64>| match (w, s) {
        (Some(w), Some(s)) => format!("{w} windows ({s:.2} s)"),
        _ => "censored".to_string(),
    };
    format!(
        "median {}, p90 {}, {}/{} censored",
        one(q.median_windows, q.median_seconds),
        one(q.p90_windows, q.p90_seconds),
        q.censored,
        q.changes
    )
}

impl std::fmt::Display for ReplayCoherence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "against the labels: {} of {} windows labelled, {} true segments ({} changes); short = wrong in a segment < {} windows, delay = until the new class holds {} windows",
            self.labelled_windows,
            self.windows,
            self.filtered.true_segments(),
            self.filtered.true_changes,
            self.params.short_segment,
            self.params.hold
        )?;
        for (name, tpr, c) in [
            ("filtered", self.filtered_tpr, &self.filtered),
            ("single observation", self.single_tpr, &self.single),
        ] {
            writeln!(
                f,
                "{name}: TPR {tpr:.3}, {} segments ({} changes), short wrong {}/{} windows ({:.1} %), delay {}",
                c.pred_segments(),
                c.pred_changes,
                c.short_wrong_windows,
                c.windows,
                100.0 * c.short_wrong_fraction(),
                delay_text(&c.delay_quantiles())
            )?;
        }
        Ok(())
    }
}

/// The labels of a labelled input while it replays.
#[derive(Default)]
pub(super) struct Truth {
    /// Timestamp and class of every sample, in arrival order.
    pub(super) samples: Vec<(u64, Option<u32>)>,
    /// `/terrain/label` spans `(start, end, class)` of MCAP inputs, which
    /// give the samples' classes at the end.
    pub(super) spans: Vec<(u64, Option<u64>, Option<u32>)>,
    /// Every window: start, end, single-observation class, filtered class.
    pub(super) windows: Vec<(u64, u64, u32, u32)>,
    /// Label names the model does not know, for the warning.
    pub(super) unknown: Vec<String>,
}

impl Truth {
    /// The model's class for a label name: exact, else ignoring case.
    pub(super) fn class_of(&mut self, names: &[String], label: &str) -> Option<u32> {
        let found = names
            .iter()
            .position(|n| n == label)
            .or_else(|| names.iter().position(|n| n.eq_ignore_ascii_case(label)));
        if found.is_none() && !self.unknown.iter().any(|u| u == label) && self.unknown.len() < 16 {
            self.unknown.push(label.to_string());
        }
        found.map(|c| c as u32)
    }

    /// Gives the samples the classes of the label spans (a span without an
    /// end holds until the next one starts).
    pub(super) fn apply_spans(&mut self) {
        if self.spans.is_empty() {
            return;
        }
        self.spans.sort_by_key(|s| s.0);
        let ends: Vec<u64> = (0..self.spans.len())
            .map(|i| {
                self.spans[i]
                    .1
                    .unwrap_or_else(|| self.spans.get(i + 1).map_or(u64::MAX, |next| next.0))
            })
            .collect();
        for (t, class) in &mut self.samples {
            // The last span starting at or before t.
            let i = self.spans.partition_point(|s| s.0 <= *t);
            *class = (i > 0 && *t < ends[i - 1])
                .then(|| self.spans[i - 1].2)
                .flatten();
        }
    }

    /// The measures, or why there are none.
    pub(super) fn measure(mut self, k: usize, origin_ns: u64) -> Result<ReplayCoherence, String> {
        self.apply_spans();
        self.samples.sort_by_key(|s| s.0);
        let mut truth = vec![];
        let mut single = vec![];
        let mut filtered = vec![];
        let mut times = vec![];
        let mut votes = vec![0usize; k];
        for &(start, end, class, filtered_class) in &self.windows {
            let lo = self.samples.partition_point(|s| s.0 < start);
            let hi = self.samples.partition_point(|s| s.0 <= end);
            if let Some(c) = majority(&self.samples[lo..hi], &mut votes) {
                truth.push(c);
                single.push(class);
                filtered.push(filtered_class);
                times.push(end.saturating_sub(origin_ns) as f64 / 1e9);
            }
        }
        if truth.is_empty() {
            return Err(format!(
                "the input has labels but none of its {} windows has a true class (more than half of its samples labelled with a class of the model)",
                self.windows.len()
            ));
        }
        let params = CoherenceParams::default();
        let err = |e: terrain_eval::metrics::MetricsError| format!("coherence measures: {e}");
        Ok(ReplayCoherence {
            labelled_windows: truth.len(),
            windows: self.windows.len(),
            params,
            filtered_tpr: average_tpr(&truth, &filtered).map_err(err)?,
            single_tpr: average_tpr(&truth, &single).map_err(err)?,
            filtered: Coherence::new(&truth, &filtered, &times, &params).map_err(err)?,
            single: Coherence::new(&truth, &single, &times, &params).map_err(err)?,
        })
    }
}

/// A4: the label of most samples, ties to the lowest class; unlabelled
/// samples do not vote, and more than half must be labelled.
pub(super) fn majority(samples: &[(u64, Option<u32>)], votes: &mut [usize]) -> Option<u32> {
    votes.iter_mut().for_each(|v| *v = 0);
    let mut labelled = 0;
    for &(_, c) in samples {
        if let Some(v) = c.and_then(|c| votes.get_mut(c as usize)) {
            *v += 1;
            labelled += 1;
        }
    }
    if 2 * labelled <= samples.len() {
        return None;
    }
    let mut best = 0;
    for (c, &v) in votes.iter().enumerate() {
        if v > votes[best] {
            best = c;
        }
    }
    Some(best as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_spans_and_majorities() {
        let names: Vec<String> = ["ASPHALT", "SNOW"].map(String::from).to_vec();
        let mut t = Truth::default();
        // ASPHALT 10..20 (end given), a gap, snow (any case) from 30 on;
        // "grass" is not a class of the model.
        let a = t.class_of(&names, "ASPHALT");
        let s = t.class_of(&names, "snow");
        let g = t.class_of(&names, "grass");
        assert_eq!((a, s, g), (Some(0), Some(1), None));
        assert_eq!(t.unknown, vec!["grass".to_string()]);
        t.spans = vec![(30, None, s), (10, Some(20), a), (40, None, g)];
        t.samples = [5, 10, 19, 20, 25, 30, 39, 40, 99]
            .map(|ts| (ts, Some(7)))
            .to_vec();
        t.apply_spans();
        let classes: Vec<Option<u32>> = t.samples.iter().map(|s| s.1).collect();
        assert_eq!(
            classes,
            vec![
                None,
                Some(0),
                Some(0),
                None,
                None,
                Some(1),
                Some(1),
                None,
                None
            ]
        );
        let mut votes = vec![0; 2];
        // 2 of 3 labelled: the majority; ties to the lowest class.
        assert_eq!(
            majority(&[(0, Some(1)), (1, None), (2, Some(1))], &mut votes),
            Some(1)
        );
        assert_eq!(majority(&[(0, Some(1)), (1, Some(0))], &mut votes), Some(0));
        // Half labelled is not enough; no sample is no class.
        assert_eq!(majority(&[(0, Some(1)), (1, None)], &mut votes), None);
        assert_eq!(majority(&[], &mut votes), None);
    }
}
