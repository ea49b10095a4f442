//! The contingency table of two labellings (dissertation §3.3.2, Table 3.1).

use std::collections::HashMap;

use serde::Serialize;

use super::MetricsError;

/// Largest number of samples the metrics accept: `u32::MAX`.
///
/// With N ≤ 2³² − 1 every unordered pair count fits in a `u64` and every product
/// of two of them in a `u128`, so the Rand indices are computed exactly in integers
/// before the one final division, as scikit-learn does with Python integers.
pub const MAX_SAMPLES: usize = u32::MAX as usize;

/// Checks that two labellings describe the same, non-empty, supported set of samples
/// and returns the number of samples.
pub(crate) fn check_lengths(truth_len: usize, pred_len: usize) -> Result<usize, MetricsError> {
    if truth_len != pred_len {
        return Err(MetricsError::LengthMismatch {
            truth: truth_len,
            pred: pred_len,
        });
    }
    check_len(truth_len)
}

/// Checks one labelling's length: non-empty and at most [`MAX_SAMPLES`].
pub(crate) fn check_len(len: usize) -> Result<usize, MetricsError> {
    if len == 0 {
        return Err(MetricsError::Empty);
    }
    if len > MAX_SAMPLES {
        return Err(MetricsError::TooManySamples {
            n_samples: len,
            max: MAX_SAMPLES,
        });
    }
    Ok(len)
}

/// A labelling relabelled to dense indices 0..k in order of first appearance.
#[derive(Debug, Clone)]
pub(crate) struct DenseLabels {
    /// The distinct labels, in order of first appearance; `labels[i]` has index i.
    pub(crate) labels: Vec<u32>,
    /// Dense index of every sample.
    pub(crate) index: Vec<usize>,
    /// Number of samples with each dense index.
    pub(crate) sizes: Vec<usize>,
}

impl DenseLabels {
    pub(crate) fn new(raw: &[u32]) -> Self {
        let mut lookup: HashMap<u32, usize> = HashMap::new();
        let mut labels = Vec::new();
        let mut sizes = Vec::new();
        let index = raw
            .iter()
            .map(|&label| {
                let i = *lookup.entry(label).or_insert_with(|| {
                    labels.push(label);
                    sizes.push(0);
                    labels.len() - 1
                });
                sizes[i] += 1;
                i
            })
            .collect();
        Self {
            labels,
            index,
            sizes,
        }
    }
}

/// One non-zero cell of a [`Contingency`] table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct Cell {
    /// Row (truth class) index.
    pub row: usize,
    /// Column (predicted cluster) index.
    pub col: usize,
    /// n_ij: number of samples in truth class `row` and predicted cluster `col`; > 0.
    pub count: usize,
}

/// The contingency table C of a truth and a predicted labelling: n_ij is the number
/// of samples with truth label i and predicted label j (dissertation Table 3.1).
///
/// Rows are the truth classes, columns the predicted clusters. Labels are arbitrary
/// `u32` values, relabelled to dense indices **in order of first appearance**, so
/// that the table, and every number computed from it, depends only on the two
/// partitions (and the sample order), never on the label values: relabelling either
/// labelling by any injective map gives a bit-identical result. `row_labels()[i]`
/// and `col_labels()[j]` give the original labels back.
///
/// The table is stored sparsely (the non-zero cells, row-major): building it costs
/// O(N log N) time and O(N) memory however many distinct labels there are, and
/// only [`to_dense`](Self::to_dense) and the Hungarian matching allocate k·k_est.
///
/// A `Contingency` is never empty: [`Contingency::new`] rejects empty input.
///
/// ```
/// use terrain_eval::metrics::Contingency;
///
/// let c = Contingency::new(&[5, 5, 2, 2, 2], &[1, 0, 0, 0, 9])?;
/// assert_eq!(c.row_labels(), &[5, 2]);
/// assert_eq!(c.col_labels(), &[1, 0, 9]);
/// assert_eq!(c.to_dense(), vec![vec![1, 1, 0], vec![0, 2, 1]]);
/// assert_eq!(c.row_sums(), &[2, 3]);
/// assert_eq!(c.col_sums(), &[1, 3, 1]);
/// # Ok::<(), terrain_eval::metrics::MetricsError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Contingency {
    row_labels: Vec<u32>,
    col_labels: Vec<u32>,
    row_sums: Vec<usize>,
    col_sums: Vec<usize>,
    cells: Vec<Cell>,
    n_samples: usize,
}

impl Contingency {
    /// Builds the table of `truth` (rows) against `pred` (columns).
    ///
    /// # Errors
    ///
    /// [`MetricsError::LengthMismatch`] if the slices differ in length,
    /// [`MetricsError::Empty`] if they are empty, and
    /// [`MetricsError::TooManySamples`] beyond [`MAX_SAMPLES`].
    pub fn new(truth: &[u32], pred: &[u32]) -> Result<Self, MetricsError> {
        check_lengths(truth.len(), pred.len())?;
        Ok(Self::from_dense(
            &DenseLabels::new(truth),
            &DenseLabels::new(pred),
        ))
    }

    /// Builds the table from two densified labellings of the same, checked length.
    pub(crate) fn from_dense(rows: &DenseLabels, cols: &DenseLabels) -> Self {
        let n_samples = rows.index.len();
        let mut pairs: Vec<(usize, usize)> = rows
            .index
            .iter()
            .copied()
            .zip(cols.index.iter().copied())
            .collect();
        pairs.sort_unstable();
        let mut cells: Vec<Cell> = Vec::new();
        for (row, col) in pairs {
            match cells.last_mut() {
                Some(last) if last.row == row && last.col == col => last.count += 1,
                _ => cells.push(Cell { row, col, count: 1 }),
            }
        }
        Self {
            row_labels: rows.labels.clone(),
            col_labels: cols.labels.clone(),
            row_sums: rows.sizes.clone(),
            col_sums: cols.sizes.clone(),
            cells,
            n_samples,
        }
    }

    /// N, the number of samples; at least 1.
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }

    /// k, the number of distinct truth labels (rows).
    pub fn n_rows(&self) -> usize {
        self.row_labels.len()
    }

    /// k_est, the number of distinct predicted labels (columns).
    pub fn n_cols(&self) -> usize {
        self.col_labels.len()
    }

    /// The truth label of each row, in order of first appearance.
    pub fn row_labels(&self) -> &[u32] {
        &self.row_labels
    }

    /// The predicted label of each column, in order of first appearance.
    pub fn col_labels(&self) -> &[u32] {
        &self.col_labels
    }

    /// Row sums a_i = Σ_j n_ij: the size of each truth class.
    pub fn row_sums(&self) -> &[usize] {
        &self.row_sums
    }

    /// Column sums b_j = Σ_i n_ij: the size of each predicted cluster.
    pub fn col_sums(&self) -> &[usize] {
        &self.col_sums
    }

    /// The non-zero cells, sorted by row, then column.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// n_ij for row `row` and column `col`, 0 for an empty cell, `None` if either
    /// index is out of range.
    pub fn get(&self, row: usize, col: usize) -> Option<usize> {
        if row >= self.n_rows() || col >= self.n_cols() {
            return None;
        }
        let count = self
            .cells
            .binary_search_by(|c| (c.row, c.col).cmp(&(row, col)))
            .map_or(0, |i| self.cells[i].count);
        Some(count)
    }

    /// Row index of a truth label, if it occurs.
    pub fn row_of(&self, label: u32) -> Option<usize> {
        self.row_labels.iter().position(|&l| l == label)
    }

    /// Column index of a predicted label, if it occurs.
    pub fn col_of(&self, label: u32) -> Option<usize> {
        self.col_labels.iter().position(|&l| l == label)
    }

    /// The table of `pred` against `truth`: rows and columns swapped.
    pub fn transpose(&self) -> Self {
        let mut cells: Vec<Cell> = self
            .cells
            .iter()
            .map(|c| Cell {
                row: c.col,
                col: c.row,
                count: c.count,
            })
            .collect();
        cells.sort_unstable_by_key(|c| (c.row, c.col));
        Self {
            row_labels: self.col_labels.clone(),
            col_labels: self.row_labels.clone(),
            row_sums: self.col_sums.clone(),
            col_sums: self.row_sums.clone(),
            cells,
            n_samples: self.n_samples,
        }
    }

    /// The full k × k_est table, `dense[i][j] = n_ij`.
    ///
    /// This allocates k·k_est counts; the metrics themselves never need it.
    pub fn to_dense(&self) -> Vec<Vec<usize>> {
        let mut dense = vec![vec![0; self.n_cols()]; self.n_rows()];
        for c in &self.cells {
            dense[c.row][c.col] = c.count;
        }
        dense
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relabels_in_order_of_first_appearance() {
        let c = Contingency::new(&[7, 7, 3, 3, 3, 9], &[2, 0, 0, 0, 2, 2]).unwrap();
        assert_eq!(c.n_samples(), 6);
        assert_eq!(c.row_labels(), &[7, 3, 9]);
        assert_eq!(c.col_labels(), &[2, 0]);
        assert_eq!(c.to_dense(), vec![vec![1, 1], vec![1, 2], vec![1, 0]]);
        assert_eq!(c.row_sums(), &[2, 3, 1]);
        assert_eq!(c.col_sums(), &[3, 3]);
        assert_eq!(c.cells().len(), 5);
        assert_eq!(c.get(1, 1), Some(2));
        assert_eq!(c.get(2, 1), Some(0));
        assert_eq!(c.get(3, 0), None);
        assert_eq!(c.get(0, 2), None);
        assert_eq!(c.row_of(9), Some(2));
        assert_eq!(c.row_of(4), None);
        assert_eq!(c.col_of(0), Some(1));
    }

    #[test]
    fn sums_add_up_to_n() {
        let truth = [0, 1, 2, 0, 1, 2, 0, 0, 4_000_000_000];
        let pred = [1, 1, 1, 2, 2, 2, 3, 3, 3];
        let c = Contingency::new(&truth, &pred).unwrap();
        assert_eq!(c.row_sums().iter().sum::<usize>(), 9);
        assert_eq!(c.col_sums().iter().sum::<usize>(), 9);
        assert_eq!(c.cells().iter().map(|c| c.count).sum::<usize>(), 9);
        for (i, &a) in c.row_sums().iter().enumerate() {
            let row: usize = (0..c.n_cols()).map(|j| c.get(i, j).unwrap()).sum();
            assert_eq!(row, a);
        }
    }

    #[test]
    fn label_values_do_not_matter() {
        let a = Contingency::new(&[0, 0, 1, 2, 2], &[1, 0, 0, 1, 1]).unwrap();
        let b = Contingency::new(&[9, 9, 4, 0, 0], &[u32::MAX, 5, 5, u32::MAX, u32::MAX]).unwrap();
        assert_eq!(a.to_dense(), b.to_dense());
        assert_eq!(a.cells(), b.cells());
    }

    #[test]
    fn transpose_swaps_rows_and_columns() {
        let c = Contingency::new(&[0, 0, 1, 2, 2], &[1, 0, 0, 1, 1]).unwrap();
        let t = c.transpose();
        assert_eq!(
            t,
            Contingency::new(&[1, 0, 0, 1, 1], &[0, 0, 1, 2, 2]).unwrap()
        );
        assert_eq!(t.transpose(), c);
    }

    #[test]
    fn rejects_empty_input() {
        assert_eq!(Contingency::new(&[], &[]), Err(MetricsError::Empty));
    }

    #[test]
    fn rejects_length_mismatch() {
        let err = Contingency::new(&[0; 10], &[0; 9]).unwrap_err();
        assert_eq!(err, MetricsError::LengthMismatch { truth: 10, pred: 9 });
    }

    #[test]
    fn rejects_too_many_samples() {
        // Checked on lengths alone: 2³² labels would need 16 GiB.
        assert_eq!(check_len(MAX_SAMPLES), Ok(MAX_SAMPLES));
        #[cfg(target_pointer_width = "64")]
        assert_eq!(
            check_lengths(MAX_SAMPLES + 1, MAX_SAMPLES + 1),
            Err(MetricsError::TooManySamples {
                n_samples: MAX_SAMPLES + 1,
                max: MAX_SAMPLES
            })
        );
    }
}
