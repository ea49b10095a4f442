//! k-NN weight and univariate-MCD outlier removal before the divisive init
//! (ALGORITHMS.md §7.2, dissertation §7.3.2 and §7.4.1).
//!
//! w_i = Σ_{l ∈ kNN(i)} ‖x_i − x_l‖ (Euclidean, self excluded, k = 16; Angiulli
//! & Pizzuti's weight). The inliers' weights are taken to be Gaussian; a
//! [`UnivariateMcd`] of {w_i} estimates their mean μ_w and variance σ_w², and
//! row i is an outlier iff w_i > μ_w and (w_i − μ_w)²/σ_w² > χ²_{1,0.975}
//! (one-sided, A41: only large weights are outliers; [`OutlierSide::Both`]
//! drops the w_i > μ_w condition).
//!
//! The neighbour search is exact and parallel over rows: a k-d tree for
//! d ≤ 8, a SIMD-blocked scan with early exits above ([`knn_weights`]); both
//! equal the brute-force scan bit for bit (the unit tests' oracle), and the
//! weights do not depend on how distance ties are broken (the k smallest
//! distances form a unique multiset). If the MCD is degenerate (more than half
//! of the weights equal, e.g. many duplicated rows), no row is removed and
//! [`OutlierRemoval::mcd`] is `None`.
//!
//! Why not `kiddo`: its k-d trees panic when more than a bucket's worth of
//! rows (32 by default) share a value on a split axis (kiddo issue #475),
//! which duplicated windows and quantised IMU features produce, and its
//! dimension is a compile-time constant. The tree here has no such limit (a
//! node of equal rows stays a leaf) and, like terrain-filter's kNN search, is
//! checked against brute force.

use rayon::prelude::*;

use crate::defaults;
use crate::error::{ClusterError, check_matrix, invalid};
use crate::kmeans::sq_dist;
use crate::mcd::{McdParams, UnivariateMcd};

/// Which k-NN weights can be outliers (A41).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum OutlierSide {
    /// Only weights above μ_w (default): Angiulli et al. rank by the largest w.
    #[default]
    Upper,
    /// Both tails of the standardised weight.
    Both,
}

/// Parameters of [`OutlierRemoval::fit`]. Defaults: k = 16, default MCD, upper
/// tail only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlierParams {
    /// Neighbours per weight, ≥ 1 (insensitive for k ∈ [8, 32], §7.4.1).
    pub knn: usize,
    /// The MCD of the weights.
    pub mcd: McdParams,
    /// Which tail is tested (A41).
    pub side: OutlierSide,
}

impl Default for OutlierParams {
    fn default() -> Self {
        Self {
            knn: defaults::OUTLIER_KNN,
            mcd: McdParams::default(),
            side: OutlierSide::Upper,
        }
    }
}

impl OutlierParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        if self.knn == 0 {
            return Err(invalid("knn", 0, "must be at least 1"));
        }
        self.mcd.validate()
    }
}

/// The outcome of the outlier step.
#[derive(Debug, Clone, PartialEq)]
pub struct OutlierRemoval {
    /// The k-NN weight w_i of every row.
    pub weights: Vec<f64>,
    /// Whether each row is an outlier.
    pub outliers: Vec<bool>,
    /// The MCD of the weights; `None` if it was degenerate (then no outliers).
    pub mcd: Option<UnivariateMcd>,
}

impl OutlierRemoval {
    /// Scores and flags the rows of the row-major `n × d` matrix `x`.
    ///
    /// Errors: bad parameters or matrix; n ≤ k
    /// ([`ClusterError::TooFewWindows`]).
    pub fn fit(
        x: &[f64],
        d: usize,
        params: &OutlierParams,
    ) -> Result<OutlierRemoval, ClusterError> {
        params.validate()?;
        let weights = knn_weights(x, d, params.knn)?;
        let mcd = match UnivariateMcd::fit(&weights, &params.mcd) {
            Ok(m) => Some(m),
            Err(ClusterError::DegenerateFeatures { .. }) => None,
            Err(e) => return Err(e),
        };
        let outliers = match &mcd {
            Some(m) => weights
                .iter()
                .map(|&w| {
                    (w > m.mean || params.side == OutlierSide::Both)
                        && m.distance_sq(w) > m.threshold
                })
                .collect(),
            None => vec![false; weights.len()],
        };
        Ok(OutlierRemoval {
            weights,
            outliers,
            mcd,
        })
    }

    /// Indices of the rows that are not outliers, ascending.
    pub fn inliers(&self) -> Vec<usize> {
        (0..self.outliers.len())
            .filter(|&i| !self.outliers[i])
            .collect()
    }

    /// Number of outliers.
    pub fn count(&self) -> usize {
        self.outliers.iter().filter(|&&o| o).count()
    }
}

/// w_i = sum of the Euclidean distances from row i to its k nearest other rows
/// (ascending order of distance), for every row of the row-major `n × d` `x`.
///
/// Exact: the result equals the brute-force scan (the unit tests' oracle) bit
/// for bit. Every fast path ranks by the same squared distance, summed in
/// dimension order as `Σ (x_ia − x_la)²`; the k smallest squared distances form
/// a unique multiset whatever the visiting order, and their square roots are
/// summed in ascending order. Skips rely only on monotone rounding (a partial
/// sum of non-negative terms never decreases; a box bound summed from
/// per-dimension offsets in dimension order never exceeds the distance of a
/// row inside the box), so no row that could enter the k smallest is skipped:
///
/// - d ≤ 8: a k-d tree (median splits on the widest
///   dimension, leaves of up to 16 rows, nearer child first, a node skipped
///   when its box bound reaches the current k-th distance);
/// - above: a scan over blocks of 8 rows held transposed, so that the 8
///   distances of a block accumulate in SIMD lanes, each lane in dimension
///   order; a block is abandoned once every lane's partial sum exceeds the
///   k-th distance. Each row's scan starts at its own block (neighbours in
///   time are usually near in feature space, which tightens the bound early).
///
/// Parallel over rows.
///
/// Errors: a bad matrix; k = 0; n ≤ k.
pub fn knn_weights(x: &[f64], d: usize, k: usize) -> Result<Vec<f64>, ClusterError> {
    let n = check_knn_input(x, d, k)?;
    Ok(if d <= KD_TREE_MAX_DIM {
        let tree = KdTree::new(x, d);
        weights_by(n, k, |i, best| tree.search(i, k, best))
    } else {
        let blocks = Blocks::new(x, d);
        weights_by(n, k, |i, best| {
            blocks.search(&x[i * d..(i + 1) * d], i, k, best)
        })
    })
}

/// Per row i, in parallel: `search(i, best)` fills `best` with the k smallest
/// squared distances (ascending), whose square roots are summed in that order.
fn weights_by(n: usize, k: usize, search: impl Fn(usize, &mut Vec<f64>) + Sync) -> Vec<f64> {
    (0..n)
        .into_par_iter()
        .map_init(
            || Vec::with_capacity(k + 1),
            |best: &mut Vec<f64>, i| {
                best.clear();
                search(i, best);
                best.iter().map(|v| v.sqrt()).sum()
            },
        )
        .collect()
}

/// The largest dimension searched with the k-d tree; above it the boxes
/// rarely prune and the blocked scan is faster.
const KD_TREE_MAX_DIM: usize = 8;

fn check_knn_input(x: &[f64], d: usize, k: usize) -> Result<usize, ClusterError> {
    let n = check_matrix(x, d)?;
    if k == 0 {
        return Err(invalid("knn", 0, "must be at least 1"));
    }
    if n <= k {
        return Err(ClusterError::TooFewWindows {
            what: "k-NN outlier weights",
            got: n,
            needed: k + 1,
            k,
        });
    }
    Ok(n)
}

/// Offers squared distance `dist` to the ascending k smallest so far (the
/// brute-force rule: a candidate enters only if strictly below the k-th).
#[inline]
fn offer(best: &mut Vec<f64>, k: usize, dist: f64) {
    if best.len() < k {
        let at = best.partition_point(|&b| b <= dist);
        best.insert(at, dist);
    } else if dist < best[k - 1] {
        best.pop();
        let at = best.partition_point(|&b| b <= dist);
        best.insert(at, dist);
    }
}

/// The current k-th smallest squared distance, +∞ until k are known.
#[inline]
fn kth(best: &[f64], k: usize) -> f64 {
    if best.len() < k {
        f64::INFINITY
    } else {
        best[k - 1]
    }
}

/// Rows per block of the transposed scan.
const LANES: usize = 8;

/// The rows in blocks of [`LANES`], each block transposed (d arrays of one
/// value per row; the last block padded with copies of its first row, which
/// are never offered).
struct Blocks {
    d: usize,
    n: usize,
    data: Vec<[f64; LANES]>,
}

impl Blocks {
    fn new(x: &[f64], d: usize) -> Self {
        let n = x.len() / d;
        let count = n.div_ceil(LANES);
        let mut data = vec![[0.0; LANES]; count * d];
        for (b, block) in data.chunks_exact_mut(d).enumerate() {
            for r in 0..LANES {
                // b·LANES < n for every block; pad with the block's first row.
                let row = if b * LANES + r < n {
                    b * LANES + r
                } else {
                    b * LANES
                };
                for (col, &v) in block.iter_mut().zip(&x[row * d..(row + 1) * d]) {
                    col[r] = v;
                }
            }
        }
        Self { d, n, data }
    }

    /// Offers every row but `i` to `best`.
    fn search(&self, q: &[f64], i: usize, k: usize, best: &mut Vec<f64>) {
        let count = self.n.div_ceil(LANES);
        let own = i / LANES;
        self.block(own, q, i, k, best);
        for b in (0..count).filter(|&b| b != own) {
            self.block(b, q, i, k, best);
        }
    }

    #[inline]
    fn block(&self, b: usize, q: &[f64], i: usize, k: usize, best: &mut Vec<f64>) {
        let d = self.d;
        let block = &self.data[b * d..(b + 1) * d];
        let worst = kth(best, k);
        let mut acc = [0.0f64; LANES];
        // Check the bound every 8 dimensions: a cheap test that lets most
        // far blocks stop after a fraction of d.
        for (chunk, qs) in block.chunks(8).zip(q.chunks(8)) {
            for (col, &qa) in chunk.iter().zip(qs) {
                for r in 0..LANES {
                    let diff = qa - col[r];
                    acc[r] += diff * diff;
                }
            }
            if acc.iter().all(|&a| a > worst) {
                return;
            }
        }
        let first = b * LANES;
        for (r, &dist) in acc.iter().enumerate() {
            let l = first + r;
            if l < self.n && l != i {
                offer(best, k, dist);
            }
        }
    }
}

/// Leaf size of the k-d tree.
const LEAF: usize = 16;

/// An exact k-d tree over the rows of a small-d matrix.
struct KdTree<'a> {
    x: &'a [f64],
    d: usize,
    /// Row indices, grouped by node (each node owns a contiguous range).
    idx: Vec<usize>,
    nodes: Vec<Node>,
    /// Per node, the bounding box of its rows: d lows then d highs.
    boxes: Vec<f64>,
}

struct Node {
    start: usize,
    end: usize,
    /// Children (node indices), `None` for a leaf.
    children: Option<(usize, usize)>,
}

impl<'a> KdTree<'a> {
    fn new(x: &'a [f64], d: usize) -> Self {
        let n = x.len() / d;
        let mut t = Self {
            x,
            d,
            idx: (0..n).collect(),
            nodes: Vec::new(),
            boxes: Vec::new(),
        };
        t.build(0, n);
        t
    }

    /// Builds the node of rows idx[start..end] and returns its index.
    fn build(&mut self, start: usize, end: usize) -> usize {
        let d = self.d;
        let id = self.nodes.len();
        self.nodes.push(Node {
            start,
            end,
            children: None,
        });
        let mut lo = vec![f64::INFINITY; d];
        let mut hi = vec![f64::NEG_INFINITY; d];
        for &r in &self.idx[start..end] {
            for a in 0..d {
                let v = self.x[r * d + a];
                lo[a] = lo[a].min(v);
                hi[a] = hi[a].max(v);
            }
        }
        self.boxes.extend_from_slice(&lo);
        self.boxes.extend_from_slice(&hi);
        if end - start <= LEAF {
            return id;
        }
        let axis = (0..d)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap_or(0);
        if hi[axis] <= lo[axis] {
            // All rows equal: nothing to split.
            return id;
        }
        let mid = start + (end - start) / 2;
        let (x, dd) = (self.x, d);
        self.idx[start..end].select_nth_unstable_by(mid - start, |&p, &q| {
            x[p * dd + axis].total_cmp(&x[q * dd + axis])
        });
        let left = self.build(start, mid);
        let right = self.build(mid, end);
        self.nodes[id].children = Some((left, right));
        id
    }

    /// The squared distance from `q` to node `id`'s box, summed in dimension
    /// order (never above the distance of a row inside, by monotone rounding).
    #[inline]
    fn bound(&self, id: usize, q: &[f64]) -> f64 {
        let d = self.d;
        let b = &self.boxes[id * 2 * d..(id + 1) * 2 * d];
        let mut s = 0.0;
        for a in 0..d {
            let off = if q[a] < b[a] {
                b[a] - q[a]
            } else if q[a] > b[d + a] {
                q[a] - b[d + a]
            } else {
                0.0
            };
            s += off * off;
        }
        s
    }

    fn search(&self, i: usize, k: usize, best: &mut Vec<f64>) {
        let q = &self.x[i * self.d..(i + 1) * self.d];
        self.visit(0, q, i, k, best);
    }

    fn visit(&self, id: usize, q: &[f64], i: usize, k: usize, best: &mut Vec<f64>) {
        let node = &self.nodes[id];
        match node.children {
            None => {
                let d = self.d;
                for &l in &self.idx[node.start..node.end] {
                    if l != i {
                        offer(best, k, sq_dist(q, &self.x[l * d..(l + 1) * d]));
                    }
                }
            }
            Some((a, b)) => {
                let (ba, bb) = (self.bound(a, q), self.bound(b, q));
                let (near, bnear, far, bfar) = if ba <= bb {
                    (a, ba, b, bb)
                } else {
                    (b, bb, a, ba)
                };
                if bnear < kth(best, k) {
                    self.visit(near, q, i, k, best);
                }
                // A row at distance equal to the k-th cannot change the
                // multiset of the k smallest, so `≥` may skip.
                if bfar < kth(best, k) {
                    self.visit(far, q, i, k, best);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_data::lcg;

    /// The brute-force oracle of [`knn_weights`]: the squared distances to
    /// every other row, sorted, the square roots of the k smallest summed in
    /// ascending order (no pruning and no insertion rule to share a bug with).
    fn knn_weights_brute_force(x: &[f64], d: usize, k: usize) -> Vec<f64> {
        let n = x.len() / d;
        (0..n)
            .map(|i| {
                let xi = &x[i * d..(i + 1) * d];
                let mut all: Vec<f64> = x
                    .chunks_exact(d)
                    .enumerate()
                    .filter(|&(l, _)| l != i)
                    .map(|(_, row)| sq_dist(xi, row))
                    .collect();
                all.sort_by(f64::total_cmp);
                all[..k].iter().map(|v| v.sqrt()).sum()
            })
            .collect()
    }

    /// Both fast paths (the k-d tree up to d = 8, the blocked scan above)
    /// equal the oracle bit for bit: on continuous data, on correlated data
    /// far from the origin, on an integer grid where most distances tie, and
    /// with duplicated rows.
    #[test]
    fn fast_paths_equal_the_brute_force_oracle_bit_for_bit() {
        let mut cases: Vec<(String, Vec<f64>, usize)> = Vec::new();
        for d in [1, 2, 3, 5, 6, 8, 9, 12, 17, 64] {
            let n = 203 + d;
            cases.push((format!("uniform d={d}"), lcg(d as u64, n * d), d));
            // Correlated, offset far from the origin, in time runs.
            let u = lcg(100 + d as u64, n * d);
            let x: Vec<f64> = (0..n * d)
                .map(|p| {
                    let (i, a) = (p / d, p % d);
                    1e4 + 3.0 * ((i / 20) % 3) as f64 + u[p] + 0.5 * u[i * d] * a as f64
                })
                .collect();
            cases.push((format!("correlated d={d}"), x, d));
            let grid: Vec<f64> = lcg(200 + d as u64, n * d)
                .iter()
                .map(|v| (v * 4.0).floor())
                .collect();
            cases.push((format!("grid d={d}"), grid, d));
            let mut dup = lcg(300 + d as u64, 40 * d);
            let copy = dup.clone();
            dup.extend_from_slice(&copy);
            dup.extend_from_slice(&copy[..10 * d]);
            cases.push((format!("duplicates d={d}"), dup, d));
        }
        for (what, x, d) in &cases {
            for k in [1, 4, 16] {
                let fast = knn_weights(x, *d, k).unwrap();
                let oracle = knn_weights_brute_force(x, *d, k);
                let bits = |v: &[f64]| v.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fast), bits(&oracle), "{what}, k = {k}");
            }
        }
    }

    #[test]
    fn weights_by_brute_force_sorting() {
        let x: Vec<f64> = (0..30).map(|i| ((i * 7919) % 31) as f64 * 0.3).collect();
        let w = knn_weights(&x, 1, 4).unwrap();
        for i in 0..30 {
            let mut dist: Vec<f64> = (0..30)
                .filter(|&l| l != i)
                .map(|l| (x[i] - x[l]).abs())
                .collect();
            dist.sort_by(f64::total_cmp);
            let want: f64 = dist[..4].iter().sum();
            assert!((w[i] - want).abs() < 1e-12);
        }
        assert!(knn_weights(&x, 1, 30).is_err());
        assert!(knn_weights(&x, 1, 0).is_err());
    }

    #[test]
    fn far_points_are_outliers_and_duplicates_are_not_an_error() {
        let mut x: Vec<f64> = (0..200)
            .flat_map(|i| {
                let t = i as f64;
                [(t * 0.61).sin(), (t * 1.37).cos()]
            })
            .collect();
        x.extend([25.0, 25.0, -30.0, 4.0]);
        let r = OutlierRemoval::fit(&x, 2, &OutlierParams::default()).unwrap();
        assert!(r.outliers[200] && r.outliers[201]);
        assert!(r.count() <= 10, "{}", r.count());
        assert_eq!(r.inliers().len(), 202 - r.count());
        let both = OutlierRemoval::fit(
            &x,
            2,
            &OutlierParams {
                side: OutlierSide::Both,
                ..OutlierParams::default()
            },
        )
        .unwrap();
        assert!(both.count() >= r.count());
        assert!(r.outliers.iter().zip(&both.outliers).all(|(a, b)| !a || *b));
        let dup = vec![1.0; 60];
        let r = OutlierRemoval::fit(&dup, 2, &OutlierParams::default()).unwrap();
        assert!(r.mcd.is_none() && r.count() == 0);
        let field = match (OutlierParams {
            knn: 0,
            ..OutlierParams::default()
        })
        .validate()
        {
            Err(ClusterError::InvalidParam { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field, "knn");
    }
}
