//! The k best candidates of a search, kept sorted in the caller's scratch.

/// The k best `(distance², position)` so far, ascending by
/// `(distance², training index)`, stored in scratch.
pub(super) struct Best<'a> {
    pub(super) dist: &'a mut [f64],
    pub(super) pos: &'a mut [f64],
    pub(super) len: usize,
}

impl Best<'_> {
    #[inline]
    pub(super) fn full(&self) -> bool {
        self.len == self.dist.len()
    }

    #[inline]
    pub(super) fn worst(&self) -> f64 {
        self.dist[self.len - 1]
    }

    /// Inserts `(d, p)` if it beats the current k-th under the tie rule.
    #[inline]
    pub(super) fn offer(&mut self, d: f64, p: usize, index: &[u32]) {
        let k = self.dist.len();
        let idx = index[p];
        let before = |dj: f64, pj: f64| d < dj || (d == dj && idx < index[pj as usize]);
        if self.len == k {
            if !before(self.dist[k - 1], self.pos[k - 1]) {
                return;
            }
        } else {
            self.len += 1;
        }
        // Shift later entries up; `self.len - 1` is the free slot.
        let mut i = self.len - 1;
        while i > 0 && before(self.dist[i - 1], self.pos[i - 1]) {
            self.dist[i] = self.dist[i - 1];
            self.pos[i] = self.pos[i - 1];
            i -= 1;
        }
        self.dist[i] = d;
        self.pos[i] = p as f64;
    }
}
