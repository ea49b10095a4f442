//! [`Timeline`]: the filtered-class segments of a replay.

use terrain_filter::model::MAX_CLASS_NAME_BYTES;
use terrain_msgs::TerrainEstimate;

/// A run of consecutive windows with the same filtered class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First window's start, ns.
    pub start_ns: u64,
    /// Last window's end, ns.
    pub end_ns: u64,
    /// Filtered class.
    pub class: u32,
    /// Windows in it.
    pub windows: u64,
    /// Sum of their confidences.
    pub confidence_sum: f64,
    /// How many were degraded.
    pub degraded: u64,
}

/// The terrain timeline: filtered-class segments. `Display` prints it as a table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Timeline {
    /// Class names.
    pub class_names: Vec<String>,
    /// Time origin (the first sample), ns.
    pub origin_ns: u64,
    /// Segments in time order.
    pub segments: Vec<Segment>,
}

impl Timeline {
    pub(super) fn add(&mut self, e: &TerrainEstimate) {
        if let Some(last) = self.segments.last_mut()
            && last.class == e.filtered_class
            && e.window_start_ns >= last.start_ns
        {
            last.end_ns = e.window_end_ns;
            last.windows += 1;
            last.confidence_sum += e.confidence;
            last.degraded += u64::from(e.degraded());
            return;
        }
        self.segments.push(Segment {
            start_ns: e.window_start_ns,
            end_ns: e.window_end_ns,
            class: e.filtered_class,
            windows: 1,
            confidence_sum: e.confidence,
            degraded: u64::from(e.degraded()),
        });
    }

    fn name(&self, class: u32) -> String {
        self.class_names
            .get(class as usize)
            .cloned()
            .unwrap_or_else(|| format!("class{class}"))
    }
}

impl std::fmt::Display for Timeline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let secs = |ns: u64| ns.saturating_sub(self.origin_ns) as f64 / 1e9;
        // The column fits the longest valid name; a longer one (the fields
        // are public) overruns it. A format width beyond u16 panics (#15).
        let width = self
            .class_names
            .iter()
            .map(String::len)
            .max()
            .unwrap_or(7)
            .clamp(7, MAX_CLASS_NAME_BYTES);
        writeln!(
            f,
            "{:>9}  {:>9}  {:<width$}  {:>7}  {:>10}  {:>8}",
            "from [s]", "to [s]", "terrain", "windows", "confidence", "degraded"
        )?;
        for s in &self.segments {
            writeln!(
                f,
                "{:>9.2}  {:>9.2}  {:<width$}  {:>7}  {:>10.3}  {:>8}",
                secs(s.start_ns),
                secs(s.end_ns),
                self.name(s.class),
                s.windows,
                s.confidence_sum / s.windows as f64,
                s.degraded
            )?;
        }
        let total: u64 = self.segments.iter().map(|s| s.windows).sum();
        if total > 0 {
            let mut share = vec![0u64; self.class_names.len()];
            for s in &self.segments {
                if let Some(n) = share.get_mut(s.class as usize) {
                    *n += s.windows;
                }
            }
            let parts: Vec<String> = share
                .iter()
                .enumerate()
                .filter(|(_, n)| **n > 0)
                .map(|(c, n)| {
                    format!(
                        "{} {:.0} %",
                        self.name(c as u32),
                        100.0 * *n as f64 / total as f64
                    )
                })
                .collect();
            writeln!(f, "{total} windows: {}", parts.join(", "))?;
        } else {
            writeln!(f, "no complete window")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn segment(class: u32) -> Segment {
        Segment {
            start_ns: 0,
            end_ns: 1_000_000_000,
            class,
            windows: 1,
            confidence_sum: 0.9,
            degraded: 0,
        }
    }

    #[test]
    fn a_timeline_prints_any_class_names() {
        // Issue #15 row 1: a 70 000-byte name was a format width (a panic).
        let long = "x".repeat(70_000);
        let t = Timeline {
            class_names: vec![long.clone(), "snow".into()],
            origin_ns: 0,
            segments: vec![segment(0), segment(1), segment(7)],
        };
        let text = t.to_string();
        assert!(
            text.contains(&long) && text.contains("class7"),
            "{}",
            &text[..200]
        );
        // Valid names line up in a column as wide as the longest.
        let t = Timeline {
            class_names: vec!["ASPHALT".into(), "SANDY_LOAM".into()],
            origin_ns: 0,
            segments: vec![segment(0), segment(1)],
        };
        let text = t.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[1].len(), lines[2].len(), "{text}");
        assert!(lines[1].contains("ASPHALT     "), "{text}");
    }
}
