//! One CART-style tree of the forest as a flat node array (ALGORITHMS.md §2.6):
//! grown to purity on its sample with `m` random features per split and the
//! exact Gini-decrease-maximising threshold (sort-based search).
//!
//! Layout: nodes in depth-first pre-order, so an internal node's left child is
//! the next node and only the right child's index is stored. One node is 16
//! bytes; a traversal walks forward through the array, which keeps the common
//! left-going steps on the same or the next cache line.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::params::{ForestParams, LeafCounts, TreeSample};
use crate::classifier::TrainingSet;
use crate::error::ClassifierError;
use terrain_math::CheckError;

/// `Node::feature` of a leaf.
const LEAF: u32 = u32::MAX;

/// A node: internal nodes send `x` to the left child (the next node) when
/// `x[feature] <= threshold` and to node `next` otherwise; a leaf has
/// `feature == u32::MAX` and `next` is its leaf index (into the class counts).
///
/// Serialised as the triple `[feature, threshold, next]` (a forest has tens of
/// thousands of nodes; field names would triple the model file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "(u32, f64, u32)", into = "(u32, f64, u32)")]
pub(super) struct Node {
    threshold: f64,
    feature: u32,
    next: u32,
}

impl Node {
    /// The leaf index, for a leaf.
    pub(super) fn leaf(&self) -> Option<u32> {
        (self.feature == LEAF).then_some(self.next)
    }

    /// Split feature of an internal node.
    pub(super) fn feature(&self) -> u32 {
        self.feature
    }

    /// Split threshold of an internal node.
    pub(super) fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Right child of an internal node.
    pub(super) fn right(&self) -> u32 {
        self.next
    }
}

impl From<(u32, f64, u32)> for Node {
    fn from((feature, threshold, next): (u32, f64, u32)) -> Self {
        Node {
            threshold,
            feature,
            next,
        }
    }
}

impl From<Node> for (u32, f64, u32) {
    fn from(n: Node) -> Self {
        (n.feature, n.threshold, n.next)
    }
}

/// A grown tree: its nodes and the class counts of its leaves
/// (`n_leaves × k`, row-major; leaf `j` is the `j`-th leaf in node order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Tree {
    nodes: Vec<Node>,
    counts: Vec<u32>,
}

impl Tree {
    /// The leaf index `x` reaches, one node at a time: the oracle of the
    /// lockstep walk in `flat.rs`, and the walk that gives the A19 leaf counts.
    /// `x` must have the forest's dimension and the tree must be valid
    /// ([`Tree::validate`]).
    #[inline]
    pub(super) fn leaf(&self, x: &[f64]) -> usize {
        let mut i = 0;
        loop {
            let n = self.nodes[i];
            if n.feature == LEAF {
                return n.next as usize;
            }
            i = if x[n.feature as usize] <= n.threshold {
                i + 1
            } else {
                n.next as usize
            };
        }
    }

    /// Class counts of leaf `leaf`.
    #[cfg(test)]
    pub(super) fn leaf_counts(&self, leaf: usize, k: usize) -> &[u32] {
        &self.counts[leaf * k..(leaf + 1) * k]
    }

    /// The nodes, in pre-order.
    pub(super) fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// All leaf class counts, `n_leaves × k`.
    pub(super) fn counts(&self) -> &[u32] {
        &self.counts
    }

    /// Number of edges on the longest root-to-leaf path (for a valid tree).
    pub(super) fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, d)) = stack.pop() {
            let n = self.nodes[i];
            if n.feature == LEAF {
                deepest = deepest.max(d);
            } else {
                stack.push((n.next as usize, d + 1));
                stack.push((i + 1, d + 1));
            }
        }
        deepest
    }

    /// Number of nodes.
    pub(super) fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Number of leaves (for a valid tree).
    pub(super) fn n_leaves(&self, k: usize) -> usize {
        self.counts.len() / k.max(1)
    }

    /// Checks a deserialised tree: every internal node's feature below `dim`,
    /// a finite threshold and children after it in range, every node reached
    /// exactly once from the root (so a traversal ends in a leaf), leaves
    /// numbered in node order, `n_leaves × k` counts and no empty leaf.
    pub(super) fn validate(
        &self,
        tree: usize,
        dim: usize,
        k: usize,
    ) -> Result<(), ClassifierError> {
        let bad = |detail: String| ClassifierError::Numerical {
            what: "random forest tree check",
            detail: format!("tree {tree}: {detail}"),
        };
        let len = self.nodes.len();
        if len == 0 || len > u32::MAX as usize {
            return Err(bad(format!("{len} nodes")));
        }
        let mut leaves = 0usize;
        for (i, n) in self.nodes.iter().enumerate() {
            if n.feature == LEAF {
                if n.next as usize != leaves {
                    return Err(bad(format!(
                        "leaf node {i} has leaf index {}, expected {leaves}",
                        n.next
                    )));
                }
                leaves += 1;
            } else {
                if n.feature as usize >= dim {
                    return Err(bad(format!(
                        "node {i} splits on feature {}, the dimension is {dim}",
                        n.feature
                    )));
                }
                if !n.threshold.is_finite() {
                    return Err(bad(format!("node {i} has threshold {}", n.threshold)));
                }
                let right = n.next as usize;
                if !(i + 1 < right && right < len) {
                    return Err(bad(format!(
                        "node {i} has right child {right}, expected in {}..{len}",
                        i + 2
                    )));
                }
            }
        }
        if self.counts.len() != leaves * k {
            return Err(CheckError::Length {
                what: "random forest leaf counts",
                got: self.counts.len(),
                expected: leaves * k,
            }
            .into());
        }
        if let Some(j) = self
            .counts
            .chunks_exact(k)
            .position(|c| c.iter().all(|&v| v == 0))
        {
            return Err(bad(format!("leaf {j} holds no training rows")));
        }
        // Every node exactly once from the root: children come after their
        // parent, so this is a tree and every traversal ends in a leaf.
        let mut seen = vec![false; len];
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut seen[i], true) {
                return Err(bad(format!("node {i} is reached twice")));
            }
            let n = self.nodes[i];
            if n.feature != LEAF {
                stack.push(n.next as usize);
                stack.push(i + 1);
            }
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(bad(format!("node {i} is not reachable from the root")));
        }
        Ok(())
    }
}

/// A uniform index below `n` (`1 ≤ n ≤ u32::MAX`), drawn as a `u32` so that
/// the stream is the same on 32- and 64-bit targets.
#[inline]
fn below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    rng.random_range(0..n as u32) as usize
}

/// Grows one tree with its own generator (seed derived by the caller).
///
/// The caller guarantees `data.len() < 2^31` (so node and row indices fit
/// `u32`) and `1 ≤ m ≤ d`.
pub(super) fn grow_tree(
    data: &TrainingSet<'_>,
    params: &ForestParams,
    m: usize,
    seed: u64,
) -> Tree {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (n, d, k) = (data.len(), data.dim(), data.n_classes());
    let mut rows: Vec<u32> = match params.sample {
        TreeSample::Bootstrap => (0..n).map(|_| below(&mut rng, n) as u32).collect(),
        TreeSample::FullSet => (0..n as u32).collect(),
    };
    let mut search = SplitSearch {
        x: data.x(),
        y: data.y(),
        d,
        m,
        features: (0..d as u32).collect(),
        pairs: Vec::with_capacity(n),
        left: vec![0; k],
    };
    let mut nodes: Vec<Node> = Vec::with_capacity(2 * n.min(1 << 16));
    let mut in_bag: Vec<u32> = Vec::new();
    let mut total = vec![0u32; k];
    const NO_PARENT: usize = usize::MAX;
    // (start, end, parent whose right child this is): depth-first, left first,
    // so the left child of node i is node i + 1.
    let mut stack: Vec<(usize, usize, usize)> = vec![(0, rows.len(), NO_PARENT)];
    while let Some((start, end, parent)) = stack.pop() {
        let id = nodes.len();
        if parent != NO_PARENT {
            nodes[parent].next = id as u32;
        }
        total.fill(0);
        for &r in &rows[start..end] {
            total[data.y()[r as usize] as usize] += 1;
        }
        let pure = total.iter().filter(|&&c| c > 0).count() <= 1;
        let split = if pure {
            None
        } else {
            search.best_split(&rows[start..end], &total, &mut rng)
        };
        match split {
            None => {
                let leaf = in_bag.len() / k;
                nodes.push(Node {
                    threshold: 0.0,
                    feature: LEAF,
                    next: leaf as u32,
                });
                in_bag.extend_from_slice(&total);
            }
            Some(s) => {
                let part = &mut rows[start..end];
                let f = s.feature as usize;
                let mut mid = 0;
                for j in 0..part.len() {
                    if data.x()[part[j] as usize * d + f] <= s.threshold {
                        part.swap(mid, j);
                        mid += 1;
                    }
                }
                nodes.push(Node {
                    threshold: s.threshold,
                    feature: s.feature,
                    next: 0,
                });
                stack.push((start + mid, end, id));
                stack.push((start, start + mid, NO_PARENT));
            }
        }
    }
    let mut tree = Tree {
        nodes,
        counts: in_bag,
    };
    if params.leaf_counts == LeafCounts::FullTrainingSet {
        // A19: the estimation examples are the full training set.
        let mut counts = vec![0u32; tree.counts.len()];
        for (i, &label) in data.y().iter().enumerate() {
            counts[tree.leaf(data.row(i)) * k + label as usize] += 1;
        }
        tree.counts = counts;
    }
    tree
}

/// The chosen split of a node.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Split {
    feature: u32,
    threshold: f64,
    score: f64,
}

/// Scratch of the split search, reused over the nodes of one tree.
struct SplitSearch<'a> {
    x: &'a [f64],
    y: &'a [u32],
    d: usize,
    m: usize,
    /// A permutation of the features; the first draws of a node are a partial
    /// Fisher–Yates shuffle of it.
    features: Vec<u32>,
    /// (value, label) of the node's rows for one feature.
    pairs: Vec<(f64, u32)>,
    left: Vec<u32>,
}

impl SplitSearch<'_> {
    /// The best split over `m` random non-constant features, or `None` if every
    /// feature is constant on the node.
    ///
    /// As scikit-learn does, a feature that turns out constant on the node does
    /// not count towards the `m` tried: the draw goes on until `m` features that
    /// can split were tried or none is left, so that "grown to purity" holds
    /// whenever the node's rows are separable at all. Ties keep the first
    /// feature drawn and the lowest threshold.
    fn best_split(&mut self, rows: &[u32], total: &[u32], rng: &mut ChaCha8Rng) -> Option<Split> {
        let d = self.d;
        let mut best: Option<Split> = None;
        let mut tried = 0;
        let mut i = 0;
        while i < d && tried < self.m {
            let j = i + below(rng, d - i);
            self.features.swap(i, j);
            let f = self.features[i];
            i += 1;
            self.pairs.clear();
            self.pairs.extend(
                rows.iter()
                    .map(|&r| (self.x[r as usize * d + f as usize], self.y[r as usize])),
            );
            self.pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let (Some(first), Some(last)) = (self.pairs.first(), self.pairs.last()) else {
                continue;
            };
            // `==` also equates −0 and +0, which `<=` cannot separate either.
            if first.0 == last.0 {
                continue;
            }
            tried += 1;
            if let Some((threshold, score)) = best_threshold(&self.pairs, total, &mut self.left)
                && best.is_none_or(|b| score > b.score)
            {
                best = Some(Split {
                    feature: f,
                    threshold,
                    score,
                });
            }
        }
        best
    }
}

/// The threshold over `pairs` (sorted by value) that maximises the Gini
/// decrease, with its score `Σ_j l_j²/n_L + Σ_j r_j²/n_R`.
///
/// ΔI = I(parent) − (n_L/n)·I(L) − (n_R/n)·I(R) with I = 1 − Σ_j p_j², so
/// ΔI = I(parent) − 1 + score/n: maximising the score (kept in exact integer
/// sums of squares, updated per moved row) maximises ΔI. Only boundaries
/// between distinct values are candidates; the threshold is their midpoint.
fn best_threshold(pairs: &[(f64, u32)], total: &[u32], left: &mut [u32]) -> Option<(f64, f64)> {
    left.fill(0);
    let n = pairs.len() as u64;
    let mut sum_l2: u64 = 0;
    let mut sum_r2: u64 = total.iter().map(|&t| u64::from(t) * u64::from(t)).sum();
    let mut best: Option<(usize, f64)> = None;
    for (pos, w) in pairs.windows(2).enumerate() {
        let c = w[0].1 as usize;
        let l = u64::from(left[c]);
        let r = u64::from(total[c]) - l;
        // Moving one row of class c: l² → (l+1)², r² → (r−1)² (r ≥ 1).
        sum_l2 += 2 * l + 1;
        sum_r2 -= 2 * r - 1;
        left[c] += 1;
        if w[0].0 < w[1].0 {
            let n_l = pos as u64 + 1;
            let score = sum_l2 as f64 / n_l as f64 + sum_r2 as f64 / (n - n_l) as f64;
            if best.is_none_or(|(_, s)| score > s) {
                best = Some((pos, score));
            }
        }
    }
    best.map(|(pos, score)| (midpoint(pairs[pos].0, pairs[pos + 1].0), score))
}

/// A threshold `t` with `a ≤ t < b` for finite `a < b`: the midpoint, or `a`
/// where rounding puts the midpoint on `b`.
fn midpoint(a: f64, b: f64) -> f64 {
    let t = a / 2.0 + b / 2.0;
    if a <= t && t < b { t } else { a }
}

/// Gini impurity I = Σ_j p_j(1 − p_j) of class counts.
#[cfg(test)]
fn gini(counts: &[u32]) -> f64 {
    let n: f64 = counts.iter().map(|&c| f64::from(c)).sum();
    counts
        .iter()
        .map(|&c| {
            let p = f64::from(c) / n;
            p * (1.0 - p)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decrease(left: &[u32], right: &[u32]) -> f64 {
        let parent: Vec<u32> = left.iter().zip(right).map(|(a, b)| a + b).collect();
        let (nl, nr) = (
            left.iter().sum::<u32>() as f64,
            right.iter().sum::<u32>() as f64,
        );
        let n = nl + nr;
        gini(&parent) - nl / n * gini(left) - nr / n * gini(right)
    }

    #[test]
    fn tiny_gini_split_is_the_hand_computed_one() {
        // Values 1..6 with labels 0 0 1 0 1 1. By hand, I(parent) = 1/2 and
        //   t = 1.5: L = (1,0), R = (2,3): ΔI = 1/2 − 5/6·(12/25)   = 1/10
        //   t = 2.5: L = (2,0), R = (1,3): ΔI = 1/2 − 4/6·(3/8)     = 1/4
        //   t = 3.5: L = (2,1), R = (1,2): ΔI = 1/2 − 2·(1/2)·(4/9) = 1/18
        //   t = 4.5: L = (3,1), R = (0,2): ΔI = 1/2 − 4/6·(3/8)     = 1/4
        //   t = 5.5: L = (3,2), R = (0,1): ΔI = 1/10
        // The maximum 1/4 is tied between 2.5 and 4.5; the lower one wins.
        let pairs: Vec<(f64, u32)> = [(1.0, 0), (2.0, 0), (3.0, 1), (4.0, 0), (5.0, 1), (6.0, 1)]
            .into_iter()
            .collect();
        let total = [3, 3];
        let (t, score) = best_threshold(&pairs, &total, &mut [0, 0]).unwrap();
        assert_eq!(t, 2.5);
        let n = 6.0;
        let delta = gini(&total) - 1.0 + score / n;
        assert!((delta - 0.25).abs() < 1e-15, "{delta}");
        assert!((decrease(&[2, 0], &[1, 3]) - 0.25).abs() < 1e-15);
        assert!((decrease(&[2, 1], &[1, 2]) - 1.0 / 18.0).abs() < 1e-15);
        assert!((decrease(&[1, 0], &[2, 3]) - 0.1).abs() < 1e-15);
        assert!((decrease(&[3, 1], &[0, 2]) - 0.25).abs() < 1e-15);
    }

    #[test]
    fn threshold_search_matches_brute_force_with_ties_and_three_classes() {
        let values = [0.5, 0.5, 1.0, 2.0, 2.0, 2.0, 3.5, 4.0, 4.0, 7.0];
        let labels = [2, 0, 0, 1, 2, 1, 1, 0, 2, 2];
        let mut pairs: Vec<(f64, u32)> = values.iter().copied().zip(labels).collect();
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut total = [0u32; 3];
        for &l in &labels {
            total[l as usize] += 1;
        }
        let (t, _) = best_threshold(&pairs, &total, &mut [0; 3]).unwrap();
        // Brute force over the distinct midpoints with the textbook ΔI.
        let mut best = (f64::NEG_INFINITY, 0.0);
        for w in pairs.windows(2).filter(|w| w[0].0 < w[1].0) {
            let thr = (w[0].0 + w[1].0) / 2.0;
            let (mut l, mut r) = ([0u32; 3], [0u32; 3]);
            for &(v, c) in &pairs {
                if v <= thr {
                    l[c as usize] += 1;
                } else {
                    r[c as usize] += 1;
                }
            }
            let dec = decrease(&l, &r);
            if dec > best.0 + 1e-12 {
                best = (dec, thr);
            }
        }
        assert_eq!(t, best.1);
    }

    #[test]
    fn constant_values_have_no_threshold_and_midpoints_stay_below_b() {
        let pairs = [(1.0, 0), (1.0, 1)];
        assert!(best_threshold(&pairs, &[1, 1], &mut [0, 0]).is_none());
        let pairs = [(-0.0, 0), (0.0, 1)];
        assert!(best_threshold(&pairs, &[1, 1], &mut [0, 0]).is_none());
        let a = 1.0f64;
        let b = f64::from_bits(a.to_bits() + 1);
        let t = midpoint(a, b);
        assert!(a <= t && t < b);
        assert_eq!(midpoint(-f64::MAX, f64::MAX), 0.0);
        let t = midpoint(f64::MAX / 2.0, f64::MAX);
        assert!(t < f64::MAX && t.is_finite());
    }

    #[test]
    fn grown_tree_is_pure_on_its_sample_and_valid() {
        // 2-D XOR: no single axis split has a positive Gini decrease at the
        // root, growth must still continue to purity.
        let x = [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0];
        let y = [0, 1, 1, 0];
        let data = TrainingSet::new(&x, 2, &y, &[0, 1, 2, 3], 2).unwrap();
        let params = ForestParams {
            sample: TreeSample::FullSet,
            ..ForestParams::default()
        };
        let tree = grow_tree(&data, &params, 1, 7);
        tree.validate(0, 2, 2).unwrap();
        assert_eq!(tree.n_leaves(2), 4);
        for i in 0..4 {
            let c = tree.leaf_counts(tree.leaf(data.row(i)), 2);
            assert_eq!(c[y[i] as usize], 1);
            assert_eq!(c.iter().sum::<u32>(), 1);
        }
    }

    #[test]
    fn duplicate_rows_with_different_labels_end_in_one_mixed_leaf() {
        let x = [0.0, 0.0, 1.0];
        let y = [0, 1, 1];
        let data = TrainingSet::new(&x, 1, &y, &[0, 0, 0], 2).unwrap();
        let params = ForestParams {
            sample: TreeSample::FullSet,
            ..ForestParams::default()
        };
        let tree = grow_tree(&data, &params, 1, 0);
        tree.validate(0, 1, 2).unwrap();
        assert_eq!(tree.n_nodes(), 3);
        assert_eq!(tree.leaf_counts(tree.leaf(&[0.0]), 2), [1, 1]);
        assert_eq!(tree.leaf_counts(tree.leaf(&[1.0]), 2), [0, 1]);
    }
}
