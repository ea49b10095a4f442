//! Exact k-nearest-neighbour classifier (ALGORITHMS.md §2.3, dissertation
//! §5.2.1): Euclidean distance, `p(c = j | x) = n_j / k` with `n_j` the number of
//! the k nearest training rows in class j, distance ties broken by training
//! index (the lower index is nearer).
//!
//! # Search: hand-rolled and exact, not `kiddo`
//!
//! `kiddo` 5 fixes the dimension at compile time (`[f64; K]` queries), its
//! `nearest_n` allocates a `BinaryHeap` and a result `Vec` on every call, and its
//! heap admits a candidate only if strictly nearer than the current k-th, so
//! equal distances resolve by tree order, not by training index. So this module
//! has its own searches ([`KnnSearch`]), all with the dimension known at run
//! time, the k best `(distance², training index)` pairs kept sorted
//! (lexicographically: ties go to the lower index) in the caller's scratch, and
//! no allocation:
//!
//! - **k-d tree** (`KdTree`): median splits on the dimension of largest spread,
//!   leaves of 16 rows stored contiguously, nearer child first. A far child is
//!   skipped only if its box bound is *strictly* above the k-th distance (so a
//!   tied row with a smaller index is never missed), and the bound is summed
//!   afresh from the per-dimension offsets in dimension order rather than
//!   updated incrementally, which makes it, in floating point, never larger than
//!   the distance the leaf scan computes for a row in that box (rounding is
//!   monotone): the pruning is exact, not exact up to rounding.
//! - **principal axes** (`PrincipalAxes`): the rows are rotated onto the
//!   training covariance's eigenvectors (descending variance) and sorted by the
//!   first coordinate; a query is rotated, located by binary search, and rows
//!   are visited outward by first-coordinate gap, until the squared gap alone
//!   exceeds the k-th distance. A row is skipped once its rotated partial sum
//!   (high-variance axes first, checked every 4 terms) exceeds the k-th
//!   distance. Rotated values only ever *skip*; they never rank. They differ from
//!   the true squared distance by rounding, at most about
//!   `c·d·ε·(‖x − μ‖ + ‖q − μ‖)²`, and every skip test adds the margin
//!   `1e-9·(R + ‖q − μ‖)²` (R the largest training norm about μ), orders of
//!   magnitude more for any d below 10⁵.
//! - **scan** (`Scan`): every row, with an early exit once the partial sum
//!   exceeds the k-th distance (exact: partial sums never decrease).
//!
//! In all three the distance that ranks is computed in the original coordinates
//! and summed in dimension order exactly as a naive scan does, so the neighbours
//! are those of brute force bit for bit, ties included (tested against a naive
//! sort on continuous data, on integer grids where most distances tie, and on
//! correlated data far from the origin).
//!
//! **Trade-off, measured** (`benches/classifiers.rs`, held-out runs of the
//! bundled data, ~4 500 training rows, k = 5, one run on a shared 2-core VM
//! under load ≈ 12, so the ratios mean more than the absolute times): with LB
//! of six channels (d = 36) principal axes 176 µs, scan 269 µs, k-d tree 321 µs
//! (the boxes of a 36-d tree rarely prune; half the variance lies on the first
//! principal axis); with az-only LB (d = 6) k-d tree 16 µs, principal axes
//! 33 µs, scan 101 µs. [`KnnSearch::Auto`] (the default) takes the k-d tree up to
//! d = [`KD_TREE_MAX_DIM`] and principal axes above. Principal axes cost a d×d
//! rotation per query and twice the training memory; on isotropic data nothing
//! prunes and every search degrades towards a scan, still exact.

use serde::{Deserialize, Serialize};

use crate::classifier::{Fit, PosteriorClassifier, TrainingSet, check_input};
use crate::error::{ClassifierError, check_len, invalid};

/// How the k nearest rows are found. All are exact and give the same
/// neighbours bit for bit; only the speed differs (module docs and
/// `benches/classifiers.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum KnnSearch {
    /// [`KnnSearch::KdTree`] for d ≤ [`KD_TREE_MAX_DIM`], else
    /// [`KnnSearch::PrincipalAxes`]: the faster of the two on LB features of one
    /// channel (d = 6) and of six (d = 36).
    #[default]
    Auto,
    /// Principal-axis ordering with partial distances: the fastest on many
    /// correlated features (six-channel LB, d = 36).
    PrincipalAxes,
    /// A scan of every row with an early exit on the partial distance: no
    /// rotation, predictable cost.
    Scan,
    /// A k-d tree in the original coordinates (median splits on the dimension
    /// of largest spread, leaves of 16 rows): the fastest on few features
    /// (az-only LB, d = 6), slower than a scan at d = 36.
    KdTree,
}

/// Largest dimension for which [`KnnSearch::Auto`] picks the k-d tree.
pub const KD_TREE_MAX_DIM: usize = 12;

impl KnnSearch {
    /// The concrete search for dimension d.
    pub fn resolve(self, d: usize) -> KnnSearch {
        match self {
            KnnSearch::Auto if d <= KD_TREE_MAX_DIM => KnnSearch::KdTree,
            KnnSearch::Auto => KnnSearch::PrincipalAxes,
            other => other,
        }
    }
}

/// Hyper-parameters of the k-NN classifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KnnParams {
    /// Number of neighbours k (default 5; the dissertation's grid is 1..=32, see
    /// [`KnnParams::grid`]). At least 1 and at most the number of training rows.
    pub k: usize,
    /// The exact search used (default [`KnnSearch::Auto`]).
    pub search: KnnSearch,
}

impl Default for KnnParams {
    fn default() -> Self {
        KnnParams {
            k: 5,
            search: KnnSearch::Auto,
        }
    }
}

impl KnnParams {
    /// The §5.4.1 grid: k = 1..=32, default search.
    pub fn grid() -> Vec<KnnParams> {
        (1..=32)
            .map(|k| KnnParams {
                k,
                ..KnnParams::default()
            })
            .collect()
    }

    /// Checks every field; the error names the first bad one. (`k` ≤ n is
    /// checked by [`Fit::fit`], which knows n.)
    pub fn validate(&self) -> Result<(), ClassifierError> {
        if self.k == 0 {
            return Err(invalid("k", self.k, "at least 1 neighbour"));
        }
        if self.k > u32::MAX as usize {
            return Err(invalid("k", self.k, "at most 2³² − 1 neighbours"));
        }
        Ok(())
    }
}

/// The serialised form of a fitted k-NN classifier: the training rows in their
/// original order (the search structure is rebuilt on load, deterministically).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KnnModel {
    /// The parameters it was fitted with.
    pub params: KnnParams,
    /// Number of classes.
    pub n_classes: usize,
    /// Feature dimension d.
    pub dim: usize,
    /// Training features, row-major `n × d`.
    pub x: Vec<f64>,
    /// Training labels, `< n_classes`.
    pub y: Vec<u32>,
}

impl KnnModel {
    /// Checks a deserialised model: valid parameters, d ≥ 1, at least 2 classes,
    /// consistent shapes, finite features, labels below `n_classes`, k ≤ n.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        self.params.validate()?;
        if self.dim == 0 {
            return Err(invalid("dim", 0, "at least one feature"));
        }
        if self.n_classes < 2 {
            return Err(invalid("n_classes", self.n_classes, "at least 2 classes"));
        }
        check_len("training features", self.x.len(), self.y.len() * self.dim)?;
        if let Some((i, v)) = self.x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ClassifierError::NonFinite {
                what: "training features",
                index: i,
                value: *v,
            });
        }
        if let Some((row, &label)) = self
            .y
            .iter()
            .enumerate()
            .find(|(_, l)| **l as usize >= self.n_classes)
        {
            return Err(ClassifierError::BadLabel {
                row,
                label,
                n_classes: self.n_classes,
            });
        }
        if self.params.k > self.y.len() {
            return Err(invalid(
                "k",
                self.params.k,
                "must not exceed the number of training rows",
            ));
        }
        if self.y.len() > u32::MAX as usize {
            return Err(ClassifierError::Length {
                what: "training rows",
                got: self.y.len(),
                expected: u32::MAX as usize,
            });
        }
        Ok(())
    }
}

/// Relative margin of every skip test (see the module docs).
const SKIP_MARGIN: f64 = 1e-9;

/// Rows per k-d tree leaf ([`KnnSearch::KdTree`]).
const KD_LEAF_SIZE: usize = 16;

/// A k-d tree node. Leaves have `dim == LEAF`.
#[derive(Debug, Clone, PartialEq)]
struct Node {
    /// Split dimension, or [`LEAF`].
    dim: usize,
    /// Split value: left rows have `x[dim] ≤ split`, right rows `≥ split`.
    split: f64,
    /// Children (inner nodes) or unused (leaves).
    left: usize,
    right: usize,
    /// Rows `start..end` in leaf order (leaves).
    start: usize,
    end: usize,
}

const LEAF: usize = usize::MAX;

/// A fitted exact k-NN classifier. Serialises as a [`KnnModel`];
/// deserialising validates and rebuilds the search structure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "KnnModel", into = "KnnModel")]
pub struct KnnClassifier {
    params: KnnParams,
    /// `params.search` resolved for d (never `Auto`).
    search: KnnSearch,
    n_classes: usize,
    dim: usize,
    /// Training mean μ, the rotation centre.
    mean: Vec<f64>,
    /// Principal axes as rows (d × d, row-major), by descending variance.
    axes: Vec<f64>,
    /// Largest ‖x_i − μ‖ over the training rows.
    radius: f64,
    /// Rotated training rows `axes·(x − μ)`, sorted by the first coordinate.
    rotated: Vec<f64>,
    /// Original training rows, in the same order.
    points: Vec<f64>,
    /// Training index of each row in that order (the tie-breaker).
    index: Vec<u32>,
    /// Label of each row in that order.
    labels: Vec<u32>,
    /// k-d tree over the stored order ([`KnnSearch::KdTree`] only).
    nodes: Vec<Node>,
}

/// Principal axes of the centred rows (rows of the returned d × d matrix), by
/// descending eigenvalue, ties by index. Falls back to the identity (also
/// orthonormal, so still exact, only slower) if the eigen-solver does not
/// converge.
fn principal_axes(x: &[f64], d: usize, mean: &[f64]) -> Vec<f64> {
    let n = x.len() / d;
    let mut cov = nalgebra::DMatrix::<f64>::zeros(d, d);
    let mut c = vec![0.0; d];
    for row in x.chunks_exact(d) {
        for ((ci, v), m) in c.iter_mut().zip(row).zip(mean) {
            *ci = v - m;
        }
        for i in 0..d {
            for j in 0..=i {
                cov[(i, j)] += c[i] * c[j];
            }
        }
    }
    for i in 0..d {
        for j in 0..i {
            cov[(j, i)] = cov[(i, j)];
        }
    }
    cov /= n.max(1) as f64;
    let mut axes = vec![0.0; d * d];
    if let Some(e) = nalgebra::SymmetricEigen::try_new(cov, f64::EPSILON, 100_000) {
        {
            let mut order: Vec<usize> = (0..d).collect();
            order.sort_by(|&a, &b| {
                e.eigenvalues[b]
                    .total_cmp(&e.eigenvalues[a])
                    .then(a.cmp(&b))
            });
            for (r, &col) in order.iter().enumerate() {
                for j in 0..d {
                    axes[r * d + j] = e.eigenvectors[(j, col)];
                }
            }
            if axes.iter().all(|v| v.is_finite()) {
                return axes;
            }
            axes.fill(0.0);
        }
    }
    for i in 0..d {
        axes[i * d + i] = 1.0;
    }
    axes
}

/// `axes·(x − mean)` into `out`, with `x − mean` into `centred`.
#[inline]
fn rotate(axes: &[f64], mean: &[f64], x: &[f64], centred: &mut [f64], out: &mut [f64]) {
    for ((c, v), m) in centred.iter_mut().zip(x).zip(mean) {
        *c = v - m;
    }
    let d = mean.len();
    for (o, axis) in out.iter_mut().zip(axes.chunks_exact(d)) {
        *o = axis.iter().zip(centred.iter()).map(|(a, b)| a * b).sum();
    }
}

impl KnnClassifier {
    /// Builds the search structure over validated training rows. Deterministic.
    fn build(model: KnnModel) -> Result<Self, ClassifierError> {
        model.validate()?;
        let KnnModel {
            params,
            n_classes,
            dim: d,
            x,
            y,
        } = model;
        let n = y.len();
        let mut nodes = Vec::new();
        let (mut mean, mut axes, mut radius) = (Vec::new(), Vec::new(), 0.0);
        let mut rot = Vec::new();
        let search = params.search.resolve(d);
        let order: Vec<usize> = match search {
            KnnSearch::Scan | KnnSearch::Auto => (0..n).collect(),
            KnnSearch::KdTree => {
                let mut perm: Vec<usize> = (0..n).collect();
                build_node(&x, d, KD_LEAF_SIZE, &mut perm, 0, &mut nodes);
                perm
            }
            KnnSearch::PrincipalAxes => {
                mean = vec![0.0; d];
                for row in x.chunks_exact(d) {
                    mean.iter_mut().zip(row).for_each(|(m, v)| *m += v);
                }
                mean.iter_mut().for_each(|m| *m /= n as f64);
                axes = principal_axes(&x, d, &mean);
                rot = vec![0.0; n * d];
                let mut centred = vec![0.0; d];
                let mut radius2: f64 = 0.0;
                for (row, out) in x.chunks_exact(d).zip(rot.chunks_exact_mut(d)) {
                    rotate(&axes, &mean, row, &mut centred, out);
                    radius2 = radius2.max(centred.iter().map(|c| c * c).sum());
                }
                radius = radius2.sqrt();
                let mut order: Vec<usize> = (0..n).collect();
                order.sort_by(|&a, &b| rot[a * d].total_cmp(&rot[b * d]).then(a.cmp(&b)));
                order
            }
        };
        let mut rotated = Vec::with_capacity(rot.len());
        let mut points = Vec::with_capacity(n * d);
        for &i in &order {
            if !rot.is_empty() {
                rotated.extend_from_slice(&rot[i * d..(i + 1) * d]);
            }
            points.extend_from_slice(&x[i * d..(i + 1) * d]);
        }
        if !(radius.is_finite() && rotated.iter().all(|v| v.is_finite())) {
            return Err(ClassifierError::Numerical {
                what: "k-NN principal-axis rotation",
                detail: format!("training radius {radius} or a rotated value is not finite"),
            });
        }
        Ok(KnnClassifier {
            params,
            search,
            n_classes,
            dim: d,
            mean,
            axes,
            radius,
            rotated,
            points,
            index: order.iter().map(|&i| i as u32).collect(),
            labels: order.iter().map(|&i| y[i]).collect(),
            nodes,
        })
    }

    /// The parameters it was fitted with.
    pub fn params(&self) -> &KnnParams {
        &self.params
    }

    /// Number of training rows.
    pub fn n_train(&self) -> usize {
        self.labels.len()
    }

    /// Checks the fitted state (shapes, finite features, labels); a model built by
    /// [`Fit::fit`] or deserialised is always valid.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        KnnModel::from(self.clone()).validate()
    }

    /// The training indices of the k nearest rows of `x`, nearest first (ties by
    /// index), written into `neighbours` (length k); `scratch` as for
    /// [`PosteriorClassifier::posterior`]. No allocation.
    pub fn neighbours(
        &self,
        x: &[f64],
        scratch: &mut [f64],
        neighbours: &mut [usize],
    ) -> Result<(), ClassifierError> {
        let k = self.params.k;
        check_len("neighbour output", neighbours.len(), k)?;
        check_len("feature row", x.len(), self.dim)?;
        if scratch.len() < self.scratch_len() {
            return Err(ClassifierError::Length {
                what: "scratch",
                got: scratch.len(),
                expected: self.scratch_len(),
            });
        }
        if let Some((i, v)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ClassifierError::NonFinite {
                what: "feature row",
                index: i,
                value: *v,
            });
        }
        self.search(x, scratch);
        for (o, p) in neighbours.iter_mut().zip(&scratch[k..2 * k]) {
            *o = self.index[*p as usize] as usize;
        }
        Ok(())
    }

    /// Fills `scratch[..k]` with the k smallest distances² (ascending under the
    /// tie rule) and `scratch[k..2k]` with their positions in the stored order
    /// (as f64, exact below 2⁵³); `scratch[2k..2k + 2d]` is working space (the
    /// centred and rotated query, or the k-d tree's box offsets).
    fn search(&self, q: &[f64], scratch: &mut [f64]) {
        let (k, d) = (self.params.k, self.dim);
        let (best, rest) = scratch.split_at_mut(k);
        let (pos, rest) = rest.split_at_mut(k);
        let (work_a, rest) = rest.split_at_mut(d);
        let work_b = &mut rest[..d];
        let mut heap = Best {
            dist: best,
            pos,
            len: 0,
        };
        match self.search {
            KnnSearch::Scan | KnnSearch::Auto => self.scan(q, &mut heap),
            KnnSearch::KdTree => {
                work_a.fill(0.0);
                self.visit(0, q, work_a, &mut heap);
            }
            KnnSearch::PrincipalAxes => self.principal_search(q, work_a, work_b, &mut heap),
        }
    }

    /// The principal-axis walk of the module docs.
    fn principal_search(
        &self,
        q: &[f64],
        centred: &mut [f64],
        pq: &mut [f64],
        heap: &mut Best<'_>,
    ) {
        let (d, n) = (self.dim, self.labels.len());
        rotate(&self.axes, &self.mean, q, centred, pq);
        let qnorm = centred.iter().map(|c| c * c).sum::<f64>().sqrt();
        let margin = SKIP_MARGIN * (self.radius + qnorm) * (self.radius + qnorm);
        let first = |i: usize| self.rotated[i * d];
        let q0 = pq[0];
        // Rows hi.. lie at or above q0 on the first axis, rows ..lo below.
        let mut hi = (0..n).partition_point_by(|i| first(i) < q0);
        let mut lo = hi;
        loop {
            let gap_lo = if lo > 0 {
                q0 - first(lo - 1)
            } else {
                f64::INFINITY
            };
            let gap_hi = if hi < n {
                first(hi) - q0
            } else {
                f64::INFINITY
            };
            let (gap, i) = if gap_lo <= gap_hi {
                (gap_lo, lo.wrapping_sub(1))
            } else {
                (gap_hi, hi)
            };
            if gap == f64::INFINITY {
                break;
            }
            let bound = if heap.full() {
                heap.worst() + margin
            } else {
                f64::INFINITY
            };
            // Every further row on both sides has a first-axis gap ≥ this one.
            if gap * gap > bound {
                break;
            }
            if gap_lo <= gap_hi {
                lo -= 1;
            } else {
                hi += 1;
            }
            let row = &self.rotated[i * d..(i + 1) * d];
            let mut s = 0.0;
            let mut skip = false;
            for (cr, cq) in row.chunks(4).zip(pq.chunks(4)) {
                for (a, b) in cr.iter().zip(cq) {
                    let t = a - b;
                    s += t * t;
                }
                if s > bound {
                    skip = true;
                    break;
                }
            }
            if skip {
                continue;
            }
            // The ranking distance: original coordinates, dimension order.
            let mut exact = 0.0;
            for (a, b) in self.points[i * d..(i + 1) * d].iter().zip(q) {
                let t = a - b;
                exact += t * t;
            }
            heap.offer(exact, i, &self.index);
        }
    }
}

impl KnnClassifier {
    fn visit(&self, node: usize, q: &[f64], off: &mut [f64], heap: &mut Best<'_>) {
        let Some(nd) = self.nodes.get(node) else {
            return;
        };
        if nd.dim == LEAF {
            self.scan_leaf(nd.start, nd.end, q, heap);
            return;
        }
        let diff = q[nd.dim] - nd.split;
        let (near, far) = if diff <= 0.0 {
            (nd.left, nd.right)
        } else {
            (nd.right, nd.left)
        };
        self.visit(near, q, off, heap);
        let old = off[nd.dim];
        off[nd.dim] = diff;
        // Fresh sum in dimension order: never above the leaf scan's distance of
        // any row in the far box (see the module docs), so `>` prunes exactly.
        if !heap.full() || lower_bound(off) <= heap.worst() {
            self.visit(far, q, off, heap);
        }
        off[nd.dim] = old;
    }

    fn scan_leaf(&self, start: usize, end: usize, q: &[f64], heap: &mut Best<'_>) {
        let d = self.dim;
        for p in start..end {
            let row = &self.points[p * d..(p + 1) * d];
            let bound = if heap.full() {
                heap.worst()
            } else {
                f64::INFINITY
            };
            let mut s = 0.0;
            let mut pruned = false;
            for (chunk_r, chunk_q) in row.chunks(4).zip(q.chunks(4)) {
                for (a, b) in chunk_r.iter().zip(chunk_q) {
                    let t = a - b;
                    s += t * t;
                }
                if s > bound {
                    pruned = true;
                    break;
                }
            }
            if !pruned {
                heap.offer(s, p, &self.index);
            }
        }
    }

    /// Every row, exact distance with an early exit once the partial sum
    /// exceeds the k-th distance (partial sums never decrease, so this is exact).
    fn scan(&self, q: &[f64], heap: &mut Best<'_>) {
        let d = self.dim;
        for (i, row) in self.points.chunks_exact(d).enumerate() {
            let bound = if heap.full() {
                heap.worst()
            } else {
                f64::INFINITY
            };
            let mut s = 0.0;
            let mut skip = false;
            for (cr, cq) in row.chunks(4).zip(q.chunks(4)) {
                for (a, b) in cr.iter().zip(cq) {
                    let t = a - b;
                    s += t * t;
                }
                if s > bound {
                    skip = true;
                    break;
                }
            }
            if !skip {
                heap.offer(s, i, &self.index);
            }
        }
    }
}

/// `Σ off_j²` in dimension order.
#[inline]
fn lower_bound(off: &[f64]) -> f64 {
    let mut s = 0.0;
    for o in off {
        s += o * o;
    }
    s
}

/// Builds the subtree over `perm` (rows `offset..offset + perm.len()` in leaf
/// order) and returns its node index. Depth ≤ log₂(n / leaf_size) + 1, since
/// every split halves the rows.
fn build_node(
    x: &[f64],
    d: usize,
    leaf_size: usize,
    perm: &mut [usize],
    offset: usize,
    nodes: &mut Vec<Node>,
) -> usize {
    let id = nodes.len();
    let n = perm.len();
    let leaf = Node {
        dim: LEAF,
        split: 0.0,
        left: 0,
        right: 0,
        start: offset,
        end: offset + n,
    };
    nodes.push(leaf);
    if n <= leaf_size {
        return id;
    }
    // Dimension of largest spread; lowest index on ties.
    let mut best = (0, f64::NEG_INFINITY);
    for j in 0..d {
        let (lo, hi) = perm
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
                let v = x[i * d + j];
                (lo.min(v), hi.max(v))
            });
        if hi - lo > best.1 {
            best = (j, hi - lo);
        }
    }
    let (dim, spread) = best;
    if spread <= 0.0 {
        // All rows identical: nothing to split on.
        return id;
    }
    let mid = n / 2;
    // Sort key (value, training index) makes the tree independent of the
    // unstable selection's internal order.
    perm.select_nth_unstable_by(mid, |&a, &b| {
        x[a * d + dim].total_cmp(&x[b * d + dim]).then(a.cmp(&b))
    });
    let split = x[perm[mid] * d + dim];
    let (lo, hi) = perm.split_at_mut(mid);
    let left = build_node(x, d, leaf_size, lo, offset, nodes);
    let right = build_node(x, d, leaf_size, hi, offset + mid, nodes);
    nodes[id] = Node {
        dim,
        split,
        left,
        right,
        start: offset,
        end: offset + n,
    };
    id
}

/// Binary search over an index range (`partition_point` for a predicate on
/// indices rather than on slice elements).
trait PartitionPointBy {
    fn partition_point_by(self, pred: impl Fn(usize) -> bool) -> usize;
}

impl PartitionPointBy for std::ops::Range<usize> {
    fn partition_point_by(self, pred: impl Fn(usize) -> bool) -> usize {
        let (mut lo, mut hi) = (self.start, self.end);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if pred(mid) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

/// The k best `(distance², position)` so far, ascending by
/// `(distance², training index)`, stored in scratch.
struct Best<'a> {
    dist: &'a mut [f64],
    pos: &'a mut [f64],
    len: usize,
}

impl Best<'_> {
    #[inline]
    fn full(&self) -> bool {
        self.len == self.dist.len()
    }

    #[inline]
    fn worst(&self) -> f64 {
        self.dist[self.len - 1]
    }

    /// Inserts `(d, p)` if it beats the current k-th under the tie rule.
    #[inline]
    fn offer(&mut self, d: f64, p: usize, index: &[u32]) {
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

impl TryFrom<KnnModel> for KnnClassifier {
    type Error = ClassifierError;

    fn try_from(model: KnnModel) -> Result<Self, ClassifierError> {
        KnnClassifier::build(model)
    }
}

impl From<KnnClassifier> for KnnModel {
    fn from(c: KnnClassifier) -> KnnModel {
        let n = c.labels.len();
        let d = c.dim;
        let mut x = vec![0.0; n * d];
        let mut y = vec![0; n];
        for (p, &i) in c.index.iter().enumerate() {
            let i = i as usize;
            x[i * d..(i + 1) * d].copy_from_slice(&c.points[p * d..(p + 1) * d]);
            y[i] = c.labels[p];
        }
        KnnModel {
            params: c.params,
            n_classes: c.n_classes,
            dim: d,
            x,
            y,
        }
    }
}

impl Fit for KnnClassifier {
    type Params = KnnParams;

    /// Deterministic: the seed is ignored.
    fn fit(
        data: &TrainingSet<'_>,
        params: &KnnParams,
        _seed: u64,
    ) -> Result<Self, ClassifierError> {
        KnnClassifier::build(KnnModel {
            params: *params,
            n_classes: data.n_classes(),
            dim: data.dim(),
            x: data.x().to_vec(),
            y: data.y().to_vec(),
        })
    }
}

impl PosteriorClassifier for KnnClassifier {
    fn n_classes(&self) -> usize {
        self.n_classes
    }

    fn dim(&self) -> usize {
        self.dim
    }

    /// k distances, k positions, the centred and the rotated query.
    fn scratch_len(&self) -> usize {
        2 * self.params.k + 2 * self.dim
    }

    fn posterior(
        &self,
        x: &[f64],
        scratch: &mut [f64],
        out: &mut [f64],
    ) -> Result<(), ClassifierError> {
        check_input(self, x, scratch, out)?;
        self.search(x, scratch);
        let k = self.params.k;
        out.fill(0.0);
        for p in &scratch[k..2 * k] {
            out[self.labels[*p as usize] as usize] += 1.0;
        }
        // n_j / k, divided rather than multiplied by 1/k so that it is the
        // closed form bit for bit.
        let kf = k as f64;
        out.iter_mut().for_each(|o| *o /= kf);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// Brute force: sort all rows by (distance², index).
    fn naive(x: &[f64], d: usize, q: &[f64], k: usize) -> Vec<usize> {
        let n = x.len() / d;
        let mut v: Vec<(f64, usize)> = (0..n)
            .map(|i| {
                let mut s = 0.0;
                for j in 0..d {
                    let t = x[i * d + j] - q[j];
                    s += t * t;
                }
                (s, i)
            })
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        v.iter().take(k).map(|p| p.1).collect()
    }

    /// Both searches against brute force: neighbours and posteriors bit for bit.
    fn check_against_naive(x: &[f64], d: usize, y: &[u32], queries: &[f64], k: usize) {
        let g = vec![0; y.len()];
        let t = TrainingSet::new(x, d, y, &g, 3).unwrap();
        for search in [
            KnnSearch::Auto,
            KnnSearch::PrincipalAxes,
            KnnSearch::Scan,
            KnnSearch::KdTree,
        ] {
            let m = KnnClassifier::fit(&t, &KnnParams { k, search }, 0).unwrap();
            let mut s = vec![0.0; m.scratch_len()];
            let mut nb = vec![0; k];
            let mut p = [0.0; 3];
            for q in queries.chunks(d) {
                m.neighbours(q, &mut s, &mut nb).unwrap();
                let want = naive(x, d, q, k);
                assert_eq!(nb, want, "{search:?}, query {q:?}");
                m.posterior(q, &mut s, &mut p).unwrap();
                let mut counts = [0.0; 3];
                for &i in &want {
                    counts[y[i] as usize] += 1.0;
                }
                for (a, c) in p.iter().zip(counts) {
                    assert_eq!(*a, c / k as f64);
                }
            }
        }
    }

    #[test]
    fn params_are_validated() {
        assert!(KnnParams::default().validate().is_ok());
        assert_eq!(KnnParams::grid().len(), 32);
        let e = KnnParams {
            k: 0,
            ..KnnParams::default()
        }
        .validate()
        .unwrap_err();
        assert!(matches!(
            e,
            ClassifierError::InvalidParam { field: "k", .. }
        ));
        let x = [0.0, 1.0];
        let t = TrainingSet::new(&x, 1, &[0, 1], &[0, 0], 2).unwrap();
        let e = KnnClassifier::fit(
            &t,
            &KnnParams {
                k: 3,
                ..KnnParams::default()
            },
            0,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            ClassifierError::InvalidParam { field: "k", .. }
        ));
    }

    #[test]
    fn search_equals_brute_force_on_random_data() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for &(n, d, k) in &[
            (500, 3, 7),
            (300, 8, 1),
            (257, 5, 32),
            (40, 2, 40),
            (200, 1, 3),
        ] {
            let x: Vec<f64> = (0..n * d)
                .map(|_| rng.random::<f64>() * 2.0 - 1.0)
                .collect();
            let y: Vec<u32> = (0..n).map(|i| (i % 3) as u32).collect();
            let q: Vec<f64> = (0..50 * d)
                .map(|_| rng.random::<f64>() * 3.0 - 1.5)
                .collect();
            check_against_naive(&x, d, &y, &q, k);
        }
    }

    #[test]
    fn ties_go_to_the_lower_training_index() {
        // A coarse integer grid with many duplicates: almost every distance ties.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (n, d) = (400, 3);
        let x: Vec<f64> = (0..n * d).map(|_| rng.random_range(0..4) as f64).collect();
        let y: Vec<u32> = (0..n).map(|_| rng.random_range(0..3)).collect();
        let q: Vec<f64> = (0..60 * d)
            .map(|_| rng.random_range(0..8) as f64 * 0.5)
            .collect();
        for k in [1, 2, 5, 16, 31] {
            check_against_naive(&x, d, &y, &q, k);
        }
        // Anisotropic, correlated data far from the origin: the rotation matters
        // and so does the skip margin.
        let x: Vec<f64> = (0..n)
            .flat_map(|_| {
                let a = rng.random_range(-3..4) as f64;
                let b = rng.random_range(-1..2) as f64;
                [1e3 + 10.0 * a, 1e3 + 10.0 * a + b, -5.0 + 0.1 * b]
            })
            .collect();
        let q: Vec<f64> = (0..60)
            .flat_map(|_| {
                let a = rng.random_range(-4..5) as f64;
                [1e3 + 10.0 * a, 1e3 + 10.0 * a, -5.0]
            })
            .collect();
        for k in [1, 3, 17] {
            check_against_naive(&x, d, &y, &q, k);
        }
        // All rows identical: the lowest indices win.
        let x = vec![1.0; 30];
        let y: Vec<u32> = (0..30).map(|i| (i % 3) as u32).collect();
        check_against_naive(&x, 1, &y, &[1.0, 0.0], 4);
    }

    #[test]
    fn posterior_input_is_checked_and_models_round_trip() {
        let x = [0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0];
        let y = [0, 1, 1, 0];
        let t = TrainingSet::new(&x, 2, &y, &[0; 4], 2).unwrap();
        let m = KnnClassifier::fit(
            &t,
            &KnnParams {
                k: 3,
                ..KnnParams::default()
            },
            0,
        )
        .unwrap();
        m.validate().unwrap();
        let mut s = vec![0.0; m.scratch_len()];
        let mut p = [0.0; 2];
        m.posterior(&[0.9, 1.2], &mut s, &mut p).unwrap();
        assert_eq!(p, [1.0 / 3.0, 2.0 / 3.0]);
        assert!(matches!(
            m.posterior(&[0.0, f64::INFINITY], &mut s, &mut p),
            Err(ClassifierError::NonFinite { index: 1, .. })
        ));
        assert!(m.posterior(&[0.0, 0.0], &mut s[..2], &mut p).is_err());
        assert!(m.posterior(&[0.0, 0.0], &mut s, &mut [0.0; 3]).is_err());
        let json = serde_json::to_string(&m).unwrap();
        let back: KnnClassifier = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m);
        let model: KnnModel = serde_json::from_str(&json).unwrap();
        assert_eq!(model.x, x);
        for bad in [
            json.replace("\"k\":3", "\"k\":9"),
            json.replace("\"n_classes\":2", "\"n_classes\":1"),
            json.replace("\"y\":[0,1,1,0]", "\"y\":[0,1,1,2]"),
            json.replace("\"y\":[0,1,1,0]", "\"y\":[0,1,1]"),
            json.replace("\"dim\":2", "\"dim\":0"),
        ] {
            assert_ne!(bad, json);
            assert!(
                serde_json::from_str::<KnnClassifier>(&bad).is_err(),
                "{bad}"
            );
        }
    }
}
