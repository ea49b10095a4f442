//! [`PredictionWindow`]: the window `W` of recent unfiltered predictions with its
//! class counts, a fixed-capacity ring buffer (allocated once, STYLE.md §8).

use super::params::MAX_CLASSES;

/// The last predictions `a_τ` (oldest first) and their class counts `n_i`.
///
/// A push into a full window drops the oldest entry, so the window acts as the
/// constant window of its capacity. Trimming drops the oldest entries. Every
/// operation is O(1) per entry added or dropped, so the filter step is amortised
/// O(1) in the window length.
#[derive(Debug, Clone)]
pub(crate) struct PredictionWindow {
    buf: Vec<u8>,
    head: usize,
    len: usize,
    counts: [u32; MAX_CLASSES],
}

impl PredictionWindow {
    /// An empty window of `capacity ≥ 1` entries.
    pub(crate) fn with_capacity(capacity: usize) -> Self {
        Self {
            buf: vec![0; capacity.max(1)],
            head: 0,
            len: 0,
            counts: [0; MAX_CLASSES],
        }
    }

    /// Number of predictions held, `|W|`.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// `n_i` for every class (entries beyond k are 0).
    pub(crate) fn counts(&self) -> &[u32; MAX_CLASSES] {
        &self.counts
    }

    /// Appends a prediction (`class < MAX_CLASSES`), dropping the oldest if full.
    pub(crate) fn push(&mut self, class: usize) {
        let capacity = self.buf.len();
        if self.len == capacity {
            self.pop_front();
        }
        // head < capacity and len < capacity here, so one conditional
        // subtraction wraps (no integer division on the per-window path).
        let mut slot = self.head + self.len;
        if slot >= capacity {
            slot -= capacity;
        }
        // k ≤ MAX_CLASSES = 16 (validated), so the class fits in a u8.
        self.buf[slot] = class as u8;
        self.counts[class] += 1;
        self.len += 1;
    }

    /// Keeps only the most recent `n` predictions.
    pub(crate) fn keep_last(&mut self, n: usize) {
        while self.len > n {
            self.pop_front();
        }
    }

    /// Drops every prediction.
    pub(crate) fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
        self.counts = [0; MAX_CLASSES];
    }

    fn pop_front(&mut self) {
        if self.len == 0 {
            return;
        }
        let class = usize::from(self.buf[self.head]);
        self.counts[class] -= 1;
        self.head += 1;
        if self.head == self.buf.len() {
            self.head = 0;
        }
        self.len -= 1;
    }

    /// The predictions, oldest first (for tests and diagnostics).
    #[cfg(test)]
    pub(crate) fn to_vec(&self) -> Vec<usize> {
        (0..self.len)
            .map(|i| usize::from(self.buf[(self.head + i) % self.buf.len()]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_keeps_the_most_recent_and_counts() {
        let mut w = PredictionWindow::with_capacity(3);
        for c in [0, 1, 2, 2] {
            w.push(c);
        }
        assert_eq!(w.to_vec(), vec![1, 2, 2]);
        assert_eq!(&w.counts()[..3], &[0, 1, 2]);
        w.keep_last(2);
        assert_eq!(w.to_vec(), vec![2, 2]);
        assert_eq!(&w.counts()[..3], &[0, 0, 2]);
        w.push(0);
        w.push(1);
        assert_eq!(w.to_vec(), vec![2, 0, 1]);
        assert_eq!(w.len(), 3);
        w.keep_last(5);
        assert_eq!(w.len(), 3);
        w.clear();
        assert_eq!(w.len(), 0);
        assert_eq!(w.counts(), &[0; MAX_CLASSES]);
        w.push(15);
        assert_eq!(w.to_vec(), vec![15]);
    }
}
