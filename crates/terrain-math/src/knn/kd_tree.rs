//! The k-d tree of [`KnnSearch::KdTree`](super::KnnSearch::KdTree): median
//! splits on the dimension of largest spread, leaves of 16 rows stored
//! contiguously, nearer child first; the far child is pruned only on a bound
//! strictly above the k-th distance (see the [module docs](super)).

use super::ExactKnn;
use super::best::Best;

/// Rows per k-d tree leaf ([`KnnSearch::KdTree`]).
pub(super) const KD_LEAF_SIZE: usize = 16;

/// A k-d tree node. Leaves have `dim == LEAF`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Node {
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

pub(super) const LEAF: usize = usize::MAX;

impl ExactKnn {
    pub(super) fn visit(&self, node: usize, q: &[f64], off: &mut [f64], heap: &mut Best<'_>) {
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

    /// Rows `start..end` of the stored order, each with an early exit once its
    /// partial sum (checked every 4 terms) exceeds the k-th distance.
    pub(super) fn scan_leaf(&self, start: usize, end: usize, q: &[f64], heap: &mut Best<'_>) {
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
pub(super) fn build_node(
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
