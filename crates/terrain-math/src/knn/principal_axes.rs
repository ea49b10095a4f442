//! The principal-axis search of
//! [`KnnSearch::PrincipalAxes`](super::KnnSearch::PrincipalAxes): rows rotated
//! onto the training covariance's eigenvectors and sorted by the first
//! coordinate; rotated values only ever skip, never rank (see the
//! [module docs](super)).

use super::best::Best;
use super::{ExactKnn, SKIP_MARGIN};

/// Principal axes of the centred rows (rows of the returned d × d matrix), by
/// descending eigenvalue, ties by index. Falls back to the identity (also
/// orthonormal, so still exact, only slower) if the eigen-solver does not
/// converge.
pub(super) fn principal_axes(x: &[f64], d: usize, mean: &[f64]) -> Vec<f64> {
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
pub(super) fn rotate(axes: &[f64], mean: &[f64], x: &[f64], centred: &mut [f64], out: &mut [f64]) {
    for ((c, v), m) in centred.iter_mut().zip(x).zip(mean) {
        *c = v - m;
    }
    let d = mean.len();
    for (o, axis) in out.iter_mut().zip(axes.chunks_exact(d)) {
        *o = axis.iter().zip(centred.iter()).map(|(a, b)| a * b).sum();
    }
}

impl ExactKnn {
    /// The principal-axis walk of the module docs.
    pub(super) fn principal_search(
        &self,
        q: &[f64],
        centred: &mut [f64],
        pq: &mut [f64],
        heap: &mut Best<'_>,
    ) {
        let (d, n) = (self.dim, self.index.len());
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
