//! [`Path`] and [`Patch`]: the output of every path construction.

use std::ops::Range;

use super::pool::Stretch;

/// A stretch of a path that was drawn as one unit: `len` windows at path positions
/// `start..start + len`, which are consecutive windows in time (adjacent indices,
/// one run) and all of class `class`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Patch {
    /// Position of the patch's first window in the path.
    pub start: usize,
    /// Number of windows.
    pub len: usize,
    /// Class index of every window of the patch.
    pub class: u32,
    /// Run id of every window of the patch.
    pub run: u32,
}

impl Patch {
    /// One past the patch's last position in the path.
    pub fn end(&self) -> usize {
        self.start + self.len
    }

    /// The patch's positions in the path, `start..start + len`.
    pub fn range(&self) -> Range<usize> {
        self.start..self.end()
    }
}

/// An evaluation path: data-set windows in path order, their true labels, and the
/// patches the path was assembled from.
///
/// The patches partition the path: they are in path order, the first starts at 0,
/// each starts where the previous ends, and the last ends at [`Path::len`]. Two
/// adjacent patches may have the same class (e.g. across a round boundary, or with
/// [`Construction::GlobalShuffle`](super::Construction::GlobalShuffle)); count label
/// changes with [`Path::transitions`], not patches.
///
/// (The name clashes with `std::path::Path`; import it as
/// `terrain_eval::paths::Path as EvalPath` where both are needed.)
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Path {
    windows: Vec<usize>,
    labels: Vec<u32>,
    patches: Vec<Patch>,
}

impl Path {
    /// An empty path with room for `windows` windows.
    pub(crate) fn with_capacity(windows: usize) -> Self {
        Self {
            windows: Vec::with_capacity(windows),
            labels: Vec::with_capacity(windows),
            patches: Vec::new(),
        }
    }

    /// Appends a stretch as one patch.
    pub(crate) fn push(&mut self, stretch: Stretch) {
        if stretch.len == 0 {
            return;
        }
        self.patches.push(Patch {
            start: self.windows.len(),
            len: stretch.len,
            class: stretch.class,
            run: stretch.run,
        });
        self.windows.extend(stretch.first..stretch.end());
        self.labels
            .extend(std::iter::repeat_n(stretch.class, stretch.len));
    }

    /// Data-set window indices in path order.
    pub fn windows(&self) -> &[usize] {
        &self.windows
    }

    /// True class label of each path position (`labels()[p]` is the class of window
    /// `windows()[p]`).
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// The patches, in path order.
    pub fn patches(&self) -> &[Patch] {
        &self.patches
    }

    /// Number of windows in the path.
    pub fn len(&self) -> usize {
        self.windows.len()
    }

    /// `true` if the path has no window.
    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }

    /// Number of terrain transitions: positions `p` with `labels[p] != labels[p + 1]`.
    pub fn transitions(&self) -> usize {
        self.labels.windows(2).filter(|w| w[0] != w[1]).count()
    }

    /// Splits the path into `(windows, labels, patches)`.
    pub fn into_parts(self) -> (Vec<usize>, Vec<u32>, Vec<Patch>) {
        (self.windows, self.labels, self.patches)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_records_patches_and_labels() {
        let mut path = Path::with_capacity(5);
        path.push(Stretch {
            first: 10,
            len: 2,
            class: 3,
            run: 7,
        });
        path.push(Stretch {
            first: 0,
            len: 0,
            class: 9,
            run: 9,
        });
        path.push(Stretch {
            first: 4,
            len: 3,
            class: 1,
            run: 2,
        });
        assert_eq!(path.windows(), &[10, 11, 4, 5, 6]);
        assert_eq!(path.labels(), &[3, 3, 1, 1, 1]);
        assert_eq!(path.len(), 5);
        assert_eq!(path.transitions(), 1);
        assert_eq!(
            path.patches(),
            &[
                Patch {
                    start: 0,
                    len: 2,
                    class: 3,
                    run: 7
                },
                Patch {
                    start: 2,
                    len: 3,
                    class: 1,
                    run: 2
                }
            ]
        );
        assert_eq!(path.patches()[1].range(), 2..5);
    }

    #[test]
    fn same_class_neighbours_are_not_transitions() {
        let mut path = Path::default();
        assert!(path.is_empty());
        assert_eq!(path.transitions(), 0);
        for first in [0, 5] {
            path.push(Stretch {
                first,
                len: 2,
                class: 0,
                run: 0,
            });
        }
        assert_eq!(path.patches().len(), 2);
        assert_eq!(path.transitions(), 0);
    }
}
