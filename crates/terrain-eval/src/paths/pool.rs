//! [`WindowPool`]: the borrowed view of the windows a path may use.

use std::collections::BTreeMap;

use super::PathError;

/// The windows available to a path, as a validated, borrowed view of a data set.
///
/// The windows of the data set are numbered `0..n` in run-major time order; window
/// `i` has class `labels[i]` and run id `runs[i]`. Two windows are consecutive in
/// time iff they have the same run and adjacent indices. `indices` lists the
/// windows the path may use (e.g. those of the held-out runs), strictly ascending,
/// so the pool's order is the time order.
///
/// The view is `Copy` and `Sync`, so one pool can feed many reruns in parallel.
#[derive(Debug, Clone, Copy)]
pub struct WindowPool<'a> {
    labels: &'a [u32],
    runs: &'a [u32],
    indices: &'a [usize],
}

impl<'a> WindowPool<'a> {
    /// Validates and wraps a pool.
    ///
    /// # Errors
    ///
    /// - [`PathError::LengthMismatch`] if `labels` and `runs` differ in length;
    /// - [`PathError::EmptyPool`] if `indices` is empty;
    /// - [`PathError::IndexOutOfRange`] if an index is `>= labels.len()`;
    /// - [`PathError::PoolNotAscending`] if `indices` is not strictly ascending.
    pub fn new(
        labels: &'a [u32],
        runs: &'a [u32],
        indices: &'a [usize],
    ) -> Result<Self, PathError> {
        if labels.len() != runs.len() {
            return Err(PathError::LengthMismatch {
                labels: labels.len(),
                runs: runs.len(),
            });
        }
        if indices.is_empty() {
            return Err(PathError::EmptyPool);
        }
        let n_windows = labels.len();
        let mut previous: Option<usize> = None;
        for (position, &index) in indices.iter().enumerate() {
            if index >= n_windows {
                return Err(PathError::IndexOutOfRange {
                    position,
                    index,
                    n_windows,
                });
            }
            if let Some(previous) = previous
                && index <= previous
            {
                return Err(PathError::PoolNotAscending {
                    position,
                    previous,
                    index,
                });
            }
            previous = Some(index);
        }
        Ok(Self {
            labels,
            runs,
            indices,
        })
    }

    /// Class index of every window of the data set (not only the pool's).
    pub fn labels(&self) -> &'a [u32] {
        self.labels
    }

    /// Run id of every window of the data set (not only the pool's).
    pub fn runs(&self) -> &'a [u32] {
        self.runs
    }

    /// The pool's window indices, strictly ascending.
    pub fn indices(&self) -> &'a [usize] {
        self.indices
    }

    /// Number of windows in the pool (never 0).
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// Always `false`: [`WindowPool::new`] rejects empty pools.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// The distinct classes of the pool's windows, ascending.
    pub fn classes(&self) -> Vec<u32> {
        let mut classes: Vec<u32> = self.indices.iter().map(|&w| self.labels[w]).collect();
        classes.sort_unstable();
        classes.dedup();
        classes
    }

    /// The pool cut into maximal stretches of consecutive windows of one class and
    /// one run, in pool (time) order.
    pub(crate) fn stretches(&self) -> Vec<Stretch> {
        let mut out = Vec::new();
        let mut windows = self.indices.iter().copied();
        let Some(first) = windows.next() else {
            return out;
        };
        let mut current = Stretch {
            first,
            len: 1,
            class: self.labels[first],
            run: self.runs[first],
        };
        for w in windows {
            let (class, run) = (self.labels[w], self.runs[w]);
            if w == current.end() && class == current.class && run == current.run {
                current.len += 1;
            } else {
                out.push(current);
                current = Stretch {
                    first: w,
                    len: 1,
                    class,
                    run,
                };
            }
        }
        out.push(current);
        out
    }

    /// [`WindowPool::stretches`] grouped by class (ascending class; each group in
    /// time order).
    pub(crate) fn stretches_by_class(&self) -> Vec<ClassStretches> {
        let mut groups: BTreeMap<u32, Vec<Stretch>> = BTreeMap::new();
        for s in self.stretches() {
            groups.entry(s.class).or_default().push(s);
        }
        groups
            .into_iter()
            .map(|(class, stretches)| ClassStretches { class, stretches })
            .collect()
    }
}

/// Windows `first..first + len` of the data set: consecutive in time, all of class
/// `class` and run `run`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Stretch {
    pub(crate) first: usize,
    pub(crate) len: usize,
    pub(crate) class: u32,
    pub(crate) run: u32,
}

impl Stretch {
    /// One past the last window.
    pub(crate) fn end(&self) -> usize {
        self.first + self.len
    }
}

/// The stretches of one class.
#[derive(Debug, Clone)]
pub(crate) struct ClassStretches {
    pub(crate) class: u32,
    pub(crate) stretches: Vec<Stretch>,
}

impl ClassStretches {
    /// Total number of windows.
    pub(crate) fn windows(&self) -> usize {
        self.stretches.iter().map(|s| s.len).sum()
    }

    /// Length of the longest stretch.
    pub(crate) fn longest(&self) -> usize {
        self.stretches.iter().map(|s| s.len).max().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_length_mismatch() {
        let err = WindowPool::new(&[0, 1], &[0], &[0]).unwrap_err();
        assert!(matches!(
            err,
            PathError::LengthMismatch { labels: 2, runs: 1 }
        ));
    }

    #[test]
    fn rejects_empty_pool() {
        let err = WindowPool::new(&[0], &[0], &[]).unwrap_err();
        assert!(matches!(err, PathError::EmptyPool));
    }

    #[test]
    fn rejects_out_of_range_index() {
        let err = WindowPool::new(&[0, 0], &[0, 0], &[0, 2]).unwrap_err();
        assert!(matches!(
            err,
            PathError::IndexOutOfRange {
                position: 1,
                index: 2,
                n_windows: 2
            }
        ));
        assert!(err.to_string().contains("window 2"), "{err}");
    }

    #[test]
    fn rejects_unsorted_and_repeated_indices() {
        let labels = [0; 4];
        let err = WindowPool::new(&labels, &labels, &[0, 2, 1]).unwrap_err();
        assert!(matches!(
            err,
            PathError::PoolNotAscending {
                position: 2,
                previous: 2,
                index: 1
            }
        ));
        let err = WindowPool::new(&labels, &labels, &[0, 1, 1]).unwrap_err();
        assert!(matches!(
            err,
            PathError::PoolNotAscending { position: 2, .. }
        ));
    }

    #[test]
    fn stretches_split_at_gaps_runs_and_classes() {
        //            window: 0  1  2  3  4  5  6  7
        let labels = [0, 0, 0, 1, 1, 1, 1, 0];
        let runs = [0, 0, 0, 0, 1, 1, 1, 1];
        let indices = [0, 1, 2, 3, 4, 6, 7];
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let got: Vec<(usize, usize, u32, u32)> = pool
            .stretches()
            .iter()
            .map(|s| (s.first, s.len, s.class, s.run))
            .collect();
        assert_eq!(
            got,
            vec![
                (0, 3, 0, 0), // class 0, run 0
                (3, 1, 1, 0), // class change inside run 0
                (4, 1, 1, 1), // run change with the same class
                (6, 1, 1, 1), // gap: window 5 is not in the pool
                (7, 1, 0, 1),
            ]
        );
        assert_eq!(pool.classes(), vec![0, 1]);
        let groups = pool.stretches_by_class();
        assert_eq!(groups.len(), 2);
        assert_eq!((groups[0].class, groups[0].windows()), (0, 4));
        assert_eq!((groups[1].class, groups[1].longest()), (1, 1));
    }
}
