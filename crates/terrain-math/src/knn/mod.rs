//! Exact k-nearest-neighbour search in Euclidean distance: [`ExactKnn`].
//!
//! The k nearest rows of a query are those of brute force bit for bit
//! ([`brute_force`], the oracle), ties included: rows are ranked by
//! `(distance², training index)`, the lower index nearer. The kNN classifier
//! of terrain-filter and the k-NN outlier weights of terrain-cluster both
//! search with it.
//!
//! # Search: hand-rolled and exact, not `kiddo`
//!
//! `kiddo` 5 fixes the dimension at compile time (`[f64; K]` queries), its
//! `nearest_n` allocates a `BinaryHeap` and a result `Vec` on every call, its
//! heap admits a candidate only if strictly nearer than the current k-th, so
//! equal distances resolve by tree order, not by training index, and its trees
//! panic when more than a bucket's worth of rows share a value on a split axis
//! (kiddo issue #475), which duplicated windows and quantised IMU features
//! produce. So this module has its own searches ([`KnnSearch`]), all with the
//! dimension known at run time, the k best `(distance², training index)` pairs
//! kept sorted (lexicographically: ties go to the lower index) in the caller's
//! scratch, and no allocation:
//!
//! - **k-d tree** ([`KnnSearch::KdTree`]): median splits on the dimension of
//!   largest spread, leaves of 16 rows stored contiguously, nearer child first.
//!   A far child is skipped only if its box bound is *strictly* above the k-th
//!   distance (so a tied row with a smaller index is never missed), and the
//!   bound is summed afresh from the per-dimension offsets in dimension order
//!   rather than updated incrementally, which makes it, in floating point,
//!   never larger than the distance the leaf scan computes for a row in that
//!   box (rounding is monotone): the pruning is exact, not exact up to
//!   rounding. A node whose rows are all equal stays a leaf, whatever its size.
//! - **principal axes** ([`KnnSearch::PrincipalAxes`]): the rows are rotated
//!   onto the training covariance's eigenvectors (descending variance) and
//!   sorted by the first coordinate; a query is rotated, located by binary
//!   search, and rows are visited outward by first-coordinate gap, until the
//!   squared gap alone exceeds the k-th distance. A row is skipped once its
//!   rotated partial sum (high-variance axes first, checked every 4 terms)
//!   exceeds the k-th distance. Rotated values only ever *skip*; they never
//!   rank. They differ from the true squared distance by rounding, at most
//!   about `c·d·ε·(‖x − μ‖ + ‖q − μ‖)²`, and every skip test adds the margin
//!   `1e-9·(R + ‖q − μ‖)²` (R the largest training norm about μ), orders of
//!   magnitude more for any d below 10⁵.
//! - **scan** ([`KnnSearch::Scan`]): every row, with an early exit once the
//!   partial sum exceeds the k-th distance (exact: partial sums never
//!   decrease).
//!
//! In all three the distance that ranks is computed in the original
//! coordinates and summed in dimension order exactly as a naive scan does
//! (`Σ (x_a − q_a)²`, [`crate::kmeans::sq_dist`] gives the same bits), so the
//! neighbours are those of brute force bit for bit, ties included (tested
//! against [`brute_force`] on continuous data, on integer grids where most
//! distances tie, and on correlated data far from the origin).
//!
//! **Trade-off, measured** (terrain-filter `benches/classifiers.rs`, held-out
//! runs of the bundled data, ~4 500 training rows, k = 5, one run on a shared
//! 2-core VM under load ≈ 12, so the ratios mean more than the absolute
//! times): with LB of six channels (d = 36) principal axes 176 µs, scan
//! 269 µs, k-d tree 321 µs (the boxes of a 36-d tree rarely prune; half the
//! variance lies on the first principal axis); with az-only LB (d = 6) k-d
//! tree 16 µs, principal axes 33 µs, scan 101 µs. [`KnnSearch::Auto`] (the
//! default) takes the k-d tree up to d = [`KD_TREE_MAX_DIM`] and principal
//! axes above. Principal axes cost a d×d rotation per query and twice the
//! training memory; on isotropic data nothing prunes and every search degrades
//! towards a scan, still exact.

mod best;
mod kd_tree;
mod oracle;
mod principal_axes;

use serde::{Deserialize, Serialize};

use self::best::Best;
use self::kd_tree::{KD_LEAF_SIZE, Node, build_node};
use self::principal_axes::{principal_axes, rotate};
use crate::check::{CheckError, check_at_most, check_matrix, invalid};
use crate::error::MathError;

pub use self::oracle::brute_force;

/// How the k nearest rows are found. All are exact and give the same
/// neighbours bit for bit; only the speed differs (module docs and
/// terrain-filter's `benches/classifiers.rs`).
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

/// Relative margin of every skip test (see the module docs).
const SKIP_MARGIN: f64 = 1e-9;

/// An exact k-nearest-neighbour index over the rows of a row-major `n × d`
/// matrix (module docs). Built once, deterministically; queries write into the
/// caller's scratch and do not allocate.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactKnn {
    /// The search, resolved for d (never `Auto`).
    search: KnnSearch,
    dim: usize,
    /// Training mean μ, the rotation centre (principal axes only).
    mean: Vec<f64>,
    /// Principal axes as rows (d × d, row-major), by descending variance.
    axes: Vec<f64>,
    /// Largest ‖x_i − μ‖ over the training rows.
    radius: f64,
    /// Rotated training rows `axes·(x − μ)`, sorted by the first coordinate.
    rotated: Vec<f64>,
    /// Original training rows, in the stored order.
    points: Vec<f64>,
    /// Training index of each row in that order (the tie-breaker).
    index: Vec<u32>,
    /// k-d tree over the stored order ([`KnnSearch::KdTree`] only).
    nodes: Vec<Node>,
}

impl ExactKnn {
    /// Indexes the rows of the row-major `n × d` matrix `x` for `search`.
    /// Deterministic.
    ///
    /// Errors: a bad matrix (d = 0, a partial row, a non-finite value); more
    /// than 2³² − 1 rows; a principal-axis rotation that is not finite
    /// ([`MathError::Numerical`]).
    pub fn new(x: &[f64], d: usize, search: KnnSearch) -> Result<Self, MathError> {
        let n = check_matrix("training features", x, d)?;
        check_at_most("training rows", n, u32::MAX as usize)?;
        let mut nodes = Vec::new();
        let (mut mean, mut axes, mut radius) = (Vec::new(), Vec::new(), 0.0);
        let mut rot = Vec::new();
        let search = search.resolve(d);
        let order: Vec<usize> = match search {
            KnnSearch::Scan | KnnSearch::Auto => (0..n).collect(),
            KnnSearch::KdTree => {
                let mut perm: Vec<usize> = (0..n).collect();
                build_node(x, d, KD_LEAF_SIZE, &mut perm, 0, &mut nodes);
                perm
            }
            KnnSearch::PrincipalAxes => {
                mean = vec![0.0; d];
                for row in x.chunks_exact(d) {
                    mean.iter_mut().zip(row).for_each(|(m, v)| *m += v);
                }
                mean.iter_mut().for_each(|m| *m /= n as f64);
                axes = principal_axes(x, d, &mean);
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
            return Err(MathError::Numerical {
                what: "k-NN principal-axis rotation",
                detail: format!("training radius {radius} or a rotated value is not finite"),
            });
        }
        Ok(ExactKnn {
            search,
            dim: d,
            mean,
            axes,
            radius,
            rotated,
            points,
            index: order.iter().map(|&i| i as u32).collect(),
            nodes,
        })
    }

    /// The search used (never [`KnnSearch::Auto`]).
    pub fn search(&self) -> KnnSearch {
        self.search
    }

    /// Feature dimension d.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of indexed rows n.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// Whether no row is indexed.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// The training index of each stored row, in the stored order: position p
    /// of [`ExactKnn::nearest`]'s output is training row `order()[p]`.
    pub fn order(&self) -> &[u32] {
        &self.index
    }

    /// The rows in the stored order, row-major `n × d`.
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// Scratch length [`ExactKnn::nearest`] needs for k neighbours: k
    /// distances, k positions, and 2d of working space (the centred and the
    /// rotated query, or the k-d tree's box offsets).
    pub fn scratch_len(&self, k: usize) -> usize {
        2 * k + 2 * self.dim
    }

    /// The k nearest rows of `q`: `scratch[..k]` gets their squared distances
    /// (ascending under the tie rule) and `scratch[k..2k]` their positions in
    /// the stored order (as f64, exact below 2⁵³; [`ExactKnn::order`] maps a
    /// position to its training index). No allocation.
    ///
    /// A non-finite query gives an unspecified order (never a panic); callers
    /// check their input.
    ///
    /// Errors: k = 0 or k > n; `q` not of length d; `scratch` shorter than
    /// [`ExactKnn::scratch_len`].
    pub fn nearest(&self, q: &[f64], k: usize, scratch: &mut [f64]) -> Result<(), CheckError> {
        if k == 0 || k > self.len() {
            return Err(invalid(
                "k",
                k,
                "must be between 1 and the number of indexed rows",
            ));
        }
        crate::check::check_len("query", q.len(), self.dim)?;
        if scratch.len() < self.scratch_len(k) {
            return Err(CheckError::Length {
                what: "scratch",
                got: scratch.len(),
                expected: self.scratch_len(k),
            });
        }
        self.nearest_unchecked(q, k, scratch);
        Ok(())
    }

    /// [`ExactKnn::nearest`] for a caller that has checked the lengths: `q` of
    /// length d, 1 ≤ k ≤ n, scratch of at least [`ExactKnn::scratch_len`].
    ///
    /// # Panics
    /// If the scratch is too short or k is 0 (caller bugs).
    pub fn nearest_unchecked(&self, q: &[f64], k: usize, scratch: &mut [f64]) {
        let d = self.dim;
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

    /// Every row, exact distance with an early exit once the partial sum
    /// exceeds the k-th distance (partial sums never decrease, so this is
    /// exact): the k-d tree's leaf scan over all rows.
    fn scan(&self, q: &[f64], heap: &mut Best<'_>) {
        self.scan_leaf(0, self.len(), q, heap);
    }
}
