//! True positive rates: the average per-class TPR of a classifier (dissertation
//! eq. 2.1), its confusion matrix, and the Hungarian-matched TPR of a clustering
//! (eq. 3.25; ALGORITHMS.md §10, A54).

use pathfinding::kuhn_munkres::kuhn_munkres;
use pathfinding::matrix::Matrix;
use serde::Serialize;

use super::contingency::check_lengths;
use super::{Cell, Contingency, MetricsError};

/// Recall of one class: `correct / support`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[non_exhaustive]
pub struct ClassRecall {
    /// The class label.
    pub class: u32,
    /// n_j, the number of samples of this class in the truth; > 0.
    pub support: usize,
    /// correct_j, the number of those samples predicted as (or matched to) this class.
    pub correct: usize,
    /// TPR_j = correct_j / n_j, in [0, 1].
    pub recall: f64,
}

impl ClassRecall {
    fn new(class: u32, support: usize, correct: usize) -> Self {
        Self {
            class,
            support,
            correct,
            recall: correct as f64 / support as f64,
        }
    }
}

/// Mean of the recalls, summed in the given order.
fn mean_recall(recalls: impl ExactSizeIterator<Item = f64>) -> f64 {
    let k = recalls.len();
    recalls.sum::<f64>() / k as f64
}

/// The confusion matrix of a classifier's predictions against the truth, over the
/// class labels of both (dissertation §2.1.1).
///
/// Here, unlike in [`Contingency`], the label values mean something: prediction
/// `j` is correct for a sample of class `j`. Labels are kept sorted, so that
/// index `i` of [`labels`](Self::labels), [`support`](Self::support),
/// [`predicted`](Self::predicted) and [`correct`](Self::correct) is the i-th
/// smallest label that occurs in either slice. The matrix is stored sparsely.
///
/// ```
/// use terrain_eval::metrics::ConfusionMatrix;
///
/// let cm = ConfusionMatrix::new(&[0, 0, 0, 1, 1, 2], &[0, 0, 1, 1, 1, 0])?;
/// assert_eq!(cm.to_dense(), vec![vec![2, 1, 0], vec![0, 2, 0], vec![1, 0, 0]]);
/// assert_eq!(cm.average_tpr(), (2.0 / 3.0 + 1.0 + 0.0) / 3.0);
/// # Ok::<(), terrain_eval::metrics::MetricsError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ConfusionMatrix {
    labels: Vec<u32>,
    /// row = truth label index, col = predicted label index, both into `labels`.
    cells: Vec<Cell>,
    support: Vec<usize>,
    predicted: Vec<usize>,
    correct: Vec<usize>,
    n_samples: usize,
}

impl ConfusionMatrix {
    /// Counts the predictions `pred` of the classes `truth`.
    ///
    /// # Errors
    ///
    /// [`MetricsError::LengthMismatch`] if the slices differ in length,
    /// [`MetricsError::Empty`] if they are empty, [`MetricsError::TooManySamples`]
    /// beyond [`MAX_SAMPLES`](super::MAX_SAMPLES).
    pub fn new(truth: &[u32], pred: &[u32]) -> Result<Self, MetricsError> {
        let n_samples = check_lengths(truth.len(), pred.len())?;
        let mut labels: Vec<u32> = truth.iter().chain(pred).copied().collect();
        labels.sort_unstable();
        labels.dedup();
        let index = |l: u32| labels.binary_search(&l).unwrap_or(0);
        let k = labels.len();
        let (mut support, mut predicted, mut correct) = (vec![0; k], vec![0; k], vec![0; k]);
        let mut pairs: Vec<(usize, usize)> = truth
            .iter()
            .zip(pred)
            .map(|(&t, &p)| (index(t), index(p)))
            .collect();
        pairs.sort_unstable();
        let mut cells: Vec<Cell> = Vec::new();
        for (row, col) in pairs {
            support[row] += 1;
            predicted[col] += 1;
            if row == col {
                correct[row] += 1;
            }
            match cells.last_mut() {
                Some(last) if last.row == row && last.col == col => last.count += 1,
                _ => cells.push(Cell { row, col, count: 1 }),
            }
        }
        Ok(Self {
            labels,
            cells,
            support,
            predicted,
            correct,
            n_samples,
        })
    }

    /// N, the number of samples.
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }

    /// The sorted, distinct labels occurring in the truth or the prediction.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// n_j: the number of truth samples of each label (0 for labels only predicted).
    pub fn support(&self) -> &[usize] {
        &self.support
    }

    /// The number of predictions of each label.
    pub fn predicted(&self) -> &[usize] {
        &self.predicted
    }

    /// correct_j: the diagonal, samples of class j predicted as j.
    pub fn correct(&self) -> &[usize] {
        &self.correct
    }

    /// The non-zero cells; `row` indexes the truth label and `col` the predicted
    /// label, both into [`labels`](Self::labels).
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Number of samples of class `truth` predicted as `pred`; 0 for labels that
    /// do not occur.
    pub fn get(&self, truth: u32, pred: u32) -> usize {
        let (Ok(row), Ok(col)) = (
            self.labels.binary_search(&truth),
            self.labels.binary_search(&pred),
        ) else {
            return 0;
        };
        self.cells
            .binary_search_by(|c| (c.row, c.col).cmp(&(row, col)))
            .map_or(0, |i| self.cells[i].count)
    }

    /// Per-class TPR_j = correct_j / n_j for the classes that occur in the truth,
    /// in label order (dissertation eq. 2.1, ALGORITHMS.md §10).
    pub fn per_class(&self) -> Vec<ClassRecall> {
        self.labels
            .iter()
            .zip(self.support.iter().zip(&self.correct))
            .filter(|(_, (support, _))| **support > 0)
            .map(|(&class, (&support, &correct))| ClassRecall::new(class, support, correct))
            .collect()
    }

    /// Average per-class TPR = (1/k) Σ_j correct_j / n_j over the k classes that
    /// occur in the truth (dissertation eq. 2.1, ALGORITHMS.md §10); labels that
    /// are only predicted count as errors of the classes they were predicted for.
    /// Equal to sklearn's `balanced_accuracy_score`. In [0, 1].
    pub fn average_tpr(&self) -> f64 {
        let per_class = self.per_class();
        mean_recall(per_class.iter().map(|c| c.recall))
    }

    /// Overall accuracy Σ_j correct_j / N.
    pub fn accuracy(&self) -> f64 {
        self.correct.iter().sum::<usize>() as f64 / self.n_samples as f64
    }

    /// The full k × k matrix, `dense[i][j]` = samples of `labels()[i]` predicted
    /// as `labels()[j]`.
    pub fn to_dense(&self) -> Vec<Vec<usize>> {
        let k = self.labels.len();
        let mut dense = vec![vec![0; k]; k];
        for c in &self.cells {
            dense[c.row][c.col] = c.count;
        }
        dense
    }
}

/// Average per-class TPR (1/k) Σ_j correct_j / n_j of class predictions, over the
/// classes that occur in the truth (dissertation eq. 2.1, ALGORITHMS.md §10); see
/// [`ConfusionMatrix::average_tpr`].
///
/// # Errors
///
/// As [`ConfusionMatrix::new`].
pub fn average_tpr(truth: &[u32], pred: &[u32]) -> Result<f64, MetricsError> {
    Ok(ConfusionMatrix::new(truth, pred)?.average_tpr())
}

/// Per-class TPR_j = correct_j / n_j of class predictions, for the classes that
/// occur in the truth, in label order; see [`ConfusionMatrix::per_class`].
///
/// # Errors
///
/// As [`ConfusionMatrix::new`].
pub fn per_class_tpr(truth: &[u32], pred: &[u32]) -> Result<Vec<ClassRecall>, MetricsError> {
    Ok(ConfusionMatrix::new(truth, pred)?.per_class())
}

/// Where the Hungarian matching sent one predicted cluster.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub struct ClusterMatch {
    /// The cluster label.
    pub cluster: u32,
    /// The class it is matched to; `None` for a cluster left unmatched when
    /// k_est > k, whose samples all count as errors.
    pub class: Option<u32>,
    /// b_l, the number of samples in the cluster.
    pub size: usize,
    /// Samples of the cluster that belong to its matched class (0 if unmatched).
    pub matched: usize,
}

/// Result of [`hungarian_tpr`]: the clustering TPR after matching clusters to
/// classes, and the matching.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HungarianMatching {
    tpr: f64,
    matched: usize,
    n_samples: usize,
    per_class: Vec<ClassRecall>,
    mapping: Vec<ClusterMatch>,
}

impl HungarianMatching {
    /// TPR = (1/k) Σ_j correct_j / n_j, with correct_j the count of the cluster
    /// matched to class j (0 if class j is unmatched); in [0, 1].
    pub fn tpr(&self) -> f64 {
        self.tpr
    }

    /// Σ_j correct_j, the maximised matched count: N − d(Y, Y*) of eq. 3.25.
    pub fn matched(&self) -> usize {
        self.matched
    }

    /// Fraction of all samples matched correctly, `matched / N`.
    pub fn accuracy(&self) -> f64 {
        self.matched as f64 / self.n_samples as f64
    }

    /// Recall of each truth class under the matching, in class-label order.
    pub fn per_class(&self) -> &[ClassRecall] {
        &self.per_class
    }

    /// The matching of every predicted cluster, in cluster-label order.
    pub fn mapping(&self) -> &[ClusterMatch] {
        &self.mapping
    }

    /// The class a cluster is matched to; `None` if the cluster is unmatched or
    /// does not occur.
    pub fn class_of(&self, cluster: u32) -> Option<u32> {
        self.mapping
            .binary_search_by_key(&cluster, |m| m.cluster)
            .ok()
            .and_then(|i| self.mapping[i].class)
    }
}

impl Contingency {
    /// Matches clusters (columns) to classes (rows) one-to-one by the Hungarian
    /// method, maximising the matched count Σ n_{j,σ(j)} (eq. 3.25, ALGORITHMS.md
    /// §10, A54: the count, not the TPR), then averages the per-class recall:
    ///
    /// ```text
    /// TPR = (1/k) Σ_j n_{j,σ(j)} / n_j
    /// ```
    ///
    /// When k_est > k, the k_est − k unmatched clusters count as errors; when
    /// k_est < k, the k − k_est unmatched classes have recall 0. Uses
    /// `pathfinding::kuhn_munkres` on the k × k_est table (dense, O(k·k_est)
    /// memory, O(max(k, k_est)³) time), equivalent to
    /// `scipy.optimize.linear_sum_assignment(-C)`.
    ///
    /// If several matchings reach the maximum count, the one chosen depends only
    /// on the order in which the labels first appear, never on their values; the
    /// per-class recalls are summed in that order too, so relabelling either side
    /// gives a bit-identical TPR.
    pub fn hungarian_matching(&self) -> HungarianMatching {
        let (k, k_est) = (self.n_rows(), self.n_cols());
        // class_of_col[col] = matched row.
        let mut class_of_col: Vec<Option<usize>> = vec![None; k_est];
        // Counts are ≤ MAX_SAMPLES = u32::MAX, so they and their sums fit in i64.
        // kuhn_munkres needs rows ≤ columns: put the smaller side on the rows.
        // Both sides are non-empty, so neither Matrix::new nor kuhn_munkres panics.
        if k_est <= k {
            let mut w = Matrix::new(k_est, k, 0i64);
            for c in self.cells() {
                w[(c.col, c.row)] = c.count as i64;
            }
            let (_, row_of_col) = kuhn_munkres(&w);
            for (col, row) in row_of_col.into_iter().enumerate() {
                class_of_col[col] = Some(row);
            }
        } else {
            let mut w = Matrix::new(k, k_est, 0i64);
            for c in self.cells() {
                w[(c.row, c.col)] = c.count as i64;
            }
            let (_, col_of_row) = kuhn_munkres(&w);
            for (row, col) in col_of_row.into_iter().enumerate() {
                class_of_col[col] = Some(row);
            }
        }
        let mut correct = vec![0usize; k];
        let mut mapping: Vec<ClusterMatch> = class_of_col
            .iter()
            .enumerate()
            .map(|(col, &row)| {
                let matched = row.map_or(0, |r| self.get(r, col).unwrap_or(0));
                if let Some(r) = row {
                    correct[r] = matched;
                }
                ClusterMatch {
                    cluster: self.col_labels()[col],
                    class: row.map(|r| self.row_labels()[r]),
                    size: self.col_sums()[col],
                    matched,
                }
            })
            .collect();
        let mut per_class: Vec<ClassRecall> = self
            .row_labels()
            .iter()
            .zip(self.row_sums().iter().zip(&correct))
            .map(|(&class, (&support, &correct))| ClassRecall::new(class, support, correct))
            .collect();
        let tpr = mean_recall(per_class.iter().map(|c| c.recall));
        per_class.sort_unstable_by_key(|c| c.class);
        mapping.sort_unstable_by_key(|m| m.cluster);
        HungarianMatching {
            tpr,
            matched: correct.iter().sum(),
            n_samples: self.n_samples(),
            per_class,
            mapping,
        }
    }
}

/// Hungarian-matched TPR of a clustering `pred` against the classes `truth`, with
/// the cluster → class mapping (dissertation eq. 3.25, ALGORITHMS.md §10, A54); see
/// [`Contingency::hungarian_matching`].
///
/// ```
/// use terrain_eval::metrics::hungarian_tpr;
///
/// // Cluster 7 is class 0, cluster 3 is class 1; 1 of 3 class-0 samples is wrong.
/// let m = hungarian_tpr(&[0, 0, 0, 1, 1], &[7, 7, 3, 3, 3])?;
/// assert_eq!(m.tpr(), (2.0 / 3.0 + 1.0) / 2.0);
/// assert_eq!(m.class_of(7), Some(0));
/// assert_eq!(m.class_of(3), Some(1));
/// # Ok::<(), terrain_eval::metrics::MetricsError>(())
/// ```
///
/// # Errors
///
/// As [`Contingency::new`].
pub fn hungarian_tpr(truth: &[u32], pred: &[u32]) -> Result<HungarianMatching, MetricsError> {
    Ok(Contingency::new(truth, pred)?.hungarian_matching())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confusion_matrix_counts() {
        let cm = ConfusionMatrix::new(&[2, 2, 0, 0, 0, 5], &[2, 0, 0, 0, 9, 5]).unwrap();
        assert_eq!(cm.labels(), &[0, 2, 5, 9]);
        assert_eq!(cm.support(), &[3, 2, 1, 0]);
        assert_eq!(cm.predicted(), &[3, 1, 1, 1]);
        assert_eq!(cm.correct(), &[2, 1, 1, 0]);
        assert_eq!(cm.get(2, 0), 1);
        assert_eq!(cm.get(0, 9), 1);
        assert_eq!(cm.get(9, 0), 0);
        assert_eq!(cm.get(1, 1), 0);
        assert_eq!(cm.n_samples(), 6);
        assert_eq!(cm.accuracy(), 4.0 / 6.0);
        let per_class = cm.per_class();
        assert_eq!(per_class.len(), 3, "label 9 is only predicted");
        assert_eq!(per_class[0], ClassRecall::new(0, 3, 2));
        assert_eq!(per_class[1].recall, 0.5);
        assert_eq!(per_class[2].recall, 1.0);
        // (2/3 + 1/2 + 1)/3
        assert_eq!(cm.average_tpr(), (2.0 / 3.0 + 0.5 + 1.0) / 3.0);
    }

    #[test]
    fn average_tpr_weights_classes_equally() {
        // 9 of class 0 right, the single class-1 sample wrong: accuracy 0.9, TPR 0.5.
        let truth = [0, 0, 0, 0, 0, 0, 0, 0, 0, 1];
        let pred = [0; 10];
        assert_eq!(average_tpr(&truth, &pred).unwrap(), 0.5);
        assert_eq!(ConfusionMatrix::new(&truth, &pred).unwrap().accuracy(), 0.9);
        let per_class = per_class_tpr(&truth, &pred).unwrap();
        assert_eq!(
            per_class.iter().map(|c| c.recall).collect::<Vec<_>>(),
            [1.0, 0.0]
        );
    }

    #[test]
    fn hungarian_square() {
        // Clusters are a permutation of classes with one mistake.
        let truth = [0, 0, 0, 1, 1, 1, 2, 2];
        let pred = [5, 5, 5, 9, 9, 5, 1, 1];
        let m = hungarian_tpr(&truth, &pred).unwrap();
        assert_eq!(m.matched(), 7);
        assert_eq!(m.tpr(), (1.0 + 2.0 / 3.0 + 1.0) / 3.0);
        assert_eq!(m.accuracy(), 7.0 / 8.0);
        assert_eq!(m.class_of(5), Some(0));
        assert_eq!(m.class_of(9), Some(1));
        assert_eq!(m.class_of(1), Some(2));
        assert_eq!(m.class_of(4), None);
        let clusters: Vec<u32> = m.mapping().iter().map(|c| c.cluster).collect();
        assert_eq!(clusters, [1, 5, 9]);
    }

    #[test]
    fn hungarian_maximises_count_not_greedy() {
        // Greedy (largest cell first) takes (class 0, cluster 0) = 5 and is left
        // with (1, 1) = 0: 5. The optimum is (0,1) + (1,0) = 4 + 4 = 8.
        let mut truth = vec![0; 9];
        let mut pred = vec![0, 0, 0, 0, 0, 1, 1, 1, 1];
        truth.extend([1, 1, 1, 1]);
        pred.extend([0, 0, 0, 0]);
        let m = hungarian_tpr(&truth, &pred).unwrap();
        assert_eq!(m.matched(), 8);
        assert_eq!(m.class_of(1), Some(0));
        assert_eq!(m.class_of(0), Some(1));
        assert_eq!(m.tpr(), (4.0 / 9.0 + 1.0) / 2.0);
    }

    #[test]
    fn hungarian_more_clusters_than_classes() {
        // k = 2, k_est = 3: cluster 2 is left unmatched and its samples are errors.
        let truth = [0, 0, 0, 0, 1, 1, 1, 1];
        let pred = [0, 0, 0, 2, 1, 1, 1, 2];
        let m = hungarian_tpr(&truth, &pred).unwrap();
        assert_eq!(m.class_of(0), Some(0));
        assert_eq!(m.class_of(1), Some(1));
        assert_eq!(m.class_of(2), None);
        assert_eq!(m.mapping()[2].matched, 0);
        assert_eq!(m.mapping()[2].size, 2);
        assert_eq!(m.matched(), 6);
        assert_eq!(m.tpr(), 0.75);
    }

    #[test]
    fn hungarian_fewer_clusters_than_classes() {
        // k = 3, k_est = 2: class 2 is left unmatched with recall 0.
        let truth = [0, 0, 0, 1, 1, 1, 2, 2];
        let pred = [4, 4, 4, 3, 3, 3, 3, 4];
        let m = hungarian_tpr(&truth, &pred).unwrap();
        assert_eq!(m.class_of(4), Some(0));
        assert_eq!(m.class_of(3), Some(1));
        let recalls: Vec<f64> = m.per_class().iter().map(|c| c.recall).collect();
        assert_eq!(recalls, [1.0, 1.0, 0.0]);
        assert_eq!(m.tpr(), 2.0 / 3.0);
    }

    #[test]
    fn hungarian_trivial_partitions() {
        let m = hungarian_tpr(&[3; 4], &[8; 4]).unwrap();
        assert_eq!(m.tpr(), 1.0);
        assert_eq!(m.class_of(8), Some(3));
        let m = hungarian_tpr(&[1], &[2]).unwrap();
        assert_eq!(m.tpr(), 1.0);
    }

    #[test]
    fn rejects_empty_input() {
        assert_eq!(ConfusionMatrix::new(&[], &[]), Err(MetricsError::Empty));
        assert_eq!(average_tpr(&[], &[]), Err(MetricsError::Empty));
        assert_eq!(per_class_tpr(&[], &[]), Err(MetricsError::Empty));
        assert_eq!(hungarian_tpr(&[], &[]), Err(MetricsError::Empty));
    }

    #[test]
    fn rejects_length_mismatch() {
        let e = MetricsError::LengthMismatch { truth: 10, pred: 9 };
        assert_eq!(average_tpr(&[0; 10], &[0; 9]), Err(e));
        assert_eq!(per_class_tpr(&[0; 10], &[0; 9]), Err(e));
        assert_eq!(hungarian_tpr(&[0; 10], &[0; 9]), Err(e));
    }
}
